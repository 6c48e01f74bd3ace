"""A run's checkpoint: written atomically, read back without unpickling anything.

- ``checkpoint.zip``: SB3's model file; a resume reads its tensors only
  (``torch.load(weights_only=True)``) and its plain JSON counters;
- ``checkpoint_normalization.npz``: VecNormalize's running statistics (observations, returns);
- ``checkpoint_replay_buffer.npz``: an off-policy run's replay buffer;

both ``.npz`` read with ``np.load(allow_pickle=False)``.

SB3's own ``load`` also unpickles the model file's ``data`` (the policy class, the spaces, the
schedules), and ``VecNormalize.load`` and ``load_replay_buffer`` unpickle whole files: a
crafted file runs code when it is read. A resume instead builds the model from the run's
``config.json`` (parsed by :mod:`agents.hyperparameters`, which runs no code) and loads into it
only tensors, numbers and arrays. Checkpoints are taken where the model has learned from every
step it counts (:class:`Snapshot`).
"""

from __future__ import annotations

import copy
import dataclasses
import io
import json
import os
import zipfile
from pathlib import Path
from typing import Any

import numpy as np

from agents.hyperparameters import TrainingError

CHECKPOINT = "checkpoint.zip"
NORMALIZATION = "checkpoint_normalization.npz"
REPLAY_BUFFER = "checkpoint_replay_buffer.npz"
PICKLED_FILES = ("checkpoint_vecnormalize.pkl", "checkpoint_replay_buffer.pkl")
"""What runs of earlier usm-gym versions wrote beside their checkpoint: a resume refuses them
rather than unpickle them."""
COUNTERS = ("num_timesteps", "_n_updates", "_episode_num")
"""The model's plain counters a checkpoint restores."""
BUFFER_ARRAYS = ("observations", "next_observations", "actions", "rewards", "dones", "timeouts")


def atomic_write_bytes(path: Path, data: bytes) -> None:
    """Write ``data`` to a temporary file beside ``path`` and rename it (atomic on POSIX)."""
    temporary = path.with_name(path.name + ".tmp")
    temporary.write_bytes(data)
    os.replace(temporary, path)


def atomic_write_text(path: Path, text: str) -> None:
    atomic_write_bytes(path, text.encode())


def atomic_save_model(model, path: Path) -> None:
    """SB3's ``model.save`` to ``path``, atomically and flushed to disk."""
    temporary = path.with_name(path.name + ".tmp")
    with open(temporary, "wb") as handle:
        model.save(handle)
        handle.flush()
        os.fsync(handle.fileno())
    os.replace(temporary, path)


def normalization_arrays(venv) -> dict[str, np.ndarray] | None:
    """VecNormalize's statistics as plain arrays (None without normalisation): ``mean``,
    ``var``, ``count`` of the observations, ``return_mean``, ``return_var``, ``return_count``
    of the discounted returns, ``clip_obs`` and ``epsilon``."""
    if not hasattr(venv, "obs_rms"):
        return None
    return {
        "mean": np.array(venv.obs_rms.mean, np.float64),
        "var": np.array(venv.obs_rms.var, np.float64),
        "count": np.array(venv.obs_rms.count, np.float64),
        "return_mean": np.array(venv.ret_rms.mean, np.float64),
        "return_var": np.array(venv.ret_rms.var, np.float64),
        "return_count": np.array(venv.ret_rms.count, np.float64),
        "clip_obs": np.array(venv.clip_obs),
        "epsilon": np.array(venv.epsilon),
    }


def save_normalization(venv, path: Path, arrays: dict | None = None) -> None:
    """Write the statistics (``arrays``, or the venv's now) to ``path`` as ``.npz``."""
    arrays = normalization_arrays(venv) if arrays is None else arrays
    if arrays is None:
        return
    buffer = io.BytesIO()
    np.savez(buffer, **arrays)
    atomic_write_bytes(path, buffer.getvalue())


def restore_normalization(venv, path: Path) -> None:
    """Set the VecNormalize ``venv``'s running statistics from ``path`` (written by
    :func:`save_normalization`).

    Raises:
        TrainingError: for a file that is not such statistics of this run's observations.
    """
    try:
        with np.load(path, allow_pickle=False) as saved:
            arrays = {key: saved[key] for key in saved.files}
        shapes = {"mean": venv.obs_rms.mean.shape, "var": venv.obs_rms.var.shape,
                  "count": (), "return_mean": venv.ret_rms.mean.shape,
                  "return_var": venv.ret_rms.var.shape, "return_count": ()}
        for key, shape in shapes.items():
            if arrays[key].shape != shape or not np.isfinite(arrays[key]).all():
                raise ValueError(f"{key} has shape {arrays[key].shape}, not {shape}")
    except (OSError, ValueError, KeyError, zipfile.BadZipFile, EOFError) as error:
        raise TrainingError(f"{path} is corrupt ({error}); it was left as it is") from None
    set_normalization(venv, arrays)


def set_normalization(venv, arrays: dict[str, np.ndarray]) -> None:
    """Set a VecNormalize's running statistics from :func:`normalization_arrays`' arrays."""
    venv.obs_rms.mean, venv.obs_rms.var = arrays["mean"].copy(), arrays["var"].copy()
    venv.obs_rms.count = float(arrays["count"])
    venv.ret_rms.mean = arrays["return_mean"].copy()
    venv.ret_rms.var = arrays["return_var"].copy()
    venv.ret_rms.count = float(arrays["return_count"])


def save_replay_buffer(buffer, path: Path) -> None:
    """An SB3 ``ReplayBuffer``'s arrays and position as ``.npz``."""
    arrays = {name: getattr(buffer, name) for name in BUFFER_ARRAYS
              if getattr(buffer, name, None) is not None}
    stream = io.BytesIO()
    np.savez(stream, pos=np.array(buffer.pos), full=np.array(buffer.full), **arrays)
    atomic_write_bytes(path, stream.getvalue())


def restore_replay_buffer(buffer, path: Path) -> None:
    """Fill an SB3 ``ReplayBuffer`` (of the run's size and spaces) from ``path``.

    Raises:
        TrainingError: for a file that is not such a buffer.
    """
    try:
        with np.load(path, allow_pickle=False) as saved:
            arrays = {key: saved[key] for key in saved.files}
        for name in BUFFER_ARRAYS:
            target = getattr(buffer, name, None)
            if target is None:
                continue
            if arrays[name].shape != target.shape:
                raise ValueError(f"{name} has shape {arrays[name].shape}, not {target.shape}")
        position = int(arrays["pos"])
        if not 0 <= position < buffer.buffer_size:
            raise ValueError(f"position {position} outside the buffer")
    except (OSError, ValueError, KeyError, zipfile.BadZipFile, EOFError) as error:
        raise TrainingError(f"{path} is corrupt ({error}); it was left as it is") from None
    for name in BUFFER_ARRAYS:
        if getattr(buffer, name, None) is not None:
            getattr(buffer, name)[...] = arrays[name]
    buffer.pos, buffer.full = position, bool(arrays["full"])


def saved_counters(path: Path) -> dict[str, int]:
    """The plain counters (:data:`COUNTERS`) in an SB3 model file's ``data``, read as JSON.

    Raises:
        TrainingError: for a file that is not an SB3 model file.
    """
    try:
        with zipfile.ZipFile(path) as archive:
            data = json.loads(archive.read("data"))
        counters = {key: data[key] for key in COUNTERS if key in data}
        if not all(isinstance(value, int) and value >= 0 for value in counters.values()):
            raise ValueError(f"its counters are not counts: {counters}")
        if "num_timesteps" not in counters:
            raise ValueError("it has no num_timesteps")
    except (OSError, ValueError, KeyError, zipfile.BadZipFile, EOFError) as error:
        raise TrainingError(f"checkpoint {path} is corrupt ({error}); it was left as it is"
                            ) from None
    return counters


def load_parameters(model, path: Path) -> dict[str, int]:
    """Load the tensors and counters (:data:`COUNTERS`) of the SB3 model file ``path`` into
    ``model`` (an algorithm built with the same configuration), exactly: no pickle is read.
    Returns the counters.

    Raises:
        TrainingError: for a corrupt file or one of another algorithm or architecture.
    """
    import torch
    from stable_baselines3.common.save_util import load_from_zip_file

    counters = saved_counters(path)
    try:
        with zipfile.ZipFile(path) as archive:
            bad = archive.testzip()
        if bad is not None:
            raise zipfile.BadZipFile(f"bad member {bad}")
        _, parameters, variables = load_from_zip_file(path, device="cpu", load_data=False)
        model.set_parameters(parameters, exact_match=True, device="cpu")
        for name, value in (variables or {}).items():  # SAC's log_ent_coef
            target = model
            for part in name.split("."):
                target = getattr(target, part)
            target.data = value.data
    except (zipfile.BadZipFile, OSError, ValueError, KeyError, RuntimeError, AttributeError,
            EOFError) as error:
        raise TrainingError(
            f"checkpoint {path} is corrupt or does not fit this run's {type(model).__name__} model "
            f"({type(error).__name__}: {' '.join(str(error).split())[:300]}); it was left as "
            "it is"
        ) from None
    if getattr(model, "weights", None) is not None:  # ARS searches over this vector
        model.weights = torch.nn.utils.parameters_to_vector(model.policy.parameters()).detach()
    for key, value in counters.items():
        setattr(model, key, value)
    return counters


@dataclasses.dataclass
class Snapshot:
    """The model as it was at the start of a rollout, when it had learned from every step it
    counts: an on-policy algorithm (PPO, ARS) holds the steps of the rollout under way in
    memory only, so a checkpoint taken inside one would count steps that a resume never
    learns from. Taken by :meth:`take`, put back by :meth:`restore` (after an interrupt)."""

    parameters: dict[str, Any]
    counters: dict[str, int]
    normalization: dict[str, np.ndarray] | None

    @classmethod
    def take(cls, model, venv) -> Snapshot:
        return cls(
            copy.deepcopy(model.get_parameters()),
            {key: getattr(model, key) for key in COUNTERS if hasattr(model, key)},
            normalization_arrays(venv),
        )

    def restore(self, model, venv) -> None:
        import torch

        model.set_parameters(self.parameters, exact_match=True, device="cpu")
        for key, value in self.counters.items():
            setattr(model, key, value)
        if getattr(model, "weights", None) is not None:
            model.weights = torch.nn.utils.parameters_to_vector(
                model.policy.parameters()).detach()
        if self.normalization is not None:
            set_normalization(venv, self.normalization)


def save_checkpoint(model, venv, out: Path) -> None:
    """Write the checkpoint files of the model and venv as they are now, each atomically."""
    atomic_save_model(model, out / CHECKPOINT)
    if getattr(model, "replay_buffer", None) is not None:
        save_replay_buffer(model.replay_buffer, out / REPLAY_BUFFER)
    save_normalization(venv, out / NORMALIZATION)


def load_checkpoint(model, venv, out: Path) -> None:
    """Load the checkpoint in ``out`` into a model and venv built from the run's
    configuration (:func:`load_parameters`, :func:`restore_normalization`,
    :func:`restore_replay_buffer`).

    Raises:
        TrainingError: for a missing, corrupt or mismatching checkpoint, or one that only
            pickles hold (an earlier usm-gym's).
    """
    pickled = [name for name in PICKLED_FILES if (out / name).exists()]
    if pickled:
        raise TrainingError(
            f"{out} holds {pickled}, pickles of an earlier usm-gym, which a resume does not "
            "unpickle (a crafted pickle runs code when read); start the run again in another "
            "folder, or resume it with the usm-gym version that wrote it"
        )
    path = out / CHECKPOINT
    if not path.exists():
        raise TrainingError(f"nothing to resume: {path} does not exist")
    load_parameters(model, path)
    if hasattr(venv, "obs_rms"):
        if not (out / NORMALIZATION).exists():
            raise TrainingError(f"checkpoint {path} has no {NORMALIZATION} beside it")
        restore_normalization(venv, out / NORMALIZATION)
    if getattr(model, "replay_buffer", None) is not None and (out / REPLAY_BUFFER).exists():
        restore_replay_buffer(model.replay_buffer, out / REPLAY_BUFFER)
