"""Mass-centre keeping: the thrusters hold the robot's momentum centre where it started (not in
the thesis), with the reach push along the base's axis."""

from __future__ import annotations

from typing import NamedTuple

import numba
import numpy as np

from baselines.compiled_attitude import equilibrium_from_centers
from baselines.estimators import complementary_position
from baselines.observation_fields import (
    BASE_ANG_VEL,
    BASE_LIN_VEL,
    BASE_POS,
    BASE_QUAT,
    EE_POS,
    EE_TWIST,
    JOINT_VEL,
    PHASE,
    REF_POS,
)
from baselines.reference_hold import counted_hold_level
from baselines.thrusters.allocation import allocate_thrust
from baselines.thrusters.registry import register_thruster_part
from usm_gym.compiled_linalg import matmul, quaternion_from_matrix, rotation_from_quaternion
from usm_gym.validation import as_bool, as_finite_number


class MassCenterKeeping(NamedTuple):
    """PID of the robot's centre of mass (eq. 3.17-3.20, from the measured base pose and joints)
    toward where it was at the episode's first step, the force applied at the centre of mass
    (not in the thesis; :func:`baselines.attitude.mass_center_keeping`): K_p = ``kp`` [N/m],
    K_d = ``kd`` [N s/m] on its velocity, K_i = ``ki`` [N/(m s)] with the integral clamped to
    +-``integral_limit`` [m s] per axis, and a damping moment -K_w omega, K_w = ``rate_kd``
    [N m s]. Without thrust the GJM's zero momentum keeps the centre of mass where it is however
    the arm swings the base; a current carries it away. So the thrust answers the outside push
    and leaves the arm's reactions (which the GJM plans with) alone, where stationkeeping holds
    the base's pose against them too.

    ``reach_kp`` K_r [N/m] adds the reach push (0: none): a force along the base's x axis of K_r
    times the end-effector's position error along it, the error estimated by the complementary
    filter of the measured end-effector position and velocity with time constant
    ``reach_time_constant`` [s] (:func:`baselines.estimation.complementary_position`; the
    2 cm position fix alone makes the push mostly noise). The nearly straight arm cannot reach
    further out along its axis, so a reference out there (a current carrying the robot back
    from the end-effector towards the base) is the thrusters' to bring within reach.

    ``ko`` K_o [N m] adds an attitude hold (0: none): the moment -K_o sgn(eta~) eps~ of eq.
    3.33's quaternion error toward the hydrostatic equilibrium (eq. 3.24) of the present
    configuration nearest the base's attitude at the episode's first step (the start
    attitude turned about a horizontal axis until the COB is above the COM: the heading is
    held, and holding costs no thrust against the restoring moment). Without it only the
    hydrostatic moment holds the attitude, and a steady current's moment on the slender robot
    turns it off its axis until the arm cannot reach (``benchmarks/endurance.py``). With
    ``attitude_after_reference`` the hold acts only once the reference has reached its end
    (the observation's phase is 1), rising linearly to K_o over the first ``attitude_ramp``
    [s] of the hold (0: at once; :func:`baselines.reference_hold.hold_level`).

    ``water_leak`` lambda [1/s] forgets the water's share of the momentum centre at that rate
    (0: never). The share is an integral of measured velocities, so the sensors' noise walks it
    (about a centimetre a minute with the realistic sensors in a 0.2 m/s current) and the hold
    follows it until the joints are at their limits; with a leak it stays within reach, and the
    held point returns to the centre of mass within about 1 / lambda once the arm is still."""

    kp: float = 100.0
    kd: float = 40.0
    ki: float = 15.0
    integral_limit: float = 0.5
    rate_kd: float = 0.0
    reach_kp: float = 0.0
    reach_time_constant: float = 1.0
    ko: float = 0.0
    water_leak: float = 0.0
    attitude_after_reference: bool = False
    attitude_ramp: float = 0.0

    def checked(self, control_dt: float) -> MassCenterKeeping:
        """Gains finite and >= 0, the reach filter's time constant longer than the control
        step ``control_dt`` [s] and the water share's leak slower than it (``ValueError``
        naming the field)."""
        gains = self._asdict()
        after = as_bool(gains.pop("attitude_after_reference"), "attitude_after_reference")
        checked = MassCenterKeeping(**{name: as_finite_number(value, name, minimum=0.0)
                                       for name, value in gains.items()},
                                    attitude_after_reference=after)
        if not checked.reach_time_constant > control_dt:
            raise ValueError(f"reach_time_constant must exceed the control step {control_dt} s, "
                             f"got {checked.reach_time_constant}")
        if checked.attitude_ramp > 0.0 and not after:
            raise ValueError("attitude_ramp needs attitude_after_reference: the ramp starts "
                             "where the reference ends")
        if not checked.water_leak * control_dt < 1.0:
            raise ValueError(f"water_leak must be below 1 / control step = {1.0 / control_dt:g} "
                             f"1/s, got {checked.water_leak}")
        return checked


@numba.njit(cache=True, error_model="numpy")
def mass_center_thrust(
    part, inputs, fields, plant, allocation, switches, base_state, thrusts
):  # pragma: no cover - compiled
    """Per row: :func:`mass_center_wrench` allocated through B(q)."""
    for row in range(thrusts.shape[0]):
        observation = inputs.observations[row]
        R_I0 = rotation_from_quaternion(observation[fields[BASE_QUAT] : fields[BASE_QUAT] + 4])
        wrench = mass_center_wrench(part, observation, fields, plant, R_I0, inputs.com[row],
                                    inputs.cob[row],
                                    inputs.com_jacobian[row], inputs.momentum[row],
                                    switches[row], base_state[row])
        allocate_thrust(inputs.thrust_matrix[row], wrench, allocation, thrusts[row])


@numba.njit(cache=True, error_model="numpy")
def mass_center_wrench(
    part, observation, fields, plant, R_I0, com, cob, com_jacobian_0, momentum_0, switches,
    base_state,
):  # pragma: no cover - compiled
    """PID of the robot's momentum centre toward where it was at the episode's first step
    (:func:`baselines.attitude.mass_center_keeping`, :class:`baselines.MassCenterKeeping`):
    f = -^IR_0^T (K_p e + K_i int e dt) - K_d P / m at the centre of mass ^0r_c, moment
    ^0r_c x f - K_w omega, in the base frame [N, N m], with the reach push K_r (x_0 . (p_d -
    p^_e)) x_0 in f (K_r = ``reach_kp``; p^_e the complementary filter of the measured
    end-effector position and velocity, :func:`baselines.estimation.complementary_position`,
    kept at ``base_state[:3]``). P = ``momentum_0[:3]`` (v_0, omega, qdot),
    the linear momentum of the body (and the water the design model entrains) in F_0; the
    momentum centre x = p_c + int ^IR_0 (P / m - ^0v_c) dt, p_c = p_0 + ^IR_0 ^0r_c the centre
    of mass, ^0v_c = v_0 + omega x ^0r_c + J_c qdot its velocity; e = x - x(0) in F_I. The
    integral is clamped to +-``integral_limit`` per axis (anti-windup), the water's share
    int ^IR_0 (P / m - ^0v_c) - lambda share dt leaks at lambda = ``water_leak``. With ``ko`` the
    moment adds -K_o sgn(eta~) eps~ toward the equilibrium nearest the first step's attitude
    (``cob`` (3,) [m] in F_0, the design model's COB). ``base_state``: the
    end-effector estimate at 0:3, the first attitude (w, x, y, z) at 3:7, the time the
    reference has held its last point at 7 (for the attitude's ramp), x(0) at 9:12, the
    integral at 12:15, the water's share of x at 15:18."""
    position = observation[fields[BASE_POS] : fields[BASE_POS] + 3]
    n = com_jacobian_0.shape[1]
    rates = np.empty(6 + n)
    rates[:3] = observation[fields[BASE_LIN_VEL] : fields[BASE_LIN_VEL] + 3]
    rates[3:6] = observation[fields[BASE_ANG_VEL] : fields[BASE_ANG_VEL] + 3]
    rates[6:] = observation[fields[JOINT_VEL] : fields[JOINT_VEL] + n]
    omega = rates[3:6]
    mass = plant.total_mass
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
        for i in range(4):
            base_state[3 + i] = observation[fields[BASE_QUAT] + i]
        for i in range(3):
            base_state[i] = ee_position[i]
            base_state[9 + i] = center[i]
            base_state[12 + i] = 0.0
            base_state[15 + i] = 0.0
        base_state[7] = 0.0
        switches[2] = True
    elif part.reach_kp != 0.0:  # the estimate serves the reach push alone
        complementary_position(base_state[:3], ee_position,
                               observation[fields[EE_TWIST] : fields[EE_TWIST] + 3],
                               plant.control_dt, part.reach_time_constant)
    limit = part.integral_limit
    error = np.empty(3)
    for i in range(3):
        error[i] = center[i] - base_state[9 + i] + base_state[15 + i]
        accumulated = base_state[12 + i] + error[i] * plant.control_dt
        base_state[12 + i] = min(max(accumulated, -limit), limit)
        base_state[15 + i] += (water[i] - part.water_leak * base_state[15 + i]) * plant.control_dt
    force = np.empty(3)
    for i in range(3):
        offset, integral = 0.0, 0.0
        for k in range(3):
            offset += R_I0[k, i] * error[k]
            integral += R_I0[k, i] * base_state[12 + k]
        force[i] = (-part.kp * offset - part.ki * integral
                    - part.kd * momentum_velocity[i])
    if part.reach_kp != 0.0:
        along = 0.0
        for k in range(3):
            along += R_I0[k, 0] * (observation[fields[REF_POS] + k] - base_state[k])
        force[0] += part.reach_kp * along
    wrench = np.empty(6)
    wrench[:3] = force
    wrench[3] = com[1] * force[2] - com[2] * force[1] - part.rate_kd * omega[0]
    wrench[4] = com[2] * force[0] - com[0] * force[2] - part.rate_kd * omega[1]
    wrench[5] = com[0] * force[1] - com[1] * force[0] - part.rate_kd * omega[2]
    level = 0.0
    if part.ko != 0.0:
        level = counted_hold_level(part.attitude_after_reference, part.attitude_ramp,
                                   observation[fields[PHASE]], plant.control_dt, base_state, 7)
    if level > 0.0:
        R_d = equilibrium_from_centers(com, cob, rotation_from_quaternion(base_state[3:7]))
        attitude = quaternion_from_matrix(matmul(R_d.T, R_I0))
        for i in range(3):
            wrench[3 + i] -= level * part.ko * attitude[1 + i]
    return wrench


register_thruster_part(MassCenterKeeping, mass_center_thrust, mass_center=True)
