"""Predictions of the hydrostatic motion of the USM (thesis sections 3.2.3-3.2.4), pure numpy."""

from __future__ import annotations

import math

import numpy as np

from usm_gym import kinematics
from usm_gym.frames import DOWN
from usm_gym.robot import RobotModel
from usm_gym.validation import as_rotation_matrix


def equilibrium_orientation(robot: RobotModel, q: np.ndarray, R_I0: np.ndarray) -> np.ndarray:
    """Predicted base orientation ^IR_0,eq at hydrostatic equilibrium (eq. 3.21-3.24).

    With the joints held at ``q``, gravity and buoyancy turn the robot about its COM until the COB
    sits straight above the COM. F_m1 has x along r_cm,cb = p_cb - p_cm and z along f_grav x
    r_cm,cb (F_I's x when the two are parallel); F_m2 has x straight up, the same z. The
    equilibrium is the orientation closest to the current one:

        ^IR_0,eq = ^IR_0 ^0R_m1 ^m1R_m2 ^0R_m1^-1 = (^IR_m2 ^IR_m1^T) ^IR_0,

    a rotation about the horizontal axis z_m1 that brings r_cm,cb upright.

    Returns:
        ^IR_0,eq, shape (3, 3); ^IR_0 itself when the COM and COB coincide.
    """
    R_I0 = as_rotation_matrix(R_I0, "R_I0")
    return equilibrium_from_centers(*kinematics.mass_and_buoyancy_centers(robot, q), R_I0)


def equilibrium_from_centers(com: np.ndarray, cob: np.ndarray, R_I0: np.ndarray) -> np.ndarray:
    """:func:`equilibrium_orientation` from the total COM and COB in F_0 [m], (3,) each."""
    offset = R_I0 @ (cob - com)
    length = math.sqrt(offset @ offset)
    if length < 1e-12:
        return R_I0
    axis = _horizontal_axis(offset, length)
    R_Im1 = _frame(offset / length, axis)
    R_Im2 = _frame(-DOWN, axis)
    return R_Im2 @ R_Im1.T @ R_I0


def hydrostatic_end_effector_velocity(
    robot: RobotModel, q: np.ndarray, R_I0: np.ndarray, base_angular_velocity: np.ndarray
) -> np.ndarray:
    """End-effector velocity in F_I [m/s] from the base's rotation about the total COM
    (eq. 3.25-3.26): the rigid robot turning at the gyroscope's rate ``base_angular_velocity``
    (rad/s, base frame) moves its end-effector at omega x (p_E - p_cm)."""
    R_I0 = as_rotation_matrix(R_I0, "R_I0")
    link_frames = kinematics.forward_kinematics(robot, q)
    lever = link_frames.ee_position - kinematics.frames_center_of_mass(robot, link_frames)
    return R_I0 @ np.cross(base_angular_velocity, lever)


def _horizontal_axis(offset: np.ndarray, length: float) -> np.ndarray:
    """Unit z'_m1 of eq. 3.21: f_grav x r_cm,cb, or F_I's x axis when they are parallel."""
    axis = np.array([-offset[1], offset[0], 0.0])  # DOWN x offset, DOWN = (0, 0, 1)
    norm = math.sqrt(axis @ axis)
    if norm < 1e-9 * length:
        return np.array([1.0, 0.0, 0.0])
    return axis / norm


def _frame(x: np.ndarray, z: np.ndarray) -> np.ndarray:
    """Rotation matrix with columns (x, z x x, z) for orthonormal x and z (eq. 3.21-3.23)."""
    y = np.array([z[1] * x[2] - z[2] * x[1], z[2] * x[0] - z[0] * x[2], z[0] * x[1] - z[1] * x[0]])
    return np.array([x, y, z]).T
