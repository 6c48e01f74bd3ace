"""Environment speed against bare MuJoCo: ``python benchmarks/env_speed.py [--steps N]``.

For each registered environment: env steps per second of the unwrapped env and of the
``gym.make`` one (with Gymnasium's wrappers, episode resets included), "bare steps": groups of
``frame_skip`` ``mj_step`` calls per second on the same model, and the ratio of one unwrapped
``env.step`` to one such group, in the same run.
"""

from __future__ import annotations

import argparse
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


def seconds_per_bare_step(model: mujoco.MjModel, frame_skip: int, steps: int) -> float:
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("twitch").id)
    start = time.perf_counter()
    for _ in range(steps):
        mujoco.mj_step(model, data, nstep=frame_skip)
    return (time.perf_counter() - start) / steps


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--steps", type=int, default=3000, help="env steps per measurement")
    args = parser.parse_args()
    rng = np.random.default_rng(0)
    actions = rng.uniform(-0.2, 0.2, (args.steps, 15)).astype(np.float32)
    header = ("environment", "env steps/s", "env steps/s (gym.make)", "bare steps/s", "ratio")
    print("| " + " | ".join(header) + " |\n|" + " --- |" * len(header))
    for env_id in ENVIRONMENTS:
        wrapped = gym.make(env_id)
        env = wrapped.unwrapped
        # best of three interleaved runs, so that both sides see the same machine state
        runs = [
            (
                seconds_per_bare_step(env.model, env.frame_skip, args.steps),
                seconds_per_step(env, actions),
                seconds_per_step(wrapped, actions),
            )
            for _ in range(3)
        ]
        bare, unwrapped, made = np.min(runs, axis=0)
        print(
            f"| {env_id} | {1 / unwrapped:,.0f} | {1 / made:,.0f} | {1 / bare:,.0f} | "
            f"{unwrapped / bare:.2f} |"
        )


if __name__ == "__main__":
    main()
