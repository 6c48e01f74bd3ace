"""The ``usm-gym`` command: ``info`` here; each higher layer owns its subcommands, which this
module reaches by name (:data:`COMMAND_MODULES`). Each subcommand imports what it needs when it
runs."""

from __future__ import annotations

import argparse
import importlib
import sys
from collections.abc import Sequence

import numpy as np

COMMAND_MODULES = ("baselines.cli", "agents.cli")
"""Modules with ``add_commands(subparsers)``: ``cases`` and ``controllers`` (baselines);
``train``, ``evaluate``, ``tune`` and ``hyperparams`` (agents)."""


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

    for module in COMMAND_MODULES:  # each layer adds its own subcommands
        importlib.import_module(module).add_commands(commands)
    args, unknown = parser.parse_known_args(argv)
    if unknown:  # the subcommand's usage, not the top level's
        commands.choices[args.command].error(f"unrecognized arguments: {' '.join(unknown)}")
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


if __name__ == "__main__":
    sys.exit(main())
