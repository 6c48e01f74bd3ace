"""Median time of one call of the kinematics and controller hot paths.

Run: ``python benchmarks/timing.py``.
"""

from __future__ import annotations

import timeit

import numpy as np

from baselines import ReferencePolicy, TraditionalPolicy
from usm_gym import kinematics, mjcf
from usm_gym.envs import TrackEnv
from usm_gym.robot import load_robot


def median_microseconds(function, repeats: int = 200, number: int = 50) -> float:
    """Median over ``repeats`` batches of ``number`` calls, per call, in microseconds."""
    times = timeit.repeat(function, number=number, repeat=repeats)
    return 1e6 * float(np.median(times)) / number


def main() -> None:
    robot = load_robot()
    q = mjcf.keyframe_joint_positions("twitch")
    R_I0 = np.eye(3)
    env = TrackEnv()
    observation, _ = env.reset(seed=0)
    damping_phase = observation.copy()
    damping_phase[env.observation_structure["phase"]] = 1.0  # attitude damping on
    reference, traditional = ReferencePolicy(env), TraditionalPolicy(env)
    calls = {
        "forward_kinematics": lambda: kinematics.forward_kinematics(robot, q),
        "generalized_jacobian": lambda: kinematics.generalized_jacobian(robot, q, R_I0),
        "restoring_forces": lambda: kinematics.restoring_forces(robot, q, R_I0),
        "thrust_configuration_matrix": lambda: kinematics.thrust_configuration_matrix(robot, q),
        "ReferencePolicy.predict (tracking)": lambda: reference.predict(observation),
        "ReferencePolicy.predict (attitude damping on)": lambda: reference.predict(damping_phase),
        "TraditionalPolicy.predict": lambda: traditional.predict(observation),
    }
    print("| function | median time [us] |\n| --- | --- |")
    for name, call in calls.items():
        print(f"| `{name}` | {median_microseconds(call):.1f} |")


if __name__ == "__main__":
    main()
