"""What limits the most accurate controllers: the sensors' noise, one group at a time.

Run: ``python benchmarks/noise_floor.py [--episodes 12] [--seed 20000] [--out docs/noise]
[--conditions a b] [--policies NAME ...]`` (about 4 minutes for the defaults on one core).
Every policy runs the comparison's seeded episodes (conditions of
:data:`baselines.evaluation.BENCHMARK_CONDITIONS`: still water and the random current, both
with the "realistic" sensors) once per sensor setting of :data:`SETTINGS`: the realistic
sensors, ideal ones, and the realistic ones without the end-effector fix's noise, without the
base fix's, or without either. The distance between the first two rows is what the sensors
cost; the rows between say which sensor it is. Writes ``noise.md``, ``noise.json`` and
``noise.png`` to ``--out``.

Why it matters: CLIK (eq. 3.29) feeds the measured end-effector position straight into the
joint rates, so the fix's noise (2 cm, every control step) drives the arm, and the error it
leaves is what a more accurate controller would have to remove. The ``...-fused`` controllers
act on the end-effector fix fused with the base's (:func:`baselines.estimation.
fused_end_effector_fix`); with ideal sensors the two fixes agree and so do the controllers.

Held-out seeds are fine here: the script chooses nothing, it explains the frontier's numbers
(its first 12 episodes are the frontier's, so the "realistic" rows are the frontier's rows).
"""

from __future__ import annotations

import argparse
import json
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from tqdm import tqdm

import usm_gym  # noqa: F401  (registers the environments)
from baselines.evaluation import BENCHMARK_CONDITIONS
from baselines.frontier_report import evaluate_condition
from baselines.policies import NAMED_POLICIES
from usm_gym.sensors import PRESETS

REALISTIC = PRESETS["realistic"]
FIXES = ("ee_pos", "base_pos")
SETTINGS: dict[str, dict[str, float]] = {
    "realistic": dict(REALISTIC),
    "no end-effector fix noise": {k: v for k, v in REALISTIC.items() if k != "ee_pos"},
    "no base fix noise": {k: v for k, v in REALISTIC.items() if k != "base_pos"},
    "neither fix's noise": {k: v for k, v in REALISTIC.items() if k not in FIXES},
    "ideal": {},
}
"""The sensor settings (``sensor_noise`` of Track-v1), in the table's order."""
POLICIES = (
    "stable-hydro-damped-mass-center-reach",
    "stable-hydro-damped-mass-center-reach-fused",
    "stable-hydro-quasi-static-soft-mass-center-reach",
    "stable-hydro-quasi-static-soft-mass-center-reach-fused",
)
"""The most accurate named controllers in a current (the damped arm's keeping) and the cheap
one the shipped agent's ladder starts from, each on the measured and on the fused fix."""
CONDITIONS = ("a", "b")
"""Still water and the random current (the thesis maneuver has ideal sensors already)."""


def measure(
    policies: Sequence[str], conditions: Sequence[str], episodes: int, seed: int,
    episode_seconds: float | None = None,
) -> dict[str, dict[str, dict[str, dict[str, float]]]]:
    """{condition: {policy: {setting: the frontier's row}}}: mean RMS error [m], thruster,
    joint and total energy [J] over ``episodes`` seeded episodes
    (:func:`frontier.evaluate_condition`)."""
    unknown = [name for name in policies if name not in NAMED_POLICIES]
    if unknown:
        raise ValueError(f"unknown policy {unknown}; valid: {list(NAMED_POLICIES)}")
    unknown = [key for key in conditions if key not in CONDITIONS]
    if unknown:
        raise ValueError(f"unknown condition {unknown}; valid: {list(CONDITIONS)}")
    if episodes < 1:
        raise ValueError(f"episodes must be >= 1, got {episodes}")
    jobs = [(key, name, setting) for key in conditions for name in policies for setting in SETTINGS]
    results: dict = {key: {name: {} for name in policies} for key in conditions}
    for key, name, setting in tqdm(jobs, desc="noise floor", unit="run"):
        kwargs = {**BENCHMARK_CONDITIONS[key][1], "sensor_noise": SETTINGS[setting]}
        results[key][name][setting] = evaluate_condition(
            NAMED_POLICIES[name].make, kwargs, episodes, seed, episode_seconds)
    return results


def table(results: dict, episodes: int, seed: int) -> str:
    """Markdown: per condition, each policy's mean RMS error and energy per sensor setting."""
    lines = [
        f"Mean over {episodes} episodes per condition (seeds {seed}-{seed + episodes - 1}): RMS "
        "position error and energy (thrusters + joints) per episode, by the sensors' noise. "
        "Command: `python benchmarks/noise_floor.py`.",
    ]
    for key, rows in results.items():
        lines += ["", f"({key}) {BENCHMARK_CONDITIONS[key][0]}", "",
                  "| policy | " + " | ".join(SETTINGS) + " |", "|" + " --- |" * (len(SETTINGS) + 1)]
        for name, cells in rows.items():
            text = [f"{c['rms_position_error_m'] * 100:.2f} cm, {c['energy']:.0f} J"
                    for c in cells.values()]
            lines.append(f"| `{name}` | " + " | ".join(text) + " |")
    return "\n".join(lines)


def figure(results: dict, path: Path) -> None:
    """Grouped bars: each policy's RMS error per sensor setting, one panel per condition."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(results), figsize=(6.5 * len(results), 4.2), squeeze=False)
    width = 0.8 / len(SETTINGS)
    for ax, (key, rows) in zip(axes[0], results.items(), strict=True):
        names = list(rows)
        for s, setting in enumerate(SETTINGS):
            errors = [rows[name][setting]["rms_position_error_m"] * 100 for name in names]
            ax.bar(np.arange(len(names)) + (s - (len(SETTINGS) - 1) / 2) * width, errors, width,
                   label=setting)
        ax.set_xticks(np.arange(len(names)))
        ax.set_xticklabels([n.replace("stable-hydro-", "").replace("mass-center", "mc")
                            for n in names], rotation=15, fontsize=8)
        ax.set_ylabel("mean RMS position error [cm]")
        ax.set_title(f"({key}) {BENCHMARK_CONDITIONS[key][0]}")
        ax.grid(axis="y", alpha=0.3)
    handles, labels = axes[0][0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="lower center", ncol=len(SETTINGS), fontsize=8)
    fig.tight_layout(rect=(0, 0.07, 1, 1))
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv: Sequence[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--episodes", type=int, default=12)
    parser.add_argument("--seed", type=int, default=20_000, help="first seed")
    parser.add_argument("--out", default="docs/noise", help="folder for table and figure")
    parser.add_argument("--conditions", nargs="+", default=list(CONDITIONS))
    parser.add_argument("--policies", nargs="+", default=list(POLICIES))
    parser.add_argument(
        "--episode-seconds", type=float, default=None, help="shorter episodes (quick checks)"
    )
    args = parser.parse_args(argv)
    try:
        results = measure(args.policies, args.conditions, args.episodes, args.seed,
                          args.episode_seconds)
    except ValueError as error:
        parser.error(str(error))
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    text = table(results, args.episodes, args.seed)
    (out / "noise.md").write_text(text + "\n")
    (out / "noise.json").write_text(json.dumps(
        {"seed": args.seed, "episodes": args.episodes, "settings": SETTINGS, "results": results},
        indent=1))
    figure(results, out / "noise.png")
    print(text)


if __name__ == "__main__":
    main()
