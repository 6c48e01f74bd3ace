"""The array work of one env step around the physics, compiled with numba.

:meth:`usm_gym.envs.USMEnv.step` spends its time outside MuJoCo in many small numpy operations
on 7- and 8-vectors (about 1 us each, twice that in a step, where MuJoCo's own work has pushed
Python's out of the caches). Compiled calls do that work: :func:`clip_to_unit` (the action),
:func:`command` (servo setpoints and thrusts into ``ctrl``), :func:`speeds_within` (the
divergence bound), :func:`read_sensors` (the noise-free readings in F_I) and
:func:`step_energy` (the formulas of :mod:`usm_gym.energy`). The env's tests
(``tests/test_envs.py``, ``tests/test_env_api.py``) check what they compute.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from usm_gym.energy import joint_power, thruster_power


@numba.njit(cache=True)
def clip_to_unit(action, clipped):  # pragma: no cover - compiled
    """``action`` clipped to [-1, 1] into ``clipped`` (float64); False if any entry is not
    finite."""
    for i in range(action.shape[0]):
        value = float(action[i])
        if not math.isfinite(value):
            return False
        clipped[i] = min(max(value, -1.0), 1.0)
    return True


@numba.njit(cache=True)
def command(
    action, servo_target, max_joint_step, lower, upper, max_thrust, ctrl, servos, thrusters,
    thrusts,
):  # pragma: no cover - compiled
    """Servo setpoints s <- clip(s + a_q max_joint_step, lower, upper) in place and thrusts
    a_t max_thrust [N] into ``thrusts``, both written to ``ctrl`` (actuator ids ``servos`` and
    ``thrusters``); ``action`` (n_q + n_t,) is already within [-1, 1]. Returns how many
    setpoints a joint limit clipped."""
    n_joints = servo_target.shape[0]
    clipped = 0
    for i in range(n_joints):
        target = servo_target[i] + action[i] * max_joint_step
        setpoint = min(max(target, lower[i]), upper[i])
        clipped += setpoint != target
        servo_target[i] = setpoint
        ctrl[servos[i]] = setpoint
    for i in range(thrusts.shape[0]):
        thrusts[i] = action[n_joints + i] * max_thrust[i]
        ctrl[thrusters[i]] = thrusts[i]
    return clipped


@numba.njit(cache=True)
def speeds_within(qvel, bound):  # pragma: no cover - compiled
    """Whether every |qvel| is within ``bound`` (False for NaN, which fails every comparison)."""
    for value in qvel:  # noqa: SIM110  (a loop that numba compiles)
        if not abs(value) <= bound:
            return False
    return True


@numba.njit(cache=True)
def read_sensors(sensordata, index, sign, quat_starts, true):  # pragma: no cover - compiled
    """The measured part of the noise-free observation into ``true``: sign * sensordata[index]
    (MuJoCo's world readings in F_I), each quaternion at ``quat_starts`` with w >= 0."""
    for i in range(index.shape[0]):
        true[i] = sign[i] * sensordata[index[i]]
    for start in quat_starts:
        if true[start] < 0.0:
            for i in range(start, start + 4):
                true[i] = -true[i]


@numba.njit(cache=True)
def step_energy(
    thruster_actions, actuator_force, servo_forces, joint_damping, joint_velocity, parameters,
    control_dt,
):  # pragma: no cover - compiled
    """Thruster and joint energy [J] of one control step: power at the thruster load |thrust| /
    max thrust = |a_t|, and at the torque reaching the links (servo force minus the servo's own
    damping) times the joint velocity, held over ``control_dt``. ``parameters``: the fields of
    :class:`usm_gym.energy.EnergyModel` in order."""
    max_power, exponent, efficiency, joint_max_power = parameters
    thruster = thruster_power(np.abs(thruster_actions), max_power, exponent).sum() * control_dt
    torque = actuator_force[servo_forces] - joint_damping * joint_velocity
    joint = joint_power(torque, joint_velocity, efficiency, joint_max_power).sum() * control_dt
    return thruster, joint
