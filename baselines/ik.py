"""Inverse kinematics at the velocity level (thesis section 3.3), pure numpy.

Every solver maps a task velocity ``t_dot`` (m,) through a task Jacobian ``J`` (m, n) to joint
rates ``q_dot`` (n,). Units follow the Jacobian (here m/s or rad/s per rad/s).

The defaults below are the ones every controller in :mod:`baselines` uses, chosen on this robot
(``docs/experiments/controller-gains.md``).
"""

from __future__ import annotations

import numpy as np

from usm_gym.linalg import is_positive_definite, smallest_singular_value, solve_spd

EPSILON = 0.02
"""Singular-value threshold below which the adaptive damping of eq. 3.43 acts."""
LAMBDA_MAX = 0.05
"""Largest damping factor of eq. 3.43."""
LAMBDA_W = 0.3
"""Weight of the joint-limit term of eq. 3.44."""
LAMBDA_MIN = 0.01
"""Floor of the damping in weighted DLS (see :func:`weighted_damped_least_squares`)."""
LAMBDA_N = 0.3
"""Damping of the ill-conditioned directions in numerical filtering (eq. 3.46)."""


def pseudoinverse(J: np.ndarray, t_dot: np.ndarray) -> np.ndarray:
    """Least-norm solution q_dot = J^T (J J^T)^-1 t_dot (eq. 3.36-3.37)."""
    return J.T @ np.linalg.solve(J @ J.T, t_dot)


def weighted_pseudoinverse(J: np.ndarray, t_dot: np.ndarray, weights: np.ndarray) -> np.ndarray:
    """Weighted least-norm solution W^-1 J^T (J W^-1 J^T)^-1 t_dot (eq. 3.39-3.40).

    Solves min q_dot^T W q_dot subject to J q_dot = t_dot (3.38), W = diag(weights) > 0.
    """
    J_w = J / weights  # J W^-1
    return J_w.T @ np.linalg.solve(J_w @ J.T, t_dot)


def adaptive_damping(sigma_min: float, epsilon: float, lambda_max: float) -> float:
    """Squared damping factor lambda_d^2 of eq. 3.43: 0 while sigma_min >= epsilon, rising to
    lambda_max^2 as the smallest singular value sigma_min falls to zero."""
    if sigma_min >= epsilon:
        return 0.0
    return (1.0 - (sigma_min / epsilon) ** 2) * lambda_max**2


def damped_least_squares(
    J: np.ndarray, t_dot: np.ndarray, epsilon: float = EPSILON, lambda_max: float = LAMBDA_MAX
) -> np.ndarray:
    """Damped least squares q_dot = J^T (J J^T + lambda_d^2 I)^-1 t_dot (eq. 3.41-3.42), with the
    damping adapted to the smallest singular value of J (eq. 3.43). With more rows than columns
    (a stacked task) the same minimiser as (J^T J + lambda_d^2 I)^-1 J^T t_dot, whose matrix is
    the one that is regular there."""
    damping = adaptive_damping(smallest_singular_value(J), epsilon, lambda_max)
    if J.shape[0] > J.shape[1]:
        normal = J.T @ J
        normal.flat[:: J.shape[1] + 1] += damping
        return solve_spd(normal, J.T @ t_dot)
    normal = J @ J.T
    normal.flat[:: J.shape[0] + 1] += damping
    return J.T @ solve_spd(normal, t_dot)


def weighted_damped_least_squares(
    J: np.ndarray,
    t_dot: np.ndarray,
    weights: np.ndarray,
    lambda_w: float = LAMBDA_W,
    epsilon: float = EPSILON,
    lambda_max: float = LAMBDA_MAX,
    lambda_min: float = LAMBDA_MIN,
) -> np.ndarray:
    """Weighted damped least squares (eq. 3.44-3.45, with the J^T the text drops):

    q_dot = (J^T J + lambda_d^2 I + lambda_w^2 W)^-1 J^T t_dot, minimising
    |t_dot - J q_dot|^2 + lambda_d^2 |q_dot|^2 + lambda_w^2 q_dot^T W q_dot, W = diag(weights) >= 0,
    with lambda_d^2 from eq. 3.43 but at least ``lambda_min``^2.

    The floor matters for a redundant arm: far from singularities eq. 3.43 gives lambda_d = 0,
    and then any W > 0, however small, alone decides the null-space motion, which it piles onto
    the joints whose weight is zero (measured on the thesis maneuver: joint rates of 47 rad/s
    requested). With lambda_min > 0 the joint-limit term acts only where it is comparable to the
    damping, near the limits. When the normal matrix is singular (no damping, zero weights) the
    least-norm minimiser is returned, the pseudoinverse solution for D = 0.
    """
    damping = adaptive_damping(smallest_singular_value(J), epsilon, lambda_max)
    regulariser = max(damping, lambda_min**2) + lambda_w**2 * weights
    if regulariser.min() > 0.0:  # positive definite normal matrix: solve it directly
        normal = J.T @ J
        normal.flat[:: J.shape[1] + 1] += regulariser  # the diagonal
        return solve_spd(normal, J.T @ t_dot)
    # [J; sqrt(D)] q_dot = [t_dot; 0] has the minimisers of 3.44; lstsq returns the least-norm one
    system = np.vstack([J, np.diag(np.sqrt(regulariser))])
    target = np.concatenate([t_dot, np.zeros(J.shape[1])])
    return np.linalg.lstsq(system, target, rcond=None)[0]


def numerical_filtering(
    J: np.ndarray,
    t_dot: np.ndarray,
    epsilon: float = EPSILON,
    lambda_n: float = LAMBDA_N,
    lambda_d: float = LAMBDA_MIN,
) -> np.ndarray:
    """Numerical filtering (eq. 3.46-3.47): damp only the ill-conditioned directions.

    q_dot = J^T (J J^T + lambda_d^2 I + lambda_n^2 sum_{sigma_i < epsilon} u_i u_i^T)^-1 t_dot,
    with u_i the output singular vectors of J = U Sigma V^T; lambda_d is a small fallback damping.
    The u_i and sigma_i^2 are the eigenvectors and eigenvalues of J J^T. When every sigma_i is
    at least epsilon (J J^T - epsilon^2 I positive definite, one Cholesky test) the sum is empty
    and the eigendecomposition is skipped.
    """
    normal = J @ J.T
    if is_positive_definite(normal - epsilon**2 * np.eye(J.shape[0])):
        normal.flat[:: J.shape[0] + 1] += lambda_d**2
        return J.T @ solve_spd(normal, t_dot)
    squared_singular, U = np.linalg.eigh(normal)
    poorly_conditioned = U[:, squared_singular < epsilon**2]
    damping = lambda_n**2 * poorly_conditioned @ poorly_conditioned.T
    damping.flat[:: J.shape[0] + 1] += lambda_d**2
    return J.T @ solve_spd(normal + damping, t_dot)


QUASI_STATIC_DAMPING = 1e-3
"""Damping lambda^2 of the quasi-static secondary task (:func:`quasi_static_correction`)."""
PROJECTION_DAMPING = 1e-9
"""Regulariser of J J^T in :func:`null_space_projector`."""


def null_space_projector(J: np.ndarray) -> np.ndarray:
    """N = I - J^T (J J^T + delta I)^-1 J (n, n), the projector onto the null space of the task
    J (m, n), delta = :data:`PROJECTION_DAMPING` (eq. 3.39's I - J# J with the exact
    pseudoinverse): J N q_dot = 0 for every q_dot, to delta."""
    gram = J @ J.T + PROJECTION_DAMPING * np.eye(J.shape[0])
    return np.eye(J.shape[1]) - J.T @ np.linalg.solve(gram, J)


def joint_centering(
    J: np.ndarray, q_dot: np.ndarray, q: np.ndarray, lower: np.ndarray, upper: np.ndarray,
    gain: float,
) -> np.ndarray:
    """Joint rates [rad/s] (n,) that also pull the joints toward the middle of their range in
    the null space of the end-effector task J (m, n) (not in the thesis; the projected
    gradient of Liegeois, 1977, on the potential k/2 |q - c|^2):

        q_dot + N (-k (q - c)),   c = (lower + upper) / 2,

    N = :func:`null_space_projector` (J), k = ``gain`` [1/s]. A secondary task of strict
    priority: J q_dot is unchanged, and the motion it adds never moves q away from c (its
    inner product with q - c is -k |N (q - c)|^2). Without it nothing holds the redundant
    joints: the sensors' noise walks them into their limits during a long hold
    (``benchmarks/endurance.py``)."""
    return q_dot - gain * (null_space_projector(J) @ (q - 0.5 * (lower + upper)))


def keep_joint_limits(
    J: np.ndarray, q_dot: np.ndarray, setpoint: np.ndarray, lower: np.ndarray,
    upper: np.ndarray, dt: float, margin: float, damping: float = LAMBDA_MIN**2,
) -> np.ndarray:
    """Joint rates [rad/s] (n,) under which no servo setpoint leaves its limits less ``margin``
    (a fraction of each range) in the next step ``dt`` [s], the task velocity J q_dot kept where
    the other joints can give it (not in the thesis; the saturation in the null space of
    Flacco, De Luca and Khatib, 2012, on the rates' position bounds):

        (lower + m q_R - s) / dt <= q_dot_i <= (upper - m q_R - s) / dt,

    s (n,) [rad] the setpoints (estimated by the caller). Each rate beyond its bound is set to
    the bound, and the task velocity that loses, J_i (q_dot_i - bound), is asked of the joints
    not yet bounded by damped least squares (J_f^T (J_f J_f^T + ``damping`` I)^-1), until no rate
    is beyond its bound or no joint is free. J (m, n) is the end-effector task's Jacobian."""
    band = margin * (upper - lower)
    high, low = (upper - band - setpoint) / dt, (lower + band - setpoint) / dt
    rates, free = q_dot.copy(), np.ones(q_dot.shape, dtype=bool)
    for _ in range(q_dot.shape[0]):
        bounded = np.clip(rates, low, high)
        beyond = free & (bounded != rates)
        if not beyond.any():
            break
        lost = J[:, beyond] @ (rates[beyond] - bounded[beyond])
        rates[beyond] = bounded[beyond]
        free &= ~beyond
        J_free = J[:, free]
        gram = J_free @ J_free.T + damping * np.eye(J.shape[0])
        rates[free] += J_free.T @ solve_spd(gram, lost)
    return rates


def quasi_static_correction(
    J: np.ndarray, J_eq: np.ndarray, t_dot: np.ndarray, q_dot: np.ndarray, weight: float,
    damping: float = QUASI_STATIC_DAMPING,
) -> np.ndarray:
    """Joint rates that also ask the slow response for the commanded velocity (not in the
    thesis): q_dot + b N A^T (A A^T + lambda^2 I)^-1 (t_dot - J_eq q_dot), A = J_eq N, with
    N = I - J^T (J J^T)^-1 J the null space of the end-effector task J (3, n) (the GJM's
    position rows), J_eq (3, n) the equilibrium-aware Jacobian and b = ``weight``. A secondary
    task of strict priority: J q_dot is unchanged, and in the null space the joints move so
    that the end-effector, once the base has settled at its equilibrium, moves as commanded
    too, which keeps the quasi-static loop gain J_eq J# positive where the GJM alone lets it
    turn negative (the slow drifts of ``baselines.stability.quasi_static_loop_gains``)."""
    N = null_space_projector(J)
    A = J_eq @ N
    step = np.linalg.solve(A @ A.T + damping * np.eye(A.shape[0]), t_dot - J_eq @ q_dot)
    return q_dot + weight * (N @ (A.T @ step))
