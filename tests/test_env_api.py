"""The environments' contract with Gymnasium and SB3 tooling: seeding, pickling, reset options,
argument checks, one time limit, divergence, the Task split and the physics step hook."""

import copy
import pickle

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.error import ResetNeeded

import usm_gym  # noqa: F401  (registers the environments)
from baselines import ReferencePolicy, evaluate
from usm_gym import mjcf
from usm_gym.envs import Task, TrackEnv, USMEnv
from usm_gym.spatial import quat_to_matrix


def run(env, actions, seed, options=None):
    observations = [env.reset(seed=seed, options=options)[0]]
    for action in actions:
        observations.append(env.step(action)[0])
    return np.array(observations)


ACTIONS = np.random.default_rng(0).uniform(-1, 1, (20, 15))


def test_seeded_reset_is_reproducible_after_an_episode_with_a_current():
    kwargs = {"trajectory": "random", "sensor_noise": "realistic", "current": "random"}
    fresh = run(TrackEnv(**kwargs), ACTIONS, seed=3)
    used = TrackEnv(**kwargs)
    run(used, ACTIONS, seed=11)  # another current in the episode before
    np.testing.assert_array_equal(run(used, ACTIONS, seed=3), fresh)


def test_evaluate_gives_the_same_result_on_a_fresh_and_a_used_env():
    kwargs = {"current": "random", "episode_seconds": 2.0}
    fresh = evaluate(ReferencePolicy(TrackEnv(**kwargs)), TrackEnv(**kwargs), seed=0)
    used = TrackEnv(**kwargs)
    evaluate(ReferencePolicy(used), used, seed=5)
    again = evaluate(ReferencePolicy(used), used, seed=0)
    assert again["rms_position_error_m"] == fresh["rms_position_error_m"]


def test_envs_pickle_and_copy_and_the_copies_behave_like_the_original():
    env = gym.make("usm_gym/Track-v1", current=[0.1, 0.0, 0.0], sensor_noise="realistic")
    expected = run(env, ACTIONS, seed=4)
    for clone in (pickle.loads(pickle.dumps(env)), copy.deepcopy(env)):
        np.testing.assert_array_equal(run(clone, ACTIONS, seed=4), expected)
        clone.unwrapped.data.qvel[:] = 1e6  # divergence detection survives the copy
        _, _, terminated, _, info = clone.step(np.zeros(15))
        assert terminated and info["diverged"]


@pytest.mark.parametrize(("corrupt", "index"), [("qpos", 0), ("qvel", 0)])
def test_mujoco_state_resets_count_as_divergence(corrupt, index):
    """MuJoCo resets a state with |qpos| or |qvel| > 1e10 and only warns; that ends the episode."""
    env = TrackEnv()
    env.reset(seed=0)
    getattr(env.data, corrupt)[index] = 1e11
    _, reward, terminated, truncated, info = env.step(np.zeros(15))
    assert terminated and info["diverged"] and not truncated
    assert info["reward_terms"]["divergence"] == -env.task.divergence_penalty
    assert np.isfinite(reward)


@pytest.mark.parametrize("seconds", [1.0, 5.0])
def test_episode_seconds_drive_truncation_through_gym_make(seconds):
    env = gym.make("usm_gym/Track-v1", episode_seconds=seconds)
    env.reset(seed=0)
    steps, truncated = 0, False
    while not truncated:
        _, _, terminated, truncated, info = env.step(np.zeros(15))
        steps += 1
        assert not terminated
    assert steps == round(seconds / 0.02) and info["time"] == pytest.approx(seconds)


def test_step_and_render_before_reset_say_so():
    env = TrackEnv(render_mode="rgb_array", width=64, height=48)
    with pytest.raises(ResetNeeded, match="reset"):
        env.step(np.zeros(15))
    with pytest.raises(ResetNeeded, match="reset"):
        env.render()


@pytest.mark.parametrize(
    ("action", "match"),
    [
        (np.array(["0.1"] * 15), "numeric"),
        (np.ones(15, dtype=bool), "numeric"),
        (np.array([object()] * 15), "numeric"),
        (np.zeros((1, 15)), "shape"),
        (np.full(15, np.inf), "finite"),
    ],
)
def test_non_numeric_actions_are_refused(action, match):
    env = TrackEnv()
    env.reset(seed=0)
    with pytest.raises(ValueError, match=match):
        env.step(action)


def test_reset_options_set_the_start_pose():
    env = TrackEnv()
    q = np.deg2rad([10, -20, 15, 25, -10, 20, -15, 30])
    tilt = np.deg2rad(30)
    base_quat = np.array([np.cos(tilt / 2), 0.0, np.sin(tilt / 2), 0.0])
    observation, info = env.reset(seed=0, options={"joint_pos": q, "base_quat": base_quat})
    structure = env.observation_structure
    np.testing.assert_allclose(observation[structure["joint_pos"]], q, atol=1e-6)
    np.testing.assert_allclose(
        quat_to_matrix(observation[structure["base_quat"]].astype(np.float64)),
        quat_to_matrix(base_quat),
        atol=1e-6,
    )
    np.testing.assert_allclose(env.physics.joint_positions(), q)
    np.testing.assert_allclose(info["position_error"], 0.0, atol=1e-12)  # reference from here
    for _ in range(25):  # the servos hold the start configuration
        env.step(np.zeros(15))
    np.testing.assert_allclose(env.physics.joint_positions(), q, atol=2e-3)
    # without options, the next reset is back at the twitch keyframe
    env.reset(seed=0)
    np.testing.assert_allclose(env.physics.joint_positions(), mjcf.keyframe_joint_positions())


def test_random_trajectories_from_a_rotated_start_stay_reachable():
    """The random reference is the free-floating motion of the rotated robot: tracking it with
    the reference policy in vacuum-like conditions stays within centimetres."""
    tilt = np.deg2rad(40)
    options = {"base_quat": [np.cos(tilt / 2), 0.0, 0.0, np.sin(tilt / 2)]}
    env = TrackEnv(trajectory="random", hydrostatics=False, hydrodynamics=False, episode_seconds=8)
    env.reset(seed=1, options=options)
    reference = env.task.trajectory
    moved = np.linalg.norm(reference(reference.end).position)
    policy = ReferencePolicy(env, feedback="none", attitude_damping=False)
    from baselines import rollout

    record = rollout(policy, env, seed=1, options=options)
    final = np.linalg.norm(record.position_error[-1])
    assert moved > 0.1 and final < 0.1 * moved


@pytest.mark.parametrize(
    ("options", "match"),
    [
        ({"joint_angles": np.zeros(8)}, "unknown reset options \\['joint_angles'\\]; valid"),
        ({"joint_pos": np.zeros(7)}, "shape \\(8,\\)"),
        ({"joint_pos": np.full(8, 2.0)}, "within the joint limits"),
        ({"base_quat": [2.0, 0, 0, 0]}, "unit quaternion"),
        ({"servo_target": np.full(8, np.nan)}, "finite"),
        ({"joint_pos": ["0.1"] * 8}, "joint_pos'\\] must hold real numbers"),
        ({"base_quat": ["1", "0", "0", "0"]}, "base_quat'\\] must hold real numbers"),
        ({"base_quat": [True, False, False, False]}, "must hold real numbers"),
    ],
)
def test_bad_reset_options_are_refused_before_anything_moves(options, match):
    env = TrackEnv()
    env.reset(seed=0)
    before = env.data.qpos.copy()
    with pytest.raises(ValueError, match=match):
        env.reset(seed=0, options=options)
    np.testing.assert_array_equal(env.data.qpos, before)


class HoldStillTask(Task):
    """A task defined outside the package: hold the end-effector where it starts, with a
    reward of its own (negative squared error)."""

    default_trajectory = "thesis"
    default_episode_seconds = 1.0

    def __init__(self, hold_weight: float = 1.0, **kwargs) -> None:
        super().__init__(**kwargs)
        self.hold_weight = hold_weight

    def make_trajectory(self, start):
        from usm_gym.trajectories import FunctionTrajectory

        return FunctionTrajectory(lambda t: (np.zeros(3), np.zeros(3)), 0.0, 0.0)

    def reward_terms(self, outcome):
        return {"hold": -self.hold_weight * float(self.position_error @ self.position_error)}


class HoldStillEnv(USMEnv):
    task_class = HoldStillTask


def test_a_task_s_own_kwargs_reach_it_through_the_env():
    """``hold_weight`` is the new task's alone: USMEnv routes it there, copies keep it, and an
    unknown kwarg lists the env's and the task's."""
    import copy

    env = HoldStillEnv(hydrostatics=False, hold_weight=3.0, episode_seconds=0.5)
    assert env.task.hold_weight == 3.0 and env.episode_seconds == 0.5
    assert copy.deepcopy(env).task.hold_weight == 3.0
    with pytest.raises(ValueError, match="unknown kwargs \\['gravity'\\] for HoldStillEnv.*"
                       "task kwargs \\(HoldStillTask\\): \\['hold_weight', 'trajectory'"):
        HoldStillEnv(gravity=0.0)


def test_a_new_task_needs_no_change_to_the_env():
    env = HoldStillEnv(hydrostatics=False)
    env.reset(seed=0)
    action = np.zeros(15)
    action[0] = 1.0
    steps = 0
    while True:
        _, reward, _, truncated, info = env.step(action)
        steps += 1
        if truncated:
            break
    error = info["position_error"]
    assert steps == 50 and list(info["reward_terms"]) == ["hold"]
    assert reward == pytest.approx(-error @ error) and reward < -1e-4


def test_physics_step_hook_applies_an_external_force_every_physics_step():
    """10 N along F_I's x on the base of the neutrally buoyant robot, fluid off: the robot's
    centre of mass moves along x only, by F/m dt^2 N (N + 1) / 2 after N semi-implicit Euler
    steps (F t^2 / 2m to within 1/N), so the hook acted at every one of them."""
    env = TrackEnv(hydrostatics=False, hydrodynamics=False)
    env.reset(seed=0)
    base = env.model.body("link0").id
    calls = []

    def push(model, data):
        calls.append(data.time)
        data.xfrc_applied[base, :3] = [10.0, 0.0, 0.0]  # F_I's x is the world's x

    env.add_physics_step_hook(push)
    start = env.data.subtree_com[base].copy()
    for _ in range(25):
        env.step(np.zeros(15))
    n, dt = 25 * env.frame_skip, env.model.opt.timestep
    expected = 10.0 / env.model.body_subtreemass[base] * dt**2 * n * (n + 1) / 2
    moved = env.data.subtree_com[base] - start
    assert len(calls) == 25 * env.frame_skip
    assert moved[0] == pytest.approx(expected, rel=1e-6)
    assert np.abs(moved[1:]).max() < 1e-6
    with pytest.raises(ValueError, match="callable"):
        env.add_physics_step_hook("push")


def test_still_water_probability_mixes_calm_episodes_into_random_currents():
    calm = TrackEnv(current="random", still_water_probability=1.0)
    calm.reset(seed=0)
    np.testing.assert_array_equal(calm.current, 0.0)
    speeds = []
    mixed = TrackEnv(current="random", still_water_probability=0.5)
    for seed in range(40):
        mixed.reset(seed=seed)
        speeds.append(np.linalg.norm(mixed.current))
    assert 10 <= sum(speed == 0.0 for speed in speeds) <= 30
    with pytest.raises(ValueError, match="still_water_probability"):
        TrackEnv(current="random", still_water_probability=1.5)


@pytest.mark.parametrize("dtype", ["float16", ">f8", ">f4", "int8", "uint8"])
def test_actions_of_every_numeric_dtype_act_as_their_float64_values(dtype):
    """float16 and big-endian arrays are converted, not handed to the compiled step."""
    action = np.arange(-7.0, 8.0) / 8.0  # exact in every float dtype
    if dtype in ("int8", "uint8"):
        action = np.zeros(15) if dtype == "uint8" else np.sign(action)
    converted, reference = TrackEnv(), TrackEnv()
    converted.reset(seed=0)
    reference.reset(seed=0)
    observed, *_ = converted.step(action.astype(dtype))
    expected, *_ = reference.step(action.astype(np.float64))
    np.testing.assert_array_equal(observed, expected)


def test_human_rendering_without_a_display_is_refused_up_front(monkeypatch):
    monkeypatch.setattr("sys.platform", "linux")
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    with pytest.raises(ValueError, match="needs a display .*use 'rgb_array'"):
        TrackEnv(render_mode="human")


@pytest.mark.rl
def test_reward_terms_are_also_flat_info_keys_that_monitor_logs():
    from stable_baselines3.common.monitor import Monitor

    env = Monitor(
        gym.make("usm_gym/TrackResidual-v1", episode_seconds=0.1),
        info_keywords=("reward_tracking", "reward_residual"),
    )
    env.reset(seed=0)
    done = False
    while not done:
        residual = np.full(env.action_space.shape, 0.2, dtype=np.float32)
        _, reward, terminated, truncated, info = env.step(residual)
        done = terminated or truncated
    terms = info["reward_terms"]
    assert {f"reward_{name}" for name in terms} <= set(info)
    assert all(info[f"reward_{name}"] == value for name, value in terms.items())
    assert reward == pytest.approx(sum(terms.values()))
    assert info["episode"]["reward_residual"] == terms["residual"]  # Monitor's record
