"""The water model: implicit strip-theory added mass and cross-flow drag (usm_gym.water)."""

from __future__ import annotations

import math

import gymnasium as gym
import mujoco
import numpy as np
import pytest

from baselines import ReferencePolicy, rollout, tracking_metrics
from usm_gym import mjcf, mujoco_c, trajectories
from usm_gym.envs import TrackEnv
from usm_gym.water import (
    AddedMass,
    WaterModel,
    apply_water_model,
    blunt_coefficient,
    link_added_inertia,
)

RADIUS, HALF_LENGTH, MASS = 0.085, 0.3, 13.6
ROD = f"""
<mujoco>
  <option timestep="0.002" density="1000" viscosity="0" gravity="0 0 0"/>
  <worldbody>
    <body name="rod">
      <freejoint/>
      <!-- turned about the axis, whose two other moments are equal: the same inertia, but
           MuJoCo then stores the free body's mass matrix in full, as the added mass needs -->
      <inertial pos="0 0 0" quat="0.7071068 0.7071068 0 0" mass="{MASS}"
                diaginertia="0.05 0.4 0.4"/>
      <geom name="hull" type="cylinder" size="{RADIUS} {HALF_LENGTH}" zaxis="1 0 0"
            fluidshape="ellipsoid" fluidcoef="0 0 0 0 0" density="0" contype="0" conaffinity="0"/>
    </body>
  </worldbody>
</mujoco>
"""


def _rod() -> tuple[mujoco.MjModel, mujoco.MjData, AddedMass]:
    model = mujoco.MjModel.from_xml_string(ROD)
    apply_water_model(model, WaterModel(drag_coefficient=0.0), geom_names=("hull",))
    added = AddedMass(model, 1.0, 1000.0, geom_names=("hull",))
    return model, mujoco.MjData(model), added


def _step(model, data, added: AddedMass | None) -> None:
    mujoco.mj_step1(model, data)
    if added is not None:
        added.apply(data)
    mujoco.mj_step2(model, data)


def test_strip_theory_numbers():
    model = mjcf.load_model()
    mass, inertia = link_added_inertia(model, 1.0, 1000.0)
    geom = model.geom("link0")
    length = 2 * geom.size[1]
    assert mass[0] == pytest.approx(1000 * math.pi * geom.size[0] ** 2 * length)
    assert inertia[0] == pytest.approx(mass[0] * length**2 / 12)
    assert mass.sum() == pytest.approx(75.0, abs=0.5)  # about the robot's own 81.3 kg
    half, _ = link_added_inertia(model, 0.5, 1000.0)
    np.testing.assert_allclose(half, mass / 2)


@pytest.mark.parametrize("axis", range(6))
def test_a_rod_pushed_from_rest_accelerates_at_force_over_mass_plus_added_mass(axis):
    """Force along the rod's x (axial), y, z, then torque about x (roll), y, z (pitch, yaw)."""
    model, data, added = _rod()
    m_a, i_a = added.masses[0], added.inertias[0]
    expected_inertia = [MASS, MASS + m_a, MASS + m_a, 0.05, 0.4 + i_a, 0.4 + i_a][axis]
    wrench = np.zeros(6)
    wrench[axis] = 10.0
    data.xfrc_applied[1] = wrench  # world frame; the rod starts aligned with it
    _step(model, data, added)
    acceleration = np.concatenate([data.qacc[:3], data.qacc[3:]])[axis]
    assert acceleration == pytest.approx(10.0 / expected_inertia, rel=1e-6)
    _step(model, data, None)  # MuJoCo alone: the fluid's inertia is missing
    plain = np.concatenate([data.qacc[:3], data.qacc[3:]])[axis]
    if axis not in (0, 3):
        assert plain == pytest.approx(10.0 / [MASS, MASS, MASS, 0.05, 0.4, 0.4][axis], rel=1e-3)


def _free_usm() -> tuple[mujoco.MjModel, mujoco.MjData]:
    """The USM without gravity, servos, joint damping, drag, lift or viscosity: only inertia."""
    model = mjcf.load_model()
    apply_water_model(model, WaterModel(drag_coefficient=0.0))
    geoms = [model.geom(name).id for name in mjcf.LINK_NAMES]
    model.geom_fluid[geoms, 1:6] = 0.0
    model.opt.viscosity = 0.0
    model.opt.gravity[:] = 0.0
    model.dof_damping[:] = 0.0
    model.opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_ACTUATION
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("twitch").id)
    data.qvel[:] = np.random.default_rng(3).normal(0.0, 0.4, model.nv)
    return model, data


def _kinetic_energy(model, data, added: AddedMass) -> float:
    mass_matrix = np.zeros((model.nv, model.nv))
    mujoco.mj_fullM(model, data, mass_matrix)
    return 0.5 * data.qvel @ (mass_matrix + added.matrix(data)) @ data.qvel


def _energy_drift(timestep: float, implicit: bool) -> float:
    """Largest relative change of body-plus-fluid kinetic energy over 2 s of free motion."""
    model, data = _free_usm()
    model.opt.timestep = timestep
    added = AddedMass(model, 1.0, model.opt.density)
    mujoco.mj_forward(model, data)
    start = _kinetic_energy(model, data, added)
    drift = 0.0
    for _ in range(round(2.0 / timestep)):
        _step(model, data, added if implicit else None)
        mujoco.mj_forward(model, data)
        drift = max(drift, abs(_kinetic_energy(model, data, added) / start - 1.0))
    return drift


def test_body_plus_fluid_kinetic_energy_is_conserved_in_free_motion():
    """Rates of about 0.4 (m/s, rad/s) on every dof. The drift is Euler's first-order error in
    the explicit velocity terms (it halves with the step: 1.5 % at 2 ms, 0.7 % at 1 ms); without
    the implicit term the ellipsoid model's velocity terms alone change the energy by far more."""
    fine, coarse = _energy_drift(0.001, True), _energy_drift(0.002, True)
    assert fine < 0.01
    assert 1.6 < coarse / fine < 2.4  # first order in the step: an integration error
    assert _energy_drift(0.002, False) > 5 * coarse


def _momentum_drift(timestep: float, implicit: bool) -> float:
    """Largest momentum of body plus fluid over 1 s from zero, relative to the joints' share."""
    model, data = _free_usm()
    model.opt.timestep = timestep
    added = AddedMass(model, 1.0, model.opt.density)
    mujoco.mj_forward(model, data)
    mass_matrix = np.zeros((model.nv, model.nv))

    def generalized_inertia() -> np.ndarray:
        mujoco.mj_fullM(model, data, mass_matrix)
        return mass_matrix + added.matrix(data)

    inertia = generalized_inertia()
    joints = slice(6, model.nv)
    data.qvel[:6] = -np.linalg.solve(inertia[:6, :6], inertia[:6, joints] @ data.qvel[joints])
    scale = np.abs(inertia[:6, joints] @ data.qvel[joints]).max()
    worst = 0.0
    for _ in range(round(1.0 / timestep)):
        _step(model, data, added if implicit else None)
        mujoco.mj_forward(model, data)
        generalized = generalized_inertia() @ data.qvel
        # linear rows: world axes; angular rows: about the base origin in the base frame
        angular = data.xmat[1].reshape(3, 3) @ generalized[3:6]
        angular += np.cross(data.xpos[1], generalized[:3])
        worst = max(worst, np.abs(generalized[:3]).max(), np.abs(angular).max())
    return worst / scale


def test_zero_momentum_of_body_plus_fluid_is_kept():
    """With the joints moving and nothing external, the momentum of (M + M_A) stays zero (the
    oracle for the hydrodynamic GJM), to Euler's first-order error, which is about the rigid
    robot's own (5.6e-4 at 2 ms)."""
    fine, coarse = _momentum_drift(0.001, True), _momentum_drift(0.002, True)
    assert coarse < 1e-3
    assert 1.6 < coarse / fine < 2.4
    assert _momentum_drift(0.002, False) > 20 * coarse


@pytest.mark.parametrize("c_library", [True, False], ids=["mujoco-c", "python-loop"])
def test_compiled_added_mass_steps_equal_the_numpy_reference(c_library, monkeypatch):
    """One compiled step (composite inertias, C or Python loop) against ``AddedMass.apply``
    (explicit rows) followed by mj_step2, mj_step1: the accelerations, which solve
    (M + M_A) qacc = forces - bias, and the next state agree to rounding."""
    if not c_library:
        monkeypatch.setattr(mujoco_c, "c_functions", lambda: None)
    model = mjcf.load_model(buoyancy=True)
    apply_water_model(model, WaterModel())
    model.opt.wind[:] = [0.15, -0.1, 0.02]
    data, reference = mujoco.MjData(model), mujoco.MjData(model)
    rng = np.random.default_rng(0)
    added = AddedMass(model, 1.0, model.opt.density)
    steps = added.compiled_steps(data)
    for _ in range(5):
        data.qpos[7:] = rng.uniform(-0.8, 0.8, 8)
        data.qpos[3:7] = rng.normal(size=4)
        data.qpos[3:7] /= np.linalg.norm(data.qpos[3:7])
        data.qvel[:] = rng.normal(0, 0.5, model.nv)
        mujoco.mj_step1(model, data)
        mujoco.mj_copyData(reference, model, data)
        added.apply(reference)
        mujoco.mj_step2(model, reference)
        without = mujoco.MjData(model)
        mujoco.mj_copyData(without, model, data)
        mujoco.mj_step2(model, without)
        mujoco.mj_step1(model, reference)
        steps(1)
        np.testing.assert_allclose(data.qacc, reference.qacc, rtol=1e-10, atol=1e-10)
        np.testing.assert_allclose(data.qvel, reference.qvel, rtol=1e-10, atol=1e-12)
        np.testing.assert_allclose(data.qpos, reference.qpos, rtol=0, atol=1e-12)
        assert np.abs(without.qacc - reference.qacc).max() > 1e-2  # the added mass acts


def test_a_body_whose_mass_matrix_mujoco_keeps_diagonal_is_refused():
    """A lone free body with its inertial frame along the body frame is 'simple' to MuJoCo: its
    sparse mass matrix has no room for the added mass's couplings (lateral mass only, in world
    axes once the body turns), so AddedMass refuses it instead of dropping them."""
    simple = ROD.replace('quat="0.7071068 0.7071068 0 0" ', "")
    model = mujoco.MjModel.from_xml_string(simple)
    assert len(mujoco.MjData(model).M) == model.nv  # diagonal
    with pytest.raises(ValueError, match="body 'rod' as a diagonal"):
        AddedMass(model, 1.0, 1000.0, geom_names=("hull",))


def test_the_mujoco_c_library_is_found_here():
    """The compiled loop calls MuJoCo from the library the bindings loaded, not a copy."""
    functions = mujoco_c.c_functions()
    assert functions is not None
    model = mujoco.MjModel.from_xml_string(ROD)
    data = mujoco.MjData(model)
    data.qvel[0] = 1.0
    expected = mujoco.MjData(model)
    mujoco.mj_copyData(expected, model, data)
    mujoco.mj_step(model, expected)
    added = AddedMass(model, 0.0, 1000.0, geom_names=("hull",))  # C_a = 0: plain MuJoCo steps
    mujoco.mj_step1(model, data)
    added.compiled_steps(data)(1)
    np.testing.assert_array_equal(data.qpos, expected.qpos)


def test_added_mass_matrix_matches_mujoco_geom_jacobians():
    model = mjcf.load_model()
    data = mujoco.MjData(model)
    data.qpos[7:] = np.random.default_rng(1).uniform(-0.8, 0.8, 8)
    mujoco.mj_forward(model, data)
    added = AddedMass(model, 1.0, 1000.0)
    expected = np.zeros((model.nv, model.nv))
    for i, name in enumerate(mjcf.LINK_NAMES):
        geom = model.geom(name).id
        linear, angular = np.zeros((3, model.nv)), np.zeros((3, model.nv))
        mujoco.mj_jacGeom(model, data, linear, angular, geom)
        R = data.geom_xmat[geom].reshape(3, 3)
        rows = np.vstack([(R.T @ linear)[:2], (R.T @ angular)[:2]])  # lateral x, y of the geom
        weights = np.diag([added.masses[i]] * 2 + [added.inertias[i]] * 2)
        expected += rows.T @ weights @ rows
    np.testing.assert_allclose(added.matrix(data), expected, atol=1e-10)


def test_drag_coefficient_sets_the_blunt_coefficient():
    model = mjcf.load_model()
    apply_water_model(model, WaterModel(drag_coefficient=1.2))
    geom = model.geom("link2").id
    assert model.geom_fluid[geom, 1] == pytest.approx(blunt_coefficient(1.2))
    assert blunt_coefficient(0.25 * math.pi) == pytest.approx(0.5)  # MuJoCo's default: C_D 0.79
    apply_water_model(model, WaterModel(added_mass=False))
    assert not model.geom_fluid[geom, 6:12].any()


@pytest.mark.parametrize("drag_coefficient", [0.8, 1.2])
def test_cross_flow_drag_force_matches_the_cylinder_formula(drag_coefficient):
    """A rod held still across a 0.5 m/s current feels 1/2 rho C_D D L U^2."""
    model, data, _ = _rod()
    apply_water_model(model, WaterModel(drag_coefficient=drag_coefficient), geom_names=("hull",))
    model.opt.wind[:] = [0.0, 0.5, 0.0]
    mujoco.mj_forward(model, data)
    expected = 0.5 * 1000 * drag_coefficient * (2 * RADIUS) * (2 * HALF_LENGTH) * 0.5**2
    np.testing.assert_allclose(data.qfrc_fluid[:3], [0.0, expected, 0.0], rtol=1e-6, atol=1e-9)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"added_mass_coefficient": -0.1}, "added_mass_coefficient"),
        ({"added_mass_coefficient": float("nan")}, "added_mass_coefficient"),
        ({"drag_coefficient": 5.0}, "drag_coefficient"),
        ({"added_mass": "yes"}, "added_mass"),
        ({"hydrodynamics": False, "added_mass": True}, "hydrodynamics"),
    ],
)
def test_water_arguments_are_checked(kwargs, match):
    with pytest.raises(ValueError, match=match):
        gym.make("usm_gym/Track-v1", **kwargs)


def test_random_actions_for_a_minute_stay_finite_and_seeded_runs_match():
    def run() -> np.ndarray:
        env = gym.make("usm_gym/Track-v1", episode_seconds=60.0, current="random")
        env.action_space.seed(7)
        observation, _ = env.reset(seed=7)
        for _ in range(3000):
            observation, _, terminated, truncated, _ = env.step(env.action_space.sample())
            assert not terminated
            if truncated:
                break
        env.close()
        return observation

    first = run()
    assert np.isfinite(first).all()
    np.testing.assert_array_equal(first, run())


def test_an_ideal_fluid_has_no_drag_or_lift():
    env = gym.make("usm_gym/Track-v1", drag_and_lift=False, current=[0.0, 0.5, 0.0]).unwrapped
    env.reset(seed=0)
    mujoco.mj_forward(env.model, env.data)
    assert np.abs(env.data.qfrc_fluid).max() < 1e-9  # a steady current pushes nothing
    env.close()


def _open_loop_final_error(gjm: str, **water) -> float:
    """Case 1's setting (GJM open loop, no restoring forces, the thesis maneuver, 8 s)."""
    env = TrackEnv(
        trajectory=trajectories.thesis_maneuver(),
        hydrostatics=False,
        episode_seconds=8.0,
        **water,
    )
    policy = ReferencePolicy(env, feedback="none", attitude_damping=False, gjm=gjm)
    return tracking_metrics(rollout(policy, env, seed=0))["final_position_error_m"]


def test_the_hydrodynamic_gjm_removes_the_added_mass_error_of_the_open_loop():
    """In an ideal fluid (the water's inertia alone, which the hydrodynamic GJM models and the
    rigid one does not), the open-loop error at t = 8 s is at most half the rigid GJM's
    (2.61 cm against 0.47 cm; in vacuum the rigid GJM reaches 0.31 cm)."""
    rigid = _open_loop_final_error("rigid", drag_and_lift=False)
    hydrodynamic = _open_loop_final_error("hydrodynamic", drag_and_lift=False)
    assert hydrodynamic < 0.5 * rigid
    assert rigid > 0.02


def test_motion_relative_to_a_uniform_current_is_the_motion_in_still_water():
    """Galilean invariance: the robot drifting with a current moves relative to the water as it
    moves in still water (MuJoCo's fluid model takes the velocity relative to the water; the
    added mass needs the relative acceleration, the omega x v_current term of AddedMass)."""
    current = np.array([0.3, -0.2, 0.05])  # world frame [m/s]

    def run(with_current: bool, current_term: bool = True) -> np.ndarray:
        model = mjcf.load_model(buoyancy=True)
        apply_water_model(model, WaterModel())
        data = mujoco.MjData(model)
        mujoco.mj_resetDataKeyframe(model, data, model.key("twitch").id)
        rng = np.random.default_rng(5)
        data.qvel[:] = rng.normal(0.0, 0.3, model.nv)
        if with_current:
            model.opt.wind[:] = current
            data.qvel[:3] += current
        added = AddedMass(model, 1.0, model.opt.density)
        data.ctrl[:] = rng.uniform(-0.3, 0.3, model.nu)
        for _ in range(500):  # 1 s
            mujoco.mj_step1(model, data)
            wind = model.opt.wind.copy()
            if not current_term:
                model.opt.wind[:] = 0.0  # AddedMass reads the current from here
            added.apply(data)
            model.opt.wind[:] = wind
            mujoco.mj_step2(model, data)
        relative = data.qpos.copy()
        relative[:3] -= current * data.time if with_current else 0.0
        return relative

    still = run(False)
    np.testing.assert_allclose(run(True), still, atol=1e-8)
    assert np.abs(run(True, current_term=False) - still).max() > 1e-4
