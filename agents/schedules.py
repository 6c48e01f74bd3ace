"""Training schedules as Stable-Baselines3 callbacks, named in the hyperparameter files the way
rl-zoo3 names callbacks (so ``python -m rl_zoo3.train`` and ``usm-gym train`` read the same
files)::

    callback:
      - agents.schedules.ActorWarmup: {steps: 30000}
      - agents.schedules.ResidualRamp: {steps: 100000}

* :class:`ActorWarmup` (SAC, TD3): the actor's parameters take no gradient for the first
  ``steps`` environment steps, so its deterministic output stays exactly what it started as
  (zero: a residual that is its base) while the critic learns from the exploration around it.
* :class:`ResidualRamp` (residual envs): the residual scale grows linearly from 0 to the env's
  ``residual_scale`` over ``steps`` (the agent's early changes, and its exploration noise, stay
  small).
* :class:`CurrentCurriculum` (residual envs): the largest current speed grows linearly from 0
  to the env's ``max_current_speed`` over ``steps``.

The two ramps change their value only between rollouts (with ARS: between iterations), so
that the policies one update compares met the same value.
"""

from __future__ import annotations

from stable_baselines3.common.callbacks import BaseCallback

UPDATE_STEPS = 1000
"""The fewest environment steps between two sends of :class:`ResidualRamp`'s and
:class:`CurrentCurriculum`'s value to the envs (they send at a rollout's start)."""


class Schedule(BaseCallback):
    """A schedule over the first ``steps`` environment steps.

    Attributes (of the class): ``algorithms``, the algorithms it works with (None: any);
    ``residual_env``, whether it needs ``usm_gym/TrackResidual-v1``.
    """

    algorithms: tuple[str, ...] | None = None
    residual_env = False

    def __init__(self, steps: int) -> None:
        super().__init__()
        if isinstance(steps, bool) or not isinstance(steps, int) or steps < 0:
            raise ValueError(f"{type(self).__name__} steps must be an integer >= 0, got {steps!r}")
        self.steps = steps


class ActorWarmup(Schedule):
    """No gradient reaches the actor before ``steps`` environment steps (its optimizer then
    skips every parameter, Adam's moments included): its output stays exactly as it was."""

    algorithms = ("sac", "td3")

    def _on_training_start(self) -> None:
        self._apply()

    def _on_step(self) -> bool:
        if self.frozen and self.num_timesteps >= self.steps:
            self._apply()
        return True

    def _apply(self) -> None:
        self.frozen = self.num_timesteps < self.steps
        for parameter in self.model.actor.parameters():
            parameter.requires_grad_(not self.frozen)


class _Ramp(Schedule):
    """Send ``final * min(1, t / steps)`` of an env attribute through an env method, at the
    start of training and at the start of each rollout (an ARS iteration, a PPO rollout, an
    off-policy collection) that begins at least :data:`UPDATE_STEPS` steps after the last send.

    The value never changes within a rollout: every candidate of one ARS iteration, mirrored
    pairs included, meets the same value (with ``CommonScenarios``, the same episodes), and a
    PPO rollout buffer holds one value.
    """

    residual_env = True
    attribute = method = ""

    def _on_training_start(self) -> None:
        self.final = float(self.training_env.get_attr(self.attribute)[0])
        self._send()

    def _on_rollout_start(self) -> None:
        if self.num_timesteps - self.sent_at >= UPDATE_STEPS:
            self._send()

    def _on_step(self) -> bool:
        return True

    def _send(self) -> None:
        self.sent_at = self.num_timesteps
        value = self.final * min(1.0, self.num_timesteps / self.steps) if self.steps else self.final
        self.training_env.env_method(self.method, value)
        self.logger.record(f"schedule/{self.attribute}", value)


class ResidualRamp(_Ramp):
    """The residual scale grows from 0 to the env's ``residual_scale`` over ``steps``."""

    attribute, method = "residual_scale", "set_residual_scale"


class CurrentCurriculum(_Ramp):
    """The largest current speed grows from 0 to the env's ``max_current_speed`` over
    ``steps``."""

    attribute, method = "max_current_speed", "set_max_current_speed"
