"""Endurance: the thesis maneuver's last point held for minutes to an hour, in a current.

Still water and constant currents from eight headings, realistic sensors.

Run: ``python benchmarks/endurance.py [--minutes 10] [--speed 0.2] [--headings 8]
[--policies NAME ...] [--agents NAME_OR_RUN ...] [--checkpoint best] [--seed 20000]
[--workers 2] [--out docs/endurance]`` (a run folder holds its ``best`` model, the one its
validation chose, unless ``--checkpoint final``). An hour
(``--minutes 60``) costs about 2.5 minutes of one core per controller and current; ten
minutes about 25 s. Every controller runs the same episodes: Track-v1 with
``trajectory="thesis"`` (the reference ends at 7 s and then holds its last point),
``sensor_noise="realistic"`` and ``current`` = U (cos h, sin h, 0) in F_I, h the heading from
the robot's axis at the start (0 deg: the current flows from the base towards the
end-effector; 180 deg: it carries the robot back from the end-effector towards the base), one
seed a condition (the sensors' noise), the same seed for every controller.

Per controller and condition the table gives the RMS position error over the last minute,
the worst instant after the maneuver (t >= 8 s), the joint-limit saturations (servo
setpoints clipped at a limit) over the whole hold and over its last half (saturations that
stop growing leave the second at zero), and the energy per minute (thrusters and joints) over
the last half. The figure draws the error against time, the largest error of every 10 s, one
panel per controller. Writes ``endurance.md``, ``endurance.json`` and ``endurance.png`` to
``--out``.
"""

from __future__ import annotations

import argparse
import json
import math
import shlex
import sys
from collections.abc import Sequence
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import NamedTuple

import gymnasium as gym
import numpy as np

import usm_gym  # noqa: F401  (registers the environments)
from agents.comparison import (
    ZERO_RESIDUAL,
    agent_on_condition,
    condition_kwargs,
    load_agent_or_zero,
)
from agents.pretrained import CHECKPOINTS, PRETRAINED
from agents.training import HELD_OUT_SEED
from baselines.policies import NAMED_POLICIES, make_named_policy

POLICIES = (
    "stable-hydro-damped-mass-center-reach-fused-hold",
    "stable-hydro-damped-mass-center-reach-fused",
    "stable-hydro-quasi-static-mass-center-reach-fused",
    "stable-hydro-damped-station",
    "traditional",
    "reference",
)
"""The frontier's most accurate named controllers in a current (the second and third), the
first made to hold (the attitude hold, a wider integral clamp, joint centering), base
stationkeeping on the damped arm, the thesis's Case 0 and its full controller."""
MANEUVER_END = 8.0
"""[s]: the worst instant is taken after this (the thesis maneuver's reference ends at 7 s)."""
WINDOW = 10.0
"""[s]: the figure draws the largest error of each window of this length."""


class Condition(NamedTuple):
    """A hold's water: ``label``, the current (3,) [m/s] in F_I or None, its seed."""

    label: str
    current: tuple[float, float, float] | None
    seed: int


def conditions(speed: float, headings: int, seed: int) -> list[Condition]:
    """Still water, then a current of ``speed`` [m/s] from ``headings`` headings evenly spaced
    from the robot's axis (0 deg: along it, base towards end-effector), seeds from ``seed``."""
    if not (math.isfinite(speed) and 0.0 < speed <= 3.0):
        raise ValueError(f"--speed must be in (0, 3] m/s, got {speed}")
    if headings < 1:
        raise ValueError(f"--headings must be at least 1, got {headings}")
    rows = [Condition("still water", None, seed)]
    for k in range(headings):
        degrees = 360.0 * k / headings
        angle = math.radians(degrees)
        current = (speed * math.cos(angle), speed * math.sin(angle), 0.0)
        rows.append(Condition(f"{speed:g} m/s at {degrees:g} deg", current, seed + 1 + k))
    return rows


def hold(name: str, condition: Condition, minutes: float, overrides: dict | None = None,
         checkpoint: str = "best") -> dict:
    """One episode of the named controller ``name`` (with ``overrides``, its class's kwargs, on
    top of the named settings) or of the agent ``name`` (a shipped name or a run folder, its
    ``checkpoint``: "best" or "final"; with :data:`~agents.comparison.ZERO_RESIDUAL` appended,
    its zero residual) on its own env: its summary (see the module) and the error's largest
    value per :data:`WINDOW` [m]."""
    kwargs = {"trajectory": "thesis", "sensor_noise": "realistic", "current": condition.current,
              "episode_seconds": 60.0 * minutes}
    if name in NAMED_POLICIES:
        env = gym.make("usm_gym/Track-v1", **kwargs)
        policy = make_named_policy(name, env, **(overrides or {}))
    else:
        env, policy, _ = agent_on_condition(name, load_agent_or_zero(name, checkpoint),
                                            condition_kwargs(kwargs))
    observation, info = env.reset(seed=condition.seed)
    policy.reset()
    dt = env.unwrapped.dt
    steps = round(env.unwrapped.episode_seconds / dt)
    errors = np.full(steps, np.nan)
    energy = np.zeros(steps)
    saturations = np.zeros(steps)
    for k in range(steps):
        action, _ = policy.predict(observation, episode_start=np.array([k == 0]))
        observation, _, terminated, truncated, info = env.step(action)
        errors[k] = np.linalg.norm(info["position_error"])
        energy[k] = info["thruster_energy"] + info["joint_energy"]
        saturations[k] = info["joint_limit_saturations"]
        if terminated or truncated:
            break
    env.close()
    return summarize(errors, energy, saturations, dt, k + 1, terminated)


def summarize(errors: np.ndarray, energy: np.ndarray, saturations: np.ndarray, dt: float,
              done: int, diverged: bool) -> dict:
    """The summary of one hold from its per-step error [m], cumulative energy [J] and
    saturations, ``done`` steps of ``dt`` [s] run."""
    steps = len(errors)
    minute, half = min(steps, round(60.0 / dt)), steps // 2
    after = round(MANEUVER_END / dt)
    window = round(WINDOW / dt)
    last_half_energy = energy[-1] - energy[half - 1] if half else energy[-1]
    padded = np.nan_to_num(errors, nan=np.inf)
    return {
        "diverged": bool(diverged and done < steps),
        "rms_last_minute_m": float(np.sqrt(np.mean(errors[-minute:] ** 2))),
        "worst_after_maneuver_m": float(padded[after:].max()),
        "saturations": int(saturations[done - 1]),
        "saturations_last_half": int(saturations[done - 1] - saturations[half - 1]),
        "energy_per_minute_j": float(last_half_energy / ((steps - half) * dt / 60.0)),
        "window_max_m": [float(padded[i:i + window].max()) for i in range(0, steps, window)],
    }


def table(record: dict) -> str:
    """Markdown: a row per controller and condition."""
    header = ("controller", "water", "RMS last minute", "worst after the maneuver",
              "saturations (last half)", "energy per minute")
    lines = ["| " + " | ".join(header) + " |", "|" + " --- |" * len(header)]
    for name, rows in record["rows"].items():
        for label, row in rows.items():
            worst = row["worst_after_maneuver_m"]
            lines.append("| " + " | ".join([
                f"`{name}`", label, centimetres(row["rms_last_minute_m"]),
                centimetres(worst) + (" (diverged)" if row["diverged"] else ""),
                f"{row['saturations']:,} ({row['saturations_last_half']:,})",
                f"{row['energy_per_minute_j']:,.0f} J",
            ]) + " |")
    return "\n".join(lines)


def centimetres(value: float) -> str:
    """A length [m] in cm, or "diverged" where it is not finite."""
    return f"{value * 100:.2f} cm" if math.isfinite(value) else "diverged"


def figure(record: dict, path: Path) -> None:
    """The error's largest value per window against time, a panel per controller, a line per
    condition, log scale."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = list(record["rows"])
    columns = min(3, len(names))
    rows = math.ceil(len(names) / columns)
    fig, axes = plt.subplots(rows, columns, figsize=(4.2 * columns, 3.2 * rows), sharex=True,
                             sharey=True, squeeze=False)
    for ax, name in zip(axes.flat, names, strict=False):
        for label, row in record["rows"][name].items():
            values = np.array(row["window_max_m"]) * 100
            minutes = (np.arange(len(values)) + 1) * WINDOW / 60.0
            ax.plot(minutes, values, lw=1.0, label=label,
                    color="k" if row is record["rows"][name].get("still water") else None)
        ax.set_yscale("log")
        ax.set_title(name, fontsize=8)
        ax.axhline(1.0, color="0.6", lw=0.6, ls="--")
        ax.axhline(3.0, color="0.6", lw=0.6, ls=":")
    for ax in axes.flat[len(names):]:
        ax.set_visible(False)
    for ax in axes[-1]:
        ax.set_xlabel("time [min]")
    for ax in axes[:, 0]:
        ax.set_ylabel(f"largest error per {WINDOW:g} s [cm]")
    axes.flat[0].legend(fontsize=6)
    fig.suptitle(f"Holding the thesis maneuver's last point, {record['minutes']:g} min, "
                 "realistic sensors", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _hold(task: tuple[str, Condition, float, dict, str]) -> tuple[str, str, dict]:
    name, condition, minutes, overrides, checkpoint = task
    return name, condition.label, hold(name, condition, minutes, overrides, checkpoint)


def main(argv: Sequence[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--minutes", type=float, default=10.0,
                        help="length of each hold, 1-60 (default: %(default)s)")
    parser.add_argument("--speed", type=float, default=0.2,
                        help="the current [m/s] (default: %(default)s)")
    parser.add_argument("--headings", type=int, default=8,
                        help="current headings, evenly spaced (default: %(default)s)")
    parser.add_argument("--policies", nargs="*", default=list(POLICIES),
                        choices=sorted(NAMED_POLICIES), metavar="NAME",
                        help="named classical controllers (usm-gym controllers lists them; "
                        "default: the frontier's most accurate, the hold, stationkeeping, "
                        "the thesis's)")
    parser.add_argument("--agents", nargs="*", default=[], metavar="NAME_OR_RUN",
                        help=f"shipped agents or run folders (NAME{ZERO_RESIDUAL}: its zero "
                        "residual)")
    parser.add_argument("--checkpoint", choices=CHECKPOINTS, default="best",
                        help="a run folder's model: best (best_model.zip, as "
                        "benchmarks/residual_seeds.py judges it; default) or final (model.zip)")
    parser.add_argument("--seed", type=int, default=HELD_OUT_SEED, help="first seed")
    parser.add_argument("--workers", type=int, default=2,
                        help="processes (default: %(default)s)")
    parser.add_argument("--out", default="docs/endurance",
                        help="folder for endurance.md, .json and .png (default: %(default)s)")
    parser.add_argument("--overrides", type=json.loads, default={},
                        help="JSON kwargs on top of every named controller's settings, e.g. "
                        "'{\"thrusters\": {\"mass_center\": {\"ko\": 100}}}'")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    raw = list(sys.argv[1:] if argv is None else argv)
    args = parser.parse_args(raw)
    if not (math.isfinite(args.minutes) and 1.0 <= args.minutes <= 60.0):
        parser.error(f"--minutes must be in [1, 60], got {args.minutes}")
    if args.workers < 1:
        parser.error(f"--workers must be at least 1, got {args.workers}")
    try:
        waters = conditions(args.speed, args.headings, args.seed)
    except ValueError as error:
        parser.error(str(error))
    from tqdm import tqdm

    if not isinstance(args.overrides, dict):
        parser.error(f"--overrides must be a JSON object, got {args.overrides!r}")
    for name in args.agents:
        try:
            load_agent_or_zero(name, args.checkpoint)
        except (FileNotFoundError, ValueError) as error:
            parser.error(f"--agents {name}: {error}")
    names = [*args.policies, *args.agents]
    runs = [name for name in args.agents if name.removesuffix(ZERO_RESIDUAL) not in PRETRAINED]
    tasks = [(name, water, args.minutes, args.overrides if name in NAMED_POLICIES else {},
              args.checkpoint) for name in names for water in waters]
    rows: dict[str, dict[str, dict]] = {name: {} for name in names}
    with ProcessPoolExecutor(args.workers) as pool:
        done = tqdm(pool.map(_hold, tasks), total=len(tasks), desc="holds",
                    disable=args.no_progress)
        for name, label, summary in done:
            rows[name][label] = summary
    record = {"minutes": args.minutes, "speed": args.speed, "headings": args.headings,
              "seed": args.seed, "overrides": args.overrides, "checkpoint": args.checkpoint,
              "rows": rows}
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    summary = (
        f"The thesis maneuver, then its last point held: {args.minutes:g} min per hold, "
        f"realistic sensors, still water and a {args.speed:g} m/s current from "
        f"{args.headings} headings (0 deg: along the robot's axis, from the base towards the "
        f"end-effector), seeds {args.seed}-{args.seed + args.headings}"
        + (f", every controller with {json.dumps(args.overrides)}" if args.overrides else "")
        + (f", run folders' {args.checkpoint} model" if runs else "")
        + f". Command: `{shlex.join(['python', 'benchmarks/endurance.py', *raw])}`."
    )
    text = table(record)
    (out / "endurance.md").write_text(f"{summary}\n\n{text}\n")
    (out / "endurance.json").write_text(json.dumps(record, indent=1) + "\n")
    figure(record, out / "endurance.png")
    print(f"{summary}\n\n{text}")


if __name__ == "__main__":
    main()
