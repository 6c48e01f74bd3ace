"""Classical controllers: IK solvers, joint-limit weights, hydrostatic prediction, attitude
control, thrust allocation, and the policies end to end (thesis chapter 3)."""

import numpy as np
import pytest

from baselines import AttitudeDamping, ReferencePolicy, TraditionalPolicy, evaluate, ik, rollout
from baselines.allocation import allocate_thrust
from baselines.attitude import attitude_pd, quaternion_error
from baselines.evaluation import Rollout, tracking_metrics
from baselines.hydrostatics import equilibrium_orientation, hydrostatic_end_effector_velocity
from baselines.joint_limits import joint_limit_weights, limit_gradient
from usm_gym import kinematics
from usm_gym.envs import PoseTrackEnv, ReachEnv, TrackEnv
from usm_gym.frames import DOWN
from usm_gym.spatial import matrix_to_quat, rotation_from_vector, rotation_vector


def jacobian_with_singular_values(rng, singular_values, n=8):
    m = len(singular_values)
    U, _ = np.linalg.qr(rng.normal(size=(m, m)))
    V, _ = np.linalg.qr(rng.normal(size=(n, n)))
    return U @ np.diag(singular_values) @ V[:, :m].T, U


# --- inverse kinematics (3.36-3.47) --------------------------------------------------------
def test_damped_least_squares_equals_pseudoinverse_far_from_singularities(rng):
    J, _ = jacobian_with_singular_values(rng, [1.2, 0.8, 0.3])
    t_dot = rng.normal(size=3)
    exact = ik.pseudoinverse(J, t_dot)
    np.testing.assert_allclose(ik.damped_least_squares(J, t_dot, epsilon=0.05), exact, atol=1e-12)
    np.testing.assert_allclose(J @ exact, t_dot, atol=1e-12)
    np.testing.assert_allclose(exact, np.linalg.pinv(J) @ t_dot, atol=1e-12)


def test_damped_least_squares_bounds_joint_speeds_near_a_singularity(rng):
    J, U = jacobian_with_singular_values(rng, [1.0, 0.7, 1e-7])
    t_dot = U[:, 2] * 0.05  # along the singular direction
    lambda_max = 0.05
    damped = ik.damped_least_squares(J, t_dot, epsilon=0.05, lambda_max=lambda_max)
    assert np.linalg.norm(ik.pseudoinverse(J, t_dot)) > 1e4
    # |q_dot| <= |t_dot| max_s s / (s^2 + lambda^2) <= |t_dot| / (2 lambda)
    assert np.linalg.norm(damped) <= np.linalg.norm(t_dot) / (2 * lambda_max) + 1e-9


def test_adaptive_damping_follows_eq_3_43():
    assert ik.adaptive_damping(0.06, 0.05, 0.1) == 0.0
    assert ik.adaptive_damping(0.0, 0.05, 0.1) == pytest.approx(0.01)
    assert ik.adaptive_damping(0.025, 0.05, 0.1) == pytest.approx(0.75 * 0.01)


def test_numerical_filtering_damps_only_the_ill_conditioned_direction(rng):
    J, U = jacobian_with_singular_values(rng, [1.0, 0.6, 1e-3])
    good, bad = U[:, 0], U[:, 2]
    filtered_good = ik.numerical_filtering(J, good, epsilon=0.05, lambda_n=0.3, lambda_d=1e-4)
    np.testing.assert_allclose(filtered_good, ik.pseudoinverse(J, good), rtol=1e-6, atol=1e-9)
    filtered_bad = ik.numerical_filtering(J, bad, epsilon=0.05, lambda_n=0.3, lambda_d=1e-4)
    assert np.linalg.norm(filtered_bad) < 1e-2 * np.linalg.norm(ik.pseudoinverse(J, bad))
    # uniform damping with the same strength would also shrink the good direction
    uniform = J.T @ np.linalg.solve(J @ J.T + 0.09 * np.eye(3), good)
    assert np.linalg.norm(uniform - ik.pseudoinverse(J, good)) > 0.05


def test_numerical_filtering_of_a_well_conditioned_jacobian_is_eq_3_46_without_filter(rng):
    """Every singular value above epsilon: the Cholesky test skips the eigendecomposition, and
    the result is J^T (J J^T + lambda_d^2 I)^-1 t_dot, as the sum over no directions gives."""
    for sizes in ([1.0, 0.6, 0.2], [2.0, 1.0, 0.5, 0.3, 0.2, 0.06]):
        J, _ = jacobian_with_singular_values(rng, sizes)
        t_dot = rng.normal(size=len(sizes))
        expected = J.T @ np.linalg.solve(J @ J.T + 1e-4 * np.eye(len(sizes)), t_dot)
        actual = ik.numerical_filtering(J, t_dot, epsilon=0.05, lambda_n=0.3, lambda_d=1e-2)
        np.testing.assert_allclose(actual, expected, rtol=1e-10, atol=1e-12)


def test_weighted_pseudoinverse_solves_eq_3_38(rng):
    J, _ = jacobian_with_singular_values(rng, [1.0, 0.5, 0.2])
    t_dot = rng.normal(size=3)
    weights = rng.uniform(0.5, 5.0, 8)
    solution = ik.weighted_pseudoinverse(J, t_dot, weights)
    np.testing.assert_allclose(J @ solution, t_dot, atol=1e-12)
    null_space = np.linalg.svd(J)[2][3:].T
    cost = solution @ (weights * solution)
    for _ in range(20):  # every other solution of J q_dot = t_dot costs more
        other = solution + null_space @ rng.normal(size=5) * 0.1
        assert other @ (weights * other) > cost


def test_weighted_damped_least_squares_minimises_eq_3_44(rng):
    J, _ = jacobian_with_singular_values(rng, [1.0, 0.5, 0.01])
    t_dot = rng.normal(size=3)
    weights = rng.uniform(0.0, 2.0, 8)
    solution = ik.weighted_damped_least_squares(
        J, t_dot, weights, lambda_w=0.3, epsilon=0.05, lambda_max=0.05, lambda_min=0.0
    )
    damping = ik.adaptive_damping(0.01, 0.05, 0.05) + 0.09 * weights
    gradient = J.T @ (J @ solution - t_dot) + damping * solution
    np.testing.assert_allclose(gradient, 0.0, atol=1e-10)


def test_weighted_damped_least_squares_with_zero_weights_is_the_pseudoinverse(rng):
    J, _ = jacobian_with_singular_values(rng, [1.0, 0.5, 0.3])
    t_dot = rng.normal(size=3)
    np.testing.assert_allclose(
        ik.weighted_damped_least_squares(J, t_dot, np.zeros(8), lambda_min=0.0),
        ik.pseudoinverse(J, t_dot),
        atol=1e-10,
    )


# --- joint-limit avoidance (3.48-3.54) -----------------------------------------------------
def test_normalised_gradient_is_the_same_curve_for_any_range_and_unit():
    t = np.linspace(0.02, 0.98, 49)
    curves = []
    for low, high in ((-1.0, 1.0), (-60.0, 60.0), (0.0, 3.0), (-170.0, -10.0)):
        curves.append(limit_gradient(low + t * (high - low), low, high))
    for curve in curves[1:]:
        np.testing.assert_allclose(curve, curves[0], rtol=1e-10)
    np.testing.assert_allclose(curves[0], 1e-3 * (2 * t - 1) / ((1 - t) ** 2 * t**2), rtol=1e-10)


def test_weights_are_zero_at_the_midpoint_with_the_offset_and_one_without():
    q = np.zeros(3)
    low, high = -np.ones(3), np.ones(3)
    assert np.array_equal(joint_limit_weights(q, low, high, offset=True)[0], np.zeros(3))
    assert np.array_equal(joint_limit_weights(q, low, high, offset=False)[0], np.ones(3))


def test_only_joints_approaching_a_limit_are_penalised():
    low, high = -np.ones(3), np.ones(3)
    previous = joint_limit_weights(np.array([0.5, 0.5, -0.5]), low, high)[1]
    # joint 1 moves toward its upper limit, joint 2 back to the middle, joint 3 toward -1
    weights, _ = joint_limit_weights(np.array([0.6, 0.4, -0.6]), low, high, previous)
    assert weights[0] > 0.0 and weights[2] > 0.0 and weights[1] == 0.0
    assert weights[0] == pytest.approx(abs(limit_gradient(0.6, -1.0, 1.0)))


# --- hydrostatics (3.21-3.26) ---------------------------------------------------------------
def test_equilibrium_of_a_level_straight_robot_is_level(robot):
    np.testing.assert_allclose(
        equilibrium_orientation(robot, np.zeros(8), np.eye(3)), np.eye(3), atol=1e-12
    )


def test_equilibrium_puts_the_cob_straight_above_the_com(robot, rng):
    for _ in range(10):
        q = rng.uniform(-0.6, 0.6, 8)
        R_eq = equilibrium_orientation(robot, q, rotation_from_vector(rng.normal(size=3) * 0.5))
        offset = R_eq @ (
            kinematics.center_of_buoyancy(robot, q) - kinematics.center_of_mass(robot, q)
        )
        np.testing.assert_allclose(offset / np.linalg.norm(offset), [0, 0, -1], atol=1e-12)
        assert np.abs(kinematics.restoring_forces(robot, q, R_eq)).max() < 1e-9


@pytest.mark.slow
def test_predicted_equilibrium_tilt_matches_the_settled_simulation():
    """Joints held, hydrostatics and fluid damping on: after 100 s the base's tilt (gravity's
    direction in the base frame) is the predicted one. Rotation about the vertical is not fixed
    by hydrostatics (every yaw is an equilibrium); see the closing note of issue 4."""
    env = TrackEnv()
    rng = np.random.default_rng(0)
    down = DOWN
    for trial in range(3):
        q = rng.uniform(-0.5, 0.5, 8)
        env.reset(seed=trial, options={"joint_pos": q})
        prediction = equilibrium_orientation(env.robot, q, env.physics.base_rotation())
        start_error = np.arccos(np.clip(prediction.T[:, 2] @ down, -1, 1))
        for _ in range(5000):
            env.step(np.zeros(15))
        settled = env.physics.base_rotation()
        tilt_error = np.arccos(np.clip((settled.T @ down) @ (prediction.T @ down), -1, 1))
        assert np.rad2deg(start_error) > 5.0
        assert np.rad2deg(tilt_error) < 1.0


def test_hydrostatic_end_effector_velocity_of_a_rigidly_turning_robot():
    env = TrackEnv(hydrodynamics=False)
    q = np.deg2rad([10, 20, -15, 25, 10, -20, 15, 30])
    env.reset(seed=0, options={"joint_pos": q})
    for _ in range(25):
        env.step(np.zeros(15))
    _, omega = env.physics.base_velocity_body()
    assert np.linalg.norm(omega) > 0.05
    predicted = hydrostatic_end_effector_velocity(
        env.robot, env.physics.joint_positions(), env.physics.base_rotation(), omega
    )
    measured = env.physics.ee_twist()[:3]
    np.testing.assert_allclose(predicted, measured, atol=0.02 * np.linalg.norm(measured))


# --- attitude control and allocation (3.30-3.34, 3.55-3.61) --------------------------------
def test_quaternion_error_is_identity_at_the_setpoint(rng):
    R = rotation_from_vector(rng.normal(size=3))
    np.testing.assert_allclose(
        quaternion_error(matrix_to_quat(R), matrix_to_quat(R)), [1, 0, 0, 0], atol=1e-12
    )
    moment = attitude_pd(R, R, np.zeros(3), 10.0, 1.0)
    np.testing.assert_allclose(moment, 0.0, atol=1e-12)


def test_attitude_pd_uses_eq_3_32_and_3_34(rng):
    """m = -K_p sgn(eta~) eps~ with h~ = conj(h_d) h, for errors on both sides of 180 deg."""
    for _ in range(20):
        R, R_d = rotation_from_vector(rng.normal(size=3)), rotation_from_vector(rng.normal(size=3))
        error = quaternion_error(matrix_to_quat(R), matrix_to_quat(R_d))
        expected = -2.0 * np.sign(error[0]) * error[1:]
        np.testing.assert_allclose(attitude_pd(R, R_d, np.zeros(3), 2.0, 0.0), expected, atol=1e-12)


def test_allocation_reproduces_the_wrench_when_b_has_full_rank(robot, rng):
    for _ in range(10):
        q = rng.uniform(-0.6, 0.6, 8)
        B = kinematics.thrust_configuration_matrix(robot, q)
        if np.linalg.svd(B, compute_uv=False)[-1] < 0.05:
            continue
        wrench = rng.normal(size=6)
        thrusts = allocate_thrust(B, wrench, robot.max_thrust)
        np.testing.assert_allclose(B @ thrusts, wrench, atol=1e-9)
        np.testing.assert_allclose(thrusts, np.linalg.pinv(B) @ wrench, atol=1e-9)


def test_allocation_is_bounded_when_b_loses_rank_and_respects_the_limit(robot):
    B = kinematics.thrust_configuration_matrix(robot, np.zeros(8))  # straight: no roll moment
    roll_and_yaw = np.array([0, 0, 0, 5.0, 0, 2.0])
    thrusts = allocate_thrust(B, roll_and_yaw, robot.max_thrust)
    # the unreachable roll demand adds no thrust: the result is that of the yaw moment alone
    yaw_only = allocate_thrust(B, np.array([0, 0, 0, 0, 0, 2.0]), robot.max_thrust)
    np.testing.assert_allclose(thrusts, yaw_only, atol=1e-12)
    np.testing.assert_allclose(B @ thrusts, [0, 0, 0, 0, 0, 2.0], atol=1e-9)
    big = allocate_thrust(B, np.array([500.0, 0, 0, 0, 0, 0]), robot.max_thrust)
    assert np.abs(big).max() == pytest.approx(robot.max_thrust.max())


def test_attitude_pd_and_allocation_turn_the_base_to_a_setpoint():
    env = TrackEnv(hydrostatics=False)
    observation, _ = env.reset(seed=0)
    structure, robot = env.observation_structure, env.robot
    q = observation[structure["joint_pos"]].astype(np.float64)
    setpoint = rotation_from_vector(np.deg2rad([0.0, 5.0, 10.0]))
    for _ in range(500):
        R = env.physics.base_rotation()
        omega = observation[structure["base_ang_vel"]].astype(np.float64)
        moment = attitude_pd(R, setpoint, omega, 100.0, 100.0)
        B = kinematics.thrust_configuration_matrix(robot, q)
        thrusts = allocate_thrust(B, np.concatenate([np.zeros(3), moment]), robot.max_thrust)
        action = np.zeros(15)
        action[8:] = thrusts / robot.max_thrust
        observation, _, _, _, _ = env.step(action)
    error = np.rad2deg(np.linalg.norm(rotation_vector(env.physics.base_rotation() @ setpoint.T)))
    assert error < 0.5


# --- policies end to end ------------------------------------------------------------------
def test_open_loop_gjm_in_vacuum_tracks_the_thesis_maneuver():
    env = TrackEnv(hydrostatics=False, hydrodynamics=False)
    record = rollout(ReferencePolicy(env, feedback="none"), env, seed=0)
    assert np.linalg.norm(record.position_error[-1]) < 0.005
    assert np.linalg.norm(record.reference_position[-1] - record.reference_position[0]) > 0.3


def test_servo_compensation_removes_the_lag_error_of_plain_dls():
    env = TrackEnv(hydrostatics=False, hydrodynamics=False)
    lagging = rollout(ReferencePolicy(env, feedback="none", ik="dls"), env, seed=0)
    compensated = ReferencePolicy(env, feedback="none", ik="dls", servo_compensation=True)
    record = rollout(compensated, env, seed=0)
    lag_error = np.linalg.norm(lagging.position_error[-1])
    assert lag_error > 0.005  # the servos' 100 ms lag alone costs millimetres
    assert np.linalg.norm(record.position_error[-1]) < 0.6 * lag_error


def test_gjm_beats_the_fixed_base_jacobian_on_a_free_floating_robot():
    env = TrackEnv(hydrostatics=False, hydrodynamics=False)
    gjm = tracking_metrics(rollout(ReferencePolicy(env, feedback="none"), env, seed=0))
    fixed = TraditionalPolicy(env, kp=0.0, ko=0.0, kd=0.0)  # the arm's IK alone, no thrust
    fixed_base = tracking_metrics(rollout(fixed, env, seed=0))
    assert gjm["final_position_error_m"] < 0.2 * fixed_base["final_position_error_m"]


def test_with_hydrostatics_feedback_and_attitude_damping_help():
    """In the thesis's water (no added mass); with added mass the hold-phase oscillation that
    attitude damping is meant to calm grows instead (docs/cases, Cases 7 and 8)."""
    env = TrackEnv(added_mass=False)
    open_loop = rollout(ReferencePolicy(env, feedback="none", attitude_damping=False), env, 0)
    position = rollout(ReferencePolicy(env, feedback="position", attitude_damping=False), env, 0)
    damped = rollout(ReferencePolicy(env, feedback="position", attitude_damping=True), env, 0)
    assert (
        tracking_metrics(position)["rms_position_error_m"]
        < 0.5 * tracking_metrics(open_loop)["rms_position_error_m"]
    )

    def rms_after_trajectory(record):
        error = np.linalg.norm(record.position_error[record.times > 7.0], axis=1)
        return np.sqrt(np.mean(error**2))

    assert rms_after_trajectory(damped) < rms_after_trajectory(position)
    assert damped.thruster_energy[-1] > 0.0 and position.thruster_energy[-1] == 0.0
    assert np.abs(damped.thrusts[damped.times <= 7.0]).max() == 0.0  # off until t = 7 s


def test_traditional_policy_holds_the_base_while_the_arm_moves():
    env = TrackEnv(hydrostatics=False)
    record = rollout(TraditionalPolicy(env), env, seed=0)
    base_moves = np.linalg.norm(np.diff(record.base_quat, axis=0), axis=1).sum()
    free = rollout(ReferencePolicy(env, feedback="none", attitude_damping=False), env, seed=0)
    assert base_moves < 0.5 * np.linalg.norm(np.diff(free.base_quat, axis=0), axis=1).sum()
    assert record.thruster_energy[-1] > 0.0


def test_reference_policy_reaches_and_holds_a_target():
    env = ReachEnv(hydrostatics=False)
    record = rollout(ReferencePolicy(env), env, seed=1)
    error = np.linalg.norm(record.position_error, axis=1)
    assert error[0] > 0.02  # the target is away from the start
    assert error[-1] < 0.005


def test_reference_policy_tracks_position_and_orientation_in_pose_track():
    env = PoseTrackEnv(hydrostatics=False)
    policy = ReferencePolicy(env)
    observation, info = env.reset(seed=1)
    policy.reset()
    angles = []
    for _ in range(round(env.episode_seconds / env.dt)):
        action, _ = policy.predict(observation)
        observation, _, _, _, info = env.step(action)
        angles.append(np.linalg.norm(info["orientation_error"]))
    motion = env.trajectory(env.trajectory.end)
    assert np.linalg.norm(motion.rotation) > 0.1  # the reference turns the end-effector
    assert np.linalg.norm(info["position_error"]) < 0.01
    # within a tenth of the commanded rotation, and never off by more than about 6 deg
    assert angles[-1] < 0.1 * np.linalg.norm(motion.rotation) and max(angles) < 0.1


def test_predict_handles_batches_and_episode_starts():
    env = TrackEnv()
    policy = ReferencePolicy(env)
    observation, _ = env.reset(seed=0)
    single, state = policy.predict(observation)
    assert single.shape == (15,) and single.dtype == np.float32 and state is None
    batch, _ = policy.predict(np.stack([observation, observation]), episode_start=[True, True])
    assert batch.shape == (2, 15)
    np.testing.assert_allclose(batch[0], single, atol=1e-6)
    with pytest.raises(ValueError, match="observation must have shape"):
        policy.predict(observation[:10])


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"feedback": "integral"}, "valid: \\['none', 'velocity', 'position'\\]"),
        ({"ik": "jacobian_transpose"}, "unknown ik"),
        ({"task_dof": 4}, "task_dof"),
        ({"gjm": "potential"}, "valid: \\['rigid', 'hydrodynamic'\\]"),
        ({"compiled": "False"}, "compiled must be True or False, got 'False'"),
        ({"servo_compensation": "no"}, "servo_compensation must be True or False"),
        ({"stabilize": "yes"}, "stabilize must be True or False"),
        ({"attitude_damping": 1}, "attitude_damping must be True or False"),
        ({"position_gain": np.nan}, "position_gain must be finite and >= 0"),
        ({"position_gain": "3"}, "position_gain must be a real number"),
        ({"epsilon": -1}, "epsilon must be finite and > 0"),
        ({"lambda_max": -0.1}, "lambda_max must be finite and >= 0"),
        ({"limit_alpha": 0.0}, "limit_alpha must be finite and > 0"),
        ({"thrusters": AttitudeDamping(kp=np.inf)}, "kp must be finite"),
        ({"thrusters": {"mass_center": {"kq": 1.0}}}, "unknown kwargs \\['kq'\\].*'kp'"),
        ({"thrusters": {"station": {}}}, "unknown thrusters 'station'"),
        ({"thrusters": "attitude", "attitude_damping": False}, "contradicts"),
        ({"stabilize_gain": None}, "stabilize_gain must be a real number"),
        ({"task_dof": 3.0}, "task_dof must be an integer"),
        ({"feedback": ["position"]}, "unknown feedback \\['position'\\]; valid"),
    ],
)
def test_bad_policy_options_raise_value_error(kwargs, match):
    with pytest.raises(ValueError, match=match):
        ReferencePolicy(TrackEnv(), **kwargs)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"kp": np.nan}, "kp must be finite"),
        ({"kd": -50.0}, "kd must be finite and >= 0"),
        ({"ko": "400"}, "ko must be a real number"),
        ({"servo_compensation": "False"}, "servo_compensation must be True or False"),
    ],
)
def test_bad_traditional_policy_options_raise_value_error(kwargs, match):
    with pytest.raises(ValueError, match=match):
        TraditionalPolicy(TrackEnv(), **kwargs)


# --- metrics --------------------------------------------------------------------------------
def synthetic_rollout(error: np.ndarray, velocity_error: np.ndarray) -> Rollout:
    k = len(error)
    zeros = np.zeros((k, 3))
    return Rollout(
        times=np.arange(k) * 0.1,
        ee_position=zeros,
        reference_position=error,
        ee_velocity=zeros,
        reference_velocity=velocity_error,
        joint_positions=np.zeros((k, 8)),
        base_quat=np.tile([1.0, 0, 0, 0], (k, 1)),
        thrusts=np.zeros((k, 7)),
        rewards=np.arange(k, dtype=float),
        thruster_energy=np.linspace(0, 5, k),
        joint_energy=np.linspace(0, 2, k),
        joint_limit_saturations=3,
        diverged=False,
    )


def test_tracking_metrics_on_synthetic_trajectories():
    error = np.zeros((4, 3))
    error[:, 0] = [3.0, 0.0, 4.0, 0.0]  # norms 3, 0, 4, 0
    error[3] = [0.0, 0.3, 0.4]  # final norm 0.5
    velocity = np.zeros((4, 3))
    velocity[2, 1] = -0.7
    metrics = tracking_metrics(synthetic_rollout(error, velocity))
    assert metrics["rms_position_error_m"] == pytest.approx(np.sqrt((9 + 0 + 16 + 0.25) / 4))
    assert metrics["final_position_error_m"] == pytest.approx(0.5)
    assert metrics["max_velocity_error_m_s"] == pytest.approx(0.7)
    assert metrics["thruster_energy"] == 5.0 and metrics["joint_energy"] == 2.0
    assert metrics["joint_limit_saturations"] == 3.0
    assert metrics["return"] == 0.0 + 1.0 + 2.0 + 3.0


def test_evaluate_averages_seeded_episodes():
    env = ReachEnv(hydrostatics=False, episode_seconds=2.0)
    result = evaluate(ReferencePolicy(env), env, episodes=2, seed=5)
    assert len(result["episodes"]) == 2
    assert result["rms_position_error_m"] == pytest.approx(
        np.mean([e["rms_position_error_m"] for e in result["episodes"]])
    )
    again = evaluate(ReferencePolicy(env), env, episodes=2, seed=5)
    assert again["rms_position_error_m"] == result["rms_position_error_m"]
    with pytest.raises(ValueError, match="episodes"):
        evaluate(ReferencePolicy(env), env, episodes=0)


def test_policies_do_not_read_the_simulator(monkeypatch):
    """The reference policy acts from the observation alone: hiding MuJoCo's state from it
    changes nothing."""
    env = TrackEnv()
    policy = ReferencePolicy(env)
    observation, _ = env.reset(seed=0)
    expected, _ = policy.predict(observation)
    policy.reset()
    monkeypatch.setattr(env, "data", None)
    monkeypatch.setattr(env, "physics", None)
    monkeypatch.setattr(env, "model", None)
    actual, _ = policy.predict(observation)
    np.testing.assert_array_equal(actual, expected)


@pytest.mark.rl
def test_policies_refuse_envs_whose_observations_are_changed():
    import gymnasium as gym
    from stable_baselines3.common.vec_env import DummyVecEnv

    env = gym.wrappers.NormalizeObservation(gym.make("usm_gym/Track-v1"))
    with pytest.raises(ValueError, match="NormalizeObservation changes the observations"):
        ReferencePolicy(env)
    with pytest.raises(ValueError, match="FlattenObservation|changes the observations"):
        TraditionalPolicy(gym.wrappers.FrameStackObservation(gym.make("usm_gym/Track-v1"), 2))
    vec_env = DummyVecEnv([lambda: gym.make("usm_gym/Track-v1")])
    with pytest.raises(TypeError, match="vec_env.envs\\[0\\]"):
        ReferencePolicy(vec_env)
    ReferencePolicy(vec_env.envs[0])  # an env with only bookkeeping wrappers is fine
