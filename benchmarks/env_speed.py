"""Environment speed against bare MuJoCo: ``python benchmarks/env_speed.py [--steps N]``.

For each registered environment, in interleaved rounds (medians, so that both sides see the
same machine state): env steps per second of the unwrapped env and of the ``gym.make`` one
(Gymnasium's checker wrappers on), and one unwrapped ``env.step`` over ``frame_skip`` bare
``mj_step`` calls on the same model from a copy of the same state, and over the env's own
physics without the env around it (``frame_skip`` steps of added mass, ``mj_step2``,
``mj_step1`` in one compiled call; bare ``mj_step`` has no added mass). The speed issue's goal:
at most 1.25, ahead of every Gymnasium v5 MuJoCo env. Track-v0 with ``added_mass=False`` is the
row whose physics is bare MuJoCo. Episode resets are not timed. Then the cost of the water's
inertia, a Track ``env.step`` with the default water over one with ``added_mass=False`` (the
added-mass issue's goal: at most 1.5); the steps per second of the residual env, which runs
the reference policy in every step; and the time of one ``rgb_array`` frame at the default size
(goal: well under 50 ms).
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
from usm_gym.water import AddedMass


def seconds_per_step(env: gym.Env, actions: np.ndarray) -> float:
    """Mean time of one ``env.step`` over ``actions``, from a fresh episode."""
    env.reset(seed=0)
    start = time.perf_counter()
    for action in actions:
        env.step(action)
    return (time.perf_counter() - start) / len(actions)


def seconds_per_bare_step(env, steps: int) -> float:
    """``frame_skip`` bare ``mj_step`` calls from a copy of the env's current state."""
    model, frame_skip = env.model, env.frame_skip
    data = copy.copy(env.data)
    start = time.perf_counter()
    for _ in range(steps):
        mujoco.mj_step(model, data, nstep=frame_skip)
    return (time.perf_counter() - start) / steps


def seconds_per_physics_loop(env, steps: int) -> float:
    """``frame_skip`` physics steps of the env's own loop (added mass, ``mj_step2``,
    ``mj_step1``, one compiled call) without the rest of ``env.step``, from a copy of the env's
    state: MuJoCo plus the water's inertia, which bare ``mj_step`` does not have."""
    model, frame_skip = env.model, env.frame_skip
    data = copy.copy(env.data)
    added_mass = AddedMass(model, env.water.added_mass_coefficient, model.opt.density)
    physics_steps = added_mass.compiled_steps(data)
    start = time.perf_counter()
    for _ in range(steps):
        physics_steps(frame_skip)
    return (time.perf_counter() - start) / steps


def seconds_per_frame(env_id: str, frames: int = 20) -> float:
    env = gym.make(env_id, render_mode="rgb_array")
    env.reset(seed=0)
    env.render()  # the first frame sets up the context
    start = time.perf_counter()
    for _ in range(frames):
        env.render()
    seconds = (time.perf_counter() - start) / frames
    env.close()
    return seconds


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=500, help="env steps per measurement")
    parser.add_argument("--rounds", type=int, default=7, help="interleaved rounds")
    args = parser.parse_args()
    rng = np.random.default_rng(0)
    actions = rng.uniform(-0.2, 0.2, (args.steps, 15)).astype(np.float32)
    header = (
        "environment", "env steps/s", "env steps/s (gym.make)", "over bare mj_steps",
        "over its own physics (goal <= 1.25)",
    )
    print("| " + " | ".join(header) + " |\n|" + " --- |" * len(header))
    variants = [(env_id, {}) for env_id in ENVIRONMENTS if "Residual" not in env_id]
    variants.append(("usm_gym/Track-v0", {"added_mass": False}))
    for env_id, kwargs in variants:
        wrapped = gym.make(env_id, **kwargs)
        env = wrapped.unwrapped
        physics = seconds_per_physics_loop if env.water.added_mass else seconds_per_bare_step
        runs = np.array([
            (
                seconds_per_step(env, actions),
                seconds_per_bare_step(env, len(actions)),
                physics(env, len(actions)),
                seconds_per_step(wrapped, actions),
            )
            for _ in range(args.rounds)
        ])
        unwrapped, made = np.median(runs[:, 0]), np.median(runs[:, 3])
        over_bare = np.median(runs[:, 0] / runs[:, 1])
        over_physics = np.median(runs[:, 0] / runs[:, 2])
        name = env_id + "".join(f" {key}={value}" for key, value in kwargs.items())
        print(
            f"| {name} | {1 / unwrapped:,.0f} | {1 / made:,.0f} | {over_bare:.2f} "
            f"| {over_physics:.2f} |"
        )
    water = [
        seconds_per_step(gym.make("usm_gym/Track-v0").unwrapped, actions)
        / seconds_per_step(gym.make("usm_gym/Track-v0", added_mass=False).unwrapped, actions)
        for _ in range(args.rounds)
    ]
    print(
        f"\nTrack-v0 env.step with added mass over without (goal <= 1.5): {np.median(water):.2f}"
    )
    residual = gym.make("usm_gym/TrackResidual-v0")
    residual_actions = np.zeros((args.steps, *residual.action_space.shape), dtype=np.float32)
    seconds = np.median([seconds_per_step(residual, residual_actions) for _ in range(args.rounds)])
    print(f"\nTrackResidual-v0 (the reference policy in every step): {1 / seconds:,.0f} steps/s")
    frame = seconds_per_frame("usm_gym/Track-v0")
    print(f"\none rgb_array frame, 640x480, Track-v0 camera 'track': {frame * 1e3:.1f} ms")


if __name__ == "__main__":
    main()
