"""The hardening of issue 41: no silent wrong result, no traceback from user input, and no file
or flag that runs code unless the user opts in. Each test fails on the code before it."""

import base64
import json
import math
import pickle
import sys
import zipfile
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.wrappers import ClipAction, RescaleAction

import usm_gym  # noqa: F401  (registers the environments)
from agents.checkpoints import CHECKPOINT, NORMALIZATION
from agents.hyperparameters import TrainingError, make_callbacks, parse_policy_kwargs
from agents.pretrained import PRETRAINED, Agent
from agents.residual import ResidualWrapper, make_track_residual
from agents.training import RESUMED_SEEDS, TrainConfig, _make_vec_env, train, worker_seed
from agents.tune import Sweep
from baselines.policies import ReferencePolicy, make_named_policy
from usm_gym.cli import main
from usm_gym.envs import TrackEnv

sys.path.insert(0, str(Path(__file__).parent))
import interrupting  # noqa: E402

TINY_ENV = {"episode_seconds": 0.5}
TINY_PPO = {"n_steps": 64, "batch_size": 32, "n_epochs": 1,
            "policy_kwargs": "dict(net_arch=[8])", "n_envs": 1}


def tiny_config(**changes) -> TrainConfig:
    from agents.hyperparameters import load_hyperparameters

    base = {**load_hyperparameters("ppo"), **TINY_PPO, **changes.pop("hyperparameters", {})}
    fields = {"algo": "ppo", "env_id": "usm_gym/TrackResidual-v1", "timesteps": 128,
              "n_envs": 1, "env_kwargs": dict(TINY_ENV), "hyperparameters": base,
              "eval_every": 0, "checkpoint_every": 64, **changes}
    return TrainConfig(**fields)


def one_line_error(capsys, message: str) -> None:
    err = capsys.readouterr().err
    assert message in err, err
    assert err.count("\n") == 1 and "Traceback" not in err, err


def malicious_pickle(marker: Path) -> bytes:
    """A pickle that creates ``marker`` when it is loaded."""

    class Payload:
        def __reduce__(self):
            return (Path.touch, (marker,))

    return pickle.dumps(Payload())


# --- silent wrong results ----------------------------------------------------------------------
def test_a_normalize_dict_is_what_the_run_normalises_with(tmp_path):
    options = {"norm_obs": True, "norm_reward": False, "clip_obs": 3.0}
    for given in (str(options), options):  # --hyperparams' string, a YAML mapping
        out = tmp_path / f"run-{type(given).__name__}"
        train(tiny_config(timesteps=64, hyperparameters={"normalize": given}), out,
              progress=False)
        with np.load(out / "normalization.npz") as saved:
            assert float(saved["clip_obs"]) == 3.0  # 10 before
        venv = _make_vec_env(tiny_config(hyperparameters={"normalize": given}).resolved(), 0)
        assert (venv.norm_obs, venv.norm_reward, venv.clip_obs) == (True, False, 3.0)
        venv.close()


def test_controllers_and_the_residual_env_refuse_action_wrappers():
    for wrapper in (lambda env: RescaleAction(env, 0.0, 2.0), ClipAction):
        env = wrapper(gym.make("usm_gym/Track-v1"))
        with pytest.raises(ValueError, match="changes the actions"):
            ReferencePolicy(env)
        with pytest.raises(ValueError, match="changes the actions"):
            ResidualWrapper(wrapper(TrackEnv()), residual_space="thrusters")


def test_episode_start_scalar_resets_every_row_and_a_wrong_length_is_refused():
    env = TrackEnv(current=(0.1, 0.0, 0.0), sensor_noise="ideal")
    policy = make_named_policy("stable-hydro-damped-mass-center", env)
    fresh = make_named_policy("stable-hydro-damped-mass-center", env)
    observation, _ = env.reset(seed=3)
    batch = np.stack([observation, observation])
    policy.predict(batch, episode_start=np.array([True, True]))
    for _ in range(20):  # the integrators charge
        observation, *_ = env.step(policy.predict(observation)[0])
        batch = np.stack([observation, observation])
        policy.predict(batch)
    restarted, _ = policy.predict(batch, episode_start=True)
    expected, _ = fresh.predict(batch, episode_start=np.array([True, True]))
    np.testing.assert_array_equal(restarted, expected)
    with pytest.raises(ValueError, match="one entry per observation"):
        policy.predict(batch, episode_start=np.array([True, False, True]))
    with pytest.raises(ValueError, match="must hold bools"):
        policy.predict(batch, episode_start=np.array([0.5, 0.0]))


@pytest.mark.parametrize("action", [np.array([True]), np.array(["1"]), np.array([object()]),
                                    np.array([1j]), np.array([b"1"])])
def test_the_residual_env_refuses_actions_that_are_not_real_numbers(action):
    env = make_track_residual(episode_seconds=0.1)
    env.reset(seed=0)
    with pytest.raises(ValueError, match="real numbers"):
        env.step(action)


def test_a_huge_residual_is_clipped_as_track_v0_clips_a_huge_action():
    env = make_track_residual(episode_seconds=0.1)
    env.reset(seed=0)
    *_, info = env.step(np.array([1e39]))
    assert info["residual_action"][0] == 1.0
    assert info["gate"] == 2.0


@pytest.mark.parametrize(
    ("change", "match"),
    [
        (lambda o: o.astype(bool), "real numbers"),
        (lambda o: o.astype(str), "real numbers"),
        (lambda o: o.astype(object), "real numbers"),
        (lambda o: o.astype(complex), "real numbers"),
        (lambda o: np.where(np.arange(o.size) == 0, np.nan, o), "must be finite"),
        (lambda o: np.where(np.arange(o.size) == 0, np.inf, o), "must be finite"),
        (lambda o: np.zeros_like(o), "unit quaternion"),
    ],
)
def test_controller_predict_refuses_observations_it_would_answer_with_nan(change, match):
    env = TrackEnv()
    observation, _ = env.reset(seed=0)
    policy = ReferencePolicy(env)
    with pytest.raises(ValueError, match=match):
        policy.predict(change(observation))
    assert np.isfinite(policy.predict(observation)[0]).all()


def test_the_gate_stops_at_the_top_rung():
    env = make_track_residual(episode_seconds=0.1, residual_scale=3.0, gate_offset=0.5)
    env.reset(seed=0)
    top = env._gate_actions[-1].copy()
    *_, info = env.step(np.array([1.0]))
    assert info["gate"] == 2.0  # g_0 + s = 3.5 before, thrusts extrapolated past the top rung
    np.testing.assert_array_equal(info["applied_action"][8:], np.clip(top[8:], -1.0, 1.0))


def test_n_envs_zero_is_refused(capsys, tmp_path):
    out = tmp_path / "run"
    assert main(["train", "--timesteps", "64", "--out", str(out), "--n-envs", "0"]) == 2
    one_line_error(capsys, "--n-envs must be >= 1, got 0")
    assert not out.exists()


def test_an_evaluation_before_the_first_update_says_so(tmp_path, capsys):
    out = tmp_path / "run"
    train(tiny_config(timesteps=64, eval_every=64), out, progress=False)
    (record,) = json.loads((out / "evaluations.json").read_text())
    assert record["timesteps"] == 64 and record["learned_steps"] == 0
    assert "ran the initial policy" in capsys.readouterr().err


# --- resume ------------------------------------------------------------------------------------
def test_an_interrupt_mid_rollout_checkpoints_the_rollouts_start_and_resumes_exactly(tmp_path):
    out = tmp_path / "run"
    callback = [{"interrupting.InterruptAt": {"steps": 100}}, "interrupting.RecordSeeds"]
    config = tiny_config(timesteps=192, checkpoint_every=1000,
                         hyperparameters={"callback": callback})
    interrupting.SEEDS.clear()
    with pytest.raises(KeyboardInterrupt):
        train(config, out, progress=False, allowed_imports=("interrupting",))
    from agents.checkpoints import saved_counters

    assert saved_counters(out / CHECKPOINT)["num_timesteps"] == 64  # not 100
    with np.load(out / NORMALIZATION) as statistics:  # the reset's and those 64 steps'
        assert round(float(statistics["count"])) == 1 + 64
    resumed = tiny_config(timesteps=192, checkpoint_every=1000,
                          hyperparameters={"callback": ["interrupting.RecordSeeds"]})
    with pytest.raises(TrainingError, match="another configuration"):
        train(resumed, out, resume=True, progress=False, allowed_imports=("interrupting",))
    config = json.loads((out / "config.json").read_text())
    config["hyperparameters"]["callback"] = ["interrupting.RecordSeeds"]  # drop the interrupt
    (out / "config.json").write_text(json.dumps(config))
    model = train(resumed, out, resume=True, progress=False, allowed_imports=("interrupting",))
    assert saved_counters(model)["num_timesteps"] == 192  # 64 + two rollouts, not 100 + 128
    first, after = interrupting.SEEDS
    assert first == [0] and after == [worker_seed(0, 64)] and after != first


def test_resumed_worker_seeds_are_new_reproducible_and_clear_of_the_evaluation_seeds():
    seeds = {worker_seed(seed, steps) for seed in range(4) for steps in (64, 128, 10_240)}
    assert len(seeds) == 12
    assert all(RESUMED_SEEDS[0] <= s < RESUMED_SEEDS[1] - 255 for s in seeds)
    assert worker_seed(3, 128) == worker_seed(3, 128)


def test_a_folder_whose_run_died_before_a_checkpoint_is_no_obstacle(tmp_path, capsys):
    out = tmp_path / "run"
    out.mkdir()
    (out / "config.json").write_text(json.dumps(tiny_config(timesteps=64).resolved().to_json()))
    with pytest.raises(TrainingError, match="stopped before its first checkpoint"):
        train(tiny_config(timesteps=64), out, resume=True, progress=False)
    train(tiny_config(timesteps=64), out, progress=False)
    assert "starting it again" in capsys.readouterr().err
    assert (out / CHECKPOINT).exists()


@pytest.mark.parametrize("env_kwargs", [None, []])
def test_resume_of_a_config_with_bad_env_kwargs_is_one_line(env_kwargs, tmp_path, capsys):
    out = tmp_path / "run"
    out.mkdir()
    config = {**tiny_config().to_json(), "env_kwargs": env_kwargs}
    (out / "config.json").write_text(json.dumps(config))
    assert main(["train", "--resume", "--out", str(out), "--no-progress"]) == 2
    one_line_error(capsys, "is corrupt")


def test_resume_of_a_checkpoint_of_another_algorithm_is_one_line(tmp_path, capsys):
    out = tmp_path / "run"
    train(tiny_config(timesteps=64), out, progress=False)
    config = json.loads((out / "config.json").read_text())
    config["algo"] = "td3"
    config["hyperparameters"] = {"policy_kwargs": "dict(net_arch=[8])", "n_envs": 1,
                                 "buffer_size": 100, "learning_starts": 10}
    (out / "config.json").write_text(json.dumps(config))
    assert main(["train", "--resume", "--timesteps", "128", "--out", str(out),
                 "--no-progress"]) == 2
    one_line_error(capsys, "does not fit this run's TD3 model")


# --- hyperparameters SB3 cannot run ------------------------------------------------------------
@pytest.mark.parametrize(
    ("algo", "hyperparameters", "message"),
    [
        ("ars", ["n_delta=0"], "n_delta must be >= 1"),
        ("ppo", ["n_epochs=0"], "n_epochs must be >= 1"),
        ("sac", ["noise_type=normal", "noise_std=-1"], "noise_std must be >= 0"),
        ("ppo", ["gamma=7"], "gamma must be >= 0.0 and <= 1.0"),
        ("ppo", ["gae_lambda=-3"], "gae_lambda must be >= 0.0 and <= 1.0"),
        ("ppo", ["clip_range=-1"], "clip_range must be > 0.0"),
        ("ppo", ["learning_rate=lin_-1"], "learning_rate must be a number or a schedule"),
        ("ppo", ["normalize_advantage=1"], "normalize_advantage must be True or False"),
        ("ars", ["n_top=9"], "n_top (9) must be at most n_delta (8)"),
        ("ars", ["n_top=2.5"], "n_top must be an integer"),
        ("sac", ["ent_coef=automatic"], "ent_coef must be a number or 'auto'"),
        ("sac", ["replay_buffer_kwargs=lin_-1"], "replay_buffer_kwargs must be a dict"),
        ("ppo", ["policy=CnnPolicyy"], "unknown ppo policy 'CnnPolicyy'"),
        ("ppo", ["normalize={'clip_obs': -1}"], "normalize option clip_obs"),
        ("ppo", ["normalize={'norm_rewards': True}"], "unknown normalize options"),
        ("ppo", ["_init_setup_model=False"], "unknown ppo hyperparameters"),
    ],
)
def test_hyperparameters_sb3_cannot_run_are_refused_before_anything_is_written(
    algo, hyperparameters, message, tmp_path, capsys
):
    out = tmp_path / "run"
    arguments = ["train", "--algo", algo, "--timesteps", "64", "--out", str(out),
                 "--hyperparams", *hyperparameters]
    assert main(arguments) == 2
    one_line_error(capsys, message)
    assert not out.exists()


def test_named_schedules_and_objects_build(tmp_path):
    out = tmp_path / "run"
    train(tiny_config(timesteps=64, hyperparameters={
        "learning_rate": "lin_3e-4",
        "policy_kwargs": "dict(net_arch=dict(pi=[8], vf=[8]), activation_fn=nn.Tanh)",
    }), out, progress=False)
    import torch

    model = Agent(out).model
    assert model.policy.activation_fn is torch.nn.Tanh
    assert math.isclose(model.lr_schedule(1.0), 3e-4) and model.lr_schedule(0.0) == 0.0


# --- tune --------------------------------------------------------------------------------------
@pytest.mark.parametrize(
    ("changes", "message"),
    [
        ({"timesteps": 4096}, "eval_every (10000) must be at most timesteps (4096)"),
        ({"cpus_per_trial": 10_000.0}, "more than this machine's"),
        ({"cpus_per_trial": math.inf}, "cpus_per_trial must be a finite number > 0"),
        ({"space": {"hyperparameters": {"learning_rate": {"loguniform": [0, 1e-3]}}}},
         "loguniform needs low > 0"),
        ({"space": {"hyperparameters": {"learning_rate": {"uniform": [1e-3, 1e-4]}}}},
         "uniform needs low < high"),
        ({"space": {"hyperparameters": {"n_epochs": {"randint": [1.5, 3]}}}},
         "randint needs [low, high] of integers"),
        ({"space": {"hyperparameters": {"gamma": {"grid": [0.5, 99]}}}},
         "gamma must be >= 0.0 and <= 1.0, got 99"),
        ({"space": {"hyperparameters": {"n_epochs": {"randint": [1, 1000.5]}}}},
         "randint needs [low, high] of integers"),
        ({"space": {"env_kwargs": {"max_current_speed": {"choice": [0.1, 9.0]}}}},
         "max_current_speed must be finite"),
        ({"space": {"env_kwargs": {"observe_history": {"uniform": [0, 1]}}}},
         "observe_history must be an integer, got 0.5"),
    ],
)
def test_a_sweep_is_checked_whole_before_ray_starts(changes, message):
    settings = {"algo": "ppo", "env_id": "usm_gym/TrackResidual-v1", "timesteps": 20_000,
                "space": {}, "out": "unused", **changes}
    with pytest.raises(TrainingError) as error:
        Sweep(**settings).checked()
    assert message in str(error.value)


# --- tracebacks --------------------------------------------------------------------------------
@pytest.mark.parametrize(
    ("arguments", "message"),
    [
        (["evaluate", "--seed", "-5"], "--seed must be >= 0"),
        (["evaluate", "--policy"], "nothing to evaluate"),
    ],
)
def test_evaluate_user_errors_are_one_line(arguments, message, capsys):
    assert main(arguments) == 2
    one_line_error(capsys, message)


@pytest.mark.parametrize("config", [{}, {"algo": "ppo", "env_id": "usm_gym/Track-v1",
                                          "env_kwargs": None, "hyperparameters": {},
                                          "seed": 0, "n_envs": 1}])
def test_evaluate_an_agent_with_a_broken_config_is_one_line(config, tmp_path, capsys):
    folder = tmp_path / "agent"
    folder.mkdir()
    (folder / "config.json").write_text(json.dumps(config))
    (folder / "model.zip").write_bytes(b"")
    assert main(["evaluate", "--agent", str(folder), "--episodes", "1"]) == 2
    one_line_error(capsys, "config.json")


def test_an_empty_batch_is_refused_by_an_agent():
    from agents import load_pretrained

    with pytest.raises(ValueError, match="got \\(0, 162\\)"):
        load_pretrained("track-residual").predict(np.zeros((0, 162)))
    with pytest.raises(ValueError, match="got \\(0, 162\\)"):
        ReferencePolicy(TrackEnv()).predict(np.zeros((0, 162)))


def test_an_unknown_flag_shows_the_subcommands_usage(capsys):
    with pytest.raises(SystemExit) as exit_:
        main(["info", "--bogus"])
    assert exit_.value.code == 2
    err = capsys.readouterr().err
    assert "usage: usm-gym info" in err and "unrecognized arguments: --bogus" in err


@pytest.mark.parametrize("name", ["tracking_weight", "energy_weight", "action_rate_weight"])
def test_huge_reward_weights_are_refused(name):
    with pytest.raises(ValueError, match=f"{name} must be finite and >= 0.0 and <= 1000000.0"):
        gym.make("usm_gym/Track-v1", **{name: 1e308})
    with pytest.raises(ValueError, match="residual_weight must be finite"):
        make_track_residual(residual_weight=1e308)


def test_a_named_controller_that_does_not_fit_the_env_is_named():
    with pytest.raises(ValueError, match="gate_policy 'stable-hydro-quasi-static-soft-mass-"
                                         "center-reach-fused' does not fit this env"):
        make_track_residual(control_dt=1.0)


def test_ik_settings_that_give_nan_are_refused_at_construction():
    pose = gym.make("usm_gym/PoseTrack-v1")
    for ik in ("pseudoinverse", "weighted_pseudoinverse"):
        with pytest.raises(ValueError, match="at most as many task rows as joints"):
            ReferencePolicy(pose, stabilize=True, ik=ik)
    with pytest.raises(ValueError, match="stabilize_weight must be finite and >= 0.0 and <= "):
        ReferencePolicy(TrackEnv(), stabilize=True, stabilize_weight=1e6)
    with pytest.raises(ValueError, match="lambda_w must be finite and >= 0.0 and <= 1000.0"):
        ReferencePolicy(TrackEnv(), lambda_w=1e155)


def test_the_largest_accepted_ik_settings_act_finitely():
    for kwargs in ({"stabilize": True, "stabilize_weight": 1e3}, {"lambda_w": 1e3},
                   {"lambda_max": 1e3, "lambda_min": 1e3}):
        for env_id in ("usm_gym/Track-v1", "usm_gym/PoseTrack-v1"):
            env = gym.make(env_id)
            policy = ReferencePolicy(env, **kwargs)
            observation, _ = env.reset(seed=1)
            for _ in range(100):
                action, _ = policy.predict(observation)
                assert np.isfinite(action).all(), (kwargs, env_id)
                observation, *_ = env.step(action)


# --- the trust model ---------------------------------------------------------------------------
def test_a_callback_module_is_not_imported_unless_allowed():
    sys.modules.pop("this", None)
    with pytest.raises(TrainingError, match="--allow-import this"):
        make_callbacks("this.X")
    assert "this" not in sys.modules
    with pytest.raises(TrainingError, match="no class 'this.X'"):
        make_callbacks("this.X", allowed_imports=("this",))


def test_a_foreign_run_config_cannot_import_a_callback_on_resume(tmp_path, capsys):
    out = tmp_path / "run"
    train(tiny_config(timesteps=64), out, progress=False)
    config = json.loads((out / "config.json").read_text())
    config["hyperparameters"]["callback"] = "antigravity.Fly"
    (out / "config.json").write_text(json.dumps(config))
    sys.modules.pop("antigravity", None)
    assert main(["train", "--resume", "--timesteps", "128", "--out", str(out),
                 "--no-progress"]) == 2
    one_line_error(capsys, "is not imported")
    assert "antigravity" not in sys.modules


def test_policy_kwargs_are_literals_and_named_objects_only(tmp_path):
    marker = tmp_path / "ran"
    attack = (f"nn.__builtins__['__import__']('pathlib').Path({str(marker)!r}).touch() "
              "or dict(net_arch=[8])")
    with pytest.raises(TrainingError, match="is not a literal"):
        parse_policy_kwargs(attack)
    assert not marker.exists()
    with pytest.raises(TrainingError, match="unknown name 'os.system'"):
        parse_policy_kwargs("dict(activation_fn=os.system)")
    import torch

    parsed = parse_policy_kwargs("dict(net_arch=dict(pi=[64, 64]), activation_fn=th.nn.ReLU, "
                                 "optimizer_class=th.optim.AdamW, log_std_init=-1.5)")
    assert parsed == {"net_arch": {"pi": [64, 64]}, "activation_fn": torch.nn.ReLU,
                      "optimizer_class": torch.optim.AdamW, "log_std_init": -1.5}
    assert parse_policy_kwargs({"activation_fn": "nn.Tanh"}) == {"activation_fn": torch.nn.Tanh}


def test_a_crafted_normalisation_pickle_is_never_unpickled(tmp_path, capsys):
    out = tmp_path / "run"
    train(tiny_config(timesteps=64), out, progress=False)
    marker = tmp_path / "ran"
    (out / "checkpoint_vecnormalize.pkl").write_bytes(malicious_pickle(marker))
    assert main(["train", "--resume", "--timesteps", "128", "--out", str(out),
                 "--no-progress"]) == 2
    one_line_error(capsys, "does not unpickle")
    assert not marker.exists()


def crafted_model(source: Path, target: Path, marker: Path) -> None:
    """``source``'s SB3 file with a pickle that creates ``marker`` in its data."""
    with zipfile.ZipFile(source) as archive:
        members = {name: archive.read(name) for name in archive.namelist()}
    data = json.loads(members["data"])
    payload = base64.b64encode(malicious_pickle(marker)).decode()
    for key in ("policy_class", "observation_space", "action_space", "lr_schedule"):
        if key in data:
            data[key] = {":type:": "x", ":serialized:": payload}
    members["data"] = json.dumps(data).encode()
    with zipfile.ZipFile(target, "w") as archive:
        for name, content in members.items():
            archive.writestr(name, content)


def test_crafted_model_files_run_no_code_on_resume_or_on_load(tmp_path):
    out = tmp_path / "run"
    train(tiny_config(timesteps=64), out, progress=False)
    marker = tmp_path / "ran"
    for name in (CHECKPOINT, "model.zip"):
        crafted_model(out / name, out / name, marker)
    agent = Agent(out)
    assert np.isfinite(agent.predict(np.zeros(agent.observation_size))[0]).all()
    train(tiny_config(timesteps=128), out, resume=True, progress=False)
    assert not marker.exists()
    assert (out / NORMALIZATION).exists()


@pytest.mark.slow
def test_the_training_fuzzer_finds_no_problem_in_its_quick_parts(tmp_path):
    import fuzz_training as fuzz

    tally = fuzz.Tally()
    fuzz.fuzz_code_values(tally, tmp_path)
    fuzz.fuzz_spaces(tally, np.random.default_rng(2), 40)
    fuzz.fuzz_policy_inputs(tally, np.random.default_rng(3), 10)
    assert tally.problems == []
    assert tally.counts["refused"] > 50  # it tried what it should refuse


# --- messages and output (issue 43's command-line list) ------------------------------------------
@pytest.mark.parametrize(
    ("make", "match"),
    [
        (lambda: gym.make("usm_gym/Track-v1", tracking_weigth=1.0),
         "did you mean 'tracking_weight'"),
        (lambda: make_track_residual(curent=None), "did you mean 'current'"),
        (lambda: make_track_residual(residual_scal=1.0), "did you mean 'residual_scale'"),
        (lambda: make_named_policy("stable-hydro-damped-mass-centre", TrackEnv()),
         "did you mean 'stable-hydro-damped-mass-center'"),
        (lambda: tiny_config(hyperparameters={"n_epoch": 1}).resolved(),
         "did you mean 'n_epochs'"),
    ],
)
def test_a_misspelt_name_gets_the_likely_one(make, match):
    with pytest.raises(ValueError, match=match):
        make()


def test_train_prints_its_validation_scores_and_evaluate_names_every_file(tmp_path, capsys):
    out = tmp_path / "run"
    arguments = ["train", "--timesteps", "128", "--out", str(out), "--env-kwargs",
                 "episode_seconds=0.5", "--n-envs", "1", "--no-progress", "--eval-every", "64",
                 "--hyperparams", "n_steps=64", "batch_size=32", "n_epochs=1",
                 "policy_kwargs=dict(net_arch=[8])"]
    assert main(arguments) == 0
    printed = capsys.readouterr().out
    records = json.loads((out / "evaluations.json").read_text())
    best = max(records, key=lambda record: record["mean_return"])
    assert (f"best (best_model.zip) return {best['mean_return']:.1f}, RMS "
            f"{100 * best['mean_rms_error_m']:.2f} cm at step {best['timesteps']}") in printed
    report = tmp_path / "report"
    assert main(["evaluate", "--policy", "reference", "--env-kwargs", "episode_seconds=0.2",
                 "--episodes", "1", "--out", str(report)]) == 0
    wrote = capsys.readouterr().out.splitlines()[-1]
    assert all(str(report / name) in wrote for name in ("evaluation.md", "evaluation.json",
                                                        "error.png", "rms.png"))


def test_tune_help_shows_every_default(capsys):
    with pytest.raises(SystemExit):
        main(["tune", "--help"])
    text = " ".join(capsys.readouterr().out.split())
    for default in ("(default: 1)", "default: mean_return", "(default: asha)",
                    "(default: 10000, shorter than train's 50000"):
        assert default in text, default


@pytest.mark.slow
def test_the_input_fuzzer_finds_nothing_silent_or_raising():
    """``tests/fuzz_inputs.py`` in full (about 1,500 tries, 35 s): every try refused or
    run, none accepted silently, none raising another exception."""
    import fuzz_inputs as fuzz

    outcomes = [(label, fuzz.classify(try_, wrong, 2)) for label, try_, wrong in fuzz.tries()]
    assert len(outcomes) > 1000
    assert [(label, o) for label, o in outcomes if o not in ("refused", "ran")] == []


@pytest.mark.parametrize("name", PRETRAINED)
def test_a_shipped_agent_loaded_without_pickles_acts_as_sb3s_own_load(name):
    """The model rebuilt from config.json with the file's tensors alone predicts what SB3's
    ``load`` (which unpickles the file's data; safe here, the files are ours) predicts."""
    from agents import load_pretrained
    from agents.hyperparameters import algorithm_class

    agent = load_pretrained(name)
    reference = algorithm_class(agent.config["algo"]).load(agent.folder / "model.zip",
                                                           device="cpu")
    observations = np.random.default_rng(0).normal(size=(50, agent.observation_size))
    ours, _ = agent.model.predict(observations.astype(np.float32), deterministic=True)
    theirs, _ = reference.predict(observations.astype(np.float32), deterministic=True)
    np.testing.assert_array_equal(ours, theirs)
    assert agent.model.num_timesteps == reference.num_timesteps
