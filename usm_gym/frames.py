"""The one place that maps between MuJoCo's z-up world frame F_W and the controller's frame F_I.

F_I (thesis section 2.1.1) is fixed, x forward along the robot's initial axis, y to its right and
z down. It is the world frame rotated 180 deg about x, with the same origin, so positions,
velocities and rotations map with the constant rotation ``R_WI = diag(1, -1, -1)``.
"""

from __future__ import annotations

import numpy as np

from usm_gym.spatial import quat_multiply

R_WI = np.diag([1.0, -1.0, -1.0])
"""Orientation of F_I in the MuJoCo world (180 deg about x); it is its own inverse."""

R_IW = R_WI.T
"""Orientation of the MuJoCo world in F_I."""

DOWN = np.array([0.0, 0.0, 1.0])
"""The direction of gravity in F_I (z down)."""

Q_IW = np.array([0.0, 1.0, 0.0, 0.0])
"""R_IW as a unit quaternion (w, x, y, z)."""


def world_quat_to_inertial(quat_W: np.ndarray) -> np.ndarray:
    """Orientation quaternion (w, x, y, z) of a frame in the world, as q_IW * q_W."""
    return quat_multiply(Q_IW, quat_W)


def _signed_permutation(linear_map) -> tuple[np.ndarray, np.ndarray]:
    """(index, sign) with linear_map(x) == sign * x[index] for a signed-permutation map."""
    columns = np.array([linear_map(np.eye(4)[k]) for k in range(4)]).T
    index = np.abs(columns).argmax(axis=1)
    sign = columns[np.arange(4), index]
    assert np.array_equal(np.abs(columns), np.eye(4)[index])
    return index, sign


VECTOR_SIGNS = np.diag(R_IW).copy()
"""R_IW is diagonal: a world vector v maps to F_I as ``VECTOR_SIGNS * v`` (fast path)."""

QUAT_INDEX, QUAT_SIGNS = _signed_permutation(world_quat_to_inertial)
"""A world quaternion q maps to F_I as ``QUAT_SIGNS * q[QUAT_INDEX]`` (fast path)."""


def world_vector_to_inertial(vector_W: np.ndarray) -> np.ndarray:
    """A position, velocity or force (..., 3) in world coordinates, expressed in F_I."""
    return vector_W @ R_IW.T


def inertial_vector_to_world(vector_I: np.ndarray) -> np.ndarray:
    """A position, velocity or force (..., 3) in F_I, expressed in world coordinates."""
    return vector_I @ R_WI.T


def world_rotation_to_inertial(rotation_W: np.ndarray) -> np.ndarray:
    """Orientation ^W R_x (..., 3, 3) of a frame in the world, as ^I R_x = R_IW ^W R_x."""
    return R_IW @ rotation_W


def inertial_rotation_to_world(rotation_I: np.ndarray) -> np.ndarray:
    """Orientation ^I R_x (..., 3, 3) of a frame in F_I, as ^W R_x = R_WI ^I R_x."""
    return R_WI @ rotation_I
