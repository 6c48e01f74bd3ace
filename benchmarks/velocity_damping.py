"""The sweep that chose ``stable-hydro-damped``: end-effector velocity damping D and the base-rate
task's gain k on the arm of ``stable-hydro-no-thrusters``, thrusters off.

Run: ``python benchmarks/velocity_damping.py [--episodes 12] [--seed 10000]`` (about 10 min on
one core; ``> docs/stability/velocity_damping.md`` keeps the output). For each (D, k): the
largest closed-loop growth rate over ``benchmarks/stability.py``'s 23 hold configurations and
the mean RMS error and energy in the frontier's conditions (a)-(c), on the design plant, on
validation seeds. Picks,
among the settings with no rate above :data:`MARGIN`, the lowest mean RMS error over the three
conditions (:data:`baselines.policies.DAMPED_VELOCITY_GAIN` records the pick).
"""

from __future__ import annotations

import argparse

import numpy as np
from stability import configurations, largest

from baselines import ReferencePolicy
from baselines.evaluation import BENCHMARK_CONDITIONS, DESIGN_PLANT_CONDITIONS
from baselines.frontier_report import evaluate_condition
from baselines.policies import DAMPED_ARM
from baselines.stability import hold_env

VELOCITY_GAINS = (2.0, 3.0, 4.0, 6.0, 8.0, 10.0)
BASE_RATE_GAINS = (0.15, 0.2, 0.3, 0.5)
MARGIN = 0.01
"""Largest growth rate [1/s] a pick may have: half the +0.02/s asked of the no-thruster
controller, a margin for holds outside the 23."""
CONDITIONS = {key: BENCHMARK_CONDITIONS[key] for key in DESIGN_PLANT_CONDITIONS}
"""The frontier's conditions on the design plant, (a)-(c): the ones the pick was made on."""


def settings(velocity_gain: float, base_rate_gain: float) -> dict:
    """ReferencePolicy kwargs of the damped arm at (D, k), thrusters off."""
    return {**DAMPED_ARM, "thrusters": "none", "velocity_gain": velocity_gain,
            "stabilize_gain": base_rate_gain}


def largest_rate(env, holds: dict[str, np.ndarray], kwargs: dict) -> float:
    """The largest growth rate [1/s] over the holds."""
    return max(largest(env, q, **kwargs)[0].growth_rate for q in holds.values())


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--episodes", type=int, default=12)
    parser.add_argument("--seed", type=int, default=10_000, help="first seed (validation)")
    args = parser.parse_args()
    from tqdm import tqdm

    env, holds = hold_env(hydrostatics=True), configurations(20)
    grid = [(d, k) for d in VELOCITY_GAINS for k in BASE_RATE_GAINS]
    rows = []
    for d, k in tqdm(grid, desc="(D, k)"):
        kwargs = settings(d, k)
        results = {
            key: evaluate_condition(
                lambda e, kw=kwargs: ReferencePolicy(e, **kw), condition, args.episodes, args.seed
            )
            for key, (_, condition) in CONDITIONS.items()
        }
        rows.append((d, k, largest_rate(env, holds, kwargs), results))
    print(f"Velocity damping D and base-rate gain k, thrusters off (seeds {args.seed}-"
          f"{args.seed + args.episodes - 1}; largest rate over {len(holds)} holds):\n")
    header = "| D | k | largest rate [1/s] |"
    header += "".join(f" ({key}) {name} |" for key, (name, _) in CONDITIONS.items())
    print(header + " mean RMS [cm] |")
    print("| --- " * (4 + len(CONDITIONS)) + "|")
    scores = []
    for d, k, rate, results in rows:
        errors = [100 * r["rms_position_error_m"] for r in results.values()]
        cells = "".join(
            f" {e:.2f} cm, {r['energy']:.0f} J |" for e, r in zip(errors, results.values(),
                                                                   strict=True)
        )
        scores.append((np.mean(errors) if rate <= MARGIN else np.inf, d, k))
        print(f"| {d:g} | {k:g} | {rate:+.3f} |{cells} {np.mean(errors):.2f} |")
    best = min(scores)
    print(f"\nPick (no rate above +{MARGIN}/s, lowest mean RMS): D = {best[1]:g}, k = {best[2]:g}")


if __name__ == "__main__":
    main()
