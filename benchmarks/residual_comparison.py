"""The residual-RL comparison of the README: every shipped agent against every classical
controller of the frontier, four conditions, held-out seeds.

Run: ``python benchmarks/residual_comparison.py [--episodes N] [--out docs/residual]
[--page docs/residual-rl.md] [--readme README.md] [--cards] [--classical-from
docs/frontier/frontier.json] [--endurance-from ENDURANCE_JSON ...]`` (about 15 minutes on
one core; a few with the frontier's record of the same seeds); ``--episodes`` N runs N
episodes in every condition instead of :data:`~baselines.evaluation.BENCHMARK_EPISODES` (12,
and 48 in (d)). ``--endurance-from`` adds the
records of ``benchmarks/endurance.py`` (the same holds, currents and seeds) as a table beside
the 16 s conditions (:func:`endurance_table`). Conditions, all Track-v1 with
restoring forces (:data:`baselines.evaluation.BENCHMARK_CONDITIONS`, as
``benchmarks/frontier.py``): (a) still water, random reachable trajectories, realistic sensor
noise; (b) the same with a random current of up to 0.2 m/s; (c) the thesis maneuver (ideal
sensors, no current); (d) (b) on a plant drawn per episode away from the controllers' design
model (``plant_mismatch="random"``).

Rows: every controller of the frontier (:func:`benchmarks.frontier.controllers`: the named
classical controllers and the stationkeeping gain sweep) and every shipped agent
(:data:`agents.pretrained.PRETRAINED`). Writes ``comparison.md``, ``comparison.json`` and
``frontier.png`` (the frontier with the agents on it), per condition ``error.png`` and
``rms.png`` (each agent, its base controller and the thesis's reference), the residual-RL goals
checked against the numbers; with ``--page`` the manual's block between the residual markers,
with ``--readme`` the README's results at a glance (:func:`glance`), with ``--cards`` the
held-out results of every shipped agent's model card (:func:`card`).
"""

from __future__ import annotations

import argparse
import json
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from agents.comparison import (
    ZERO_RESIDUAL,
    PolicyResult,
    compare,
    episode_differences,
    write_figures,
)
from agents.pretrained import PRETRAINED, load_pretrained
from agents.residual_controllers import base_policy_name
from agents.residual_goals import (
    HELD_RMS_M,
    HELD_WORST_M,
    HOLD_AGENT,
    MISMATCH_AGENT,
    RESIDUAL_AGENT,
    RESIDUAL_AGENTS,
    GoalCheck,
    endurance_goal_checks,
    goal_checks,
    goal_table,
    mismatch_goal_checks,
    water_held,
)
from agents.training import HELD_OUT_SEED
from baselines.evaluation import BENCHMARK_CONDITIONS, benchmark_episodes
from baselines.frontier_report import (
    condition_row,
    evaluate_condition,
    figure,
    recorded_rows,
    seeds_text,
    table,
)
from baselines.frontier_sweep import controllers
from baselines.pages import check_block, link, rewrite_block
from baselines.policies import NAMED_POLICIES

CONDITIONS = BENCHMARK_CONDITIONS
BLOCK_START = "<!-- residual:start (written by benchmarks/residual_comparison.py --page) -->"
BLOCK_END = "<!-- residual:end -->"
GLANCE_START = "<!-- glance:start (written by benchmarks/residual_comparison.py --readme) -->"
GLANCE_END = "<!-- glance:end -->"
CARD_START = "<!-- heldout:start (written by benchmarks/residual_comparison.py --cards) -->"
CARD_END = "<!-- heldout:end -->"
CARDS = Path(__file__).resolve().parents[1] / "agents" / "pretrained"
"""The shipped agents' folders, each with its model card ``README.md``."""
NAMED = frozenset(NAMED_POLICIES)
ENDURANCE_KEYS = ("minutes", "speed", "headings", "seed", "overrides")
"""What endurance records must share to be reported in one table."""


def endurance_record(paths: Sequence[Path]) -> dict | None:
    """The rows of ``benchmarks/endurance.py`` records (``endurance.json``) merged into one
    record, each water's summary without its series of largest errors per window; None for
    no paths.

    Raises:
        SystemExit: if the records differ in :data:`ENDURANCE_KEYS` or share a row.
    """
    if not paths:
        return None
    records = [json.loads(Path(path).read_text()) for path in paths]
    first = {key: records[0].get(key) for key in ENDURANCE_KEYS}
    rows: dict[str, dict] = {}
    for path, record in zip(paths, records, strict=True):
        mine = {key: record.get(key) for key in ENDURANCE_KEYS}
        if mine != first:
            raise SystemExit(f"{path} holds {mine}, not {first} as {paths[0]}")
        shared = sorted(set(rows) & set(record["rows"]))
        if shared:
            raise SystemExit(f"{path} repeats the rows {shared}")
        rows.update({label: {water: {key: value for key, value in summary.items()
                                     if key != "window_max_m"}
                             for water, summary in waters.items()}
                     for label, waters in record["rows"].items()})
    return {**first, "rows": rows}


def endurance_table(record: dict) -> str:
    """Markdown: per policy of an :func:`endurance_record`, the waters it holds (bar:
    :func:`~agents.residual_goals.water_held`), the median and the largest RMS error over the
    last minute and the mean energy per minute over the last half."""
    lines = [f"Endurance (`python benchmarks/endurance.py`): {record['minutes']:g}-minute holds of "
             f"the thesis maneuver's last point, in still water and a {record['speed']:g} m/s "
             f"current from {record['headings']} headings, realistic sensors, seeds from "
             f"{record['seed']}; a water is held with an RMS error over the last minute of at "
             f"most {HELD_RMS_M * 100:g} cm and no instant beyond {HELD_WORST_M * 100:g} cm "
             "after the maneuver:", "",
             "| policy | waters held | median RMS, last minute | largest | energy per minute |",
             "| --- | --- | --- | --- | --- |"]
    for label, waters in record["rows"].items():
        rms = [w["rms_last_minute_m"] for w in waters.values()]
        held = sum(water_held(w) for w in waters.values())
        energy = np.mean([w["energy_per_minute_j"] for w in waters.values()])
        lines.append(f"| `{label}` | {held} of {len(waters)} | {np.median(rms) * 100:.2f} cm | "
                     f"{max(rms) * 100:.2f} cm | {energy:,.0f} J |")
    return "\n".join(lines)


def agent_base(name: str) -> str:
    """The named classical controller a shipped residual agent sits on (its base and the
    base's kwargs: :func:`agents.residual_controllers.base_policy_name`)."""
    return base_policy_name(load_pretrained(name).config["env_kwargs"])


GLANCE_AGENTS = ((RESIDUAL_AGENT, "the shipped agent"),
                 (MISMATCH_AGENT, "trained on mismatched plants"),
                 (HOLD_AGENT, "trained on mismatched plants, on the hold"))
"""The residual agents of the front page, in its order, and what each is."""


def glance_rows(rows: dict[str, dict[str, dict]], bases: dict[str, str]) -> list[tuple[str, str]]:
    """The front page's rows as (label, what it is): each residual agent of
    :data:`GLANCE_AGENTS` that ``bases`` names a base for, followed by that base (once), the
    thesis's controller and, per condition, the most accurate named classical controller."""
    shown: list[tuple[str, str]] = []
    for agent, what in GLANCE_AGENTS:
        if agent in bases:
            shown.append((agent, what))
            if bases[agent] not in dict(shown):
                shown.append((bases[agent], "its base"))
    return _with_bars(rows, shown, NAMED, "the most accurate named controller")


def card_rows(rows: dict[str, dict[str, dict]], agent: str, base: str | None,
              classical: Sequence[str]) -> list[tuple[str, str]]:
    """A model card's rows as (label, what it is): the agent, its base (a residual agent's),
    the thesis's controller and, per condition, the most accurate classical controller."""
    shown = [(agent, "this agent")] + ([(base, "its base")] if base else [])
    return _with_bars(rows, shown, frozenset(classical), "the most accurate classical controller")


def _with_bars(rows: dict[str, dict[str, dict]], shown: list[tuple[str, str]],
               candidates: frozenset[str], what: str) -> list[tuple[str, str]]:
    """``shown``, the thesis's controller, and the most accurate of the ``candidates`` in each
    condition, once each, saying in which conditions it is the most accurate."""
    shown = [*shown, ("reference", "the thesis's controller")]
    best: dict[str, list[str]] = {}
    for key in CONDITIONS:
        among = [label for label in rows[key] if label in candidates]
        best.setdefault(min(among, key=lambda label: rows[key][label]["rms_position_error_m"]),
                        []).append(f"({key})")
    return shown + [(label, f"{what} in {', '.join(keys)}") for label, keys in best.items()
                    if label not in dict(shown)]


def rows_table(rows: dict[str, dict[str, dict]], shown: Sequence[tuple[str, str]],
               bold: str) -> str:
    """Markdown: one row per (label, what it is) of ``shown``, RMS error [cm] and energy [J]
    per condition; ``bold`` (an agent's label) in bold."""
    conditions = " | ".join(f"({key}) {name}" for key, (name, _) in CONDITIONS.items())
    lines = [f"| policy | {conditions} |", "| --- |" + " --- |" * len(CONDITIONS)]
    for label, what in shown:
        cells = [f"{rows[key][label]['rms_position_error_m'] * 100:.2f} cm, "
                 f"{rows[key][label]['energy']:.0f} J" for key in CONDITIONS]
        name = f"**{label}**" if label == bold else f"`{label}`"
        lines.append(f"| {name} ({what}) | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def verdict(checks: Sequence[GoalCheck]) -> str:
    """The "k of n goals met; missed: ..." of ``checks``."""
    missed = [check.name for check in checks if not check.met]
    return (f"{len(checks) - len(missed)} of {len(checks)} goals met"
            + (f"; missed: {', '.join(missed)}" if missed else ""))


def glance(rows: dict[str, dict[str, dict]], bases: dict[str, str],
           checks: dict[str, Sequence[GoalCheck]], figure_link: str, seeds: str) -> str:
    """The README's results at a glance: :func:`glance_rows` in the four conditions, the
    figure, and each residual agent's goals met and missed (``bases`` and ``checks`` by
    agent)."""
    verdicts = "; ".join(f"`{agent}` {verdict(checks[agent])}" for agent in checks)
    return (f"Mean RMS position error and energy (thrusters + joints) per 16 s episode, "
            f"held-out {seeds}, realistic sensors in (a), (b) and (d), the plant drawn away "
            f"from the design model in (d). Command: "
            f"`python benchmarks/residual_comparison.py`.\n\n"
            + rows_table(rows, glance_rows(rows, bases), RESIDUAL_AGENT)
            + f"\n\n{figure_link}\n\nThe residual agents' goals: {verdicts} (the goals and "
            "what limits them: [docs/residual-rl.md](docs/residual-rl.md#results)).")


def card(rows: dict[str, dict[str, dict]], agent: str, base: str | None,
         classical: Sequence[str], seeds: str, zero: dict[str, dict] | None = None) -> str:
    """A shipped agent's held-out results for its model card (:func:`card_rows`), and for the
    residual agent its episodes against its zero residual (:func:`zero_residual_table`)."""
    text = (f"Mean RMS position error and energy (thrusters + joints) per 16 s episode, "
            f"held-out {seeds}. Command: `python benchmarks/residual_comparison.py --cards`."
            "\n\n" + rows_table(rows, card_rows(rows, agent, base, classical), agent))
    return text if zero is None else f"{text}\n\n{zero_residual_table(agent, zero)}"


def zero_residual_table(agent: str, zero: dict[str, dict]) -> str:
    """Markdown: per condition, the episodes in which ``agent`` is more accurate than its zero
    residual, the mean difference of their RMS errors and the worst episode's."""
    lines = [f"`{agent}` episode by episode against its zero residual (the same seeds; RMS "
             "error, the agent's minus the zero residual's):", "",
             "| condition | episodes better | mean difference | worst episode |",
             "| --- | --- | --- | --- |"]
    for key, (name, _) in CONDITIONS.items():
        row = zero[key]
        lines.append(f"| ({key}) {name} | {row['better']} of {row['episodes']} | "
                     f"{row['mean_difference'] * 100:+.2f} cm | "
                     f"{row['worst_difference'] * 100:+.2f} cm |")
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--episodes", type=int, default=None,
                        help="episodes in every condition (default: 12, and 48 in (d))")
    parser.add_argument("--seed", type=int, default=HELD_OUT_SEED)
    parser.add_argument("--out", default="docs/residual", help="folder for tables and figures")
    parser.add_argument("--page", default=None,
                        help="Markdown page whose residual block to rewrite (docs/residual-rl.md)")
    parser.add_argument("--readme", default=None,
                        help="README whose results-at-a-glance block to rewrite")
    parser.add_argument("--cards", action="store_true",
                        help="rewrite the held-out block of every shipped agent's model card")
    parser.add_argument("--episode-seconds", type=float, default=None,
                        help="shorter episodes (quick checks)")
    parser.add_argument("--classical-from", default=None, metavar="FRONTIER_JSON",
                        help="take the classical rows from this frontier.json (written by "
                        "benchmarks/frontier.py with the same seeds, episodes and episode "
                        "length) instead of running them again")
    parser.add_argument("--endurance-from", nargs="*", default=[], type=Path,
                        metavar="ENDURANCE_JSON",
                        help="benchmarks/endurance.py records to report beside the 16 s "
                        "conditions (the same holds, current and seeds)")
    parser.add_argument("--only", nargs="*", default=None,
                        help="classical controllers to run (quick checks; the agent's base and "
                        "the reference always run)")
    args = parser.parse_args(argv)
    try:
        counts = benchmark_episodes(args.episodes)
    except ValueError as error:
        parser.error(str(error))
    blocks = [(args.page, BLOCK_START, BLOCK_END), (args.readme, GLANCE_START, GLANCE_END)]
    blocks += [(CARDS / name / "README.md" if args.cards else None, CARD_START, CARD_END)
               for name in PRETRAINED]
    for page, start, end in blocks:
        try:
            if page:
                check_block(Path(page), start, end)
        except ValueError as error:
            raise SystemExit(str(error)) from None
    endurance = endurance_record(args.endurance_from)
    from tqdm import tqdm

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    entries = controllers()
    bases = {name: agent_base(name) for name in RESIDUAL_AGENTS}
    base = bases[RESIDUAL_AGENT]
    if args.only is not None:
        unknown = sorted(set(args.only) - set(entries))
        if unknown:
            raise SystemExit(f"unknown controllers {unknown}; valid: {list(entries)}")
        kept = {"reference", *bases.values(), *args.only}
        entries = {label: factory for label, factory in entries.items() if label in kept}
    classical = list(entries)
    extra = {} if args.episode_seconds is None else {"episode_seconds": args.episode_seconds}
    rows: dict[str, dict[str, dict]] = {key: {} for key in CONDITIONS}
    if args.classical_from:
        rows = recorded_rows(Path(args.classical_from), classical, args.seed, counts,
                             args.episode_seconds)
    episodes: dict[str, dict[str, PolicyResult]] = {}
    zero: dict[str, dict[str, dict]] = {agent: {} for agent in RESIDUAL_AGENTS}
    for key, (name, kwargs) in CONDITIONS.items():
        for label in tqdm([c for c in classical if c not in rows[key]],
                          desc=f"({key}) classical", unit="controller"):
            rows[key][label] = evaluate_condition(
                entries[label], kwargs, counts[key], args.seed, args.episode_seconds
            )
        results = compare(sorted({"reference", *bases.values()}),
                          [*PRETRAINED, *(agent + ZERO_RESIDUAL for agent in RESIDUAL_AGENTS)],
                          "usm_gym/Track-v1", {**kwargs, **extra}, counts[key], args.seed)
        episodes[key] = {result.label: result for result in results}
        for agent in RESIDUAL_AGENTS:
            zero[agent][key] = episode_differences(episodes[key][agent],
                                                   episodes[key].pop(agent + ZERO_RESIDUAL))
        for label in PRETRAINED:
            rows[key][label] = condition_row(episodes[key][label].episodes)
        shown = [episodes[key][label] for label in ("reference", *bases.values(), *PRETRAINED)
                 if label in episodes[key]]
        write_figures(list({r.label: r for r in shown}.values()), out / key,
                      title=f"({key}) {name}")
    figure(rows, out / "frontier.png", agents=PRETRAINED)
    text = table(rows, agents=PRETRAINED, front_only=True)
    seeds = seeds_text(args.seed, counts)
    record = {"seed": args.seed, "episodes": counts, "base": base, "bases": bases,
              "results": rows, "endurance": endurance,
              "agent_episodes": {key: {label: by_label[label].episodes for label in by_label}
                                 for key, by_label in episodes.items()},
              "zero_residual": zero}
    (out / "comparison.json").write_text(json.dumps(record, indent=2) + "\n")
    checks = {RESIDUAL_AGENT: goal_checks(rows, episodes, classical, base),
              **{agent: mismatch_goal_checks(rows, zero[agent], classical, agent)
                 for agent in (MISMATCH_AGENT, HOLD_AGENT)}}
    for agent in checks:
        checks[agent] += endurance_goal_checks(endurance, agent, agent + ZERO_RESIDUAL)
    goals = "\n\n".join(f"`{agent}`:\n\n" + "\n".join(goal_table(checks[agent]))
                        for agent in checks)
    zero_tables = "\n\n".join(zero_residual_table(agent, zero[agent]) for agent in zero)
    sits = ", ".join(f"`{agent}` on `{bases[agent]}`" for agent in RESIDUAL_AGENTS)
    picture = out / "frontier.png"

    def body(page: Path) -> str:
        return (
            f"Held-out episodes ({seeds}): mean RMS position error "
            f"and energy (thrusters + joints) per episode, the shipped agents and the classical "
            f"controllers on a condition's Pareto front (* : on it; the full list is "
            f"the frontier's table). The residual agents sit on their bases: {sits}. "
            f"Command: `python benchmarks/residual_comparison.py`.\n\n{text}\n\n"
            f"![The agents on the classical frontier]({link(page, picture)})\n\n"
            f"{zero_tables}\n\n"
            + ("" if endurance is None else f"{endurance_table(endurance)}\n\n")
            + f"The residual-RL goals, checked on these numbers:\n\n{goals}"
        )

    print(body(out / "comparison.md"))
    (out / "comparison.md").write_text(
        f"{BLOCK_START}\n{body(out / 'comparison.md')}\n{BLOCK_END}\n")
    if args.page:
        rewrite_block(Path(args.page), BLOCK_START, BLOCK_END, body(Path(args.page)))
        print(f"rewrote the residual block of {args.page}")
    if args.readme:
        readme = Path(args.readme)
        figure_link = f"![The shipped agent on the classical frontier]({link(readme, picture)})"
        rewrite_block(readme, GLANCE_START, GLANCE_END,
                      glance(rows, bases, checks, figure_link, seeds))
        print(f"rewrote the results at a glance of {readme}")
    if args.cards:
        for name in PRETRAINED:
            path = CARDS / name / "README.md"
            rewrite_block(path, CARD_START, CARD_END, card(
                rows, name, bases.get(name), classical, seeds, zero.get(name)))
            print(f"rewrote the held-out results of {path}")


if __name__ == "__main__":
    np.set_printoptions(precision=3)
    main()
