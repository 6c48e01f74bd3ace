"""Cost of the kinematics and controller hot paths, as ratios to MuJoCo measured in the same run.

Run: ``python benchmarks/timing.py [--rounds N]``. Absolute times swing by 2x on a shared VM,
so every figure is timed in interleaved rounds next to its anchor (one bare ``mj_step`` of the
Track model, or one Track ``env.step``) and the medians of the per-round ratios are printed
next to the goals of the speed issue (the batched ``predict`` against single calls with the same
observation). The default water's added mass makes an env step dearer, so the last column also
gives the ratio to an env step with ``added_mass=False``.
"""

from __future__ import annotations

import argparse
import copy
import timeit

import mujoco
import numpy as np

from baselines import (
    BaseRateTask,
    Controller,
    JointPart,
    ReferencePolicy,
    Stationkeeping,
    TraditionalPolicy,
)
from baselines.policies import make_named_policy
from usm_gym import kinematics, mjcf
from usm_gym.design_kinematics import DesignKinematics
from usm_gym.envs import TrackEnv


def microseconds(function, number: int) -> float:
    """Best of three batches of ``number`` calls, per call [us]."""
    return 1e6 * min(timeit.repeat(function, number=number, repeat=3)) / number


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--rounds", type=int, default=7, help="interleaved rounds (medians)")
    args = parser.parse_args()
    env = TrackEnv()
    observation, _ = env.reset(seed=0)
    rigid_water = TrackEnv(added_mass=False)
    rigid_water.reset(seed=0)
    robot, q, R_I0 = env.robot, mjcf.keyframe_joint_positions("twitch"), np.eye(3)
    damping = observation.copy()
    damping[env.observation_structure["phase"]] = 1.0  # attitude damping on
    batch = np.tile(damping, (8, 1))
    tracking, reference, batched = (ReferencePolicy(env) for _ in range(3))
    python_path = ReferencePolicy(env, compiled=False)
    traditional = TraditionalPolicy(env)
    stabilized = ReferencePolicy(env, stabilize=True)
    station = Controller(env, JointPart(base_rate=BaseRateTask()), Stationkeeping())
    hydro = make_named_policy("stable-hydro-no-thrusters", env)
    damped = make_named_policy("stable-hydro-damped-station", env)
    mass_center = make_named_policy("stable-hydro-damped-mass-center", env)
    quasi_static = make_named_policy("stable-hydro-quasi-static-mass-center", env)
    design = DesignKinematics(robot)
    data = copy.copy(env.data)

    def design_gjm():
        design.set_configuration(q)
        return design.generalized_jacobian(R_I0)

    def stepper(environment):
        def env_step():
            environment.step(np.zeros(15, dtype=np.float32))
            if environment._step_index >= 700:
                environment.reset(seed=0)

        return env_step

    anchors = {
        "mj_step": lambda: mujoco.mj_step(env.model, data),
        "env.step": stepper(env),
        "env.step, no added mass": stepper(rigid_water),
    }
    calls = {
        "generalized_jacobian, numpy": (lambda: kinematics.generalized_jacobian(robot, q, R_I0)),
        "generalized_jacobian, MuJoCo design model": design_gjm,
        "ReferencePolicy.predict, tracking": lambda: tracking.predict(observation),
        "ReferencePolicy.predict, attitude damping on": lambda: reference.predict(damping),
        "ReferencePolicy.predict, attitude damping on, kernels from Python (compiled=False)": (
            lambda: python_path.predict(damping)
        ),
        "ReferencePolicy.predict, 8 envs batched, per env": lambda: batched.predict(batch),
        "ReferencePolicy(stabilize=True).predict": lambda: stabilized.predict(observation),
        "TraditionalPolicy.predict": lambda: traditional.predict(observation),
        "GJM + base-rate task + stationkeeping .predict": lambda: station.predict(observation),
        "stable-hydro-no-thrusters .predict (hydrodynamic GJM)": (
            lambda: hydro.predict(observation)
        ),
        "stable-hydro-damped-station .predict (velocity damping, stationkeeping)": (
            lambda: damped.predict(observation)
        ),
        "stable-hydro-damped-mass-center .predict (mass-centre keeping)": (
            lambda: mass_center.predict(observation)
        ),
        "stable-hydro-quasi-static-mass-center .predict (quasi-static task, mass-centre keeping)": (
            lambda: quasi_static.predict(observation)
        ),
    }
    per_env = {"ReferencePolicy.predict, 8 envs batched, per env": 8}
    goals = {
        "generalized_jacobian, MuJoCo design model": ("mj_step", 2.5),
        "ReferencePolicy.predict, attitude damping on": ("env.step", 0.4),
        "ReferencePolicy(stabilize=True).predict": ("env.step", 0.4),
        "TraditionalPolicy.predict": ("env.step", 0.4),
        "GJM + base-rate task + stationkeeping .predict": ("env.step", 0.4),
        "stable-hydro-no-thrusters .predict (hydrodynamic GJM)": ("env.step", 0.4),
        "stable-hydro-damped-station .predict (velocity damping, stationkeeping)": (
            "env.step", 0.4
        ),
        "stable-hydro-damped-mass-center .predict (mass-centre keeping)": ("env.step", 0.4),
        "stable-hydro-quasi-static-mass-center .predict (quasi-static task, mass-centre keeping)": (
            "env.step", 0.4
        ),
    }
    single = "ReferencePolicy.predict, attitude damping on"
    rows: dict[str, list[tuple[float, ...]]] = {name: [] for name in calls}
    for _ in range(args.rounds):
        anchor_times = {name: microseconds(call, 300) for name, call in anchors.items()}
        for name, call in calls.items():
            time = microseconds(call, 300) / per_env.get(name, 1)
            rows[name].append((time, *(time / anchor_times[anchor] for anchor in anchors)))
    print(
        "| function | median time [us] | x one mj_step | x one Track env.step | "
        "x one env.step without added mass | goal |"
    )
    print("| --- | --- | --- | --- | --- | --- |")
    for name, values in rows.items():
        time, to_step, to_env, to_rigid = np.median(values, axis=0)
        anchor, limit = goals.get(name, (None, None))
        goal = "" if anchor is None else f"<= {limit} x one {anchor}"
        if name in per_env:
            ratio = np.median([a[0] / b[0] for a, b in zip(values, rows[single], strict=True)])
            goal = f"< one single call: {ratio:.2f} x"
        print(
            f"| `{name}` | {time:.1f} | {to_step:.2f} | {to_env:.2f} | {to_rigid:.2f} | {goal} |"
        )


if __name__ == "__main__":
    main()
