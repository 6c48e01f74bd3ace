"""The residual agents' goals, checked on a comparison's numbers
(``benchmarks/residual_comparison.py``, ``benchmarks/residual_seeds.py``).

* :data:`RESIDUAL_AGENT` (:func:`goal_checks`): better than its base in every condition (and no
  still-water episode worse by more than 1 cm), not dominated by a classical controller in any
  condition, and in a current more accurate than every classical controller at less energy
  than the most accurate of them.
* :data:`MISMATCH_AGENT` and :data:`HOLD_AGENT` (:func:`mismatch_goal_checks`): on the
  mismatched plant more accurate than every classical controller at less energy than the most
  accurate of them, and in every condition better than its zero residual (on average, and no
  episode worse by more than 1 cm) and not dominated by a classical controller.
* every residual agent with holds in an endurance record (:func:`endurance_goal_checks`):
  it holds every water, and over the waters it is better than its zero residual on average
  with no water worse by more than 1 cm.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import NamedTuple

from agents.comparison import PolicyResult, episode_differences
from baselines.evaluation import BENCHMARK_CONDITIONS

CONDITIONS = BENCHMARK_CONDITIONS


RESIDUAL_AGENT = "track-residual"
"""The shipped residual agent trained on the design model's plant."""
MISMATCH_AGENT = "track-mismatch"
"""The shipped residual agent trained on plants drawn away from the design model."""
HOLD_AGENT = "hold-mismatch"
"""The shipped residual agent trained on mismatched plants on the classical controller that
holds (``stable-hydro-damped-mass-center-reach-fused-hold``)."""
RESIDUAL_AGENTS = (RESIDUAL_AGENT, MISMATCH_AGENT, HOLD_AGENT)
"""The shipped agents that sit on a classical controller (each compared with its zero
residual)."""
MISMATCH_CONDITION = "d"
"""The condition on the mismatched plant (:data:`BENCHMARK_CONDITIONS`)."""
EPISODE_BOUND_M = 0.01
"""No episode may be worse than the reference it is held to by more than this [m]."""
HELD_RMS_M, HELD_WORST_M = 0.01, 0.03
"""A water is held when the RMS error over the hold's last minute is at most ``HELD_RMS_M``
and no instant after the maneuver is beyond ``HELD_WORST_M`` [m] (issue 44's bar)."""


def water_held(summary: dict) -> bool:
    """Whether one hold of ``benchmarks/endurance.py`` (its summary) keeps the point: it did not
    diverge, its last minute's RMS error is within :data:`HELD_RMS_M` and no instant after the
    maneuver beyond :data:`HELD_WORST_M`."""
    return (not summary["diverged"] and summary["rms_last_minute_m"] <= HELD_RMS_M
            and summary["worst_after_maneuver_m"] <= HELD_WORST_M)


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
        f"worst {worst * 100:+.2f} cm", worst <= EPISODE_BOUND_M,
    ))
    checks += [_not_dominated(rows, agent, classical, key, "2") for key in CONDITIONS]
    checks.append(_most_accurate_and_cheaper(rows, agent, classical, "b", "3b", "3"))
    return checks


def mismatch_goal_checks(
    rows: dict[str, dict[str, dict]],
    zero: dict[str, dict],
    classical: Sequence[str],
    agent: str = MISMATCH_AGENT,
) -> list[GoalCheck]:
    """The goals of the agent trained on mismatched plants, checked on ``rows`` (per
    condition, label -> :func:`frontier.condition_row`) and ``zero`` (per condition, its
    episodes against its zero residual, :func:`~agents.comparison.episode_differences`):
    M1 on the mismatched plant more accurate than every classical controller at less energy
    than the most accurate of them; per condition M2 better than its zero residual on average
    with no episode worse by more than :data:`EPISODE_BOUND_M`, and M3 not dominated."""
    checks = [_most_accurate_and_cheaper(rows, agent, classical, MISMATCH_CONDITION,
                                         "M1", "M1")]
    for key, (name, _) in CONDITIONS.items():
        row = zero[key]
        checks.append(GoalCheck(
            f"M2{key}", f"M2. ({key}) {name}: better than its zero residual, no episode worse by "
            f"more than {EPISODE_BOUND_M * 100:g} cm",
            f"{row['mean_difference'] * 100:+.2f} cm on average, worst "
            f"{row['worst_difference'] * 100:+.2f} cm",
            row["mean_difference"] < 0.0 and row["worst_difference"] <= EPISODE_BOUND_M,
        ))
    checks += [_not_dominated(rows, agent, classical, key, "M3") for key in CONDITIONS]
    return checks


def _not_dominated(rows: dict[str, dict[str, dict]], agent: str, classical: Sequence[str],
                   key: str, number: str) -> GoalCheck:
    better_and_cheaper = dominating(rows[key], agent, classical)
    shown = ", ".join(f"`{label}`" for label in better_and_cheaper[:3])
    more = len(better_and_cheaper) - 3
    shown += f" and {more} more" if more > 0 else ""
    return GoalCheck(
        f"{number}{key}", f"{number}. ({key}) {CONDITIONS[key][0]}: no classical controller both "
        "more accurate and cheaper",
        f"dominated by {shown}" if better_and_cheaper else "not dominated",
        not better_and_cheaper,
    )


def _most_accurate_and_cheaper(rows: dict[str, dict[str, dict]], agent: str,
                               classical: Sequence[str], key: str, name: str,
                               number: str) -> GoalCheck:
    condition = rows[key]
    most_accurate = min(classical, key=lambda label: condition[label]["rms_position_error_m"])
    best, mine = condition[most_accurate], condition[agent]
    return GoalCheck(
        name,
        f"{number}. ({key}) more accurate than every classical controller, at less energy than "
        "the most accurate of them",
        f"{mine['rms_position_error_m'] * 100:.2f} cm at {mine['energy']:.0f} J; `{most_accurate}` "
        f"{best['rms_position_error_m'] * 100:.2f} cm at {best['energy']:.0f} J",
        mine["rms_position_error_m"] < best["rms_position_error_m"]
        and mine["energy"] < best["energy"],
    )


def endurance_goal_checks(record: dict | None, agent: str, zero_label: str) -> list[GoalCheck]:
    """Issue 44's goal 2 on an endurance record (``benchmarks/endurance.py``'s rows, label ->
    water -> summary): E1 ``agent`` holds every water (:func:`water_held`); E2, where the record
    has its zero residual's holds (``zero_label``) on the same waters, its RMS error over the
    last minute is below theirs on average with no water worse by more than
    :data:`EPISODE_BOUND_M`. None of them without the agent's holds."""
    waters = (record or {}).get("rows", {}).get(agent)
    if not waters:
        return []
    held = sum(water_held(summary) for summary in waters.values())
    checks = [GoalCheck(
        "E1", f"E1. endurance: holds every water ({record['minutes']:g} min, RMS over the last "
        f"minute at most {HELD_RMS_M * 100:g} cm, no instant beyond {HELD_WORST_M * 100:g} cm)",
        f"{held} of {len(waters)} held", held == len(waters),
    )]
    zero = record["rows"].get(zero_label)
    if zero is not None and set(zero) == set(waters):
        difference = [waters[w]["rms_last_minute_m"] - zero[w]["rms_last_minute_m"]
                      for w in waters]
        mean, worst = sum(difference) / len(difference), max(difference)
        checks.append(GoalCheck(
            "E2", "E2. endurance: better than its zero residual over the waters, none worse by "
            f"more than {EPISODE_BOUND_M * 100:g} cm",
            f"{mean * 100:+.2f} cm on average, worst {worst * 100:+.2f} cm",
            mean < 0.0 and worst <= EPISODE_BOUND_M,
        ))
    return checks
