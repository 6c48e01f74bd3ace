"""Environment speed against bare MuJoCo: ``python benchmarks/env_speed.py``.

For each registered environment, timed in turns of a few milliseconds that alternate between
the things compared (medians over the turns, so that both sides of a ratio see the same
machine state; absolute times on a shared VM swing by 2x over seconds): env
steps per second of the unwrapped env and of the ``gym.make`` one (Gymnasium's checker wrappers
on), and one unwrapped ``env.step`` over ``frame_skip`` bare ``mj_step`` calls on the same model
from a copy of the same state, and over the env's own physics without the env around it
(``frame_skip`` steps of added mass, ``mj_step2``, ``mj_step1`` in one compiled call; bare
``mj_step`` has no added mass). The speed issue's goal: at most 1.25, ahead of every Gymnasium
v5 MuJoCo env, some of which (:data:`GYMNASIUM_ENVS`) are timed the same way in the same run.
Track-v1 with ``added_mass=False`` is the row whose physics is bare MuJoCo.
Episode resets are not timed. Then the cost of the water's inertia, a Track ``env.step``
with the default water over one with ``added_mass=False`` (the added-mass issue's goal: at most
1.5); the steps per second of the residual env, which runs its base controller in every step, with
the wrench residual (allocated through B(q) each step) and the thruster residual;
and the time of one ``rgb_array`` frame at the default size (goal: well under 50 ms).
"""

from __future__ import annotations

import argparse
import copy
import time
from collections.abc import Sequence

import gymnasium as gym
import mujoco
import numpy as np

import usm_gym  # noqa: F401  (registers the environments)
from usm_gym.registration import ENVIRONMENTS
from usm_gym.water import AddedMass

EPISODE_STEPS = 500  # the timed envs restart (untimed) after this many steps
GYMNASIUM_ENVS = ("Ant-v5", "HalfCheetah-v5", "Hopper-v5", "Swimmer-v5", "Reacher-v5")
"""Gymnasium's own MuJoCo envs, timed the same way for comparison (their physics is bare)."""


class Stepper:
    """``chunk`` steps of one kind at a time, each call timed: an env's ``step``, bare
    ``mj_step`` calls or the env's own physics on a copy of its state."""

    def __init__(self, env: gym.Env, kind: str, actions: np.ndarray) -> None:
        unwrapped = env.unwrapped
        self.env, self.kind, self.actions = env, kind, actions
        self.model, self.frame_skip = unwrapped.model, unwrapped.frame_skip
        env.reset(seed=0)
        self.data = copy.copy(unwrapped.data)
        if kind == "physics":
            water = unwrapped.water
            added_mass = AddedMass(self.model, water.added_mass_coefficient, self.model.opt.density)
            self.physics_steps = added_mass.compiled_steps(self.data)
        self.taken = 0

    def seconds_per_step(self, chunk: int) -> float:
        if self.kind == "env" and self.taken + chunk > EPISODE_STEPS:
            self.env.reset(seed=0)
            self.taken = 0
        start = time.perf_counter()
        if self.kind == "env":
            for action in self.actions[self.taken : self.taken + chunk]:
                self.env.step(action)
            self.taken += chunk
        elif self.kind == "bare":
            for _ in range(chunk):
                mujoco.mj_step(self.model, self.data, nstep=self.frame_skip)
        else:
            for _ in range(chunk):
                self.physics_steps(self.frame_skip)
        return (time.perf_counter() - start) / chunk


def interleaved(steppers: Sequence[Stepper], chunks: int, chunk: int) -> np.ndarray:
    """(chunks, len(steppers)) seconds per step, the steppers taking turns chunk by chunk, so
    that every ratio compares times a few milliseconds apart."""
    return np.array([[s.seconds_per_step(chunk) for s in steppers] for _ in range(chunks)])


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


RESIDUAL_SPACES_TIMED = ("gate", "wrench", "thrusters")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--chunks", type=int, default=60, help="turns per measurement")
    parser.add_argument("--chunk", type=int, default=25, help="env steps per turn")
    args = parser.parse_args()
    rng = np.random.default_rng(0)
    header = (
        "environment", "env steps/s", "env steps/s (gym.make)", "over bare mj_steps",
        "over its own physics (goal <= 1.25)",
    )
    print("| " + " | ".join(header) + " |\n|" + " --- |" * len(header))
    variants = [(env_id, {}) for env_id in ENVIRONMENTS if "Residual" not in env_id]
    variants += [("usm_gym/Track-v1", {"added_mass": False})]
    variants += [(env_id, {}) for env_id in GYMNASIUM_ENVS]
    for env_id, kwargs in variants:
        wrapped = gym.make(env_id, **kwargs)
        env = wrapped.unwrapped
        space = env.action_space
        actions = rng.uniform(0.2 * space.low, 0.2 * space.high, (EPISODE_STEPS, *space.shape))
        actions = actions.astype(space.dtype)
        water = getattr(env, "water", None)
        own = "physics" if water is not None and water.added_mass else "bare"
        steppers = [
            Stepper(env, "env", actions),
            Stepper(env, "bare", actions),
            Stepper(env, own, actions),
            Stepper(wrapped, "env", actions),
        ]
        times = interleaved(steppers, args.chunks, args.chunk)
        unwrapped, made = np.median(times[:, 0]), np.median(times[:, 3])
        over_bare = np.median(times[:, 0] / times[:, 1])
        over_physics = np.median(times[:, 0] / times[:, 2])
        name = env_id + "".join(f" {key}={value}" for key, value in kwargs.items())
        print(
            f"| {name} | {1 / unwrapped:,.0f} | {1 / made:,.0f} | {over_bare:.2f} "
            f"| {over_physics:.2f} |"
        )
    actions = rng.uniform(-0.2, 0.2, (EPISODE_STEPS, 15)).astype(np.float32)
    water = [Stepper(gym.make("usm_gym/Track-v1", added_mass=on), "env", actions)
             for on in (True, False)]
    times = interleaved(water, args.chunks, args.chunk)
    print(
        "\nTrack-v1 env.step with added mass over without (goal <= 1.5): "
        f"{np.median(times[:, 0] / times[:, 1]):.2f}"
    )
    steppers = []
    for space in RESIDUAL_SPACES_TIMED:
        residual = gym.make("usm_gym/TrackResidual-v1", residual_space=space)
        zero = np.zeros((EPISODE_STEPS, *residual.action_space.shape), dtype=np.float32)
        steppers.append(Stepper(residual, "env", zero))
    times = interleaved(steppers, args.chunks, args.chunk)
    speeds = ", ".join(f"{space} {1 / np.median(times[:, k]):,.0f}"
                       for k, space in enumerate(RESIDUAL_SPACES_TIMED))
    ratios = ", ".join(f"{space} {np.median(times[:, k] / times[:, -1]):.2f}"
                       for k, space in enumerate(RESIDUAL_SPACES_TIMED[:-1]))
    print(
        f"\nTrackResidual-v1 (its base controller in every step), steps/s: {speeds}; "
        f"step time over the thruster residual's: {ratios}"
    )
    frame = seconds_per_frame("usm_gym/Track-v1")
    print(f"\none rgb_array frame, 640x480, Track-v1 camera 'track': {frame * 1e3:.1f} ms")


if __name__ == "__main__":
    main()
