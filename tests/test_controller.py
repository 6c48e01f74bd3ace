"""Controllers composed from parts: the kernels (compiled and from Python) against the numpy
modules' oracle, for every composition; presets, state, copies and the compiled switch."""

import copy
import pickle

import numpy as np
import pytest
from conftest import random_configuration, random_rotation
from controller_oracle import OracleState, oracle_action

from baselines import (
    AttitudeDamping,
    BaseRateTask,
    Controller,
    EndEffectorFix,
    EndEffectorTask,
    JointCentering,
    JointLimitKeeping,
    JointPart,
    JointSolver,
    MassCenterKeeping,
    NoThrusters,
    ReferencePolicy,
    Stationkeeping,
    TraditionalPolicy,
    compiled_ik,
)
from baselines.attitude import mass_center_keeping
from baselines.compiled_controller import CompiledStep
from baselines.estimation import complementary_position, fused_end_effector_fix
from usm_gym import mujoco_c
from usm_gym.envs import PoseTrackEnv, TrackEnv
from usm_gym.kinematics import center_of_mass, forward_kinematics
from usm_gym.spatial import matrix_to_quat, quat_to_matrix, rotation_from_vector


def observations(env, rng: np.random.Generator, n: int) -> np.ndarray:
    """n observations spread over the state space: random joint positions (one next to a
    limit), orientations, velocities, base positions, references, and the phase before or after
    the reference ends."""
    structure = env.observation_structure
    first, _ = env.reset(seed=int(rng.integers(1 << 16)))
    batch = np.repeat(first[None].astype(np.float64), n, axis=0)
    for row in batch:
        row[structure["joint_pos"]] = random_configuration(env.robot, rng)
        for name in ("base_quat", "ee_quat", "ref_quat"):
            if name in structure:
                row[structure[name]] = matrix_to_quat(rotation_from_vector(rng.normal(0, 1, 3)))
        for name in ("base_lin_vel", "base_ang_vel", "ee_twist", "ref_vel", "ref_ang_vel"):
            if name in structure:
                part = structure[name]
                row[part] = rng.normal(0.0, 0.2, part.stop - part.start)
        row[structure["base_pos"]] += rng.normal(0.0, 0.1, 3)
        row[structure["ref_pos"]] = row[structure["ee_pos"]] + rng.normal(0.0, 0.05, 3)
        row[structure["phase"]] = rng.choice([0.3, 1.0])
    batch[0, structure["joint_pos"]] = env.robot.joint_upper - 1e-3  # next to a limit
    return batch


GJM = EndEffectorTask()
COMPOSITIONS = [
    ("thesis", TrackEnv, JointPart(), AttitudeDamping()),
    ("pose", PoseTrackEnv, JointPart(), AttitudeDamping()),
    ("no feedback", TrackEnv, JointPart(GJM._replace(feedback="none")), NoThrusters()),
    ("velocity 6-DOF", PoseTrackEnv, JointPart(GJM._replace(feedback="velocity")),
     AttitudeDamping(after_reference=False)),
    ("stabilized", TrackEnv, JointPart(base_rate=BaseRateTask()), AttitudeDamping()),
    ("stabilized 6-DOF (9 x 8)", PoseTrackEnv, JointPart(base_rate=BaseRateTask(0.3, 2.0)),
     NoThrusters()),
    ("GJM + stationkeeping", TrackEnv, JointPart(base_rate=BaseRateTask()), Stationkeeping()),
    ("GJM + stationkeeping with integral", TrackEnv, JointPart(),
     Stationkeeping(50.0, 100.0, 25.0, ki=40.0, integral_limit=0.002, restoring=0.5)),
    ("fixed base + attitude", TrackEnv,
     JointPart(GJM._replace(jacobian="fixed_base"), solver=JointSolver("dls")),
     AttitudeDamping()),
    ("equilibrium-aware", TrackEnv, JointPart(GJM._replace(jacobian="equilibrium", blend=0.7),
     base_rate=BaseRateTask()), NoThrusters()),
    ("dls", TrackEnv, JointPart(solver=JointSolver("dls")), NoThrusters()),
    ("dls 9 x 8", PoseTrackEnv,
     JointPart(base_rate=BaseRateTask(), solver=JointSolver("dls")), NoThrusters()),
    ("weighted pseudoinverse", TrackEnv, JointPart(solver=JointSolver("weighted_pseudoinverse")),
     NoThrusters()),
    ("numerical filtering", TrackEnv, JointPart(solver=JointSolver("numerical_filtering")),
     NoThrusters()),
    ("servo compensation", TrackEnv, JointPart(servo_compensation=True),
     Stationkeeping(50, 100, 25)),
    ("lambda_min 0", TrackEnv, JointPart(solver=JointSolver(lambda_min=0.0)), NoThrusters()),
    ("hydrodynamic GJM, stabilised, K = 6", TrackEnv,
     JointPart(GJM._replace(position_gain=6.0), base_rate=BaseRateTask()), NoThrusters()),
    ("hydrodynamic GJM + stationkeeping share", TrackEnv, JointPart(base_rate=BaseRateTask()),
     Stationkeeping(50.0, 100.0, 50.0, ki=15.0, restoring=0.5)),
    ("CLIK with velocity damping", TrackEnv,
     JointPart(GJM._replace(position_gain=6.0, velocity_gain=2.0), base_rate=BaseRateTask()),
     NoThrusters()),
    ("CLIK with velocity damping 6-DOF", PoseTrackEnv,
     JointPart(GJM._replace(velocity_gain=1.5)), AttitudeDamping()),
    ("quasi-static secondary task", TrackEnv,
     JointPart(GJM._replace(quasi_static_weight=0.3, velocity_gain=2.0),
               base_rate=BaseRateTask()), NoThrusters()),
    ("mass-centre keeping", TrackEnv, JointPart(base_rate=BaseRateTask()),
     MassCenterKeeping(100.0, 60.0, ki=20.0, integral_limit=0.002, rate_kd=10.0)),
    ("hydrodynamic GJM + mass-centre keeping", PoseTrackEnv,
     JointPart(GJM._replace(velocity_gain=2.0)), MassCenterKeeping(50.0, 40.0, ki=5.0)),
    ("mass-centre keeping with the reach push", TrackEnv, JointPart(base_rate=BaseRateTask()),
     MassCenterKeeping(100.0, 60.0, ki=5.0, rate_kd=30.0, reach_kp=1000.0,
                       reach_time_constant=0.5)),
    ("mass-centre keeping with the attitude hold", TrackEnv,
     JointPart(base_rate=BaseRateTask()),
     MassCenterKeeping(100.0, 60.0, ki=5.0, rate_kd=30.0, reach_kp=1000.0, ko=200.0)),
    ("the hold after the reference, the water share leaking", TrackEnv,
     JointPart(base_rate=BaseRateTask(), centering=JointCentering(1.0, True, ramp=0.05)),
     MassCenterKeeping(100.0, 60.0, ki=5.0, rate_kd=30.0, reach_kp=1000.0, ko=200.0,
                       water_leak=2.0, attitude_after_reference=True, attitude_ramp=0.05)),
    ("joint centering", TrackEnv,
     JointPart(base_rate=BaseRateTask(), centering=JointCentering(0.5)), NoThrusters()),
    ("joint centering with the quasi-static task", TrackEnv,
     JointPart(GJM._replace(quasi_static_weight=0.3), centering=JointCentering(2.0)),
     AttitudeDamping()),
    ("joint centering, pose task", PoseTrackEnv, JointPart(centering=JointCentering(1.0)),
     AttitudeDamping()),
    ("joint limits the solver keeps", TrackEnv,
     JointPart(base_rate=BaseRateTask(), centering=JointCentering(1.0),
               limits=JointLimitKeeping(0.25)), NoThrusters()),
    ("joint limits the solver keeps, pose task", PoseTrackEnv,
     JointPart(limits=JointLimitKeeping(0.1)), AttitudeDamping()),
    ("fused end-effector fix", TrackEnv,
     JointPart(GJM._replace(position_gain=6.0, velocity_gain=2.0), base_rate=BaseRateTask()),
     NoThrusters()),
    ("fused fix with the reach push, 6-DOF", PoseTrackEnv,
     JointPart(), MassCenterKeeping(100.0, 60.0, ki=5.0, rate_kd=30.0, reach_kp=1000.0,
                       reach_time_constant=0.5)),
]
CONTROLLER_KWARGS = {
    "hydrodynamic GJM, stabilised, K = 6": {"gjm": "hydrodynamic"},
    "hydrodynamic GJM + stationkeeping share": {"gjm": "hydrodynamic"},
    "hydrodynamic GJM + mass-centre keeping": {"gjm": "hydrodynamic"},
    "quasi-static secondary task": {"gjm": "hydrodynamic"},
    "fused end-effector fix": {"estimator": EndEffectorFix(0.6)},
    "fused fix with the reach push, 6-DOF": {"estimator": EndEffectorFix(0.3)},
}
"""Controller settings beyond the joint and thruster parts (the estimator part, the design
model's GJM)."""
TOLERANCES = {"lambda_min 0": 1e-6}
"""Without the damping floor the normal matrix J^T J + D has a condition number up to about 1e8
(the reason the floor exists, baselines.ik), so two correct solvers differ at 1e-8 there."""


@pytest.mark.parametrize(("name", "env_class", "joints", "thrusters"), COMPOSITIONS,
                         ids=[c[0] for c in COMPOSITIONS])
def test_every_composition_equals_the_numpy_oracle_compiled_and_from_python(
    name, env_class, joints, thrusters, rng
):
    """Six environments over twelve steps with episode starts on the way: the compiled step, the
    kernels from Python and the numpy modules agree (float64 actions), and the episode state
    (attitude switch, joint-limit history, base setpoint, servo setpoint) evolves the same."""
    env = env_class()
    settings = CONTROLLER_KWARGS.get(name, {})
    compiled = Controller(env, joints, thrusters, **settings)
    python = Controller(env, joints, thrusters, compiled=False, **settings)
    assert compiled.is_compiled and not python.is_compiled
    states = [OracleState() for _ in range(6)]
    joint_part, robot = env.observation_structure["joint_pos"], env.robot
    starts, q, base = None, observations(env, rng, 6)[:, joint_part], None
    for step in range(12):
        batch = observations(env, rng, 6)
        if step:  # the base and joints drift, so that the stored setpoints and history matter
            batch[:, env.observation_structure["base_pos"]] = base + rng.normal(0, 0.01, (6, 3))
        base = batch[:, env.observation_structure["base_pos"]].copy()
        q = np.clip(q + rng.normal(0, 0.02, q.shape), robot.joint_lower + 1e-4,
                    robot.joint_upper - 1e-4)
        batch[:, joint_part] = q
        for index in [] if starts is None else starts:
            states[index] = OracleState()
        expected = np.array([oracle_action(python, row, states[i]) for i, row in enumerate(batch)])
        actual = compiled._batch_actions(batch, starts)
        from_python = python._batch_actions(batch, starts)
        tolerance = TOLERANCES.get(name, 1e-9) * max(1.0, np.abs(expected).max())
        np.testing.assert_allclose(actual, expected, rtol=0, atol=tolerance)
        np.testing.assert_allclose(from_python, expected, rtol=0, atol=tolerance)
        assert np.abs(expected).max() > 0.05  # the step does something
        starts = np.array([1, 4]) if step % 5 == 4 else None


def test_the_presets_are_their_parts():
    env = TrackEnv()
    reference, traditional = ReferencePolicy(env), TraditionalPolicy(env)
    assert reference.joints == JointPart() and reference.thrusters == AttitudeDamping()
    assert ReferencePolicy(env, stabilize=True, attitude_damping=False).joints.base_rate == (
        BaseRateTask(0.1, 1.0)
    )
    assert traditional.joints.task.jacobian == "fixed_base"
    assert traditional.joints.solver.method == "dls"
    assert traditional.thrusters == Stationkeeping(200.0, 400.0, 50.0)
    observation, _ = env.reset(seed=3)
    np.testing.assert_array_equal(
        reference.predict(observation)[0], Controller(env).predict(observation)[0]
    )


def test_the_9_by_8_objective_gets_its_own_smallest_singular_value(rng):
    """A 6-DOF task with the base-rate task stacks 9 rows over 8 joints: the damping reads the
    objective's smallest singular value, not zero (which always gave lambda_max)."""
    for shape in ((9, 8), (3, 8), (6, 8)):
        J = rng.normal(size=shape)
        expected = np.linalg.svd(J, compute_uv=False)[-1]
        assert compiled_ik.smallest_singular_value(J) == pytest.approx(expected, rel=1e-9)
    tall = rng.normal(size=(9, 8))
    t_dot = rng.normal(size=9)
    smallest = compiled_ik.smallest_singular_value(tall)
    assert compiled_ik.adaptive_damping(smallest, 0.02, 0.05) < 0.05**2
    from baselines import ik

    np.testing.assert_allclose(
        compiled_ik.damped_least_squares(tall, t_dot, 0.02, 0.05),
        ik.damped_least_squares(tall, t_dot, 0.02, 0.05),
        atol=1e-10,
    )


def test_the_attitude_wrench_and_allocation_equal_the_numpy_modules(robot, rng):
    """attitude_wrench and the compiled allocate_thrust against the equilibrium,
    restoring-moment, PD and allocation modules, over random states; the straight robot (q = 0,
    whose roll the thrusters cannot reach) exercises the allocation's filtered direction."""
    from baselines.allocation import allocate_thrust
    from baselines.attitude import attitude_pd
    from baselines.compiled_attitude import attitude_wrench
    from baselines.hydrostatics import equilibrium_from_centers
    from baselines.thrusters import allocate_thrust as compiled_allocate_thrust

    controller = Controller(TrackEnv(), compiled=False)
    plant, allocation = controller.plant, controller.allocation
    design = controller.design
    filtered = 0
    for trial in range(30):
        q = np.zeros(8) if trial == 0 else random_configuration(robot, rng)
        R_I0, omega = random_rotation(rng), rng.normal(0.0, 0.3, 3)
        design.set_configuration(q)
        com, cob = design.mass_and_buoyancy_centers()
        B = design.thrust_configuration_matrix()
        filtered += np.linalg.svd(B, compute_uv=False)[-1] < 0.05
        setpoint = equilibrium_from_centers(com, cob, R_I0)
        moment = attitude_pd(R_I0, setpoint, omega, 100.0, 20.0, design.restoring_forces(R_I0)[3:])
        wrench = attitude_wrench(R_I0, omega, com, cob, 100.0, 20.0, plant.weight, plant.buoyancy)
        np.testing.assert_allclose(wrench, np.concatenate([np.zeros(3), moment]), atol=1e-10)
        out = np.zeros(7)
        compiled_allocate_thrust(np.ascontiguousarray(B), wrench, allocation, out)
        expected = allocate_thrust(B, wrench, robot.max_thrust) / robot.max_thrust
        np.testing.assert_allclose(out, expected, atol=1e-10)
    assert filtered >= 1


def test_stationkeeping_holds_the_first_pose_until_reset(rng):
    env = TrackEnv()
    controller = Controller(env, thrusters=Stationkeeping())
    batch = observations(env, rng, 1)
    first = controller.predict(batch[0])[0][8:]
    moved = batch[0].copy()
    moved[env.observation_structure["base_pos"]] += [0.2, 0.0, 0.0]
    pushed = controller.predict(moved)[0][8:]
    assert np.abs(pushed - first).max() > 0.01  # it pushes back toward the first pose
    controller.reset()  # the moved pose is the new setpoint
    np.testing.assert_allclose(controller.predict(moved)[0][8:], first, atol=1e-6)


def test_reset_forgets_the_attitude_damping_switch(rng):
    env = TrackEnv()
    policy = ReferencePolicy(env)
    observation = observations(env, rng, 1)[0]
    phase = env.observation_structure["phase"]
    observation[phase] = 1.0
    assert np.abs(policy.predict(observation)[0][8:]).max() > 0.0  # thrusters on
    observation[phase] = 0.3
    assert np.abs(policy.predict(observation)[0][8:]).max() > 0.0  # and they stay on
    policy.reset()
    np.testing.assert_array_equal(policy.predict(observation)[0][8:], 0.0)


def test_the_exact_action_is_predict_before_its_float32_rounding(rng):
    env = TrackEnv()
    policy = ReferencePolicy(env, stabilize=True, thrusters="stationkeeping")
    for observation in observations(env, rng, 3):
        policy.reset()
        exact = policy.exact_action(observation.astype(np.float64))
        policy.reset()
        rounded, _ = policy.predict(observation)
        assert exact.dtype == np.float64
        np.testing.assert_array_equal(exact.astype(np.float32), rounded)
        assert np.abs(exact).max() > 1e-3  # the controller acts


def test_batched_predict_equals_one_predict_per_environment(rng):
    env = TrackEnv()
    batched, single = ReferencePolicy(env), [ReferencePolicy(env) for _ in range(4)]
    for _ in range(5):
        batch = observations(env, rng, 4)
        actions, _ = batched.predict(batch)
        for index, policy in enumerate(single):
            np.testing.assert_array_equal(actions[index], policy.predict(batch[index])[0])


def test_compiled_true_refuses_what_it_cannot_compile_and_auto_falls_back(monkeypatch):
    env = TrackEnv()
    with pytest.raises(ValueError, match="kinematics='mujoco'.*compiled='auto'"):
        ReferencePolicy(env, kinematics="numpy")
    assert not ReferencePolicy(env, kinematics="numpy", compiled="auto").is_compiled
    monkeypatch.setattr(mujoco_c, "c_functions", lambda: None)
    with pytest.raises(ValueError, match="C library was not found"):
        ReferencePolicy(env)
    fallback = TraditionalPolicy(env, compiled="auto")
    observation, _ = env.reset(seed=0)
    assert not fallback.is_compiled and np.isfinite(fallback.predict(observation)[0]).all()
    with pytest.raises(ValueError, match="compiled must be True or False"):
        ReferencePolicy(env, compiled="yes")


@pytest.mark.parametrize(
    ("joints", "thrusters", "match"),
    [
        (JointPart(GJM._replace(jacobian="cartesian")), NoThrusters(), "unknown jacobian"),
        (JointPart(solver=JointSolver("jacobian_transpose")), NoThrusters(), "unknown ik"),
        (JointPart(base_rate=(0.1, 1.0)), NoThrusters(), "must be a BaseRateTask"),
        (JointPart(centering=0.5), NoThrusters(), "must be a JointCentering"),
        (JointPart(centering=JointCentering(-1.0)), NoThrusters(), "centering_gain"),
        (JointPart(limits=0.02), NoThrusters(), "must be a JointLimitKeeping"),
        (JointPart(limits=JointLimitKeeping(0.3)), NoThrusters(), "limit_margin must be"),
        (JointPart(), MassCenterKeeping(ko=np.inf), "ko must be finite"),
        (JointPart(), MassCenterKeeping(water_leak=1e3), "water_leak must be below"),
        (JointPart(), MassCenterKeeping(attitude_after_reference="yes"),
         "attitude_after_reference"),
        (JointPart(), MassCenterKeeping(attitude_ramp=5.0), "attitude_ramp needs"),
        (JointPart(centering=JointCentering(1.0, after_reference=1)), NoThrusters(),
         "after_reference"),
        (JointPart(centering=JointCentering(1.0, ramp=10.0)), NoThrusters(),
         "centering_ramp needs after_reference"),
        (JointPart(), "attitude", "thrusters must be one of .*NoThrusters"),
        (JointPart(), Stationkeeping(kp=np.nan), "kp must be finite"),
        ("gjm", NoThrusters(), "joints must be a JointPart"),
    ],
)
def test_bad_parts_are_refused(joints, thrusters, match):
    with pytest.raises(ValueError, match=match):
        Controller(TrackEnv(), joints, thrusters)


@pytest.mark.parametrize("clone", ["deepcopy", "pickle"])
def test_a_copied_controller_rebuilds_its_compiled_step_and_keeps_its_episode_state(clone, rng):
    """The compiled step holds addresses into its own MjData, so a copy builds its own; the copy
    acts like the original from the copied episode state on, and neither disturbs the other."""
    env = TrackEnv()
    original = Controller(env, JointPart(base_rate=BaseRateTask()), Stationkeeping())
    batch = observations(env, rng, 3)
    original.predict(batch)  # setpoints stored
    if clone == "deepcopy":
        copied = copy.deepcopy(original)
    else:
        copied = pickle.loads(pickle.dumps(original))
    assert copied.is_compiled
    for _ in range(5):
        batch[:, env.observation_structure["joint_pos"]] += rng.normal(0, 0.01, (3, 8))
        expected, _ = original.predict(batch)
        np.testing.assert_array_equal(copied.predict(batch)[0], expected)
        assert np.abs(expected[:, 8:]).max() > 0.0
    with pytest.raises(TypeError, match="copy or pickle the controller"):
        copy.deepcopy(CompiledStep(original))


def _held_base_offset(thrusters, seconds: float = 20.0) -> np.ndarray:
    """The base's final displacement [m] from its start, in F_I, under a constant 20 N push
    along F_I's x, the end-effector reference at rest."""
    env = TrackEnv(trajectory=lambda t: (np.zeros(3), np.zeros(3)), episode_seconds=seconds)
    base = env.model.body("link0").id
    env.add_physics_step_hook(lambda model, data: data.xfrc_applied.__setitem__(
        (base, slice(0, 3)), [20.0, 0.0, 0.0]))  # F_I's x is the world's x
    controller = Controller(env, JointPart(), thrusters)
    observation, info = env.reset(seed=0)
    start = info["base_position"].copy()
    truncated = False
    while not truncated:
        action, _ = controller.predict(observation)
        observation, _, terminated, truncated, info = env.step(action)
        assert not terminated
    return info["base_position"] - start


def test_stationkeeping_s_integral_removes_the_steady_offset_of_a_constant_push():
    """PD alone settles where the spring balances the push (F / K_p = 0.1 m with drag adding
    nothing at rest); the integral term brings the base back to its start. (The gains keep
    the loop m s^3 + K_d s^2 + K_p s + K_i stable for the robot with its added mass, about
    160 kg: K_d K_p / m > K_i.)"""
    pd = _held_base_offset(Stationkeeping(200.0, 400.0, 150.0), seconds=30.0)
    pid = _held_base_offset(
        Stationkeeping(200.0, 400.0, 150.0, ki=60.0, integral_limit=1.0), seconds=30.0
    )
    assert pd[0] == pytest.approx(20.0 / 200.0, rel=0.15)
    assert abs(pid[0]) < 0.005 and np.abs(pid).max() < 0.01


def test_stationkeeping_scaled_by_c_commands_c_times_the_thrust(rng):
    """Every gain and the restoring share times c: c times the thrust of the unscaled
    stationkeeping (the allocation is linear), as long as no thruster saturates; the
    frontier's constant blends (``benchmarks/frontier.py`` THRUST_SHARES) rest on this."""
    env = TrackEnv(trajectory="random")
    full = Stationkeeping(100.0, 200.0, 100.0, ki=30.0, integral_limit=0.5)
    c = 0.4
    scaled = Stationkeeping(c * 100.0, c * 200.0, c * 100.0, ki=c * 30.0, integral_limit=0.5,
                            restoring=c)
    one, other = Controller(env, thrusters=full), Controller(env, thrusters=scaled)
    batch = observations(env, rng, 16)
    compared = 0
    for _ in range(4):
        batch[:, env.observation_structure["base_pos"]] += rng.normal(0, 0.02, (16, 3))
        action, scaled_action = one.predict(batch)[0], other.predict(batch)[0]
        free = np.abs(action[:, 8:]).max(axis=1) < 0.999  # no thruster saturated
        np.testing.assert_allclose(scaled_action[free, 8:], c * action[free, 8:], atol=1e-6)
        np.testing.assert_array_equal(scaled_action[:, :8], action[:, :8])
        compared += int((np.abs(action[free, 8:]).max(axis=1) > 0.05).sum())
    assert compared >= 8  # rows that thrust without saturating


def test_stationkeeping_with_zero_gains_is_the_controller_without_thrusters(rng):
    env = TrackEnv(trajectory="random")
    zero = Controller(env, thrusters=Stationkeeping(0.0, 0.0, 0.0, ki=0.0, restoring=0.0))
    plain = Controller(env, thrusters=NoThrusters())
    batch = observations(env, rng, 4)
    for _ in range(3):
        batch[:, env.observation_structure["base_pos"]] += rng.normal(0, 0.05, (4, 3))
        np.testing.assert_array_equal(zero.predict(batch)[0], plain.predict(batch)[0])


def _held_mass_center_offset(thrusters, seconds: float) -> np.ndarray:
    """The robot's centre of mass's final displacement [m] from its start, in F_I, under a
    constant 20 N push along F_I's x at the base's COM, the end-effector reference at rest."""
    env = TrackEnv(trajectory=lambda t: (np.zeros(3), np.zeros(3)), episode_seconds=seconds)
    base = env.model.body("link0").id
    env.add_physics_step_hook(lambda model, data: data.xfrc_applied.__setitem__(
        (base, slice(0, 3)), [20.0, 0.0, 0.0]))
    controller = Controller(env, JointPart(), thrusters)
    observation, _ = env.reset(seed=0)
    structure, robot = env.observation_structure, env.robot

    def center(obs: np.ndarray) -> np.ndarray:
        R = quat_to_matrix(obs[structure["base_quat"]])
        return obs[structure["base_pos"]] + R @ center_of_mass(robot, obs[structure["joint_pos"]])

    start, truncated = center(observation), False
    while not truncated:
        observation, _, terminated, truncated, _ = env.step(controller.predict(observation)[0])
        assert not terminated
    return center(observation) - start


def test_mass_center_keeping_s_integral_removes_the_steady_offset_of_a_constant_push():
    """PD alone settles where the spring balances the push (F / K_p = 0.2 m); the integral
    brings the centre of mass back (K_d K_p / m > K_i with about 160 kg of body and water)."""
    pd = _held_mass_center_offset(MassCenterKeeping(100.0, 100.0, 0.0), seconds=30.0)
    pid = _held_mass_center_offset(
        MassCenterKeeping(100.0, 100.0, ki=30.0, integral_limit=2.0), seconds=40.0
    )
    assert pd[0] == pytest.approx(20.0 / 100.0, rel=0.1)
    assert abs(pid[0]) < 0.005 and np.abs(pid).max() < 0.01


def test_the_water_share_leaks_to_its_velocity_over_the_leak_rate(rng):
    """With the water's share velocity w constant (one observation, again and again; the
    hydrodynamic GJM, whose design model entrains water), the share grows as N w dt without a
    leak and, with the leak lambda, as w (1 - (1 - lambda dt)^N) / lambda: bounded by
    w / lambda however long the hold (the compiled kernel's state)."""
    env = TrackEnv()
    observation = observations(env, rng, 1)[0]
    steps, leak, dt = 400, 0.5, env.control_dt

    def share(water_leak: float) -> np.ndarray:
        controller = Controller(env, thrusters=MassCenterKeeping(water_leak=water_leak),
                                gjm="hydrodynamic")
        for _ in range(steps):
            controller.predict(observation)
        return controller.state.base_state[0, 15:18]

    velocity = share(0.0) / (steps * dt)
    assert np.linalg.norm(velocity) > 1e-3  # the water moves with the body here
    expected = velocity * (1.0 - (1.0 - leak * dt) ** steps) / leak
    np.testing.assert_allclose(share(leak), expected, rtol=1e-9, atol=1e-12)
    assert np.linalg.norm(expected) < 0.6 * np.linalg.norm(velocity) * steps * dt


def test_mass_center_keeping_with_zero_gains_is_the_controller_without_thrusters(rng):
    env = TrackEnv(trajectory="random")
    zero = Controller(env, thrusters=MassCenterKeeping(0.0, 0.0, 0.0, rate_kd=0.0))
    plain = Controller(env, thrusters=NoThrusters())
    batch = observations(env, rng, 4)
    for _ in range(3):
        batch[:, env.observation_structure["base_pos"]] += rng.normal(0, 0.05, (4, 3))
        np.testing.assert_array_equal(zero.predict(batch)[0], plain.predict(batch)[0])


def test_mass_center_keeping_acts_at_the_mass_center_and_damps_only_the_rate():
    """The wrench is a force through the centre of mass plus -K_w omega: its moment about
    the centre of mass is the rate damping alone (so the force turns nothing)."""
    R = rotation_from_vector(np.array([0.1, -0.2, 0.3]))
    com, omega = np.array([0.9, 0.01, -0.02]), np.array([0.02, -0.01, 0.03])
    wrench = mass_center_keeping(R, np.array([0.05, -0.02, 0.01]), np.array([0.1, 0.0, -0.1]),
                                 com, omega, 100.0, 40.0, 5.0, np.array([0.1, 0.2, 0.0]), 10.0)
    np.testing.assert_allclose(wrench[3:] - np.cross(com, wrench[:3]), -10.0 * omega, atol=1e-12)
    assert np.linalg.norm(wrench[:3]) > 1.0


def test_the_reach_push_is_a_force_along_the_base_axis_through_the_mass_center():
    """K_r (x_0 . e_p) along x_0, added to the keeping force and applied at the centre of mass;
    an error across the axis pushes nothing."""
    R = rotation_from_vector(np.array([0.1, -0.2, 0.3]))
    com, omega = np.array([0.9, 0.01, -0.02]), np.array([0.02, -0.01, 0.03])
    args = (R, np.array([0.05, -0.02, 0.01]), np.array([0.1, 0.0, -0.1]), com, omega,
            100.0, 40.0, 5.0, np.array([0.1, 0.2, 0.0]), 10.0)
    plain = mass_center_keeping(*args)
    along = R @ np.array([0.03, 0.0, 0.0])
    across = R @ np.array([0.0, 0.02, -0.01])
    pushed = mass_center_keeping(*args, 1000.0, along + across)
    np.testing.assert_allclose(pushed[:3] - plain[:3], [30.0, 0.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(pushed[3:] - np.cross(com, pushed[:3]), -10.0 * omega,
                               atol=1e-12)
    np.testing.assert_allclose(mass_center_keeping(*args, 1000.0, across), plain, atol=1e-12)


def test_the_complementary_filter_follows_a_steady_motion_and_divides_the_fix_noise(rng):
    """Without noise a constant velocity passes without lag; white fix noise sigma leaves
    sigma sqrt(a / (2 - a)), a = dt / T, in the estimate (0.1 sigma at 0.02 s and 1 s)."""
    dt, time_constant, velocity = 0.02, 1.0, np.array([0.1, -0.05, 0.02])
    estimate = np.zeros(3)
    for k in range(1, 200):
        estimate = complementary_position(estimate, k * dt * velocity, velocity, dt,
                                          time_constant)
    np.testing.assert_allclose(estimate, 199 * dt * velocity, atol=1e-12)
    sigma, estimate, kept = 0.02, np.zeros(3), []
    for k in range(40000):
        estimate = complementary_position(estimate, rng.normal(0, sigma, 3), np.zeros(3), dt,
                                          time_constant)
        if k > 500:
            kept.append(estimate.copy())
    a = dt / time_constant
    assert np.std(kept) == pytest.approx(sigma * np.sqrt(a / (2 - a)), rel=0.05)
    with pytest.raises(ValueError, match="time_constant > dt"):
        complementary_position(estimate, estimate, estimate, dt, dt)


def _fix_errors(env, steps: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """(measured, kinematic) end-effector fixes minus the true position (steps, 3) [m] over
    ``steps`` steps of the twitch pose with the joints held (servos at their start setpoint):
    the kinematic fix is the base's fix carried by the forward kinematics of the measured
    joints and orientation (``fused_end_effector_fix`` at w = 0)."""
    structure = env.unwrapped.observation_structure
    observation, info = env.reset(seed=seed)
    hold = observation[structure["joint_pos"]].astype(np.float64)
    action = np.concatenate([hold, np.zeros(env.action_space.shape[0] - hold.size)])
    measured, kinematic = [], []
    for _ in range(steps):
        observation, _, _, _, info = env.step(action.astype(np.float32))
        get = {name: observation[part].astype(np.float64) for name, part in structure.items()}
        R_I0 = quat_to_matrix(get["base_quat"] / np.linalg.norm(get["base_quat"]))
        ee_0 = forward_kinematics(env.unwrapped.robot, get["joint_pos"]).ee_position
        true = info["end_effector_position"]
        measured.append(get["ee_pos"] - true)
        kinematic.append(fused_end_effector_fix(get["ee_pos"], get["base_pos"], R_I0, ee_0, 0.0)
                         - true)
    return np.array(measured), np.array(kinematic)


def test_the_kinematic_fix_is_the_end_effector_with_ideal_sensors():
    """The base's fix carried by the design model's forward kinematics lands on the plant's
    end-effector sensor (float32 observations: to 1e-5 m), so fusing the two fixes changes
    nothing but the noise."""
    measured, kinematic = _fix_errors(TrackEnv(), 50, seed=3)
    assert np.abs(measured).max() < 1e-5
    assert np.abs(kinematic).max() < 1e-5


def test_the_fused_fix_has_the_noise_its_weights_predict():
    """Realistic sensors, 1500 draws: the end-effector fix's noise is the 2 cm the preset sets;
    the kinematic fix's is sigma_K^2 = (2 cm)^2 + (2/3) (5 mrad |^0p_E|)^2 (the base fix and
    the orientation's rotation noise at the straight arm's lever, averaged over the three axes;
    the joints' 1 mrad adds little); the fused fix at w = 0.6 has w^2 sigma_E^2 + (1 - w)^2
    sigma_K^2 (the fixes independent) and is below both."""
    env = TrackEnv(sensor_noise="realistic")
    measured, kinematic = _fix_errors(env, 500, seed=4)
    sigma_e, sigma_k = measured.std(), kinematic.std()
    assert sigma_e == pytest.approx(0.02, rel=0.08)
    lever = np.linalg.norm(forward_kinematics(env.robot, env.robot.joint_lower * 0).ee_position)
    assert sigma_k == pytest.approx(np.hypot(0.02, 0.005 * lever * np.sqrt(2 / 3)), rel=0.08)
    w = 0.6
    fused = w * measured + (1 - w) * kinematic
    assert abs(np.corrcoef(measured.ravel(), kinematic.ravel())[0, 1]) < 0.1
    assert fused.std() == pytest.approx(np.hypot(w * sigma_e, (1 - w) * sigma_k), rel=0.08)
    assert fused.std() < 0.85 * min(sigma_e, sigma_k)


def test_a_reach_filter_faster_than_the_control_step_is_refused():
    with pytest.raises(ValueError, match="reach_time_constant must exceed"):
        Controller(TrackEnv(), thrusters=MassCenterKeeping(reach_kp=100.0,
                                                           reach_time_constant=0.01))


def test_joint_centering_leaves_the_task_alone_and_never_pulls_away_from_the_middle(rng):
    """Random tasks J (3 or 6, 8) and configurations: the centred rates differ from the task's
    by a null-space motion (J dq = 0 to the projector's regulariser), whose inner product with
    q - c is -k |N (q - c)|^2 <= 0, and which vanishes at the middle of the range."""
    from baselines import ik

    lower, upper = -np.full(8, 1.05), np.full(8, 0.95)
    middle = 0.5 * (lower + upper)
    for rows in (3, 6) * 5:
        J, rates = rng.normal(size=(rows, 8)), rng.normal(size=8)
        q = rng.uniform(lower, upper)
        centred = ik.joint_centering(J, rates, q, lower, upper, 0.7)
        step = centred - rates
        np.testing.assert_allclose(J @ step, 0.0, atol=1e-7)
        projected = ik.null_space_projector(J) @ (q - middle)
        assert step @ (q - middle) == pytest.approx(-0.7 * projected @ projected)
        assert step @ (q - middle) < 0.0
        np.testing.assert_allclose(ik.joint_centering(J, rates, middle, lower, upper, 0.7),
                                   rates, atol=1e-12)


def test_kept_joint_limits_bound_every_setpoint_and_keep_the_task_where_joints_are_free(rng):
    """Random tasks J (3 or 6, 8), rates and setpoints, two joints within the margin of a limit
    and moving toward it: no setpoint s + q_dot dt leaves [lower + m q_R, upper - m q_R];
    while enough joints stay off their bounds the task velocity J q_dot is the same (to the
    damping); rates that keep inside are returned as they are."""
    from baselines import ik

    lower, upper, dt, margin = -np.full(8, 1.0), np.full(8, 1.0), 0.02, 0.05
    low_edge, high_edge = lower + 0.1, upper - 0.1
    for rows in (3, 6) * 10:
        J, rates = rng.normal(size=(rows, 8)), rng.normal(0.0, 2.0, size=8)
        setpoint = rng.uniform(lower + 0.05, upper - 0.05)
        setpoint[:2] = [upper[0] - 0.06, lower[1] + 0.07]  # two joints near a limit ...
        rates[:2] = [abs(rates[0]), -abs(rates[1])]  # ... moving toward it
        kept = ik.keep_joint_limits(J, rates, setpoint, lower, upper, dt, margin)
        after = setpoint + kept * dt
        assert np.all(after <= high_edge + 1e-12) and np.all(after >= low_edge - 1e-12)
        assert after[0] == pytest.approx(high_edge[0]) and after[1] == pytest.approx(low_edge[1])
        at_edge = np.isclose(after, high_edge, atol=1e-12) | np.isclose(after, low_edge, atol=1e-12)
        if at_edge.sum() <= 8 - rows - 1:
            np.testing.assert_allclose(J @ kept, J @ rates, atol=1e-3 * np.abs(J @ rates).max())
        inside = np.clip(rates, (low_edge - setpoint) / dt, (high_edge - setpoint) / dt)
        np.testing.assert_array_equal(
            ik.keep_joint_limits(J, inside, setpoint, lower, upper, dt, margin), inside)


@pytest.mark.parametrize(("estimator", "match"), [
    (EndEffectorFix(1.5), "fix_weight"), (EndEffectorFix(float("nan")), "fix_weight"),
    (EndEffectorFix(-0.1), "fix_weight"), (0.6, "estimator must be an EndEffectorFix"),
])
def test_a_bad_estimator_part_is_refused(estimator, match):
    with pytest.raises(ValueError, match=match):
        Controller(TrackEnv(), estimator=estimator)


def test_the_estimator_part_is_one_part_of_the_controller():
    """``ReferencePolicy(fix_weight=w)`` is the estimator part ``EndEffectorFix(w)``, and that
    part alone makes two controllers with the same joint and thruster parts different."""
    env = TrackEnv()
    fused, plain = ReferencePolicy(env, fix_weight=0.6), ReferencePolicy(env)
    assert fused.estimator == EndEffectorFix(0.6) and plain.estimator == EndEffectorFix()
    assert fused.joints == plain.joints and fused.thrusters == plain.thrusters
    assert fused.parts != plain.parts


def test_a_fused_named_controller_is_its_namesake_on_the_fused_fix():
    """Each ``...-fused`` named controller is its namesake with ``fix_weight`` alone changed;
    with ideal sensors the two fixes agree, so over a second of a random trajectory in a
    current the two act the same (to the float32 observation's rounding)."""
    from baselines.policies import FUSED_FIX_WEIGHT, NAMED_POLICIES

    fused = [name for name in NAMED_POLICIES if name.endswith("-fused")]
    assert len(fused) == 9  # the quasi-static arm and the eight mass-centre keepings
    for name in fused:
        plain, named = NAMED_POLICIES[name.removesuffix("-fused")], NAMED_POLICIES[name]
        assert named.kwargs == {**plain.kwargs, "fix_weight": FUSED_FIX_WEIGHT}
    env = TrackEnv(trajectory="random", current=(0.1, 0.05, 0.0))
    actions = {}
    for name in ("stable-hydro-damped-mass-center-reach",
                 "stable-hydro-damped-mass-center-reach-fused"):
        policy, (observation, _) = NAMED_POLICIES[name].make(env), env.reset(seed=8)
        actions[name] = []
        for _ in range(50):
            action, _ = policy.predict(observation)
            observation, *_ = env.step(action)
            actions[name].append(action)
    plain, fused_actions = (np.array(a) for a in actions.values())
    assert np.abs(plain[:, 8:]).max() > 0.05  # the thrusters work
    np.testing.assert_allclose(fused_actions, plain, atol=1e-4)
