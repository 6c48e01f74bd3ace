"""Training residual (or from-scratch) agents with Stable-Baselines3: ``usm-gym train``.

A run lives in one folder:

| file | what |
| --- | --- |
| ``config.json`` | the exact configuration (algorithm, env id and kwargs, seeds, hyperparameters) |
| ``checkpoint.zip``, ``checkpoint_vecnormalize.pkl`` | the latest checkpoint, written atomically |
| ``model.zip``, ``normalization.npz`` | the final agent and its observation statistics |
| ``evaluations.json`` | periodic evaluation on fixed seeds (:data:`PERIODIC_EVAL_SEEDS`) |
| ``best_model.zip``, ``best_normalization.npz`` | the agent with the best periodic evaluation |
| ``tb/`` | TensorBoard logs |

Seeds: training worker k resets once with ``seed + k`` and then draws every episode from its own
RNG; periodic evaluation uses :data:`PERIODIC_EVAL_SEEDS`; held-out evaluation
(``usm-gym evaluate``) starts at :data:`HELD_OUT_SEED` and refuses the other two ranges.
"""

from __future__ import annotations

import ast
import dataclasses
import io
import json
import os
import pickle
import zipfile
from collections.abc import Callable
from importlib import resources
from pathlib import Path

import numpy as np

ALGORITHMS = ("ppo", "sac", "td3")
PERIODIC_EVAL_SEEDS = tuple(range(10_000, 10_006))
HELD_OUT_SEED = 20_000
"""First seed of held-out evaluation episodes."""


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

    def resolved(self) -> TrainConfig:
        """Check the names and fill in the hyperparameters and the number of environments."""
        from usm_gym.registration import ENVIRONMENTS

        if self.algo not in ALGORITHMS:
            raise TrainingError(f"unknown algorithm {self.algo!r}; valid: {list(ALGORITHMS)}")
        if self.env_id not in ENVIRONMENTS:
            raise TrainingError(f"unknown env {self.env_id!r}; valid: {sorted(ENVIRONMENTS)}")
        if self.timesteps < 1:
            raise TrainingError(f"timesteps must be >= 1, got {self.timesteps}")
        hyperparameters = self.hyperparameters or load_hyperparameters(self.algo)
        n_envs = self.n_envs or int(hyperparameters.get("n_envs", 1))
        return dataclasses.replace(self, hyperparameters=hyperparameters, n_envs=n_envs)

    def to_json(self) -> dict:
        return dataclasses.asdict(self)


def load_hyperparameters(algo: str) -> dict:
    """The ``usm_gym/TrackResidual-v0`` section of ``agents/hyperparams/<algo>.yml`` (the file
    rl-zoo3 reads too); every usm-gym env trains with it."""
    import yaml

    if algo not in ALGORITHMS:
        raise TrainingError(f"unknown algorithm {algo!r}; valid: {list(ALGORITHMS)}")

    text = resources.files("agents").joinpath("hyperparams", f"{algo}.yml").read_text()
    return dict(yaml.safe_load(text)["usm_gym/TrackResidual-v0"])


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


def train(config: TrainConfig, out: Path, resume: bool = False, progress: bool = True) -> Path:
    """Train (or continue training) and write the run folder; returns the final model's path.

    An interrupt (Ctrl-C) writes a checkpoint first and then propagates.

    Raises:
        TrainingError: for bad names, an existing run without ``resume``, a ``resume`` whose
            configuration differs from the saved one (the differences are listed), or a corrupt
            checkpoint (which is left as it is).
    """
    config = config.resolved()
    out.mkdir(parents=True, exist_ok=True)
    saved = out / "config.json"
    if resume:
        _check_resume(config, saved)
    elif saved.exists():
        raise TrainingError(f"{out} already holds a run; pass --resume or another --out")
    venv = _make_vec_env(config, out if resume else None)
    model = _load_checkpoint(config, out, venv) if resume else _new_model(config, out, venv)
    _atomic_write_text(saved, json.dumps(config.to_json(), indent=2) + "\n")
    callbacks = _callbacks(config, out, venv)
    try:
        model.learn(
            total_timesteps=max(config.timesteps - model.num_timesteps, 0),
            reset_num_timesteps=not resume,
            progress_bar=progress,
            tb_log_name=config.algo,
            callback=callbacks,
        )
    except KeyboardInterrupt:
        save_checkpoint(model, venv, out)
        raise
    finally:
        venv.close()
    save_checkpoint(model, venv, out)
    _atomic_save_model(model, out / "model.zip")
    save_normalization(venv, out / "normalization.npz")
    return out / "model.zip"


def save_checkpoint(model, venv, out: Path) -> None:
    """Write ``checkpoint.zip`` (and the normalisation statistics) atomically."""
    _atomic_save_model(model, out / "checkpoint.zip")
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


def make_env_factory(env_id: str, env_kwargs: dict, seed: int) -> Callable:
    """A picklable ``() -> env`` for one worker (the ``module:id`` form makes a fresh worker
    process import usm_gym and so register its envs)."""
    from stable_baselines3.common.monitor import Monitor

    def make():
        import gymnasium as gym

        env = Monitor(gym.make(f"usm_gym:{env_id}", **env_kwargs))
        env.reset(seed=seed)
        return env

    return make


# --- pieces --------------------------------------------------------------------------------
def algorithm_class(algo: str):
    from stable_baselines3 import PPO, SAC, TD3

    return {"ppo": PPO, "sac": SAC, "td3": TD3}[algo]


def _model_kwargs(config: TrainConfig, venv) -> dict:
    """SB3 constructor kwargs from the hyperparameter section (rl-zoo3's conventions)."""
    import torch

    kwargs = {
        key: value
        for key, value in config.hyperparameters.items()
        if key not in ("n_envs", "n_timesteps", "policy", "normalize", "noise_type", "noise_std")
    }
    if isinstance(kwargs.get("policy_kwargs"), str):
        kwargs["policy_kwargs"] = eval(  # our own file, rl-zoo3's format: dict(...)
            kwargs["policy_kwargs"], {"__builtins__": {}, "dict": dict, "nn": torch.nn}
        )
    if "noise_type" in config.hyperparameters:
        from stable_baselines3.common.noise import NormalActionNoise

        size = venv.action_space.shape[0]
        std = float(config.hyperparameters["noise_std"])
        kwargs["action_noise"] = NormalActionNoise(np.zeros(size), std * np.ones(size))
    return kwargs


def _make_vec_env(config: TrainConfig, resume_from: Path | None):
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv, VecNormalize

    factories = [
        make_env_factory(config.env_id, config.env_kwargs, config.seed + k)
        for k in range(config.n_envs)
    ]
    venv = SubprocVecEnv(factories) if config.n_envs > 1 else DummyVecEnv(factories)
    normalize = config.hyperparameters.get("normalize")
    if not normalize:
        return venv
    options = ast.literal_eval(normalize) if isinstance(normalize, str) else {}
    if resume_from is not None and (resume_from / "checkpoint_vecnormalize.pkl").exists():
        return VecNormalize.load(str(resume_from / "checkpoint_vecnormalize.pkl"), venv)
    return VecNormalize(venv, **options)


def _new_model(config: TrainConfig, out: Path, venv):
    algorithm = algorithm_class(config.algo)
    model = algorithm(
        config.hyperparameters.get("policy", "MlpPolicy"),
        venv,
        seed=config.seed,
        tensorboard_log=str(out / "tb"),
        device="cpu",
        verbose=0,
        **_model_kwargs(config, venv),
    )
    zero_output_layer(model)
    return model


def zero_output_layer(model) -> None:
    """Make the deterministic action exactly zero at the start (a residual that starts as the
    base policy): the actor's last linear layer gets zero weights and bias."""
    import torch

    policy = model.policy
    if hasattr(policy, "action_net"):  # PPO: the Gaussian's mean
        layers = [policy.action_net]
    elif hasattr(policy.actor, "mu") and isinstance(policy.actor.mu, torch.nn.Linear):  # SAC
        layers = [policy.actor.mu]
    else:  # TD3: mu = Sequential(..., Linear, Tanh)
        layers = [m for m in policy.actor.mu if isinstance(m, torch.nn.Linear)][-1:]
    with torch.no_grad():
        for layer in layers:
            layer.weight.zero_()
            layer.bias.zero_()
    if hasattr(policy, "actor_target"):
        policy.actor_target.load_state_dict(policy.actor.state_dict())


def _check_resume(config: TrainConfig, saved: Path) -> None:
    if not saved.exists():
        raise TrainingError(f"nothing to resume: {saved} does not exist")
    previous = json.loads(saved.read_text())
    current = config.to_json()
    differences = [
        f"{key}: saved {previous.get(key)!r}, now {current[key]!r}"
        for key in current
        if key != "timesteps" and previous.get(key) != json.loads(json.dumps(current[key]))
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
        return algorithm_class(config.algo).load(
            path, env=venv, device="cpu", tensorboard_log=str(out / "tb")
        )
    except (zipfile.BadZipFile, OSError, ValueError, KeyError, RuntimeError) as error:
        raise TrainingError(
            f"checkpoint {path} is corrupt ({error}); it was left as it is"
        ) from None


def _callbacks(config: TrainConfig, out: Path, venv):
    from stable_baselines3.common.callbacks import BaseCallback, CallbackList

    class Checkpoint(BaseCallback):
        def __init__(self) -> None:
            super().__init__()
            self.next = config.checkpoint_every

        def _on_step(self) -> bool:
            if self.num_timesteps >= self.next:
                save_checkpoint(self.model, venv, out)
                self.next += config.checkpoint_every
            return True

    class PeriodicEvaluation(BaseCallback):
        """Deterministic episodes on :data:`PERIODIC_EVAL_SEEDS`, logged to TensorBoard and
        ``evaluations.json``."""

        def __init__(self) -> None:
            super().__init__()
            self.next = config.eval_every
            path = out / "evaluations.json"
            self.records = json.loads(path.read_text()) if path.exists() else []
            self.best = max((r["mean_return"] for r in self.records), default=-np.inf)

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
            return True

    return CallbackList([Checkpoint(), PeriodicEvaluation()])


def periodic_evaluation(model, venv, config: TrainConfig) -> dict:
    """Mean return and RMS position error [m] of deterministic episodes on fixed seeds."""
    import gymnasium as gym

    env = gym.make(f"usm_gym:{config.env_id}", **config.env_kwargs)
    returns, errors = [], []
    for seed in PERIODIC_EVAL_SEEDS:
        observation, _ = env.reset(seed=seed)
        total, squared, steps, done = 0.0, 0.0, 0, False
        while not done:
            if hasattr(venv, "normalize_obs"):
                observation = venv.normalize_obs(observation)
            action, _ = model.predict(observation, deterministic=True)
            observation, reward, terminated, truncated, info = env.step(action)
            total += float(reward)
            squared += float(info["position_error"] @ info["position_error"])
            steps += 1
            done = terminated or truncated
        returns.append(total)
        errors.append(np.sqrt(squared / steps))
    env.close()
    return {"mean_return": float(np.mean(returns)), "mean_rms_error": float(np.mean(errors))}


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
