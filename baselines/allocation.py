"""Thrust allocation with the configuration-dependent thrust matrix B(q) (thesis section 3.5)."""

from __future__ import annotations

import numpy as np

from baselines.ik import numerical_filtering

ALLOCATION_EPSILON = 0.05
"""Singular value of B(q) below which the allocation damps a direction."""
ALLOCATION_LAMBDA_N = 0.05
"""Damping of those directions (eq. 3.46)."""


def allocate_thrust(
    B: np.ndarray,
    wrench: np.ndarray,
    max_thrust: np.ndarray,
    epsilon: float = ALLOCATION_EPSILON,
    lambda_n: float = ALLOCATION_LAMBDA_N,
) -> np.ndarray:
    """Thruster forces u [N] for the wrench tau = B u (eq. 3.59-3.61).

    The pseudoinverse u = B^T (B B^T)^-1 tau of eq. 3.60-3.61, with numerical filtering (eq.
    3.46): directions whose singular value falls below ``epsilon`` are damped by ``lambda_n``
    and the others are left exact. So a full-rank B gives B u = tau, and a rank-deficient one
    (the straight USM cannot roll with Table A.3's thrusters) gives bounded thrusts that realise
    the reachable part of tau exactly. If any thrust exceeds its limit, the whole vector is
    scaled down, which keeps the wrench's direction.

    Args:
        B: (6, n_t) thrust configuration matrix.
        wrench: (6,) desired wrench [N, N m] in B's frame.
        max_thrust: (n_t,) thrust limits [N].
    """
    thrusts = numerical_filtering(B, wrench, epsilon, lambda_n, lambda_d=0.0)
    overload = np.max(np.abs(thrusts) / max_thrust)
    return thrusts / overload if overload > 1.0 else thrusts
