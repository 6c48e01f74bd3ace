"""Thrust allocation through B(q) for the thruster parts' kernels (eq. 3.59-3.61 with the
numerical filtering of eq. 3.46; the numpy reference is
:func:`baselines.allocation.allocate_thrust`)."""

from __future__ import annotations

from typing import Any, NamedTuple

import numba

from baselines.compiled_attitude import _filtered_pseudoinverse


class Allocation(NamedTuple):
    """``max_thrust`` (n_t,) [N], each thruster's limit, and the numerical filtering's
    ``epsilon`` and ``lambda_n`` (eq. 3.46; :data:`baselines.allocation.ALLOCATION_EPSILON`,
    :data:`~baselines.allocation.ALLOCATION_LAMBDA_N`)."""

    max_thrust: Any
    epsilon: float
    lambda_n: float


@numba.njit(cache=True, error_model="numpy")
def allocate_thrust(B, wrench, allocation, out):  # pragma: no cover - compiled
    """Thruster actions in [-1, 1] for a base wrench (6,) [N, N m] in F_0 into ``out``
    (n_t,): the filtered pseudoinverse of B(q) (6, n_t), the thrusts scaled down together when
    one exceeds its limit."""
    thrusts = _filtered_pseudoinverse(B, wrench, allocation.epsilon, allocation.lambda_n)
    max_thrust = allocation.max_thrust
    overload = 0.0
    for i in range(thrusts.shape[0]):
        overload = max(overload, abs(thrusts[i]) / max_thrust[i])
    if overload > 1.0:
        thrusts /= overload
    for i in range(thrusts.shape[0]):
        out[i] = thrusts[i] / max_thrust[i]
