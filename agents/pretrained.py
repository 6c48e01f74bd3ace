"""Trained agents as policies: :func:`load_agent` (a run folder) and :func:`load_pretrained`
(the agents shipped in ``agents/pretrained``), each with SB3's ``predict`` on the raw
observations of the env it was trained on (the observation statistics travel inside)."""

from __future__ import annotations

import importlib.util
import json
from importlib import resources
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import numpy as np

from agents.hold import HeldPolicy, per_step
from agents.residual_config import RESIDUAL_DEFAULTS
from usm_gym.registration import check_env_id
from usm_gym.validation import as_episode_starts

PRETRAINED = ("track-residual", "track-mismatch", "hold-mismatch", "track-scratch")
"""Names of the shipped agents (folders in ``agents/pretrained``)."""

TRAINED_KWARGS = tuple(RESIDUAL_DEFAULTS)
"""An agent's env kwargs that belong to the agent (its residual and base controller) and so
carry over to every evaluation condition."""

RL_PACKAGES = ("stable_baselines3", "torch")
"""What loading an agent needs: the ``rl`` extra."""


def require_rl_extra(what: str = "loading an agent") -> None:
    """Raise ``ImportError`` naming the ``rl`` extra if one of :data:`RL_PACKAGES` is missing
    (checked without importing them, so before any slow work)."""
    missing = [name for name in RL_PACKAGES if importlib.util.find_spec(name) is None]
    if missing:
        raise ImportError(
            f"{what} needs the rl extra (missing {', '.join(missing)}): "
            "pip install 'usm-gym[rl]'",
            name=missing[0],
        )


CHECKPOINTS = ("best", "final")
"""A run folder's models: ``best`` (``best_model.zip``, the best periodic evaluation on the
validation seeds: the one ``benchmarks/residual_seeds.py`` judges and a shipped agent is copied
from) and ``final`` (``model.zip``). A shipped agent has one."""


def check_checkpoint(which: str) -> None:
    """Refuse a ``which`` that is not one of :data:`CHECKPOINTS`, naming them."""
    if which not in CHECKPOINTS:
        raise ValueError(f"unknown checkpoint {which!r}; valid: {list(CHECKPOINTS)}")


class Agent:
    """A trained SB3 agent with its observation normalisation and training configuration.

    Args:
        folder: a run folder of ``usm-gym train`` (``config.json``, ``model.zip`` and, if the
            run normalised observations, ``normalization.npz``).
        which: "final" (``model.zip``) or "best" (``best_model.zip``, the best periodic
            evaluation).
    """

    def __init__(self, folder: Path, which: str = "final") -> None:
        require_rl_extra()
        check_checkpoint(which)
        folder = Path(folder)
        prefix = "best_" if which == "best" else ""
        model_name = f"{prefix}model.zip"
        if not (folder / "config.json").is_file():
            raise ValueError(f"{folder} is not a trained agent: it has no config.json")
        self.folder = folder
        self.config: dict[str, Any] = read_agent_config(folder / "config.json")
        if not (folder / model_name).is_file():
            final = which == "best" and (folder / "model.zip").is_file()
            raise ValueError(f"{folder} has no {model_name}" + (
                " (a run without periodic evaluations keeps only its final model.zip: ask for "
                "the final checkpoint)" if final else ""))
        self.model = load_model(self.config, folder / model_name)
        self._normalization = None
        statistics = folder / f"{prefix}normalization.npz"
        if statistics.is_file():
            self._normalization = _vec_normalize(statistics, self.model)
        network = SimpleNamespace(predict=self._network_predict)
        self._policy, _ = per_step(network, self.config["env_kwargs"])

    @property
    def env_id(self) -> str:
        """The env it was trained on (its observations are what :meth:`predict` takes)."""
        return self.config["env_id"]

    @property
    def training_seeds(self) -> range:
        """The seeds its training workers were reset with."""
        return range(self.config["seed"], self.config["seed"] + self.config["n_envs"])

    def condition_kwargs(self, **condition: Any) -> dict:
        """The kwargs of its env for an evaluation condition: the residual kwargs it was
        trained with (but ``decision_steps``: :meth:`predict` holds its actions itself, so that
        the env records every control step) and the given Track-v1 kwargs."""
        _, trained = per_step(None, self.config["env_kwargs"])
        kept = {k: v for k, v in trained.items() if k in TRAINED_KWARGS}
        return {**kept, **condition}

    def make_env(self, **condition: Any):
        """``gym.make`` of its env with :meth:`condition_kwargs`."""
        import gymnasium as gym

        return gym.make(self.env_id, **self.condition_kwargs(**condition))

    def normalize(self, observation: np.ndarray) -> np.ndarray:
        """The observation as the network saw it in training: VecNormalize's own
        ``normalize_obs`` with the saved statistics."""
        if self._normalization is None:
            return np.asarray(observation, dtype=np.float32)
        return self._normalization.normalize_obs(np.asarray(observation))

    def predict(
        self,
        observation: np.ndarray,
        state: Any = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, Any]:
        """SB3's ``predict`` on raw observations, (obs_dim,) or (n_envs, obs_dim); an agent
        trained with ``decision_steps`` k decides every k calls per episode and holds that
        action in between (:class:`~agents.hold.HeldPolicy`).

        Raises:
            ValueError: for another shape, a non-numeric dtype, a non-finite entry, or an
                ``episode_start`` that does not fit the batch.
        """
        observation = self._check_observation(observation)
        rows = 1 if observation.ndim == 1 else len(observation)
        return self._policy.predict(observation, state=state,
                                    episode_start=as_episode_starts(episode_start, rows),
                                    deterministic=deterministic)

    def _network_predict(self, observation, state=None, episode_start=None, deterministic=True):
        return self.model.predict(self.normalize(observation), state=state,
                                  episode_start=episode_start, deterministic=deterministic)

    def reset(self) -> None:
        """Forget held actions (the networks are feed-forward)."""
        if isinstance(self._policy, HeldPolicy):
            self._policy.reset()

    @property
    def observation_size(self) -> int:
        """obs_dim, the length of one observation."""
        return int(self.model.observation_space.shape[0])

    def _check_observation(self, observation: object) -> np.ndarray:
        size = self.observation_size
        expected = f"({size},) or (n_envs, {size})"
        try:
            array = np.asarray(observation)
        except (ValueError, TypeError) as error:
            raise ValueError(f"observation must be an array of shape {expected}") from error
        if array.dtype.kind not in "iuf":
            raise ValueError(
                f"observation must be a numeric array of shape {expected}, got dtype {array.dtype}"
            )
        if array.ndim not in (1, 2) or array.shape[-1] != size or not array.shape[0]:
            raise ValueError(f"observation must have shape {expected}, got {array.shape}")
        if not np.isfinite(array).all():
            raise ValueError(f"observation of shape {expected} must be finite, got {array}")
        return array.astype(np.float64)


CONFIG_TYPES = {"algo": str, "env_id": str, "env_kwargs": dict, "hyperparameters": dict,
                "seed": int, "n_envs": int}
"""The fields of a run's ``config.json`` that loading its agent reads, and their types."""


def read_agent_config(path: Path) -> dict[str, Any]:
    """A run's ``config.json`` with the fields of :data:`CONFIG_TYPES` checked.

    Raises:
        ValueError: naming the file and what is wrong with it.
    """
    from agents.hyperparameters import ALGORITHMS

    try:
        config = json.loads(path.read_text())
    except (OSError, UnicodeDecodeError, ValueError, RecursionError) as error:
        raise ValueError(f"{path} is not a run configuration ({error})") from None
    if not isinstance(config, dict):
        raise ValueError(f"{path} is not a run configuration (a JSON object)")
    for key, kind in CONFIG_TYPES.items():
        value = config.get(key)
        if not isinstance(value, kind) or isinstance(value, bool):
            raise ValueError(f"{path}: {key} must be a {kind.__name__}, got {value!r}")
    if config["algo"] not in ALGORITHMS:
        raise ValueError(f"{path}: unknown algo {config['algo']!r}; valid: {list(ALGORITHMS)}")
    try:
        check_env_id(config["env_id"])
    except ValueError as error:
        raise ValueError(f"{path}: the agent cannot be loaded: {error}") from None
    return config


def load_model(config: dict[str, Any], path: Path):
    """The SB3 model in ``path``, built from its run's ``config`` (its env for the spaces, its
    hyperparameters parsed by :mod:`agents.hyperparameters`) with only the file's tensors
    loaded (:func:`agents.checkpoints.load_parameters`): no pickle in the file is read, so a
    crafted ``model.zip`` runs no code. Predictions are SB3's ``load``'s to the bit.

    Raises:
        ValueError: for a configuration that does not build, or a file that does not fit it.
    """
    import gymnasium as gym
    from stable_baselines3.common.vec_env import DummyVecEnv

    from agents.checkpoints import load_parameters
    from agents.hyperparameters import (
        algorithm_class,
        check_hyperparameters,
        constructor_arguments,
        model_kwargs,
    )

    algo = config["algo"]
    hyperparameters = {k: v for k, v in config["hyperparameters"].items() if k != "n_timesteps"}
    check_hyperparameters(algo, hyperparameters)
    try:
        env = gym.make(config["env_id"], **config["env_kwargs"])
    except (TypeError, ValueError, gym.error.Error) as error:
        raise ValueError(f"the agent's env {config['env_id']} does not build: {error}") from None
    venv = DummyVecEnv([lambda: env])
    kwargs = model_kwargs(algo, hyperparameters, env.action_space.shape[0])
    if "buffer_size" in constructor_arguments(algo):
        kwargs["buffer_size"] = 1  # predicting needs no replay buffer
    try:
        model = algorithm_class(algo)(hyperparameters.get("policy", "MlpPolicy"), venv,
                                      device="cpu", verbose=0, **kwargs)
    except (TypeError, ValueError, AssertionError, KeyError, RuntimeError, MemoryError) as error:
        raise ValueError(f"the agent's {algo} hyperparameters are refused by SB3: {error}"
                         ) from None
    finally:
        venv.close()
    model.env = None
    load_parameters(model, path)
    return model


def _vec_normalize(statistics: Path, model):
    """A VecNormalize (not training) holding the saved observation statistics, over a stand-in
    env with the model's spaces (it never steps): so that loaded agents normalise with SB3's
    own ``normalize_obs``, as in training."""
    import gymnasium as gym
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    class Spaces(gym.Env):
        observation_space, action_space = model.observation_space, model.action_space

    with np.load(statistics) as arrays:
        saved = {key: arrays[key] for key in arrays.files}
    normalization = VecNormalize(
        DummyVecEnv([Spaces]),
        training=False,
        norm_obs=True,
        norm_reward=False,
        clip_obs=float(saved["clip_obs"]),
        epsilon=float(saved["epsilon"]),
    )
    normalization.obs_rms.mean = saved["mean"]
    normalization.obs_rms.var = saved["var"]
    return normalization


def load_agent(path_or_name: str | Path, which: str = "final") -> Agent:
    """A shipped agent by name (:data:`PRETRAINED`) or a run folder of ``usm-gym train``
    (``which``: its ``"final"`` or ``"best"`` checkpoint, as :class:`Agent`; a shipped agent
    has one)."""
    if str(path_or_name) in PRETRAINED:
        check_checkpoint(which)  # a run folder's is checked by Agent
        return load_pretrained(str(path_or_name))
    folder = Path(path_or_name)
    if not folder.is_dir():
        raise ValueError(
            f"no agent {str(path_or_name)!r}: not a run folder, and the shipped agents are "
            f"{list(PRETRAINED)}"
        )
    return Agent(folder, which)


def load_pretrained(name: str) -> Agent:
    """One of the agents shipped with usm-gym; see ``agents/pretrained/<name>/README.md``.

    Raises:
        ValueError: for an unknown name (the valid ones are listed).
        ImportError: without the ``rl`` extra (before anything slow runs).
    """
    require_rl_extra(f"load_pretrained({name!r})")
    if name not in PRETRAINED:
        raise ValueError(f"unknown pretrained agent {name!r}; valid: {list(PRETRAINED)}")
    return Agent(Path(str(resources.files("agents").joinpath("pretrained", name))))
