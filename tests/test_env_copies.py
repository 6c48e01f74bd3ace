"""Copies and pickles of an environment continue its episode bit for bit (planning and search
algorithms branch from a state this way)."""

import copy
import pickle

import gymnasium as gym
import numpy as np
import pytest

import usm_gym  # noqa: F401  (registers the environments)

CONDITIONS = [
    (
        "usm_gym/Track-v1",
        {"trajectory": "random", "sensor_noise": "realistic", "current": "random"},
    ),
    ("usm_gym/Reach-v1", {"sensor_noise": "realistic"}),
    ("usm_gym/PoseTrack-v1", {"sensor_noise": "realistic", "current": [0.1, -0.05, 0.0]}),
    ("usm_gym/TrackResidual-v1", {}),
    ("usm_gym/Track-v1", {"added_mass": False, "trajectory": "random"}),
    ("usm_gym/Track-v1", {"plant_mismatch": "random", "sensor_noise": "realistic"}),
]


def continue_episode(env, actions):
    """(observation, reward, terminated, truncated, info) of each action, arrays copied."""
    steps = []
    for action in actions:
        observation, reward, terminated, truncated, info = env.step(action)
        keys = ("position_error", "base_position", "thrusts", "thruster_energy", "joint_energy")
        steps.append((observation, reward, terminated, truncated, [np.copy(info[k]) for k in keys]))
    return steps


def assert_same(first, second):
    for a, b in zip(first, second, strict=True):
        np.testing.assert_array_equal(a[0], b[0])
        assert a[1:4] == b[1:4]
        for x, y in zip(a[4], b[4], strict=True):
            np.testing.assert_array_equal(x, y)


@pytest.mark.parametrize("how", ["deepcopy", "pickle"])
@pytest.mark.parametrize(("env_id", "kwargs"), CONDITIONS)
def test_a_copy_mid_episode_continues_it_bit_for_bit(env_id, kwargs, how):
    env = gym.make(env_id, **kwargs, episode_seconds=2.0)
    env.reset(seed=11)
    rng = np.random.default_rng(0)
    actions = rng.uniform(-1, 1, (100,) + env.action_space.shape).astype(np.float32)
    continue_episode(env, actions[:37])  # mid-episode: moving, noise and reference drawn
    duplicate = copy.deepcopy(env) if how == "deepcopy" else pickle.loads(pickle.dumps(env))
    original_steps = continue_episode(env, actions[37:])
    copied_steps = continue_episode(duplicate, actions[37:])
    assert original_steps[-1][3]  # ran to the truncation at 2 s
    assert_same(original_steps, copied_steps)


def test_a_copy_is_independent_and_a_fresh_env_still_copies():
    env = gym.make("usm_gym/Track-v1", trajectory="random", sensor_noise="realistic")
    fresh = copy.deepcopy(env)  # before reset: rebuilt from its kwargs, needs a reset
    with pytest.raises(gym.error.ResetNeeded):
        fresh.step(np.zeros(15))
    env.reset(seed=2)
    duplicate = copy.deepcopy(env)
    env.step(np.ones(15))  # moves the original only
    np.testing.assert_array_equal(duplicate.unwrapped.data.time, 0.0)
    assert duplicate.unwrapped.np_random is not env.unwrapped.np_random
