"""The train, evaluate and hyperparams commands and the agent API on bad input, resumes and
interrupts: one line and exit 2 for a user error, nothing written before the checks pass."""

import contextlib
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import usm_gym  # noqa: F401  (registers the environments)
from agents import load_pretrained
from agents.pretrained import Agent
from agents.residual_config import RESIDUAL_DEFAULTS, RESIDUAL_ENV_ID, recorded_env_kwargs
from baselines.policies import FUSED_FIX_WEIGHT
from usm_gym.cli import main

pytestmark = pytest.mark.rl  # the agents need the rl extra

REPO = Path(__file__).resolve().parents[1]
TINY = ["--env-kwargs", "episode_seconds=0.5", "--n-envs", "1", "--no-progress"]
TINY += ["--hyperparams", "n_steps=64", "batch_size=32", "n_epochs=1"]
TINY += ["policy_kwargs=dict(net_arch=[8])"]


def one_line_error(capsys, message: str) -> None:
    err = capsys.readouterr().err
    assert message in err, err
    assert err.count("\n") == 1 and "Traceback" not in err, err


def train_tiny(out: Path, timesteps: int = 128, *extra: str) -> int:
    arguments = ["train", "--timesteps", str(timesteps), "--out", str(out), *TINY]
    return main([*arguments, "--eval-every", "64", "--checkpoint-every", "64", *extra])


@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("runs") / "tiny"
    assert train_tiny(out) == 0
    return out


# --- the agent API ---------------------------------------------------------------------------
@pytest.mark.parametrize(
    ("observation", "match"),
    [
        (np.zeros(1), "observation must have shape \\(162,\\) or \\(n_envs, 162\\), got \\(1,\\)"),
        (np.float32(0.0), "shape \\(162,\\) or \\(n_envs, 162\\), got \\(\\)"),
        (np.zeros((2, 3, 162)), "got \\(2, 3, 162\\)"),
        (np.full(162, np.nan), "must be finite"),
        (np.array(["0"] * 162), "numeric array of shape \\(162,\\)"),
        ([[0.0] * 162, [0.0] * 3], "array of shape \\(162,\\)"),
    ],
)
def test_agent_predict_refuses_bad_observations_naming_the_shape(observation, match):
    agent = load_pretrained("track-residual")
    with pytest.raises(ValueError, match=match):
        agent.predict(observation)
    batch, _ = agent.predict(np.zeros((3, 162)))  # a batch is fine
    assert batch.shape == (3, 1)


def test_missing_rl_extra_is_named_before_anything_slow(monkeypatch):
    import importlib.util

    real = importlib.util.find_spec
    monkeypatch.setattr(
        importlib.util,
        "find_spec",
        lambda name, *args: None if name == "stable_baselines3" else real(name, *args),
    )
    with pytest.raises(ImportError, match="pip install 'usm-gym\\[rl\\]'"):
        load_pretrained("track-residual")


def test_cases_without_the_plots_extra_says_so_before_running(monkeypatch, capsys, tmp_path):
    import importlib.util

    import baselines.cases

    real = importlib.util.find_spec
    monkeypatch.setattr(
        importlib.util,
        "find_spec",
        lambda name, *args: None if name == "matplotlib" else real(name, *args),
    )
    monkeypatch.setattr(baselines.cases, "run_cases", lambda *a, **k: pytest.fail("ran"))
    assert main(["cases", "--out", str(tmp_path / "cases")]) == 2
    one_line_error(capsys, "pip install 'usm-gym[plots]', or pass --no-plots")
    assert not (tmp_path / "cases").exists()


# --- TrackResidual-v1 kwargs -----------------------------------------------------------------
def test_track_residual_without_hydrodynamics_drops_its_default_current():
    env = gym.make("usm_gym/TrackResidual-v1", hydrodynamics=False)
    env.reset(seed=0)
    np.testing.assert_array_equal(env.unwrapped.current, 0.0)
    with pytest.raises(ValueError, match="needs hydrodynamics"):  # asked for: still an error
        gym.make("usm_gym/TrackResidual-v1", hydrodynamics=False, current="random")


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"base_policy_kwargs": {"stabilize": "yes"}}, "stabilize must be True or False"),
        ({"base_policy_kwargs": {"gain": 3}}, "unknown base_policy_kwargs \\['gain'\\]"),
        ({"base_policy_kwargs": "stabilize"}, "base_policy_kwargs must be a dict"),
        ({"base_policy": "reference-stabel"}, "valid: \\['reference', 'reference-stable'"),
        ({"residual_actions": "thrusters"}, "residual kwargs: \\['base_policy'"),
        ({"residual_space": ["thrusters"]}, "unknown residual_space \\['thrusters'\\]"),
        ({"wrench_limits": (40.0, float("nan"))}, "wrench_limits moment"),
        ({"observe_base_action": "yes"}, "observe_base_action must be True or False"),
        ({"observe_offsets": 1}, "observe_offsets must be True or False"),
    ],
)
def test_track_residual_refuses_bad_kwargs(kwargs, match):
    with pytest.raises(ValueError, match=match):
        gym.make("usm_gym/TrackResidual-v1", **kwargs)


def test_the_manual_states_the_residual_defaults():
    readme = (REPO / "docs" / "residual-rl.md").read_text()
    for key, value in RESIDUAL_DEFAULTS.items():
        if key in ("drift_shaping", "shaping_gamma"):
            continue
        shown = f'`"{value}"`' if isinstance(value, str) else str(value)
        assert f"| `{key}` | {shown} |" in readme, key
    shaping = (RESIDUAL_DEFAULTS["drift_shaping"], RESIDUAL_DEFAULTS["shaping_gamma"])
    assert f"| `drift_shaping`, `shaping_gamma` | {shaping[0]}, {shaping[1]} |" in readme


# --- evaluate --------------------------------------------------------------------------------
def test_evaluate_refuses_an_agent_on_another_task(capsys, monkeypatch):
    import agents.comparison

    monkeypatch.setattr(agents.comparison, "rollout", lambda *a, **k: pytest.fail("ran"))
    arguments = ["evaluate", "--agent", "track-residual", "--env", "usm_gym/PoseTrack-v1"]
    assert main(arguments) == 2
    one_line_error(capsys, "acts on usm_gym/TrackResidual-v1 (the usm_gym/Track-v1 task)")


def test_evaluate_refuses_an_out_that_is_a_file_before_evaluating(capsys, monkeypatch, tmp_path):
    import agents.comparison

    monkeypatch.setattr(agents.comparison, "compare", lambda *a, **k: pytest.fail("ran"))
    target = tmp_path / "report.md"
    target.write_text("mine\n")
    assert main(["evaluate", "--out", str(target)]) == 2
    one_line_error(capsys, "is a file")
    assert target.read_text() == "mine\n"


# --- train: user errors ----------------------------------------------------------------------
@pytest.mark.parametrize(
    ("arguments", "message"),
    [
        (["--env-kwargs", "gravity=0"], "bad env kwargs for usm_gym/TrackResidual-v1"),
        (["--env-kwargs", "current=storm"], "current must be None, a 3-vector or 'random'"),
        (["--hyperparams", "gamma_typo=0.9"], "unknown ppo hyperparameters ['gamma_typo']"),
        (["--hyperparams", "learning_rate=abc"], "learning_rate must be a number or a schedule"),
        (["--hyperparams", "n_epochs=2.5"], "n_epochs must be an integer"),
        (["--hyperparams", "frame_stack=4"], "unknown ppo hyperparameters ['frame_stack']"),
        (["--hyperparams", "policy_kwargs=dict(net_arch=["], "policy_kwargs does not parse"),
        (["--n-envs", "-1"], "--n-envs must be >= 1, got -1"),
        (["--checkpoint-every", "0"], "checkpoint_every must be an integer >= 1"),
        (["--eval-every", "-1"], "eval_every must be an integer >= 0"),
        (["--eval-episodes", "0"], "eval_episodes must be an integer >= 1"),
        (["--eval-episodes", "101"], "eval_episodes must be at most 100"),
        (["--algo", "a2c"], "unknown algorithm 'a2c'"),
        (["--torch-threads", "0"], "--torch-threads must be >= 1, got 0"),
    ],
)
def test_train_user_errors_are_one_line_and_write_nothing(arguments, message, capsys, tmp_path):
    out = tmp_path / "run"
    assert main(["train", "--timesteps", "64", "--out", str(out), *arguments]) == 2
    one_line_error(capsys, message)
    assert not out.exists()


def test_train_sets_torchs_threads_before_anything_else(monkeypatch, capsys, tmp_path):
    import torch

    calls = []
    monkeypatch.setattr(torch, "set_num_threads", calls.append)
    out = tmp_path / "run"
    arguments = ["train", "--timesteps", "64", "--out", str(out), "--env-kwargs", "gravity=0"]
    assert main(arguments) == 2 and calls == [1]  # the default
    assert main([*arguments, "--torch-threads", "3"]) == 2 and calls == [1, 3]


def test_train_refuses_an_out_that_is_a_file_and_a_missing_budget(capsys, tmp_path):
    target = tmp_path / "notes.txt"
    target.write_text("mine\n")
    assert main(["train", "--timesteps", "64", "--out", str(target)]) == 2
    one_line_error(capsys, "is a file")
    assert main(["train", "--out", str(tmp_path / "run")]) == 2
    one_line_error(capsys, "--timesteps is required for a new run")


def test_a_resume_of_nothing_creates_no_directory(capsys, tmp_path):
    out = tmp_path / "never"
    assert main(["train", "--resume", "--out", str(out), "--timesteps", "128"]) == 2
    one_line_error(capsys, "nothing to resume")
    assert not out.exists()


def test_corrupt_run_files_are_refused_and_left_as_they_are(tiny_run, capsys, tmp_path):
    import shutil

    for name, junk in (("config.json", b"{not json"), ("checkpoint_normalization.npz", b"junk")):
        run = tmp_path / name
        shutil.copytree(tiny_run, run)
        (run / name).write_bytes(junk)
        assert main(["train", "--resume", "--out", str(run), "--timesteps", "256"]) == 2
        one_line_error(capsys, "is corrupt")
        assert (run / name).read_bytes() == junk


# --- train: what a run records, resumes and schedules ----------------------------------------
def test_a_run_records_one_budget_and_rounds_a_short_eval_interval(capsys, tmp_path):
    out = tmp_path / "run"
    arguments = ["train", "--timesteps", "128", "--out", str(out), *TINY, "--eval-every", "10"]
    assert main(arguments) == 0
    assert "eval_every 10 is shorter than one PPO rollout" in capsys.readouterr().err
    config = json.loads((out / "config.json").read_text())
    assert config["eval_every"] == 64 and config["timesteps"] == 128
    assert "n_timesteps" not in config["hyperparameters"]
    steps = [record["timesteps"] for record in json.loads((out / "evaluations.json").read_text())]
    assert steps == [64, 128]


def test_tensorboard_gets_the_update_scalars(tmp_path):
    """One rollout and one update: SB3 dumps an update's scalars only when the next rollout
    starts, so without the final dump they never reach TensorBoard."""
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    assert train_tiny(tmp_path / "run", timesteps=64) == 0
    tags = set()
    for events in (tmp_path / "run" / "tb").rglob("events.out.tfevents*"):
        accumulator = EventAccumulator(str(events))
        accumulator.Reload()
        tags |= set(accumulator.Tags()["scalars"])
    assert {"train/value_loss", "train/approx_kl", "eval/mean_rms_error_m"} <= tags, tags


def test_resume_reads_the_saved_configuration_and_keeps_the_schedule(tiny_run, capsys, tmp_path):
    import shutil

    run = tmp_path / "run"
    shutil.copytree(tiny_run, run)
    config = json.loads((run / "config.json").read_text())
    assert config.pop("eval_episodes") == 6
    (run / "config.json").write_text(json.dumps(config))  # saved before eval_episodes existed
    saved = (run / "config.json").read_text()
    assert main(["train", "--resume", "--out", str(run), "--timesteps", "100"]) == 2
    one_line_error(capsys, "has done 128 steps, more than --timesteps 100")
    assert (run / "config.json").read_text() == saved  # nothing written
    arguments = ["train", "--resume", "--out", str(run), "--seed", "5", "--algo", "ppo"]
    assert main(arguments) == 2
    err = capsys.readouterr().err
    assert "seed: saved 0, now 5" in err and "algo" not in err  # only what differs
    assert main(["train", "--resume", "--out", str(run), "--timesteps", "256"]) == 0
    config = json.loads((run / "config.json").read_text())
    assert config["timesteps"] == 256 and config["eval_episodes"] == 6
    steps = [record["timesteps"] for record in json.loads((run / "evaluations.json").read_text())]
    assert steps == [64, 128, 192, 256]  # on schedule, no extra evaluation after the resume
    assert Agent(run).model.num_timesteps == 256


def test_a_run_records_every_residual_kwarg_and_a_run_on_a_retired_id_is_refused(
    tiny_run, capsys, tmp_path
):
    """A new run's config.json holds every residual kwarg it ran with, so that loading it
    needs nothing but its versioned id; a run saved on a retired -v0 id is refused on resume
    and on load with one line that names what replaced it."""
    import shutil

    config = json.loads((tiny_run / "config.json").read_text())
    assert config["env_id"] == RESIDUAL_ENV_ID == "usm_gym/TrackResidual-v1"
    recorded = config["env_kwargs"]
    assert set(RESIDUAL_DEFAULTS) <= set(recorded)
    assert recorded["gate_floor"] == [0.05, 10.0] and recorded["observe_history"] == 1
    assert recorded["gate_policy"] == RESIDUAL_DEFAULTS["gate_policy"]
    env = Agent(tiny_run).make_env()
    assert env.get_wrapper_attr("gate_floor") == (0.05, 10.0)
    assert [rung.thrusters.reach_kp for rung in env.get_wrapper_attr("gate_policies")] == [
        500.0, 500.0]
    controllers = [env.get_wrapper_attr("base_policy"), *env.get_wrapper_attr("gate_policies")]
    assert [c.estimator.weight for c in controllers] == [FUSED_FIX_WEIGHT] * 3
    run = tmp_path / "old"
    shutil.copytree(tiny_run, run)
    (run / "config.json").write_text(json.dumps({**config,
                                                 "env_id": "usm_gym/TrackResidual-v0"}))
    assert main(["train", "--resume", "--out", str(run), "--timesteps", "192"]) == 2
    one_line_error(capsys, "usm_gym/TrackResidual-v0 is retired")
    with pytest.raises(ValueError, match="today's definitions are usm_gym/TrackResidual-v1"):
        Agent(run)


def test_a_space_without_a_gate_records_no_ladder_and_builds():
    """The gate's own kwargs belong to the gate space alone: the other spaces refuse them, so
    a run's record in another space holds none, and its env builds from the record."""
    for space in ("thrusters", "wrench"):
        kwargs = recorded_env_kwargs(RESIDUAL_ENV_ID, {"residual_space": space})
        assert not {"gate_policy", "gate_policy_kwargs", "gate_offset"} & set(kwargs)
        assert kwargs["gate_floor"] == (0.0, 0.0)
        gym.make(RESIDUAL_ENV_ID, episode_seconds=0.1, **kwargs).close()


def test_the_progress_bar_counts_the_whole_budget(tiny_run, capsys, tmp_path):
    import shutil

    run = tmp_path / "run"
    shutil.copytree(tiny_run, run)
    assert main(["train", "--resume", "--out", str(run), "--timesteps", "192"]) == 0
    err = capsys.readouterr().err
    assert "128/192" in err and "192/192" in err and "step/s" in err


# --- interrupts ------------------------------------------------------------------------------
@contextlib.contextmanager
def sigint_not_ignored():
    """Start a child as a terminal would, with SIGINT at its default. A shell without job
    control starts a background job (``.ci/run &``, ``nohup pytest &``) with SIGINT ignored,
    an ignored signal is inherited through exec (a handled one is reset), and Python then
    installs no KeyboardInterrupt handler: the child would never see the Ctrl-C."""
    if signal.getsignal(signal.SIGINT) != signal.SIG_IGN:
        yield
        return
    signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, signal.SIG_IGN)


@pytest.mark.slow
@pytest.mark.parametrize("target", ["process group", "main process"])
def test_ctrl_c_writes_the_checkpoint_closes_the_workers_and_exits_130(target, tmp_path):
    """Two subprocess workers (the default); SIGINT to the whole group, as a terminal's
    Ctrl-C sends it, or to the main process alone."""
    out = tmp_path / "run"
    command = [sys.executable, "-m", "usm_gym.cli", "train", "--timesteps", "1000000"]
    command += ["--out", str(out), "--no-progress", "--env-kwargs", "episode_seconds=0.5"]
    command += ["--hyperparams", "n_steps=64", "batch_size=64", "n_epochs=1"]
    with sigint_not_ignored():
        process = subprocess.Popen(
            command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
            start_new_session=True,
        )
    deadline = time.monotonic() + 120
    while not (out / "tb").exists() and time.monotonic() < deadline:  # training has begun
        time.sleep(0.1)
    time.sleep(1.0)
    sent = time.monotonic()
    if target == "process group":
        os.killpg(process.pid, signal.SIGINT)
    else:
        process.send_signal(signal.SIGINT)
    try:
        _, err = process.communicate(timeout=20)
    finally:
        if process.poll() is None:
            os.killpg(process.pid, signal.SIGKILL)
    assert process.returncode == 130, err[-3000:]
    assert time.monotonic() - sent < 10
    assert "interrupted: checkpoint written" in err and "Traceback" not in err, err[-3000:]
    assert (out / "checkpoint.zip").is_file()


# --- the hyperparameter files for rl-zoo3 ------------------------------------------------------
def test_hyperparams_prints_the_installed_file_that_rl_zoo3_reads(capsys):
    assert main(["hyperparams", "ppo"]) == 0
    path = Path(capsys.readouterr().out.strip())
    assert path.is_file() and "usm_gym/TrackResidual-v1:" in path.read_text()
    assert main(["hyperparams", "a2c"]) == 2
    one_line_error(capsys, "valid: ['ppo', 'sac', 'td3', 'ars']")


@pytest.mark.slow
def test_rl_zoo3_enjoy_starts_with_the_zoo_extra():
    """rl-zoo3's enjoy script imports requests (listed in the zoo extra)."""
    result = subprocess.run(
        [sys.executable, "-m", "rl_zoo3.enjoy", "--help"], capture_output=True, text=True
    )
    assert result.returncode == 0, result.stderr[-2000:]


# --- training and evaluation agree -----------------------------------------------------------
@pytest.mark.slow
@pytest.mark.parametrize("episodes", [None, 2])
def test_periodic_evaluation_and_evaluate_agree_to_the_digit(episodes, tiny_run, tmp_path):
    """The best agent on the periodic-evaluation seeds (the first six, or ``--eval-episodes``),
    run as ``usm-gym evaluate`` runs it (saved statistics, the shared rollout and metrics),
    gives what ``evaluations.json`` says."""
    from agents.training import PERIODIC_EVAL_SEEDS
    from baselines.evaluation import rollout, tracking_metrics

    run = tiny_run
    if episodes is not None:
        run = tmp_path / "run"
        assert train_tiny(run, 128, "--eval-episodes", str(episodes)) == 0
    records = json.loads((run / "evaluations.json").read_text())
    best = max(records, key=lambda record: record["mean_return"])
    agent = Agent(run, which="best")
    env = gym.make(agent.env_id, **agent.config["env_kwargs"])
    seeds = PERIODIC_EVAL_SEEDS[: episodes or 6]
    metrics = [tracking_metrics(rollout(agent, env, seed)) for seed in seeds]
    assert np.mean([m["rms_position_error_m"] for m in metrics]) == best["mean_rms_error_m"]
    assert np.mean([m["return"] for m in metrics]) == best["mean_return"]
    # one more episode would change the mean: the evaluation ran exactly these seeds
    extra = tracking_metrics(rollout(agent, env, PERIODIC_EVAL_SEEDS[len(seeds)]))
    assert np.mean([m["return"] for m in [*metrics, extra]]) != best["mean_return"]


def test_vec_normalize_discounts_rewards_with_the_algorithm_s_gamma(tmp_path):
    from agents.training import TrainConfig, _make_vec_env

    arguments = ["train", "--timesteps", "64", "--out", str(tmp_path / "run"), *TINY]
    assert main([*arguments, "gamma=0.9", "--eval-every", "0"]) == 0
    config = TrainConfig(**json.loads((tmp_path / "run" / "config.json").read_text()))
    venv = _make_vec_env(config, config.seed)  # as the run built it
    assert venv.gamma == 0.9
    venv.close()


def test_every_registered_env_has_its_own_hyperparameter_section():
    import yaml

    from agents.training import ALGORITHMS, TrainingError, load_hyperparameters
    from usm_gym.registration import ENVIRONMENTS

    for algo in ALGORITHMS:
        sections = yaml.safe_load((REPO / "agents" / "hyperparams" / f"{algo}.yml").read_text())
        for env_id in ENVIRONMENTS:
            assert load_hyperparameters(algo, env_id) == sections[env_id]  # as rl-zoo3 reads
    with pytest.raises(TrainingError, match="has no section 'usm_gym/Swim-v0'"):
        load_hyperparameters("ppo", "usm_gym/Swim-v0")


@pytest.mark.slow
def test_evaluate_runs_every_named_classical_controller(capsys):
    from baselines.policies import NAMED_POLICIES

    arguments = ["evaluate", "--policy", *NAMED_POLICIES, "--episodes", "1"]
    assert main([*arguments, "--env-kwargs", "episode_seconds=0.2"]) == 0
    table = capsys.readouterr().out
    for name in NAMED_POLICIES:
        assert f"| {name} | Track-v1 | 1 |" in table
