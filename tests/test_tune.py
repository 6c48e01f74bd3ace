"""usm-gym tune on a local Ray (2 CPUs, tiny budgets): a sweep end to end, crashed and
early-stopped trials in the summary, resuming, and bad input refused before Ray starts."""

import json
import subprocess
import sys
import time
from pathlib import Path

import pytest

pytest.importorskip("ray")

from agents.tune import Sweep, summarize_trial, trial_label  # noqa: E402
from usm_gym.cli import main  # noqa: E402

SPACE = """
hyperparameters:
  n_steps: {grid: [1, 64]}
  batch_size: 32
  n_epochs: 1
  policy_kwargs: "dict(net_arch=[8])"
env_kwargs:
  episode_seconds: 0.5
  residual_scale: {uniform: [0.1, 0.3]}
"""


def tune(tmp_path, space: str, *extra: str) -> int:
    (tmp_path / "space.yml").write_text(space)
    arguments = ["tune", "--space", str(tmp_path / "space.yml"), "--timesteps", "128"]
    arguments += ["--eval-every", "64", "--out", str(tmp_path / "out"), *extra]
    return main(arguments)


@pytest.fixture(scope="module")
def sweep(tmp_path_factory):
    """Two trials: n_steps 1 crashes in SB3 (n_steps x n_envs must exceed 1), n_steps 64
    finishes; run as the command runs (its own process, its output kept in ``output.txt``)."""
    import ray

    path = tmp_path_factory.mktemp("tune")
    (path / "space.yml").write_text(SPACE)
    arguments = ["tune", "--space", str(path / "space.yml"), "--timesteps", "128"]
    arguments += ["--eval-every", "64", "--out", str(path / "out")]
    command = [sys.executable, "-c", "import sys; from usm_gym.cli import main; "
               "sys.exit(main(sys.argv[1:]))", *arguments]
    done = subprocess.run(command, capture_output=True, text=True, timeout=600)
    (path / "output.txt").write_text(done.stdout + done.stderr)
    assert done.returncode == 0, done.stderr[-2000:]
    yield path
    ray.shutdown()


@pytest.mark.slow
def test_a_sweep_prints_no_ray_warnings_and_points_tensorboard_at_the_trials(sweep):
    output = (sweep / "output.txt").read_text()
    assert "WARNING" not in output, [line for line in output.splitlines() if "WARNING" in line]
    hint = f"tensorboard --logdir {sweep / 'out' / 'sweep'}"
    assert hint in output and output.count("tensorboard --logdir") == 1
    assert list((sweep / "out" / "sweep").glob("trial_*/run/tb/*/events.out.tfevents.*"))  # SB3


@pytest.mark.slow
def test_a_sweep_writes_its_summary_with_the_crashed_trial_and_a_best_file(sweep, tmp_path):
    out = sweep / "out"
    summary = (out / "summary.md").read_text()
    rows = [line for line in summary.splitlines() if line.startswith("| trial_")]
    assert len(rows) == 2
    crashed = [row for row in rows if "| error: " in row]
    finished = [row for row in rows if row.endswith("| finished |")]
    assert len(crashed) == 1 and "n_steps" in crashed[0] and len(finished) == 1
    assert (out / "summary.csv").read_text().count("\n") == 3
    assert (out / "scores.png").stat().st_size > 5_000
    trial_runs = sorted((out / "sweep").glob("trial_*/run/evaluations.json"))
    assert [len(json.loads(p.read_text())) for p in trial_runs] == [2]  # the finished one
    best = (out / "best.yml").read_text()
    assert "n_steps: 64" in best and "residual_scale" in best  # env kwargs in its comment
    arguments = ["train", "--hyperparams-file", str(out / "best.yml"), "--timesteps", "64"]
    arguments += ["--out", str(tmp_path / "again"), "--no-progress", "--eval-every", "0"]
    assert main([*arguments, "--env-kwargs", "episode_seconds=0.5"]) == 0
    config = json.loads((tmp_path / "again" / "config.json").read_text())
    assert config["hyperparameters"]["n_steps"] == 64 and config["n_envs"] == 1


@pytest.mark.slow
def test_a_resumed_sweep_does_not_repeat_finished_trials(sweep):
    """Tune's own record of each trial's reports (result.json) gains nothing for the finished
    trial; the crashed one runs (and crashes) again."""
    out = sweep / "out"
    records = {path: path.read_text() for path in (out / "sweep").glob("trial_*/result.json")}
    assert tune(sweep, SPACE, "--resume") == 0
    assert {path: path.read_text() for path in records} == records
    assert len(list((out / "sweep").glob("trial_*"))) == 2


def test_early_stopped_and_crashed_trials_are_marked():
    sweep = Sweep(algo="ppo", env_id="usm_gym/TrackResidual-v1", timesteps=256, space={})
    history = [{"timesteps": 64, "mean_return": -3.0, "mean_rms_error_m": 0.02,
                "time_total_s": 4.0}]
    config = {"seed": 1, "hyperparameters": {"learning_rate": 1e-4}}
    stopped = summarize_trial("trial_a", config, history, None, sweep)
    assert stopped.status == "early-stopped" and stopped.steps == 64
    assert stopped.best_rms == 0.02 and stopped.best_return == -3.0 and stopped.seed == 1
    full = history + [{**history[0], "timesteps": 256, "mean_return": -1.0}]
    assert summarize_trial("trial_b", config, full, None, sweep).status == "finished"
    crashed = summarize_trial("trial_c", config, [], ValueError("bad\nthe reason"), sweep)
    assert crashed.status == "error: ValueError: the reason" and crashed.best_rms is None


def test_a_trials_legend_label_holds_the_values_that_tell_it_apart():
    sweep = Sweep(algo="ppo", env_id="usm_gym/TrackResidual-v1", timesteps=256, space={})
    history = [{"timesteps": 64, "mean_return": -3.0, "mean_rms_error_m": 0.02,
                "time_total_s": 4.0}]
    rows = [summarize_trial(f"trial_{name}_with_a_long_ray_name_0001", {
        "seed": seed, "hyperparameters": {"learning_rate": rate, "n_steps": 64},
        "env_kwargs": {"residual_scale": 0.25}}, history, None, sweep)
        for name, seed, rate in (("a", 0, 1e-4), ("b", 1, 3.16e-4), ("c", 0, 3.16e-4))]
    labels = [trial_label(row, rows) for row in rows]
    assert labels == ["learning_rate=0.0001, seed=0 (early-stopped)",
                      "learning_rate=0.000316, seed=1 (early-stopped)",
                      "learning_rate=0.000316, seed=0 (early-stopped)"]
    assert trial_label(rows[0], rows[:1]) == f"{rows[0].trial} (early-stopped)"  # nothing varies


@pytest.mark.parametrize(
    ("space", "message"),
    [
        ("hyperparameters:\n  lerning_rate: 0.1\n", "unknown ppo hyperparameters ['lerning_rate"),
        ("env_kwargs:\n  gravity: 0.0\n", "bad env kwargs"),
        ("hyperparameters:\n  gamma: {normal: [0.99, 0.01]}\n", "a distribution is one of"),
        ("hyperparameters:\n  gamma: {uniform: [0.99]}\n", "uniform needs [low, high]"),
        ("searcher: hyperopt\n", "unknown search-space sections ['searcher']"),
    ],
)
def test_bad_search_spaces_are_refused_before_ray_starts(space, message, tmp_path, capsys,
                                                         monkeypatch):
    import ray

    monkeypatch.setattr(ray, "init", lambda *a, **k: pytest.fail("Ray started"))
    assert tune(tmp_path, space) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1
    assert not (tmp_path / "out").exists()


def test_an_unreachable_cluster_fails_in_seconds(tmp_path, capsys):
    start = time.monotonic()
    assert tune(tmp_path, "env_kwargs:\n  episode_seconds: 0.5\n", "--address",
                "ray://127.0.0.1:9") == 2
    assert time.monotonic() - start < 10
    assert "cannot reach the Ray cluster at ray://127.0.0.1:9" in capsys.readouterr().err
    assert Path(tmp_path / "space.yml").exists()


@pytest.mark.slow
def test_an_interrupted_sweep_resumes_without_repeating_finished_trials(tmp_path):
    """Two trials one after the other (each holds both CPUs); Ctrl-C once the first has
    finished; the resumed sweep runs the second and leaves the first as it was."""
    import os
    import signal
    import subprocess
    import sys

    space = "hyperparameters:\n  n_steps: 64\n  batch_size: 32\n  n_epochs: 1\n"
    space += "  learning_rate: {grid: [0.0001, 0.0003]}\nenv_kwargs:\n  episode_seconds: 0.5\n"
    (tmp_path / "space.yml").write_text(space)
    arguments = ["tune", "--space", str(tmp_path / "space.yml"), "--timesteps", "256"]
    arguments += ["--eval-every", "64", "--out", str(tmp_path / "out"), "--cpus-per-trial", "2"]
    process = subprocess.Popen([sys.executable, "-m", "usm_gym.cli", *arguments],
                               stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                               start_new_session=True)

    def done_trials():
        return [path for path in (tmp_path / "out").glob("sweep/trial_*/result.json")
                if '"timesteps": 256' in path.read_text()]

    deadline = time.monotonic() + 180
    while not done_trials() and time.monotonic() < deadline and process.poll() is None:
        time.sleep(0.2)
    os.killpg(process.pid, signal.SIGINT)
    try:
        process.communicate(timeout=60)
    finally:
        if process.poll() is None:
            os.killpg(process.pid, signal.SIGKILL)
    finished = done_trials()
    assert len(finished) == 1, "the first trial finished, the second did not"
    before = finished[0].read_text()
    assert main([*arguments, "--resume"]) == 0
    assert finished[0].read_text() == before
    assert len(done_trials()) == 2
    summary = (tmp_path / "out" / "summary.md").read_text()
    assert summary.count("| finished |") == 2
