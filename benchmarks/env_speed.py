"""Environment speed against bare MuJoCo: ``python benchmarks/env_speed.py [--steps N]``.

For each registered environment: env steps per second of the unwrapped env and of the
``gym.make`` one (with Gymnasium's wrappers, episode resets included), "bare steps": groups of
``frame_skip`` ``mj_step`` calls per second on the same model, and the ratio of one unwrapped
``env.step`` to one such group, in the same run.
"""

from __future__ import annotations

import argparse
import copy
import time

import gymnasium as gym
import mujoco
import numpy as np

import usm_gym  # noqa: F401  (registers the environments)
from usm_gym.registration import ENVIRONMENTS


def seconds_per_step(env: gym.Env, actions: np.ndarray) -> float:
    env.reset(seed=0)
    start = time.perf_counter()
    for action in actions:
        _, _, terminated, truncated, _ = env.step(action)
        if terminated or truncated:
            env.reset()
    return (time.perf_counter() - start) / len(actions)


def seconds_per_bare_step(env, steps: int) -> float:
    """``frame_skip`` bare ``mj_step`` calls from a copy of the env's current state."""
    model, frame_skip = env.model, env.frame_skip
    data = copy.copy(env.data)
    start = time.perf_counter()
    for _ in range(steps):
        mujoco.mj_step(model, data, nstep=frame_skip)
    return (time.perf_counter() - start) / steps


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--steps", type=int, default=2000, help="env steps per measurement")
    args = parser.parse_args()
    rng = np.random.default_rng(0)
    actions = rng.uniform(-0.2, 0.2, (args.steps, 15)).astype(np.float32)
    header = ("environment", "env steps/s", "env steps/s (gym.make)", "bare steps/s", "ratio")
    print("| " + " | ".join(header) + " |\n|" + " --- |" * len(header))
    for env_id in ENVIRONMENTS:
        wrapped = gym.make(env_id)
        env = wrapped.unwrapped
        # five interleaved runs, medians, so that both sides see the same machine state
        runs = [
            (
                seconds_per_step(env, actions),
                seconds_per_bare_step(env, len(actions)),
                seconds_per_step(wrapped, actions),
            )
            for _ in range(5)
        ]
        unwrapped, bare, made = np.median(runs, axis=0)
        ratio = float(np.median([run[0] / run[1] for run in runs]))
        print(
            f"| {env_id} | {1 / unwrapped:,.0f} | {1 / made:,.0f} | {1 / bare:,.0f} | {ratio:.2f} |"
        )


if __name__ == "__main__":
    main()
