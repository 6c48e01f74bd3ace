"""The residual agent's goals, checked on a comparison's numbers: better than its base in every
condition (and no still-water episode worse by more than 1 cm), not dominated by a classical
controller in any condition, and in a current more accurate than every classical controller at
less energy than the most accurate of them (``benchmarks/residual_comparison.py``,
``benchmarks/residual_seeds.py``)."""

from __future__ import annotations

from collections.abc import Sequence
from typing import NamedTuple

from agents.comparison import PolicyResult, episode_differences
from baselines.evaluation import BENCHMARK_CONDITIONS

CONDITIONS = BENCHMARK_CONDITIONS


RESIDUAL_AGENT = "track-residual"


def dominating(rows: dict[str, dict], label: str, classical: Sequence[str]) -> list[str]:
    """The classical controllers with both a lower mean RMS error and a lower mean energy."""
    mine = rows[label]
    return [
        other for other in classical
        if rows[other]["rms_position_error_m"] < mine["rms_position_error_m"]
        and rows[other]["energy"] < mine["energy"]
    ]


def goal_table(checks: Sequence[GoalCheck]) -> list[str]:
    """The goals as Markdown table lines: each goal, what was measured and whether it is met
    (:func:`goal_checks`)."""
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
        better = mine["rms_position_error_m"] < theirs["rms_position_error_m"]
        checks.append(GoalCheck(
            f"1{key}", f"1. ({key}) {name}: mean RMS below its base `{base}`",
            f"{mine['rms_position_error_m'] * 100:.2f} vs "
            f"{theirs['rms_position_error_m'] * 100:.2f} cm",
            better,
        ))
    worst = episode_differences(episodes["a"][agent], episodes["a"][base])["worst_difference"]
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
    most_accurate = min(classical, key=lambda label: current[label]["rms_position_error_m"])
    best = current[most_accurate]
    mine = current[agent]
    checks.append(GoalCheck(
        "3b", "3. (b) more accurate than every classical controller, at less energy than the most "
        "accurate of them",
        f"{mine['rms_position_error_m'] * 100:.2f} cm at {mine['energy']:.0f} J; `{most_accurate}` "
        f"{best['rms_position_error_m'] * 100:.2f} cm at {best['energy']:.0f} J",
        mine["rms_position_error_m"] < best["rms_position_error_m"]
        and mine["energy"] < best["energy"],
    ))
    return checks
