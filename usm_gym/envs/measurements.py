"""What a USM env observes and reports: the sensors' readings with the reference, their noise,
and the ``info`` of a step."""

from __future__ import annotations

import numpy as np

from usm_gym.envs import step_kernels
from usm_gym.spatial import quat_multiply


class Measurements:
    """A mixin of :class:`~usm_gym.envs.USMEnv`: its observation and its ``info``."""

    def _observe(self, step: int, true: np.ndarray | None = None) -> np.ndarray:
        """The observation at env step ``step`` from ``true``, whose measured part holds the
        noise-free sensor readings (read now when None); the task measures its errors on the
        noise-free observation."""
        if true is None:
            true = np.empty(self.observation_space.shape)
            step_kernels.read_sensors(
                self.data.sensordata, self._sensor_index, self._sensor_sign, self._quat_starts,
                true,
            )
        true[self._measured :] = self.task.reference(step)
        self._true = true
        self.task.measure(true)
        observation = true
        if self.sensor_noise or self._biased:
            observation = true.copy()
            if self.sensor_noise:
                self._add_noise(observation)
            if self._biased:
                self._add_sensor_biases(observation)
        return observation.astype(np.float32)

    def _add_noise(self, observation: np.ndarray) -> None:
        for name, std in self.sensor_noise.items():
            if std == 0.0:
                continue
            part = self.observation_structure[name]
            if name.endswith("_quat"):  # a small random rotation, kept a unit quaternion
                half_angle = 0.5 * self.np_random.normal(0.0, std, 3)
                perturbation = np.concatenate([[1.0], half_angle])
                quat = quat_multiply(perturbation / np.linalg.norm(perturbation), observation[part])
                observation[part] = quat if quat[0] >= 0.0 else -quat
            else:
                observation[part] += self.np_random.normal(0.0, std, part.stop - part.start)

    def _info(self, terms: dict[str, float], diverged: bool) -> dict:
        true, structure = self._true, self.observation_structure
        return {
            "time": self._step_index * self.control_dt,
            **self.task.info(),
            "end_effector_position": true[structure["ee_pos"]],
            "end_effector_velocity": true[structure["ee_twist"]][:3],
            "base_position": true[structure["base_pos"]],
            "base_quat": true[structure["base_quat"]],
            "thrusts": self._thrusts,
            "thruster_energy": self._thruster_energy,
            "joint_energy": self._joint_energy,
            "joint_limit_saturations": self._saturations,
            "diverged": diverged,
            "reward_terms": terms,
            **{f"reward_{name}": value for name, value in terms.items()},
        }
