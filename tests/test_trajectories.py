"""Reference trajectories: the thesis maneuver's numbers and the reachability of random ones."""

import mujoco
import numpy as np
import pytest

from usm_gym import mjcf, trajectories
from usm_gym.physics import USMPhysics
from usm_gym.spatial import rotation_vector

TWITCH = mjcf.keyframe_joint_positions("twitch")


def test_thesis_maneuver_moves_back_left_up_by_56_6_cm_between_1_and_7_s():
    maneuver = trajectories.thesis_maneuver()
    assert maneuver(0.9).position == pytest.approx(np.zeros(3))
    end = maneuver(7.0).position
    assert end.sum() == pytest.approx(-0.566)
    assert np.all(end < 0)  # -x back, -y left, -z up (F_I is z down)
    np.testing.assert_array_equal(maneuver(7.0).velocity, 0.0)
    assert maneuver.phase(4.0) == pytest.approx(0.5)


@pytest.mark.parametrize("speed_scale", [0.25, 1.0, 3.0])
def test_position_reference_is_the_integral_of_the_velocity_reference(speed_scale):
    maneuver = trajectories.thesis_maneuver(speed_scale)
    times = np.linspace(0.0, 30.0, 60001)
    samples = maneuver.sample(times)
    integral = np.cumsum(samples[:-1, 3:6] + samples[1:, 3:6], axis=0) * 0.5 * (times[1] - times[0])
    np.testing.assert_allclose(samples[1:, :3], integral, atol=1e-7)  # trapezoid rule error
    assert np.abs(samples[:, 3:6]).max() == pytest.approx(maneuver.peak_speed / np.sqrt(3))


def test_trapezoid_rejects_too_long_ramps():
    with pytest.raises(ValueError, match="ramp"):
        trajectories.SmoothTrapezoidTrajectory(np.ones(3), start=0.0, end=1.0, ramp=0.8)


def test_sampled_trajectory_interpolates_and_holds():
    times = np.array([0.0, 1.0, 2.0])
    positions = np.array([[0.0, 0, 0], [1.0, 0, 0], [1.0, 2.0, 0]])
    trajectory = trajectories.SampledTrajectory(times, positions)
    np.testing.assert_allclose(trajectory(0.5).position, [0.5, 0, 0])
    np.testing.assert_allclose(trajectory(5.0).position, [1.0, 2.0, 0])
    np.testing.assert_array_equal(trajectory(5.0).velocity, 0.0)
    with pytest.raises(ValueError, match="increasing"):
        trajectories.SampledTrajectory(times[::-1], positions)
    with pytest.raises(ValueError, match="positions must have shape"):
        trajectories.SampledTrajectory(times, positions[:, :2])


def test_function_trajectory_checks_what_the_callable_returns():
    good = trajectories.FunctionTrajectory(lambda t: (np.ones(3) * t, np.ones(3)), 0.0, 1.0)
    np.testing.assert_allclose(good(2.0).position, 2.0)
    bad = trajectories.FunctionTrajectory(lambda t: t, 0.0, 1.0)
    with pytest.raises(ValueError, match="must return"):
        bad(0.0)


def test_random_trajectories_are_reachable_by_the_simulated_free_floating_robot(robot):
    """Drive MuJoCo's robot (vacuum) along the same joint path: the end-effector must end up
    where the trajectory says. Zero momentum makes the pose depend on the joint path only, so
    the servos' lag does not matter once they settle."""
    rng = np.random.default_rng(11)
    path = trajectories.random_joint_path(robot, rng, TWITCH, start=0.5, duration=3.0)
    reference = trajectories.free_floating_trajectory(robot, path, np.arange(0.0, 3.55, 0.05))
    model = mjcf.load_model(hydrodynamics=False)
    model.opt.gravity[:] = 0.0
    physics = USMPhysics(model)
    physics.set_configuration(TWITCH)
    R_0, p_0 = physics.ee_pose()
    for k in range(round(4.5 / model.opt.timestep)):
        physics.set_servo_targets(path(k * model.opt.timestep))
        mujoco.mj_step(model, physics.data)
    R_E, p_E = physics.ee_pose()
    end = reference(reference.end)
    displacement = np.linalg.norm(end.position)
    assert displacement > 0.05
    assert np.linalg.norm(p_E - p_0 - end.position) < 0.01 * displacement
    assert np.linalg.norm(rotation_vector(R_E @ R_0.T) - end.rotation) < 0.01


def test_random_trajectories_depend_on_the_seed_only(robot):
    first = trajectories.random_reachable_trajectory(robot, np.random.default_rng(3), TWITCH)
    again = trajectories.random_reachable_trajectory(robot, np.random.default_rng(3), TWITCH)
    other = trajectories.random_reachable_trajectory(robot, np.random.default_rng(4), TWITCH)
    assert np.array_equal(first.values, again.values)
    assert not np.array_equal(first.values, other.values)
    assert first.start == pytest.approx(1.0) and first.end == pytest.approx(7.0)
