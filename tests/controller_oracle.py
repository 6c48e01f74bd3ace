"""The controllers' parts from the numpy modules that cite the thesis: the oracle the kernels
(baselines.controller_kernels) are held equal to. One function per part, composed as a
Controller composes its parts; the design quantities come from the controller's own design
model (its Python queries)."""

from __future__ import annotations

import dataclasses

import numpy as np

from baselines import ik
from baselines.allocation import allocate_thrust
from baselines.attitude import attitude_pd, mass_center_keeping, stationkeeping_pd
from baselines.controller import Controller
from baselines.estimation import complementary_position, fused_end_effector_fix
from baselines.feedback import position_feedback, velocity_feedback
from baselines.hydrostatics import equilibrium_from_centers
from baselines.joint_limits import joint_limit_weights
from baselines.reference_hold import hold_level
from baselines.thrusters import AttitudeDamping, MassCenterKeeping, Stationkeeping
from usm_gym.spatial import quat_to_matrix, rotation_vector


@dataclasses.dataclass
class OracleState:
    attitude_on: bool = False
    limit_magnitude: np.ndarray | None = None
    base_setpoint: tuple[np.ndarray, np.ndarray] | None = None
    position_integral: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(3))
    servo_setpoint: np.ndarray | None = None
    held: float = 0.0
    attitude_held: float = 0.0
    center_start: np.ndarray | None = None
    water_share: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(3))
    ee_estimate: np.ndarray | None = None
    attitude_start: np.ndarray | None = None


def oracle_action(controller: Controller, observation: np.ndarray, state: OracleState):
    """The action (15,) float64 that the controller's parts give by the numpy modules."""
    get = {name: observation[part] for name, part in controller.structure.items()}
    design, robot, joints = controller.design, controller.robot, controller.joints
    q = get["joint_pos"]
    R_I0 = quat_to_matrix(get["base_quat"])
    design.set_configuration(q)
    task, fix = joints.task, controller.estimator
    if fix.weight != 1.0:
        get["ee_pos"] = fused_end_effector_fix(get["ee_pos"], get["base_pos"], R_I0,
                                               design.end_effector_position(), fix.weight)
    if task.jacobian == "generalized":
        J = design.generalized_jacobian(R_I0)[: controller.task_dof]
    elif task.jacobian == "equilibrium":
        gjm = design.generalized_jacobian(R_I0)[:3]
        J = (1.0 - task.blend) * gjm + task.blend * design.equilibrium_aware_jacobian(R_I0)
    else:
        fixed = design.base_jacobian()
        J = np.vstack([R_I0 @ fixed[:3], R_I0 @ fixed[3:]])[: controller.task_dof]
    t_dot = task_velocity(controller, get)
    if joints.base_rate is not None:
        J_b = design.base_angular_jacobian(R_I0)
        omega = R_I0 @ get["base_ang_vel"]
        w, k = joints.base_rate.weight, joints.base_rate.gain
        J, t_dot = np.vstack([J, w * J_b]), np.concatenate([t_dot, -w * k * omega])
    action = np.zeros(controller.action_size)
    rates = solve(controller, J, t_dot, q, state)
    if task.quasi_static_weight > 0.0:
        rates = ik.quasi_static_correction(J[:3], design.equilibrium_aware_jacobian(R_I0),
                                           t_dot[:3], rates, task.quasi_static_weight)
    if joints.centering is not None:
        phase = get["phase"][0]
        state.held = state.held + controller.control_dt if phase >= 1.0 else 0.0
        rates = ik.joint_centering(J[: controller.task_dof], rates, q, robot.joint_lower,
                                   robot.joint_upper, joints.centering.rate(phase, state.held))
    if joints.limits is not None:
        setpoint = q + robot.servo_time_constant * get["joint_vel"]
        rates = ik.keep_joint_limits(J[: controller.task_dof], rates, setpoint, robot.joint_lower,
                                     robot.joint_upper, controller.control_dt,
                                     joints.limits.margin)
    action[: robot.n_joints] = joint_action(controller, rates, q, state)
    thrusters = controller.thrusters
    if isinstance(thrusters, AttitudeDamping):
        if state.attitude_on or get["phase"][0] >= 1.0 or not thrusters.after_reference:
            state.attitude_on = True
            setpoint = equilibrium_from_centers(*design.mass_and_buoyancy_centers(), R_I0)
            restoring = design.restoring_forces(R_I0)[3:]
            moment = attitude_pd(
                R_I0, setpoint, get["base_ang_vel"], thrusters.kp, thrusters.kd, restoring
            )
            action[robot.n_joints :] = thrust(controller, np.concatenate([np.zeros(3), moment]))
    elif isinstance(thrusters, Stationkeeping):
        if state.base_setpoint is None:
            state.base_setpoint = (R_I0.copy(), get["base_pos"].copy())
            state.position_integral = np.zeros(3)
        error = get["base_pos"] - state.base_setpoint[1]
        limit = thrusters.integral_limit
        state.position_integral = np.clip(
            state.position_integral + error * controller.control_dt, -limit, limit
        )
        velocity = np.concatenate([get["base_lin_vel"], get["base_ang_vel"]])
        wrench = stationkeeping_pd(
            R_I0, get["base_pos"], *state.base_setpoint, velocity, thrusters.kp, thrusters.ko,
            thrusters.kd, thrusters.restoring * design.restoring_forces(R_I0), thrusters.ki,
            state.position_integral,
        )
        action[robot.n_joints :] = thrust(controller, wrench)
    elif isinstance(thrusters, MassCenterKeeping):
        action[robot.n_joints :] = thrust(controller, center_wrench(controller, get, R_I0, state))
    return action


def center_wrench(controller: Controller, get: dict, R_I0, state: OracleState) -> np.ndarray:
    """Mass-centre keeping from the numpy modules: the momentum centre x = p_c + the water's
    share int ^IR_0 (P / m - v_c) dt, its PID (:func:`baselines.attitude.mass_center_keeping`)."""
    thrusters, robot, design = controller.thrusters, controller.robot, controller.design
    com, cob = design.mass_and_buoyancy_centers()
    rates = np.concatenate([get["base_lin_vel"], get["base_ang_vel"], get["joint_vel"]])
    momentum_velocity = design.momentum_matrix()[:3] @ rates / robot.total_mass
    center = get["base_pos"] + R_I0 @ com
    center_velocity = (get["base_lin_vel"] + np.cross(get["base_ang_vel"], com)
                       + design.center_jacobians()[0] @ get["joint_vel"])
    if state.center_start is None:
        state.center_start, state.position_integral = center.copy(), np.zeros(3)
        state.attitude_start = quat_to_matrix(get["base_quat"])
        state.water_share = np.zeros(3)
        state.ee_estimate = get["ee_pos"].copy()
    else:
        state.ee_estimate = complementary_position(
            state.ee_estimate, get["ee_pos"], get["ee_twist"][:3], controller.control_dt,
            thrusters.reach_time_constant)
    offset = center - state.center_start + state.water_share
    limit, dt = thrusters.integral_limit, controller.control_dt
    state.position_integral = np.clip(state.position_integral + offset * dt, -limit, limit)
    phase = get["phase"][0]
    state.attitude_held = state.attitude_held + controller.control_dt if phase >= 1.0 else 0.0
    water_velocity = R_I0 @ (momentum_velocity - center_velocity)
    state.water_share = state.water_share + (
        water_velocity - thrusters.water_leak * state.water_share) * dt
    return mass_center_keeping(
        R_I0, offset, momentum_velocity, com, get["base_ang_vel"], thrusters.kp, thrusters.kd,
        thrusters.ki, state.position_integral, thrusters.rate_kd, thrusters.reach_kp,
        get["ref_pos"] - state.ee_estimate,
        thrusters.ko * hold_level(thrusters.attitude_after_reference, thrusters.attitude_ramp,
                                  get["phase"][0], state.attitude_held),
        equilibrium_from_centers(com, cob, state.attitude_start),
    )


def task_velocity(controller: Controller, get: dict) -> np.ndarray:
    task = controller.joints.task
    if task.feedback == "velocity":
        linear = velocity_feedback(get["ref_vel"], get["ee_twist"][:3])
    elif task.feedback == "position":
        linear = position_feedback(get["ref_vel"], get["ref_pos"], get["ee_pos"],
                                   task.position_gain, get["ee_twist"][:3], task.velocity_gain)
    else:
        linear = get["ref_vel"]
    if controller.task_dof == 3:
        return linear
    if task.feedback == "velocity":
        angular = velocity_feedback(get["ref_ang_vel"], get["ee_twist"][3:])
    elif task.feedback == "position":
        R_d, R_E = quat_to_matrix(get["ref_quat"]), quat_to_matrix(get["ee_quat"])
        angular = get["ref_ang_vel"] + task.orientation_gain * rotation_vector(R_d @ R_E.T)
        angular += task.velocity_gain * (get["ref_ang_vel"] - get["ee_twist"][3:])
    else:
        angular = get["ref_ang_vel"]
    return np.concatenate([linear, angular])


def solve(controller: Controller, J, t_dot, q, state: OracleState) -> np.ndarray:
    solver, robot = controller.joints.solver, controller.robot
    if solver.method == "pseudoinverse":
        return ik.pseudoinverse(J, t_dot)
    if solver.method == "dls":
        return ik.damped_least_squares(J, t_dot, solver.epsilon, solver.lambda_max)
    if solver.method == "numerical_filtering":
        return ik.numerical_filtering(J, t_dot, solver.epsilon)
    offset = solver.method == "weighted_dls"
    weights, state.limit_magnitude = joint_limit_weights(
        q, robot.joint_lower, robot.joint_upper, state.limit_magnitude, solver.limit_alpha,
        offset=offset,
    )
    if offset:
        return ik.weighted_damped_least_squares(
            J, t_dot, weights, solver.lambda_w, solver.epsilon, solver.lambda_max,
            solver.lambda_min,
        )
    return ik.weighted_pseudoinverse(J, t_dot, weights)


def joint_action(controller: Controller, rates, q, state: OracleState) -> np.ndarray:
    robot = controller.robot
    if not controller.joints.servo_compensation:
        action = rates / robot.max_joint_speed
        peak = np.abs(action).max()
        return action / peak if peak > 1.0 else action
    if state.servo_setpoint is None:
        state.servo_setpoint = q.copy()
    dt = controller.control_dt
    lead = dt / -np.expm1(-dt / robot.servo_time_constant)
    target = np.clip(q + rates * lead, robot.joint_lower, robot.joint_upper)
    action = (target - state.servo_setpoint) / (robot.max_joint_speed * dt)
    peak = np.abs(action).max()
    action = action / peak if peak > 1.0 else action
    state.servo_setpoint = np.clip(
        state.servo_setpoint + action * robot.max_joint_speed * dt,
        robot.joint_lower,
        robot.joint_upper,
    )
    return action


def thrust(controller: Controller, wrench: np.ndarray) -> np.ndarray:
    B = controller.design.thrust_configuration_matrix()
    max_thrust = controller.robot.max_thrust
    return allocate_thrust(B, wrench, max_thrust) / max_thrust
