"""What the residual agent observes beyond the env's observation: the short history, the base's
drift and its integral, and the robot's centre of mass from the measured pose (used by
:class:`agents.residual.ResidualWrapper`)."""

from __future__ import annotations

import collections
from collections.abc import Mapping
from typing import Any

import numpy as np

from agents.hold import MAX_DECISION_STEPS
from agents.residual_config import MAX_HISTORY, OFFSET_INTEGRAL_LIMIT
from usm_gym.design_kinematics import DesignKinematics
from usm_gym.spatial import quat_to_matrix
from usm_gym.validation import (
    as_integer,
)


class History:
    """The agent's past observations, ``length`` of them ``stride`` control steps apart,
    appended to the present one."""

    def __init__(self, length: object, stride: object) -> None:
        self.length = as_integer(length, "observe_history", minimum=0)
        self.stride = as_integer(stride, "history_stride", minimum=1)
        if self.length > MAX_HISTORY or self.stride > MAX_DECISION_STEPS:
            raise ValueError(
                f"observe_history must be <= {MAX_HISTORY} and history_stride <= "
                f"{MAX_DECISION_STEPS}, got {length!r} and {stride!r}"
            )
        self._past: collections.deque = collections.deque(maxlen=self.length * self.stride)

    def restart(self, present: np.ndarray) -> None:
        """A new episode: ``present`` stands in for every past observation."""
        self._past.clear()
        self._past.extend([present] * (self._past.maxlen or 0))

    def observe(self, present: np.ndarray) -> np.ndarray:
        """``present`` followed by the observations ``stride``, ..., ``length stride`` steps
        before it; remembers ``present``."""
        if not self.length:
            return present
        past = [self._past[-k * self.stride] for k in range(1, self.length + 1)]
        self._past.append(present)
        return np.concatenate([present, *past])


class Drift:
    """A point's displacement from where the episode started [m] and its time integral [m s],
    clamped to +-:data:`OFFSET_INTEGRAL_LIMIT` per axis."""

    def __init__(self, dt: float) -> None:
        self.dt = dt
        self.restart(np.zeros(3))

    def restart(self, position: np.ndarray) -> None:
        """A new episode starts at ``position`` (3,)."""
        self.start = np.asarray(position, dtype=np.float64).copy()
        self.drift = np.zeros(3)
        self.integral = np.zeros(3)

    def update(self, position: np.ndarray) -> None:
        """The point is at ``position`` one step later."""
        self.drift = position - self.start
        self.integral = np.clip(self.integral + self.drift * self.dt,
                                -OFFSET_INTEGRAL_LIMIT, OFFSET_INTEGRAL_LIMIT)


class MassCenter:
    """The robot's centre of mass in F_I [m] from an observation: base position plus ^IR_0
    times the design model's COM in F_0 at the measured joints (eq. 3.17-3.20)."""

    def __init__(self, robot: Any, structure: Mapping[str, slice]) -> None:
        self.design = DesignKinematics(robot)
        self.structure = structure

    def __call__(self, observation: np.ndarray) -> np.ndarray:
        s = self.structure
        self.design.set_configuration(np.asarray(observation[s["joint_pos"]], dtype=np.float64))
        center, _ = self.design.mass_and_buoyancy_centers()
        rotation = quat_to_matrix(np.asarray(observation[s["base_quat"]], dtype=np.float64))
        return observation[s["base_pos"]].astype(np.float64) + rotation @ center
