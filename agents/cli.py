"""The ``usm-gym train``, ``evaluate`` and ``hyperparams`` subcommands (this layer's), added to
the command by :mod:`usm_gym.cli`. Every user error is one line on stderr and exit status 2;
an interrupted training writes its checkpoint and exits with 130."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

TRAIN_DEFAULTS = {
    "algo": "ppo",
    "env": "usm_gym/TrackResidual-v1",
    "seed": 0,
    "n_envs": None,
    "env_kwargs": [],
    "hyperparams": [],
    "eval_every": 50_000,
    "checkpoint_every": 50_000,
    "eval_episodes": 6,
}
"""``usm-gym train``'s defaults for a new run; ``--resume`` takes the saved run's instead."""

CONFIG_FIELDS = {
    "algo": "algo",
    "env": "env_id",
    "timesteps": "timesteps",
    "seed": "seed",
    "n_envs": "n_envs",
    "env_kwargs": "env_kwargs",
    "hyperparams": "hyperparameters",
    "eval_every": "eval_every",
    "checkpoint_every": "checkpoint_every",
    "eval_episodes": "eval_episodes",
}
"""Flag (argparse dest) -> :class:`~agents.training.TrainConfig` field."""


def add_commands(commands: argparse._SubParsersAction) -> None:
    """Add ``train``, ``evaluate`` and ``hyperparams`` to the ``usm-gym`` subcommands."""
    _add_train(commands)
    _add_evaluate(commands)
    _add_tune(commands)
    hyperparams = commands.add_parser(
        "hyperparams",
        help="print the path of a shipped hyperparameter file (for rl-zoo3's --conf-file)",
        description="Print where the installed agents/hyperparams/<algo>.yml lies, e.g. "
        'python -m rl_zoo3.train --conf-file "$(usm-gym hyperparams ppo)" ...',
    )
    hyperparams.add_argument("algo", help="ppo, sac, td3 or ars")
    hyperparams.set_defaults(handler=hyperparams_command)


def _add_train(commands: argparse._SubParsersAction) -> None:
    train = commands.add_parser(
        "train",
        help="train a residual (or from-scratch) RL agent with Stable-Baselines3",
        description="Train an agent on a usm-gym env with the hyperparameters of "
        "agents/hyperparams/<algo>.yml (the rl-zoo3 files). Writes config.json, checkpoints "
        "(atomically), TensorBoard logs, periodic evaluations and the final model to --out. "
        "--resume continues the run in --out from its config.json: give a new total "
        "--timesteps if you like; other flags may be left out.",
    )
    train.add_argument("--algo", default=None, help="ppo, sac, td3 or ars (default: ppo)")
    train.add_argument("--env", default=None, help="env id (default: usm_gym/TrackResidual-v1)")
    train.add_argument(
        "--timesteps", type=int, default=None, help="total environment steps (for a new run)"
    )
    train.add_argument("--seed", type=int, default=None, help="seed (default: 0)")
    train.add_argument("--out", required=True, help="run folder")
    train.add_argument("--resume", action="store_true", help="continue the run in --out")
    train.add_argument(
        "--env-kwargs", nargs="*", default=None, metavar="KEY=VALUE", help="gym.make kwargs"
    )
    train.add_argument(
        "--n-envs", type=int, default=None, help="parallel envs (default: the hyperparameters')"
    )
    train.add_argument(
        "--hyperparams",
        nargs="*",
        default=None,
        metavar="KEY=VALUE",
        help="override entries of agents/hyperparams/<algo>.yml",
    )
    train.add_argument(
        "--hyperparams-file",
        default=None,
        help="a hyperparameter file in rl-zoo3's format (e.g. a sweep's best.yml) instead of "
        "agents/hyperparams/<algo>.yml",
    )
    train.add_argument(
        "--eval-every", type=int, default=None, help="steps between periodic evaluations (50000)"
    )
    train.add_argument(
        "--checkpoint-every", type=int, default=None, help="steps between checkpoints (50000)"
    )
    train.add_argument(
        "--eval-episodes", type=int, default=None,
        help="episodes of each periodic evaluation, the first validation seeds from 10000 "
        "(6; at most 100); its best mean return picks best_model.zip",
    )
    train.add_argument("--no-progress", action="store_true", help="no progress bar")
    _add_allow_import(train)
    train.add_argument(
        "--torch-threads", type=int, default=1,
        help="torch's CPU threads (default: %(default)s; small networks train fastest on one, "
        "and several runs sharing a machine slow each other down tenfold with more)",
    )
    train.set_defaults(handler=train_command)


def _add_allow_import(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--allow-import", action="append", default=[], metavar="MODULE",
        help="let a hyperparameter callback import MODULE (and its submodules): importing runs "
        "the module's code, so only usm-gym's own (agents.*) are imported without it; "
        "repeatable",
    )


def _add_evaluate(commands: argparse._SubParsersAction) -> None:
    evaluate = commands.add_parser(
        "evaluate",
        help="run policies and trained agents side by side on held-out episodes",
        description="Run classical policies and trained agents on the same seeded episodes of "
        "one condition; print a table (RMS and final position error, energy, return; the env "
        "and kwargs of each row) and write it with figures to --out. An agent runs only on "
        "the task it was trained for.",
    )
    evaluate.add_argument(
        "--agent", action="append", default=[],
        help="a run folder or a shipped agent's name (NAME:zero-residual: its zero residual, "
        "the classical controller the residual sits on)",
    )
    evaluate.add_argument(
        "--checkpoint", default="best",
        help="a run folder's model: best (best_model.zip, the best periodic evaluation, as "
        "benchmarks/residual_seeds.py judges it; default) or final (model.zip)",
    )
    evaluate.add_argument(
        "--policy",
        nargs="*",
        default=["reference"],
        help="classical controllers by name: "
        + ", ".join(_policy_names())
        + " (default: reference)",
    )
    evaluate.add_argument("--env", default="usm_gym/Track-v1", help="env id (default: %(default)s)")
    evaluate.add_argument(
        "--env-kwargs", nargs="*", default=[], metavar="KEY=VALUE", help="the condition"
    )
    evaluate.add_argument("--episodes", type=int, default=12, help="default: %(default)s")
    evaluate.add_argument("--seed", type=int, default=None, help="first seed (default: 20000)")
    evaluate.add_argument("--out", default=None, help="folder for the table and figures")
    evaluate.set_defaults(handler=evaluate_command)


def _add_tune(commands: argparse._SubParsersAction) -> None:
    tune = commands.add_parser(
        "tune",
        help="a sweep of usm-gym train runs on Ray Tune (this machine or a cluster)",
        description="Run usm-gym train trials over a search space (YAML: hyperparameters and "
        "env_kwargs, constants or {grid|choice|uniform|loguniform|randint: ...}) on Ray Tune, "
        "with early stopping on the periodic evaluation; writes summary.md, summary.csv, "
        "scores.png and best.yml (for --hyperparams-file) to --out. Needs the ray extra.",
    )
    tune.add_argument("--algo", default="ppo", help="ppo, sac, td3 or ars (default: %(default)s)")
    tune.add_argument(
        "--env", default="usm_gym/TrackResidual-v1", help="env id (default: %(default)s)"
    )
    tune.add_argument("--space", required=True, help="the search space, a YAML file")
    tune.add_argument("--samples", type=int, default=1,
                      help="random samples per grid point (default: %(default)s)")
    tune.add_argument("--timesteps", type=int, required=True, help="steps per trial")
    tune.add_argument("--out", required=True, help="storage folder (or URI) of the sweep")
    tune.add_argument("--seeds", type=int, default=1,
                      help="training seeds per configuration (default: %(default)s)")
    tune.add_argument("--address", default=None, help="a Ray cluster: auto or ray://host:10001")
    tune.add_argument("--cpus-per-trial", type=float, default=1.0, help="default: %(default)s")
    tune.add_argument(
        "--eval-every", type=int, default=10_000,
        help="steps between the periodic evaluations the scheduler compares trials at (default: "
        "%(default)s, shorter than train's 50000 so that a sweep's short trials are compared "
        "several times)",
    )
    tune.add_argument(
        "--metric", default="mean_return",
        help="mean_return or mean_rms_error_m (validation; default: %(default)s)"
    )
    tune.add_argument("--scheduler", default="asha",
                      help="asha, median or none (default: %(default)s)")
    tune.add_argument("--resume", action="store_true", help="continue the sweep in --out")
    _add_allow_import(tune)
    tune.set_defaults(handler=tune_command)


def tune_command(args: argparse.Namespace) -> int:
    """``usm-gym tune``: the sweep and its search space checked before Ray starts."""
    import importlib.util

    try:
        from agents.pretrained import require_rl_extra

        require_rl_extra("usm-gym tune")
        if importlib.util.find_spec("ray") is None:
            raise ImportError("ray", name="ray")
        from agents.search_space import load_space
        from agents.training import TrainingError
        from agents.tune import Sweep, run_sweep
    except ImportError as error:
        return _missing_extra("tune", "ray", error)
    try:
        sweep = Sweep(
            algo=args.algo,
            env_id=args.env,
            timesteps=args.timesteps,
            space=load_space(Path(args.space)),
            samples=args.samples,
            seeds=args.seeds,
            out=args.out,
            metric=args.metric,
            scheduler=args.scheduler,
            eval_every=args.eval_every,
            cpus_per_trial=args.cpus_per_trial,
            address=args.address,
            allowed_imports=tuple(args.allow_import),
        )
        run_sweep(sweep, resume=args.resume)
    except TrainingError as error:
        print(f"usm-gym tune: {error}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"interrupted: continue with usm-gym tune --resume --out {args.out} ...",
              file=sys.stderr)
        return 130
    print(f"wrote {Path(args.out) / 'summary.md'}")
    print(f"the trials' TensorBoard logs: tensorboard --logdir {Path(args.out) / 'sweep'}")
    return 0


def _policy_names() -> list[str]:
    from baselines.policies import NAMED_POLICIES

    return list(NAMED_POLICIES)


def _missing_extra(command: str, extras: str, error: ImportError) -> int:
    print(
        f"usm-gym {command} needs the {extras} extra{'s' if ',' in extras else ''} ({error.name}): "
        f"pip install 'usm-gym[{extras}]'",
        file=sys.stderr,
    )
    return 2


def train_config(args: argparse.Namespace):
    """The :class:`~agents.training.TrainConfig` the flags ask for: a new run's from the flags
    and :data:`TRAIN_DEFAULTS`; with ``--resume`` the saved one, with the flags given applied
    (:func:`~agents.training.resume_config` refuses changes other than ``--timesteps``)."""
    from agents.training import (
        TrainConfig,
        TrainingError,
        load_hyperparameters,
        parse_env_kwargs,
        resume_config,
    )

    given = {dest: getattr(args, dest) for dest in CONFIG_FIELDS if getattr(args, dest) is not None}
    for dest in ("env_kwargs", "hyperparams"):
        if dest in given:
            given[dest] = parse_env_kwargs(given[dest])
    fields = {CONFIG_FIELDS[dest]: value for dest, value in given.items()}
    if args.resume:
        if args.hyperparams_file:
            raise TrainingError("--resume takes the saved hyperparameters, not --hyperparams-file")
        return resume_config(Path(args.out), fields, tuple(args.allow_import))
    if "timesteps" not in fields:
        raise TrainingError("--timesteps is required for a new run")
    values = {CONFIG_FIELDS[dest]: value for dest, value in TRAIN_DEFAULTS.items()}
    values.update(fields)
    values["env_kwargs"] = values["env_kwargs"] or {}
    overrides = values["hyperparameters"] or {}
    values["hyperparameters"] = {}
    if overrides or args.hyperparams_file:
        file = None if args.hyperparams_file is None else Path(args.hyperparams_file)
        base = load_hyperparameters(values["algo"], values["env_id"], file)
        values["hyperparameters"] = {**base, **overrides}
    return TrainConfig(**values)


def train_command(args: argparse.Namespace) -> int:
    """``usm-gym train``."""
    import time

    try:
        from agents.pretrained import require_rl_extra

        require_rl_extra("usm-gym train")
        from agents.training import TrainingError, train
    except ImportError as error:
        return _missing_extra("train", "rl", error)
    for flag, value in (("--torch-threads", args.torch_threads), ("--n-envs", args.n_envs)):
        if value is not None and value < 1:
            print(f"usm-gym train: {flag} must be >= 1, got {value}", file=sys.stderr)
            return 2
    import torch

    torch.set_num_threads(args.torch_threads)
    try:
        config = train_config(args)
        start = time.perf_counter()
        model = train(config, Path(args.out), resume=args.resume, progress=not args.no_progress,
                      allowed_imports=tuple(args.allow_import))
    except TrainingError as error:
        print(f"usm-gym train: {error}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(
            f"interrupted: checkpoint written to {args.out}; continue with "
            f"usm-gym train --resume --out {args.out}",
            file=sys.stderr,
        )
        return 130
    print(f"wrote {model} in {time.perf_counter() - start:.0f} s")
    print(evaluation_summary(Path(args.out)))
    return 0


def evaluation_summary(out: Path) -> str:
    """One line on a run's periodic evaluations: the last, and the best that
    ``best_model.zip`` holds (returns and RMS errors in cm on the validation seeds)."""
    from agents.run_config import read_evaluations

    records = read_evaluations(out)
    if not records:
        return "no periodic evaluation (--eval-every 0, or fewer steps than it)"
    last, best = records[-1], max(records, key=lambda record: record["mean_return"])

    def score(record: dict) -> str:
        return (f"return {record['mean_return']:.1f}, RMS {100 * record['mean_rms_error_m']:.2f} "
                f"cm at step {record['timesteps']}")

    return f"validation: last {score(last)}; best (best_model.zip) {score(best)}"


def evaluate_command(args: argparse.Namespace) -> int:
    """``usm-gym evaluate``: the arguments and ``--out`` are checked before any episode."""
    import json

    try:
        from agents.pretrained import require_rl_extra

        require_rl_extra("usm-gym evaluate")
        from tqdm import tqdm

        from agents.comparison import compare, results_table, write_figures
        from agents.training import HELD_OUT_SEED, TrainingError, parse_env_kwargs
    except ImportError as error:
        return _missing_extra("evaluate", "rl,plots", error)
    seed = HELD_OUT_SEED if args.seed is None else args.seed
    if seed < 0 or args.episodes < 1:
        print(f"usm-gym evaluate: --seed must be >= 0 and --episodes >= 1, got {seed} and "
              f"{args.episodes}", file=sys.stderr)
        return 2
    if not args.policy and not args.agent:
        print("usm-gym evaluate: nothing to evaluate: give --policy NAME ... or --agent",
              file=sys.stderr)
        return 2
    out = Path(args.out) if args.out else None
    if out is not None and out.exists() and not out.is_dir():
        print(f"usm-gym evaluate: --out {out} is a file, not a folder", file=sys.stderr)
        return 2
    try:
        kwargs = parse_env_kwargs(args.env_kwargs)
        results = compare(
            args.policy,
            args.agent,
            args.env,
            kwargs,
            args.episodes,
            seed,
            progress=lambda items: tqdm(items, desc="policies", unit="policy"),
            checkpoint=args.checkpoint,
        )
    except (ValueError, TypeError, TrainingError) as error:
        print(f"usm-gym evaluate: {error}", file=sys.stderr)
        return 2
    table = results_table(results)
    print(table)
    if out is not None:
        out.mkdir(parents=True, exist_ok=True)
        (out / "evaluation.md").write_text(table + "\n")
        rows = {
            result.label: {
                "env": result.env_id,
                "env_kwargs": result.env_kwargs,
                "episodes": result.episodes,
            }
            for result in results
        }
        record = {"env": args.env, "env_kwargs": kwargs, "seed": seed,
                  "checkpoint": args.checkpoint, "policies": rows}
        (out / "evaluation.json").write_text(json.dumps(record, indent=2, default=repr) + "\n")
        written = write_figures(results, out)
        files = [out / "evaluation.md", out / "evaluation.json", *written]
        print("wrote " + ", ".join(str(path) for path in files))
    return 0


def hyperparams_command(args: argparse.Namespace) -> int:
    """``usm-gym hyperparams ALGO``: the installed file's path."""
    from importlib import resources

    from agents.training import ALGORITHMS

    if args.algo not in ALGORITHMS:
        print(
            f"usm-gym hyperparams: unknown algorithm {args.algo!r}; valid: {list(ALGORITHMS)}",
            file=sys.stderr,
        )
        return 2
    print(resources.files("agents").joinpath("hyperparams", f"{args.algo}.yml"))
    return 0
