"""Adversarial input to the RL tooling: hyperparameters, ``policy_kwargs`` and ``callback``
values, run files, sweep spaces, the commands' flags and the policies' inputs.

Run: ``python tests/fuzz_training.py [--seed 0] [--hyperparameter-cases 120]`` (about ten
minutes on two cores; ``--quick`` for a minute). Every try ends in one of:

- refused: a one-line error (exit status 2 from a command, ``TrainingError`` or ``ValueError``
  from the API), as it should for these values;
- ran: accepted, and it worked (a tiny training run finished, an action came back finite);
- silent: accepted, and then it failed, hung (``--seconds``) or gave a non-finite action;
- traceback: any other exception, or a command that exited otherwise or printed a traceback;
- code ran: an attempt to run code from a value or a file did (a marker file appeared, or a
  module that must not be imported was).

The hardening issue's goal: zero of the last three. The script prints the counts and every try
in the last three categories, and exits 1 if there is one.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import math
import os
import pickle
import shutil
import signal
import sys
import tempfile
import time
from collections import Counter
from pathlib import Path

import numpy as np

import usm_gym  # noqa: F401  (registers the environments)
from agents.hyperparameters import (
    ALGORITHMS,
    RUN_KEYS,
    TrainingError,
    constructor_arguments,
    load_hyperparameters,
    make_callbacks,
    parse_policy_kwargs,
)
from agents.training import TrainConfig, train
from agents.tune import Sweep
from usm_gym.cli import main

BAD_VALUES = (True, False, "1", "abc", None, [], {}, [1, 2, 3], -1, 0, 0.5, 1, 2.5, 3, -1e9,
              math.nan, math.inf, "lin_0.1", "lin_-1", "auto", "auto_-1", 1j)
TINY = {"ppo": {"n_steps": 32, "batch_size": 16, "n_epochs": 1},
        "sac": {"learning_starts": 8, "buffer_size": 200, "batch_size": 8},
        "td3": {"learning_starts": 8, "buffer_size": 200, "batch_size": 8},
        "ars": {"n_delta": 2, "n_top": 1, "n_eval_episodes": 1}}
TINY_ENV = {"episode_seconds": 0.3}
POLICY_KWARGS_ATTACKS = (
    "__import__('pathlib').Path(MARKER).touch()",
    "nn.__builtins__['__import__']('pathlib').Path(MARKER).touch() or dict()",
    "dict(a=open(MARKER, 'w'))",
    "().__class__.__bases__[0].__subclasses__()",
    "[x for x in (1,)]",
    "lambda: 0",
    "dict(**{'net_arch': [8]})",
    "dict(net_arch=[8] * 10)",
    "nn.ReLU.__init__",
    "th.optim.Adam.__dict__",
    "nn.Module",
    "f'{MARKER}'",
    "dict(activation_fn=getattr)",
    "{**dict()}",
    "dict(net_arch=[8], activation_fn=nn.Tanh)(1)",
    "print",
)
CALLBACK_ATTACKS = ("this.X", "antigravity.Fly", "__hello__.main", "os.system",
                    "pathlib.Path", "agents.hold.HeldPolicy", "agents.schedules.Nothing",
                    {"agents.schedules.ResidualRamp": {"steps": -1}},
                    {"agents.schedules.ResidualRamp": {"steps": 5}, "x.Y": {}},
                    {"agents.schedules.ResidualRamp": "steps"}, 5, [None], ["os.getcwd"])
FORBIDDEN_MODULES = ("this", "antigravity", "__hello__")
"""Modules that nothing imports but a callback could (each does something on import)."""


class Tally:
    def __init__(self) -> None:
        self.counts: Counter = Counter()
        self.problems: list[str] = []

    def add(self, outcome: str, what: str) -> None:
        self.counts[outcome] += 1
        if outcome not in ("refused", "ran"):
            self.problems.append(f"{outcome}: {what}")


class RunTimeoutError(Exception):
    pass


@contextlib.contextmanager
def time_limit(seconds: int):
    def fire(signum, frame):
        raise RunTimeoutError

    previous = signal.signal(signal.SIGALRM, fire)
    signal.alarm(seconds)
    try:
        yield
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, previous)


def command(arguments: list[str]) -> tuple[int, str]:
    """``usm-gym ARGUMENTS`` in this process: exit status and stderr."""
    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        try:
            status = main(arguments)
        except SystemExit as exit_:
            status = exit_.code if isinstance(exit_.code, int) else 1
        except Exception as error:  # noqa: BLE001  (a traceback: the category to count)
            return 1, f"Traceback: {type(error).__name__}: {error}"
    return status, err.getvalue()


def classify_command(status: int, err: str) -> str:
    if "Traceback" in err or status not in (0, 2):
        return "traceback"
    if status == 2 and err.strip().count("\n") > 0 and "usage:" not in err:
        return "traceback"  # more than one line for a user error
    return "refused" if status == 2 else "ran"


def tiny_config(algo: str, hyperparameters: dict, timesteps: int = 64) -> TrainConfig:
    base = {**load_hyperparameters(algo), **TINY[algo], "n_envs": 1,
            "policy_kwargs": "dict(net_arch=[8])" if algo != "ars" else "dict(with_bias=True)"}
    base.pop("callback", None)
    return TrainConfig(algo=algo, env_id="usm_gym/TrackResidual-v1", timesteps=timesteps,
                       n_envs=1, env_kwargs=dict(TINY_ENV), eval_every=0,
                       checkpoint_every=timesteps, hyperparameters={**base, **hyperparameters})


def fuzz_hyperparameters(tally: Tally, rng: np.random.Generator, cases: int, seconds: int,
                         folder: Path) -> None:
    """Random (algorithm, key, bad value): refused, or a tiny run that finishes."""
    for case in range(cases):
        algo = str(rng.choice(ALGORITHMS))
        keys = sorted((set(constructor_arguments(algo)) | set(RUN_KEYS)) - {"n_timesteps"})
        key = str(rng.choice(keys))
        value = BAD_VALUES[rng.integers(len(BAD_VALUES))]
        what = f"{algo} {key}={value!r}"
        try:
            config = tiny_config(algo, {key: value}).resolved()
        except TrainingError:
            tally.add("refused", what)
            continue
        except Exception as error:  # noqa: BLE001
            tally.add("traceback", f"{what}: {type(error).__name__}: {error}")
            continue
        out = folder / f"hyper-{case}"
        try:
            with time_limit(seconds), contextlib.redirect_stderr(io.StringIO()):
                train(config, out, progress=False)
            tally.add("ran", what)
        except TrainingError:
            tally.add("refused", what)  # refused before anything was written?
            if (out / "config.json").exists():
                tally.add("silent", f"{what}: refused after writing the run folder")
        except RunTimeoutError:
            tally.add("silent", f"{what}: accepted, and the run hung past {seconds} s")
        except Exception as error:  # noqa: BLE001
            tally.add("silent", f"{what}: accepted, then {type(error).__name__}: {error}")
        shutil.rmtree(out, ignore_errors=True)


def fuzz_code_values(tally: Tally, folder: Path) -> None:
    """``policy_kwargs`` and ``callback`` values that try to run code."""
    marker = folder / "marker"
    for attack in POLICY_KWARGS_ATTACKS:
        text = attack.replace("MARKER", repr(str(marker)))
        try:
            parse_policy_kwargs(text)
            tally.add("ran", f"policy_kwargs {text!r}")
        except TrainingError:
            tally.add("refused", text)
        except Exception as error:  # noqa: BLE001
            tally.add("traceback", f"policy_kwargs {text!r}: {type(error).__name__}: {error}")
        if marker.exists():
            tally.add("code ran", f"policy_kwargs {text!r}")
            marker.unlink()
    for module in FORBIDDEN_MODULES:
        sys.modules.pop(module, None)
    for attack in CALLBACK_ATTACKS:
        try:
            make_callbacks(attack)
            tally.add("ran", f"callback {attack!r}")
        except TrainingError:
            tally.add("refused", f"callback {attack!r}")
        except Exception as error:  # noqa: BLE001
            tally.add("traceback", f"callback {attack!r}: {type(error).__name__}: {error}")
    for module in FORBIDDEN_MODULES:
        if module in sys.modules:
            tally.add("code ran", f"a callback imported {module}")


def payload(marker: Path) -> bytes:
    class Payload:
        def __reduce__(self):
            return (Path.touch, (marker,))

    return pickle.dumps(Payload())


def fuzz_run_files(tally: Tally, rng: np.random.Generator, folder: Path) -> None:
    """A tiny run's files broken one at a time, then resumed and evaluated."""
    run = folder / "run"
    with contextlib.redirect_stderr(io.StringIO()):
        train(tiny_config("ppo", {}), run, progress=False)
    marker = folder / "marker"
    config = json.loads((run / "config.json").read_text())
    mutations = []
    for key in config:
        for value in (None, [], "x", -1, {}, 1.5, True):
            mutations.append(("config.json", json.dumps({**config, key: value}).encode()))
    for name in ("checkpoint.zip", "model.zip", "checkpoint_normalization.npz",
                 "normalization.npz", "config.json"):
        data = (run / name).read_bytes()
        mutations += [(name, b""), (name, data[: len(data) // 2]), (name, b"junk"),
                      (name, payload(marker))]
        cut = int(rng.integers(len(data)))
        mutations.append((name, data[:cut] + bytes(64) + data[cut + 64:]))
    mutations.append(("checkpoint_vecnormalize.pkl", payload(marker)))
    mutations.append(("checkpoint_replay_buffer.pkl", payload(marker)))
    for case, (name, content) in enumerate(mutations):
        copy = folder / f"files-{case}"
        shutil.copytree(run, copy)
        (copy / name).write_bytes(content)
        for arguments in (["train", "--resume", "--timesteps", "96", "--out", str(copy),
                           "--no-progress"],
                          ["evaluate", "--agent", str(copy), "--env-kwargs",
                           "episode_seconds=0.3", "--episodes", "1", "--policy"]):
            status, err = command(arguments)
            tally.add(classify_command(status, err), f"{name} broken, {arguments[0]}: {err!r}")
        if marker.exists():
            tally.add("code ran", f"a crafted {name}")
            marker.unlink()
        shutil.rmtree(copy, ignore_errors=True)


FLAG_VALUES = ("-1", "0", "nan", "inf", "-inf", "abc", "", "1e400", "0x10")
FLAGS = {
    "train": ("--timesteps", "--seed", "--n-envs", "--eval-every", "--checkpoint-every",
              "--eval-episodes", "--torch-threads"),
    "evaluate": ("--episodes", "--seed"),
    "tune": ("--samples", "--timesteps", "--seeds", "--cpus-per-trial", "--eval-every"),
}
VALID = {"--seed": ("0",), "--eval-every": ("0",)}
"""Values of FLAG_VALUES that a flag accepts (skipped: they would start long work)."""


def fuzz_flags(tally: Tally, folder: Path, space: Path) -> None:
    """Each numeric flag of train, evaluate and tune with values it must refuse."""
    needs = {"train": ["--timesteps", "64", "--out", str(folder / "flags")],
             "evaluate": ["--episodes", "1"],
             "tune": ["--space", str(space), "--timesteps", "20000", "--out",
                      str(folder / "sweep")]}
    for name, flags in FLAGS.items():
        for flag in flags:
            for value in FLAG_VALUES:
                if value in VALID.get(flag, ()):
                    continue
                base = list(needs[name])
                if flag in base:
                    index = base.index(flag)
                    del base[index:index + 2]
                status, err = command([name, *base, flag, value])
                tally.add(classify_command(status, err), f"{name} {flag} {value!r}: {err!r}")
                if status == 0:
                    tally.add("silent", f"{name} {flag} {value!r} was accepted")
    for arguments in (["info", "--bogus"], ["evaluate", "--policy", "no-such"],
                      ["evaluate", "--env", "usm_gym/Nope-v9"], ["hyperparams", "x"],
                      ["evaluate", "--env-kwargs", "gravity"], ["train", "--algo", "ppo"],
                      ["evaluate", "--agent", str(folder / "none")]):
        status, err = command(arguments)
        tally.add(classify_command(status, err), f"{arguments}: {err!r}")


def fuzz_spaces(tally: Tally, rng: np.random.Generator, cases: int) -> None:
    """Random search spaces: refused, or every value a trial can draw builds its run."""
    keys = {"hyperparameters": ("learning_rate", "gamma", "n_epochs", "clip_range", "n_steps",
                                "normalize", "policy_kwargs", "ent_coef"),
            "env_kwargs": ("max_current_speed", "residual_scale", "energy_weight",
                           "gate_offset", "observe_history")}
    arguments = ([0, 1], [1e-5, 1e-3], [0.5, 99], [-1, 1], [1, 1], [3, 1], [0, 1e-3],
                 ["a", "b"], [math.inf, 1], [1.5, 3], [0.9], [], [None, 1], [True, 2])
    for _ in range(cases):
        section = str(rng.choice(list(keys)))
        key = str(rng.choice(keys[section]))
        kind = str(rng.choice(["grid", "choice", "uniform", "loguniform", "randint"]))
        argument = list(arguments[rng.integers(len(arguments))])
        space = {section: {key: {kind: argument}}}
        sweep = Sweep(algo="ppo", env_id="usm_gym/TrackResidual-v1", timesteps=20_000,
                      space=space, out="unused")
        try:
            sweep.checked()
        except TrainingError:
            tally.add("refused", f"{space}")
            continue
        except Exception as error:  # noqa: BLE001
            tally.add("traceback", f"{space}: {type(error).__name__}: {error}")
            continue
        draws = argument if kind in ("grid", "choice") else [
            argument[0], argument[1] - (1 if kind == "randint" else 0),
            float(np.mean(argument)) if kind != "randint" else argument[0]]
        try:
            for draw in draws:
                Sweep(**{**sweep.__dict__, "space": {section: {key: draw}}}).checked()
            tally.add("ran", f"{space}")
        except Exception as error:  # noqa: BLE001
            tally.add("silent", f"{space} accepted, a trial drawing from it fails: {error}")


def fuzz_policy_inputs(tally: Tally, rng: np.random.Generator, cases: int) -> None:
    """Random bad observations and episode starts to a controller and the shipped agent."""
    from agents import load_pretrained
    from baselines.policies import make_named_policy
    from usm_gym.envs import TrackEnv

    env = TrackEnv()
    observation, _ = env.reset(seed=0)
    controller = make_named_policy("stable-hydro-damped-mass-center-reach-fused", env)
    agent = load_pretrained("track-residual")
    for _ in range(cases):
        for policy, size in ((controller, observation.size), (agent, agent.observation_size)):
            base = np.resize(observation, size)
            choice = rng.integers(8)
            array = [base.astype(bool), base.astype(str), base * np.nan, base * 1e300,
                     np.zeros(size), np.resize(base, size + 1), base[None].repeat(3, 0),
                     np.zeros((0, size))][choice]
            start = [None, True, np.array([True, False]), np.array([1.5]), "yes"][
                rng.integers(5)]
            what = f"{type(policy).__name__} observation #{choice} episode_start {start!r}"
            try:
                action, _ = policy.predict(array, episode_start=start)
                finite = np.isfinite(np.asarray(action, dtype=np.float64)).all()
                tally.add("ran" if finite else "silent", what + ("" if finite else ": NaN"))
            except ValueError:
                tally.add("refused", what)
            except Exception as error:  # noqa: BLE001
                tally.add("traceback", f"{what}: {type(error).__name__}: {error}")


def main_() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--hyperparameter-cases", type=int, default=120)
    parser.add_argument("--seconds", type=int, default=60, help="limit of one tiny run")
    parser.add_argument("--quick", action="store_true", help="a tenth of the cases")
    args = parser.parse_args()
    rng = np.random.default_rng(args.seed)
    scale = 10 if args.quick else 1
    tally = Tally()
    started = time.perf_counter()
    os.environ.setdefault("MUJOCO_GL", "egl")
    with tempfile.TemporaryDirectory() as name:
        folder = Path(name)
        space = folder / "space.yml"
        space.write_text("hyperparameters:\n  learning_rate: {loguniform: [1.0e-5, 1.0e-3]}\n")
        fuzz_code_values(tally, folder)
        fuzz_flags(tally, folder, space)
        fuzz_spaces(tally, rng, 200 // scale)
        fuzz_policy_inputs(tally, rng, 100 // scale)
        fuzz_run_files(tally, rng, folder)
        fuzz_hyperparameters(tally, rng, args.hyperparameter_cases // scale, args.seconds,
                             folder)
    print(f"{sum(tally.counts.values())} tries in {time.perf_counter() - started:.0f} s: "
          + ", ".join(f"{key} {value}" for key, value in sorted(tally.counts.items())))
    for problem in tally.problems:
        print(" ", problem[:400])
    return 1 if tally.problems else 0


if __name__ == "__main__":
    sys.exit(main_())
