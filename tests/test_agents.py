"""Residual RL: the wrapper's contract, training and resuming, evaluation, the shipped agent."""

import json
import subprocess
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import usm_gym  # noqa: F401  (registers the environments)
from agents import load_pretrained
from agents.pretrained import Agent, load_agent
from agents.residual import RESIDUAL_DEFAULTS
from agents.training import TrainConfig, TrainingError, train, zero_output_layer
from baselines import ReferencePolicy
from usm_gym.cli import main
from usm_gym.envs import TrackEnv

KWARGS = {
    "trajectory": "random",
    "sensor_noise": "realistic",
    "current": "random",
    "still_water_probability": 0.3,
}
TINY_PPO = {
    "n_envs": 1,
    "policy": "MlpPolicy",
    "normalize": "{'norm_obs': True, 'norm_reward': True}",
    "n_steps": 64,
    "batch_size": 32,
    "n_epochs": 2,
    "policy_kwargs": "dict(log_std_init=-2.0, net_arch=[16])",
}
REPO = Path(__file__).resolve().parents[1]


def test_zero_residual_reproduces_the_base_policy_bit_for_bit():
    plain = TrackEnv(**KWARGS, episode_seconds=2.0)
    policy = ReferencePolicy(plain)
    residual_env = gym.make("usm_gym/TrackResidual-v0", **KWARGS, episode_seconds=2.0)
    observation, _ = plain.reset(seed=7)
    wrapped_observation, _ = residual_env.reset(seed=7)
    start = True
    for _ in range(100):
        action, _ = policy.predict(observation, episode_start=np.array([start]))
        start = False
        observation, reward, *_ = plain.step(action)
        zero = np.zeros(residual_env.action_space.shape)
        wrapped_observation, wrapped_reward, _, _, info = residual_env.step(zero)
        np.testing.assert_array_equal(info["applied_action"], action)
        np.testing.assert_allclose(info["thrusts"], action[8:] * 50.0, rtol=1e-6)
        np.testing.assert_array_equal(wrapped_observation[:49], observation)
        assert wrapped_reward == reward  # residual penalty is zero for a zero residual
    assert info["reward_terms"]["residual"] == 0.0


def test_spaces_and_the_appended_base_action():
    env = gym.make("usm_gym/TrackResidual-v0")  # by default the residual acts on the thrusters
    assert env.action_space == gym.spaces.Box(-1, 1, (7,), np.float32)
    assert env.observation_space.shape == (49 + 15,)
    observation, _ = env.reset(seed=0)
    residual = np.full(7, 0.5, dtype=np.float32)
    _, _, _, _, info = env.step(residual)
    np.testing.assert_array_equal(observation[49:], info["base_action"])
    scale = RESIDUAL_DEFAULTS["residual_scale"]
    expected = info["base_action"].copy()
    expected[8:] = np.clip(expected[8:] + scale * residual, -1, 1)
    np.testing.assert_allclose(info["applied_action"], expected, atol=1e-7)
    weight = RESIDUAL_DEFAULTS["residual_weight"]
    assert info["reward_terms"]["residual"] == pytest.approx(-weight * 7 * 0.25)
    everything = gym.make("usm_gym/TrackResidual-v0", residual_actions="all")
    assert everything.action_space.shape == (15,)
    bare = gym.make("usm_gym/TrackResidual-v0", observe_base_action=False)
    assert bare.observation_space.shape == (49,)
    with pytest.raises(ValueError, match="residual_scale"):
        gym.make("usm_gym/TrackResidual-v0", residual_scale=-1.0)
    with pytest.raises(ValueError, match="valid: \\['all', 'thrusters', 'joints'\\]"):
        gym.make("usm_gym/TrackResidual-v0", residual_actions="fins")


def test_the_base_policy_sees_raw_observations_under_normalize_observation():
    normalized = gym.wrappers.NormalizeObservation(gym.make("usm_gym/TrackResidual-v0", **KWARGS))
    plain = gym.make("usm_gym/TrackResidual-v0", **KWARGS)
    normalized.reset(seed=3)
    plain.reset(seed=3)
    for _ in range(30):
        observation, _, _, _, info = normalized.step(np.zeros(7))
        _, _, _, _, expected = plain.step(np.zeros(7))
        np.testing.assert_array_equal(info["base_action"], expected["base_action"])
    assert np.abs(observation).max() < 20  # the agent does see normalised observations


def tiny_config(tmp_path, algo="ppo", timesteps=256, **extra):
    hyperparameters = dict(TINY_PPO)
    if algo == "sac":
        hyperparameters = {
            "n_envs": 1,
            "policy": "MlpPolicy",
            "normalize": "{'norm_obs': True, 'norm_reward': False}",
            "learning_starts": 64,
            "batch_size": 32,
            "policy_kwargs": "dict(log_std_init=-3.0, net_arch=[16])",
        }
    return TrainConfig(
        algo=algo,
        env_id="usm_gym/TrackResidual-v0",
        timesteps=timesteps,
        env_kwargs={"episode_seconds": 1.0},
        hyperparameters=hyperparameters,
        eval_every=0,
        checkpoint_every=128,
        **extra,
    )


@pytest.mark.parametrize("algo", ["ppo", "sac"])
def test_sac_and_ppo_learn_and_a_saved_agent_predicts_the_same(algo, tmp_path):
    out = tmp_path / algo
    train(tiny_config(tmp_path, algo, timesteps=192), out, progress=False)
    agent = Agent(out)
    assert agent.model.num_timesteps >= 192
    head = agent.model.policy.action_net if algo == "ppo" else agent.model.policy.actor.mu
    assert np.abs(head.weight.detach().numpy()).max() > 0.0  # moved away from the zero start
    env = gym.make("usm_gym/TrackResidual-v0", episode_seconds=1.0)
    observation, _ = env.reset(seed=20_000)
    action, _ = agent.predict(observation)
    again, _ = load_agent(out).predict(observation)
    np.testing.assert_array_equal(action, again)
    raw, _ = agent.model.predict(agent.normalize(observation), deterministic=True)
    np.testing.assert_array_equal(action, raw)


def test_zero_output_layer_makes_the_first_residual_exactly_zero(tmp_path):
    from stable_baselines3 import PPO

    env = gym.make("usm_gym/TrackResidual-v0")
    model = PPO("MlpPolicy", env, n_steps=64, device="cpu")
    zero_output_layer(model)
    observation, _ = env.reset(seed=0)
    action, _ = model.predict(observation, deterministic=True)
    np.testing.assert_array_equal(action, 0.0)


def test_train_is_interrupted_resumed_and_guards_its_checkpoint(tmp_path, monkeypatch):
    import agents.training

    out = tmp_path / "run"
    config = tiny_config(tmp_path, timesteps=512)
    calls = []

    def interrupt(model, venv, config):
        calls.append(model.num_timesteps)
        raise KeyboardInterrupt

    monkeypatch.setattr(agents.training, "periodic_evaluation", interrupt)
    interrupted = tiny_config(tmp_path, timesteps=512, seed=0)
    interrupted = TrainConfig(**{**interrupted.__dict__, "eval_every": 128})
    with pytest.raises(KeyboardInterrupt):
        train(interrupted, out, progress=False)
    assert calls and (out / "checkpoint.zip").is_file() and not (out / "model.zip").exists()
    monkeypatch.undo()

    with pytest.raises(TrainingError, match="eval_every: saved 128, now 0"):
        train(config, out, resume=True, progress=False)  # another configuration
    with pytest.raises(TrainingError, match="already holds a run"):
        train(interrupted, out, progress=False)
    train(interrupted, out, resume=True, progress=False)
    assert Agent(out).model.num_timesteps >= 512

    good = (out / "checkpoint.zip").read_bytes()
    corrupt = bytearray(good)
    corrupt[len(corrupt) // 2 : len(corrupt) // 2 + 200] = b"\0" * 200
    (out / "checkpoint.zip").write_bytes(bytes(corrupt))
    with pytest.raises(TrainingError, match="corrupt"):
        train(TrainConfig(**{**interrupted.__dict__, "timesteps": 1024}), out, resume=True)
    assert (out / "checkpoint.zip").read_bytes() == bytes(corrupt)  # left as it was


def test_train_and_evaluate_commands_end_to_end(tmp_path, capsys):
    out = tmp_path / "cli-run"
    arguments = ["train", "--algo", "ppo", "--timesteps", "128", "--out", str(out)]
    arguments += ["--env-kwargs", "episode_seconds=1.0", "--n-envs", "1", "--eval-every", "64"]
    arguments += ["--hyperparams", "n_steps=64", "batch_size=32", "n_epochs=1"]
    assert main([*arguments, "--no-progress"]) == 0
    config = json.loads((out / "config.json").read_text())
    assert config["env_kwargs"] == {"episode_seconds": 1.0} and config["n_envs"] == 1
    assert config["hyperparameters"]["n_steps"] == 64
    evaluations = json.loads((out / "evaluations.json").read_text())
    assert len(evaluations) >= 1
    best = Agent(out, which="best")  # the best periodic evaluation's agent is kept
    assert best.model.num_timesteps <= Agent(out).model.num_timesteps
    assert list((out / "tb").rglob("events.out.tfevents*"))
    capsys.readouterr()

    report = tmp_path / "report"
    evaluate = ["evaluate", "--agent", str(out), "--policy", "reference", "traditional"]
    evaluate += ["--env-kwargs", "episode_seconds=1.0", "--episodes", "2", "--out", str(report)]
    assert main(evaluate) == 0
    table = capsys.readouterr().out
    assert "| reference | Track-v0 | 2 |" in table and "| traditional | Track-v0 | 2 |" in table
    assert "| cli-run | TrackResidual-v0 | 2 |" in table
    assert "Condition (every row): " in table and "episode_seconds=1.0" in table
    for name in ("evaluation.md", "evaluation.json", "error.png", "rms.png"):
        assert (report / name).stat().st_size > 0


@pytest.mark.parametrize(
    ("arguments", "message"),
    [
        (["train", "--algo", "a2c", "--timesteps", "1", "--out", "x"], "valid: ['ppo', 'sac'"),
        (["train", "--env", "Ant-v5", "--timesteps", "1", "--out", "x"], "unknown env 'Ant-v5'"),
        (["evaluate", "--agent", "champion"], "shipped agents are ['track-residual'"),
        (["evaluate", "--policy", "oracle"], "valid: ['reference', 'reference-stable'"),
        (["evaluate", "--seed", "10000"], "periodic-evaluation seeds"),
    ],
)
def test_bad_names_get_errors_that_list_the_valid_ones(arguments, message, capsys, tmp_path):
    assert main(arguments) == 2
    assert message in capsys.readouterr().err


def test_the_shipped_agent_acts_on_track_residual():
    agent = load_pretrained("track-residual")
    env = gym.make("usm_gym/TrackResidual-v0")
    observation, _ = env.reset(seed=20_000)
    for _ in range(20):
        action, _ = agent.predict(observation)
        assert action.shape == env.action_space.shape and np.isfinite(action).all()
        observation, *_ = env.step(action)
    with pytest.raises(ValueError, match="valid: \\['track-residual', 'track-scratch'\\]"):
        load_pretrained("track-champion")


def test_rl_zoo3_trains_with_the_shipped_hyperparameters(tmp_path):
    command = [sys.executable, "-m", "rl_zoo3.train", "--algo", "ppo"]
    command += ["--env", "usm_gym/TrackResidual-v0", "--gym-packages", "usm_gym"]
    command += ["--conf-file", str(REPO / "agents" / "hyperparams" / "ppo.yml")]
    command += ["-n", "128", "--eval-freq", "-1", "--log-folder", str(tmp_path), "--seed", "0"]
    command += ["--hyperparams", "n_envs:1", "n_steps:64", "batch_size:32", "n_epochs:1"]
    command += ["--env-kwargs", "episode_seconds:1.0"]
    result = subprocess.run(command, capture_output=True, text=True, timeout=300, cwd=tmp_path)
    assert result.returncode == 0, result.stderr[-2000:]
    assert list(tmp_path.rglob("usm_gym-TrackResidual-v0.zip"))  # rl-zoo3 names it so
