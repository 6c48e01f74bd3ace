"""Kinematics against MuJoCo and finite differences (thesis ch. 2, sections 3.1-3.2, 3.5)."""

import mujoco
import numpy as np
import pytest
from conftest import random_configuration, random_rotation

from usm_gym import frames, kinematics, mjcf
from usm_gym.physics import USMPhysics
from usm_gym.robot import load_robot
from usm_gym.spatial import skew
from usm_gym.water import AddedMass


def place_randomly(physics, robot, rng):
    q = random_configuration(robot, rng)
    R_I0 = random_rotation(rng)
    p_I0 = rng.normal(size=3)
    physics.set_configuration(q, R_I0, p_I0)
    return q, R_I0, p_I0


def numerical_jacobian(pose_of, q, step=1e-6):
    """(6, n) finite-difference Jacobian of a pose function q -> (R, p): (dp/dq, omega/dq).

    Angular columns come from the skew-symmetric part of dR R^T (central differences).
    """
    columns = []
    for i in range(q.size):
        dq = np.zeros_like(q)
        dq[i] = step
        R_plus, p_plus = pose_of(q + dq)
        R_minus, p_minus = pose_of(q - dq)
        R, _ = pose_of(q)
        velocity = (p_plus - p_minus) / (2 * step)
        spin = (R_plus - R_minus) / (2 * step) @ R.T
        columns.append(np.concatenate([velocity, [spin[2, 1], spin[0, 2], spin[1, 0]]]))
    return np.array(columns).T


def test_forward_kinematics_matches_mujoco_poses(robot, vacuum, rng):
    for _ in range(20):
        q, R_I0, p_I0 = place_randomly(vacuum, robot, rng)
        link_frames = kinematics.forward_kinematics(robot, q)
        for i, name in enumerate(mjcf.LINK_NAMES):
            body = vacuum.data.body(name)
            np.testing.assert_allclose(
                R_I0 @ link_frames.rotations[i],
                frames.world_rotation_to_inertial(body.xmat.reshape(3, 3)),
                atol=1e-12,
            )
            np.testing.assert_allclose(
                p_I0 + R_I0 @ link_frames.positions[i],
                frames.world_vector_to_inertial(body.xpos),
                atol=1e-12,
            )
        R_IE, p_IE = vacuum.ee_pose()
        np.testing.assert_allclose(R_I0 @ link_frames.ee_rotation, R_IE, atol=1e-12)
        np.testing.assert_allclose(p_I0 + R_I0 @ link_frames.ee_position, p_IE, atol=1e-12)
        cobs = kinematics.link_cobs(robot, link_frames)
        for i, site in enumerate(mjcf.COB_SITE_NAMES):
            np.testing.assert_allclose(p_I0 + R_I0 @ cobs[i], vacuum.site_pose(site)[1], atol=1e-12)
        rotations, positions = kinematics.thruster_poses(robot, q)
        for i, site in enumerate(mjcf.THRUSTER_NAMES):
            R_site, p_site = vacuum.site_pose(site)
            np.testing.assert_allclose(R_I0 @ rotations[i], R_site, atol=1e-12)
            np.testing.assert_allclose(p_I0 + R_I0 @ positions[i], p_site, atol=1e-12)


def test_thrust_directions_follow_table_a3(robot):
    rotations, _ = kinematics.thruster_poses(robot, np.zeros(8))
    down, right, forward = [0, 0, 1], [0, 1, 0], [1, 0, 0]
    expected = [down, right, forward, forward, down, right, down]
    np.testing.assert_allclose(rotations[:, :, 0], expected, atol=1e-12)


def test_base_and_end_effector_jacobians_equal_finite_differences(robot, rng):
    def ee_in_base(q):
        link_frames = kinematics.forward_kinematics(robot, q)
        return link_frames.ee_rotation, link_frames.ee_position

    def ee_body(q):
        # body velocity: R_E0 (dp, omega) expressed in F_E, obtained by rotating the FD twist
        return ee_in_base(q)

    for _ in range(10):
        q = random_configuration(robot, rng)
        numeric = numerical_jacobian(ee_in_base, q)
        np.testing.assert_allclose(kinematics.base_jacobian(robot, q), numeric, atol=1e-8)
        R_0E = ee_body(q)[0]
        body = np.vstack([R_0E.T @ numeric[:3], R_0E.T @ numeric[3:]])
        np.testing.assert_allclose(kinematics.end_effector_jacobian(robot, q), body, atol=1e-8)


def test_spatial_jacobian_is_the_twist_of_the_base_origin(robot, rng):
    q = random_configuration(robot, rng)
    base = kinematics.base_jacobian(robot, q)
    p_E = kinematics.forward_kinematics(robot, q).ee_position
    # J_g^0 = [[I, -S(p_E)], [0, I]] J_g^S (eq. 2.11)
    transform = np.block([[np.eye(3), -skew(p_E)], [np.zeros((3, 3)), np.eye(3)]])
    np.testing.assert_allclose(transform @ kinematics.spatial_jacobian(robot, q), base, atol=1e-12)


def test_base_and_end_effector_jacobians_equal_mj_jac_site(robot, vacuum, rng):
    for _ in range(10):
        q, R_I0, _ = place_randomly(vacuum, robot, rng)
        joint_columns = vacuum.site_jacobian(vacuum.ee_site)[:, vacuum.joint_dofs]
        base = kinematics.base_jacobian(robot, q)
        np.testing.assert_allclose(
            np.vstack([R_I0 @ base[:3], R_I0 @ base[3:]]), joint_columns, atol=1e-12
        )
        R_IE, _ = vacuum.ee_pose()
        body = kinematics.end_effector_jacobian(robot, q)
        np.testing.assert_allclose(
            np.vstack([R_IE @ body[:3], R_IE @ body[3:]]), joint_columns, atol=1e-12
        )


def momentum_oracle(physics, added_mass: AddedMass | None = None):
    """GJM from MuJoCo's mass matrix (plus the water's, with ``added_mass``): zero momentum
    gives base twist = -M_bb^-1 M_bq qdot."""
    model, data = physics.model, physics.data
    mass_matrix = np.zeros((model.nv, model.nv))
    mujoco.mj_fullM(model, data, mass_matrix)
    if added_mass is not None:
        mass_matrix += added_mass.matrix(data)
    base, joints = physics.base_dofs, physics.joint_dofs
    jacobian = physics.site_jacobian(physics.ee_site)
    coupling = np.linalg.solve(mass_matrix[base, base], mass_matrix[base][:, joints])
    return jacobian[:, joints] - jacobian[:, base] @ coupling


def test_generalized_jacobian_equals_momentum_conservation_oracle(robot, vacuum, rng):
    worst = 0.0
    for _ in range(60):
        q, R_I0, _ = place_randomly(vacuum, robot, rng)
        oracle = momentum_oracle(vacuum)
        gjm = kinematics.generalized_jacobian(robot, q, R_I0)
        worst = max(worst, np.abs(gjm - oracle).max() / np.abs(oracle).max())
    assert worst < 1e-6


def test_hydrodynamic_generalized_jacobian_equals_the_body_plus_water_momentum_oracle(
    robot, vacuum, rng
):
    """The hydrodynamic GJM keeps the momentum of body plus entrained water zero: the oracle is
    MuJoCo's mass matrix plus the simulation's added mass (usm_gym.water.AddedMass), an
    implementation independent of the numpy reference's."""
    added_mass = AddedMass(vacuum.model, 1.0, robot.water_density)
    worst, rigid_gap = 0.0, 0.0
    for _ in range(30):
        q, R_I0, _ = place_randomly(vacuum, robot, rng)
        oracle = momentum_oracle(vacuum, added_mass)
        gjm = kinematics.generalized_jacobian(robot, q, R_I0, added_mass_coefficient=1.0)
        worst = max(worst, np.abs(gjm - oracle).max() / np.abs(oracle).max())
        rigid = kinematics.generalized_jacobian(robot, q, R_I0)
        rigid_gap = max(rigid_gap, np.abs(rigid - oracle).max() / np.abs(oracle).max())
    assert worst < 1e-10
    assert rigid_gap > 0.01  # the water matters: the rigid GJM misses it


def test_generalized_jacobian_differs_from_the_fixed_base_jacobian(robot):
    # a free-floating base must matter: the GJM is not the fixed-base J_m of eq. 3.2
    q = mjcf.keyframe_joint_positions("twitch")
    gjm = kinematics.generalized_jacobian(robot, q, np.eye(3))
    assert np.abs(gjm - kinematics.base_jacobian(robot, q)).max() > 0.1


def gjm_prediction_error(robot, timestep):
    """Drive the joints in vacuum; return (EE displacement, |GJM-integrated - simulated|) [m]."""
    model = mjcf.load_model(hydrodynamics=False)
    model.opt.gravity[:] = 0.0
    model.opt.timestep = timestep
    physics = USMPhysics(model)
    q0 = mjcf.keyframe_joint_positions("twitch")
    physics.set_configuration(q0)
    start = physics.ee_pose()[1]
    predicted = start.copy()
    amplitude = np.deg2rad([25, -20, 15, 30, -25, 20, 30, -35])
    for k in range(round(1.5 / timestep)):
        blend = 0.5 * (1.0 - np.cos(np.pi * min(1.0, k * timestep)))
        physics.set_servo_targets(q0 + blend * amplitude)
        gjm = kinematics.generalized_jacobian(
            robot, physics.joint_positions(), physics.base_rotation()
        )
        mujoco.mj_step(model, physics.data)
        # MuJoCo's Euler step moves qpos with the new qvel, so the prediction does too
        predicted += timestep * (gjm @ physics.joint_velocities())[:3]
    simulated = physics.ee_pose()[1]
    return np.linalg.norm(simulated - start), np.linalg.norm(predicted - simulated)


def test_integrated_gjm_predicts_simulated_end_effector_motion(robot):
    displacement, coarse = gjm_prediction_error(robot, 0.002)
    _, fine = gjm_prediction_error(robot, 0.0005)
    assert displacement > 0.1
    assert coarse < 5e-3 * displacement
    # what is left is the simulator's first-order time-stepping error: it shrinks with the step
    assert fine < coarse / 3


def test_com_and_cob_match_mujoco(robot, rng):
    physics = USMPhysics(mjcf.load_model())
    buoyant = USMPhysics(mjcf.load_model(buoyancy=True))
    for _ in range(10):
        q, R_I0, p_I0 = place_randomly(physics, robot, rng)
        buoyant.set_configuration(q, R_I0, p_I0)
        com = frames.world_vector_to_inertial(
            physics.data.subtree_com[physics.model.body("link0").id]
        )
        np.testing.assert_allclose(
            p_I0 + R_I0 @ kinematics.center_of_mass(robot, q), com, atol=1e-12
        )
        # the COB is the centroid of the buoyancy bodies, weighted by their lift
        ids = [buoyant.model.body(f"buoyancy{i}").id for i in range(9)]
        lift = (
            buoyant.model.body_gravcomp[ids] * buoyant.model.body_mass[ids]
            - buoyant.model.body_mass[ids]
        )
        cob = frames.world_vector_to_inertial(lift @ buoyant.data.xipos[ids] / lift.sum())
        np.testing.assert_allclose(
            p_I0 + R_I0 @ kinematics.center_of_buoyancy(robot, q), cob, atol=1e-12
        )


@pytest.mark.parametrize("restoring", [True, False])
def test_restoring_forces_match_mujoco_hydrostatics(rng, restoring):
    from usm_gym.robot import load_robot

    robot = load_robot(restoring=restoring)
    model = mjcf.load_model(restoring=restoring, buoyancy=True, hydrodynamics=False)
    physics = USMPhysics(model)
    for _ in range(10):
        q, R_I0, _ = place_randomly(physics, robot, rng)
        data = physics.data
        generalized = data.qfrc_passive - data.qfrc_bias  # gravity + buoyancy at rest
        base = generalized[physics.base_dofs]
        R_W0 = data.body("link0").xmat.reshape(3, 3)
        simulated = -np.concatenate([R_W0.T @ base[:3], base[3:]])  # g = -wrench, in F_0
        expected = kinematics.restoring_forces(robot, q, R_I0)
        np.testing.assert_allclose(expected, simulated, atol=1e-9)
        if not restoring:
            assert np.abs(expected).max() < 1e-9


def test_restoring_moment_rights_a_rolled_robot(robot):
    roll = np.deg2rad(20)
    R_I0 = np.array([[1, 0, 0], [0, np.cos(roll), -np.sin(roll)], [0, np.sin(roll), np.cos(roll)]])
    moment = -kinematics.restoring_forces(robot, np.zeros(8), R_I0)[3:]  # wrench on the base
    assert moment[0] < 0.0  # pendulum-stable: rolled right, pushed back left
    assert np.abs(moment[1:]).max() < 1e-12


def test_thrust_configuration_matrix_matches_mujoco(robot, rng):
    model = mjcf.load_model(hydrodynamics=False)
    model.opt.gravity[:] = 0.0
    physics = USMPhysics(model)
    for _ in range(5):
        q, _, _ = place_randomly(physics, robot, rng)
        B = kinematics.thrust_configuration_matrix(robot, q)
        R_W0 = physics.data.body("link0").xmat.reshape(3, 3)
        for i in range(robot.n_thrusters):
            thrusts = np.zeros(robot.n_thrusters)
            thrusts[i] = 1.0
            physics.set_thrusts(thrusts)
            mujoco.mj_forward(model, physics.data)
            base = physics.data.qfrc_actuator[physics.base_dofs]
            np.testing.assert_allclose(
                B[:, i], np.concatenate([R_W0.T @ base[:3], base[3:]]), atol=1e-12
            )


def test_straight_robot_cannot_roll_with_its_thrusters(robot):
    B = kinematics.thrust_configuration_matrix(robot, np.zeros(8))
    assert np.linalg.matrix_rank(B, tol=1e-9) == 5
    assert np.abs(B[3]).max() < 1e-12


@pytest.mark.parametrize(
    ("q", "R", "match"),
    [
        (np.zeros(7), np.eye(3), "q must have shape"),
        (np.full(8, np.nan), np.eye(3), "q must be finite"),
        (np.zeros(8), np.diag([1.0, 1.0, -1.0]), "rotation matrix"),
        (np.zeros(8), 2 * np.eye(3), "rotation matrix"),
        (np.zeros(8), np.eye(4), "R_I0 must have shape"),
    ],
)
def test_bad_input_raises_value_error_that_says_what_was_expected(robot, q, R, match):
    with pytest.raises(ValueError, match=match):
        kinematics.generalized_jacobian(robot, q, R)


def test_free_floating_base_jacobian_equals_momentum_oracle(robot, vacuum, rng):
    for _ in range(20):
        q, R_I0, _ = place_randomly(vacuum, robot, rng)
        mass_matrix = np.zeros((vacuum.model.nv, vacuum.model.nv))
        mujoco.mj_fullM(vacuum.model, vacuum.data, mass_matrix)
        base, joints = vacuum.base_dofs, vacuum.joint_dofs
        twist = -np.linalg.solve(mass_matrix[base, base], mass_matrix[base][:, joints])
        # MuJoCo's free joint: origin velocity in the world, angular velocity in the body frame
        oracle = np.vstack([frames.R_IW @ twist[:3], R_I0 @ twist[3:]])
        np.testing.assert_allclose(
            kinematics.free_floating_base_jacobian(robot, q, R_I0), oracle, atol=1e-10
        )


def test_non_finite_rotation_is_rejected(robot):
    rotation = np.eye(3)
    rotation[0, 0] = np.nan
    with pytest.raises(ValueError, match="finite rotation matrix"):
        kinematics.generalized_jacobian(robot, np.zeros(8), rotation)


def test_the_equilibrium_aware_jacobian_is_the_plant_s_slow_response_to_each_joint():
    """A hold from benchmarks/stability.py's random set (random 70), the base at its predicted
    equilibrium, thrusters off: each joint in turn ramps by 0.05 rad over 20 s (the base stays
    at its equilibrium tilt), then the end-effector's mean over the next 20 s (its residual
    swing averaged out) has moved by J_eq dq (C_a = 1, the plant's water) within 10 %
    (measured 2-3 %). The GJM (momentum alone) and the heading held fixed (the base turning
    only to re-tilt, the COM fixed: what an earlier version computed) miss it by far more."""
    from baselines.hydrostatics import equilibrium_orientation
    from baselines.stability import hold_env
    from usm_gym.spatial import matrix_to_quat

    q = np.random.default_rng(0).uniform(-0.4, 0.4, (71, 8))[70]
    robot = load_robot()
    R_eq = equilibrium_orientation(robot, q, np.eye(3))
    J_eq = kinematics.equilibrium_aware_jacobian(robot, q, R_eq, 1.0)
    gjm = kinematics.generalized_jacobian(robot, q, R_eq, 1.0)[:3]
    J_cm, J_cb = kinematics.center_jacobians(robot, q)
    com, cob = kinematics.mass_and_buoyancy_centers(robot, q)
    u = R_eq @ (cob - com) / np.linalg.norm(cob - com)
    tilt = -np.cross(u, (R_eq @ (J_cb - J_cm)).T).T / np.linalg.norm(cob - com)
    ee = kinematics.forward_kinematics(robot, q).ee_position
    heading_fixed = R_eq @ (kinematics.base_jacobian(robot, q)[:3] - J_cm) - np.cross(
        R_eq @ (ee - com), tilt.T).T
    env = hold_env()
    structure, steps = env.observation_structure, int(round(20.0 / env.dt))
    for joint in (0, 2, 4):
        observation, _ = env.reset(seed=0, options={"joint_pos": q,
                                                    "base_quat": matrix_to_quat(R_eq)})
        start_q, start_ee = observation[structure["joint_pos"]], observation[structure["ee_pos"]]
        action = np.zeros(env.action_space.shape)
        action[joint] = 0.05 / 20.0 / robot.max_joint_speed
        held = []
        for step in range(2 * steps):
            observation, *_ = env.step(action if step < steps else 0.0 * action)
            if step >= steps:
                held.append(observation[structure["ee_pos"]])
        dq = observation[structure["joint_pos"]] - start_q
        moved = np.mean(held, axis=0) - start_ee
        assert np.linalg.norm(moved - J_eq @ dq) < 0.1 * np.linalg.norm(moved)
        assert np.linalg.norm(moved - gjm @ dq) > 0.3 * np.linalg.norm(moved)
        assert np.linalg.norm(moved - heading_fixed @ dq) > 0.5 * np.linalg.norm(moved)


def test_without_restoring_forces_the_equilibrium_aware_jacobian_is_the_gjm(rng):
    flat = load_robot(restoring=False)  # no equilibrium: every momentum equation holds
    for coefficient in (None, 1.0):
        q, R = rng.uniform(-0.5, 0.5, 8), random_rotation(rng)
        np.testing.assert_allclose(
            kinematics.equilibrium_aware_jacobian(flat, q, R, coefficient),
            kinematics.generalized_jacobian(flat, q, R, coefficient)[:3], atol=1e-12,
        )


def test_center_jacobians_are_the_derivatives_of_the_centers(robot, rng):
    q = rng.uniform(-0.6, 0.6, 8)
    h = 1e-6
    for index, jacobian in enumerate(kinematics.center_jacobians(robot, q)):
        numeric = np.array([
            (kinematics.mass_and_buoyancy_centers(robot, q + h * e)[index]
             - kinematics.mass_and_buoyancy_centers(robot, q - h * e)[index]) / (2 * h)
            for e in np.eye(8)
        ]).T
        np.testing.assert_allclose(jacobian, numeric, atol=1e-9)


def test_the_plant_keeps_the_body_plus_water_momentum_and_so_its_momentum_centre():
    """Neutral buoyancy, no current and the water's drag and lift off: nothing outside pushes
    the robot, so the linear momentum of body plus entrained water (momentum_matrix with
    C_a = 1, from the observation of the simulated plant) stays zero while the arm moves, and
    the momentum centre x = p_c + int ^IR_0 (P / m - v_c) dt stays put while the centre of
    mass p_c does not (the water's momentum moves it). The rigid body's momentum alone is not
    kept. Measured (seed 3, 8 s): body 0.22 kg m/s, body plus water 0.010 (the plant's water is
    MuJoCo's velocity-dependent added-mass force plus usm_gym.water's implicit term, stepped by
    Euler: not exactly the design model's), centre of mass 2.7 mm, momentum centre 0.22 mm."""
    from baselines.policies import make_named_policy
    from usm_gym.envs import TrackEnv
    from usm_gym.spatial import quat_to_matrix
    from usm_gym.water import DRAG_AND_LIFT_COEFFICIENTS

    env = TrackEnv(trajectory="random", episode_seconds=8.0)
    env.model.geom_fluid[:, DRAG_AND_LIFT_COEFFICIENTS] = 0.0
    policy = make_named_policy("stable-hydro-damped", env)
    observation, _ = env.reset(seed=3)
    structure, robot, mass = env.observation_structure, env.robot, env.robot.total_mass
    water, start, truncated = np.zeros(3), None, False
    body_momentum, momentum, center_moved, momentum_center_moved = [], [], 0.0, 0.0
    while not truncated:
        get = {name: observation[part].astype(float) for name, part in structure.items()}
        R, q = quat_to_matrix(get["base_quat"]), get["joint_pos"]
        rates = np.concatenate([get["base_lin_vel"], get["base_ang_vel"], get["joint_vel"]])
        total = kinematics.momentum_matrix(robot, q, 1.0)[:3] @ rates
        rigid = kinematics.momentum_matrix(robot, q)[:3] @ rates
        center = get["base_pos"] + R @ kinematics.center_of_mass(robot, q)
        start = center.copy() if start is None else start
        center_moved = max(center_moved, np.linalg.norm(center - start))
        momentum_center_moved = max(momentum_center_moved,
                                    np.linalg.norm(center + water - start))
        momentum.append(np.linalg.norm(total))
        body_momentum.append(np.linalg.norm(rigid))
        water += R @ (total - rigid) / mass * env.dt
        observation, _, _, truncated, _ = env.step(policy.predict(observation)[0])
    assert max(body_momentum) > 0.1  # kg m/s: the arm swings the body back and forth
    assert max(momentum) < 0.1 * max(body_momentum)
    assert center_moved > 0.002 and momentum_center_moved < 0.2 * center_moved



def test_the_straight_arm_reaches_farthest_from_the_mass_centre_and_not_along_its_axis(robot, rng):
    """Why a head-on current costs accuracy (``benchmarks/current_heading.py``): with the mass
    centre held, the straight robot's end-effector cannot move further out along its axis.
    No configuration within the joint limits puts it farther from the centre of mass than the
    straight one (to 0.2 mm: the links' mass centres sit 3 cm below their axes), and at the
    straight configuration the joints move it across the axis only (first order)."""

    def tip_from_mass_centre(q):
        link_frames = kinematics.forward_kinematics(robot, q)
        return link_frames.ee_position - kinematics.frames_center_of_mass(robot, link_frames)

    straight = tip_from_mass_centre(np.zeros(8))
    reach = np.linalg.norm(straight)
    for _ in range(2000):
        q = random_configuration(robot, rng) * rng.uniform()
        assert np.linalg.norm(tip_from_mass_centre(q)) <= reach + 2e-4
    step = 1e-6
    jacobian = np.array([
        (tip_from_mass_centre(step * e) - tip_from_mass_centre(-step * e)) / (2 * step)
        for e in np.eye(8)
    ]).T  # (3, 8) in F_0: x along the axis
    assert np.abs(jacobian[0]).max() < 0.05 * np.abs(jacobian[1:]).max()
    assert np.abs(jacobian[1:]).max() > 1.0  # the joints do move the tip across the axis
