"""The ``usm-gym`` command. Each subcommand imports what it needs when it runs."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

import numpy as np


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``usm-gym`` console script."""
    from usm_gym import __version__

    parser = argparse.ArgumentParser(
        prog="usm-gym",
        description="Underwater swimming manipulator benchmark (MuJoCo + Gymnasium).",
    )
    parser.add_argument("--version", action="version", version=f"usm-gym {__version__}")
    commands = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    info = commands.add_parser(
        "info",
        help="load the robot model and print a summary",
        description="Load the USM design model from the MJCF and print its mass, centres of mass "
        "and buoyancy and the generalized Jacobian at the twitch configuration (eq. 4.3).",
    )
    info.add_argument(
        "--no-restoring",
        action="store_true",
        help="the variant without restoring forces (every COM z = 0, thesis section 4.5)",
    )
    info.set_defaults(handler=_info)

    cases = commands.add_parser(
        "cases",
        help="rerun the thesis's simulation cases 0-8 and compare with its results",
        description="Simulate the thesis's cases 0-8 (chapter 4) in MuJoCo and write cases.json, "
        "cases.md (the comparison table) and figures to --out.",
    )
    cases.add_argument(
        "--cases", default=None, help="keys and ranges, e.g. 0,3,4-slow,5-8 (default: all)"
    )
    cases.add_argument(
        "--out", default="usm-gym-cases", help="output folder (default: %(default)s)"
    )
    cases.add_argument("--no-plots", action="store_true", help="skip the figures")
    cases.add_argument(
        "--hydrodynamics",
        choices=("on", "off"),
        default="on",
        help="the water's forces, our stand-in for Vortex (default: on)",
    )
    cases.add_argument(
        "--added-mass",
        choices=("on", "off"),
        default="on",
        help="the water's inertia (usm_gym.water); off: the thesis's rigid-body water "
        "(default: on; off without hydrodynamics)",
    )
    cases.add_argument("--readme", default=None, help="README whose case block to rewrite")
    cases.set_defaults(handler=_cases)

    train = commands.add_parser(
        "train",
        help="train a residual (or from-scratch) RL agent with Stable-Baselines3",
        description="Train an agent on a usm-gym env with the hyperparameters of "
        "agents/hyperparams/<algo>.yml (the rl-zoo3 files). Writes config.json, checkpoints "
        "(atomically), TensorBoard logs, periodic evaluations and the final model to --out.",
    )
    train.add_argument("--algo", default="ppo", help="ppo, sac or td3 (default: %(default)s)")
    train.add_argument(
        "--env", default="usm_gym/TrackResidual-v0", help="env id (default: %(default)s)"
    )
    train.add_argument("--timesteps", type=int, required=True, help="total environment steps")
    train.add_argument("--seed", type=int, default=0, help="seed (default: %(default)s)")
    train.add_argument("--out", required=True, help="run folder")
    train.add_argument("--resume", action="store_true", help="continue the run in --out")
    train.add_argument(
        "--env-kwargs", nargs="*", default=[], metavar="KEY=VALUE", help="gym.make kwargs"
    )
    train.add_argument(
        "--n-envs", type=int, default=0, help="parallel envs (default: the hyperparameter file's)"
    )
    train.add_argument(
        "--hyperparams",
        nargs="*",
        default=[],
        metavar="KEY=VALUE",
        help="override entries of agents/hyperparams/<algo>.yml",
    )
    train.add_argument(
        "--eval-every", type=int, default=50_000, help="steps between periodic evaluations"
    )
    train.add_argument(
        "--checkpoint-every", type=int, default=50_000, help="steps between checkpoints"
    )
    train.add_argument("--no-progress", action="store_true", help="no progress bar")
    train.set_defaults(handler=_train)

    evaluate = commands.add_parser(
        "evaluate",
        help="run policies and trained agents side by side on held-out episodes",
        description="Run classical policies and trained agents on the same seeded episodes of "
        "one condition; print a table (RMS and final position error, energy, return) and write "
        "it with figures to --out.",
    )
    evaluate.add_argument(
        "--agent", action="append", default=[], help="a run folder or a shipped agent's name"
    )
    evaluate.add_argument(
        "--policy", nargs="*", default=["reference"], help="reference and/or traditional"
    )
    evaluate.add_argument("--env", default="usm_gym/Track-v0", help="env id (default: %(default)s)")
    evaluate.add_argument(
        "--env-kwargs", nargs="*", default=[], metavar="KEY=VALUE", help="the condition"
    )
    evaluate.add_argument("--episodes", type=int, default=12, help="default: %(default)s")
    evaluate.add_argument("--seed", type=int, default=None, help="first seed (default: 20000)")
    evaluate.add_argument("--out", default=None, help="folder for the table and figures")
    evaluate.set_defaults(handler=_evaluate)
    args = parser.parse_args(argv)
    return args.handler(args)


def _info(args: argparse.Namespace) -> int:
    from usm_gym import kinematics, mjcf
    from usm_gym.robot import load_robot
    from usm_gym.water import DEFAULT_ADDED_MASS_COEFFICIENT, strip_theory_added_inertia

    robot = load_robot(restoring=not args.no_restoring)
    added_mass, _ = strip_theory_added_inertia(
        robot.hull_radii, robot.hull_lengths, DEFAULT_ADDED_MASS_COEFFICIENT, robot.water_density
    )
    q = mjcf.keyframe_joint_positions("twitch")
    twitch_deg = tuple(round(float(angle), 6) for angle in np.rad2deg(q))
    R_I0 = np.eye(3)
    vector = np.array2string
    print(f"USM design model ({'with' if robot.restoring else 'without'} restoring forces)")
    print(f"  links {robot.n_joints + 1}, joints {robot.n_joints}, thrusters {robot.n_thrusters}")
    print(f"  total mass      {robot.total_mass:.3f} kg")
    print(f"  length          {robot.length:.3f} m")
    print(
        f"  volume          {robot.volumes.sum() * 1e3:.1f} dm^3, "
        f"rho = {robot.water_density} kg/m^3"
    )
    print(
        f"  added mass      {added_mass.sum():.1f} kg lateral (strip theory, "
        f"C_a = {DEFAULT_ADDED_MASS_COEFFICIENT:g}; usm_gym.water)"
    )
    print(
        f"  joint limits    +-{np.rad2deg(robot.joint_upper.max()):.0f} deg, "
        f"max joint speed {robot.max_joint_speed} rad/s, max thrust {robot.max_thrust.max()} N"
    )
    print(f"\nAt the twitch configuration q0 = {twitch_deg} deg, base upright (R_I0 = I):")
    with np.printoptions(precision=4, suppress=True, sign=" "):
        print(f"  COM in F_0 [m]            {vector(kinematics.center_of_mass(robot, q))}")
        print(f"  COB in F_0 [m]            {vector(kinematics.center_of_buoyancy(robot, q))}")
        print(f"  restoring vector g [N, Nm] {vector(kinematics.restoring_forces(robot, q, R_I0))}")
        print(
            "  generalized Jacobian J* (rows v_x v_y v_z w_x w_y w_z in F_I, columns joints 1-8):"
        )
        for row in kinematics.generalized_jacobian(robot, q, R_I0):
            print(f"    {vector(row)}")
    return 0


def _cases(args: argparse.Namespace) -> int:
    from pathlib import Path

    try:
        from tqdm import tqdm
    except ImportError:
        print("usm-gym cases needs the plots extra: pip install 'usm-gym[plots]'", file=sys.stderr)
        return 2
    from baselines.case_report import check_output, update_readme, write_report
    from baselines.cases import run_cases, select_cases

    out = Path(args.out)
    readme = Path(args.readme) if args.readme else None
    try:  # every user error before the first simulation
        selected = select_cases(args.cases)
        check_output(out, readme)
    except ValueError as error:
        print(f"usm-gym cases: {error}", file=sys.stderr)
        return 2
    hydrodynamics = args.hydrodynamics == "on"
    added_mass = hydrodynamics and args.added_mass == "on"
    plots = not args.no_plots

    def progress(items):
        return tqdm(items, desc="cases", unit="case")

    results = run_cases(
        selected, hydrodynamics, snapshots=plots, progress=progress, added_mass=added_mass
    )
    written = write_report(results, out, plots, hydrodynamics, added_mass)
    if readme is not None:
        update_readme(readme, out, results)
        written.append(readme)
    print((out / "cases.md").read_text())
    print("wrote " + ", ".join(str(path) for path in written))
    return 0


def _train(args: argparse.Namespace) -> int:
    import time
    from pathlib import Path

    try:
        from agents.training import (
            TrainConfig,
            TrainingError,
            load_hyperparameters,
            parse_env_kwargs,
            train,
        )
    except ImportError as error:
        print(
            f"usm-gym train needs the rl extra ({error.name}): pip install 'usm-gym[rl]'",
            file=sys.stderr,
        )
        return 2
    try:
        overrides = parse_env_kwargs(args.hyperparams)
        hyperparameters = {**load_hyperparameters(args.algo), **overrides} if overrides else {}
        config = TrainConfig(
            algo=args.algo,
            env_id=args.env,
            timesteps=args.timesteps,
            seed=args.seed,
            n_envs=args.n_envs,
            env_kwargs=parse_env_kwargs(args.env_kwargs),
            hyperparameters=hyperparameters,
            eval_every=args.eval_every,
            checkpoint_every=args.checkpoint_every,
        )
        start = time.perf_counter()
        model = train(config, Path(args.out), resume=args.resume, progress=not args.no_progress)
    except TrainingError as error:
        print(f"usm-gym train: {error}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"interrupted: checkpoint written to {args.out}; continue with --resume")
        return 130
    print(f"wrote {model} in {time.perf_counter() - start:.0f} s")
    return 0


def _evaluate(args: argparse.Namespace) -> int:
    import json
    from pathlib import Path

    try:
        from tqdm import tqdm

        from agents.comparison import compare, results_table, write_figures
        from agents.training import HELD_OUT_SEED, TrainingError, parse_env_kwargs
    except ImportError as error:
        print(
            f"usm-gym evaluate needs the rl and plots extras ({error.name}): "
            "pip install 'usm-gym[rl,plots]'",
            file=sys.stderr,
        )
        return 2
    seed = HELD_OUT_SEED if args.seed is None else args.seed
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
        )
    except (ValueError, TrainingError) as error:
        print(f"usm-gym evaluate: {error}", file=sys.stderr)
        return 2
    table = results_table(results)
    print(table)
    if args.out:
        out = Path(args.out)
        out.mkdir(parents=True, exist_ok=True)
        (out / "evaluation.md").write_text(table + "\n")
        episodes = {result.label: result.episodes for result in results}
        record = {"env": args.env, "env_kwargs": kwargs, "seed": seed, "episodes": episodes}
        (out / "evaluation.json").write_text(json.dumps(record, indent=2) + "\n")
        written = write_figures(results, out)
        print("wrote " + ", ".join(str(path) for path in [out / "evaluation.md", *written]))
    return 0


if __name__ == "__main__":
    sys.exit(main())
