"""The classical frontier's evaluation and report: a controller's seeded episodes in a
condition, the condition's row, the Pareto front, the rule that chose the default gains, and
the table and the figure (``benchmarks/frontier.py``, ``benchmarks/residual_comparison.py``)."""

from __future__ import annotations

import json
from collections.abc import Callable, Sequence
from pathlib import Path

import gymnasium as gym
import numpy as np

import usm_gym  # noqa: F401  (registers the environments)
from baselines import Controller
from baselines.evaluation import DESIGN_PLANT_CONDITIONS, evaluate
from baselines.frontier_sweep import CONDITIONS, HYDRO
from baselines.policies import (
    NAMED_POLICIES,
)


def evaluate_condition(
    factory: Callable[[gym.Env], Controller],
    kwargs: dict,
    episodes: int,
    seed: int,
    episode_seconds: float | None = None,
) -> dict[str, float]:
    """Mean RMS error [m], thruster, joint and total energy [J] over seeded episodes."""
    return condition_row(episode_metrics(factory, kwargs, episodes, seed, episode_seconds))


def episode_metrics(
    factory: Callable[[gym.Env], Controller],
    kwargs: dict,
    episodes: int,
    seed: int,
    episode_seconds: float | None = None,
    wrapper: Callable[[gym.Env], gym.Env] | None = None,
) -> list[dict]:
    """:func:`baselines.evaluation.tracking_metrics` of each seeded episode (seeds ``seed``,
    ``seed + 1``, ...; :func:`baselines.evaluation.evaluate`) of the controller ``factory``
    builds on Track-v1 with ``kwargs`` (``wrapper``, if given, wraps the env the episodes run
    on; the controller is built on the plain one)."""
    extra = {} if episode_seconds is None else {"episode_seconds": episode_seconds}
    env = gym.make("usm_gym/Track-v1", **kwargs, **extra)
    policy = factory(env)
    run_env = env if wrapper is None else wrapper(env)
    metrics = evaluate(policy, run_env, episodes, seed)["episodes"]
    run_env.close()
    return metrics


def condition_row(metrics: Sequence[dict]) -> dict[str, float]:
    """The frontier's row of a condition from per-episode :func:`tracking_metrics`: mean RMS
    error [m], mean thruster, joint and total energy [J], and the number of episodes."""
    thrusters = float(np.mean([m["thruster_energy"] for m in metrics]))
    joints = float(np.mean([m["joint_energy"] for m in metrics]))
    return {
        "rms_position_error_m": float(np.mean([m["rms_position_error_m"] for m in metrics])),
        "thruster_energy": thrusters,
        "joint_energy": joints,
        "energy": thrusters + joints,
        "episodes": len(metrics),
    }


def pareto_front(points: Sequence[tuple[float, float]]) -> list[int]:
    """Indices of the points (error, energy) that no other point dominates (both no larger,
    one smaller), in order of increasing energy."""
    front = []
    for i, (error, energy) in enumerate(points):
        dominated = any(
            e <= error and j <= energy and (e < error or j < energy)
            for k, (e, j) in enumerate(points)
            if k != i
        )
        if not dominated:
            front.append(i)
    return sorted(front, key=lambda i: points[i][1])


def select_defaults(
    results: dict[str, dict[str, dict]], candidates: Sequence[str] | None = None
) -> str | None:
    """Of ``candidates`` (labels; by default the swept stationkeeping gains), the one with the
    lowest mean of the design plant's conditions' RMS errors
    (:data:`~baselines.evaluation.DESIGN_PLANT_CONDITIONS`) among those whose mean energy is at
    most the thesis controller's (``reference``): the rule that chose ``ReferencePolicy``'s
    defaults on validation seeds. None without the reference."""
    results = {key: rows for key, rows in results.items() if key in DESIGN_PLANT_CONDITIONS}
    rows = next(iter(results.values()))
    if candidates is None:
        candidates = [label for label in rows
                      if label not in NAMED_POLICIES and label.startswith("stable-station")]
    labels = [label for label in candidates if label in rows]
    if "reference" not in rows or not labels:
        return None

    def mean(label: str, key: str) -> float:
        return float(np.mean([rows[label][key] for rows in results.values()]))

    budget = mean("reference", "energy")
    affordable = [label for label in labels if mean(label, "energy") <= budget]
    return min(affordable, key=lambda label: mean(label, "rms_position_error_m"), default=None)


def table(
    results: dict[str, dict[str, dict]], agents: Sequence[str] = (), front_only: bool = False
) -> str:
    """Markdown: a row per controller, RMS error [cm] and energy [J] per condition; the
    controllers on a condition's Pareto front (of the classical controllers alone) are marked.
    ``agents`` (labels of learned policies, in bold) come first and stay off the front; with
    ``front_only`` the other rows are those on some condition's front."""
    labels = [label for label in next(iter(results.values())) if label not in agents]
    fronts = {}
    for key, rows in results.items():
        points = [(rows[label]["rms_position_error_m"], rows[label]["energy"]) for label in labels]
        fronts[key] = {labels[i] for i in pareto_front(points)}
    if front_only:
        labels = [label for label in labels if any(label in f for f in fronts.values())]
    header = ["policy" if agents else "controller"]
    header += [f"({key}) {CONDITIONS[key][0]}" for key in results]
    lines = ["| " + " | ".join(header) + " |", "|" + " --- |" * len(header)]
    for label in [*agents, *labels]:
        cells = [f"**{label}**" if label in agents else f"`{label}`"]
        for key, rows in results.items():
            row = rows[label]
            mark = " *" if label in fronts[key] else ""
            cells.append(f"{row['rms_position_error_m'] * 100:.2f} cm, {row['energy']:.0f} J{mark}")
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def figure(
    results: dict[str, dict[str, dict]], path: Path, agents: Sequence[str] = ()
) -> None:
    """RMS error against energy per condition, the classical Pareto front joined, named
    controllers labelled; the ``agents`` (labels of learned policies) as stars, outside the
    front."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.ticker import LogLocator, NullFormatter, ScalarFormatter

    figure_, axes = plt.subplots(1, len(results), figsize=(5.2 * len(results), 4.6))
    for axis, (key, rows) in zip(np.atleast_1d(axes), results.items(), strict=True):
        labels = [label for label in rows if label not in agents]
        points = [
            (rows[label]["rms_position_error_m"] * 100, rows[label]["energy"]) for label in labels
        ]
        errors, energies = zip(*points, strict=True)
        swept = [i for i, label in enumerate(labels) if label not in NAMED_POLICIES]
        named = [i for i, label in enumerate(labels) if label in NAMED_POLICIES]
        for hydro, colour, name in ((False, "0.6", "stable-station, gain sweep"),
                                    (True, "C2", "the same, hydrodynamic GJM")):
            chosen = [i for i in swept if labels[i].endswith(HYDRO) == hydro]
            axis.scatter([energies[i] for i in chosen], [errors[i] for i in chosen], c=colour,
                         s=18, alpha=0.7, label=name)
        axis.scatter([energies[i] for i in named], [errors[i] for i in named], c="C0", s=30)
        for i in named:
            axis.annotate(labels[i], (energies[i], errors[i]), fontsize=7,
                          xytext=(4, 3), textcoords="offset points")
        front = pareto_front(points)
        axis.plot([energies[i] for i in front], [errors[i] for i in front], "C3-", lw=1.2,
                  label="Pareto front")
        for number, label in enumerate(label for label in agents if label in rows):
            energy, error = rows[label]["energy"], rows[label]["rms_position_error_m"] * 100
            axis.scatter([energy], [error], marker="*", s=140, c=f"C{number + 1}", zorder=3,
                         label=label)
        axis.set(xscale="log", yscale="log", xlabel="energy per episode [J] (thrusters + joints)",
                 ylabel="mean RMS position error [cm]", title=f"({key}) {CONDITIONS[key][0]}")
        axis.grid(True, which="both", alpha=0.3)
        for ticks in (axis.xaxis, axis.yaxis):
            ticks.set_major_locator(LogLocator(base=10, subs=(1.0, 2.0, 5.0)))
            ticks.set_major_formatter(ScalarFormatter())
            ticks.set_minor_formatter(NullFormatter())
    handles, names = np.atleast_1d(axes)[0].get_legend_handles_labels()
    figure_.legend(handles, names, loc="lower center", ncol=min(len(handles), 5), fontsize=8,
                   frameon=False)
    figure_.tight_layout(rect=(0, 0.05, 1, 1))
    figure_.savefig(path, dpi=110)
    plt.close(figure_)


def recorded_episodes(record: dict) -> dict[str, int]:
    """The episodes per condition a record ran (a record of one count for all, as the
    frontier wrote before (d) had its own, read as that count in every condition)."""
    episodes = record["episodes"]
    return dict.fromkeys(CONDITIONS, episodes) if isinstance(episodes, int) else episodes


def seeds_text(seed: int, episodes: dict[str, int]) -> str:
    """``episodes`` per condition and their seeds in words: "12 episodes per condition (seeds
    20000-20011), 48 episodes in (d) (seeds 20000-20047)"."""
    counts = sorted(set(episodes.values()), key=list(episodes.values()).count, reverse=True)
    parts = []
    for count in counts:
        keys = [key for key, value in episodes.items() if value == count]
        where = "per condition" if count == counts[0] else "in " + ", ".join(
            f"({key})" for key in keys)
        noun = "episode" if count == 1 else "episodes"
        parts.append(f"{count} {noun} {where} (seeds {seed}-{seed + count - 1})")
    return ", ".join(parts)


def recorded_rows(
    path: Path, classical: Sequence[str], seed: int, episodes: dict[str, int],
    episode_seconds: float | None = None,
) -> dict[str, dict[str, dict]]:
    """The classical rows of a ``benchmarks/frontier.py`` record, refused unless it ran the same
    seeds, episodes per condition and episode length and holds every controller asked for."""
    record = json.loads(path.read_text())
    ran = (record["seed"], recorded_episodes(record), record.get("episode_seconds"))
    asked = (seed, episodes, episode_seconds)
    if ran != asked:
        raise SystemExit(f"{path} ran (seed, episodes, episode seconds) = {ran}, not {asked}")
    missing = sorted({label for label in classical for key in CONDITIONS
                      if label not in record["results"].get(key, {})})
    if missing:
        raise SystemExit(f"{path} lacks {missing}: run benchmarks/frontier.py again")
    return {key: {label: record["results"][key][label] for label in classical}
            for key in CONDITIONS}
