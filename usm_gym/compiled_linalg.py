"""Small dense linear algebra and rotations compiled with numba, for the compiled kinematics
and controllers (numba's own matrix products and eigensolvers need SciPy's LAPACK, so these are
written out: a Cholesky solve, a cyclic Jacobi eigensolver, Shepperd's quaternion). Their numpy
counterparts (:mod:`usm_gym.spatial`, ``numpy.linalg``) are what the tests compare them with.
"""

from __future__ import annotations

import math

import numba
import numpy as np

_JACOBI_SWEEPS = 50


@numba.njit(cache=True)
def matmul(a, b):  # pragma: no cover - compiled
    """a @ b for 2-D arrays."""
    result = np.zeros((a.shape[0], b.shape[1]))
    for i in range(a.shape[0]):
        for k in range(a.shape[1]):
            for j in range(b.shape[1]):
                result[i, j] += a[i, k] * b[k, j]
    return result


@numba.njit(cache=True)
def cholesky_factor(matrix):  # pragma: no cover - compiled
    """The lower-triangular L with L L^T = A, A symmetric positive definite."""
    n = matrix.shape[0]
    L = np.zeros((n, n))
    for i in range(n):
        for j in range(i + 1):
            total = matrix[i, j]
            for k in range(j):
                total -= L[i, k] * L[j, k]
            L[i, j] = math.sqrt(total) if i == j else total / L[j, j]
    return L


@numba.njit(cache=True)
def cholesky_substitute(L, rhs):  # pragma: no cover - compiled
    """x with L L^T x = b, by forward and back substitution."""
    n = L.shape[0]
    y = np.empty(n)
    for i in range(n):
        total = rhs[i]
        for k in range(i):
            total -= L[i, k] * y[k]
        y[i] = total / L[i, i]
    x = np.empty(n)
    for i in range(n - 1, -1, -1):
        total = y[i]
        for k in range(i + 1, n):
            total -= L[k, i] * x[k]
        x[i] = total / L[i, i]
    return x


@numba.njit(cache=True)
def cholesky_solve(matrix, rhs):  # pragma: no cover - compiled
    """x with A x = b for a symmetric positive definite A."""
    return cholesky_substitute(cholesky_factor(matrix), rhs)


@numba.njit(cache=True)
def symmetric_eigen(matrix):  # pragma: no cover - compiled
    """Eigenvalues (n,) and eigenvectors (columns) of a symmetric matrix, cyclic Jacobi."""
    a = matrix.copy()
    n = a.shape[0]
    vectors = np.eye(n)
    for _ in range(_JACOBI_SWEEPS):
        off = 0.0
        for p in range(n):
            for q in range(p + 1, n):
                off += a[p, q] ** 2
        if off <= 1e-30 * np.sum(a * a):
            break
        for p in range(n):
            for q in range(p + 1, n):
                if a[p, q] == 0.0:
                    continue
                theta = (a[q, q] - a[p, p]) / (2.0 * a[p, q])
                t = math.copysign(1.0, theta) / (abs(theta) + math.sqrt(theta * theta + 1.0))
                c = 1.0 / math.sqrt(t * t + 1.0)
                s = t * c
                for k in range(n):  # a <- a J (columns p, q)
                    akp, akq = a[k, p], a[k, q]
                    a[k, p], a[k, q] = c * akp - s * akq, s * akp + c * akq
                for k in range(n):  # a <- J^T a (rows p, q)
                    apk, aqk = a[p, k], a[q, k]
                    a[p, k], a[q, k] = c * apk - s * aqk, s * apk + c * aqk
                for k in range(n):
                    vkp, vkq = vectors[k, p], vectors[k, q]
                    vectors[k, p], vectors[k, q] = c * vkp - s * vkq, s * vkp + c * vkq
    return np.diag(a).copy(), vectors


@numba.njit(cache=True)
def quaternion_from_matrix(R):  # pragma: no cover - compiled
    """Unit quaternion (w, x, y, z), w >= 0, of a rotation matrix (Shepperd's method)."""
    trace = R[0, 0] + R[1, 1] + R[2, 2]
    quat = np.empty(4)
    if trace > 0.0:
        s = 2.0 * math.sqrt(1.0 + trace)
        quat[:] = (0.25 * s, (R[2, 1] - R[1, 2]) / s, (R[0, 2] - R[2, 0]) / s,
                   (R[1, 0] - R[0, 1]) / s)
    elif R[0, 0] > R[1, 1] and R[0, 0] > R[2, 2]:
        s = 2.0 * math.sqrt(1.0 + R[0, 0] - R[1, 1] - R[2, 2])
        quat[:] = ((R[2, 1] - R[1, 2]) / s, 0.25 * s, (R[0, 1] + R[1, 0]) / s,
                   (R[0, 2] + R[2, 0]) / s)
    elif R[1, 1] > R[2, 2]:
        s = 2.0 * math.sqrt(1.0 + R[1, 1] - R[0, 0] - R[2, 2])
        quat[:] = ((R[0, 2] - R[2, 0]) / s, (R[0, 1] + R[1, 0]) / s, 0.25 * s,
                   (R[1, 2] + R[2, 1]) / s)
    else:
        s = 2.0 * math.sqrt(1.0 + R[2, 2] - R[0, 0] - R[1, 1])
        quat[:] = ((R[1, 0] - R[0, 1]) / s, (R[0, 2] + R[2, 0]) / s, (R[1, 2] + R[2, 1]) / s,
                   0.25 * s)
    quat /= math.sqrt(np.sum(quat * quat))
    return quat if quat[0] >= 0.0 else -quat


@numba.njit(cache=True, error_model="numpy")
def rotation_from_quaternion(quat):  # pragma: no cover - compiled
    """Rotation matrix of a quaternion (w, x, y, z), normalised first (as mju_quat2Mat)."""
    norm = math.sqrt(quat[0] ** 2 + quat[1] ** 2 + quat[2] ** 2 + quat[3] ** 2)
    w, x, y, z = quat[0] / norm, quat[1] / norm, quat[2] / norm, quat[3] / norm
    ww, xx, yy, zz = w * w, x * x, y * y, z * z
    R = np.empty((3, 3))
    R[0, 0], R[1, 1], R[2, 2] = ww + xx - yy - zz, ww - xx + yy - zz, ww - xx - yy + zz
    R[0, 1], R[1, 0] = 2.0 * (x * y - w * z), 2.0 * (x * y + w * z)
    R[0, 2], R[2, 0] = 2.0 * (x * z + w * y), 2.0 * (x * z - w * y)
    R[1, 2], R[2, 1] = 2.0 * (y * z - w * x), 2.0 * (y * z + w * x)
    return R


@numba.njit(cache=True, error_model="numpy")
def rotation_vector(R):  # pragma: no cover - compiled
    """Axis times angle of a rotation (as usm_gym.spatial.rotation_vector)."""
    quat = quaternion_from_matrix(R)
    sin_half = math.sqrt(quat[1] ** 2 + quat[2] ** 2 + quat[3] ** 2)
    if sin_half < 1e-12:
        return 2.0 * quat[1:]
    return quat[1:] * (2.0 * math.atan2(sin_half, quat[0]) / sin_half)
