"""The attitude-damping wrench and the small linear algebra of the controller kernels, numba.

:func:`attitude_wrench` does what the numpy modules do in about fifteen calls: the predicted
equilibrium orientation (:func:`baselines.hydrostatics.equilibrium_from_centers`, eq.
3.21-3.24), the restoring moment (eq. 3.13-3.16) and the quaternion PD
(:func:`baselines.attitude.attitude_pd`, eq. 3.33); :func:`_filtered_pseudoinverse` is the
allocation's numerical filtering (:func:`baselines.allocation.allocate_thrust`, eq. 3.46,
3.60). The numpy modules stay the documented reference; ``tests/test_controller.py`` holds the
two equal. (numba's matrix products and eigensolvers need SciPy's LAPACK, so the small linear
algebra is written out: a cyclic Jacobi eigensolver and a Cholesky solve.)
"""

from __future__ import annotations

import math

import numba
import numpy as np

_JACOBI_SWEEPS = 50


@numba.njit(cache=True)
def attitude_wrench(
    R_I0, omega, com, cob, kp, kd, weight, buoyancy
):  # pragma: no cover - compiled; the numpy modules are the reference it is tested against
    """The base wrench (6,) [N, N m] in F_0 that turns the base toward its equilibrium: zero
    force, m = -K_d omega - K_p sgn(eta~) eps~ + g_rot (eq. 3.33) with the error to the predicted
    equilibrium (eq. 3.24).

    Arguments: ^IR_0 (3, 3); the base's angular velocity (3,) [rad/s] in F_0; the total COM
    and COB (3,) [m] in F_0; K_p [N m] and K_d [N m s]; g m_tot and rho g V_tot [N].
    """
    error = _quaternion(_matmul(_equilibrium(R_I0, com, cob).T, R_I0))
    restoring = _restoring_moment(R_I0, com, cob, weight, buoyancy)
    wrench = np.zeros(6)
    for i in range(3):
        wrench[3 + i] = -kd * omega[i] - kp * error[1 + i] + restoring[i]
    return wrench


@numba.njit(cache=True)
def _restoring_moment(R_I0, com, cob, weight, buoyancy):  # pragma: no cover - compiled
    """The rotational part of g (eq. 3.16) in F_0: -(com x W + cob x B), W = g m down,
    B = -rho g V down, F_I's down axis in F_0 being the third row of ^IR_0."""
    moment = np.empty(3)
    for i in range(3):
        j, k = (i + 1) % 3, (i + 2) % 3
        com_moment = com[j] * R_I0[2, k] - com[k] * R_I0[2, j]
        cob_moment = cob[j] * R_I0[2, k] - cob[k] * R_I0[2, j]
        moment[i] = buoyancy * cob_moment - weight * com_moment
    return moment


@numba.njit(cache=True)
def _equilibrium(R_I0, com, cob):  # pragma: no cover - compiled
    """^IR_0,eq of eq. 3.24: the rotation about the horizontal axis that puts the COB above."""
    offset = np.zeros(3)
    for i in range(3):
        for j in range(3):
            offset[i] += R_I0[i, j] * (cob[j] - com[j])
    length = math.sqrt(offset[0] ** 2 + offset[1] ** 2 + offset[2] ** 2)
    if length < 1e-12:
        return R_I0.copy()
    axis = np.array([-offset[1], offset[0], 0.0])  # DOWN x offset
    norm = math.sqrt(axis[0] ** 2 + axis[1] ** 2)
    if norm < 1e-9 * length:
        axis[0], axis[1] = 1.0, 0.0
    else:
        axis /= norm
    m1 = _frame(offset / length, axis)
    m2 = _frame(np.array([0.0, 0.0, -1.0]), axis)
    return _matmul(_matmul(m2, m1.T), R_I0)


@numba.njit(cache=True)
def _frame(x, z):  # pragma: no cover - compiled
    """Rotation with columns (x, z x x, z) (eq. 3.21-3.23)."""
    frame = np.empty((3, 3))
    y = np.array([z[1] * x[2] - z[2] * x[1], z[2] * x[0] - z[0] * x[2], z[0] * x[1] - z[1] * x[0]])
    for i in range(3):
        frame[i, 0], frame[i, 1], frame[i, 2] = x[i], y[i], z[i]
    return frame


@numba.njit(cache=True)
def _matmul(a, b):  # pragma: no cover - compiled
    result = np.zeros((a.shape[0], b.shape[1]))
    for i in range(a.shape[0]):
        for k in range(a.shape[1]):
            for j in range(b.shape[1]):
                result[i, j] += a[i, k] * b[k, j]
    return result


@numba.njit(cache=True)
def _quaternion(R):  # pragma: no cover - compiled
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


@numba.njit(cache=True)
def _filtered_pseudoinverse(B, wrench, epsilon, lambda_n):  # pragma: no cover - compiled
    """u = B^T (B B^T + lambda_n^2 sum_{sigma_i < epsilon} u_i u_i^T)^-1 tau (eq. 3.46 with
    lambda_d = 0, as :func:`baselines.allocation.allocate_thrust`)."""
    normal = _matmul(B, B.T)
    values, vectors = _symmetric_eigen(normal)
    system = normal.copy()
    for k in range(values.shape[0]):
        if values[k] < epsilon**2:
            for i in range(system.shape[0]):
                for j in range(system.shape[0]):
                    system[i, j] += lambda_n**2 * vectors[i, k] * vectors[j, k]
    x = _cholesky_solve(system, wrench)
    return _matmul(B.T, x.reshape(-1, 1))[:, 0]


@numba.njit(cache=True)
def _symmetric_eigen(matrix):  # pragma: no cover - compiled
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
def _cholesky_solve(matrix, rhs):  # pragma: no cover - compiled
    """x with A x = b for a symmetric positive definite A."""
    return _cholesky_substitute(_cholesky_factor(matrix), rhs)


@numba.njit(cache=True)
def _cholesky_factor(matrix):  # pragma: no cover - compiled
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
def _cholesky_substitute(L, rhs):  # pragma: no cover - compiled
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
