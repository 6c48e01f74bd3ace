"""The attitude-damping wrench and the thrust allocation of the controller kernels, numba.

:func:`attitude_wrench` does what the numpy modules do in about fifteen calls: the predicted
equilibrium orientation (:func:`baselines.hydrostatics.equilibrium_from_centers`, eq.
3.21-3.24), the restoring moment (eq. 3.13-3.16) and the quaternion PD
(:func:`baselines.attitude.attitude_pd`, eq. 3.33); :func:`_filtered_pseudoinverse` is the
allocation's numerical filtering (:func:`baselines.allocation.allocate_thrust`, eq. 3.46,
3.60). The numpy modules stay the documented reference; ``tests/test_controller.py`` holds the
two equal. The small linear algebra is :mod:`usm_gym.compiled_linalg`'s.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from usm_gym.compiled_linalg import cholesky_solve, matmul, quaternion_from_matrix, symmetric_eigen
from usm_gym.design_kernels import restoring_moment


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
    error = quaternion_from_matrix(matmul(equilibrium_from_centers(com, cob, R_I0).T, R_I0))
    restoring = restoring_moment(R_I0, com, cob, weight, buoyancy)
    wrench = np.zeros(6)
    for i in range(3):
        wrench[3 + i] = -kd * omega[i] - kp * error[1 + i] + restoring[i]
    return wrench


@numba.njit(cache=True)
def equilibrium_from_centers(com, cob, R_I0):  # pragma: no cover - compiled
    """^IR_0,eq of eq. 3.24 (:func:`baselines.hydrostatics.equilibrium_from_centers`): ``R_I0``
    turned about a horizontal axis until the COB is above the COM (both (3,) [m] in F_0)."""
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
    return matmul(matmul(m2, m1.T), R_I0)


@numba.njit(cache=True)
def _frame(x, z):  # pragma: no cover - compiled
    """Rotation with columns (x, z x x, z) (eq. 3.21-3.23)."""
    frame = np.empty((3, 3))
    y = np.array([z[1] * x[2] - z[2] * x[1], z[2] * x[0] - z[0] * x[2], z[0] * x[1] - z[1] * x[0]])
    for i in range(3):
        frame[i, 0], frame[i, 1], frame[i, 2] = x[i], y[i], z[i]
    return frame


@numba.njit(cache=True)
def _filtered_pseudoinverse(B, wrench, epsilon, lambda_n):  # pragma: no cover - compiled
    """u = B^T (B B^T + lambda_n^2 sum_{sigma_i < epsilon} u_i u_i^T)^-1 tau (eq. 3.46 with
    lambda_d = 0, as :func:`baselines.allocation.allocate_thrust`)."""
    normal = matmul(B, B.T)
    values, vectors = symmetric_eigen(normal)
    system = normal.copy()
    for k in range(values.shape[0]):
        if values[k] < epsilon**2:
            for i in range(system.shape[0]):
                for j in range(system.shape[0]):
                    system[i, j] += lambda_n**2 * vectors[i, k] * vectors[j, k]
    x = cholesky_solve(system, wrench)
    return matmul(B.T, x.reshape(-1, 1))[:, 0]


