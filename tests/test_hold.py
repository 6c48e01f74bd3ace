"""Held decisions: the semi-MDP the agent trains on and the per-step policy it is evaluated as."""

import gymnasium as gym
import numpy as np
import pytest

import usm_gym  # noqa: F401  (registers the environments)
from agents.hold import HeldPolicy
from agents.pretrained import Agent
from agents.training import TrainConfig, train

DETERMINISTIC = {"sensor_noise": "ideal", "current": None, "trajectory": "thesis"}


def test_one_held_step_is_k_control_steps_with_the_rewards_summed():
    held = gym.make("usm_gym/TrackResidual-v1", **DETERMINISTIC, decision_steps=10,
                    episode_seconds=0.5)
    plain = gym.make("usm_gym/TrackResidual-v1", **DETERMINISTIC, episode_seconds=0.5)
    assert held.get_wrapper_attr("steps") == 10
    held_observation, _ = held.reset(seed=0)
    observation, _ = plain.reset(seed=0)
    np.testing.assert_array_equal(held_observation, observation)
    for decision, expected_steps in enumerate((10, 10, 5)):  # 25 steps in 0.5 s
        action = np.array([0.3 + 0.2 * decision], dtype=np.float32)
        held_observation, held_reward, _, held_truncated, info = held.step(action)
        total = 0.0
        for _ in range(expected_steps):
            observation, reward, _, truncated, _ = plain.step(action)
            total += reward
        assert info["held_steps"] == expected_steps
        np.testing.assert_array_equal(held_observation, observation)
        assert held_reward == pytest.approx(total, rel=1e-12)
    assert held_truncated and truncated
    with pytest.raises(ValueError, match="decision_steps must be <= 100"):
        gym.make("usm_gym/TrackResidual-v1", decision_steps=500)
    with pytest.raises(ValueError, match="decision_steps must be an integer"):
        gym.make("usm_gym/TrackResidual-v1", decision_steps=2.5)


class _Counter:
    """Answers observation k with action k + 1 (per row), so that holding is visible; counts
    its calls."""

    def __init__(self):
        self.calls = 0

    def predict(self, observation, state=None, episode_start=None, deterministic=True):
        self.calls += 1
        return np.asarray(observation)[..., :1] + 1.0, state


def test_the_held_policy_decides_every_k_calls_and_restarts_with_an_episode():
    counter = _Counter()
    policy = HeldPolicy(counter, 3)
    actions = [float(policy.predict(np.full(4, float(k)), episode_start=np.array([k == 0]))[0][0])
               for k in range(7)]
    assert actions == [1, 1, 1, 4, 4, 4, 7]
    assert counter.calls == 3  # asked on the deciding calls only
    restarted = policy.predict(np.full(4, 7.0), episode_start=np.array([True]))[0]
    assert float(restarted[0]) == 8  # a new episode decides at once
    batched = HeldPolicy(_Counter(), 2)
    first, _ = batched.predict(np.zeros((2, 4)), episode_start=np.array([True, True]))
    second, _ = batched.predict(np.ones((2, 4)), episode_start=np.array([False, True]))
    np.testing.assert_array_equal(second[:, 0], [1.0, 2.0])  # row 1 restarted, row 0 holds


@pytest.mark.rl
@pytest.mark.slow
def test_an_agent_trained_on_held_decisions_holds_them_on_the_per_step_env(tmp_path):
    config = TrainConfig(
        algo="sac", env_id="usm_gym/TrackResidual-v1", timesteps=64,
        env_kwargs={"episode_seconds": 1.0, "decision_steps": 4},
        hyperparameters={"n_envs": 1, "policy": "MlpPolicy", "learning_starts": 16,
                         "batch_size": 16, "policy_kwargs": "dict(net_arch=[16])"},
        eval_every=32, checkpoint_every=64,
    )
    train(config, tmp_path / "run", progress=False)
    agent = Agent(tmp_path / "run")
    assert "decision_steps" not in agent.condition_kwargs(current=None)
    env = agent.make_env(current=None, episode_seconds=1.0)
    assert env.unwrapped.dt * 50 == pytest.approx(1.0)  # the per-step env: 50 steps
    observation, _ = env.reset(seed=20_000)
    rng = np.random.default_rng(0)
    actions, network = [], []
    for step in range(12):
        action, _ = agent.predict(observation, episode_start=np.array([step == 0]))
        actions.append(float(action[0]))
        network.append(float(agent._network_predict(observation)[0][0]))
        observation = observation + rng.normal(0, 1.0, observation.shape)  # other states
    for start in (0, 4, 8):
        assert actions[start:start + 4] == [network[start]] * 4
    assert len(set(network)) > 3  # the network itself answers differently each step
