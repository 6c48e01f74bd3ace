"""The compiled reference step (baselines.compiled_reference) against the policy's numpy path."""

import copy
import pickle

import numpy as np
import pytest
from conftest import random_configuration

from baselines import ReferencePolicy
from baselines.compiled_reference import CompiledReferenceStep
from usm_gym import mujoco_c
from usm_gym.envs import PoseTrackEnv, TrackEnv
from usm_gym.spatial import matrix_to_quat, rotation_from_vector


def _observations(env, rng: np.random.Generator, n: int) -> np.ndarray:
    """n observations of the env spread over the state space: an episode's first observation
    with random joint positions (well inside and near the limits), base and end-effector
    orientations, velocities, references and the phase before or after the reference ends."""
    structure = env.observation_structure
    first, _ = env.reset(seed=int(rng.integers(1 << 16)))
    batch = np.repeat(first[None].astype(np.float64), n, axis=0)
    for row in batch:
        row[structure["joint_pos"]] = random_configuration(env.robot, rng)
        for name in ("base_quat", "ee_quat", "ref_quat"):
            if name in structure:
                row[structure[name]] = matrix_to_quat(rotation_from_vector(rng.normal(0, 1, 3)))
        for name in ("base_ang_vel", "ee_twist", "ref_vel", "ref_ang_vel"):
            if name in structure:
                part = structure[name]
                row[part] = rng.normal(0.0, 0.2, part.stop - part.start)
        row[structure["ref_pos"]] = row[structure["ee_pos"]] + rng.normal(0.0, 0.05, 3)
        row[structure["phase"]] = rng.choice([0.3, 1.0])
    batch[0, structure["joint_pos"]] = env.robot.joint_upper - 1e-3  # next to a limit
    return batch


@pytest.mark.parametrize(
    ("env_class", "kwargs"),
    [
        (TrackEnv, {}),
        (PoseTrackEnv, {}),
        (TrackEnv, {"gjm": "hydrodynamic"}),
        (PoseTrackEnv, {"feedback": "velocity", "gjm": "hydrodynamic"}),
        (TrackEnv, {"feedback": "none", "attitude_damping": False}),
        (PoseTrackEnv, {"feedback": "none", "position_gain": 1.0, "lambda_min": 0.05}),
    ],
)
def test_the_compiled_step_equals_the_numpy_path(env_class, kwargs, rng):
    """A batch of six environments over fifteen steps, with episode starts on the way: actions
    (float64, before the float32 cast) agree to 1e-10, and the episode state (attitude-damping
    switch, joint-limit history) evolves the same, since later steps depend on it."""
    env = env_class()
    fast = ReferencePolicy(env, **kwargs)
    reference = ReferencePolicy(env, compiled=False, **kwargs)
    assert fast.is_compiled and not reference.is_compiled
    joints, robot = env.observation_structure["joint_pos"], env.robot
    starts, q = None, _observations(env, rng, 6)[:, joints]
    for step in range(15):
        batch = _observations(env, rng, 6)
        # the same joints drift, so that the joint-limit history matters
        lower, upper = robot.joint_lower + 1e-4, robot.joint_upper - 1e-4
        q = np.clip(q + rng.normal(0, 0.02, q.shape), lower, upper)
        batch[:, joints] = q
        actual = fast._batch_actions(batch, starts)
        expected = reference._batch_actions(batch, starts)
        np.testing.assert_allclose(actual, expected, rtol=0, atol=1e-10)
        assert np.abs(expected).max() > 0.05  # the step does something
        starts = np.array([1, 4]) if step % 5 == 4 else None


def test_batched_predict_equals_one_predict_per_environment(rng):
    env = TrackEnv()
    batched, single = ReferencePolicy(env), [ReferencePolicy(env) for _ in range(4)]
    for _ in range(5):
        batch = _observations(env, rng, 4)
        actions, _ = batched.predict(batch)
        for index, policy in enumerate(single):
            np.testing.assert_array_equal(actions[index], policy.predict(batch[index])[0])


def test_reset_forgets_the_attitude_damping_switch(rng):
    env = TrackEnv()
    policy = ReferencePolicy(env)
    observation = _observations(env, rng, 1)[0]
    phase = env.observation_structure["phase"]
    observation[phase] = 1.0
    assert np.abs(policy.predict(observation)[0][8:]).max() > 0.0  # thrusters on
    observation[phase] = 0.3
    assert np.abs(policy.predict(observation)[0][8:]).max() > 0.0  # and they stay on
    policy.reset()
    np.testing.assert_array_equal(policy.predict(observation)[0][8:], 0.0)


@pytest.mark.parametrize(
    "kwargs",
    [
        {"kinematics": "numpy"},
        {"ik": "dls"},
        {"stabilize": True},
        {"servo_compensation": True},
        {"lambda_min": 0.0},
        {"compiled": False},
    ],
)
def test_settings_the_compiled_step_does_not_cover_run_the_numpy_path(kwargs):
    env = TrackEnv()
    policy = ReferencePolicy(env, **kwargs)
    assert not policy.is_compiled
    observation, _ = env.reset(seed=0)
    assert np.isfinite(policy.predict(observation)[0]).all()


def test_without_mujoco_s_library_the_policy_runs_the_numpy_path(monkeypatch):
    monkeypatch.setattr(mujoco_c, "c_functions", lambda: None)
    assert not ReferencePolicy(TrackEnv()).is_compiled


@pytest.mark.parametrize("clone", ["deepcopy", "pickle"])
def test_a_copied_policy_rebuilds_its_compiled_step_and_keeps_its_episode_state(clone, rng):
    """The compiled step holds addresses into its own MjData, so a copy must build its own: the
    copy acts like the original from the copied episode state on, and neither disturbs the
    other."""
    env = TrackEnv()
    original = ReferencePolicy(env)
    batch = _observations(env, rng, 3)
    batch[:, env.observation_structure["phase"]] = 1.0  # attitude damping switched on
    original.predict(batch)
    if clone == "deepcopy":
        copied = copy.deepcopy(original)
    else:
        copied = pickle.loads(pickle.dumps(original))
    assert copied.is_compiled
    batch[:, env.observation_structure["phase"]] = 0.3  # the switch stays on in both
    for _ in range(5):
        batch[:, env.observation_structure["joint_pos"]] += rng.normal(0, 0.01, (3, 8))
        expected, _ = original.predict(batch)
        np.testing.assert_array_equal(copied.predict(batch)[0], expected)
        assert np.abs(expected[:, 8:]).max() > 0.0
    with pytest.raises(TypeError, match="copy or pickle the ReferencePolicy"):
        copy.deepcopy(CompiledReferenceStep(original))
