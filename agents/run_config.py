"""A training run's configuration (``config.json``): what determines it, its checks, and the
saved configuration a resume reads back."""

from __future__ import annotations

import ast
import dataclasses
import inspect
import json
from collections.abc import Sequence
from pathlib import Path

from agents.hyperparameters import (
    ALGORITHMS,
    TrainingError,
    check_callbacks,
    check_hyperparameters,
    load_hyperparameters,
)
from agents.residual_config import recorded_env_kwargs
from usm_gym.registration import check_env_id

MAX_EVAL_EPISODES = 100
PERIODIC_EVAL_SEEDS = tuple(range(10_000, 10_000 + MAX_EVAL_EPISODES))
"""The validation seeds: a periodic evaluation runs the first ``eval_episodes`` of them."""
HELD_OUT_SEED = 20_000
"""First seed of held-out evaluation episodes."""
@dataclasses.dataclass(frozen=True)
class TrainConfig:
    """Everything that determines a training run (saved as ``config.json``).

    Attributes:
        algo: one of :data:`ALGORITHMS`.
        env_id: a registered usm-gym environment id.
        timesteps: total environment steps.
        seed: seed of worker 0 (worker k: seed + k) and of the networks.
        n_envs: parallel environments (subprocesses when > 1; for ARS, worker processes that
            evaluate its candidates, sb3-contrib's ``AsyncEval``); the hyperparameter file's
            when None.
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
    n_envs: int | None = None
    env_kwargs: dict = dataclasses.field(default_factory=dict)
    hyperparameters: dict = dataclasses.field(default_factory=dict)
    eval_every: int = 50_000
    checkpoint_every: int = 50_000
    eval_episodes: int = 6

    def resolved(self, allowed_imports: Sequence[str] = ()) -> TrainConfig:
        """Check every field and fill in the hyperparameters and the number of environments;
        the budget is ``timesteps`` alone (the file's ``n_timesteps`` is dropped), and a PPO
        ``eval_every`` shorter than one rollout is rounded up to one (:func:`rollout_steps`).
        ``allowed_imports``: modules beyond usm-gym's own that a ``callback`` may import
        (:func:`~agents.hyperparameters.make_callbacks`).

        Raises:
            TrainingError: naming the field and what it must be.
        """
        if not isinstance(self.algo, str) or self.algo not in ALGORITHMS:
            raise TrainingError(f"unknown algorithm {self.algo!r}; valid: {list(ALGORITHMS)}")
        try:
            check_env_id(self.env_id)
        except ValueError as error:
            raise TrainingError(str(error)) from None
        for name, minimum in (
            ("timesteps", 1),
            ("seed", 0),
            ("n_envs", 1),
            ("eval_every", 0),
            ("checkpoint_every", 1),
            ("eval_episodes", 1),
        ):
            value = getattr(self, name)
            if name == "n_envs" and value is None:
                continue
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
        check_callbacks(self.algo, self.env_id, hyperparameters.get("callback"), allowed_imports)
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
        for key, kind in (("algo", str), ("env_id", str), ("env_kwargs", dict),
                          ("hyperparameters", dict)):
            if not isinstance(previous[key], kind):
                raise ValueError(f"its {key} is not a {kind.__name__}: {previous[key]!r}")
    except (ValueError, UnicodeDecodeError, RecursionError) as error:
        raise TrainingError(f"{saved} is corrupt ({error}); it was left as it is") from None
    try:
        check_env_id(previous["env_id"])
    except ValueError as error:
        raise TrainingError(f"the run in {out} cannot be resumed: {error}") from None
    return {**added, **previous}


def resume_config(out: Path, given: dict, allowed_imports: Sequence[str] = ()) -> TrainConfig:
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
    if "env_kwargs" in overrides:  # what the run recorded beside what was given
        overrides["env_kwargs"] = {**previous["env_kwargs"], **given["env_kwargs"]}
    if "hyperparameters" in overrides:
        overrides["hyperparameters"] = {**previous["hyperparameters"], **given["hyperparameters"]}
    requested = dataclasses.replace(config, **overrides)
    if "eval_every" in given:  # compared as resolved, as it was saved
        resolved = requested.resolved(allowed_imports)
        requested = dataclasses.replace(requested, eval_every=resolved.eval_every)
    refuse_differences(previous, requested)
    return requested


def refuse_differences(previous: dict, config: TrainConfig) -> None:
    """Raise, listing them, if fields other than ``timesteps`` differ from the saved ones."""
    differences = [
        f"{key}: saved {previous[key]!r}, now {value!r}"
        for key, value in config.to_json().items()
        if key != "timesteps" and json.loads(json.dumps(value)) != previous[key]
    ]
    if differences:
        raise TrainingError("--resume with another configuration: " + "; ".join(differences))


RENAMED_SCORES = {"mean_rms_error": "mean_rms_error_m"}
"""Scores of ``evaluations.json`` renamed in 0.3.0 (old name -> new): results carry their
unit in the key."""


def read_evaluations(run: Path) -> list[dict]:
    """A run's periodic evaluations (``evaluations.json``; an empty list if there is none yet),
    old score names (:data:`RENAMED_SCORES`) read under their current ones."""
    path = Path(run) / "evaluations.json"
    if not path.exists():
        return []
    return [{RENAMED_SCORES.get(key, key): value for key, value in record.items()}
            for record in json.loads(path.read_text())]
