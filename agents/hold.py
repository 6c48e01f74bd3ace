"""Slow decisions: an action held for several control steps.

A gate between two controllers plays out over seconds (a stationkeeping integral builds, the
base drifts back), so deciding it every 20 ms with gamma 0.99 leaves the critic a 2 s horizon
of 100 near-identical decisions. ``decision_steps`` k (a ``usm_gym/TrackResidual-v1`` kwarg)
trains on the semi-MDP instead: :class:`ActionHold` repeats each action for k control steps and
returns the sum of their rewards, so one decision is k dt long and gamma discounts per decision.

Evaluation stays per control step, so that every step's error is recorded as for the classical
controllers: the env without the hold, and the agent through :class:`HeldPolicy`, which decides
at steps 0, k, 2k, ... of an episode from the observation there and repeats that action in
between: the same decisions at the same states as in training.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np

from usm_gym.validation import as_integer

MAX_DECISION_STEPS = 100
"""Longest hold [control steps] (2 s at the envs' 50 Hz)."""


def decision_steps(value: object) -> int:
    """``decision_steps``: an integer in 1-:data:`MAX_DECISION_STEPS`."""
    steps = as_integer(value, "decision_steps", minimum=1)
    if steps > MAX_DECISION_STEPS:
        raise ValueError(f"decision_steps must be <= {MAX_DECISION_STEPS}, got {steps}")
    return steps


def per_step(policy: Any, env_kwargs: dict) -> tuple[Any, dict]:
    """A trained policy and its env kwargs for evaluation on the per-step env: ``policy``
    wrapped in :class:`HeldPolicy` if ``env_kwargs`` held its decisions (``decision_steps``
    > 1), and the kwargs without ``decision_steps``."""
    kwargs = {key: value for key, value in env_kwargs.items() if key != "decision_steps"}
    steps = env_kwargs.get("decision_steps", 1)
    return (HeldPolicy(policy, steps) if steps > 1 else policy), kwargs


class ActionHold(gym.Wrapper):
    """Hold each action for ``steps`` control steps (fewer where the episode ends) and return
    the last observation, the sum of the rewards and the last step's ``info`` (with
    ``"held_steps"``, how many ran)."""

    def __init__(self, env: gym.Env, steps: int) -> None:
        super().__init__(env)
        self.steps = decision_steps(steps)

    def step(self, action: np.ndarray):
        total, held = 0.0, 0
        for _ in range(self.steps):
            observation, reward, terminated, truncated, info = self.env.step(action)
            total, held = total + float(reward), held + 1
            if terminated or truncated:
                break
        return observation, total, terminated, truncated, {**info, "held_steps": held}


class HeldPolicy:
    """``policy`` deciding every ``steps`` calls of :meth:`predict` per env row (at the episode's
    first step and every ``steps`` after it: ``episode_start`` restarts the count) and repeating
    that action in between; ``policy`` (SB3's ``predict``, single or batched observations) is
    asked only on calls where some row decides."""

    def __init__(self, policy: Any, steps: int) -> None:
        self.policy = policy
        self.steps = decision_steps(steps)
        self._count: np.ndarray | None = None
        self._action: np.ndarray | None = None

    def reset(self) -> None:
        """Forget the held actions: the next call decides."""
        self._count = self._action = None

    def predict(
        self,
        observation: np.ndarray,
        state: Any = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, Any]:
        single = np.ndim(observation) == 1
        rows = 1 if single else len(observation)
        if self._count is None or self._count.shape[0] != rows:
            self._count, self._action = np.zeros(rows, dtype=int), None
        if episode_start is not None:
            self._count[np.broadcast_to(np.asarray(episode_start, dtype=bool), (rows,))] = 0
        decide = self._count % self.steps == 0
        if decide.any():
            action, state = self.policy.predict(
                observation, state=state, episode_start=episode_start, deterministic=deterministic
            )
            action = np.array(action, ndmin=2)
            if self._action is None:
                self._action = action.copy()
            self._action[decide] = action[decide]
        self._count += 1
        held = self._action.copy()
        return (held[0] if single else held), state
