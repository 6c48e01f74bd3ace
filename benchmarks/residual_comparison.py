"""The residual-RL comparison of the README: three conditions, four policies, held-out seeds.

Run: ``python benchmarks/residual_comparison.py [--episodes 12] [--out docs/residual]
[--readme README.md]`` (about 5 minutes on one core). Conditions, all Track-v0 with restoring
forces: (a) still water, random reachable trajectories, realistic sensor noise; (b) the same
with a random current of up to 0.2 m/s; (c) the thesis maneuver (ideal sensors, no current).
Rows: the reference policy (the thesis's controller), the shipped residual agent
(``track-residual``), PPO from scratch with the same budget (``track-scratch``) and the
traditional policy (Case 0's stationkeeping controller). Writes one table and figure per
condition, the goals of the residual-RL issue checked against the numbers, and with
``--readme`` the README block between the residual markers.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from agents.comparison import PolicyResult, compare, results_table, write_figures
from agents.training import HELD_OUT_SEED
from baselines.case_report import rewrite_readme_block
from baselines.evaluation import BENCHMARK_CONDITIONS

CONDITIONS = BENCHMARK_CONDITIONS
README_START = "<!-- residual:start (written by benchmarks/residual_comparison.py --readme) -->"
README_END = "<!-- residual:end -->"


def goals(results: dict[str, list[PolicyResult]]) -> list[str]:
    """The issue's goals, each with what was measured and whether it is met."""

    def by_label(condition: str) -> dict[str, PolicyResult]:
        return {result.label: result for result in results[condition]}

    still, current, thesis = by_label("a"), by_label("b"), by_label("c")
    reference, residual = still["reference"], still["track-residual"]
    worse = max(
        r["rms_position_error"] - b["rms_position_error"]
        for r, b in zip(residual.episodes, reference.episodes, strict=True)
    )

    def energy(result: PolicyResult) -> float:
        return result.mean("thruster_energy") + result.mean("joint_energy")

    energy_ratio = energy(residual) / energy(reference)
    drop = 1.0 - current["track-residual"].mean("rms_position_error") / current["reference"].mean(
        "rms_position_error"
    )
    thesis_rms = thesis["track-residual"].mean("rms_position_error")
    checks = [
        (
            "(a) mean RMS no worse than the reference",
            f"{residual.mean('rms_position_error') * 100:.2f} vs "
            f"{reference.mean('rms_position_error') * 100:.2f} cm",
            residual.mean("rms_position_error") <= reference.mean("rms_position_error"),
        ),
        (
            "(a) no episode worse by more than 1 cm",
            f"worst {worse * 100:+.2f} cm",
            worse <= 0.01,
        ),
        ("(a) energy at most 1.05x", f"{energy_ratio:.3f}x", energy_ratio <= 1.05),
        ("(b) mean RMS at least 50% lower", f"{drop * 100:.0f}% lower", drop >= 0.5),
        ("(c) thesis maneuver at most 2 cm RMS", f"{thesis_rms * 100:.2f} cm", thesis_rms <= 0.02),
    ]
    lines = ["| goal | measured | met |", "| --- | --- | --- |"]
    lines += [f"| {goal} | {value} | {'yes' if met else 'no'} |" for goal, value, met in checks]
    return lines


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=12)
    parser.add_argument("--seed", type=int, default=HELD_OUT_SEED)
    parser.add_argument("--out", default="docs/residual", help="folder for tables and figures")
    parser.add_argument("--readme", default=None, help="README whose residual block to rewrite")
    args = parser.parse_args()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    results, sections, record = {}, [], {}
    for key, (name, kwargs) in CONDITIONS.items():
        results[key] = compare(
            ["reference"],
            ["track-residual", "track-scratch"],
            "usm_gym/Track-v0",
            kwargs,
            args.episodes,
            args.seed,
        )
        results[key] += compare(
            ["traditional"], [], "usm_gym/Track-v0", kwargs, args.episodes, args.seed
        )
        figures = write_figures(results[key], out / key, title=f"({key}) {name}")
        table = results_table(results[key])
        print(f"\n({key}) {name}: {kwargs}\n{table}")
        links = "\n".join(f"![{key} {f.stem}]({f.as_posix()})" for f in figures)
        sections.append(f"({key}) {name}, `{kwargs}`:\n\n{table}\n\n{links}")
        record[key] = {r.label: r.episodes for r in results[key]}
    checks = "\n".join(goals(results))
    print("\n" + checks)
    (out / "comparison.json").write_text(json.dumps(record, indent=2) + "\n")
    seeds = f"seeds {args.seed}-{args.seed + args.episodes - 1}"
    body = (
        f"Held-out episodes ({args.episodes} per condition, {seeds}), means.\n\n"
        + "\n\n".join(sections)
        + f"\n\nThe residual-RL issue's goals, checked on these numbers:\n\n{checks}"
    )
    (out / "comparison.md").write_text(f"{README_START}\n{body}\n{README_END}\n")
    if args.readme:
        rewrite_readme_block(Path(args.readme), README_START, README_END, body)
        print(f"rewrote the residual block of {args.readme}")


if __name__ == "__main__":
    np.set_printoptions(precision=3)
    main()
