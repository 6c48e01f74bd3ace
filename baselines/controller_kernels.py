"""The controllers' parts as numba kernels: the one implementation of their control law.

A controller (:class:`baselines.controller.Controller`) composes a joint part (an end-effector
task on the generalized or the fixed-base Jacobian, an optional base-rate task, a solver with
joint-limit weights and damping, optional servo compensation), whose kernels these are, and a
thruster part, whose kernels are its own (:mod:`baselines.thrusters`). :func:`control_step`
computes one observation's joint actions from the design model's quantities in F_0
(:func:`design_quantities`); both the compiled path (one call per ``predict``, with the design
kinematics through MuJoCo's C functions: :mod:`baselines.compiled_controller`) and the Python
path (the design model's Python queries, then this kernel) call it. The numpy modules
(:mod:`baselines.ik`, :mod:`baselines.feedback`, :mod:`baselines.joint_limits`,
:mod:`baselines.attitude`, :mod:`baselines.allocation`, :mod:`usm_gym.kinematics`) are the
documented equations the tests hold these kernels equal to.

The joint kernels read the parts themselves (:class:`JointKernelParts`: the named tuples of
:mod:`baselines.joints` and :mod:`baselines.estimators`, which numba types field by field) and
what the composition adds (:class:`Composition`).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numba
import numpy as np

from baselines.compiled_ik import (
    damped_least_squares,
    joint_limit_weights,
    numerical_filtering,
    pseudoinverse,
    weighted_damped_least_squares,
    weighted_pseudoinverse,
)
from baselines.estimators import fused_fix_observation
from baselines.ik import LAMBDA_MIN, LAMBDA_N, PROJECTION_DAMPING, QUASI_STATIC_DAMPING
from baselines.observation_fields import (
    BASE_ANG_VEL,
    BASE_QUAT,
    EE_POS,
    EE_QUAT,
    EE_TWIST,
    JOINT_POS,
    JOINT_VEL,
    PHASE,
    REF_ANG_VEL,
    REF_POS,
    REF_QUAT,
    REF_VEL,
)
from baselines.reference_hold import counted_hold_level
from usm_gym.compiled_linalg import (
    cholesky_factor,
    cholesky_solve,
    cholesky_substitute,
    matmul,
    rotation_from_quaternion,
    rotation_vector,
)
from usm_gym.design_kernels import (
    equilibrium_aware_jacobian,
    free_floating_jacobians,
    mass_and_buoyancy_centers,
    thrust_matrix,
)

FEEDBACK_MODES = ("none", "velocity", "position")
JACOBIANS = ("generalized", "fixed_base", "equilibrium")
"""The end-effector task's Jacobian: the GJM (eq. 3.5), the fixed-base ^IR_0 J_g^0 (eq. 2.11),
or the GJM blended with the equilibrium-aware Jacobian
(:func:`usm_gym.kinematics.equilibrium_aware_jacobian`, position tasks)."""
SOLVERS = ("weighted_dls", "dls", "pseudoinverse", "weighted_pseudoinverse", "numerical_filtering")
"""Velocity-level IK of :mod:`baselines.ik`, in that order of codes."""

STATE_SWITCHES = ("attitude_on", "limit_known", "base_known", "servo_known")
"""Per-environment flags: attitude damping switched on, a joint-limit gradient stored, a base
setpoint stored, a servo setpoint tracked."""


class Composition(NamedTuple):
    """What a controller's parts make it read and do beyond their own fields: a base-rate
    task, a joint-centering task, joint limits the solver keeps, servo compensation, and
    whether the COM's and COB's Jacobians and the momentum are read (the "equilibrium"
    Jacobian, the quasi-static task, mass-centre keeping)."""

    base_rate: bool
    centering: bool
    limit_keeping: bool
    servo_compensation: bool
    center_quantities: bool


class JointConstants(NamedTuple):
    """The robot's constants the joint kernels read: ``max_joint_speed`` [rad/s], the
    control step ``control_dt`` [s], the servo's ``servo_time_constant`` [s] and the joint
    limits ``lower``, ``upper`` (8,) [rad]."""

    max_joint_speed: float
    control_dt: float
    servo_time_constant: float
    lower: np.ndarray
    upper: np.ndarray


class JointKernelParts(NamedTuple):
    """What the joint kernels read of a controller's parts, each as checked, under its own
    names, its choices as their codes (numba types numbers in a named tuple at a fraction of a
    microsecond a call, and strings at about 20): the
    :class:`~baselines.joints.EndEffectorTask` ``task`` (``jacobian`` an index into
    :data:`JACOBIANS`, ``feedback`` into :data:`FEEDBACK_MODES`, ``task_dof`` resolved), the
    :class:`~baselines.joints.BaseRateTask` ``base_rate`` and the
    :class:`~baselines.joints.JointCentering` ``centering``, the
    :class:`~baselines.joints.JointLimitKeeping` ``limits`` (each unread without one), the
    :class:`~baselines.joints.JointSolver` ``solver`` (``method`` an index into
    :data:`SOLVERS`), the estimator part
    :class:`~baselines.estimators.EndEffectorFix` ``fix`` and the :class:`JointConstants`
    ``robot``."""

    task: tuple
    base_rate: tuple
    centering: tuple
    limits: tuple
    solver: tuple
    fix: tuple
    robot: JointConstants


# --- the design model's quantities ----------------------------------------------------------
@numba.njit(cache=True, error_model="numpy")
def design_quantities(
    full, jacp, jacr, base_dof, joint_dofs, subtree_com, site_xmat, site_xpos, base_body,
    cob_sites, volume_weights, thruster_sites,
):  # pragma: no cover - compiled
    """(J*_0 (6, 8), base angular Jacobian in F_0 (3, 8), J_g^0 (6, 8), COM (3,), COB (3,),
    B(q) (6, n_t)) from MuJoCo's full mass matrix, the end-effector site Jacobian and the site
    poses of the design model (:mod:`usm_gym.design_kernels`)."""
    gjm, base_angular, fixed = free_floating_jacobians(full, jacp, jacr, base_dof, joint_dofs)
    com, cob = mass_and_buoyancy_centers(subtree_com, site_xpos, base_body, cob_sites,
                                         volume_weights)
    B = thrust_matrix(site_xmat, site_xpos, thruster_sites)
    return gjm, base_angular, fixed, com, cob, B


# --- one control step -----------------------------------------------------------------------
@numba.njit(cache=True, error_model="numpy")
def control_step(
    observation, fields, composition, parts, gjm_0, base_angular_0, fixed_0, com, cob,
    com_jacobian_0, cob_jacobian_0, ee_0, momentum_0, switches, limit_magnitude,
    servo_setpoint, held, action, acted,
):  # pragma: no cover - compiled; the numpy modules are the reference it is tested against
    """The joint part's actions for one observation into ``action[:n_q]``, updating this
    environment's state (``switches`` (4,), ``limit_magnitude`` (8,), ``servo_setpoint``
    (8,), ``held`` (1,): how long the reference has held its last point [s]), and the
    observation it acted on (the end-effector position fused where the
    :class:`~baselines.estimators.EndEffectorFix` fuses it) into ``acted`` (obs_dim,), for the
    thruster part that follows; ``parts`` a :class:`JointKernelParts`.
    ``com_jacobian_0``, ``cob_jacobian_0`` (3, 8) and ``ee_0`` (3,), in F_0, are read by the
    "equilibrium" Jacobian and the quasi-static task only (``ee_0`` also by the fused fix),
    ``com_jacobian_0`` and ``momentum_0`` (6, 6 + 8: the base rows of the design model's mass
    matrix, plus added mass for the hydrodynamic GJM) by mass-centre keeping (and the
    "equilibrium" Jacobian) only."""
    n_joints = parts.robot.lower.shape[0]
    task = parts.task
    R_I0 = rotation_from_quaternion(observation[fields[BASE_QUAT] : fields[BASE_QUAT] + 4])
    if parts.fix.weight != 1.0:
        observation = fused_fix_observation(observation, fields, parts.fix, R_I0, ee_0)
    q = observation[fields[JOINT_POS] : fields[JOINT_POS] + n_joints]
    J, t_dot = end_effector_task(observation, fields, task, R_I0, gjm_0, fixed_0, com_jacobian_0,
                                  cob_jacobian_0, ee_0, com, cob, momentum_0)
    if composition.base_rate:
        J, t_dot = with_base_rate_task(observation, fields, parts.base_rate, R_I0,
                                       base_angular_0, J, t_dot)
    rates = solve_joint_rates(parts.solver, J, t_dot, q, parts.robot, switches,
                              limit_magnitude)
    if task.quasi_static_weight > 0.0:
        J_eq = equilibrium_aware_jacobian(R_I0, np.ascontiguousarray(fixed_0[:3]),
                                          com_jacobian_0, cob_jacobian_0, ee_0, com, cob,
                                          momentum_0)
        rates = quasi_static_correction(np.ascontiguousarray(J[:3]), J_eq, t_dot[:3], rates,
                                        task.quasi_static_weight)
    if composition.centering:
        centering = parts.centering
        k = centering.gain * counted_hold_level(centering.after_reference, centering.ramp,
                                                observation[fields[PHASE]],
                                                parts.robot.control_dt, held, 0)
        if k > 0.0:
            rates = joint_centering(np.ascontiguousarray(J[: task.task_dof]), rates, q,
                                    parts.robot.lower, parts.robot.upper, k)
    if composition.limit_keeping:
        setpoint = q.copy()
        if fields[JOINT_VEL] >= 0:
            setpoint += parts.robot.servo_time_constant * observation[
                fields[JOINT_VEL] : fields[JOINT_VEL] + n_joints]
        rates = keep_joint_limits(np.ascontiguousarray(J[: task.task_dof]), rates, setpoint,
                                  parts.robot.lower, parts.robot.upper, parts.robot.control_dt,
                                  parts.limits.margin)
    joint_actions(composition, parts.robot, rates, q, switches, servo_setpoint, action)
    acted[:] = observation


@numba.njit(cache=True, error_model="numpy")
def end_effector_task(
    observation, fields, task, R_I0, gjm_0, fixed_0, com_jacobian_0,
    cob_jacobian_0, ee_0, com, cob, momentum_0,
):  # pragma: no cover - compiled
    """(J (task_dof, 8) in F_I, commanded task velocity (task_dof,)): the GJM or the fixed-base
    Jacobian rotated by ^IR_0, or the GJM blended with the equilibrium-aware Jacobian, and the
    reference with feedback (eq. 3.27, 3.29)."""
    J0 = fixed_0 if task.jacobian == 1 else gjm_0
    task_dof = task.task_dof
    J = np.zeros((task_dof, J0.shape[1]))
    for block in range(task_dof // 3):
        for r in range(3):
            for j in range(J0.shape[1]):
                for k in range(3):
                    J[3 * block + r, j] += R_I0[r, k] * J0[3 * block + k, j]
    if task.jacobian == 2:
        J_eq = equilibrium_aware_jacobian(R_I0, np.ascontiguousarray(fixed_0[:3]),
                                          com_jacobian_0, cob_jacobian_0, ee_0, com, cob,
                                          momentum_0)
        b = task.blend
        J[:3] = (1.0 - b) * J[:3] + b * J_eq
    t_dot = task_velocity(observation, fields, task.feedback, task_dof,
                          task.position_gain, task.orientation_gain, task.velocity_gain)
    return J, t_dot


@numba.njit(cache=True, error_model="numpy")
def task_velocity(
    observation, fields, feedback, task_dof, gain, gain_o, gain_v
):  # pragma: no cover - compiled
    """Commanded task velocity: the reference (feedback 0), velocity feedback t_d + (t_d - t_m)
    (1, eq. 3.27) or CLIK t_d_dot + K (t_d - t_m) (2, eq. 3.29; orientation by the rotation
    vector of ^IR_d ^IR_E^T) plus D (t_d_dot - t_m_dot), D = ``gain_v``."""
    t_dot = np.empty(task_dof)
    ref_vel, twist = fields[REF_VEL], fields[EE_TWIST]
    for c in range(3):
        desired = observation[ref_vel + c]
        if feedback == 1:
            t_dot[c] = 2.0 * desired - observation[twist + c]
        elif feedback == 2:
            t_dot[c] = desired + gain * (
                observation[fields[REF_POS] + c] - observation[fields[EE_POS] + c]
            ) + gain_v * (desired - observation[twist + c])
        else:
            t_dot[c] = desired
    if task_dof == 6:
        error = np.zeros(3)
        if feedback == 2:
            R_d = rotation_from_quaternion(observation[fields[REF_QUAT] : fields[REF_QUAT] + 4])
            R_E = rotation_from_quaternion(observation[fields[EE_QUAT] : fields[EE_QUAT] + 4])
            error = rotation_vector(matmul(R_d, R_E.T))
        for c in range(3):
            desired = observation[fields[REF_ANG_VEL] + c]
            if feedback == 1:
                t_dot[3 + c] = 2.0 * desired - observation[twist + 3 + c]
            elif feedback == 2:
                t_dot[3 + c] = desired + gain_o * error[c] + gain_v * (
                    desired - observation[twist + 3 + c]
                )
            else:
                t_dot[3 + c] = desired
    return t_dot


@numba.njit(cache=True, error_model="numpy")
def with_base_rate_task(
    observation, fields, base_rate, R_I0, base_angular_0, J, t_dot
):  # pragma: no cover - compiled
    """[J; w J_b] and [t; -w k omega_0]: the base-rate task stacked under the end-effector
    task, J_b = ^IR_0 (base angular Jacobian in F_0), omega_0 the base's angular velocity in
    F_I (``base_rate`` a :class:`baselines.joints.BaseRateTask`)."""
    m, n = J.shape
    w, k = base_rate.weight, base_rate.gain
    stacked = np.empty((m + 3, n))
    target = np.empty(m + 3)
    stacked[:m], target[:m] = J, t_dot
    measured = observation[fields[BASE_ANG_VEL] : fields[BASE_ANG_VEL] + 3]
    for r in range(3):
        omega = 0.0
        for c in range(3):
            omega += R_I0[r, c] * measured[c]
        target[m + r] = -w * k * omega
        for j in range(n):
            value = 0.0
            for c in range(3):
                value += R_I0[r, c] * base_angular_0[c, j]
            stacked[m + r, j] = w * value
    return stacked, target


@numba.njit(cache=True, error_model="numpy")
def null_space_projector(J):  # pragma: no cover - compiled
    """:func:`baselines.ik.null_space_projector`: I - J^T (J J^T + delta I)^-1 J (n, n)."""
    m, n = J.shape
    gram = matmul(J, J.T)
    for i in range(m):
        gram[i, i] += PROJECTION_DAMPING
    factor = cholesky_factor(gram)
    projector = np.eye(n)
    for j in range(n):
        column = cholesky_substitute(factor, np.ascontiguousarray(J[:, j]))
        for r in range(n):
            for k in range(m):
                projector[r, j] -= J[k, r] * column[k]
    return projector


@numba.njit(cache=True, error_model="numpy")
def quasi_static_correction(J, J_eq, t_dot, rates, weight):  # pragma: no cover - compiled
    """:func:`baselines.ik.quasi_static_correction` (its damping constants)."""
    m, n = J.shape
    projector = null_space_projector(J)
    A = matmul(J_eq, projector)
    normal = matmul(A, A.T)
    residual = t_dot.copy()
    for i in range(m):
        normal[i, i] += QUASI_STATIC_DAMPING
        for j in range(n):
            residual[i] -= J_eq[i, j] * rates[j]
    step = cholesky_solve(normal, residual)
    pulled = np.zeros(n)
    for j in range(n):
        for i in range(m):
            pulled[j] += A[i, j] * step[i]
    corrected = rates.copy()
    for r in range(n):
        for j in range(n):
            corrected[r] += weight * projector[r, j] * pulled[j]
    return corrected


@numba.njit(cache=True, error_model="numpy")
def joint_centering(J, rates, q, lower, upper, gain):  # pragma: no cover - compiled
    """:func:`baselines.ik.joint_centering`: rates - k N (q - c), c the range's middle."""
    n = rates.shape[0]
    projector = null_space_projector(J)
    corrected = rates.copy()
    for r in range(n):
        for j in range(n):
            corrected[r] -= gain * projector[r, j] * (q[j] - 0.5 * (lower[j] + upper[j]))
    return corrected


@numba.njit(cache=True, error_model="numpy")
def keep_joint_limits(J, rates, setpoint, lower, upper, dt, margin):  # pragma: no cover
    """:func:`baselines.ik.keep_joint_limits` (damping ``LAMBDA_MIN`` squared): rates
    bounded so that no setpoint leaves its limits less the margin, the task velocity that
    loses asked of the free joints."""
    n, m = rates.shape[0], J.shape[0]
    band = margin * (upper - lower)
    high, low = (upper - band - setpoint) / dt, (lower + band - setpoint) / dt
    kept = rates.copy()
    free = np.ones(n, dtype=np.bool_)
    for _ in range(n):
        lost = np.zeros(m)
        changed = False
        for i in range(n):
            bound = min(max(kept[i], low[i]), high[i])
            if free[i] and bound != kept[i]:
                for r in range(m):
                    lost[r] += J[r, i] * (kept[i] - bound)
                kept[i] = bound
                free[i] = False
                changed = True
        if not changed:
            break
        gram = LAMBDA_MIN**2 * np.eye(m)
        for i in range(n):
            if free[i]:
                for r in range(m):
                    for c in range(m):
                        gram[r, c] += J[r, i] * J[c, i]
        step = cholesky_solve(gram, lost)
        for i in range(n):
            if free[i]:
                for r in range(m):
                    kept[i] += J[r, i] * step[r]
    return kept


@numba.njit(cache=True, error_model="numpy")
def solve_joint_rates(
    solver, J, t_dot, q, robot, switches, limit_magnitude
):  # pragma: no cover - compiled
    """Joint rates [rad/s] from the chosen solver (:data:`SOLVERS`; ``solver`` a
    :class:`baselines.joints.JointSolver`), with the joint-limit weights (eq. 3.50 or 3.54)
    for the weighted ones; the numerical-filtering solver's damping is :mod:`baselines.ik`'s
    (``LAMBDA_N``, ``LAMBDA_MIN``)."""
    method = solver.method
    if method == 1:
        return damped_least_squares(J, t_dot, solver.epsilon, solver.lambda_max)
    if method == 2:
        return pseudoinverse(J, t_dot)
    if method == 4:
        return numerical_filtering(J, t_dot, solver.epsilon, LAMBDA_N, LAMBDA_MIN)
    offset = method == 0
    weights = joint_limit_weights(q, robot.lower, robot.upper, solver.limit_alpha,
                                  limit_magnitude, switches[1], offset)
    switches[1] = True
    if offset:
        return weighted_damped_least_squares(J, t_dot, weights, solver.lambda_w, solver.epsilon,
                                             solver.lambda_max, solver.lambda_min)
    return weighted_pseudoinverse(J, t_dot, weights)


@numba.njit(cache=True, error_model="numpy")
def joint_actions(
    composition, robot, rates, q, switches, servo_setpoint, action
):  # pragma: no cover - compiled
    """Joint rates as actions in [-1, 1] into ``action[:8]``, scaled down together if one
    saturates; with servo compensation the setpoint leads the first-order servo:
    target q + qdot dt / (1 - exp(-dt / tau)), clipped to the limits (``robot`` the
    :class:`JointConstants`)."""
    lower, upper = robot.lower, robot.upper
    n = rates.shape[0]
    if not composition.servo_compensation:
        peak = 0.0
        for i in range(n):
            action[i] = rates[i] / robot.max_joint_speed
            peak = max(peak, abs(action[i]))
        if peak > 1.0:
            for i in range(n):
                action[i] /= peak
        return
    if not switches[3]:
        servo_setpoint[:] = q
        switches[3] = True
    dt, speed = robot.control_dt, robot.max_joint_speed
    lead = dt / -math.expm1(-dt / robot.servo_time_constant)
    peak = 0.0
    for i in range(n):
        target = min(max(q[i] + rates[i] * lead, lower[i]), upper[i])
        action[i] = (target - servo_setpoint[i]) / (speed * dt)
        peak = max(peak, abs(action[i]))
    for i in range(n):
        if peak > 1.0:
            action[i] /= peak
        servo_setpoint[i] = min(max(servo_setpoint[i] + action[i] * speed * dt, lower[i]),
                                upper[i])
