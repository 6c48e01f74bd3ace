"""Where an episode of a USM env starts: ``reset(options=...)``'s joint configuration, base
orientation and servo setpoint, and the base placed so that the robot is where the MJCF puts
it."""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from usm_gym import mjcf
from usm_gym.envs.tasks import (
    EpisodeStart,
)
from usm_gym.spatial import quat_to_matrix
from usm_gym.validation import (
    as_finite_array,
)

RESET_OPTIONS = ("joint_pos", "base_quat", "servo_target")
"""Keys ``reset(options=...)`` accepts."""


class ResetOptions:
    """A mixin of :class:`~usm_gym.envs.USMEnv`: the episode's start from ``reset``'s options."""

    def _start_from_options(
        self, options: Mapping | None
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(q, ^IR_0, servo setpoint) from the reset options, checked before anything moves."""
        options = {} if options is None else options
        if not isinstance(options, Mapping):
            raise ValueError(f"reset options must be a dict, got {type(options).__name__}")
        unknown = sorted(set(options) - set(RESET_OPTIONS))
        if unknown:
            raise ValueError(f"unknown reset options {unknown}; valid: {list(RESET_OPTIONS)}")
        q = self._joint_option(options, "joint_pos", mjcf.keyframe_joint_positions("twitch"))
        servo_target = self._joint_option(options, "servo_target", q)
        rotation = np.eye(3)
        if options.get("base_quat") is not None:
            quat = as_finite_array(options["base_quat"], (4,), "options['base_quat']")
            norm = float(np.linalg.norm(quat))
            if abs(norm - 1.0) > 1e-3:
                raise ValueError(f"options['base_quat'] must be a unit quaternion, |q| = {norm}")
            rotation = quat_to_matrix(quat / norm)
        return q, rotation, servo_target

    def _joint_option(self, options: Mapping, name: str, default: np.ndarray) -> np.ndarray:
        if options.get(name) is None:
            return np.array(default, dtype=np.float64)
        q = as_finite_array(options[name], (mjcf.N_JOINTS,), f"options[{name!r}]")
        robot = self.robot
        if np.any(q < robot.joint_lower) or np.any(q > robot.joint_upper):
            raise ValueError(
                f"options[{name!r}] must lie within the joint limits "
                f"[{robot.joint_lower.min():.3f}, {robot.joint_upper.max():.3f}] rad, got {q}"
            )
        return q

    def _reset_to(self, q: np.ndarray, R_I0: np.ndarray, servo_target: np.ndarray) -> np.ndarray:
        self._set_current()  # before set_configuration's mj_forward
        self.data.time = 0.0  # _diverged compares it with the steps taken
        self.physics.set_configuration(q, R_I0)
        self.physics.set_servo_targets(servo_target)
        self._servo_target = servo_target.copy()
        self._previous_action = np.zeros(self.action_space.shape, dtype=np.float64)
        self._step_index = 0
        self._thrusts = np.zeros(mjcf.N_THRUSTERS)
        self._thruster_energy = 0.0
        self._joint_energy = 0.0
        self._saturations = 0
        ee_rotation, ee_position = self.physics.ee_pose()
        self.task.begin_episode(
            EpisodeStart(
                robot=self.robot,
                rng=self.np_random,
                joint_positions=q,
                base_rotation=R_I0,
                ee_rotation=ee_rotation,
                ee_position=ee_position,
                control_dt=self.control_dt,
                steps=self._horizon_steps,
            )
        )
        self._ready = True
        self._observation = self._observe(0)
        return self._observation.copy()
