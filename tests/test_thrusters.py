"""Thruster parts as plug-ins: a part defined outside the package (``constant_wrench.py``, one
file with its registry line) composes with any joint part, compiled and from Python, and acts
as the allocation's numpy reference says; the registry refuses what is not a part."""

from typing import NamedTuple

import numpy as np
import pytest
from constant_wrench import ConstantWrench

from baselines import Controller, JointPart, Stationkeeping
from baselines.allocation import allocate_thrust
from baselines.thrusters import THRUSTER_PARTS, register_thruster_part
from usm_gym.envs import TrackEnv


def test_a_part_from_its_own_file_runs_compiled_and_from_python_as_the_reference_says():
    env = TrackEnv(sensor_noise="realistic")
    part = ConstantWrench(fx=20.0, mz=5.0)
    compiled = Controller(env, JointPart(), part)
    python = Controller(env, JointPart(), part, compiled=False)
    assert compiled.is_compiled and ConstantWrench in THRUSTER_PARTS
    joints_only = Controller(env, JointPart(), compiled=False)
    observations = np.stack([env.reset(seed=seed)[0] for seed in range(3)])
    fast, _ = compiled.predict(observations)
    slow, _ = python.predict(observations)
    np.testing.assert_allclose(fast, slow, atol=1e-12)
    np.testing.assert_allclose(fast[:, :8], joints_only.predict(observations)[0][:, :8],
                               atol=1e-12)  # the joint part does not see the thruster part
    robot, design = env.robot, python.design
    for observation, action in zip(observations, fast, strict=True):
        design.set_configuration(observation[env.observation_structure["joint_pos"]])
        B = design.thrust_configuration_matrix()
        wrench = np.array([20.0, 0.0, 0.0, 0.0, 0.0, 5.0])
        expected = allocate_thrust(B, wrench, robot.max_thrust) / robot.max_thrust
        np.testing.assert_allclose(action[8:], expected, atol=1e-10)
        assert np.abs(action[8:]).max() > 0.05  # it thrusts


def test_a_part_checks_its_own_parameters_and_the_registry_names_the_parts():
    env = TrackEnv()
    with pytest.raises(ValueError, match="fx must be finite"):
        Controller(env, JointPart(), ConstantWrench(fx=np.inf))
    with pytest.raises(ValueError, match=r"one of .*Stationkeeping\(\.\.\.\).*ConstantWrench"):
        Controller(env, JointPart(), (1.0, 2.0))
    assert Controller(env, JointPart(), Stationkeeping(kp=50.0)).thrusters.kp == 50.0


def test_the_registry_refuses_what_is_not_a_part():
    class NoCheck(NamedTuple):
        k: float = 1.0

    with pytest.raises(TypeError, match="NamedTuple class"):
        register_thruster_part(dict, lambda *args: None)
    with pytest.raises(TypeError, match="checked"):
        register_thruster_part(NoCheck, lambda *args: None)
