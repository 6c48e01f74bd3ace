"""Stationkeeping: the thrusters hold the base's pose (the thesis's Case 0, plus an integral)."""

from __future__ import annotations

from typing import NamedTuple

import numba
import numpy as np

from baselines.observation_fields import BASE_ANG_VEL, BASE_LIN_VEL, BASE_POS, BASE_QUAT
from baselines.thrusters.allocation import allocate_thrust
from baselines.thrusters.registry import register_thruster_part
from usm_gym.compiled_linalg import matmul, quaternion_from_matrix, rotation_from_quaternion
from usm_gym.design_kernels import restoring_forces
from usm_gym.validation import as_finite_number


class Stationkeeping(NamedTuple):
    """Full-pose quaternion PID of the base toward its pose at the episode's first step
    (thesis Case 0: K_p = 200 I [N/m], K_o = 400 I [N m], K_d = 50 I [N s/m, N m s], and no
    integral): the force -^IR_0^T (K_p e + K_i int e dt) with e = p - p_d in F_I, the moment
    -K_o sgn(eta~) eps~ (eq. 3.33's error), both damped by -K_d nu, plus ``restoring`` times
    the restoring forces g (1: compensated, 0: not). The integral ``ki`` [N/(m s)] removes the
    steady offset a constant push (a current) leaves; its state is clamped to
    +-``integral_limit`` [m s] per axis (anti-windup)."""

    kp: float = 200.0
    ko: float = 400.0
    kd: float = 50.0
    ki: float = 0.0
    integral_limit: float = 0.5
    restoring: float = 1.0

    def checked(self, control_dt: float) -> Stationkeeping:
        """Gains finite and >= 0, ``restoring`` in [0, 1] (``ValueError`` naming the field)."""
        gains = {name: as_finite_number(value, name, minimum=0.0)
                 for name, value in self._asdict().items() if name != "restoring"}
        restoring = as_finite_number(self.restoring, "restoring", minimum=0.0, maximum=1.0)
        return Stationkeeping(**gains, restoring=restoring)


@numba.njit(cache=True, error_model="numpy")
def stationkeeping_thrust(
    part, inputs, fields, plant, allocation, switches, base_state, thrusts
):  # pragma: no cover - compiled
    """Per row: :func:`stationkeeping_wrench` allocated through B(q)."""
    for row in range(thrusts.shape[0]):
        observation = inputs.observations[row]
        R_I0 = rotation_from_quaternion(observation[fields[BASE_QUAT] : fields[BASE_QUAT] + 4])
        wrench = stationkeeping_wrench(part, observation, fields, plant, R_I0, inputs.com[row],
                                       inputs.cob[row], switches[row], base_state[row])
        allocate_thrust(inputs.thrust_matrix[row], wrench, allocation, thrusts[row])


@numba.njit(cache=True, error_model="numpy")
def stationkeeping_wrench(
    part, observation, fields, plant, R_I0, com, cob, switches, base_state
):  # pragma: no cover - compiled
    """The base wrench (6,) [N, N m] in F_0 of :class:`Stationkeeping`: tau = -K_d nu -
    (^IR_0^T (K_p e + K_i int e dt), K_o sgn(eta~) eps~) + c g, e = p - p_d in F_I, the
    integral clamped to +-``integral_limit`` per axis and c = ``restoring``. ``base_state``:
    the setpoint ^IR_0 row-major at 0:9 and position at 9:12, the integral at 12:15."""
    position = observation[fields[BASE_POS] : fields[BASE_POS] + 3]
    if not switches[2]:
        for i in range(3):
            for j in range(3):
                base_state[3 * i + j] = R_I0[i, j]
            base_state[9 + i] = position[i]
            base_state[12 + i] = 0.0
        switches[2] = True
    limit = part.integral_limit
    for i in range(3):
        accumulated = base_state[12 + i] + (position[i] - base_state[9 + i]) * plant.control_dt
        base_state[12 + i] = min(max(accumulated, -limit), limit)
    R_d = base_state[:9].reshape((3, 3))
    error = quaternion_from_matrix(matmul(R_d.T, R_I0))
    velocity = observation[fields[BASE_LIN_VEL] : fields[BASE_LIN_VEL] + 3]
    omega = observation[fields[BASE_ANG_VEL] : fields[BASE_ANG_VEL] + 3]
    c = part.restoring
    g = restoring_forces(R_I0, com, cob, plant.weight, plant.buoyancy)
    wrench = np.empty(6)
    for i in range(3):
        offset, integral = 0.0, 0.0
        for k in range(3):
            offset += R_I0[k, i] * (position[k] - base_state[9 + k])
            integral += R_I0[k, i] * base_state[12 + k]
        force = -part.kp * offset - part.ki * integral
        wrench[i] = force - part.kd * velocity[i] + c * g[i]
        moment = -part.ko * error[1 + i] - part.kd * omega[i]
        wrench[3 + i] = moment + c * g[3 + i]
    return wrench


register_thruster_part(Stationkeeping, stationkeeping_thrust)
