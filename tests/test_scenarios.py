"""Common random numbers for ARS (agents.scenarios): every candidate of one iteration meets the
same episodes, each iteration new ones, and a resumed run the ones it would have met."""

import json

import gymnasium as gym
import numpy as np
import pytest
from sb3_contrib import ARS
from stable_baselines3.common.vec_env import DummyVecEnv, VecEnvWrapper, VecNormalize

import usm_gym  # noqa: F401  (registers the environments)
from agents.scenarios import (
    FIRST_SCENARIO_SEED,
    CommonScenarios,
    VecCommonScenarios,
    common_scenarios_wrapper,
    scenario_seed,
)
from agents.training import PERIODIC_EVAL_SEEDS, TrainConfig, TrainingError

N_DELTA, EPISODES, DECISIONS, ITERATIONS = 2, 2, 3, 3
KWARGS = {"episode_seconds": 0.3, "decision_steps": 5}  # 15 control steps: 3 decisions


class FirstObservations(VecEnvWrapper):
    """Records the first observation of every episode: at reset() and at SB3's auto-resets."""

    def __init__(self, venv) -> None:
        super().__init__(venv)
        self.first = []

    def reset(self):
        observation = self.venv.reset()
        self.first.append(observation[0].copy())
        return observation

    def step_wait(self):
        observation, reward, done, info = self.venv.step_wait()
        if done[0]:
            self.first.append(observation[0].copy())
        return observation, reward, done, info


def candidates_episodes(callbacks) -> np.ndarray:
    """Train a tiny ARS and return the first observations of each candidate's episodes,
    shape (iterations, candidates, episodes + 1, observation): each candidate is one reset()
    (evaluate_policy's) and EPISODES automatic resets, the last of which starts an episode
    nobody plays."""
    envs = DummyVecEnv([lambda: gym.make("usm_gym/TrackResidual-v1", **KWARGS)])
    recorder = FirstObservations(envs)
    model = ARS("LinearPolicy", VecNormalize(recorder, norm_reward=False), n_delta=N_DELTA,
                n_eval_episodes=EPISODES, delta_std=0.5, seed=3, device="cpu",
                policy_kwargs={"with_bias": True})
    candidates = 2 * N_DELTA
    model.learn(ITERATIONS * candidates * EPISODES * DECISIONS, callback=callbacks)
    first = np.array(recorder.first[1:])  # [0]: learn()'s own reset before the first iteration
    return first.reshape(ITERATIONS, candidates, EPISODES + 1, -1)


@pytest.mark.slow
def test_every_candidate_of_an_iteration_meets_the_same_episodes_and_each_iteration_new_ones():
    first = candidates_episodes([CommonScenarios()])
    for iteration in first:
        for candidate in iteration[1:]:  # sensor noise and all: the same draws
            np.testing.assert_array_equal(candidate, iteration[0])
        assert np.abs(iteration[0, 0] - iteration[0, 1]).max() > 0.1  # two different episodes
    for later in first[1:]:
        assert np.abs(later[0] - first[0, 0]).max() > 0.1
    # without the callback the candidates meet whatever episodes come next
    plain = candidates_episodes([])
    assert np.abs(plain[0, 1] - plain[0, 0]).max() > 0.1


def test_scenario_seeds_come_from_the_run_seed_and_iteration_alone_apart_from_evaluation():
    seeds = [scenario_seed(run, iteration) for run in range(3) for iteration in range(100)]
    assert len(set(seeds)) == len(seeds)
    assert min(seeds) >= FIRST_SCENARIO_SEED > max(PERIODIC_EVAL_SEEDS) and max(seeds) < 2**31
    assert scenario_seed(1, 7) == scenario_seed(1, 7)  # a resumed run draws the same


def test_the_wrapper_goes_right_above_the_envs_once_and_passes_resets_through_unset():
    envs = DummyVecEnv([lambda: gym.make("usm_gym/TrackResidual-v1", **KWARGS)])
    normalized = VecNormalize(envs, norm_reward=False)
    model = ARS("LinearPolicy", normalized, device="cpu")
    wrapper = common_scenarios_wrapper(model)
    assert normalized.venv is wrapper and wrapper.venv is envs and model.get_env() is normalized
    assert common_scenarios_wrapper(model) is wrapper
    bare = ARS("LinearPolicy", DummyVecEnv([lambda: gym.make("usm_gym/Reach-v1")]), device="cpu")
    assert isinstance(common_scenarios_wrapper(bare), VecCommonScenarios)
    assert bare.get_env() is common_scenarios_wrapper(bare)
    first = wrapper.reset().copy()
    assert np.abs(wrapper.reset() - first).max() > 0.0  # unset: a new episode each time
    wrapper.scenario_seed = 123
    np.testing.assert_array_equal(wrapper.reset(), wrapper.reset())


def test_common_scenarios_is_refused_for_algorithms_that_are_not_ars():
    with pytest.raises(TrainingError, match="works with \\['ars'\\], not sac"):
        TrainConfig("sac", "usm_gym/TrackResidual-v1", 10,
                    hyperparameters={"callback": "agents.scenarios.CommonScenarios"}).resolved()


def test_a_resumed_run_meets_the_scenarios_the_uninterrupted_run_met(tmp_path):
    """Interrupted inside its second iteration and resumed, an ARS run meets the same scenario
    seed at each iteration as the run that was never interrupted."""
    import sys
    from pathlib import Path

    from agents.checkpoints import saved_counters
    from agents.training import train

    sys.path.insert(0, str(Path(__file__).parent))
    import interrupting

    hyperparameters = {"policy": "LinearPolicy", "n_envs": 1, "n_delta": 2, "n_top": 1,
                       "n_eval_episodes": 1}
    record = ["agents.scenarios.CommonScenarios", "interrupting.RecordScenarios"]

    def config(callbacks: list) -> TrainConfig:
        return TrainConfig("ars", "usm_gym/TrackResidual-v1", 36, 0, 1, dict(KWARGS),
                           {**hyperparameters, "callback": callbacks}, 0, 1000)

    interrupting.SCENARIOS.clear()
    train(config(record), tmp_path / "whole", progress=False, allowed_imports=("interrupting",))
    whole = list(interrupting.SCENARIOS)
    assert [updates for updates, _ in whole] == [0, 1, 2]  # 3 iterations of 12 decisions

    interrupting.SCENARIOS.clear()
    interrupted = [*record, {"interrupting.InterruptAt": {"steps": 18}}]
    out = tmp_path / "resumed"
    with pytest.raises(KeyboardInterrupt):
        train(config(interrupted), out, progress=False, allowed_imports=("interrupting",))
    saved = json.loads((out / "config.json").read_text())
    saved["hyperparameters"]["callback"] = record  # the interrupt stays behind
    (out / "config.json").write_text(json.dumps(saved))
    model = train(config(record), out, resume=True, progress=False,
                  allowed_imports=("interrupting",))
    assert saved_counters(model)["num_timesteps"] == 36  # the budget, from the iteration's start
    met = interrupting.SCENARIOS  # the second iteration again from its start, then the third
    assert met == [whole[0], whole[1], whole[1], whole[2]]


def _worker_config(**hyperparameters) -> TrainConfig:
    base = {"policy": "LinearPolicy", "n_envs": 2, "n_delta": 2, "n_top": 1,
            "n_eval_episodes": 2, "delta_std": 0.5,
            "normalize": "{'norm_obs': True, 'norm_reward': False}",
            "callback": "agents.scenarios.CommonScenarios"}
    return TrainConfig("ars", "usm_gym/TrackResidual-v1", 72, 0, 2, dict(KWARGS),
                       {**base, **hyperparameters}, 0, 1000)


@pytest.mark.slow
def test_candidate_workers_meet_the_episodes_one_process_would_whatever_their_index():
    """Two ARS candidate workers (agents.training.candidate_workers) given a scenario seed
    play the same episodes for every candidate, on either worker, as the one-process search
    does with that seed; sb3-contrib's own seeding (seed + worker index, one reset) does not."""
    import torch
    from stable_baselines3.common.evaluation import evaluate_policy

    from agents.scenarios import SCENARIO_OPTION
    from agents.training import _make_vec_env, candidate_workers

    config = _worker_config()
    venv = _make_vec_env(config, 0, 1, scenarios=True)
    model = ARS("LinearPolicy", venv, n_delta=2, n_eval_episodes=2, device="cpu",
                policy_kwargs={"with_bias": True})
    with torch.no_grad():  # a constant gate: the returns depend on the episodes alone
        model.policy.action_net[-1].weight.zero_()
        model.policy.action_net[-1].bias.fill_(0.3)
    weights = torch.nn.utils.parameters_to_vector(model.policy.parameters()).detach()
    candidates = weights.repeat(4, 1)
    workers = candidate_workers(config, model, venv, first_seed=0)
    try:
        workers.set_options({SCENARIO_OPTION: 4321})
        workers.send_jobs(candidates, 4)
        seeded = [sum(rewards) for _, (rewards, _) in sorted(workers.get_results())]
        workers.set_options({SCENARIO_OPTION: None})
        workers.seed(4321)  # sb3-contrib's: worker k gets 4321 + k for its next reset
        workers.send_jobs(candidates, 4)
        plain = [sum(rewards) for _, (rewards, _) in sorted(workers.get_results())]
    finally:
        workers.close()
    venv.venv.scenario_seed = 4321  # the one-process search
    rewards, _ = evaluate_policy(model.policy, venv, n_eval_episodes=2,
                                 return_episode_rewards=True, warn=False)
    assert seeded == [sum(rewards)] * 4
    assert plain[0] != plain[1] and plain[0] != plain[2]  # worker 0's two candidates differ too


@pytest.mark.slow
def test_an_ars_run_on_two_workers_gives_the_same_weights_each_time(tmp_path):
    import torch

    from agents.training import train

    first, again = (ARS.load(train(_worker_config(), tmp_path / name, progress=False),
                             device="cpu").weights for name in ("first", "again"))
    torch.testing.assert_close(first, again, rtol=0, atol=0)
    assert torch.abs(first).max() > 0.01  # it learned something


@pytest.mark.slow
def test_an_interrupted_run_on_two_workers_stops_them_checkpoints_and_resumes(tmp_path):
    import multiprocessing
    import sys
    from pathlib import Path

    from agents.checkpoints import saved_counters
    from agents.training import train

    sys.path.insert(0, str(Path(__file__).parent))
    import interrupting  # noqa: F401  (the interrupt, by name)

    out = tmp_path / "run"
    interrupted = _worker_config(callback=["agents.scenarios.CommonScenarios",
                                           {"interrupting.InterruptAt": {"steps": 30}}])
    with pytest.raises(KeyboardInterrupt):
        train(interrupted, out, progress=False, allowed_imports=("interrupting",))
    assert not [p for p in multiprocessing.active_children() if p.is_alive()]
    assert saved_counters(out / "checkpoint.zip")["num_timesteps"] == 24  # the iteration's start
    saved = json.loads((out / "config.json").read_text())
    saved["hyperparameters"]["callback"] = "agents.scenarios.CommonScenarios"
    (out / "config.json").write_text(json.dumps(saved))
    model = train(_worker_config(), out, resume=True, progress=False)
    assert saved_counters(model)["num_timesteps"] == 72
