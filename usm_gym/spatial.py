"""Small rotation and twist helpers (numpy, with MuJoCo's quaternion routines). Quaternions are
(w, x, y, z), as in MuJoCo."""

from __future__ import annotations

import mujoco
import numpy as np


def _skew_basis() -> np.ndarray:
    """(3, 9) matrix B with S(p).ravel() = p @ B, from the Levi-Civita symbol: S_ij = -e_ijk p_k."""
    basis = np.zeros((3, 3, 3))
    for i, j, k in ((0, 1, 2), (1, 2, 0), (2, 0, 1)):
        basis[k, i, j] = -1.0
        basis[k, j, i] = 1.0
    return basis.reshape(3, 9)


_SKEW_BASIS = _skew_basis()


def skew(vector: np.ndarray) -> np.ndarray:
    """Skew-symmetric matrix S(p) with S(p) r = p x r (thesis section 2.2.1).

    Args:
        vector: shape (..., 3).

    Returns:
        shape (..., 3, 3).
    """
    return (vector @ _SKEW_BASIS).reshape(vector.shape[:-1] + (3, 3))


def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise cross product a x b of (..., 3) arrays (faster than ``np.cross`` on small ones)."""
    return (skew(a) @ b[..., None])[..., 0]


def rotate(rotations: np.ndarray, vectors: np.ndarray) -> np.ndarray:
    """Row-wise R_i v_i for rotations (..., 3, 3) and vectors (..., 3)."""
    return (rotations @ vectors[..., None])[..., 0]


def inverse_3x3(matrix: np.ndarray) -> np.ndarray:
    """Inverse of a 3x3 matrix by its adjugate (several times faster than ``np.linalg.inv``).

    Raises:
        ValueError: if the matrix is singular.
    """
    (a, b, c), (d, e, f), (g, h, i) = matrix.tolist()
    cofactors = (e * i - f * h, c * h - b * i, b * f - c * e)
    determinant = a * cofactors[0] + d * cofactors[1] + g * cofactors[2]
    if determinant == 0.0:
        raise ValueError(f"matrix is singular: {matrix}")
    adjugate = (
        cofactors,
        (f * g - d * i, a * i - c * g, c * d - a * f),
        (d * h - e * g, b * g - a * h, a * e - b * d),
    )
    return np.array(adjugate) / determinant


def axis_rotations(axes: np.ndarray, angles: np.ndarray) -> np.ndarray:
    """Rotation matrices about unit ``axes`` (n, 3) by ``angles`` (n,) [rad], Rodrigues' formula.

    Returns:
        shape (n, 3, 3).
    """
    k = skew(axes)
    sin = np.sin(angles)[:, None, None]
    cos = np.cos(angles)[:, None, None]
    return np.eye(3) + sin * k + (1.0 - cos) * (k @ k)


def quat_to_matrix(quat: np.ndarray) -> np.ndarray:
    """Rotation matrix of the quaternion (w, x, y, z), normalised first, shape (3, 3)."""
    unit = np.array(quat, dtype=np.float64)
    mujoco.mju_normalize4(unit)
    rotation = np.empty(9)
    mujoco.mju_quat2Mat(rotation, unit)
    return rotation.reshape(3, 3)


def matrix_to_quat(rotation: np.ndarray) -> np.ndarray:
    """Unit quaternion (w, x, y, z) with w >= 0 of a rotation matrix (MuJoCo's mju_mat2Quat)."""
    quat = np.empty(4)
    mujoco.mju_mat2Quat(quat, np.ascontiguousarray(rotation, dtype=np.float64).reshape(9))
    return quat if quat[0] >= 0.0 else -quat


def rotation_from_vector(rotation_vector: np.ndarray) -> np.ndarray:
    """Exponential map: the rotation of ``|r|`` rad about ``r / |r|``, shape (3, 3)."""
    angle = float(np.linalg.norm(rotation_vector))
    if angle < 1e-12:
        return np.eye(3) + skew(rotation_vector)
    return axis_rotations((rotation_vector / angle)[None], np.array([angle]))[0]


def rotation_vector(rotation: np.ndarray) -> np.ndarray:
    """Logarithmic map: the rotation vector (axis times angle [rad], angle <= pi) of a rotation."""
    quat = matrix_to_quat(rotation)
    sin_half = float(np.linalg.norm(quat[1:]))
    if sin_half < 1e-12:
        return 2.0 * quat[1:]
    return quat[1:] * (2.0 * np.arctan2(sin_half, quat[0]) / sin_half)


def quat_multiply(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product a b of quaternions (w, x, y, z)."""
    w1, x1, y1, z1 = a
    w2, x2, y2, z2 = b
    return np.array(
        [
            w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2,
            w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
            w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
            w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2,
        ]
    )
