"""Task-space feedback laws (thesis sections 3.2.5-3.2.6), pure numpy."""

from __future__ import annotations

import numpy as np


def velocity_feedback(desired_velocity: np.ndarray, measured_velocity: np.ndarray) -> np.ndarray:
    """Velocity feedback t_c = t_d + (t_d - t_m) (eq. 3.27): unit-gain P on the velocity error."""
    return 2.0 * desired_velocity - measured_velocity


def position_feedback(
    desired_velocity: np.ndarray,
    desired_position: np.ndarray,
    measured_position: np.ndarray,
    gain: float | np.ndarray = 3.0,
    measured_velocity: np.ndarray | None = None,
    velocity_gain: float = 0.0,
) -> np.ndarray:
    """First-order CLIK position feedback t_c = t_d_dot + K (t_d - t_m) (eq. 3.29), K = 3 I,
    plus ``velocity_gain`` D times the velocity error t_d_dot - t_m_dot of eq. 3.27 (D = 0
    in the thesis; not in the thesis otherwise): the measured velocity damps what the
    kinematic law cannot see, the lag of the servos and the base's swing."""
    command = desired_velocity + gain * (desired_position - measured_position)
    if velocity_gain:
        command = command + velocity_gain * (desired_velocity - measured_velocity)
    return command
