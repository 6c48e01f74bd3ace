"""benchmarks/noise_replicas.py: the same episodes with the noise drawn again, and the paired
differences of two policies over them."""

import gymnasium as gym
import numpy as np
import pytest
from conftest import load_benchmark

from baselines import frontier_report, frontier_sweep
from baselines.evaluation import BENCHMARK_CONDITIONS

LABEL = "mass-center kp 100 kd 100 ki 5 kw 200 reach 2000 damped fused 0.6"


def load_replicas():
    return load_benchmark("noise_replicas")


def rollout_observations(env, seed, steps=40):
    observation, _ = env.reset(seed=seed)
    observations = [observation]
    for _ in range(steps):
        observation, *_ = env.step(np.zeros(env.action_space.shape, np.float32))
        observations.append(observation)
    return np.array(observations), env.unwrapped.current.copy()


def test_a_noise_replica_keeps_the_episode_and_redraws_only_the_noise():
    """Replica 0 is the episode itself; replica 1 has its trajectory, current and first
    observation but new noise after it; with ideal sensors there is nothing to redraw, so the
    replica is the episode bit for bit (Track-v1 draws nothing else after its reset)."""
    replica_env = load_replicas().NoiseReplica
    noisy = BENCHMARK_CONDITIONS["b"][1]
    structure = gym.make("usm_gym/Track-v1").unwrapped.observation_structure
    reference = structure["ref_pos"]
    seed = 10_007
    plain, current = rollout_observations(gym.make("usm_gym/Track-v1", **noisy), seed)
    same, same_current = rollout_observations(
        replica_env(gym.make("usm_gym/Track-v1", **noisy), 0), seed)
    other, other_current = rollout_observations(
        replica_env(gym.make("usm_gym/Track-v1", **noisy), 1), seed)
    np.testing.assert_array_equal(same, plain)
    np.testing.assert_array_equal(other[0], plain[0])
    np.testing.assert_array_equal(other[:, reference], plain[:, reference])
    np.testing.assert_array_equal(other_current, current)
    assert np.linalg.norm(current) > 0.0
    assert not np.allclose(other[1:], plain[1:])
    ideal = {**noisy, "sensor_noise": "ideal"}
    clean, _ = rollout_observations(gym.make("usm_gym/Track-v1", **ideal), seed)
    replica, _ = rollout_observations(replica_env(gym.make("usm_gym/Track-v1", **ideal), 3), seed)
    np.testing.assert_array_equal(replica, clean)
    with pytest.raises(ValueError, match=">= 0"):
        replica_env(gym.make("usm_gym/Track-v1"), -1)
    with pytest.raises(ValueError, match="seed"):
        replica_env(gym.make("usm_gym/Track-v1"), 1).reset()


def test_replica_zero_is_the_frontiers_run_and_ideal_sensors_leave_nothing_to_redraw():
    module = load_replicas()
    noisy = module.replica_means(LABEL, "b", 2, 10_000, 3, episode_seconds=2.0)
    row = frontier_report.evaluate_condition(
        frontier_sweep.controllers()[LABEL], BENCHMARK_CONDITIONS["b"][1], 2, 10_000, 2.0)
    assert noisy[0]["rms_position_error_m"] == pytest.approx(row["rms_position_error_m"], rel=1e-9)
    assert noisy[0]["energy"] == pytest.approx(row["energy"], rel=1e-9)
    assert len({r["rms_position_error_m"] for r in noisy}) == 3  # three draws of the noise
    ideal = module.replica_means(LABEL, "c", 1, 10_000, 3, episode_seconds=2.0)  # ideal sensors
    assert ideal[1] == ideal[0] == ideal[2]


@pytest.mark.rl
def test_an_agents_replica_zero_is_its_own_episode_and_later_ones_differ():
    from agents.comparison import condition_kwargs
    from agents.pretrained import load_agent
    from baselines.evaluation import rollout, tracking_metrics

    module = load_replicas()
    rows = module.replica_means("track-residual", "a", 1, 20_000, 2, episode_seconds=2.0)
    agent = load_agent("track-residual", "best")
    env = agent.make_env(**condition_kwargs(BENCHMARK_CONDITIONS["a"][1]), episode_seconds=2.0)
    direct = tracking_metrics(rollout(agent, env, 20_000))
    first, second = rows[0]["rms_position_error_m"], rows[1]["rms_position_error_m"]
    assert first == pytest.approx(direct["rms_position_error_m"], rel=1e-9)
    assert second != pytest.approx(first, rel=1e-6)


def test_the_paired_difference_is_the_mean_and_standard_error_of_the_replicas_differences():
    paired = load_replicas().paired_difference
    def rows(pairs):
        return [{"rms_position_error_m": e, "energy": j} for e, j in pairs]

    first = rows(((1.0, 10.0), (2.0, 30.0), (3.0, 20.0)))
    other = rows(((1.5, 12.0), (2.0, 34.0), (3.5, 20.0)))
    d = paired(first, other)
    # differences 0.5, 0, 0.5 and 2, 4, 0
    assert d["rms_position_error_m"][0] == pytest.approx(1.0 / 3)
    spread = np.std([0.5, 0.0, 0.5], ddof=1) / np.sqrt(3)
    assert d["rms_position_error_m"][1] == pytest.approx(spread)
    assert d["energy"] == pytest.approx((2.0, 2.0 / np.sqrt(3)))
    with pytest.raises(ValueError, match=">= 2 replicas"):
        paired(first[:1], other[:1])
    with pytest.raises(ValueError, match=">= 2 replicas"):
        paired(first, other[:2])


def test_unknown_names_are_refused_with_the_valid_ones():
    module = load_replicas()
    with pytest.raises(ValueError, match="frontier label"):
        module.replica_means("oracle", "a", 1, 0, 2)
    with pytest.raises(ValueError, match="valid"):
        module.replica_means(LABEL, "z", 1, 0, 2)
    with pytest.raises(SystemExit):
        module.main([LABEL, "--replicas", "1"])
