"""Where a current costs accuracy: the RMS position error by the current's direction relative
to the robot's axis, classical controllers and agents side by side.

Run: ``python benchmarks/current_heading.py [--episodes 48] [--seed 20000] [--out docs/current]
[--policies NAME ...] [--agents NAME_OR_RUN ...]`` (about 2 minutes for the defaults). Every
policy runs the same seeded episodes of the comparison's random current (condition (b) of
:data:`baselines.evaluation.BENCHMARK_CONDITIONS`); each episode's current is classed by its
component along the robot's axis at the start (the base's x axis, from the base towards the
end-effector, in the horizontal plane): toward the base (below -:data:`AXIAL_THRESHOLD`: it
carries the robot back, from the end-effector towards the base), across, or toward the
end-effector. Per class the table gives each policy's mean RMS error, and for the currents
toward the base the error split into its component along the axis and the rest.

Why the direction matters: the random trajectories (:func:`usm_gym.trajectories.
random_reachable_trajectory`) move the joints at most 0.25 rad per segment from the straight
start, so the arm stays nearly straight, and no configuration puts the end-effector farther
from the centre of mass than the straight one (``tests/test_kinematics.py``). A current that
carries the robot sideways or towards the end-effector leaves the reference within the arm's
reach (it bends, or pulls its tip back); one that carries it back along its axis takes the
reference out of reach, and only thrust can bring the robot back: the reach push of
:class:`baselines.MassCenterKeeping` (``reach_kp``, the named "...-reach" controllers) pushes
along the axis on the estimated end-effector error. Writes ``heading.md``,
``heading.json`` and ``heading.png`` to ``--out``.

Held-out seeds are fine here: the script chooses nothing, it explains the comparison's
numbers (the frontier's 12 episodes are its first 12).
"""

from __future__ import annotations

import argparse
import itertools
import json
from collections.abc import Sequence
from pathlib import Path

import gymnasium as gym
import numpy as np

import usm_gym  # noqa: F401  (registers the environments)
from agents.comparison import PolicyResult, compare, condition_kwargs
from agents.training import HELD_OUT_SEED
from baselines.evaluation import BENCHMARK_CONDITIONS, Rollout, tracking_metrics
from usm_gym.spatial import quat_to_matrix

CONDITION = "b"
"""The comparison's random current."""
AXIAL_THRESHOLD = 0.03
"""[m/s]: a current whose component along the robot's axis is smaller than this either way is
counted as across the axis (about a third of the random currents each way, on held-out
seeds)."""
TOWARD_BASE, ACROSS, TOWARD_TIP = "toward the base", "across", "toward the end-effector"
CLASSES = (TOWARD_BASE, ACROSS, TOWARD_TIP)
"""The episodes' classes by the current's component along the axis: below -threshold (it
carries the robot back, from the end-effector towards the base), within it, above it."""
POLICIES = (
    "stable-hydro-quasi-static-soft-mass-center",
    "stable-hydro-quasi-static-mass-center",
    "stable-hydro-damped-mass-center",
    "stable-hydro-damped-station",
    "stable-hydro-quasi-static-soft-mass-center-reach",
    "stable-hydro-damped-mass-center-reach",
    "stable-hydro-quasi-static-soft-mass-center-reach-fused",
    "stable-hydro-damped-mass-center-reach-fused",
)
"""The default classical rows: the ladder of an agent shipped before (no reach push), the
frontier's most accurate named controllers in a current without the push, two with it (the
first rung of the agent shipped before), and the same two on the fused end-effector fix (the
shipped agent's first rung among them)."""
AGENTS = ("track-residual",)
MARKERS = "osD^v<>Xph"
"""The figure's markers, reused in turn when there are more rows (every row is drawn)."""
ERRORS = ("rms_position_error_m", "axial_rms_error", "across_rms_error")


def start_axis(record: Rollout) -> np.ndarray:
    """(3,) unit vector in F_I: the base's x axis at the episode's start, in the horizontal
    plane (from the base towards the end-effector of the straight robot)."""
    axis = quat_to_matrix(record.base_quat[0])[:, 0].copy()
    axis[2] = 0.0
    norm = np.linalg.norm(axis)
    if norm < 1e-9:
        raise ValueError("the base's x axis is vertical at the start: no horizontal axis")
    return axis / norm


def axial_current(current: np.ndarray, axis: np.ndarray) -> float:
    """The component [m/s] of the horizontal part of ``current`` (3,) [m/s] along ``axis``
    (3,), a horizontal unit vector, both in F_I: negative for a current that carries the robot
    back along its axis, from the end-effector towards the base."""
    return float(current[0] * axis[0] + current[1] * axis[1])


def current_class(axial: float) -> str:
    """The name of the :data:`CLASSES` entry that holds ``axial`` [m/s] (a bound between two
    belongs to the middle one)."""
    if not np.isfinite(axial):
        raise ValueError(f"the axial current must be finite, got {axial}")
    if axial < -AXIAL_THRESHOLD:
        return TOWARD_BASE
    return ACROSS if axial <= AXIAL_THRESHOLD else TOWARD_TIP


def heading_metrics(record: Rollout) -> dict[str, float]:
    """:func:`~baselines.evaluation.tracking_metrics` plus the RMS of the position error's
    component along :func:`start_axis` (``axial_rms_error``) and of the rest
    (``across_rms_error``) [m], whose squares add up to the RMS error's, and the axis's
    heading atan2(a_y, a_x) in F_I (``axis_heading`` [rad])."""
    axis = start_axis(record)
    error = record.position_error
    along = error @ axis
    rest = error - np.outer(along, axis)
    return {
        **tracking_metrics(record),
        "axial_rms_error": float(np.sqrt(np.mean(along**2))),
        "across_rms_error": float(np.sqrt(np.mean(np.sum(rest**2, axis=1)))),
        "axis_heading": float(np.arctan2(axis[1], axis[0])),
    }


def episode_currents(seed: int, episodes: int) -> np.ndarray:
    """(episodes, 3) the current [m/s] in F_I that each seeded episode of the condition
    draws."""
    env = gym.make("usm_gym/Track-v1", **condition_kwargs(BENCHMARK_CONDITIONS[CONDITION][1]))
    currents = []
    for k in range(episodes):
        env.reset(seed=seed + k)
        currents.append(env.unwrapped.current.copy())
    env.close()
    return np.array(currents)


def heading_rows(results: Sequence[PolicyResult], currents: np.ndarray) -> dict:
    """Per policy: its episodes' axial currents [m/s], classes, RMS errors and their axial
    and across parts [m], energies [J]; per class the number of episodes and the mean of each
    error; and the share of the policy's summed RMS error in the episodes carried toward the
    base."""
    rows = {}
    for result in results:
        episodes = result.episodes
        axial = [axial_current(current, heading_axis(m["axis_heading"]))
                 for m, current in zip(episodes, currents, strict=True)]
        classes = [current_class(value) for value in axial]
        errors = {key: [m[key] for m in episodes] for key in ERRORS}
        by_class = {}
        for name in CLASSES:
            chosen = [k for k, c in enumerate(classes) if c == name]
            by_class[name] = {"episodes": len(chosen), **{
                key: float(np.mean([values[k] for k in chosen])) if chosen else None
                for key, values in errors.items()}}
        total = sum(errors["rms_position_error_m"])
        back = sum(e for e, c in zip(errors["rms_position_error_m"], classes, strict=True)
                   if c == TOWARD_BASE)
        rows[result.label] = {
            "axial_current": axial,
            "classes": classes,
            **errors,
            "energy": [m["thruster_energy"] + m["joint_energy"] for m in episodes],
            "mean_rms_position_error_m": total / len(episodes),
            "toward_base_share": back / total,
            "by_class": by_class,
        }
    return rows


def heading_axis(heading: float) -> np.ndarray:
    """(3,) the horizontal unit vector in F_I of ``heading`` [rad] (atan2(y, x))."""
    return np.array([np.cos(heading), np.sin(heading), 0.0])


def table(rows: dict) -> str:
    """Markdown: per policy the mean RMS error over all episodes and per class, the share of
    the error in the episodes carried toward the base, and their error's axial and across
    parts."""
    counts = next(iter(rows.values()))["by_class"]
    header = ["policy", "all"]
    header += [f"{name} ({counts[name]['episodes']})" for name in CLASSES]
    header += ["share of the error toward the base", "toward the base: along the axis, across"]
    lines = ["| " + " | ".join(header) + " |", "|" + " --- |" * len(header)]
    for label, row in rows.items():
        cells = [f"`{label}`", f"{row['mean_rms_position_error_m'] * 100:.2f} cm"]
        for name in CLASSES:
            value = row["by_class"][name]["rms_position_error_m"]
            cells.append("-" if value is None else f"{value * 100:.2f} cm")
        back = row["by_class"][TOWARD_BASE]
        cells.append(f"{row['toward_base_share'] * 100:.0f} %")
        cells.append("-" if back["axial_rms_error"] is None else
                     f"{back['axial_rms_error'] * 100:.2f}, "
                     f"{back['across_rms_error'] * 100:.2f} cm")
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def figure(rows: dict, path: Path) -> None:
    """RMS error against the current's component along the axis, one marker per policy and
    episode."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7.5, 4.5))
    for (label, row), marker in zip(rows.items(), itertools.cycle(MARKERS)):
        ax.scatter(row["axial_current"], np.array(row["rms_position_error_m"]) * 100, s=22,
                   marker=marker, alpha=0.7, label=label)
    for bound in (-AXIAL_THRESHOLD, AXIAL_THRESHOLD):
        ax.axvline(bound, color="0.6", lw=0.8, ls="--")
    ax.set_yscale("log")
    ax.set_xlabel("current along the robot's axis [m/s] (< 0: from the end-effector "
                  "towards the base)")
    ax.set_ylabel("RMS position error [cm]")
    ax.set_title("Random current: the error by the current's direction")
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main(argv: Sequence[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--episodes", type=int, default=48)
    parser.add_argument("--seed", type=int, default=HELD_OUT_SEED, help="first seed")
    parser.add_argument("--out", default="docs/current", help="folder for table and figure")
    parser.add_argument("--policies", nargs="*", default=list(POLICIES))
    parser.add_argument("--agents", nargs="*", default=list(AGENTS),
                        help="shipped agents or run folders")
    args = parser.parse_args(argv)
    from tqdm import tqdm

    try:
        results = compare(args.policies, args.agents, "usm_gym/Track-v1",
                          BENCHMARK_CONDITIONS[CONDITION][1], args.episodes, args.seed,
                          progress=lambda items: tqdm(items, desc="policies"),
                          metrics=heading_metrics)
    except ValueError as error:
        parser.error(str(error))
    rows = heading_rows(results, episode_currents(args.seed, args.episodes))
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    seeds = f"seeds {args.seed}-{args.seed + args.episodes - 1}"
    bound = f"{AXIAL_THRESHOLD:g} m/s"
    summary = (
        f"Random current, {args.episodes} episodes ({seeds}): mean RMS position error by the "
        f"current's component along the robot's axis at the start, below -{bound} (toward the "
        "base: it carries the robot back, from the end-effector towards the base), within "
        f"+-{bound} (across) or above (toward the end-effector); episodes in brackets. "
        "Command: `python benchmarks/current_heading.py`."
    )
    text = table(rows)
    (out / "heading.md").write_text(f"{summary}\n\n{text}\n")
    record = {"seed": args.seed, "episodes": args.episodes, "rows": rows}
    (out / "heading.json").write_text(json.dumps(record, indent=2) + "\n")
    figure(rows, out / "heading.png")
    print(f"{summary}\n\n{text}")


if __name__ == "__main__":
    main()
