"""The front page, the manual and the model cards: their size limits, one template for every
model card, links that resolve, and the blocks that commands write present and current."""

import re
from pathlib import Path

import pytest

from agents.pretrained import PRETRAINED
from baselines.cli import CONTROLLERS_END, CONTROLLERS_START, controllers_table

REPO = Path(__file__).resolve().parents[1]
CARDS = [REPO / "agents" / "pretrained" / name / "README.md" for name in PRETRAINED]
PAGES = [REPO / "README.md", *sorted((REPO / "docs").glob("*.md")),
         *sorted((REPO / "docs" / "experiments").glob("*.md")), REPO / "benchmarks" / "README.md",
         *CARDS]
CARD_SECTIONS = ["Use", "Training", "Conditions", "Held-out results", "Limitations",
                 "Experiment log"]
LINK = re.compile(r"\]\(([^)\s]+)\)")


def test_the_readme_and_the_model_cards_keep_their_size():
    assert (REPO / "README.md").stat().st_size <= 15_000
    for card in CARDS:
        assert card.stat().st_size <= 10_000, card


@pytest.mark.parametrize("card", CARDS, ids=PRETRAINED)
def test_every_model_card_follows_the_one_template(card):
    text = card.read_text()
    assert text.startswith(f"# {card.parent.name}\n")
    assert re.findall(r"^## (.+)$", text, re.MULTILINE) == CARD_SECTIONS
    held_out = text.split("## Held-out results", 1)[1].split("\n## ", 1)[0]
    assert "<!-- heldout:start" in held_out and "<!-- heldout:end -->" in held_out
    assert "| **" in held_out, "the held-out block is empty: run residual_comparison --cards"


@pytest.mark.parametrize("page", PAGES, ids=lambda page: str(page.relative_to(REPO)))
def test_every_relative_link_resolves(page):
    for target in LINK.findall(page.read_text()):
        if "://" in target or target.startswith("#"):
            continue
        path = (page.parent / target.split("#", 1)[0]).resolve()
        assert path.exists(), f"{page.relative_to(REPO)} links {target}, which does not exist"


def test_the_readme_shows_the_results_at_a_glance():
    text = (REPO / "README.md").read_text()
    block = text.split("<!-- glance:start", 1)[1].split("<!-- glance:end -->", 1)[0]
    assert "| **track-residual** (the shipped agent) |" in block
    assert "| `reference` (the thesis's controller) |" in block and "goals met" in block


def test_the_named_controllers_table_is_current():
    text = (REPO / "docs" / "controllers.md").read_text()
    block = text.split(CONTROLLERS_START, 1)[1].split(CONTROLLERS_END, 1)[0]
    assert block.strip() == controllers_table()
