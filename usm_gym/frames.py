"""The one place that maps between MuJoCo's z-up world frame F_W and the controller's frame F_I.

F_I (thesis section 2.1.1) is fixed, x forward along the robot's initial axis, y to its right and
z down. It is the world frame rotated 180 deg about x, with the same origin, so positions,
velocities and rotations map with the constant rotation ``R_WI = diag(1, -1, -1)``.
"""

from __future__ import annotations

import numpy as np

R_WI = np.diag([1.0, -1.0, -1.0])
"""Orientation of F_I in the MuJoCo world (180 deg about x); it is its own inverse."""

R_IW = R_WI.T
"""Orientation of the MuJoCo world in F_I."""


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
