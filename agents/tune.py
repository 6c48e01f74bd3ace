"""Training sweeps on Ray Tune: ``usm-gym tune``, from one machine to a cluster.

Each trial is one :func:`agents.training.train` run (the code path of ``usm-gym train``, its own
run folder with ``config.json``, checkpoints, TensorBoard logs and periodic evaluations inside
the trial's folder) that reports every periodic evaluation to Tune; an early-stopping scheduler
(ASHA or median stopping) acts on that score. With no ``address`` Ray starts on this machine's
CPUs; with one (``auto``, ``ray://host:10001``) the same sweep fans out over a running cluster,
and trials write to ``out``, which the cluster's nodes must see (a shared folder, or an object
store URI such as ``s3://bucket/sweep``: Tune's own storage).

The search space (:mod:`agents.search_space`) is a YAML file with two optional sections,
``hyperparameters`` (keys of the algorithm's hyperparameter file) and ``env_kwargs`` (keys of
the env); each value is a constant or one of ``{grid: [...]}``, ``{choice: [...]}``,
``{uniform: [low, high]}``, ``{loguniform: [low, high]}``, ``{randint: [low, high]}``::

    hyperparameters:
      learning_rate: {loguniform: [1.0e-5, 1.0e-3]}
      n_steps: {grid: [1024, 2048]}
    env_kwargs:
      residual_scale: {uniform: [0.1, 0.5]}

Results: ``summary.md`` and ``summary.csv`` (trial, hyperparameters, seed, best validation RMS
and return, steps, wall time, status with the error of a crashed trial), ``scores.png`` (the
validation score against steps, per trial) and ``best.yml``, the best trial's hyperparameters
as a hyperparameter file (``usm-gym train --hyperparams-file``, rl-zoo3's ``--conf-file``).
"""

from __future__ import annotations

import csv
import dataclasses
import json
import math
import os
import socket
import sys
import time
from collections.abc import Mapping
from pathlib import Path
from urllib.parse import urlparse

from agents.search_space import check_space, edge_examples, param_space
from agents.training import (
    ALGORITHMS,
    TrainConfig,
    TrainingError,
    check_env_kwargs,
    load_hyperparameters,
)

METRICS = {"mean_return": "max", "mean_rms_error_m": "min"}
"""Periodic-evaluation scores a sweep can optimise, with their direction."""
SCHEDULERS = ("asha", "median", "none")
EXPERIMENT = "sweep"
"""The experiment's folder name inside ``out``."""


@dataclasses.dataclass(frozen=True)
class Sweep:
    """A sweep's settings (all checked by :meth:`checked` before Ray starts).

    Attributes:
        algo, env_id, timesteps: as ``usm-gym train``'s, for every trial.
        space: the search space (see the module docstring).
        samples: random samples per grid point (Tune's ``num_samples``).
        seeds: training seeds per configuration (a grid over 0..seeds-1).
        out: the storage folder (or URI) the trials write to.
        metric: a key of :data:`METRICS`.
        scheduler: "asha", "median" or "none".
        eval_every: steps between periodic evaluations (the scores the scheduler sees).
        cpus_per_trial: CPUs Ray reserves for each trial; a trial runs that many envs
            (:attr:`n_envs`).
        address: None (Ray on this machine) or a cluster address.
        allowed_imports: modules beyond usm-gym's own that a hyperparameter ``callback`` may
            import (``--allow-import``).
    """

    algo: str
    env_id: str
    timesteps: int
    space: dict
    samples: int = 1
    seeds: int = 1
    out: str = "runs/sweep"
    metric: str = "mean_return"
    scheduler: str = "asha"
    eval_every: int = 10_000
    cpus_per_trial: float = 1.0
    address: str | None = None
    allowed_imports: tuple[str, ...] = ()

    @property
    def n_envs(self) -> int:
        """Environments per trial: one per CPU the trial holds (subprocesses from two)."""
        return max(1, round(self.cpus_per_trial))

    def checked(self) -> Sweep:
        """The sweep with its space checked: every key known (the valid ones listed), every
        distribution well formed, one configuration of each trial built (its env and its
        hyperparameters) so that a bad value fails here, not in a trial.

        Raises:
            TrainingError: naming what is wrong.
        """
        if self.algo not in ALGORITHMS:
            raise TrainingError(f"unknown algorithm {self.algo!r}; valid: {list(ALGORITHMS)}")
        if self.metric not in METRICS:
            raise TrainingError(f"unknown metric {self.metric!r}; valid: {list(METRICS)}")
        if self.scheduler not in SCHEDULERS:
            raise TrainingError(f"unknown scheduler {self.scheduler!r}; valid: {list(SCHEDULERS)}")
        for name, minimum in (("samples", 1), ("seeds", 1), ("timesteps", 1), ("eval_every", 1)):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < minimum:
                raise TrainingError(f"{name} must be an integer >= {minimum}, got {value!r}")
        if self.eval_every > self.timesteps:
            raise TrainingError(
                f"eval_every ({self.eval_every}) must be at most timesteps ({self.timesteps}): "
                "the scheduler compares trials at their periodic evaluations"
            )
        cpus = os.cpu_count() or 1
        if isinstance(self.cpus_per_trial, bool) or not isinstance(
            self.cpus_per_trial, int | float
        ) or not 0 < self.cpus_per_trial < math.inf:
            raise TrainingError(f"cpus_per_trial must be a finite number > 0, "
                                f"got {self.cpus_per_trial!r}")
        if self.address is None and self.cpus_per_trial > cpus:
            raise TrainingError(f"cpus_per_trial ({self.cpus_per_trial}) is more than this "
                                f"machine's {cpus} CPUs: no trial could start")
        check_space(self.space)
        base = load_hyperparameters(self.algo, self.env_id)
        for example in edge_examples(self.space):
            config = trial_config(self, {**example, "seed": 0}, base)
            config.resolved(self.allowed_imports)
        for env_kwargs in {json.dumps(e.get("env_kwargs", {}), sort_keys=True): e["env_kwargs"]
                           for e in edge_examples(self.space)}.values():
            check_env_kwargs(self.env_id, {**config.env_kwargs, **env_kwargs})
        return self


def trial_config(sweep: Sweep, config: Mapping, base: dict) -> TrainConfig:
    """One trial's :class:`~agents.training.TrainConfig` from Tune's sampled ``config``."""
    return TrainConfig(
        algo=sweep.algo,
        env_id=sweep.env_id,
        timesteps=sweep.timesteps,
        seed=int(config["seed"]),
        n_envs=sweep.n_envs,
        env_kwargs=dict(config.get("env_kwargs", {})),
        hyperparameters={**base, **config.get("hyperparameters", {}), "n_envs": sweep.n_envs},
        eval_every=sweep.eval_every,
        checkpoint_every=sweep.eval_every,
    )


def run_sweep(sweep: Sweep, resume: bool = False):
    """Run (or resume) the sweep on Ray Tune and write the summary; returns Tune's results.

    Raises:
        TrainingError: for a bad sweep (before Ray starts), an unreachable ``address``, or
            ``resume`` without a sweep in ``out``.
    """
    sweep = sweep.checked()
    storage = _storage(sweep.out)
    experiment = f"{storage.rstrip('/')}/{EXPERIMENT}"
    if resume and "://" not in storage and not Path(experiment).is_dir():
        raise TrainingError(f"nothing to resume: {experiment} does not exist")
    _quiet_ray(local=sweep.address is None)
    _connect(sweep.address)
    from ray import tune
    from ray.tune.logger import CSVLoggerCallback, JsonLoggerCallback

    trainable = tune.with_resources(_trainable(sweep), {"cpu": sweep.cpus_per_trial})
    if resume:
        tuner = tune.Tuner.restore(experiment, trainable, resume_errored=True)
    else:
        tuner = tune.Tuner(
            trainable,
            param_space=param_space(sweep.space, sweep.seeds),
            tune_config=tune.TuneConfig(
                num_samples=sweep.samples, scheduler=_scheduler(sweep), reuse_actors=False
            ),
            run_config=tune.RunConfig(
                name=EXPERIMENT,
                storage_path=storage,
                failure_config=tune.FailureConfig(max_failures=0),
                checkpoint_config=tune.CheckpointConfig(num_to_keep=1),
                # Tune's progress.csv and result.json; each trial's TensorBoard logs are its
                # run folder's (SB3's), so Tune's own TensorBoard logger is left out
                callbacks=[CSVLoggerCallback(), JsonLoggerCallback()],
                verbose=1,
            ),
        )
    results = tuner.fit()
    if "://" not in storage:
        write_summary(summarize(results, sweep), Path(experiment).parent, sweep)
    return results


# --- results ---------------------------------------------------------------------------------
@dataclasses.dataclass(frozen=True)
class TrialSummary:
    """One trial's row of the summary."""

    trial: str
    hyperparameters: dict
    env_kwargs: dict
    seed: int
    best_rms: float | None
    best_return: float | None
    steps: int
    wall_seconds: float
    status: str
    scores: list[tuple[int, float]]


def summarize(results, sweep: Sweep) -> list[TrialSummary]:
    """A :class:`TrialSummary` per trial of Tune's ``ResultGrid``: finished, early-stopped (by
    the scheduler, before the budget) or crashed (with its error)."""
    rows = []
    for result in results:
        frame = result.metrics_dataframe
        history = [] if frame is None or frame.empty else frame.to_dict("records")
        rows.append(summarize_trial(result.path, result.config, history, result.error, sweep))
    return rows


def summarize_trial(
    path: str, config: Mapping, history: list[dict], error: Exception | None, sweep: Sweep
) -> TrialSummary:
    """A trial's row from its config, its reported evaluations and its error."""
    steps = int(history[-1]["timesteps"]) if history else 0
    if error is not None:
        status = f"error: {type(error).__name__}: {str(error).strip().splitlines()[-1]}"
    elif steps < sweep.timesteps:
        status = "early-stopped"
    else:
        status = "finished"
    rms = [record["mean_rms_error_m"] for record in history]
    returns = [record["mean_return"] for record in history]
    return TrialSummary(
        trial=Path(path).name,
        hyperparameters=dict(config.get("hyperparameters", {})),
        env_kwargs=dict(config.get("env_kwargs", {})),
        seed=int(config.get("seed", 0)),
        best_rms=min(rms) if rms else None,
        best_return=max(returns) if returns else None,
        steps=steps,
        wall_seconds=float(history[-1].get("time_total_s", 0.0)) if history else 0.0,
        status=status,
        scores=[(int(record["timesteps"]), float(record[sweep.metric])) for record in history],
    )


def best_trial(rows: list[TrialSummary], metric: str) -> TrialSummary | None:
    """The trial with the best validation score among those that reported one."""
    scored = [row for row in rows if row.best_return is not None]
    if not scored:
        return None
    if METRICS[metric] == "max":
        return max(scored, key=lambda row: row.best_return)
    return min(scored, key=lambda row: row.best_rms)


def write_summary(rows: list[TrialSummary], out: Path, sweep: Sweep) -> list[Path]:
    """``summary.md``, ``summary.csv``, ``scores.png`` and ``best.yml`` in ``out``."""
    import yaml

    keys = sorted({key for row in rows for key in row.hyperparameters})
    env_keys = sorted({key for row in rows for key in row.env_kwargs})
    header = ["trial", *keys, *env_keys, "seed", "best validation RMS [cm]",
              "best validation return", "steps", "wall time [s]", "status"]
    table = []
    for row in rows:
        rms = "" if row.best_rms is None else f"{row.best_rms * 100:.2f}"
        ret = "" if row.best_return is None else f"{row.best_return:.2f}"
        table.append([row.trial, *(row.hyperparameters.get(k, "") for k in keys),
                      *(row.env_kwargs.get(k, "") for k in env_keys), row.seed, rms, ret,
                      row.steps, f"{row.wall_seconds:.0f}", row.status])
    out.mkdir(parents=True, exist_ok=True)
    with open(out / "summary.csv", "w", newline="") as handle:
        csv.writer(handle).writerows([header, *table])
    lines = ["| " + " | ".join(header) + " |", "|" + " --- |" * len(header)]
    lines += ["| " + " | ".join(str(cell) for cell in cells) + " |" for cells in table]
    best = best_trial(rows, sweep.metric)
    written = [out / "summary.md", out / "summary.csv"]
    note = f"Sweep of {sweep.algo} on {sweep.env_id}, {sweep.timesteps} steps per trial."
    if best is not None:
        section = {**load_hyperparameters(sweep.algo, sweep.env_id), **best.hyperparameters}
        section.pop("n_timesteps", None)
        section["n_envs"] = sweep.n_envs  # as the trial ran
        comment = (
            f"# The best trial ({best.trial}, {sweep.metric}) of usm-gym tune; its env kwargs: "
            f"{json.dumps(best.env_kwargs)}\n"
        )
        (out / "best.yml").write_text(comment + yaml.safe_dump({sweep.env_id: section}))
        note += f" Best by {sweep.metric}: {best.trial} (hyperparameters in best.yml)."
        written.append(out / "best.yml")
    (out / "summary.md").write_text(note + "\n\n" + "\n".join(lines) + "\n")
    figure = _scores_figure(rows, out / "scores.png", sweep.metric)
    return written + ([figure] if figure else [])


def trial_label(row: TrialSummary, rows: list[TrialSummary]) -> str:
    """What tells ``row`` apart from the other trials: the sampled values that differ between
    them (``key=value``), its seed when the seeds differ, and its status."""
    def values(other: TrialSummary) -> dict:
        return {**other.hyperparameters, **other.env_kwargs, "seed": other.seed}

    own = values(row)
    varying = [key for key in own if any(values(other).get(key) != own[key] for other in rows)]
    sampled = ", ".join(f"{key}={own[key]:.3g}" if isinstance(own[key], float)
                        else f"{key}={own[key]}" for key in varying)
    return f"{sampled or row.trial} ({row.status})"


def _scores_figure(rows: list[TrialSummary], path: Path, metric: str) -> Path | None:
    try:
        import matplotlib
    except ImportError:
        return None
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    figure, axis = plt.subplots(figsize=(9, 4))
    for row in rows:
        if row.scores:
            steps, scores = zip(*row.scores, strict=True)
            axis.plot(steps, scores, "o-", ms=3, label=trial_label(row, rows))
    axis.set(xlabel="environment steps", ylabel=f"validation {metric}",
             title="periodic evaluation per trial")
    axis.legend(fontsize=6, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    figure.tight_layout()
    figure.savefig(path, dpi=110)
    plt.close(figure)
    return path


# --- pieces ----------------------------------------------------------------------------------
def _trainable(sweep: Sweep):
    """Tune's function trainable: one ``train`` run in the trial's folder, reporting each
    periodic evaluation with the run folder as Tune's checkpoint (kept in the storage path);
    a restored trial gets its folder back and resumes the run from its checkpoint."""
    base = load_hyperparameters(sweep.algo, sweep.env_id)

    def trial(config: dict) -> None:
        from ray import tune

        from agents.training import train

        run = Path(tune.get_context().get_trial_dir()) / "run"
        previous = tune.get_checkpoint()
        if previous is not None:  # a restored trial: its run folder as last reported
            previous.to_directory(str(run))
        started = time.perf_counter()

        def report(record: dict) -> None:
            # the run folder as Tune's checkpoint: persisted to the storage path, restored above
            checkpoint = tune.Checkpoint.from_directory(str(run))
            tune.report({**record, "wall_seconds": time.perf_counter() - started},
                        checkpoint=checkpoint)

        train(
            trial_config(sweep, config, base),
            run,
            resume=(run / "checkpoint.zip").exists(),
            progress=False,
            on_evaluation=report,
            allowed_imports=sweep.allowed_imports,
        )

    return trial


def _scheduler(sweep: Sweep):
    from ray.tune.schedulers import ASHAScheduler, MedianStoppingRule

    mode = METRICS[sweep.metric]
    if sweep.scheduler == "asha":
        return ASHAScheduler(time_attr="timesteps", metric=sweep.metric, mode=mode,
                             max_t=sweep.timesteps, grace_period=sweep.eval_every,
                             reduction_factor=2)
    if sweep.scheduler == "median":
        return MedianStoppingRule(time_attr="timesteps", metric=sweep.metric, mode=mode,
                                  grace_period=sweep.eval_every)
    return None


RAY_SETTINGS = {
    "TUNE_DISABLE_AUTO_CALLBACK_LOGGERS": "1",
    "TUNE_WARN_EXCESSIVE_EXPERIMENT_CHECKPOINT_SYNC_THRESHOLD_S": "0",
}
"""Environment settings of a sweep, where the user has not set them: Tune adds no logger
beyond the sweep's own (its TensorBoard logger would print a hint at Ray's session folder, not
the trials), and does not warn that a checkpoint at every evaluation of a short trial snapshots
its state often (that is what the sweep asks for)."""


def _quiet_ray(local: bool) -> None:
    """Apply :data:`RAY_SETTINGS` (a variable the user set is kept), before Ray is imported.
    A ``local`` cluster (started here) names the token authentication that Ray gives it by
    default, ``RAY_AUTH_MODE=token``, so that Ray does not warn that it chose it; only where Ray
    is not imported yet, as Ray reads the variable on import and its cluster must agree."""
    named = local and "ray" not in sys.modules
    settings = {**RAY_SETTINGS, **({"RAY_AUTH_MODE": "token"} if named else {})}
    for name, value in settings.items():
        os.environ.setdefault(name, value)


def _storage(out: str) -> str:
    """Tune's storage path: an object-store URI as it is, a local folder made absolute."""
    if "://" in out:
        return out
    return str(Path(out).resolve())


def _connect(address: str | None, timeout: float = 5.0) -> None:
    """Start Ray on this machine (no address) or join a cluster; an unreachable address fails
    within ``timeout`` seconds with one line."""
    import ray

    if address is not None and address.startswith("ray://"):
        parsed = urlparse(address)
        try:
            socket.create_connection((parsed.hostname, parsed.port or 10001), timeout).close()
        except OSError as error:
            raise TrainingError(f"cannot reach the Ray cluster at {address}: {error}") from None
    if ray.is_initialized():
        return
    if address is None:
        ray.init(num_cpus=os.cpu_count(), include_dashboard=False, log_to_driver=False)
        return
    try:
        ray.init(address=address, log_to_driver=False)
    except (ConnectionError, RuntimeError, ValueError) as error:
        raise TrainingError(f"cannot join the Ray cluster at {address}: {error}") from None


