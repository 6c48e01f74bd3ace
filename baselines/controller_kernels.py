"""The controllers' parts as numba kernels: the one implementation of their control law.

A controller (:class:`baselines.controller.Controller`) composes a joint part (an end-effector
task on the generalized or the fixed-base Jacobian, an optional base-rate task, a solver with
joint-limit weights and damping, optional servo compensation) and a thruster part (none,
attitude damping toward the predicted equilibrium, base stationkeeping, or keeping the robot's
centre of mass where it started). :func:`control_step`
computes one observation's action from the design model's quantities in F_0
(:func:`design_quantities`); both the compiled path (one call per ``predict``, with the design
kinematics through MuJoCo's C functions: :mod:`baselines.compiled_controller`) and the Python
path (the design model's Python queries, then this kernel) call it. The numpy modules
(:mod:`baselines.ik`, :mod:`baselines.feedback`, :mod:`baselines.joint_limits`,
:mod:`baselines.attitude`, :mod:`baselines.allocation`, :mod:`usm_gym.kinematics`) are the
documented equations the tests hold these kernels equal to.

Each part reads its gains from :class:`Gains` and its choice from :class:`Composition`, named
tuples that numba types field by field.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numba
import numpy as np

from baselines.compiled_attitude import _filtered_pseudoinverse, attitude_wrench
from baselines.ik import PROJECTION_DAMPING, QUASI_STATIC_DAMPING
from usm_gym.compiled_linalg import (
    cholesky_factor,
    cholesky_solve,
    cholesky_substitute,
    matmul,
    quaternion_from_matrix,
    rotation_from_quaternion,
    rotation_vector,
    symmetric_eigen,
)
from usm_gym.design_kernels import (
    equilibrium_aware_jacobian,
    free_floating_jacobians,
    mass_and_buoyancy_centers,
    restoring_forces,
    thrust_matrix,
)

FIELDS = (
    "joint_pos", "base_pos", "base_quat", "base_lin_vel", "base_ang_vel", "ee_pos", "ee_quat",
    "ee_twist", "ref_pos", "ref_vel", "ref_quat", "ref_ang_vel", "phase", "joint_vel",
)
"""The observation entries the kernels read, passed as start indices (-1: not in this env)."""
(
    JOINT_POS, BASE_POS, BASE_QUAT, BASE_LIN_VEL, BASE_ANG_VEL, EE_POS, EE_QUAT, EE_TWIST,
    REF_POS, REF_VEL, REF_QUAT, REF_ANG_VEL, PHASE, JOINT_VEL,
) = range(len(FIELDS))

FEEDBACK_MODES = ("none", "velocity", "position")
JACOBIANS = ("generalized", "fixed_base", "equilibrium")
"""The end-effector task's Jacobian: the GJM (eq. 3.5), the fixed-base ^IR_0 J_g^0 (eq. 2.11),
or the GJM blended with the equilibrium-aware Jacobian
(:func:`usm_gym.kinematics.equilibrium_aware_jacobian`, position tasks)."""
SOLVERS = ("weighted_dls", "dls", "pseudoinverse", "weighted_pseudoinverse", "numerical_filtering")
"""Velocity-level IK of :mod:`baselines.ik`, in that order of codes."""
_SVD_SWEEPS = 60

STATE_SWITCHES = ("attitude_on", "limit_known", "base_known", "servo_known")
"""Per-environment flags: attitude damping switched on, a joint-limit gradient stored, a base
setpoint stored, a servo setpoint tracked."""


class Composition(NamedTuple):
    """Which parts a controller has, as codes (indices into the tuples above)."""

    task_dof: int
    feedback: int
    jacobian: int
    base_rate: bool
    solver: int
    servo_compensation: bool
    thrusters: int  # 0 none, 1 attitude damping, 2 stationkeeping, 3 mass-centre keeping
    attitude_after_reference: bool


class Gains(NamedTuple):
    """Every number the parts use, SI units.

    position_gain, orientation_gain: CLIK gains K [1/s] (eq. 3.29). epsilon, lambda_max,
    lambda_min: adaptive damping (eq. 3.43) and its floor. lambda_w, limit_alpha: joint-limit
    term (eq. 3.44, 3.52). base_rate_weight, base_rate_gain: the base-rate task's weight and
    rate [1/s]. attitude_kp [N m], attitude_kd [N m s] (eq. 3.33). station_kp [N/m], station_ko
    [N m], station_kd [N s/m, N m s] (Case 0), station_ki [N/(m s)], station_integral_limit
    [m s], station_restoring (the share of g compensated). max_joint_speed [rad/s], control_dt [s],
    servo_time_constant [s]. weight g m_tot, buoyancy rho g V_tot [N]. allocation_epsilon,
    allocation_lambda_n: numerical filtering of B(q) (eq. 3.46). numerical_lambda_n,
    numerical_lambda_d: the numerical-filtering solver's damping (eq. 3.46). equilibrium_blend:
    b in J = (1 - b) J* + b J_eq of the "equilibrium" Jacobian. velocity_gain: D of the
    velocity error added to CLIK (dimensionless). center_kp [N/m], center_kd [N s/m],
    center_ki [N/(m s)], center_integral_limit [m s], center_rate_kd [N m s], center_reach_kp
    [N/m], center_reach_time_constant [s]: mass-centre keeping; total_mass [kg].
    quasi_static_weight: b of the quasi-static secondary task
    (:func:`baselines.ik.quasi_static_correction`, 0: none). fix_weight: w of the measured
    end-effector fix in the fused fix (:func:`fused_fix_observation`, 1: the measured one).
    """

    position_gain: float
    orientation_gain: float
    epsilon: float
    lambda_max: float
    lambda_min: float
    lambda_w: float
    limit_alpha: float
    base_rate_weight: float
    base_rate_gain: float
    attitude_kp: float
    attitude_kd: float
    station_kp: float
    station_ko: float
    station_kd: float
    station_ki: float
    station_integral_limit: float
    station_restoring: float
    max_joint_speed: float
    control_dt: float
    servo_time_constant: float
    weight: float
    buoyancy: float
    allocation_epsilon: float
    allocation_lambda_n: float
    numerical_lambda_n: float
    numerical_lambda_d: float
    equilibrium_blend: float
    velocity_gain: float
    center_kp: float
    center_kd: float
    center_ki: float
    center_integral_limit: float
    center_rate_kd: float
    center_reach_kp: float
    center_reach_time_constant: float
    total_mass: float
    quasi_static_weight: float
    fix_weight: float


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
    observation, fields, composition, gains, gjm_0, base_angular_0, fixed_0, com, cob, B,
    com_jacobian_0, cob_jacobian_0, ee_0, momentum_0, joint_lower, joint_upper, max_thrust,
    switches, limit_magnitude, base_state, servo_setpoint, action,
):  # pragma: no cover - compiled; the numpy modules are the reference it is tested against
    """The action (n_q + n_t,) for one observation into ``action``, updating this
    environment's state (``switches`` (4,), ``limit_magnitude`` (8,), ``base_state`` (18,):
    the base setpoint ^IR_0 row-major and position, and the integral of the position error (or
    mass-centre keeping's, :func:`mass_center_wrench`), ``servo_setpoint`` (8,)).
    ``com_jacobian_0``, ``cob_jacobian_0`` (3, 8) and ``ee_0`` (3,), in F_0, are read by the
    "equilibrium" Jacobian and the quasi-static task only (``ee_0`` also by the fused fix),
    ``com_jacobian_0`` and ``momentum_0`` (6, 6 + 8: the base rows of the design model's mass
    matrix, plus added mass for the hydrodynamic GJM) by mass-centre keeping (and the
    "equilibrium" Jacobian) only."""
    n_joints = joint_lower.shape[0]
    R_I0 = rotation_from_quaternion(observation[fields[BASE_QUAT] : fields[BASE_QUAT] + 4])
    if gains.fix_weight != 1.0:
        observation = fused_fix_observation(observation, fields, gains.fix_weight, R_I0, ee_0)
    q = observation[fields[JOINT_POS] : fields[JOINT_POS] + n_joints]
    J, t_dot = end_effector_task(observation, fields, composition, gains, R_I0, gjm_0, fixed_0,
                                 com_jacobian_0, cob_jacobian_0, ee_0, com, cob, momentum_0)
    if composition.base_rate:
        J, t_dot = with_base_rate_task(observation, fields, gains, R_I0, base_angular_0, J, t_dot)
    rates = solve_joint_rates(composition, gains, J, t_dot, q, joint_lower, joint_upper,
                              switches, limit_magnitude)
    if gains.quasi_static_weight > 0.0:
        J_eq = equilibrium_aware_jacobian(R_I0, np.ascontiguousarray(fixed_0[:3]),
                                          com_jacobian_0, cob_jacobian_0, ee_0, com, cob,
                                          momentum_0)
        rates = quasi_static_correction(np.ascontiguousarray(J[:3]), J_eq, t_dot[:3], rates,
                                        gains.quasi_static_weight)
    joint_actions(composition, gains, rates, q, joint_lower, joint_upper, switches,
                  servo_setpoint, action)
    if composition.thrusters == 1:
        on = switches[0] or observation[fields[PHASE]] >= 1.0
        if on or not composition.attitude_after_reference:
            switches[0] = True
            omega = observation[fields[BASE_ANG_VEL] : fields[BASE_ANG_VEL] + 3].copy()
            wrench = attitude_wrench(R_I0, omega, com, cob, gains.attitude_kp,
                                     gains.attitude_kd, gains.weight, gains.buoyancy)
            allocate(B, wrench, max_thrust, gains, action[n_joints:])
    elif composition.thrusters == 2:
        wrench = stationkeeping_wrench(observation, fields, gains, R_I0, com, cob, switches,
                                       base_state)
        allocate(B, wrench, max_thrust, gains, action[n_joints:])
    elif composition.thrusters == 3:
        wrench = mass_center_wrench(observation, fields, gains, R_I0, com, com_jacobian_0,
                                    momentum_0, switches, base_state)
        allocate(B, wrench, max_thrust, gains, action[n_joints:])


@numba.njit(cache=True, error_model="numpy")
def fused_fix_observation(observation, fields, weight, R_I0, ee_0):  # pragma: no cover
    """A copy of ``observation`` whose end-effector position is w p_E,meas + (1 - w) (p_0,meas
    + ^IR_0 ^0p_E(q)), w = ``weight``, ``ee_0`` = ^0p_E (3,) of the design model
    (:func:`baselines.estimation.fused_end_effector_fix`)."""
    fused = observation.copy()
    ee, base = fields[EE_POS], fields[BASE_POS]
    for r in range(3):
        kinematic = observation[base + r]
        for k in range(3):
            kinematic += R_I0[r, k] * ee_0[k]
        fused[ee + r] = weight * observation[ee + r] + (1.0 - weight) * kinematic
    return fused


@numba.njit(cache=True, error_model="numpy")
def end_effector_task(
    observation, fields, composition, gains, R_I0, gjm_0, fixed_0, com_jacobian_0,
    cob_jacobian_0, ee_0, com, cob, momentum_0,
):  # pragma: no cover - compiled
    """(J (task_dof, 8) in F_I, commanded task velocity (task_dof,)): the GJM or the fixed-base
    Jacobian rotated by ^IR_0, or the GJM blended with the equilibrium-aware Jacobian, and the
    reference with feedback (eq. 3.27, 3.29)."""
    J0 = fixed_0 if composition.jacobian == 1 else gjm_0
    task_dof = composition.task_dof
    J = np.zeros((task_dof, J0.shape[1]))
    for block in range(task_dof // 3):
        for r in range(3):
            for j in range(J0.shape[1]):
                for k in range(3):
                    J[3 * block + r, j] += R_I0[r, k] * J0[3 * block + k, j]
    if composition.jacobian == 2:
        J_eq = equilibrium_aware_jacobian(R_I0, np.ascontiguousarray(fixed_0[:3]),
                                          com_jacobian_0, cob_jacobian_0, ee_0, com, cob,
                                          momentum_0)
        b = gains.equilibrium_blend
        J[:3] = (1.0 - b) * J[:3] + b * J_eq
    t_dot = task_velocity(observation, fields, composition.feedback, task_dof,
                          gains.position_gain, gains.orientation_gain, gains.velocity_gain)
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
    observation, fields, gains, R_I0, base_angular_0, J, t_dot
):  # pragma: no cover - compiled
    """[J; w J_b] and [t; -w k omega_0]: the base-rate task stacked under the end-effector
    task, J_b = ^IR_0 (base angular Jacobian in F_0), omega_0 the base's angular velocity in
    F_I (see :class:`baselines.controller.BaseRateTask`)."""
    m, n = J.shape
    w, k = gains.base_rate_weight, gains.base_rate_gain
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
def quasi_static_correction(J, J_eq, t_dot, rates, weight):  # pragma: no cover - compiled
    """:func:`baselines.ik.quasi_static_correction` (its damping constants)."""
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
def solve_joint_rates(
    composition, gains, J, t_dot, q, lower, upper, switches, limit_magnitude
):  # pragma: no cover - compiled
    """Joint rates [rad/s] from the chosen solver (:data:`SOLVERS`), with the joint-limit
    weights (eq. 3.50 or 3.54) for the weighted ones."""
    solver = composition.solver
    if solver == 1:
        return damped_least_squares(J, t_dot, gains.epsilon, gains.lambda_max)
    if solver == 2:
        return pseudoinverse(J, t_dot)
    if solver == 4:
        return numerical_filtering(J, t_dot, gains.epsilon, gains.numerical_lambda_n,
                                   gains.numerical_lambda_d)
    offset = solver == 0
    weights = limit_weights(q, lower, upper, gains.limit_alpha, limit_magnitude, switches[1],
                            offset)
    switches[1] = True
    if offset:
        return weighted_damped_least_squares(J, t_dot, weights, gains.lambda_w, gains.epsilon,
                                             gains.lambda_max, gains.lambda_min)
    return weighted_pseudoinverse(J, t_dot, weights)


@numba.njit(cache=True, error_model="numpy")
def joint_actions(
    composition, gains, rates, q, lower, upper, switches, servo_setpoint, action
):  # pragma: no cover - compiled
    """Joint rates as actions in [-1, 1] into ``action[:8]``, scaled down together if one
    saturates; with servo compensation the setpoint leads the first-order servo:
    target q + qdot dt / (1 - exp(-dt / tau)), clipped to the limits."""
    n = rates.shape[0]
    if not composition.servo_compensation:
        peak = 0.0
        for i in range(n):
            action[i] = rates[i] / gains.max_joint_speed
            peak = max(peak, abs(action[i]))
        if peak > 1.0:
            for i in range(n):
                action[i] /= peak
        return
    if not switches[3]:
        servo_setpoint[:] = q
        switches[3] = True
    dt, speed = gains.control_dt, gains.max_joint_speed
    lead = dt / -math.expm1(-dt / gains.servo_time_constant)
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


@numba.njit(cache=True, error_model="numpy")
def stationkeeping_wrench(
    observation, fields, gains, R_I0, com, cob, switches, base_state
):  # pragma: no cover - compiled
    """Full-pose quaternion PID of the base toward its pose at the episode's first step, with
    the restoring forces compensated (Case 0, plus an integral term): tau = -K_d nu -
    (^IR_0^T (K_p e + K_i int e dt), K_o sgn(eta~) eps~) + c g, e = p - p_d in F_I, in the base
    frame [N, N m]; the integral is clamped to +-``station_integral_limit`` per axis (anti-windup)
    and c = ``station_restoring``."""
    position = observation[fields[BASE_POS] : fields[BASE_POS] + 3]
    if not switches[2]:
        for i in range(3):
            for j in range(3):
                base_state[3 * i + j] = R_I0[i, j]
            base_state[9 + i] = position[i]
            base_state[12 + i] = 0.0
        switches[2] = True
    limit = gains.station_integral_limit
    for i in range(3):
        accumulated = base_state[12 + i] + (position[i] - base_state[9 + i]) * gains.control_dt
        base_state[12 + i] = min(max(accumulated, -limit), limit)
    R_d = base_state[:9].reshape((3, 3))
    error = quaternion_from_matrix(matmul(R_d.T, R_I0))
    velocity = observation[fields[BASE_LIN_VEL] : fields[BASE_LIN_VEL] + 3]
    omega = observation[fields[BASE_ANG_VEL] : fields[BASE_ANG_VEL] + 3]
    c = gains.station_restoring
    g = restoring_forces(R_I0, com, cob, gains.weight, gains.buoyancy)
    wrench = np.empty(6)
    for i in range(3):
        offset, integral = 0.0, 0.0
        for k in range(3):
            offset += R_I0[k, i] * (position[k] - base_state[9 + k])
            integral += R_I0[k, i] * base_state[12 + k]
        force = -gains.station_kp * offset - gains.station_ki * integral
        wrench[i] = force - gains.station_kd * velocity[i] + c * g[i]
        moment = -gains.station_ko * error[1 + i] - gains.station_kd * omega[i]
        wrench[3 + i] = moment + c * g[3 + i]
    return wrench


@numba.njit(cache=True, error_model="numpy")
def mass_center_wrench(
    observation, fields, gains, R_I0, com, com_jacobian_0, momentum_0, switches, base_state
):  # pragma: no cover - compiled
    """PID of the robot's momentum centre toward where it was at the episode's first step
    (:func:`baselines.attitude.mass_center_keeping`, :class:`baselines.MassCenterKeeping`):
    f = -^IR_0^T (K_p e + K_i int e dt) - K_d P / m at the centre of mass ^0r_c, moment
    ^0r_c x f - K_w omega, in the base frame [N, N m], with the reach push K_r (x_0 . (p_d -
    p^_e)) x_0 in f (K_r = ``center_reach_kp``; p^_e the complementary filter of the measured
    end-effector position and velocity, :func:`baselines.estimation.complementary_position`,
    kept at ``base_state[:3]``). P = ``momentum_0[:3]`` (v_0, omega, qdot),
    the linear momentum of the body (and the water the design model entrains) in F_0; the
    momentum centre x = p_c + int ^IR_0 (P / m - ^0v_c) dt, p_c = p_0 + ^IR_0 ^0r_c the centre
    of mass, ^0v_c = v_0 + omega x ^0r_c + J_c qdot its velocity; e = x - x(0) in F_I. The
    integral is clamped to +-``center_integral_limit`` per axis (anti-windup). ``base_state``:
    x(0) at 9:12, the integral at 12:15, the water's share of x at 15:18."""
    position = observation[fields[BASE_POS] : fields[BASE_POS] + 3]
    n = com_jacobian_0.shape[1]
    rates = np.empty(6 + n)
    rates[:3] = observation[fields[BASE_LIN_VEL] : fields[BASE_LIN_VEL] + 3]
    rates[3:6] = observation[fields[BASE_ANG_VEL] : fields[BASE_ANG_VEL] + 3]
    rates[6:] = observation[fields[JOINT_VEL] : fields[JOINT_VEL] + n]
    omega = rates[3:6]
    mass = gains.total_mass
    center, momentum_velocity, water = np.empty(3), np.empty(3), np.empty(3)
    for i in range(3):
        center[i] = position[i] + R_I0[i, 0] * com[0] + R_I0[i, 1] * com[1] + R_I0[i, 2] * com[2]
        momentum_velocity[i] = 0.0
        for j in range(6 + n):
            momentum_velocity[i] += momentum_0[i, j] * rates[j] / mass
    center_velocity = np.empty(3)
    center_velocity[0] = rates[0] + omega[1] * com[2] - omega[2] * com[1]
    center_velocity[1] = rates[1] + omega[2] * com[0] - omega[0] * com[2]
    center_velocity[2] = rates[2] + omega[0] * com[1] - omega[1] * com[0]
    for i in range(3):
        for j in range(n):
            center_velocity[i] += com_jacobian_0[i, j] * rates[6 + j]
    for i in range(3):
        water[i] = 0.0
        for k in range(3):
            water[i] += R_I0[i, k] * (momentum_velocity[k] - center_velocity[k])
    ee_position = observation[fields[EE_POS] : fields[EE_POS] + 3]
    if not switches[2]:
        for i in range(3):
            base_state[i] = ee_position[i]
            base_state[9 + i] = center[i]
            base_state[12 + i] = 0.0
            base_state[15 + i] = 0.0
        switches[2] = True
    elif gains.center_reach_kp != 0.0:  # the estimate serves the reach push alone
        share = gains.control_dt / gains.center_reach_time_constant
        for i in range(3):
            predicted = base_state[i] + gains.control_dt * observation[fields[EE_TWIST] + i]
            base_state[i] = predicted + share * (ee_position[i] - predicted)
    limit = gains.center_integral_limit
    error = np.empty(3)
    for i in range(3):
        error[i] = center[i] - base_state[9 + i] + base_state[15 + i]
        accumulated = base_state[12 + i] + error[i] * gains.control_dt
        base_state[12 + i] = min(max(accumulated, -limit), limit)
        base_state[15 + i] += water[i] * gains.control_dt
    force = np.empty(3)
    for i in range(3):
        offset, integral = 0.0, 0.0
        for k in range(3):
            offset += R_I0[k, i] * error[k]
            integral += R_I0[k, i] * base_state[12 + k]
        force[i] = (-gains.center_kp * offset - gains.center_ki * integral
                    - gains.center_kd * momentum_velocity[i])
    if gains.center_reach_kp != 0.0:
        along = 0.0
        for k in range(3):
            along += R_I0[k, 0] * (observation[fields[REF_POS] + k] - base_state[k])
        force[0] += gains.center_reach_kp * along
    wrench = np.empty(6)
    wrench[:3] = force
    wrench[3] = com[1] * force[2] - com[2] * force[1] - gains.center_rate_kd * omega[0]
    wrench[4] = com[2] * force[0] - com[0] * force[2] - gains.center_rate_kd * omega[1]
    wrench[5] = com[0] * force[1] - com[1] * force[0] - gains.center_rate_kd * omega[2]
    return wrench


@numba.njit(cache=True, error_model="numpy")
def allocate(B, wrench, max_thrust, gains, out):  # pragma: no cover - compiled
    """Thruster actions in [-1, 1] for a base wrench (eq. 3.59-3.61 with numerical filtering,
    eq. 3.46; scaled down together when one exceeds its limit), into ``out``."""
    thrusts = _filtered_pseudoinverse(B, wrench, gains.allocation_epsilon,
                                      gains.allocation_lambda_n)
    overload = 0.0
    for i in range(thrusts.shape[0]):
        overload = max(overload, abs(thrusts[i]) / max_thrust[i])
    if overload > 1.0:
        thrusts /= overload
    for i in range(thrusts.shape[0]):
        out[i] = thrusts[i] / max_thrust[i]


# --- solvers (baselines.ik) -----------------------------------------------------------------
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
def limit_weights(q, lower, upper, alpha, magnitude, known, offset):  # pragma: no cover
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


