"""The callbacks of a ``usm-gym train`` run (:func:`agents.training.train` builds them)."""

from __future__ import annotations

import json
import sys
from collections.abc import Callable
from pathlib import Path

import numpy as np
from stable_baselines3.common.callbacks import BaseCallback

from agents.checkpoints import (
    Snapshot,
    atomic_save_model,
    atomic_write_text,
    save_checkpoint,
    save_normalization,
)
from agents.run_config import read_evaluations


def next_multiple(done: int, every: int) -> int:
    """The first multiple of ``every`` after ``done`` steps: where a schedule that started at
    step 0 goes on after a resume."""
    return (done // every + 1) * every


class RolloutBoundary(BaseCallback):
    """The start of each rollout, where the model has learned from every step it counts:
    ``learned_steps`` holds that count, a checkpoint is written there once
    ``checkpoint_every`` steps have passed since the last, and for an on-policy algorithm
    (``snapshots``) a :class:`~agents.checkpoints.Snapshot` is kept there for an interrupt."""

    def __init__(self, out: Path, venv, checkpoint_every: int, snapshots: bool) -> None:
        super().__init__()
        self.out, self.venv = out, venv
        self.checkpoint_every, self.snapshots = checkpoint_every, snapshots
        self.snapshot: Snapshot | None = None
        self.learned_steps = 0

    def _on_training_start(self) -> None:
        self.next = next_multiple(self.num_timesteps, self.checkpoint_every)
        self.learned_steps = self.num_timesteps

    def _on_rollout_start(self) -> None:
        self.learned_steps = self.num_timesteps
        if self.snapshots:
            self.snapshot = Snapshot.take(self.model, self.venv)
        if self.num_timesteps >= self.next:
            save_checkpoint(self.model, self.venv, self.out)
            self.next = next_multiple(self.num_timesteps, self.checkpoint_every)

    def _on_step(self) -> bool:
        return True


class PeriodicEvaluation(BaseCallback):
    """Every ``eval_every`` steps, ``evaluate(model)`` (a dict of scores with
    ``mean_return``), logged to TensorBoard and ``evaluations.json`` with the step and
    ``learned_steps``; the best return's model goes to ``best_model.zip``."""

    def __init__(self, out: Path, eval_every: int, boundary: RolloutBoundary,
                 evaluate: Callable, venv, on_evaluation: Callable[[dict], None] | None) -> None:
        super().__init__()
        self.out, self.eval_every, self.boundary = out, eval_every, boundary
        self.evaluate, self.venv, self.on_evaluation = evaluate, venv, on_evaluation
        self.records = read_evaluations(out)
        self.best = max((r["mean_return"] for r in self.records), default=-np.inf)

    def _on_training_start(self) -> None:
        if self.eval_every:
            self.next = next_multiple(self.num_timesteps, self.eval_every)

    def _on_step(self) -> bool:
        if not self.eval_every or self.num_timesteps < self.next:
            return True
        self.next += self.eval_every
        record = {"timesteps": self.num_timesteps, "learned_steps": self.boundary.learned_steps,
                  **self.evaluate(self.model)}
        if record["learned_steps"] == 0:
            print(f"note: the evaluation at step {self.num_timesteps} ran the initial policy "
                  "(the first update ends the rollout under way); best_model.zip holds it "
                  "unless a later evaluation scores higher", file=sys.stderr)
        self.records.append(record)
        for key, value in record.items():
            self.logger.record(f"eval/{key}", value)
        atomic_write_text(self.out / "evaluations.json", json.dumps(self.records, indent=2) + "\n")
        if record["mean_return"] > self.best:  # the validation seeds' best so far
            self.best = record["mean_return"]
            atomic_save_model(self.model, self.out / "best_model.zip")
            save_normalization(self.venv, self.out / "best_normalization.npz")
        if self.on_evaluation is not None:
            self.on_evaluation(record)
        return True


class Progress(BaseCallback):
    """A tqdm bar over the run's whole budget ``total``: the steps done so far, the rate and
    the time left (SB3's own bar counts only this call's steps); a last rollout that runs past
    the budget (PPO's rollouts are whole) stretches the total."""

    def __init__(self, total: int) -> None:
        super().__init__()
        self.total = total

    def _on_training_start(self) -> None:
        from tqdm.auto import tqdm

        self.bar = tqdm(total=max(self.total, self.num_timesteps), initial=self.num_timesteps,
                        unit="step", smoothing=0.05)

    def _on_step(self) -> bool:
        if self.num_timesteps > self.bar.total:
            self.bar.total = self.num_timesteps
        self.bar.update(self.num_timesteps - self.bar.n)
        return True

    def _on_training_end(self) -> None:
        self.close()

    def close(self) -> None:
        """Close the bar (also after an interrupt, when training does not end)."""
        if getattr(self, "bar", None) is not None:
            self.bar.close()


class FinalLog(BaseCallback):
    """Write what the logger holds when training ends (the last update's ``train/*``
    scalars, which SB3 dumps only at the start of the next rollout)."""

    def _on_step(self) -> bool:
        return True

    def _on_training_end(self) -> None:
        self.logger.dump(self.num_timesteps)
