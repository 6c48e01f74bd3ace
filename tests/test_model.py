"""The MJCF: elements, Appendix A numbers, variants, servo response, numerical health."""

import mujoco
import numpy as np
import pytest

from usm_gym import mjcf
from usm_gym.physics import USMPhysics
from usm_gym.robot import load_robot


def test_scene_compiles_with_every_named_element():
    model = mjcf.load_model()
    kinds = {
        mujoco.mjtObj.mjOBJ_BODY: mjcf.LINK_NAMES,
        mujoco.mjtObj.mjOBJ_JOINT: (mjcf.ROOT_JOINT, *mjcf.JOINT_NAMES),
        mujoco.mjtObj.mjOBJ_SITE: (mjcf.EE_SITE, *mjcf.COB_SITE_NAMES, *mjcf.THRUSTER_NAMES),
        mujoco.mjtObj.mjOBJ_ACTUATOR: (*mjcf.SERVO_NAMES, *mjcf.THRUSTER_NAMES),
        mujoco.mjtObj.mjOBJ_KEY: mjcf.KEYFRAMES,
    }
    for kind, names in kinds.items():
        for name in names:
            assert mujoco.mj_name2id(model, kind, name) >= 0, (kind, name)
    assert model.nu == 15 and model.nv == 14


def test_joint_axes_alternate_yaw_and_pitch(robot):
    for i, axis in enumerate(robot.joint_axes, start=1):
        assert np.array_equal(axis, [0, 0, 1] if i % 2 else [0, 1, 0])


def test_appendix_a_totals(robot):
    assert robot.total_mass == pytest.approx(81.3, abs=1e-9)
    assert robot.length == pytest.approx(3.3, abs=1e-9)
    # each link neutrally buoyant: V_i = m_i / rho (thesis Assumption 6; Table A.1's volume
    # column shows 10 m_i)
    np.testing.assert_allclose(robot.volumes * robot.water_density, robot.masses, rtol=1e-12)


def test_full_inertia_tensors_survive_compilation(robot):
    # Table A.2, link 2: products of inertia must come back after MuJoCo's principal-axis split
    expected = np.array(
        [
            [0.0487, -9.456e-5, -9.513e-5],
            [-9.456e-5, 0.3479, -1.017e-6],
            [-9.513e-5, -1.017e-6, 0.3479],
        ]
    )
    np.testing.assert_allclose(robot.inertias[2], expected, atol=1e-9)


def test_com_hangs_below_centre_line_and_restoring_free_variant():
    assert load_robot().coms[[2, 4, 6], 2] == pytest.approx([0.070] * 3)
    free = load_robot(restoring=False)
    assert np.all(free.coms[:, 2] == 0.0)
    np.testing.assert_array_equal(free.coms[:, 0], load_robot().coms[:, 0])


def test_upright_base_is_180_degrees_about_world_x():
    model = mjcf.load_model()
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("twitch").id)
    np.testing.assert_allclose(data.qpos[3:7], [0, 1, 0, 0])
    np.testing.assert_allclose(data.qpos[7:], np.deg2rad([0, 5, 0, -5, 0, 5, 0, -5]))
    mujoco.mj_forward(model, data)
    assert USMPhysics(model, data).base_rotation() == pytest.approx(np.eye(3))


def test_buoyancy_bodies_lift_each_link_volume_at_its_cob():
    model = mjcf.load_model(buoyancy=True)
    lift = model.body_gravcomp * model.body_mass - model.body_mass  # net upward force / g
    robot = load_robot()
    for i, volume in enumerate(robot.volumes):
        body = model.body(f"buoyancy{i}")
        assert body.parentid[0] == model.body(f"link{i}").id
        np.testing.assert_allclose(body.pos, robot.cobs[i])
        assert lift[body.id] == pytest.approx(robot.water_density * volume, rel=1e-12)


def fitted_time_constant(times: np.ndarray, response: np.ndarray) -> float:
    """Least-squares tau of y = 1 - exp(-t / tau) over the 5 %-95 % part of a unit step."""
    mask = (response > 0.05) & (response < 0.95)
    slope = np.polyfit(times[mask], np.log(1.0 - response[mask]), 1)[0]
    return -1.0 / slope


@pytest.mark.parametrize("joint", [2, 5])
def test_servo_is_first_order_with_100_ms_time_constant(joint):
    physics = USMPhysics(mjcf.load_model(buoyancy=True))
    q0 = mjcf.keyframe_joint_positions("twitch")
    physics.set_configuration(q0)
    target = q0.copy()
    target[joint - 1] += 0.1
    physics.set_servo_targets(target)
    times, response = [], []
    for _ in range(500):
        mujoco.mj_step(physics.model, physics.data)
        times.append(physics.data.time)
        response.append((physics.joint_positions()[joint - 1] - q0[joint - 1]) / 0.1)
    tau = fitted_time_constant(np.array(times), np.array(response))
    assert 0.090 <= tau <= 0.110
    assert response[-1] == pytest.approx(1.0, abs=0.01)


def test_one_second_of_random_controls_raises_no_warning(rng):
    model = mjcf.load_model(buoyancy=True)
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("twitch").id)
    low, high = model.actuator_ctrlrange.T
    for _ in range(50):
        data.ctrl[:] = rng.uniform(low, high)
        mujoco.mj_step(model, data, 10)
    assert data.time == pytest.approx(1.0)
    assert all(warning.number == 0 for warning in data.warning)
    assert np.isfinite(data.qpos).all()


def test_asset_lookup_lists_valid_names():
    with pytest.raises(ValueError, match="usm.xml"):
        mjcf.asset_path("nope.xml")
