"""Controlled variations of the thesis cases that differ most from the thesis.

Run: ``python benchmarks/case_discrepancies.py [--out FILE.md]``. Each row changes one thing
against the case as ``usm-gym cases`` runs it and prints the case's metric, so that a difference
from the thesis can be traced to the model, the maneuver, the gains or the hydrodynamics.
"""

from __future__ import annotations

import argparse
import dataclasses
from pathlib import Path

import numpy as np

from baselines.cases import CASES, METRIC_UNITS, make_environment, make_policy
from baselines.evaluation import rollout, tracking_metrics
from baselines.policies import ReferencePolicy
from usm_gym import trajectories
from usm_gym.kinematics import forward_kinematics, free_floating_base_jacobian
from usm_gym.mjcf import keyframe_joint_positions
from usm_gym.robot import load_robot
from usm_gym.spatial import quat_to_matrix

TWITCH = keyframe_joint_positions("twitch")
CASE = {case.key: case for case in CASES}


def metric(case, env=None, policy=None, start_at_home=False) -> float:
    options = None
    if start_at_home:  # the thesis's start: home configuration, commanded to twitch at t = 0
        env = make_environment(case, trajectory=maneuver_from_the_twitch_pose(case))
        options = {"joint_pos": np.zeros(8), "servo_target": TWITCH}
    env = env or make_environment(case)
    policy = policy or make_policy(case, env)
    return tracking_metrics(rollout(policy, env, seed=0, options=options))[case.metric]


def maneuver_from_the_twitch_pose(case) -> trajectories.Trajectory:
    """The case's maneuver as offsets from the home pose's end-effector, so that it starts
    where the end-effector of the twitch configuration is (base at the origin, level)."""
    maneuver = trajectories.thesis_maneuver(case.speed_scale, case.size_scale)
    robot = load_robot(restoring=case.hydrostatics)
    shift = (
        forward_kinematics(robot, TWITCH).ee_position
        - forward_kinematics(robot, np.zeros(8)).ee_position
    )

    def shifted(t: float) -> trajectories.ReferencePoint:
        point = maneuver(t)
        return point._replace(position=point.position + shift)

    return trajectories.FunctionTrajectory(shifted, maneuver.start, maneuver.end)


def with_fluid(case, drag_scale: float = 1.0, lift: bool = True):
    """The case with MuJoCo's ellipsoid drag coefficients (blunt, slender, angular) scaled, and
    optionally without its Kutta and Magnus lift."""
    env = make_environment(case)
    coefficients = env.model.geom_fluid
    fluid = coefficients[:, 0] > 0.0  # geoms with the ellipsoid model
    coefficients[fluid, 1:4] *= drag_scale
    if not lift:
        coefficients[fluid, 4:6] = 0.0
    return env


def hydrostatic_base_rate(case) -> float:
    """RMS [rad/s] of the base's angular velocity less the reaction to the joint motion that
    zero momentum predicts (:func:`usm_gym.kinematics.free_floating_base_jacobian`): the part of
    the base's rotation that hydrostatics and hydrodynamics cause."""
    env = make_environment(case)
    policy = make_policy(case, env)
    observation, _ = env.reset(seed=0)
    policy.reset()
    structure, robot, rates = env.observation_structure, env.robot, []
    for _ in range(round(case.seconds / env.dt)):
        action, _ = policy.predict(observation)
        observation, _, _, _, _ = env.step(action)
        q = observation[structure["joint_pos"]].astype(np.float64)
        R_I0 = quat_to_matrix(observation[structure["base_quat"]].astype(np.float64))
        joint_rates = observation[structure["joint_vel"]].astype(np.float64)
        reaction = R_I0.T @ (free_floating_base_jacobian(robot, q, R_I0)[3:] @ joint_rates)
        rates.append(observation[structure["base_ang_vel"]] - reaction)
    return float(np.sqrt(np.mean(np.sum(np.square(rates), axis=1))))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--out", default=None, help="also write the table to this Markdown file")
    args = parser.parse_args()
    rows = []

    def add(key, change, value):
        case = CASE[key]
        name, unit, scale = METRIC_UNITS[case.metric]
        thesis = "-" if case.thesis_value is None else f"{case.thesis_value * scale:.2f} {unit}"
        rows.append(f"| {key} | {change} | {name} | {value * scale:.2f} {unit} | {thesis} |")

    for key in ("1", "4-slow", "4-fast"):
        case = CASE[key]
        add(key, "as run by usm-gym cases", metric(case))
        add(key, "hydrodynamics off", metric(case, make_environment(case, hydrodynamics=False)))
        add(
            key,
            "start at home, twitch at t = 0 (the thesis's start)",
            metric(case, start_at_home=True),
        )
        add(key, "fluid lift off (drag only)", metric(case, with_fluid(case, lift=False)))
        add(key, "added mass off", metric(case, make_environment(case, added_mass=False)))
    for key in ("7", "8"):
        case = CASE[key]
        add(key, "as run by usm-gym cases", metric(case))
        add(key, "hydrodynamics off", metric(case, make_environment(case, hydrodynamics=False)))
        for scale in (3.0, 10.0):
            add(key, f"fluid drag coefficients x {scale:g}", metric(case, with_fluid(case, scale)))
        add(key, "added mass off", metric(case, make_environment(case, added_mass=False)))
        hydrodynamic = dataclasses.replace(case, gjm="hydrodynamic")
        add(key, "hydrodynamic GJM", metric(hydrodynamic))
        env = make_environment(case)
        add(
            key,
            "plain damped least squares (no joint-limit weights)",
            metric(
                case, env, ReferencePolicy(env, attitude_damping=case.attitude_damping, ik="dls")
            ),
        )
        env = make_environment(case)
        add(
            key,
            "servo lag compensated",
            metric(
                case,
                env,
                ReferencePolicy(
                    env, attitude_damping=case.attitude_damping, servo_compensation=True
                ),
            ),
        )
        slow = dataclasses.replace(case, speed_scale=0.5, seconds=20.0)
        add(key, "the same path over 12 s instead of 6 s (20 s horizon)", metric(slow))
    table = "| case | change | metric | usm-gym | thesis |\n| --- | --- | --- | --- | --- |\n"
    table += "\n".join(rows) + "\n\n"
    table += "| case | RMS base rotation rate not caused by the arm [rad/s] |\n| --- | --- |\n"
    table += "".join(
        f"| {k} | {hydrostatic_base_rate(CASE[k]):.3f} |\n" for k in ("5", "6", "7", "8")
    )
    print(table)
    if args.out:
        Path(args.out).write_text(
            f"Written by `python benchmarks/case_discrepancies.py`.\n\n{table}"
        )


if __name__ == "__main__":
    main()
