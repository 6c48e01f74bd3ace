"""Writing the case benchmark's results: JSON, a Markdown table, figures, the manual's block."""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path

from baselines.cases import CaseResult, results_json, results_table
from baselines.pages import check_block, link, rewrite_block

BLOCK_START = "<!-- cases:start (written by usm-gym cases --page) -->"
BLOCK_END = "<!-- cases:end -->"
PAGE_FIGURES = ("rms_cases_5_8.png", "case8_tracking.png", "energy.png")


def write_report(
    results: Sequence[CaseResult],
    out: Path,
    plots: bool,
    hydrodynamics: bool,
    added_mass: bool,
) -> list[Path]:
    """Write ``cases.json``, ``cases.md`` and (with ``plots``) the figures into ``out``.

    Returns:
        The paths written.
    """
    out.mkdir(parents=True, exist_ok=True)
    written = [out / "cases.json", out / "cases.md"]
    summary = results_json(results, hydrodynamics, added_mass)
    written[0].write_text(json.dumps(summary, indent=2) + "\n")
    if not hydrodynamics:
        water, flags = "Water forces off", " --hydrodynamics off"
    elif not added_mass:
        water, flags = "Drag and lift on, added mass off", " --added-mass off"
    else:
        water, flags = "Drag, lift and added mass on (usm_gym.water)", ""
    written[1].write_text(
        f"{water}. Command: `usm-gym cases{flags}`.\n\n{results_table(results)}\n"
    )
    if plots:
        written += _write_figures(results, out)
    return written


def _write_figures(results: Sequence[CaseResult], out: Path) -> list[Path]:
    from baselines import case_figures

    written = []
    for result in results:
        key = result.case.key
        path = out / f"case{key}_tracking.png"
        case_figures.tracking_figure(result, path)
        written.append(path)
        if result.record.frames:
            path = out / f"case{key}_snapshots.png"
            case_figures.snapshots_figure(result, path)
            written.append(path)
        if result.case.policy == "traditional":
            path = out / f"case{key}_thrusters.png"
            case_figures.thrusters_figure(result, path)
            written.append(path)
    restoring = [r for r in results if r.case.metric == "rms_position_error_m"]
    if restoring:
        written.append(out / "rms_cases_5_8.png")
        case_figures.rms_figure(restoring, written[-1])
    written.append(out / "energy.png")
    case_figures.energy_figure(results, written[-1])
    return written


def check_output(out: Path, page: Path | None = None) -> None:
    """Raise ``ValueError`` unless ``out`` can be written and ``page`` (if any) has the case
    block: checked before any simulation runs."""
    try:
        out.mkdir(parents=True, exist_ok=True)
        probe = out / ".usm-gym-write-test"
        probe.write_text("")
        probe.unlink()
    except OSError as error:
        raise ValueError(f"cannot write to --out {str(out)!r}: {error.strerror}") from None
    if page is not None:
        check_block(page, BLOCK_START, BLOCK_END)


def update_page(page: Path, out: Path, results: Sequence[CaseResult]) -> None:
    """Replace the page's block between the case markers with the table and the figures of
    :data:`PAGE_FIGURES` (linked relative to the page)."""
    figures = "\n".join(
        f"![{name}]({link(page, out / name)})" for name in PAGE_FIGURES if (out / name).exists()
    )
    rewrite_block(page, BLOCK_START, BLOCK_END, f"{results_table(results)}\n\n{figures}")
