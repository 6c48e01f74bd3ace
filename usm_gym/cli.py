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
        help="MuJoCo's fluid forces, our stand-in for Vortex (default: on)",
    )
    cases.add_argument("--readme", default=None, help="README whose case block to rewrite")
    cases.set_defaults(handler=_cases)
    args = parser.parse_args(argv)
    return args.handler(args)


def _info(args: argparse.Namespace) -> int:
    from usm_gym import kinematics, mjcf
    from usm_gym.robot import load_robot

    robot = load_robot(restoring=not args.no_restoring)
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
    plots = not args.no_plots

    def progress(items):
        return tqdm(items, desc="cases", unit="case")

    results = run_cases(selected, hydrodynamics, snapshots=plots, progress=progress)
    written = write_report(results, out, plots, hydrodynamics)
    if readme is not None:
        update_readme(readme, out, results)
        written.append(readme)
    print((out / "cases.md").read_text())
    print("wrote " + ", ".join(str(path) for path in written))
    return 0


if __name__ == "__main__":
    sys.exit(main())
