"""The design model's quantities from MuJoCo's outputs, compiled with numba: the one
implementation that :class:`usm_gym.design_kinematics.DesignKinematics` (from Python) and the
compiled controllers (:mod:`baselines.compiled_controller`) call. :mod:`usm_gym.kinematics` is the
numpy reference of the same equations; ``tests/test_design_kinematics.py`` holds them equal.

Every input is the design model's, whose base sits at the world origin with the identity
orientation, so MuJoCo's world coordinates are the base frame F_0.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from usm_gym.compiled_linalg import cholesky_factor, cholesky_substitute, matmul


@numba.njit(cache=True, error_model="numpy")
def free_floating_jacobians(full, jacp, jacr, base_dof, joint_dofs):  # pragma: no cover
    """(J*_0 (6, n), base angular Jacobian (3, n), J_g^0 (6, n)) in F_0 from MuJoCo's full mass
    matrix (nv, nv) (plus the added mass for the hydrodynamic GJM) and the end-effector site
    Jacobian rows ``jacp``, ``jacr`` (3, nv).

    Zero momentum M_bb nu_b + M_bq qdot = 0 gives nu_b = -M_bb^-1 M_bq qdot (section 3.1.1): its
    angular rows are the base angular Jacobian, and J* = J_q - J_b M_bb^-1 M_bq (eq. 3.5);
    J_g^0 = J_q, the joint columns with the base held (eq. 2.11).
    """
    n_joints = joint_dofs.shape[0]
    factor = cholesky_factor(full[base_dof : base_dof + 6, base_dof : base_dof + 6])
    gjm = np.empty((6, n_joints))
    base_angular = np.empty((3, n_joints))
    fixed = np.empty((6, n_joints))
    jacobian = np.empty((6, full.shape[0]))
    jacobian[:3], jacobian[3:] = jacp, jacr
    for j in range(n_joints):  # M_bb factored once, solved for each column of M_bq
        column = cholesky_substitute(factor, full[base_dof : base_dof + 6, joint_dofs[j]])
        for r in range(6):
            value = jacobian[r, joint_dofs[j]]
            fixed[r, j] = value
            for b in range(6):
                value -= jacobian[r, base_dof + b] * column[b]
            gjm[r, j] = value
        for r in range(3):
            base_angular[r, j] = -column[3 + r]
    return gjm, base_angular, fixed


@numba.njit(cache=True)
def mass_and_buoyancy_centers(
    subtree_com, site_xpos, base_body, cob_sites, volume_weights
):  # pragma: no cover - compiled
    """Total COM (the base's subtree COM) and COB (the volume-weighted link COB sites) in F_0
    [m] (eq. 3.17-3.20)."""
    com = subtree_com[base_body].copy()
    cob = np.zeros(3)
    for k in range(cob_sites.shape[0]):
        for c in range(3):
            cob[c] += volume_weights[k] * site_xpos[cob_sites[k], c]
    return com, cob


@numba.njit(cache=True)
def thrust_matrix(site_xmat, site_xpos, sites):  # pragma: no cover - compiled
    """B(q), (6, n_t): column i is (d_i, p_i x d_i), d_i the x axis of thruster site i
    (eq. 3.55-3.58)."""
    B = np.empty((6, sites.shape[0]))
    for column in range(sites.shape[0]):
        site = sites[column]
        d = site_xmat[site, 0::3]
        p = site_xpos[site]
        B[0, column], B[1, column], B[2, column] = d[0], d[1], d[2]
        B[3, column] = p[1] * d[2] - p[2] * d[1]
        B[4, column] = p[2] * d[0] - p[0] * d[2]
        B[5, column] = p[0] * d[1] - p[1] * d[0]
    return B


@numba.njit(cache=True)
def restoring_moment(R_I0, com, cob, weight, buoyancy):  # pragma: no cover - compiled
    """The rotational part of g (eq. 3.16) in F_0 [N m]: -(com x W + cob x B), W = g m down,
    B = -rho g V down (``weight`` g m_tot, ``buoyancy`` rho g V_tot [N]), F_I's down axis in
    F_0 being the third row of ^IR_0."""
    moment = np.empty(3)
    for i in range(3):
        j, k = (i + 1) % 3, (i + 2) % 3
        com_moment = com[j] * R_I0[2, k] - com[k] * R_I0[2, j]
        cob_moment = cob[j] * R_I0[2, k] - cob[k] * R_I0[2, j]
        moment[i] = buoyancy * cob_moment - weight * com_moment
    return moment


@numba.njit(cache=True)
def restoring_forces(R_I0, com, cob, weight, buoyancy):  # pragma: no cover - compiled
    """^0g (6,) in F_0 [N, N m] (eq. 3.13-3.16): -(W + B) and :func:`restoring_moment`."""
    g = np.empty(6)
    moment = restoring_moment(R_I0, com, cob, weight, buoyancy)
    for i in range(3):
        g[i] = (buoyancy - weight) * R_I0[2, i]
        g[3 + i] = moment[i]
    return g


@numba.njit(cache=True, error_model="numpy")
def equilibrium_aware_jacobian(
    R_I0, ee_jacobian, com_jacobian, cob_jacobian, ee, com, cob, momentum
):  # pragma: no cover - compiled; usm_gym.kinematics.equilibrium_aware_jacobian is the reference
    """J_eq (3, n) in F_I of :func:`usm_gym.kinematics.equilibrium_aware_jacobian`, from the
    fixed-base Jacobians of the end-effector, COM and COB (3, n), their positions (3,) and the
    base rows of the mass matrix (6, 6 + n), all in F_0."""
    n = ee_jacobian.shape[1]
    factor = cholesky_factor(np.ascontiguousarray(momentum[:3, :3]))
    # P_v^-1 times P_omega's and P_q's columns, and the locked-arm I_s (3, 3), I_m (3, n)
    eliminated = np.empty((3, 3 + n))
    for c in range(3 + n):
        eliminated[:, c] = cholesky_substitute(factor, np.ascontiguousarray(momentum[:3, 3 + c]))
    reduced = momentum[3:, 3:] - matmul(np.ascontiguousarray(momentum[3:, :3]), eliminated)
    I_s, I_m = reduced[:, :3].copy(), reduced[:, 3:].copy()
    offset = cob - com
    length = math.sqrt(offset[0] ** 2 + offset[1] ** 2 + offset[2] ** 2)
    rate = np.empty((3, n))
    if length < 1e-12:
        inertia = cholesky_factor(I_s)
        for j in range(n):
            rate[:, j] = -cholesky_substitute(inertia, I_m[:, j].copy())
    else:
        u = offset / length
        shift = cob_jacobian - com_jacobian
        for j in range(n):
            a = shift[:, j]
            rate[0, j] = -(u[1] * a[2] - u[2] * a[1]) / length
            rate[1, j] = -(u[2] * a[0] - u[0] * a[2]) / length
            rate[2, j] = -(u[0] * a[1] - u[1] * a[0]) / length
        column = matmul(I_s, rate) + I_m
        Iu = matmul(I_s, u.reshape(3, 1))[:, 0]
        denominator = u[0] * Iu[0] + u[1] * Iu[1] + u[2] * Iu[2]
        for j in range(n):
            spin = -(u[0] * column[0, j] + u[1] * column[1, j] + u[2] * column[2, j])
            for r in range(3):
                rate[r, j] += u[r] * spin / denominator
    J0 = np.empty((3, n))
    for j in range(n):
        for r in range(3):
            velocity = -eliminated[r, 3 + j]
            for k in range(3):
                velocity -= eliminated[r, k] * rate[k, j]
            J0[r, j] = ee_jacobian[r, j] + velocity
        J0[0, j] -= ee[1] * rate[2, j] - ee[2] * rate[1, j]
        J0[1, j] -= ee[2] * rate[0, j] - ee[0] * rate[2, j]
        J0[2, j] -= ee[0] * rate[1, j] - ee[1] * rate[0, j]
    return matmul(R_I0, J0)
