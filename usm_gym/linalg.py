"""Small dense linear algebra for the control hot path, through MuJoCo's ``mju_`` routines.

numpy's LAPACK wrappers cost 5-25 us a call on 3x3 to 8x8 matrices (almost all of it call
overhead); MuJoCo's routines do the same work in about 1-2 us. The results agree with numpy's
to rounding (``tests/test_design_kinematics.py``).
"""

from __future__ import annotations

import math

import mujoco
import numpy as np


def solve_spd(matrix: np.ndarray, rhs: np.ndarray) -> np.ndarray:
    """x with A x = b for a symmetric positive definite A (n, n) and b (n,), by Cholesky.

    Raises:
        np.linalg.LinAlgError: if A is not positive definite.
    """
    n = rhs.shape[0]
    factor = np.array(matrix, dtype=np.float64, order="C")
    rank = mujoco.mju_cholFactor(factor, 0.0)
    if rank < n:
        raise np.linalg.LinAlgError(f"matrix is not positive definite (Cholesky rank {rank} < {n})")
    result = np.empty(n)
    mujoco.mju_cholSolve(result, factor, np.ascontiguousarray(rhs, dtype=np.float64))
    return result


_SMALLEST_PIVOT = 1e-300  # a zero pivot counts as singular


def is_positive_definite(matrix: np.ndarray) -> bool:
    """Whether a symmetric matrix (n, n) is positive definite: every Cholesky pivot positive."""
    factor = np.array(matrix, dtype=np.float64, order="C")
    return mujoco.mju_cholFactor(factor, _SMALLEST_PIVOT) == matrix.shape[0]


def smallest_singular_value(J: np.ndarray) -> float:
    """sigma_min of J (m, n): the smallest of its min(m, n) singular values (a stacked task with
    more rows than columns has n of them, the objective's own).

    For m = 3 (position tasks) from the eigenvalues of J J^T by MuJoCo's symmetric 3x3 solver,
    otherwise by numpy's SVD.
    """
    m, n = J.shape
    if m == 3 and n >= 3:
        eigenvalues, vectors, quat = np.empty(3), np.empty(9), np.empty(4)
        mujoco.mju_eig3(eigenvalues, vectors, quat, (J @ J.T).reshape(9))
        return math.sqrt(max(float(eigenvalues.min()), 0.0))
    return float(np.linalg.svd(J, compute_uv=False)[-1])
