"""Training residual (or from-scratch) agents with Stable-Baselines3: ``usm-gym train``.

A run lives in one folder:

| file | what |
| --- | --- |
| ``config.json`` | the exact configuration (algorithm, env id and kwargs, seeds, hyperparameters) |
| ``checkpoint.zip``, ``checkpoint_vecnormalize.pkl`` | the latest checkpoint, written atomically |
| ``checkpoint_replay_buffer.pkl`` | SAC's and TD3's replay buffer (a resume learns from it) |
| ``model.zip``, ``normalization.npz`` | the final agent and its observation statistics |
| ``evaluations.json`` | periodic evaluation on the first ``eval_episodes`` validation seeds |
| ``best_model.zip``, ``best_normalization.npz`` | the agent with the best periodic evaluation |
| ``tb/`` | TensorBoard logs |

Seeds: training worker k's first episode is seeded with ``seed + k`` (SB3's ``make_vec_env``),
and it then draws every episode from its own RNG; periodic evaluation uses
:data:`PERIODIC_EVAL_SEEDS`; held-out evaluation (``usm-gym evaluate``) starts at
:data:`HELD_OUT_SEED` and refuses the other two ranges.
"""

from __future__ import annotations

import ast
import contextlib
import dataclasses
import inspect
import io
import json
import multiprocessing
import os
import pickle
import signal
import sys
import zipfile
from collections.abc import Callable
from importlib import resources
from pathlib import Path

import numpy as np

from agents.residual import (
    RESIDUAL_ENV_ID,
    legacy_kwargs,
    recorded_env_kwargs,
    saved_env_kwargs,
)

ALGORITHMS = ("ppo", "sac", "td3", "ars")
"""SB3's PPO, SAC and TD3, and sb3-contrib's ARS (random search over the policy's weights)."""
MAX_EVAL_EPISODES = 100
PERIODIC_EVAL_SEEDS = tuple(range(10_000, 10_000 + MAX_EVAL_EPISODES))
"""The validation seeds: a periodic evaluation runs the first ``eval_episodes`` of them."""
HELD_OUT_SEED = 20_000
"""First seed of held-out evaluation episodes."""
REPLAY_BUFFER_FILE = "checkpoint_replay_buffer.pkl"
"""An off-policy run's replay buffer beside its checkpoint."""

RUN_KEYS = (
    "n_envs", "n_timesteps", "policy", "normalize", "noise_type", "noise_std", "callback"
)
"""Hyperparameter keys that are not the algorithm's constructor arguments (rl-zoo3's): how many
envs, the budget (``usm-gym train`` takes it from ``--timesteps``), the policy class, VecNormalize
options, action noise and callbacks (rl-zoo3's ``callback``: a ``module.Class`` path, a
``{path: kwargs}`` dict or a list of them; usm-gym's schedules are in :mod:`agents.schedules`).
Every other key must be an argument of the SB3 algorithm."""

NOT_CONSTRUCTOR_ARGUMENTS = ("self", "env", "seed", "device", "verbose", "tensorboard_log")
"""Constructor arguments that ``usm-gym train`` sets itself."""

NOISE_TYPES = ("normal",)


class TrainingError(ValueError):
    """A user error in a training request (bad name, mismatching resume, corrupt checkpoint)."""


@dataclasses.dataclass(frozen=True)
class TrainConfig:
    """Everything that determines a training run (saved as ``config.json``).

    Attributes:
        algo: one of :data:`ALGORITHMS`.
        env_id: a registered usm-gym environment id.
        timesteps: total environment steps.
        seed: seed of worker 0 (worker k: seed + k) and of the networks.
        n_envs: parallel environments (subprocesses when > 1); the hyperparameter file's when 0.
        env_kwargs: keyword arguments of ``gym.make``.
        hyperparameters: the algorithm's section of ``agents/hyperparams/<algo>.yml``.
        eval_every: environment steps between periodic evaluations (0: none).
        checkpoint_every: environment steps between checkpoints.
        eval_episodes: episodes of each periodic evaluation (1 to :data:`MAX_EVAL_EPISODES`,
            the first of :data:`PERIODIC_EVAL_SEEDS`), whose best mean return picks
            ``best_model.zip``: six are quick, more pick a checkpoint less by luck.
    """

    algo: str
    env_id: str
    timesteps: int
    seed: int = 0
    n_envs: int = 0
    env_kwargs: dict = dataclasses.field(default_factory=dict)
    hyperparameters: dict = dataclasses.field(default_factory=dict)
    eval_every: int = 50_000
    checkpoint_every: int = 50_000
    eval_episodes: int = 6

    def resolved(self) -> TrainConfig:
        """Check every field and fill in the hyperparameters and the number of environments;
        the budget is ``timesteps`` alone (the file's ``n_timesteps`` is dropped), and a PPO
        ``eval_every`` shorter than one rollout is rounded up to one (:func:`rollout_steps`).

        Raises:
            TrainingError: naming the field and what it must be.
        """
        from usm_gym.registration import ENVIRONMENTS

        if self.algo not in ALGORITHMS:
            raise TrainingError(f"unknown algorithm {self.algo!r}; valid: {list(ALGORITHMS)}")
        if self.env_id not in ENVIRONMENTS:
            raise TrainingError(f"unknown env {self.env_id!r}; valid: {sorted(ENVIRONMENTS)}")
        for name, minimum in (
            ("timesteps", 1),
            ("seed", 0),
            ("n_envs", 0),
            ("eval_every", 0),
            ("checkpoint_every", 1),
            ("eval_episodes", 1),
        ):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < minimum:
                raise TrainingError(f"{name} must be an integer >= {minimum}, got {value!r}")
        if self.eval_episodes > MAX_EVAL_EPISODES:
            raise TrainingError(
                f"eval_episodes must be at most {MAX_EVAL_EPISODES}, got {self.eval_episodes}"
            )
        for name in ("env_kwargs", "hyperparameters"):
            if not isinstance(getattr(self, name), dict):
                raise TrainingError(f"{name} must be a dict, got {getattr(self, name)!r}")
        hyperparameters = dict(
            self.hyperparameters or load_hyperparameters(self.algo, self.env_id)
        )
        hyperparameters.pop("n_timesteps", None)
        check_hyperparameters(self.algo, hyperparameters)
        check_callbacks(self.algo, self.env_id, hyperparameters.get("callback"))
        n_envs = self.n_envs or int(hyperparameters.get("n_envs", 1))
        resolved = dataclasses.replace(
            self, hyperparameters=hyperparameters, n_envs=n_envs,
            env_kwargs=recorded_env_kwargs(self.env_id, self.env_kwargs),
        )
        rollout = rollout_steps(resolved)
        if 0 < resolved.eval_every < rollout:
            resolved = dataclasses.replace(resolved, eval_every=rollout)
        return resolved

    def to_json(self) -> dict:
        return dataclasses.asdict(self)

    @property
    def eval_seeds(self) -> tuple[int, ...]:
        """The seeds of each periodic evaluation: the first ``eval_episodes`` of
        :data:`PERIODIC_EVAL_SEEDS`."""
        return PERIODIC_EVAL_SEEDS[: self.eval_episodes]


def rollout_steps(config: TrainConfig) -> int:
    """Environment steps between two policy updates for PPO (n_steps x n_envs), 1 otherwise:
    periodic evaluations closer than that would all see the same policy."""
    if config.algo != "ppo":
        return 1
    from stable_baselines3 import PPO

    default = inspect.signature(PPO).parameters["n_steps"].default
    return int(config.hyperparameters.get("n_steps", default)) * config.n_envs


def check_hyperparameters(algo: str, hyperparameters: dict) -> None:
    """Refuse keys that are neither the algorithm's constructor arguments nor
    :data:`RUN_KEYS` (listing the valid ones), and non-numbers where the argument is numeric.

    Raises:
        TrainingError: naming the key.
    """
    parameters = inspect.signature(algorithm_class(algo)).parameters
    arguments = {k: p for k, p in parameters.items() if k not in NOT_CONSTRUCTOR_ARGUMENTS}
    valid = sorted(set(arguments) | set(RUN_KEYS))
    unknown = sorted(set(hyperparameters) - set(valid))
    if unknown:
        raise TrainingError(
            f"unknown {algo} hyperparameters {unknown} (usm-gym train handles no rl-zoo3 "
            f"wrappers or schedules); valid: {valid}"
        )
    for key, value in hyperparameters.items():
        default = {"n_envs": 1, "noise_std": 0.1}.get(key)
        default = arguments[key].default if key in arguments else default
        if isinstance(default, bool) or not isinstance(default, int | float):
            continue  # not a numeric argument (None, a class, a dict, a string)
        if isinstance(value, tuple | list) and key == "train_freq":  # SB3's (n, "step")
            continue
        number = isinstance(value, int | float) and not isinstance(value, bool)
        if isinstance(default, int) and not (number and float(value).is_integer()):
            raise TrainingError(f"hyperparameter {key} must be an integer, got {value!r}")
        if not (number and np.isfinite(value)):
            raise TrainingError(f"hyperparameter {key} must be a finite number, got {value!r}")
    if hyperparameters.get("n_envs", 1) < 1:
        raise TrainingError(f"hyperparameter n_envs must be >= 1, got {hyperparameters['n_envs']}")
    noise = hyperparameters.get("noise_type")
    if noise is not None and noise not in NOISE_TYPES:
        raise TrainingError(f"unknown noise_type {noise!r}; valid: {list(NOISE_TYPES)}")


def load_hyperparameters(
    algo: str, env_id: str = "usm_gym/TrackResidual-v0", path: Path | None = None
) -> dict:
    """The ``env_id`` section of ``agents/hyperparams/<algo>.yml`` (or of the file ``path``, in
    the same format), the file rl-zoo3 reads too (one section per env id).

    Raises:
        TrainingError: for an unknown algorithm, an unreadable file or an env id without a
            section.
    """
    import yaml

    if algo not in ALGORITHMS:
        raise TrainingError(f"unknown algorithm {algo!r}; valid: {list(ALGORITHMS)}")
    try:
        if path is None:
            text = resources.files("agents").joinpath("hyperparams", f"{algo}.yml").read_text()
        else:
            text = Path(path).read_text()
        sections = yaml.safe_load(text)
    except (OSError, yaml.YAMLError) as error:
        raise TrainingError(f"cannot read the hyperparameter file {path}: {error}") from None
    if not isinstance(sections, dict):
        raise TrainingError(f"{path} is not a hyperparameter file (sections by env id)")
    if env_id not in sections:
        raise TrainingError(f"{algo}.yml has no section {env_id!r}; it has {sorted(sections)}")
    return dict(sections[env_id])


def parse_env_kwargs(pairs: list[str]) -> dict:
    """``["current=None", "trajectory=random"]`` -> ``{"current": None, "trajectory": "random"}``:
    values are Python literals where they parse as one, strings otherwise (also used for
    ``--hyperparams``)."""
    kwargs = {}
    for pair in pairs:
        key, separator, value = pair.partition("=")
        if not separator or not key:
            raise TrainingError(f"env kwargs are key=value pairs, got {pair!r}")
        try:
            kwargs[key] = ast.literal_eval(value)
        except (ValueError, SyntaxError):
            kwargs[key] = value
    return kwargs


def train(
    config: TrainConfig,
    out: Path,
    resume: bool = False,
    progress: bool = True,
    on_evaluation: Callable[[dict], None] | None = None,
) -> Path:
    """Train (or continue training) and write the run folder; returns the final model's path.

    ``on_evaluation`` receives each periodic evaluation's record (``timesteps``,
    ``mean_return``, ``mean_rms_error``), as ``usm-gym tune`` reports them to Ray Tune.
    Everything is checked before the run folder is created or changed: the configuration
    (:meth:`TrainConfig.resolved`), the env kwargs (one env is built), the hyperparameters
    (the model is built), the saved run and checkpoint on ``resume``. An interrupt (Ctrl-C)
    writes a checkpoint, closes the workers (which ignore SIGINT themselves, so that a Ctrl-C
    to the process group reaches only this process) and then propagates.

    Raises:
        TrainingError: for bad names or values, an ``out`` that is a file, an existing run
            without ``resume``, a ``resume`` whose configuration differs from the saved one (the
            differences are listed) or whose budget is below the steps already done, or a
            corrupt checkpoint (which is left as it is).
    """
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise TrainingError(f"--out {out} is a file, not a run folder")
    original_eval_every = config.eval_every
    config = config.resolved()
    if config.eval_every != original_eval_every:
        print(
            f"note: eval_every {original_eval_every} is shorter than one PPO rollout "
            f"(n_steps x n_envs = {config.eval_every} steps); evaluating every "
            f"{config.eval_every} steps",
            file=sys.stderr,
        )
    saved = out / "config.json"
    if resume:
        _refuse_differences(read_saved_config(out), config)
    elif saved.exists():
        raise TrainingError(f"{out} already holds a run; pass --resume or another --out")
    check_env_kwargs(config.env_id, config.env_kwargs)
    venv = _make_vec_env(config, out if resume else None)
    try:
        model = _load_checkpoint(config, out, venv) if resume else _new_model(config, out, venv)
        if model.num_timesteps > config.timesteps:
            raise TrainingError(
                f"the run in {out} has done {model.num_timesteps} steps, more than "
                f"--timesteps {config.timesteps}; give a larger total"
            )
    except BaseException:
        venv.close()
        raise
    out.mkdir(parents=True, exist_ok=True)
    _atomic_write_text(saved, json.dumps(config.to_json(), indent=2) + "\n")
    callbacks = _callbacks(config, out, venv, progress, on_evaluation)
    try:
        model.learn(
            total_timesteps=max(config.timesteps - model.num_timesteps, 0),
            reset_num_timesteps=not resume,
            tb_log_name=config.algo,
            callback=callbacks,
        )
    except KeyboardInterrupt:
        save_checkpoint(model, venv, out)
        close_interrupted(venv)
        raise
    except BaseException:  # a crash in an env or a callback: the workers go too
        close_interrupted(venv)
        raise
    venv.close()
    save_checkpoint(model, venv, out)
    _atomic_save_model(model, out / "model.zip")
    save_normalization(venv, out / "normalization.npz")
    return out / "model.zip"


def close_interrupted(venv, timeout: float = 5.0) -> None:
    """Close the envs after an interrupt or a crash mid-step. SB3's ``SubprocVecEnv.close``
    first waits for the step results still pending, but an interrupt inside ``step_wait`` may
    have taken some of them already, and then it waits forever (seen here: SIGINT to the main
    process alone hung). So the workers are told to close without that wait, and terminated if
    they have not within ``timeout`` seconds."""
    from stable_baselines3.common.vec_env import SubprocVecEnv

    inner = venv.unwrapped
    if not isinstance(inner, SubprocVecEnv) or inner.closed:
        venv.close()
        return
    for remote in inner.remotes:
        with contextlib.suppress(OSError):  # a worker that is gone already
            remote.send(("close", None))
    for process in inner.processes:
        process.join(timeout)
        if process.is_alive():
            process.terminate()
    inner.waiting, inner.closed = False, True


def save_checkpoint(model, venv, out: Path) -> None:
    """Write ``checkpoint.zip`` (and the normalisation statistics, and an off-policy
    algorithm's replay buffer) atomically."""
    _atomic_save_model(model, out / "checkpoint.zip")
    if getattr(model, "replay_buffer", None) is not None:
        path = out / REPLAY_BUFFER_FILE
        temporary = path.with_name(path.name + ".tmp")
        model.save_replay_buffer(temporary)
        os.replace(temporary, path)
    if hasattr(venv, "obs_rms"):
        # VecNormalize drops its workers when pickled (VecNormalize.load reads this back)
        _atomic_write_bytes(out / "checkpoint_vecnormalize.pkl", pickle.dumps(venv))


def save_normalization(venv, path: Path) -> None:
    """The observation statistics the agent needs at deployment, as plain arrays."""
    if not hasattr(venv, "obs_rms"):
        return
    arrays = {
        "mean": venv.obs_rms.mean,
        "var": venv.obs_rms.var,
        "clip_obs": np.array(venv.clip_obs),
        "epsilon": np.array(venv.epsilon),
    }
    buffer = io.BytesIO()
    np.savez(buffer, **arrays)
    _atomic_write_bytes(path, buffer.getvalue())


def check_env_kwargs(env_id: str, env_kwargs: dict) -> None:
    """Build the env once (and close it), so that a bad kwarg fails here, in this process,
    with the env's own message, before any worker starts.

    Raises:
        TrainingError: for an unknown kwarg or a bad value.
    """
    import gymnasium as gym

    try:
        gym.make(f"usm_gym:{env_id}", **env_kwargs).close()
    except (TypeError, ValueError) as error:
        raise TrainingError(f"bad env kwargs for {env_id}: {error}") from None


def ignore_interrupts_in_workers(env):
    """SB3's ``wrapper_class`` hook, run where each env is built: in a worker process it makes
    the worker ignore SIGINT, so that a Ctrl-C to the process group interrupts only the main
    process, which writes its checkpoint and closes the workers. Returns ``env`` unchanged."""
    if multiprocessing.parent_process() is not None:
        signal.signal(signal.SIGINT, signal.SIG_IGN)
    return env


# --- pieces --------------------------------------------------------------------------------
def algorithm_class(algo: str):
    from sb3_contrib import ARS
    from stable_baselines3 import PPO, SAC, TD3

    return {"ppo": PPO, "sac": SAC, "td3": TD3, "ars": ARS}[algo]


def _model_kwargs(config: TrainConfig, venv) -> dict:
    """SB3 constructor kwargs from the hyperparameter section (rl-zoo3's conventions)."""
    import torch

    parameters = inspect.signature(algorithm_class(config.algo)).parameters
    kwargs = {}
    for key, value in config.hyperparameters.items():
        if key in RUN_KEYS:
            continue
        default = parameters[key].default
        integer = isinstance(default, int) and not isinstance(default, bool)
        kwargs[key] = int(value) if integer and isinstance(value, float) else value  # 2e5
    if isinstance(kwargs.get("policy_kwargs"), str):
        try:  # our own file, rl-zoo3's format: dict(...)
            kwargs["policy_kwargs"] = eval(
                kwargs["policy_kwargs"], {"__builtins__": {}, "dict": dict, "nn": torch.nn}
            )
        except Exception as error:  # a user's expression: any error is theirs
            message = f"hyperparameter policy_kwargs does not evaluate: {error}"
            raise TrainingError(message) from None
    if "noise_type" in config.hyperparameters:
        from stable_baselines3.common.noise import NormalActionNoise

        size = venv.action_space.shape[0]
        std = float(config.hyperparameters["noise_std"])
        kwargs["action_noise"] = NormalActionNoise(np.zeros(size), std * np.ones(size))
    return kwargs


def _make_vec_env(config: TrainConfig, resume_from: Path | None):
    """SB3's ``make_vec_env``: worker k's first episode is seeded with seed + k, each env in a
    Monitor; subprocesses for more than one env (the ``module:id`` form makes a fresh worker
    import usm_gym and so register its envs); VecNormalize as the hyperparameters say."""
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv, VecNormalize

    venv = make_vec_env(
        f"usm_gym:{config.env_id}",
        n_envs=config.n_envs,
        seed=config.seed,
        vec_env_cls=SubprocVecEnv if config.n_envs > 1 else DummyVecEnv,
        env_kwargs={"render_mode": None, **config.env_kwargs},
        wrapper_class=ignore_interrupts_in_workers,
    )
    normalize = config.hyperparameters.get("normalize")
    if not normalize:
        return venv
    try:
        options = ast.literal_eval(normalize) if isinstance(normalize, str) else {}
        if not isinstance(options, dict):
            raise ValueError("not a dict")
    except (ValueError, SyntaxError) as error:
        venv.close()
        raise TrainingError(f"hyperparameter normalize must be a dict literal ({error})") from None
    if "gamma" in config.hyperparameters:  # the return it normalises by (as rl-zoo3 does)
        options.setdefault("gamma", config.hyperparameters["gamma"])
    statistics = None if resume_from is None else resume_from / "checkpoint_vecnormalize.pkl"
    try:
        if statistics is not None and statistics.exists():
            return VecNormalize.load(str(statistics), venv)
        return VecNormalize(venv, **options)
    except Exception as error:  # unpickling a corrupt file raises almost anything
        venv.close()
        if statistics is not None and statistics.exists():
            raise TrainingError(
                f"{statistics} is corrupt ({type(error).__name__}: {error}); it was left as it is"
            ) from None
        raise TrainingError(f"hyperparameter normalize: {error}") from None


def _new_model(config: TrainConfig, out: Path, venv):
    algorithm = algorithm_class(config.algo)
    kwargs = _model_kwargs(config, venv)
    try:
        model = algorithm(
            config.hyperparameters.get("policy", "MlpPolicy"),
            venv,
            seed=config.seed,
            tensorboard_log=str(out / "tb"),
            device="cpu",
            verbose=0,
            **kwargs,
        )
    except (TypeError, ValueError, AssertionError, KeyError) as error:
        message = f"the {config.algo} hyperparameters are refused by SB3: {error}"
        raise TrainingError(message) from None
    zero_output_layer(model)
    return model


def zero_output_layer(model) -> None:
    """Make the deterministic action exactly zero at the start (a residual that starts as the
    base policy): the actor's last linear layer gets zero weights and bias (ARS: and its
    search's weight vector follows)."""
    import torch

    policy = model.policy
    if isinstance(getattr(policy, "action_net", None), torch.nn.Sequential):  # ARS
        layers = [m for m in policy.action_net if isinstance(m, torch.nn.Linear)][-1:]
    elif hasattr(policy, "action_net"):  # PPO: the Gaussian's mean
        layers = [policy.action_net]
    elif hasattr(policy.actor, "mu") and isinstance(policy.actor.mu, torch.nn.Linear):  # SAC
        layers = [policy.actor.mu]
    else:  # TD3: mu = Sequential(..., Linear, Tanh)
        layers = [m for m in policy.actor.mu if isinstance(m, torch.nn.Linear)][-1:]
    with torch.no_grad():
        for layer in layers:
            layer.weight.zero_()
            if layer.bias is not None:  # ARS's linear policy may have none
                layer.bias.zero_()
    if getattr(model, "weights", None) is not None:  # ARS searches over this vector
        model.weights = torch.nn.utils.parameters_to_vector(policy.parameters()).detach()
    if hasattr(policy, "actor_target"):
        policy.actor_target.load_state_dict(policy.actor.state_dict())


def read_saved_config(out: Path) -> dict:
    """The ``config.json`` of the run in ``out``, with the defaults of fields added since it
    was saved (``eval_episodes``: the six episodes every run had before).

    Raises:
        TrainingError: if there is none, or it is not a run configuration.
    """
    saved = Path(out) / "config.json"
    if not saved.is_file():
        raise TrainingError(f"nothing to resume: {saved} does not exist")
    added = {"eval_episodes": TrainConfig.eval_episodes}
    try:
        previous = json.loads(saved.read_text())
        fields = {field.name for field in dataclasses.fields(TrainConfig)}
        required = fields - set(added)
        if not isinstance(previous, dict) or not required <= set(previous) <= fields:
            raise ValueError(f"its keys are not {sorted(fields)}")
    except (ValueError, UnicodeDecodeError) as error:
        raise TrainingError(f"{saved} is corrupt ({error}); it was left as it is") from None
    legacy = saved_env_kwargs(previous["env_id"], previous["env_kwargs"])
    previous["env_kwargs"] = json.loads(json.dumps(legacy))  # as a saved file holds them
    return {**added, **previous}


def resume_config(out: Path, given: dict) -> TrainConfig:
    """The saved configuration of the run in ``out`` with the fields in ``given`` (what the
    user passed; ``hyperparameters`` are overrides of the saved ones) applied. Only
    ``timesteps`` may change: any other given field that differs from the saved one is
    listed in the error.

    Raises:
        TrainingError: for a missing or corrupt ``config.json``, or changed fields.
    """
    previous = read_saved_config(out)
    config = TrainConfig(**previous)
    overrides = dict(given)
    if "env_kwargs" in overrides:  # a changed default is no change of the run's
        saved = previous["env_kwargs"]
        legacy = {key: saved[key] for key in legacy_kwargs(saved) if key in saved}
        overrides["env_kwargs"] = {**legacy, **given["env_kwargs"]}
    if "hyperparameters" in overrides:
        overrides["hyperparameters"] = {**previous["hyperparameters"], **given["hyperparameters"]}
    requested = dataclasses.replace(config, **overrides)
    if "eval_every" in given:  # compared as resolved, as it was saved
        requested = dataclasses.replace(requested, eval_every=requested.resolved().eval_every)
    _refuse_differences(previous, requested)
    return requested


def _refuse_differences(previous: dict, config: TrainConfig) -> None:
    """Raise, listing them, if fields other than ``timesteps`` differ from the saved ones."""
    differences = [
        f"{key}: saved {previous[key]!r}, now {value!r}"
        for key, value in config.to_json().items()
        if key != "timesteps" and json.loads(json.dumps(value)) != previous[key]
    ]
    if differences:
        raise TrainingError("--resume with another configuration: " + "; ".join(differences))


def _load_checkpoint(config: TrainConfig, out: Path, venv):
    path = out / "checkpoint.zip"
    if not path.exists():
        raise TrainingError(f"nothing to resume: {path} does not exist")
    try:
        with zipfile.ZipFile(path) as archive:
            bad = archive.testzip()
        if bad is not None:
            raise zipfile.BadZipFile(f"bad member {bad}")
        model = algorithm_class(config.algo).load(
            path, env=venv, device="cpu", tensorboard_log=str(out / "tb")
        )
        if hasattr(model, "load_replay_buffer") and (out / REPLAY_BUFFER_FILE).exists():
            model.load_replay_buffer(out / REPLAY_BUFFER_FILE)
        return model
    except (zipfile.BadZipFile, OSError, ValueError, KeyError, RuntimeError,
            pickle.UnpicklingError, EOFError) as error:
        raise TrainingError(
            f"checkpoint {path} is corrupt ({error}); it was left as it is"
        ) from None


def next_multiple(done: int, every: int) -> int:
    """The first multiple of ``every`` after ``done`` steps: where a schedule that started at
    step 0 goes on after a resume."""
    return (done // every + 1) * every


def _callbacks(config: TrainConfig, out: Path, venv, progress: bool, on_evaluation=None):
    from stable_baselines3.common.callbacks import BaseCallback, CallbackList

    class Checkpoint(BaseCallback):
        def _on_training_start(self) -> None:
            self.next = next_multiple(self.num_timesteps, config.checkpoint_every)

        def _on_step(self) -> bool:
            if self.num_timesteps >= self.next:
                save_checkpoint(self.model, venv, out)
                self.next += config.checkpoint_every
            return True

    class PeriodicEvaluation(BaseCallback):
        """Deterministic episodes on ``config.eval_seeds``, logged to TensorBoard and
        ``evaluations.json``."""

        def __init__(self) -> None:
            super().__init__()
            path = out / "evaluations.json"
            self.records = json.loads(path.read_text()) if path.exists() else []
            self.best = max((r["mean_return"] for r in self.records), default=-np.inf)

        def _on_training_start(self) -> None:
            if config.eval_every:
                self.next = next_multiple(self.num_timesteps, config.eval_every)

        def _on_step(self) -> bool:
            if config.eval_every and self.num_timesteps >= self.next:
                self.next += config.eval_every
                record = periodic_evaluation(self.model, venv, config)
                self.records.append({"timesteps": self.num_timesteps, **record})
                for key, value in record.items():
                    self.logger.record(f"eval/{key}", value)
                _atomic_write_text(
                    out / "evaluations.json", json.dumps(self.records, indent=2) + "\n"
                )
                if record["mean_return"] > self.best:  # the validation seeds' best so far
                    self.best = record["mean_return"]
                    _atomic_save_model(self.model, out / "best_model.zip")
                    save_normalization(venv, out / "best_normalization.npz")
                if on_evaluation is not None:
                    on_evaluation(self.records[-1])
            return True

    class Progress(BaseCallback):
        """A tqdm bar over the run's whole budget: the steps done so far, the rate and the
        time left (SB3's own bar counts only this call's steps)."""

        def _on_training_start(self) -> None:
            from tqdm.auto import tqdm

            self.bar = tqdm(
                total=config.timesteps, initial=self.num_timesteps, unit="step", smoothing=0.05
            )

        def _on_step(self) -> bool:
            self.bar.update(self.num_timesteps - self.bar.n)
            return True

        def _on_training_end(self) -> None:
            self.bar.close()

    class FinalLog(BaseCallback):
        """Write what the logger holds when training ends (the last update's ``train/*``
        scalars, which SB3 dumps only at the start of the next rollout)."""

        def _on_step(self) -> bool:
            return True

        def _on_training_end(self) -> None:
            self.logger.dump(self.num_timesteps)

    schedules = make_callbacks(config.hyperparameters.get("callback"))  # first: the others see
    callbacks = [*schedules, Checkpoint(), PeriodicEvaluation(), FinalLog()]  # this step's
    return CallbackList(callbacks + ([Progress()] if progress else []))


def check_callbacks(algo: str, env_id: str, spec: object) -> None:
    """Refuse a ``callback`` entry that does not build (:func:`make_callbacks`), a schedule for
    another algorithm (its ``algorithms``) or a residual schedule on another env."""
    for callback in make_callbacks(spec):
        name = type(callback).__name__
        algorithms = getattr(callback, "algorithms", None)
        if algorithms is not None and algo not in algorithms:
            raise TrainingError(f"callback {name} works with {list(algorithms)}, not {algo}")
        if getattr(callback, "residual_env", False) and env_id != RESIDUAL_ENV_ID:
            raise TrainingError(f"callback {name}: its schedules need {RESIDUAL_ENV_ID}, "
                                f"not {env_id}")


def make_callbacks(spec: object) -> list:
    """The callbacks of a hyperparameter ``callback`` entry, in rl-zoo3's format (a
    ``module.Class`` path, a ``{path: kwargs}`` dict, or a list of them; None: none).

    Raises:
        TrainingError: for another format, a path that is not a callback class, or kwargs the
            class refuses.
    """
    import importlib

    from stable_baselines3.common.callbacks import BaseCallback

    entries = [] if spec is None else spec if isinstance(spec, list) else [spec]
    callbacks = []
    for entry in entries:
        if isinstance(entry, str):
            path, kwargs = entry, {}
        elif isinstance(entry, dict) and len(entry) == 1:
            path, kwargs = next(iter(entry.items()))
        else:
            raise TrainingError(f"hyperparameter callback: {entry!r} is neither 'module.Class' "
                                "nor {'module.Class': {kwargs}}")
        module_name, _, name = str(path).rpartition(".")
        try:
            cls = getattr(importlib.import_module(module_name), name)
        except (ImportError, AttributeError, ValueError):
            raise TrainingError(f"hyperparameter callback: no class {path!r} "
                                "(usm-gym's schedules: agents.schedules)") from None
        if not (isinstance(cls, type) and issubclass(cls, BaseCallback)):
            raise TrainingError(f"hyperparameter callback: {path} is not an SB3 callback class")
        try:
            callbacks.append(cls(**(kwargs or {})))
        except (TypeError, ValueError) as error:
            raise TrainingError(f"hyperparameter callback {path}: {error}") from None
    return callbacks


class TrainingPolicy:
    """The model being trained as a policy on raw observations: VecNormalize's own
    ``normalize_obs`` (its statistics at this moment), then the deterministic action."""

    def __init__(self, model, venv) -> None:
        self.model, self.venv = model, venv

    def predict(self, observation, state=None, episode_start=None, deterministic=True):
        if hasattr(self.venv, "normalize_obs"):
            observation = self.venv.normalize_obs(observation)
        return self.model.predict(observation, deterministic=True)


def periodic_evaluation(model, venv, config: TrainConfig) -> dict:
    """Mean return and mean RMS position error [m] of deterministic episodes on
    ``config.eval_seeds``, with the rollout and the metrics of ``usm-gym evaluate``
    (:func:`baselines.evaluation.rollout`, :func:`~baselines.evaluation.tracking_metrics`), so
    that the two agree to the digit on the same agent and seeds."""
    import gymnasium as gym

    from agents.hold import per_step
    from baselines.evaluation import rollout, tracking_metrics

    # held decisions on the per-step env, so that every control step is recorded (agents.hold)
    policy, kwargs = per_step(TrainingPolicy(model, venv), config.env_kwargs)
    env = gym.make(f"usm_gym:{config.env_id}", **kwargs)
    metrics = [tracking_metrics(rollout(policy, env, seed)) for seed in config.eval_seeds]
    env.close()
    return {
        "mean_return": float(np.mean([m["return"] for m in metrics])),
        "mean_rms_error": float(np.mean([m["rms_position_error"] for m in metrics])),
    }


def _atomic_save_model(model, path: Path) -> None:
    temporary = path.with_name(path.name + ".tmp")
    with open(temporary, "wb") as handle:
        model.save(handle)
        handle.flush()
        os.fsync(handle.fileno())
    os.replace(temporary, path)


def _atomic_write_bytes(path: Path, data: bytes) -> None:
    temporary = path.with_name(path.name + ".tmp")
    temporary.write_bytes(data)
    os.replace(temporary, path)


def _atomic_write_text(path: Path, text: str) -> None:
    _atomic_write_bytes(path, text.encode())
