"""Running a policy on an environment and measuring how well it tracked (pure numpy metrics)."""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from typing import Protocol

import gymnasium as gym
import numpy as np

BENCHMARK_CONDITIONS: dict[str, tuple[str, dict]] = {
    "a": ("still water", {"trajectory": "random", "sensor_noise": "realistic", "current": None}),
    "b": (
        "random current",
        {"trajectory": "random", "sensor_noise": "realistic", "current": "random"},
    ),
    "c": ("thesis maneuver", {"trajectory": "thesis"}),
    "d": (
        "mismatched plant",
        {"trajectory": "random", "sensor_noise": "realistic", "current": "random",
         "plant_mismatch": "random"},
    ),
}
"""The comparison's four conditions, Track-v1 kwargs with restoring forces: (a) random
reachable trajectories, realistic sensor noise, still water; (b) the same in a horizontal
current of up to 0.2 m/s drawn per episode; (c) the thesis maneuver with ideal sensors; (d)
(b) on a plant drawn per episode away from the controllers' design model
(``plant_mismatch="random"``, :mod:`usm_gym.plant_mismatch`)."""
BENCHMARK_EPISODES: dict[str, int] = {"a": 12, "b": 12, "c": 12, "d": 48}
"""Held-out episodes per condition: 12, and 48 on the mismatched plant, where a controller
loses a few of the drawn plants and the mean over 12 turns on how many of them it drew."""
DESIGN_PLANT_CONDITIONS = ("a", "b", "c")
"""The conditions whose plant is the controllers' design model: the named controllers' gains
were chosen on these (validation seeds), before (d) existed."""


def benchmark_episodes(episodes: int | None = None) -> dict[str, int]:
    """Episodes per condition: :data:`BENCHMARK_EPISODES`, or ``episodes`` (>= 1) in every
    condition (quick checks)."""
    if episodes is None:
        return dict(BENCHMARK_EPISODES)
    if isinstance(episodes, bool) or not isinstance(episodes, int) or episodes < 1:
        raise ValueError(f"episodes must be an integer >= 1, got {episodes!r}")
    return dict.fromkeys(BENCHMARK_CONDITIONS, episodes)


class Policy(Protocol):
    """Anything with SB3's ``predict`` (and optionally ``reset``)."""

    def predict(self, observation, state=None, episode_start=None, deterministic=True): ...


@dataclasses.dataclass(frozen=True)
class Rollout:
    """Time series of one episode, sampled at every control step from t = 0.

    Attributes:
        times: (k,) [s].
        ee_position, reference_position: (k, 3) true end-effector and reference positions in
            F_I [m].
        ee_velocity, reference_velocity: (k, 3) [m/s].
        joint_positions: (k, 8) [rad].
        base_quat: (k, 4) true base orientation (w, x, y, z) in F_I.
        thrusts: (k, 7) commanded thrusts [N] (``info["thrusts"]``, so whatever wrapper
            changed the policy's action, zero at t = 0).
        rewards: (k,) reward of the step that led to each sample (zero at t = 0).
        thruster_energy, joint_energy: (k,) cumulative energy [J].
        joint_limit_saturations: cumulative count at the end.
        diverged: whether the simulation diverged.
        frames: rendered images at the requested ``frame_times`` (with their times).
    """

    times: np.ndarray
    ee_position: np.ndarray
    reference_position: np.ndarray
    ee_velocity: np.ndarray
    reference_velocity: np.ndarray
    joint_positions: np.ndarray
    base_quat: np.ndarray
    thrusts: np.ndarray
    rewards: np.ndarray
    thruster_energy: np.ndarray
    joint_energy: np.ndarray
    joint_limit_saturations: int
    diverged: bool
    frames: tuple[tuple[float, np.ndarray], ...] = ()

    @property
    def position_error(self) -> np.ndarray:
        """(k, 3) reference minus end-effector position [m]."""
        return self.reference_position - self.ee_position

    @property
    def velocity_error(self) -> np.ndarray:
        """(k, 3) reference minus end-effector velocity [m/s]."""
        return self.reference_velocity - self.ee_velocity


def rollout(
    policy: Policy,
    env: gym.Env,
    seed: int | None = None,
    frame_times: Sequence[float] = (),
    options: dict | None = None,
) -> Rollout:
    """Run one episode of ``policy`` on ``env`` and record it.

    The episode ends when the env terminates or truncates (after its ``episode_seconds``).
    ``frame_times`` [s] asks for ``env.render()`` images at those times (the env needs
    ``render_mode="rgb_array"``); ``options`` go to ``env.reset`` (the start pose).
    """
    unwrapped = env.unwrapped
    horizon = round(unwrapped.episode_seconds / unwrapped.dt)
    observation, info = env.reset(seed=seed, options=options)
    if hasattr(policy, "reset"):
        policy.reset()
    structure = unwrapped.observation_structure
    records, rewards = [info], [0.0]
    joints = [observation[structure["joint_pos"]]]
    pending = sorted(frame_times)
    frames = []

    def capture(time: float) -> None:
        while pending and time >= pending[0] - 1e-9:
            frames.append((pending.pop(0), env.render()))

    capture(0.0)
    episode_start = True
    for _ in range(horizon):
        action, _ = policy.predict(observation, episode_start=np.array([episode_start]))
        episode_start = False
        observation, reward, terminated, truncated, info = env.step(action)
        records.append(info)
        rewards.append(float(reward))
        joints.append(observation[structure["joint_pos"]])
        capture(info["time"])
        if terminated or truncated:
            break

    def stack(key: str) -> np.ndarray:
        return np.array([record[key] for record in records])

    return Rollout(
        times=stack("time"),
        ee_position=stack("end_effector_position"),
        reference_position=stack("reference_position"),
        ee_velocity=stack("end_effector_velocity"),
        reference_velocity=stack("reference_velocity"),
        joint_positions=np.array(joints, dtype=np.float64),
        base_quat=stack("base_quat"),
        thrusts=stack("thrusts"),
        rewards=np.array(rewards),
        thruster_energy=stack("thruster_energy"),
        joint_energy=stack("joint_energy"),
        joint_limit_saturations=int(records[-1]["joint_limit_saturations"]),
        diverged=bool(records[-1]["diverged"]),
        frames=tuple(frames),
    )


def tracking_metrics(record: Rollout) -> dict[str, float]:
    """Figures of merit of one rollout (those the thesis reports, and energy).

    * ``rms_position_error_m``: RMS over time of the position error norm [m] (Cases 5-8).
    * ``final_position_error_m``: position error norm at the last sample [m] (Cases 1-3).
    * ``max_velocity_error_m_s``: largest velocity error of any axis at any time [m/s] (Case 4).
    * ``max_thrust``: largest commanded thrust magnitude [N] (Case 0).
    * ``thruster_energy``, ``joint_energy``: energy drawn over the episode [J].
    * ``return``: the sum of the rewards.
    * ``joint_limit_saturations``: servo setpoints clipped at a joint limit (count).
    """
    error_norm = np.linalg.norm(record.position_error, axis=1)
    return {
        "rms_position_error_m": float(np.sqrt(np.mean(error_norm**2))),
        "final_position_error_m": float(error_norm[-1]),
        "max_velocity_error_m_s": float(np.abs(record.velocity_error).max()),
        "max_thrust": float(np.abs(record.thrusts).max()),
        "thruster_energy": float(record.thruster_energy[-1]),
        "joint_energy": float(record.joint_energy[-1]),
        "return": float(record.rewards.sum()),
        "joint_limit_saturations": float(record.joint_limit_saturations),
        "diverged": float(record.diverged),
    }


def evaluate(policy: Policy, env: gym.Env, episodes: int = 1, seed: int = 0) -> dict:
    """Mean :func:`tracking_metrics` over ``episodes`` seeded episodes (seeds seed, seed+1, ...).

    Returns:
        The mean of every metric, and ``"episodes"``: the per-episode metrics.
    """
    if episodes < 1:
        raise ValueError(f"episodes must be >= 1, got {episodes}")
    per_episode = [tracking_metrics(rollout(policy, env, seed + k)) for k in range(episodes)]
    means = {key: float(np.mean([m[key] for m in per_episode])) for key in per_episode[0]}
    return {**means, "episodes": per_episode}
