"""The Gymnasium environments: API conformance, physics, conventions, energy, reward, rendering."""

import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env as gym_check_env

import usm_gym  # noqa: F401  (registers the environments)
from usm_gym import kinematics
from usm_gym.energy import EnergyModel
from usm_gym.envs import PoseTrackEnv, ReachEnv, TrackEnv
from usm_gym.registration import ENVIRONMENTS
from usm_gym.spatial import quat_to_matrix

ENV_IDS = sorted(ENVIRONMENTS)
BASE_ENV_IDS = [env_id for env_id in ENV_IDS if "Residual" not in env_id]


UNBOUNDED_SPACE_WARNINGS = ("minimum value is -infinity", "maximum value is infinity")
"""The checkers' warnings that the observation space is unbounded, which it is by design (as
Gymnasium's MuJoCo envs', whose own tests ignore the same two): positions, velocities and
integrals have no bound."""


def rotation_about_x(angle):
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_gymnasium_and_sb3_env_checkers_pass(env_id):
    # a random current, realistic noise: check_env also resets twice with one seed and compares
    sb3_check_env = pytest.importorskip("stable_baselines3.common.env_checker").check_env
    env = gym.make(env_id, current="random", sensor_noise="realistic")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        gym_check_env(env.unwrapped, skip_render_check=True)
        sb3_check_env(env.unwrapped, warn=True)
    env.close()
    messages = {str(warning.message) for warning in caught}
    assert {m for m in messages if not any(u in m for u in UNBOUNDED_SPACE_WARNINGS)} == set()


@pytest.mark.parametrize("env_id", BASE_ENV_IDS)
def test_observation_structure_tiles_the_observation(env_id):
    env = gym.make(env_id).unwrapped
    observation, info = env.reset(seed=1)
    parts = sorted(env.observation_structure.values(), key=lambda part: part.start)
    assert parts[0].start == 0 and parts[-1].stop == observation.size
    assert all(a.stop == b.start for a, b in zip(parts, parts[1:], strict=False))
    structure = env.observation_structure
    # at reset: level base at the origin of F_I, the reference starts at the end-effector
    np.testing.assert_allclose(observation[structure["base_quat"]], [1, 0, 0, 0], atol=1e-7)
    np.testing.assert_allclose(observation[structure["base_pos"]], 0.0, atol=1e-7)
    np.testing.assert_allclose(observation[structure["ee_pos"]], [3.2948, 0, -0.1199], atol=1e-4)
    if env_id != "usm_gym/Reach-v1":
        np.testing.assert_allclose(
            observation[structure["ref_pos"]], observation[structure["ee_pos"]], atol=1e-6
        )
    np.testing.assert_allclose(
        info["position_error"],
        info["reference_position"] - observation[structure["ee_pos"]],
        atol=1e-6,
    )


def run(env, actions, seed):
    observations = [env.reset(seed=seed)[0]]
    for action in actions:
        observations.append(env.step(action)[0])
    return np.array(observations)


def test_same_seed_and_actions_give_bit_identical_observations():
    actions = np.random.default_rng(0).uniform(-1, 1, (30, 15))
    kwargs = {"trajectory": "random", "sensor_noise": "realistic", "current": "random"}
    first = run(TrackEnv(**kwargs), actions, seed=7)
    second = run(TrackEnv(**kwargs), actions, seed=7)
    assert np.array_equal(first, second)
    other = run(TrackEnv(**kwargs), actions, seed=8)
    assert not np.array_equal(first, other)


def roll_angles(env, seconds):
    roll = np.deg2rad(20)
    base_quat = [np.cos(roll / 2), np.sin(roll / 2), 0, 0]
    env.reset(seed=0, options={"joint_pos": np.zeros(8), "base_quat": base_quat})
    rolls = []
    for _ in range(round(seconds / env.dt)):
        env.step(np.zeros(15))
        R = env.physics.base_rotation()
        rolls.append(np.arctan2(R[2, 1], R[2, 2]))
    return np.array(rolls)


def small_angle_roll_period(robot):
    """2 pi sqrt(I / k): roll inertia about the total COM over the restoring stiffness."""
    q = np.zeros(8)
    link_frames = kinematics.forward_kinematics(robot, q)
    offsets = kinematics.link_coms(robot, link_frames) - kinematics.center_of_mass(robot, q)
    inertia = sum(
        R @ inertia @ R.T + m * (r @ r * np.eye(3) - np.outer(r, r))
        for R, inertia, m, r in zip(
            link_frames.rotations, robot.inertias, robot.masses, offsets, strict=True
        )
    )[0, 0]
    angle = 1e-4
    stiffness = kinematics.restoring_forces(robot, q, rotation_about_x(angle))[3] / angle
    return 2 * np.pi * np.sqrt(inertia / stiffness)


def test_buoyancy_rights_a_rolled_robot_with_the_small_angle_period():
    env = TrackEnv(hydrodynamics=False)
    rolls = roll_angles(env, 3.0)
    times = env.dt * np.arange(1, rolls.size + 1)
    crossings = times[1:][np.diff(np.sign(rolls)) != 0]
    period = 2 * np.mean(np.diff(crossings))
    expected = small_angle_roll_period(env.robot)
    assert len(crossings) >= 5
    assert period == pytest.approx(expected, rel=0.03)
    assert np.abs(rolls).max() == pytest.approx(np.deg2rad(20), rel=0.05)  # undamped


def test_without_restoring_forces_a_rolled_robot_stays_put():
    rolls = roll_angles(TrackEnv(hydrodynamics=False, hydrostatics=False), 2.0)
    np.testing.assert_allclose(rolls, np.deg2rad(20), atol=1e-6)


def test_stationary_robot_without_hydrostatics_does_not_drift():
    env = TrackEnv(hydrostatics=False)
    env.reset(seed=0)
    start_base, start_ee = env.physics.base_position(), env.physics.ee_pose()[1]
    for _ in range(round(10.0 / env.dt)):
        env.step(np.zeros(15))
    assert np.linalg.norm(env.physics.base_position() - start_base) < 1e-3
    assert np.linalg.norm(env.physics.ee_pose()[1] - start_ee) < 1e-3


def test_zero_thrust_and_still_joints_use_no_energy():
    env = TrackEnv(hydrostatics=False)
    env.reset(seed=0)
    for _ in range(100):
        _, _, _, _, info = env.step(np.zeros(15))
    assert info["thruster_energy"] == 0.0
    assert info["joint_energy"] < 1e-9


def test_full_thrust_draws_rated_power():
    env = TrackEnv(hydrostatics=False, hydrodynamics=False)
    env.reset(seed=0)
    action = np.zeros(15)
    action[8 + 2] = 1.0  # thruster 3 at full forward thrust
    for _ in range(50):
        _, _, _, _, info = env.step(action)
    assert info["thruster_energy"] == pytest.approx(350.0 * 1.0, rel=1e-9)  # 350 W for 1 s


def test_the_energy_model_s_fields_set_the_power():
    """Half thrust on one thruster for 1 s with P = P_max load^exponent: 200 W * 0.5^2."""
    model = EnergyModel(thruster_max_power=200, thrust_exponent=2)
    env = TrackEnv(hydrostatics=False, hydrodynamics=False, energy_model=model)
    env.reset(seed=0)
    action = np.zeros(15)
    action[8] = -0.5
    for _ in range(50):
        _, _, _, _, info = env.step(action)
    assert info["thruster_energy"] == pytest.approx(200.0 * 0.25, rel=1e-9)


@pytest.mark.parametrize(
    ("fields", "match"),
    [
        ({"thrust_exponent": -1}, "thrust_exponent must be finite and > 0.0"),
        ({"thrust_exponent": 0}, "thrust_exponent must be finite and > 0.0"),
        ({"thruster_max_power": np.nan}, "thruster_max_power must be finite"),
        ({"joint_max_power": -5}, "joint_max_power must be finite and >= 0.0"),
        ({"joint_efficiency": 0}, "joint_efficiency must be finite and > 0.0 and <= 1.0"),
        ({"joint_efficiency": 1.5}, "joint_efficiency must be finite and > 0.0 and <= 1.0"),
        ({"joint_efficiency": "0.7"}, "joint_efficiency must be a real number"),
        ({"thruster_max_power": True}, "thruster_max_power must be a real number"),
    ],
)
def test_energy_model_fields_are_checked(fields, match):
    """Each of these gave an infinite, NaN or negative energy (a reward bonus) before."""
    with pytest.raises(ValueError, match=match):
        EnergyModel(**fields)


def test_joint_motion_costs_energy_within_the_motor_cap():
    env = TrackEnv(hydrostatics=False)
    env.reset(seed=0)
    action = np.zeros(15)
    action[:8] = 0.5
    for _ in range(50):
        _, _, _, _, info = env.step(action)
    assert 0.0 < info["joint_energy"] <= 70.0 * 8 * 1.0


def test_thrust_pushes_along_the_thruster_axis_in_f_i():
    # thrusters 3 and 4 push along +x (forward), thrusters 1, 5, 7 along +z (down in F_I)
    for thrusters, axis in (([2, 3], 0), ([0, 4, 6], 2)):
        env = TrackEnv(hydrostatics=False, hydrodynamics=False)
        env.reset(seed=0)
        action = np.zeros(15)
        action[8 + np.array(thrusters)] = 0.2
        for _ in range(25):
            env.step(action)
        displacement = env.physics.base_position()
        assert displacement[axis] > 0.01
        assert np.abs(np.delete(displacement, axis)).max() < 0.2 * displacement[axis]


def test_joint_velocity_commands_move_the_servo_setpoints():
    env = TrackEnv(hydrostatics=False)
    env.reset(seed=0)
    start = env.physics.joint_positions()
    action = np.zeros(15)
    action[1] = 0.5  # joint 2 at 0.5 rad/s for 1 s
    for _ in range(50):
        env.step(action)
    moved = env.physics.joint_positions() - start
    assert moved[1] == pytest.approx(0.5 - 0.5 * 0.1, abs=0.01)  # minus the servo's 0.1 s lag
    assert np.abs(np.delete(moved, 1)).max() < 1e-3


def test_servo_setpoints_stop_at_the_joint_limits():
    env = TrackEnv(hydrostatics=False)
    env.reset(seed=0)
    action = np.zeros(15)
    action[0] = 1.0
    for _ in range(100):  # 2 s at 1 rad/s: past the 60 deg limit
        _, _, _, _, info = env.step(action)
    servo = env.model.actuator("servo1").id
    assert env.data.ctrl[servo] == pytest.approx(env.robot.joint_upper[0])
    assert info["joint_limit_saturations"] > 0


def test_out_of_range_actions_are_clipped():
    actions = [np.full(15, 0.7), np.full(15, 1.0)]
    clipped = run(TrackEnv(), [actions[1]] * 5, seed=0)
    beyond = run(TrackEnv(), [np.full(15, 3.0)] * 5, seed=0)
    assert np.array_equal(clipped, beyond)


@pytest.mark.parametrize(
    ("action", "match"), [(np.zeros(14), "shape"), (np.full(15, np.nan), "finite")]
)
def test_bad_actions_raise_value_error(action, match):
    env = TrackEnv()
    env.reset(seed=0)
    with pytest.raises(ValueError, match=match):
        env.step(action)


class _CubicThrusters(EnergyModel):
    """A power law the compiled env step would not evaluate."""

    def thruster_power(self, load):
        return self.thruster_max_power * np.asarray(load) ** 3


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"control_dt": 0.003}, "multiple of the physics timestep"),
        ({"sensor_noise": "perfect"}, "valid: \\['ideal', 'realistic'\\]"),
        ({"sensor_noise": {"sonar": 0.1}}, "unknown sensor_noise group"),
        ({"current": "storm"}, "current must be"),
        ({"current": [0.1, 0, 0], "hydrodynamics": False}, "needs hydrodynamics"),
        ({"trajectory": "figure8"}, "valid names"),
        ({"trajectory": 3.0}, "trajectory must be"),
        ({"energy_weight": -1.0}, "energy_weight must be finite and >= 0"),
        ({"episode_seconds": -1.0}, "episode_seconds must be finite and > 0"),
        ({"episode_seconds": 0}, "episode_seconds must be finite and > 0"),
        ({"episode_seconds": np.inf}, "episode_seconds"),
        ({"hydrostatics": "False"}, "hydrostatics must be True or False"),
        ({"hydrodynamics": 1}, "hydrodynamics must be True or False"),
        ({"sensor_noise": {"joint_pos": np.inf}}, "sensor_noise\\['joint_pos'\\]"),
        ({"sensor_noise": 0.1}, "sensor_noise must be a preset name or a mapping"),
        ({"tracking_weight": np.inf}, "tracking_weight must be finite"),
        ({"energy_weight": np.nan}, "energy_weight"),
        ({"action_rate_weight": "1"}, "action_rate_weight must be a real number"),
        ({"current": [np.inf, 0, 0]}, "finite 3-vector"),
        ({"current": [1e7, 0, 0]}, "at most 3.0 m/s"),
        ({"current": "random", "max_current_speed": 10.0}, "max_current_speed"),
        ({"max_current_speed": -0.1}, "max_current_speed"),
        ({"control_dt": np.nan}, "control_dt must be finite"),
        ({"control_dt": 0.0}, "control_dt"),
        ({"width": 0}, "width must be an integer number of pixels in \\[1, 8192\\]"),
        ({"height": 2.5}, "height must be an integer number of pixels"),
        ({"width": 100_000, "height": 100_000}, "width must be an integer number of pixels"),
        ({"render_mode": 5}, "unknown render_mode 5; valid: \\['human', 'rgb_array'"),
        ({"render_mode": "rgb"}, "unknown render_mode 'rgb'"),
        ({"current": [True, False, False]}, "current must hold real numbers"),
        ({"current": ["0.1", "0", "0"]}, "current must hold real numbers"),
        ({"control_dt": 40}, "control_dt must be finite and > 0.0 and <= 1.0"),
        ({"control_dt": 10}, "control_dt must be finite and > 0.0 and <= 1.0"),
        ({"control_dt": 1e9}, "control_dt must be finite and > 0.0 and <= 1.0"),
        ({"episode_seconds": 1e9}, "episode_seconds must be finite and > 0.0 and <= 3600"),
        ({"episode_seconds": 0.5, "control_dt": 1.0}, "must hold at least one control step"),
        ({"sensor_noise": {"joint_pos": 1e300}}, "sensor_noise\\['joint_pos'\\] .* <= 10.0"),
        ({"camera_name": "drone"}, "unknown camera_name 'drone'; valid: \\["),
        ({"energy_model": "eelume"}, "energy_model must be an EnergyModel"),
        ({"energy_model": _CubicThrusters()}, "with its own formulas"),
    ],
)
def test_bad_kwargs_raise_value_error(kwargs, match):
    with pytest.raises(ValueError, match=match):
        TrackEnv(**kwargs)


def test_control_dt_sets_the_substeps():
    env = TrackEnv(control_dt=0.01)
    assert env.frame_skip == 5 and env.dt == pytest.approx(0.01)


@pytest.mark.parametrize("env_class", [TrackEnv, ReachEnv, PoseTrackEnv])
def test_reward_terms_sum_to_the_reward(env_class):
    env = env_class()
    env.reset(seed=3)
    rng = np.random.default_rng(3)
    for _ in range(20):
        _, reward, _, _, info = env.step(rng.uniform(-1, 1, 15))
        assert reward == pytest.approx(sum(info["reward_terms"].values()), abs=1e-12)
        assert info["reward_terms"]["energy"] < 0.0 and info["reward_terms"]["tracking"] <= 0.0


def test_tracking_reward_is_the_weighted_position_error():
    env = TrackEnv(tracking_weight=2.0)
    env.reset(seed=0)
    for _ in range(150):
        _, _, _, _, info = env.step(np.zeros(15))
    error = np.linalg.norm(info["position_error"])
    assert error > 0.01
    assert info["reward_terms"]["tracking"] == pytest.approx(-2.0 * error)


def test_diverging_simulation_terminates_without_nan():
    env = TrackEnv()
    observation, _ = env.reset(seed=0)
    env.data.qvel[:] = 1e6
    observation, reward, terminated, truncated, info = env.step(np.zeros(15))
    assert terminated and info["diverged"] and not truncated
    assert np.isfinite(observation).all() and np.isfinite(reward)
    assert info["reward_terms"]["divergence"] == -env.task.divergence_penalty


def test_thesis_reference_in_observation_and_info():
    env = TrackEnv()
    observation, _ = env.reset(seed=0)
    structure = env.observation_structure
    start = observation[structure["ee_pos"]].astype(np.float64)
    for _ in range(round(7.5 / env.dt)):
        observation, _, _, _, info = env.step(np.zeros(15))
    np.testing.assert_allclose(info["reference_position"] - start, -0.566 / 3, atol=1e-5)
    assert observation[structure["phase"]][0] == 1.0
    np.testing.assert_allclose(observation[structure["ref_vel"]], 0.0)


def test_pose_track_reference_orientation_is_a_unit_quaternion_and_starts_at_the_ee():
    env = PoseTrackEnv()
    observation, info = env.reset(seed=5)
    structure = env.observation_structure
    np.testing.assert_allclose(
        quat_to_matrix(observation[structure["ref_quat"]].astype(np.float64)),
        quat_to_matrix(observation[structure["ee_quat"]].astype(np.float64)),
        atol=1e-6,
    )
    np.testing.assert_allclose(info["orientation_error"], 0.0, atol=1e-9)


def test_reach_target_is_fixed_and_off_the_start():
    env = ReachEnv()
    _, info = env.reset(seed=2)
    target = info["reference_position"]
    _, _, _, _, info = env.step(np.zeros(15))
    np.testing.assert_array_equal(info["reference_position"], target)
    np.testing.assert_array_equal(info["reference_velocity"], 0.0)
    assert np.linalg.norm(info["position_error"]) > 0.02


def test_user_trajectories_as_callable_and_arrays():
    def circle(t):
        return 0.05 * np.array([np.cos(t) - 1, np.sin(t), 0]), 0.05 * np.array(
            [-np.sin(t), np.cos(t), 0]
        )

    env = TrackEnv(trajectory=circle)
    env.reset(seed=0)
    _, _, _, _, info = env.step(np.zeros(15))
    np.testing.assert_allclose(info["reference_velocity"], circle(env.dt)[1])
    times = np.array([0.0, 1.0, 2.0])
    positions = np.array([[0, 0, 0], [0.1, 0, 0], [0.1, 0.1, 0]])
    env = TrackEnv(trajectory=(times, positions))
    _, info = env.reset(seed=0)
    start = info["end_effector_position"]
    for _ in range(50):
        _, _, _, _, info = env.step(np.zeros(15))
    np.testing.assert_allclose(info["reference_position"] - start, [0.1, 0, 0])


def test_rgb_array_frame_shows_the_robot():
    env = TrackEnv(render_mode="rgb_array", width=320, height=240)
    env.reset(seed=0)
    frame = env.render()
    env.close()
    assert frame.shape == (240, 320, 3) and frame.dtype == np.uint8
    assert len(np.unique(frame.reshape(-1, 3), axis=0)) > 50
    yellow = (frame[..., 0] > 180) & (frame[..., 1] > 140) & (frame[..., 2] < 90)
    assert yellow.sum() > 200  # the hull modules are yellow


def test_record_video_wrapper_writes_a_file(tmp_path):
    pytest.importorskip("moviepy")  # the video extra
    env = gym.make("usm_gym/Track-v1", render_mode="rgb_array", width=160, height=120)
    env = gym.wrappers.RecordVideo(env, str(tmp_path), episode_trigger=lambda episode: True)
    env.reset(seed=0)
    for _ in range(10):
        env.step(env.action_space.sample())
    env.close()
    assert list(tmp_path.glob("*.mp4"))


@pytest.mark.parametrize("mode", ["sync", "async"])
def test_vector_envs_step(mode):
    envs = gym.make_vec("usm_gym/Track-v1", num_envs=2, vectorization_mode=mode)
    observations, _ = envs.reset(seed=0)
    observations, rewards, terminated, truncated, _ = envs.step(envs.action_space.sample())
    envs.close()
    assert observations.shape == (2, 49) and rewards.shape == (2,)
    assert not terminated.any()


@pytest.mark.rl
@pytest.mark.slow
def test_sb3_subproc_vec_env_steps():
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import SubprocVecEnv

    # "module:id" makes each fresh worker process import usm_gym (and so register its envs)
    envs = make_vec_env("usm_gym:usm_gym/Reach-v1", n_envs=2, vec_env_cls=SubprocVecEnv, seed=0)
    envs.reset()
    observations, rewards, dones, _ = envs.step(np.zeros((2, 15)))
    envs.close()
    assert observations.shape == (2, 49) and np.isfinite(rewards).all()


@pytest.mark.parametrize("env_class", [TrackEnv, PoseTrackEnv])
def test_observation_equals_the_simulation_state_in_f_i(env_class):
    env = env_class(current=[0.05, 0.02, 0.0])
    env.reset(seed=4)
    rng = np.random.default_rng(4)
    for _ in range(25):
        observation, _, _, _, _ = env.step(rng.uniform(-1, 1, 15))
    physics, structure = env.physics, env.observation_structure

    def group(name):
        return observation[structure[name]].astype(np.float64)

    R_IE, p_IE = physics.ee_pose()
    linear, angular = physics.base_velocity_body()
    np.testing.assert_allclose(group("joint_pos"), physics.joint_positions(), atol=1e-6)
    np.testing.assert_allclose(group("joint_vel"), physics.joint_velocities(), atol=1e-5)
    np.testing.assert_allclose(group("base_pos"), physics.base_position(), atol=1e-6)
    np.testing.assert_allclose(
        quat_to_matrix(group("base_quat")), physics.base_rotation(), atol=1e-6
    )
    np.testing.assert_allclose(group("base_lin_vel"), linear, atol=1e-5)
    np.testing.assert_allclose(group("base_ang_vel"), angular, atol=1e-5)
    np.testing.assert_allclose(group("ee_pos"), p_IE, atol=1e-6)
    np.testing.assert_allclose(quat_to_matrix(group("ee_quat")), R_IE, atol=1e-6)
    np.testing.assert_allclose(group("ee_twist"), physics.ee_twist(), atol=1e-5)
    assert group("base_quat")[0] >= 0.0 and group("ee_quat")[0] >= 0.0


def test_an_exact_state_observation_is_the_noise_free_one_in_float64():
    env = TrackEnv(sensor_noise="realistic")
    env.reset(seed=1)
    for _ in range(10):
        env.step(np.full(15, 0.3))
    state = env.physics_state()
    noisy = env.set_physics_state(*state)
    exact = env.set_physics_state(*state, exact=True)
    assert noisy.dtype == np.float32 and exact.dtype == np.float64
    structure = env.observation_structure
    position = env.physics.base_position()
    np.testing.assert_allclose(exact[structure["base_pos"]], position, atol=1e-12)
    np.testing.assert_allclose(exact[structure["joint_pos"]], env.physics.joint_positions(),
                               atol=1e-12)
    assert np.abs(noisy[structure["base_pos"]] - position).max() > 1e-5  # the noise is there
