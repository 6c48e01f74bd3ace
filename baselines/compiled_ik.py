"""The velocity-level IK solvers and the joint-limit weights as numba kernels: the compiled
counterparts of :mod:`baselines.ik` (eq. 3.36-3.47) and :mod:`baselines.joint_limits` (eq.
3.48-3.54), which stay the documented reference the tests hold these equal to."""

from __future__ import annotations

import math

import numba
import numpy as np

from usm_gym.compiled_linalg import cholesky_solve, matmul, symmetric_eigen

_SVD_SWEEPS = 60


@numba.njit(cache=True, error_model="numpy")
def smallest_singular_value(J):  # pragma: no cover - compiled
    """sigma_min of J (m, n): the smallest of its min(m, n) singular values, from the smaller
    of J J^T and J^T J (so a stacked task with more rows than joints has its own)."""
    m, n = J.shape
    gram = matmul(J, J.T) if m <= n else matmul(J.T, J)
    values, _ = symmetric_eigen(gram)
    return math.sqrt(max(values.min(), 0.0))


@numba.njit(cache=True, error_model="numpy")
def adaptive_damping(sigma_min, epsilon, lambda_max):  # pragma: no cover - compiled
    """lambda_d^2 of eq. 3.43."""
    if sigma_min >= epsilon:
        return 0.0
    return (1.0 - (sigma_min / epsilon) ** 2) * lambda_max**2


@numba.njit(cache=True, error_model="numpy")
def weighted_damped_least_squares(
    J, t_dot, weights, lambda_w, epsilon, lambda_max, lambda_min
):  # pragma: no cover - compiled
    """(J^T J + lambda_d^2 I + lambda_w^2 W)^-1 J^T t_dot (eq. 3.44-3.45), lambda_d^2 at least
    lambda_min^2; the least-norm minimiser where that matrix is singular (as
    :func:`baselines.ik.weighted_damped_least_squares`)."""
    m, n = J.shape
    damping = adaptive_damping(smallest_singular_value(J), epsilon, lambda_max)
    normal = matmul(J.T, J)
    rhs = np.zeros(n)
    smallest = np.inf
    for i in range(n):
        regulariser = max(damping, lambda_min**2) + lambda_w**2 * weights[i]
        smallest = min(smallest, regulariser)
        normal[i, i] += regulariser
        for r in range(m):
            rhs[i] += J[r, i] * t_dot[r]
    if smallest > 0.0:
        return cholesky_solve(normal, rhs)
    # [J; sqrt(D)] q_dot = [t_dot; 0] has the minimisers; the least-norm one, as lstsq
    system = np.zeros((m + n, n))
    target = np.zeros(m + n)
    system[:m], target[:m] = J, t_dot
    for i in range(n):
        system[m + i, i] = math.sqrt(max(damping, lambda_min**2) + lambda_w**2 * weights[i])
    return _least_norm_solution(system, target)


@numba.njit(cache=True, error_model="numpy")
def damped_least_squares(J, t_dot, epsilon, lambda_max):  # pragma: no cover - compiled
    """J^T (J J^T + lambda_d^2 I)^-1 t_dot (eq. 3.41-3.43); for more rows than columns the
    same minimiser as (J^T J + lambda_d^2 I)^-1 J^T t_dot."""
    m, n = J.shape
    damping = adaptive_damping(smallest_singular_value(J), epsilon, lambda_max)
    if m > n:
        normal = matmul(J.T, J)
        rhs = np.zeros(n)
        for i in range(n):
            normal[i, i] += damping
            for r in range(m):
                rhs[i] += J[r, i] * t_dot[r]
        return cholesky_solve(normal, rhs)
    normal = matmul(J, J.T)
    for i in range(m):
        normal[i, i] += damping
    return matmul(J.T, cholesky_solve(normal, t_dot).reshape(-1, 1))[:, 0]


@numba.njit(cache=True, error_model="numpy")
def pseudoinverse(J, t_dot):  # pragma: no cover - compiled
    """J^T (J J^T)^-1 t_dot (eq. 3.36-3.37)."""
    return matmul(J.T, cholesky_solve(matmul(J, J.T), t_dot).reshape(-1, 1))[:, 0]


@numba.njit(cache=True, error_model="numpy")
def weighted_pseudoinverse(J, t_dot, weights):  # pragma: no cover - compiled
    """W^-1 J^T (J W^-1 J^T)^-1 t_dot (eq. 3.39-3.40)."""
    J_w = J / weights  # J W^-1
    return matmul(J_w.T, cholesky_solve(matmul(J_w, J.T), t_dot).reshape(-1, 1))[:, 0]


@numba.njit(cache=True, error_model="numpy")
def numerical_filtering(J, t_dot, epsilon, lambda_n, lambda_d):  # pragma: no cover - compiled
    """J^T (J J^T + lambda_d^2 I + lambda_n^2 sum_{sigma_i < epsilon} u_i u_i^T)^-1 t_dot
    (eq. 3.46-3.47)."""
    normal = matmul(J, J.T)
    values, vectors = symmetric_eigen(normal)
    system = normal.copy()
    m = normal.shape[0]
    for k in range(m):
        system[k, k] += lambda_d**2
        if values[k] < epsilon**2:
            for i in range(m):
                for j in range(m):
                    system[i, j] += lambda_n**2 * vectors[i, k] * vectors[j, k]
    return matmul(J.T, cholesky_solve(system, t_dot).reshape(-1, 1))[:, 0]


@numba.njit(cache=True, error_model="numpy")
def _least_norm_solution(A, b):  # pragma: no cover - compiled
    """The least-norm x minimising |A x - b|, A (r, n), as ``np.linalg.lstsq`` (singular values
    below eps max(r, n) sigma_max count as zero), by one-sided Jacobi SVD (Hestenes), which
    keeps the small singular values accurate."""
    r, n = A.shape
    U = A.copy()
    V = np.eye(n)
    eps = np.finfo(np.float64).eps
    for _ in range(_SVD_SWEEPS):
        rotated = False
        for p in range(n):
            for q in range(p + 1, n):
                alpha = beta = gamma = 0.0
                for k in range(r):
                    alpha += U[k, p] ** 2
                    beta += U[k, q] ** 2
                    gamma += U[k, p] * U[k, q]
                if abs(gamma) <= eps * math.sqrt(alpha * beta):
                    continue
                rotated = True
                zeta = (beta - alpha) / (2.0 * gamma)
                t = math.copysign(1.0, zeta) / (abs(zeta) + math.sqrt(1.0 + zeta * zeta))
                c = 1.0 / math.sqrt(1.0 + t * t)
                s = c * t
                for k in range(r):
                    up, uq = U[k, p], U[k, q]
                    U[k, p], U[k, q] = c * up - s * uq, s * up + c * uq
                for k in range(n):
                    vp, vq = V[k, p], V[k, q]
                    V[k, p], V[k, q] = c * vp - s * vq, s * vp + c * vq
        if not rotated:
            break
    sigma = np.zeros(n)
    for j in range(n):
        sigma[j] = math.sqrt(np.sum(U[:, j] ** 2))
    cutoff = eps * max(r, n) * sigma.max()
    x = np.zeros(n)
    for j in range(n):
        if sigma[j] > cutoff:
            projection = 0.0
            for k in range(r):
                projection += U[k, j] * b[k]
            for i in range(n):
                x[i] += V[i, j] * projection / sigma[j] ** 2
    return x


@numba.njit(cache=True, error_model="numpy")
def joint_limit_weights(q, lower, upper, alpha, magnitude, known, offset):  # pragma: no cover
    """Joint-limit weights (eq. 3.54 with ``offset``, else eq. 3.50), updating the stored
    gradient magnitude; every joint counts as approaching when none is ``known``."""
    weights = np.zeros(q.shape[0])
    base = 0.0 if offset else 1.0
    for i in range(q.shape[0]):
        span = upper[i] - lower[i]
        current = abs(alpha * span**3 * (2.0 * q[i] - upper[i] - lower[i])
                      / ((q[i] - upper[i]) ** 2 * (q[i] - lower[i]) ** 2))
        weights[i] = base + current if (not known or current >= magnitude[i]) else base
        magnitude[i] = current
    return weights


