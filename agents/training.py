"""Training residual (or from-scratch) agents with Stable-Baselines3: ``usm-gym train``.

A run lives in one folder:

| file | what |
| --- | --- |
| ``config.json`` | the exact configuration (algorithm, env id and kwargs, seeds, hyperparameters) |
| ``checkpoint.zip``, ``checkpoint_normalization.npz`` | the latest checkpoint (atomic) |
| ``checkpoint_replay_buffer.npz`` | SAC's and TD3's replay buffer (a resume learns from it) |
| ``model.zip``, ``normalization.npz`` | the final agent and its observation statistics |
| ``evaluations.json`` | periodic evaluation on the first ``eval_episodes`` validation seeds |
| ``best_model.zip``, ``best_normalization.npz`` | the agent with the best periodic evaluation |
| ``tb/`` | TensorBoard logs |

Seeds: training worker k's first episode is seeded with ``seed + k`` (SB3's ``make_vec_env``),
and it then draws every episode from its own RNG (ARS with ``n_envs`` > 1 runs one env in the
main process and evaluates its candidates on ``n_envs`` workers, :func:`candidate_workers`); a
resumed run's workers start from seeds drawn from (seed, steps done) (:func:`worker_seed`), so
that they do not replay the run's first episodes; periodic evaluation uses
:data:`PERIODIC_EVAL_SEEDS`; held-out evaluation (``usm-gym evaluate``) starts at
:data:`HELD_OUT_SEED` and refuses the other two ranges.

A periodic evaluation due at step t runs, at step t, the policy that is collecting the rollout
under way (checkpoints are written at a rollout's start, :mod:`agents.checkpoints`): for PPO
and ARS the policy of the last update, which learned from the steps before
that rollout began. Its record's ``learned_steps`` says how many (0: the initial policy, as in
a run with a single rollout).
"""

from __future__ import annotations

import contextlib
import json
import multiprocessing
import signal
import sys
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np

from agents.checkpoints import (
    CHECKPOINT,
    atomic_save_model,
    atomic_write_text,
    load_checkpoint,
    save_checkpoint,
    save_normalization,
    saved_counters,
)
from agents.hyperparameters import (
    ALGORITHMS,
    TrainingError,
    algorithm_class,
    load_hyperparameters,
    make_callbacks,
    model_kwargs,
    normalize_options,
)
from agents.run_config import (
    HELD_OUT_SEED,
    MAX_EVAL_EPISODES,
    PERIODIC_EVAL_SEEDS,
    TrainConfig,
    parse_env_kwargs,
    read_saved_config,
    refuse_differences,
    resume_config,
    rollout_steps,
)

__all__ = [
    "ALGORITHMS", "HELD_OUT_SEED", "MAX_EVAL_EPISODES", "PERIODIC_EVAL_SEEDS", "RESUMED_SEEDS",
    "TrainConfig", "TrainingError", "algorithm_class", "check_env_kwargs", "load_hyperparameters",
    "make_callbacks", "parse_env_kwargs", "periodic_evaluation", "resume_config", "rollout_steps",
    "train", "worker_seed", "zero_output_layer",
]
"""The training API (the run's configuration and hyperparameters live in
:mod:`agents.run_config` and :mod:`agents.hyperparameters`; both are reached from here too)."""

RESUMED_SEEDS = (2**30, 2**31)
"""The range a resumed run's worker seeds are drawn from (:func:`worker_seed`), far from the
validation and held-out seeds."""

def train(
    config: TrainConfig,
    out: Path,
    resume: bool = False,
    progress: bool = True,
    on_evaluation: Callable[[dict], None] | None = None,
    allowed_imports: Sequence[str] = (),
) -> Path:
    """Train (or continue training) and write the run folder; returns the final model's path.

    ``on_evaluation`` receives each periodic evaluation's record (``timesteps``,
    ``learned_steps``, ``mean_return``, ``mean_rms_error_m``), as ``usm-gym tune`` reports them
    to Ray Tune. ``allowed_imports``: modules beyond usm-gym's own that a ``callback`` may
    import. Everything is checked before the run folder is created or changed: the
    configuration (:meth:`TrainConfig.resolved`), the env kwargs (one env is built), the
    hyperparameters (the model is built), the saved run and checkpoint on ``resume``. A folder
    whose run stopped before its first checkpoint is started again. An interrupt (Ctrl-C)
    writes the checkpoint of the last rollout's start (:class:`~agents.checkpoints.Snapshot`),
    closes the workers (which ignore SIGINT themselves, so that a Ctrl-C to the process group
    reaches only this process) and then propagates.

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
    config = config.resolved(allowed_imports)
    if config.eval_every != original_eval_every:
        print(
            f"note: eval_every {original_eval_every} is shorter than one PPO rollout "
            f"(n_steps x n_envs = {config.eval_every} steps); evaluating every "
            f"{config.eval_every} steps",
            file=sys.stderr,
        )
    saved, done = out / "config.json", 0
    if resume:
        refuse_differences(read_saved_config(out), config)
        if not (out / CHECKPOINT).exists():
            raise TrainingError(f"nothing to resume: the run in {out} stopped before its first "
                                "checkpoint; start it again without --resume")
        done = saved_counters(out / CHECKPOINT)["num_timesteps"]
        if done > config.timesteps:
            raise TrainingError(f"the run in {out} has done {done} steps, more than "
                                f"--timesteps {config.timesteps}; give a larger total")
    elif saved.exists() and (out / CHECKPOINT).exists():
        raise TrainingError(f"{out} already holds a run; pass --resume or another --out")
    elif saved.exists():
        print(f"note: the run in {out} stopped before its first checkpoint; starting it again",
              file=sys.stderr)
    check_env_kwargs(config.env_id, config.env_kwargs)
    on_workers = config.algo == "ars" and config.n_envs > 1  # ARS's candidates on workers
    venv = _make_vec_env(config, config.seed, n_envs=1 if on_workers else config.n_envs)
    first_seed = worker_seed(config.seed, done) if resume else config.seed
    learn_kwargs: dict = {}
    try:
        model = _new_model(config, out, venv)  # SB3 seeds the workers with the model's seed
        if resume:
            load_checkpoint(model, venv, out)
            venv.seed(first_seed)  # the first reset of learn draws these
        if on_workers:
            learn_kwargs["async_eval"] = candidate_workers(config, model, venv, first_seed)
    except BaseException:
        venv.close()
        raise
    out.mkdir(parents=True, exist_ok=True)
    atomic_write_text(saved, json.dumps(config.to_json(), indent=2) + "\n")
    callbacks, boundary = _callbacks(config, out, venv, progress, on_evaluation,
                                     allowed_imports)
    try:
        model.learn(
            total_timesteps=max(config.timesteps - model.num_timesteps, 0),
            reset_num_timesteps=not resume,
            tb_log_name=config.algo,
            callback=callbacks,
            **learn_kwargs,
        )
    except KeyboardInterrupt:
        _close_progress(callbacks)
        if boundary.snapshot is not None:
            boundary.snapshot.restore(model, venv)
        save_checkpoint(model, venv, out)
        close_interrupted(venv, learn_kwargs.get("async_eval"))
        raise
    except BaseException:  # a crash in an env or a callback: the workers go too
        _close_progress(callbacks)
        close_interrupted(venv, learn_kwargs.get("async_eval"))
        raise
    venv.close()
    save_checkpoint(model, venv, out)
    atomic_save_model(model, out / "model.zip")
    save_normalization(venv, out / "normalization.npz")
    return out / "model.zip"


def _close_progress(callbacks) -> None:
    for callback in callbacks.callbacks:
        if hasattr(callback, "close"):
            callback.close()


def worker_seed(seed: int, steps: int) -> int:
    """The first worker's seed of a run resumed after ``steps`` steps (worker k: + k): drawn
    from (seed, steps) in :data:`RESUMED_SEEDS`, so that a resumed run meets new episodes,
    and the same ones each time it is resumed from that checkpoint."""
    low, high = RESUMED_SEEDS
    draw = int(np.random.SeedSequence([seed, steps]).generate_state(1, np.uint64)[0])
    return low + draw % (high - low - 256)


def close_interrupted(venv, candidates=None, timeout: float = 5.0) -> None:
    """Close the envs (and ARS's candidate workers, ``candidates``: an ``AsyncEval``) after
    an interrupt or a crash mid-step. SB3's ``SubprocVecEnv.close`` first waits for the step
    results still pending, but an interrupt inside ``step_wait`` may have taken some of them
    already, and then it waits forever (seen here: SIGINT to the main process alone hung);
    ``AsyncEval.close`` waits the same way for a batch of candidates. So the workers are
    told to close without that wait, and terminated if they have not within ``timeout``
    seconds."""
    from stable_baselines3.common.vec_env import SubprocVecEnv

    if candidates is not None and not candidates.closed:
        _stop_processes(candidates.remotes, candidates.processes, timeout)
        candidates.waiting, candidates.closed = False, True
    inner = venv.unwrapped
    if not isinstance(inner, SubprocVecEnv) or inner.closed:
        venv.close()
        return
    _stop_processes(inner.remotes, inner.processes, timeout)
    inner.waiting, inner.closed = False, True


def _stop_processes(remotes, processes, timeout: float) -> None:
    for remote in remotes:
        with contextlib.suppress(OSError):  # a worker that is gone already
            remote.send(("close", None))
    for process in processes:
        process.join(timeout)
        if process.is_alive():
            process.terminate()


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


def candidate_workers(config: TrainConfig, model, venv, first_seed: int):
    """ARS's candidates evaluated on ``config.n_envs`` worker processes (sb3-contrib's
    ``AsyncEval``, as rl-zoo3 does for ARS with ``n_envs`` > 1, but with the model's
    ``n_eval_episodes`` a candidate, where rl-zoo3 leaves AsyncEval's one): worker k gets the
    even share of each iteration's candidates, its one env seeded with ``first_seed`` + k,
    under its own :class:`~agents.scenarios.VecCommonScenarios` and VecNormalize. The main process's
    statistics (a resume's, from the checkpoint) go to the workers before the first iteration,
    as ARS does after each, so that a resumed run continues the uninterrupted one."""
    from functools import partial

    from sb3_contrib.common.vec_env import AsyncEval

    makers = [partial(_make_vec_env, config, first_seed + k, 1, True)
              for k in range(config.n_envs)]
    # AsyncEval's own default is one episode a candidate, whatever the model's n_eval_episodes
    workers = AsyncEval(makers, model.policy, n_eval_episodes=model.n_eval_episodes)
    if getattr(venv, "obs_rms", None) is not None:
        workers.sync_obs_rms(venv.obs_rms.copy())
        model.old_count = venv.obs_rms.count
    return workers


def _make_vec_env(config: TrainConfig, seed: int, n_envs: int | None = None,
                  scenarios: bool = False):
    """SB3's ``make_vec_env`` of ``n_envs`` envs (None: ``config.n_envs``): worker k's first
    episode is seeded with ``seed`` + k, each env in a Monitor; subprocesses for more than one
    env (the ``module:id`` form makes a fresh worker import usm_gym and so register its envs);
    with ``scenarios`` a :class:`~agents.scenarios.VecCommonScenarios` right above the envs
    (an ARS candidate worker's); VecNormalize as the hyperparameters say (its statistics
    fresh: a resume loads them, :func:`~agents.checkpoints.load_checkpoint`)."""
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv, VecNormalize

    from agents.scenarios import VecCommonScenarios

    n_envs = config.n_envs if n_envs is None else n_envs
    venv = make_vec_env(
        f"usm_gym:{config.env_id}",
        n_envs=n_envs,
        seed=seed,
        vec_env_cls=SubprocVecEnv if n_envs > 1 else DummyVecEnv,
        env_kwargs={"render_mode": None, **config.env_kwargs},
        wrapper_class=ignore_interrupts_in_workers,
    )
    venv = VecCommonScenarios(venv) if scenarios else venv
    options = normalize_options(config.hyperparameters.get("normalize"))
    if options is None:
        return venv
    if "gamma" in config.hyperparameters:  # the return it normalises by (as rl-zoo3 does)
        options.setdefault("gamma", config.hyperparameters["gamma"])
    return VecNormalize(venv, **options)


def _new_model(config: TrainConfig, out: Path, venv):
    algorithm = algorithm_class(config.algo)
    kwargs = model_kwargs(config.algo, config.hyperparameters, venv.action_space.shape[0])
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
    except (TypeError, ValueError, AssertionError, KeyError, RuntimeError, MemoryError) as error:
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


ON_POLICY = ("ppo", "ars")
"""Algorithms that hold the rollout under way in memory only (a checkpoint inside one would
count steps a resume never learns from)."""


def _callbacks(config: TrainConfig, out: Path, venv, progress: bool, on_evaluation=None,
               allowed_imports: Sequence[str] = ()):
    """The run's callbacks (:mod:`agents.callbacks`), and its :class:`RolloutBoundary`."""
    from stable_baselines3.common.callbacks import CallbackList

    from agents.callbacks import FinalLog, PeriodicEvaluation, Progress, RolloutBoundary

    boundary = RolloutBoundary(out, venv, config.checkpoint_every, config.algo in ON_POLICY)
    evaluation = PeriodicEvaluation(
        out, config.eval_every, boundary,
        lambda model: periodic_evaluation(model, venv, config), venv, on_evaluation,
    )
    schedules = make_callbacks(config.hyperparameters.get("callback"), allowed_imports)
    # the schedules first, so that the others see this step's values
    callbacks = [*schedules, boundary, evaluation, FinalLog()]
    callbacks += [Progress(config.timesteps)] if progress else []
    return CallbackList(callbacks), boundary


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
        "mean_rms_error_m": float(np.mean([m["rms_position_error_m"] for m in metrics])),
    }
