"""Residual policies: a learned correction on top of a classical controller (a Gymnasium wrapper).

The agent's action is a residual r in [-1, 1]^k on k of the 15 action components (by default
the 7 thrusters); the environment receives ``clip(base + residual_scale * r, -1, 1)`` there and
the base action elsewhere, with ``base`` the base policy's action for the raw
observation of the wrapped environment. So observation normalisation applied *outside* this
wrapper (VecNormalize, NormalizeObservation) never reaches the base policy, and a zero residual
reproduces the base policy bit for bit.
"""

from __future__ import annotations

import inspect
from collections.abc import Mapping
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from baselines import ReferencePolicy
from usm_gym.validation import as_bool, as_choice, as_finite_number

RESIDUAL_ACTIONS = {"all": slice(0, 15), "thrusters": slice(8, 15), "joints": slice(0, 8)}
"""Which components of the action the residual changes."""

RESIDUAL_DEFAULTS = {
    "residual_scale": 0.5,
    "residual_weight": 0.05,
    "observe_base_action": True,
    "residual_actions": "thrusters",
}
"""Residual kwargs of :func:`make_track_residual` and their defaults."""

TRACK_RESIDUAL_DEFAULTS = {
    "trajectory": "random",
    "hydrostatics": True,
    "sensor_noise": "realistic",
    "current": "random",
    "max_current_speed": 0.2,
    "still_water_probability": 0.3,
}
"""Track-v0 kwargs that ``usm_gym/TrackResidual-v0`` sets differently: the training conditions
(random reachable trajectories, restoring forces, realistic sensor noise, and in 70 % of the
episodes a horizontal current of 0-0.2 m/s, in 30 % still water)."""


class ResidualWrapper(gym.Wrapper):
    """Act as ``clip(base + residual_scale * residual, -1, 1)``.

    Args:
        env: a usm-gym environment, with its raw observations (no observation wrapper).
        base_policy: an SB3-style policy acting on ``env``'s observations, with ``reset()``;
            the thesis's :class:`~baselines.ReferencePolicy` on ``env`` when None.
        residual_scale: largest change of each action component the residual can make.
        residual_weight: the reward gets ``-residual_weight * |r|^2`` (term ``"residual"`` in
            ``info["reward_terms"]``), so that the agent leaves alone what needs no fixing.
        observe_base_action: append the base action (15,) to the observation.
        residual_actions: "thrusters" (the residual's 7 components change the thrusts only),
            "joints" (8) or "all" (15): what the residual may change.

    ``info`` gains ``base_action``, ``residual_action`` (the agent's r, clipped to [-1, 1]) and
    ``applied_action`` (what the environment received).
    """

    def __init__(
        self,
        env: gym.Env,
        base_policy: Any = None,
        residual_scale: float = RESIDUAL_DEFAULTS["residual_scale"],
        residual_weight: float = RESIDUAL_DEFAULTS["residual_weight"],
        observe_base_action: bool = RESIDUAL_DEFAULTS["observe_base_action"],
        residual_actions: str = RESIDUAL_DEFAULTS["residual_actions"],
    ) -> None:
        super().__init__(env)
        self.residual_actions = as_choice(
            residual_actions, "residual_actions", tuple(RESIDUAL_ACTIONS)
        )
        self._residual_part = RESIDUAL_ACTIONS[residual_actions]
        self.base_policy = ReferencePolicy(env) if base_policy is None else base_policy
        self.residual_scale = as_finite_number(
            residual_scale, "residual_scale", minimum=0.0, maximum=2.0
        )
        self.residual_weight = as_finite_number(residual_weight, "residual_weight", minimum=0.0)
        self.observe_base_action = as_bool(observe_base_action, "observe_base_action")
        inner = env.action_space
        part = self._residual_part
        self.action_space = spaces.Box(-1.0, 1.0, (part.stop - part.start,), np.float32)
        if self.observe_base_action:
            low = np.concatenate([env.observation_space.low, inner.low])
            high = np.concatenate([env.observation_space.high, inner.high])
            self.observation_space = spaces.Box(low, high, dtype=np.float32)
        self._base_action = np.zeros(inner.shape, dtype=np.float32)

    def reset(self, *, seed: int | None = None, options: Mapping | None = None):
        observation, info = self.env.reset(seed=seed, options=options)
        self.base_policy.reset()
        self._base_action = self._base(observation, episode_start=True)
        return self._observe(observation), info

    def step(self, residual: np.ndarray):
        residual = np.asarray(residual, dtype=np.float32)
        if residual.shape != self.action_space.shape or not np.isfinite(residual).all():
            raise ValueError(
                f"residual must be a finite array of shape {self.action_space.shape}, "
                f"got {residual!r}"
            )
        residual = np.clip(residual, -1.0, 1.0)
        base = self._base_action
        action = base.copy()
        part = self._residual_part
        action[part] = np.clip(base[part] + np.float32(self.residual_scale) * residual, -1.0, 1.0)
        observation, reward, terminated, truncated, info = self.env.step(action)
        penalty = -self.residual_weight * float(residual @ residual)
        info = {
            **info,
            "base_action": base,
            "residual_action": residual,
            "applied_action": action,
            "reward_terms": {**info.get("reward_terms", {}), "residual": penalty},
            "reward_residual": penalty,
        }
        self._base_action = self._base(observation, episode_start=False)
        return self._observe(observation), reward + penalty, terminated, truncated, info

    def _base(self, observation: np.ndarray, episode_start: bool) -> np.ndarray:
        action, _ = self.base_policy.predict(observation, episode_start=np.array([episode_start]))
        return np.asarray(action, dtype=np.float32)

    def _observe(self, observation: np.ndarray) -> np.ndarray:
        if not self.observe_base_action:
            return observation
        return np.concatenate([observation, self._base_action]).astype(np.float32)


def make_track_residual(**kwargs: Any) -> ResidualWrapper:
    """``usm_gym/TrackResidual-v0``: Track-v0 under the reference policy plus a residual.

    Takes every Track-v0 kwarg (defaults: :data:`TRACK_RESIDUAL_DEFAULTS`, the training
    conditions) and the residual's (:data:`RESIDUAL_DEFAULTS`); ``reference_policy_kwargs``
    (a dict) go to :class:`~baselines.ReferencePolicy`. With ``hydrodynamics=False`` and no
    ``current`` given, the default current is dropped (a current needs the water's forces).
    """
    from usm_gym.envs import TrackEnv

    residual = {key: kwargs.pop(key) for key in list(kwargs) if key in RESIDUAL_DEFAULTS}
    policy_kwargs = kwargs.pop("reference_policy_kwargs", None)
    if policy_kwargs is None:
        policy_kwargs = {}
    if not isinstance(policy_kwargs, Mapping):
        raise ValueError(f"reference_policy_kwargs must be a dict, got {policy_kwargs!r}")
    valid = [name for name in inspect.signature(ReferencePolicy).parameters if name != "env"]
    unknown = sorted(set(policy_kwargs) - set(valid))
    if unknown:
        raise ValueError(f"unknown reference_policy_kwargs {unknown}; valid: {valid}")
    defaults = dict(TRACK_RESIDUAL_DEFAULTS)
    if kwargs.get("hydrodynamics") is False and "current" not in kwargs:
        defaults["current"] = None
    env = TrackEnv(**{**defaults, **kwargs})
    return ResidualWrapper(env, ReferencePolicy(env, **policy_kwargs), **residual)
