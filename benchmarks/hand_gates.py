"""Hand-set gates on the default ladder: g = a + b l, l the horizontal length of the centre of
mass's drift from its start [m] (``observe_drift_norms``); b = 0 holds the ladder at a.

The reference points for the gate agents' model card: what a schedule of the drift alone, or a
constant gate, scores without learning.

Run: ``python benchmarks/hand_gates.py A,B [A,B ...] [--seed 10000] [--episodes 24]`` for the
training mix of ``usm_gym/TrackResidual-v0`` (mean return at its energy price, and RMS error [cm]
and energy [J] over its current and its still-water episodes), or with ``--conditions`` for the
benchmark's three conditions (12 episodes each by default). The seeds default to the validation
seeds (10000 on); held-out seeds start at 20000.
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence

import gymnasium as gym
import numpy as np

import usm_gym  # noqa: F401  (registers the environments)
from agents.comparison import condition_kwargs
from baselines.evaluation import BENCHMARK_CONDITIONS, rollout, tracking_metrics


class HandGate:
    """The residual that sets g = a + b l from the observation's drift length l (its
    second-last entry, with ``observe_drift_norms``)."""

    def __init__(self, env: gym.Env, offset: float, slope: float) -> None:
        self.residual_at_gate = env.get_wrapper_attr("residual_at_gate")
        self.offset, self.slope = offset, slope

    def predict(self, observation, state=None, episode_start=None, deterministic=True):
        gate = max(self.offset + self.slope * float(observation[-2]), 0.0)
        return np.array([self.residual_at_gate(gate)], np.float32).clip(-1.0, 1.0), state


def episodes(gate: tuple[float, float], kwargs: dict, seed: int, count: int) -> list[dict]:
    """Per episode: the metrics, energy [J] and whether a current flowed."""
    env = gym.make("usm_gym/TrackResidual-v0", observe_drift_norms=True, **kwargs)
    policy = HandGate(env, *gate)
    rows = []
    for k in range(count):
        metrics = tracking_metrics(rollout(policy, env, seed + k))
        rows.append({**metrics, "energy": metrics["thruster_energy"] + metrics["joint_energy"],
                     "current": bool(np.any(env.unwrapped.current))})
    env.close()
    return rows


def summary(rows: Sequence[dict]) -> str:
    """Mean RMS error [cm] / energy [J] of some episodes."""
    if not rows:
        return "-"
    rms = np.mean([row["rms_position_error"] for row in rows]) * 100
    return f"{rms:.2f} cm / {np.mean([row['energy'] for row in rows]):.0f} J"


def main(argv: Sequence[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("gates", nargs="+", help="A,B: g = A + B l (B = 0: constant)")
    parser.add_argument("--seed", type=int, default=10_000)
    parser.add_argument("--episodes", type=int, default=None,
                        help="24 for the training mix, 12 per condition")
    parser.add_argument("--conditions", action="store_true", help="the benchmark's three")
    args = parser.parse_args(argv)
    gates = [tuple(float(x) for x in text.split(",")) for text in args.gates]
    if any(len(gate) != 2 for gate in gates):
        parser.error("each gate is A,B")
    if args.conditions:
        count = args.episodes or 12
        print("| gate | " + " | ".join(name for name, _ in BENCHMARK_CONDITIONS.values()) + " |")
        print("|" + " --- |" * (len(BENCHMARK_CONDITIONS) + 1))
        for gate in gates:
            cells = [summary(episodes(gate, condition_kwargs(kwargs), args.seed, count))
                     for _, kwargs in BENCHMARK_CONDITIONS.values()]
            print(f"| {gate[0]} + {gate[1]} l | " + " | ".join(cells) + " |")
        return
    count = args.episodes or 24
    print("| gate | mean return | currents | still water |\n| --- | --- | --- | --- |")
    for gate in gates:
        rows = episodes(gate, {}, args.seed, count)
        ret = np.mean([row["return"] for row in rows])
        flowing = [row for row in rows if row["current"]]
        still = [row for row in rows if not row["current"]]
        print(f"| {gate[0]} + {gate[1]} l | {ret:.2f} | {summary(flowing)} ({len(flowing)}) | "
              f"{summary(still)} ({len(still)}) |")


if __name__ == "__main__":
    main()
