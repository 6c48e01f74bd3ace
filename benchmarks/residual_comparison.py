"""The residual-RL comparison of the README: every shipped agent against every classical
controller of the frontier, three conditions, held-out seeds.

Run: ``python benchmarks/residual_comparison.py [--episodes 12] [--out docs/residual]
[--readme README.md] [--classical-from docs/frontier/frontier.json]`` (about 15 minutes on
one core; a few with the frontier's record of the same seeds). Conditions, all Track-v1 with
restoring forces (:data:`baselines.evaluation.BENCHMARK_CONDITIONS`, as
``benchmarks/frontier.py``): (a) still water, random reachable trajectories, realistic sensor
noise; (b) the same with a random current of up to 0.2 m/s; (c) the thesis maneuver (ideal
sensors, no current).

Rows: every controller of the frontier (:func:`benchmarks.frontier.controllers`: the named
classical controllers and the stationkeeping gain sweep) and every shipped agent
(:data:`agents.pretrained.PRETRAINED`). Writes ``comparison.md``, ``comparison.json`` and
``frontier.png`` (the frontier with the agents on it), per condition ``error.png`` and
``rms.png`` (each agent, its base controller and the thesis's reference), the residual-RL goals
checked against the numbers and, with ``--readme``, the README block between the residual
markers.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import NamedTuple

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from frontier import condition_row, controllers, evaluate_condition, figure, table  # noqa: E402

from agents.comparison import PolicyResult, compare, write_figures  # noqa: E402
from agents.pretrained import PRETRAINED, load_pretrained  # noqa: E402
from agents.residual import base_policy_name  # noqa: E402
from agents.training import HELD_OUT_SEED  # noqa: E402
from baselines.case_report import rewrite_readme_block  # noqa: E402
from baselines.evaluation import BENCHMARK_CONDITIONS  # noqa: E402

CONDITIONS = BENCHMARK_CONDITIONS
RESIDUAL_AGENT = "track-residual"
README_START = "<!-- residual:start (written by benchmarks/residual_comparison.py --readme) -->"
README_END = "<!-- residual:end -->"


def agent_base(name: str) -> str:
    """The named classical controller a shipped residual agent sits on (its base and the
    base's kwargs: :func:`agents.residual.base_policy_name`)."""
    return base_policy_name(load_pretrained(name).config["env_kwargs"])


def dominating(rows: dict[str, dict], label: str, classical: Sequence[str]) -> list[str]:
    """The classical controllers with both a lower mean RMS error and a lower mean energy."""
    mine = rows[label]
    return [
        other for other in classical
        if rows[other]["rms_position_error"] < mine["rms_position_error"]
        and rows[other]["energy"] < mine["energy"]
    ]


def goals(
    rows: dict[str, dict[str, dict]],
    episodes: dict[str, dict[str, PolicyResult]],
    classical: Sequence[str],
    base: str,
) -> list[str]:
    """The residual-RL issue's goals for the shipped residual agent as table lines: each goal,
    what was measured and whether it is met (:func:`goal_checks`)."""
    checks = goal_checks(rows, episodes, classical, base)
    lines = ["| goal | measured | met |", "| --- | --- | --- |"]
    lines += [f"| {check.goal} | {check.measured} | {'yes' if check.met else 'no'} |"
              for check in checks]
    return lines


class GoalCheck(NamedTuple):
    """One goal of the residual-RL issue: its short name (``"1a"``, ``"1a-episodes"``,
    ``"2b"``, ``"3b"``), its text, what was measured and whether it is met."""

    name: str
    goal: str
    measured: str
    met: bool


def goal_checks(
    rows: dict[str, dict[str, dict]],
    episodes: dict[str, dict[str, PolicyResult]],
    classical: Sequence[str],
    base: str,
) -> list[GoalCheck]:
    """The goals checked for the agent labelled :data:`RESIDUAL_AGENT` in
    ``rows`` (per condition, label -> :func:`frontier.condition_row`) against its base and the
    classical controllers; ``episodes["a"]`` holds the agent's and the base's still-water
    episodes (for the per-episode bound)."""
    agent = RESIDUAL_AGENT
    checks = []
    for key, (name, _) in CONDITIONS.items():
        mine, theirs = rows[key][agent], rows[key][base]
        better = mine["rms_position_error"] < theirs["rms_position_error"]
        checks.append(GoalCheck(
            f"1{key}", f"1. ({key}) {name}: mean RMS below its base `{base}`",
            f"{mine['rms_position_error'] * 100:.2f} vs "
            f"{theirs['rms_position_error'] * 100:.2f} cm",
            better,
        ))
    worst = max(
        mine["rms_position_error"] - theirs["rms_position_error"]
        for mine, theirs in zip(episodes["a"][agent].episodes, episodes["a"][base].episodes,
                                strict=True)
    )
    checks.append(GoalCheck(
        "1a-episodes", "1. (a) no episode worse than the base by more than 1 cm",
        f"worst {worst * 100:+.2f} cm", worst <= 0.01,
    ))
    for key, (name, _) in CONDITIONS.items():
        better_and_cheaper = dominating(rows[key], agent, classical)
        shown = ", ".join(f"`{label}`" for label in better_and_cheaper[:3])
        more = len(better_and_cheaper) - 3
        shown += f" and {more} more" if more > 0 else ""
        checks.append(GoalCheck(
            f"2{key}", f"2. ({key}) {name}: no classical controller both more accurate and cheaper",
            f"dominated by {shown}" if better_and_cheaper else "not dominated",
            not better_and_cheaper,
        ))
    current = rows["b"]
    most_accurate = min(classical, key=lambda label: current[label]["rms_position_error"])
    best = current[most_accurate]
    mine = current[agent]
    checks.append(GoalCheck(
        "3b", "3. (b) more accurate than every classical controller, at less energy than the most "
        "accurate of them",
        f"{mine['rms_position_error'] * 100:.2f} cm at {mine['energy']:.0f} J; `{most_accurate}` "
        f"{best['rms_position_error'] * 100:.2f} cm at {best['energy']:.0f} J",
        mine["rms_position_error"] < best["rms_position_error"]
        and mine["energy"] < best["energy"],
    ))
    return checks


def recorded_rows(
    path: Path, classical: Sequence[str], seed: int, episodes: int,
    episode_seconds: float | None = None,
) -> dict[str, dict[str, dict]]:
    """The classical rows of a ``benchmarks/frontier.py`` record, refused unless it ran the same
    seeds, number of episodes and episode length and holds every controller asked for."""
    record = json.loads(path.read_text())
    ran = (record["seed"], record["episodes"], record.get("episode_seconds"))
    asked = (seed, episodes, episode_seconds)
    if ran != asked:
        raise SystemExit(f"{path} ran (seed, episodes, episode seconds) = {ran}, not {asked}")
    missing = sorted({label for label in classical for key in CONDITIONS
                      if label not in record["results"].get(key, {})})
    if missing:
        raise SystemExit(f"{path} lacks {missing}: run benchmarks/frontier.py again")
    return {key: {label: record["results"][key][label] for label in classical}
            for key in CONDITIONS}


def main(argv: Sequence[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=12)
    parser.add_argument("--seed", type=int, default=HELD_OUT_SEED)
    parser.add_argument("--out", default="docs/residual", help="folder for tables and figures")
    parser.add_argument("--readme", default=None, help="README whose residual block to rewrite")
    parser.add_argument("--episode-seconds", type=float, default=None,
                        help="shorter episodes (quick checks)")
    parser.add_argument("--classical-from", default=None, metavar="FRONTIER_JSON",
                        help="take the classical rows from this frontier.json (written by "
                        "benchmarks/frontier.py with the same seeds, episodes and episode "
                        "length) instead of running them again")
    parser.add_argument("--only", nargs="*", default=None,
                        help="classical controllers to run (quick checks; the agent's base and "
                        "the reference always run)")
    args = parser.parse_args(argv)
    from tqdm import tqdm

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    entries = controllers()
    base = agent_base(RESIDUAL_AGENT)
    if args.only is not None:
        unknown = sorted(set(args.only) - set(entries))
        if unknown:
            raise SystemExit(f"unknown controllers {unknown}; valid: {list(entries)}")
        kept = {"reference", base, *args.only}
        entries = {label: factory for label, factory in entries.items() if label in kept}
    classical = list(entries)
    extra = {} if args.episode_seconds is None else {"episode_seconds": args.episode_seconds}
    rows: dict[str, dict[str, dict]] = {key: {} for key in CONDITIONS}
    if args.classical_from:
        rows = recorded_rows(Path(args.classical_from), classical, args.seed, args.episodes,
                             args.episode_seconds)
    episodes: dict[str, dict[str, PolicyResult]] = {}
    for key, (name, kwargs) in CONDITIONS.items():
        for label in tqdm([c for c in classical if c not in rows[key]],
                          desc=f"({key}) classical", unit="controller"):
            rows[key][label] = evaluate_condition(
                entries[label], kwargs, args.episodes, args.seed, args.episode_seconds
            )
        results = compare(sorted({"reference", base}), list(PRETRAINED), "usm_gym/Track-v1",
                          {**kwargs, **extra}, args.episodes, args.seed)
        episodes[key] = {result.label: result for result in results}
        for label in PRETRAINED:
            rows[key][label] = condition_row(episodes[key][label].episodes)
        shown = [episodes[key][label] for label in ("reference", base, *PRETRAINED)
                 if label in episodes[key]]
        write_figures(list({r.label: r for r in shown}.values()), out / key,
                      title=f"({key}) {name}")
    figure(rows, out / "frontier.png", agents=PRETRAINED)
    text = table(rows, agents=PRETRAINED, front_only=True)
    checks = "\n".join(goals(rows, episodes, classical, base))
    seeds = f"seeds {args.seed}-{args.seed + args.episodes - 1}"
    record = {"seed": args.seed, "episodes": args.episodes, "base": base, "results": rows,
              "agent_episodes": {key: {label: by_label[label].episodes for label in by_label}
                                 for key, by_label in episodes.items()}}
    (out / "comparison.json").write_text(json.dumps(record, indent=2) + "\n")
    body = (
        f"Held-out episodes ({args.episodes} per condition, {seeds}): mean RMS position error "
        f"and energy (thrusters + joints) per episode, the shipped agents and the classical "
        f"controllers on a condition's Pareto front (* : on it; the full list is "
        f"`docs/frontier`). `{RESIDUAL_AGENT}` sits on `{base}`. Command: "
        f"`python benchmarks/residual_comparison.py`.\n\n{text}\n\n"
        f"![The agents on the classical frontier]({(out / 'frontier.png').as_posix()})\n\n"
        f"The residual-RL issue's goals, checked on these numbers:\n\n{checks}"
    )
    print(body)
    (out / "comparison.md").write_text(f"{README_START}\n{body}\n{README_END}\n")
    if args.readme:
        rewrite_readme_block(Path(args.readme), README_START, README_END, body)
        print(f"rewrote the residual block of {args.readme}")


if __name__ == "__main__":
    np.set_printoptions(precision=3)
    main()
