"""The array work of one env step around the physics, compiled with numba.

:meth:`usm_gym.envs.USMEnv.step` spends its time outside MuJoCo in many small numpy operations
on 7- and 8-vectors (about 1 us each, several times that in a step, where MuJoCo's own work has
pushed Python's out of the caches; so does each call into compiled code). Two compiled calls
do that work: :func:`command` before the physics (the action clipped, servo setpoints and
thrusts into ``ctrl``) and :func:`measure` after it (the divergence bound, the noise-free
readings in F_I, the energy with the formulas of :mod:`usm_gym.energy`). The env's tests
(``tests/test_envs.py``, ``tests/test_env_api.py``) check what they compute.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from usm_gym.energy import joint_power, thruster_power


@numba.njit(cache=True)
def command(
    action, clipped, servo_target, max_joint_step, lower, upper, max_thrust, ctrl, servos,
    thrusters, thrusts,
):  # pragma: no cover - compiled
    """The action (n_q + n_t,) clipped to [-1, 1] into ``clipped`` (float64); the servo
    setpoints s <- clip(s + a_q max_joint_step, lower, upper) in place and the thrusts
    a_t max_thrust [N] into ``thrusts``, both written to ``ctrl`` (actuator ids ``servos`` and
    ``thrusters``). Returns how many setpoints a joint limit clipped, or -1 (and changes
    nothing) if an entry of ``action`` is not finite."""
    for i in range(action.shape[0]):
        if not math.isfinite(action[i]):
            return -1
        clipped[i] = min(max(float(action[i]), -1.0), 1.0)
    n_joints = servo_target.shape[0]
    saturations = 0
    for i in range(n_joints):
        target = servo_target[i] + clipped[i] * max_joint_step
        setpoint = min(max(target, lower[i]), upper[i])
        saturations += setpoint != target
        servo_target[i] = setpoint
        ctrl[servos[i]] = setpoint
    for i in range(thrusts.shape[0]):
        thrusts[i] = clipped[n_joints + i] * max_thrust[i]
        ctrl[thrusters[i]] = thrusts[i]
    return saturations


@numba.njit(cache=True)
def measure(
    qvel, diverged_speed, sensordata, sensor_index, sensor_sign, quat_starts, true,
    joint_velocity_start, action, actuator_force, servos, joint_damping, energy_parameters,
    control_dt,
):  # pragma: no cover - compiled
    """After the physics: (bounded, thruster energy [J], joint energy [J]).

    ``bounded``: every |qvel| within ``diverged_speed`` (False for NaN, which fails every
    comparison; then nothing else is computed). Otherwise the noise-free readings into
    ``true`` (:func:`read_sensors`) and the step's energy: thruster power at the load |a_t| =
    |thrust| / max thrust, joint power at the torque reaching the links (servo force minus the
    servo's own damping) times the encoders' joint velocity, both held over ``control_dt``
    (:mod:`usm_gym.energy`; ``energy_parameters`` are the fields of its ``EnergyModel``).
    """
    for value in qvel:
        if not abs(value) <= diverged_speed:
            return False, 0.0, 0.0
    read_sensors(sensordata, sensor_index, sensor_sign, quat_starts, true)
    max_power, exponent, efficiency, joint_max_power = energy_parameters
    n_joints = servos.shape[0]
    load = np.abs(action[n_joints:])
    velocity = true[joint_velocity_start : joint_velocity_start + n_joints]
    torque = actuator_force[servos] - joint_damping * velocity
    thruster = thruster_power(load, max_power, exponent).sum() * control_dt
    joint = joint_power(torque, velocity, efficiency, joint_max_power).sum() * control_dt
    return True, thruster, joint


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
