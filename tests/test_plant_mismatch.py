"""Plant mismatch: the env's plant drawn per episode away from the design model
(:mod:`usm_gym.plant_mismatch`): what each parameter does to the physics, the seeding, and the
nominal plant when every range is the nominal value."""

import gymnasium as gym
import mujoco
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import usm_gym  # noqa: F401  (registers the environments)
from usm_gym import mjcf
from usm_gym.envs import TrackEnv
from usm_gym.plant_mismatch import (
    BOUNDS,
    DEFAULT_RANGES,
    PARAMETERS,
    PlantDraw,
    resolve_mismatch,
)

NOMINAL_RANGES = {
    **{name: (parameter.nominal, parameter.nominal) for name, parameter in PARAMETERS.items()},
    "failed_thruster": 0.0,
}


def fixed(**values: float) -> dict:
    """A mismatch that draws exactly ``values`` (ranges of zero width)."""
    return {name: (value, value) if name != "failed_thruster" else value
            for name, value in values.items()}


def test_the_settings_resolve_and_bad_ones_are_refused():
    assert resolve_mismatch(None) is None
    assert resolve_mismatch("random") == DEFAULT_RANGES
    assert resolve_mismatch({"drag_scale": [0.8, 1.2]}) == {"drag_scale": (0.8, 1.2)}
    for setting, match in (
        ("worn", "unknown plant_mismatch preset"),
        ({"mass": (1, 2)}, "unknown plant_mismatch parameter 'mass'; valid: .*mass_scale"),
        ({"mass_scale": (1.1, 1.0)}, "low <= high"),
        ({"mass_scale": (1.0, 5.0)}, "<= 2.0, got 5.0"),
        ({"mass_scale": 1.0}, "must be a range"),
        ({"failed_thruster": 1.5}, "<= 1.0, got 1.5"),
        ({"drag_scale": (np.nan, 1.0)}, "finite"),
        (3, "must be None, 'random' or a mapping"),
    ):
        with pytest.raises(ValueError, match=match):
            resolve_mismatch(setting)
    assert set(BOUNDS) == set(DEFAULT_RANGES)


def run(env, seed: int, steps: int = 40) -> list[np.ndarray]:
    rng = np.random.default_rng(1)
    observations = [env.reset(seed=seed)[0]]
    for _ in range(steps):
        observations.append(env.step(rng.uniform(-1, 1, env.action_space.shape))[0])
    return observations


def test_a_mismatch_of_nominal_values_is_the_design_model_s_plant_bit_for_bit():
    """Every parameter drawn at its nominal value: writing the draw (from the stored nominal
    fields, with mj_setConst) leaves the physics exactly as the unchanged model's."""
    kwargs = {"trajectory": "random", "current": "random", "sensor_noise": "realistic"}
    nominal = run(TrackEnv(**kwargs), seed=5)
    drawn = run(TrackEnv(**kwargs, plant_mismatch=NOMINAL_RANGES), seed=5)
    for a, b in zip(nominal, drawn, strict=True):
        np.testing.assert_array_equal(a, b)


def test_the_plant_follows_the_seed_and_leaves_the_episode_s_other_draws_alone():
    env = TrackEnv(trajectory="random", current="random", plant_mismatch="random")
    plain = TrackEnv(trajectory="random", current="random")
    _, info = env.reset(seed=3)
    first = env.unwrapped.plant
    assert not first.is_nominal and info["plant"]["mass_scale"].shape == (9,)
    np.testing.assert_array_equal(info["plant"]["thrust_gain"], first.values["thrust_gain"])
    plain.reset(seed=3)
    times = np.linspace(0.0, 8.0, 17)
    np.testing.assert_array_equal(env.trajectory.sample(times), plain.trajectory.sample(times))
    np.testing.assert_array_equal(env.current, plain.current)
    env.reset(seed=3)
    np.testing.assert_array_equal(env.plant.values["cob_offset"], first.values["cob_offset"])
    env.reset()  # the next episode of the same stream draws a new plant
    assert not np.array_equal(env.plant.values["cob_offset"], first.values["cob_offset"])
    env.reset(seed=4)
    assert not np.array_equal(env.plant.values["mass_scale"], first.values["mass_scale"])


def test_heavier_links_sink_and_lighter_ones_rise():
    """Links 3 % heavier weigh about 24 N more than their buoyancy: the robot, neutral in the
    design model, sinks (z down); 3 % less buoyancy does the same, 3 % more lifts it."""
    def depth_change(mismatch: dict | None) -> float:
        env = TrackEnv(plant_mismatch=mismatch)
        env.reset(seed=0)
        start = env.physics.base_position()[2]
        for _ in range(100):  # 2 s, the joints held, no thrust
            env.step(np.zeros(env.action_space.shape))
        return env.physics.base_position()[2] - start

    nominal = depth_change(None)
    assert depth_change(fixed(mass_scale=1.03)) - nominal > 0.02
    assert depth_change(fixed(buoyancy_scale=0.97)) - nominal > 0.02
    assert depth_change(fixed(buoyancy_scale=1.03)) - nominal < -0.02


def test_masses_buoyancy_and_centres_are_written_into_the_model():
    nominal, env = TrackEnv(), TrackEnv(plant_mismatch=fixed(
        mass_scale=1.1, buoyancy_scale=0.9, com_offset=0.02, cob_offset=-0.01))
    for e in (nominal, env):
        e.reset(seed=0)
    root = nominal.model.body(mjcf.LINK_NAMES[0]).id
    links = [nominal.model.body(name).id for name in mjcf.LINK_NAMES]
    assert env.model.body_subtreemass[root] == pytest.approx(
        1.1 * nominal.model.body_mass[links].sum() + 9 * mjcf.BUOYANCY_BODY_MASS, rel=1e-12)
    buoyancy = [nominal.model.body(f"buoyancy{i}").id for i in range(9)]
    lift = (nominal.model.body_gravcomp[buoyancy] - 1.0) * mjcf.BUOYANCY_BODY_MASS
    drawn_lift = (env.model.body_gravcomp[buoyancy] - 1.0) * mjcf.BUOYANCY_BODY_MASS
    np.testing.assert_allclose(drawn_lift, 0.9 * lift, rtol=1e-12)
    # each link's COM 2 cm along its own x axis, each COB site 1 cm back
    axes = nominal.data.xmat[links].reshape(-1, 3, 3)[:, :, 0]
    np.testing.assert_allclose(env.data.xipos[links] - nominal.data.xipos[links], 0.02 * axes,
                               atol=1e-12)
    cobs = env.data.xpos[buoyancy] - nominal.data.xpos[buoyancy]
    np.testing.assert_allclose(cobs, -0.01 * axes, atol=1e-12)


def base_thruster_force(env, thrusts: np.ndarray) -> np.ndarray:
    """The generalized force on the base's six dofs of ``thrusts`` [N] (after mj_forward)."""
    env.data.ctrl[env.physics.thruster_actuators] = thrusts
    mujoco.mj_forward(env.model, env.data)
    return env.data.qfrc_actuator[env.physics.base_dofs].copy()


def test_weak_and_failed_thrusters_push_less():
    thrusts = np.linspace(-20.0, 25.0, mjcf.N_THRUSTERS)
    nominal, weak = TrackEnv(), TrackEnv(plant_mismatch=fixed(thrust_gain=0.6))
    failed = TrackEnv(plant_mismatch={"failed_thruster": 1.0})
    for e in (nominal, weak, failed):
        e.reset(seed=2)
    force = base_thruster_force(nominal, thrusts)
    np.testing.assert_allclose(base_thruster_force(weak, thrusts), 0.6 * force, atol=1e-9)
    dead = failed.plant.failed_thruster
    assert 0 <= dead < mjcf.N_THRUSTERS
    alone = np.zeros(mjcf.N_THRUSTERS)
    alone[dead] = 30.0
    np.testing.assert_allclose(base_thruster_force(failed, alone), 0.0, atol=1e-12)
    assert np.abs(base_thruster_force(nominal, alone)).max() > 1.0
    others = thrusts.copy()
    others[dead] = 0.0
    np.testing.assert_allclose(base_thruster_force(failed, thrusts),
                               base_thruster_force(nominal, others), atol=1e-9)


def test_slower_servos_follow_their_setpoint_slower():
    """A first-order servo of time constant tau closes a setpoint step as 1 - exp(-t / tau):
    with tau twice as long the joint covers about half as much in the first 20 ms."""
    def first_step_motion(mismatch: dict | None) -> float:
        env = TrackEnv(plant_mismatch=mismatch)
        observation, _ = env.reset(seed=0)
        action = np.zeros(env.action_space.shape)
        action[2] = 1.0
        after, *_ = env.step(action)
        joint = env.observation_structure["joint_pos"]
        return float(after[joint][2] - observation[joint][2])

    nominal, slow = first_step_motion(None), first_step_motion(fixed(
        servo_time_constant_scale=2.0))
    tau = TrackEnv().robot.servo_time_constant
    expected = (1.0 - np.exp(-0.02 / (2 * tau))) / (1.0 - np.exp(-0.02 / tau))
    assert slow / nominal == pytest.approx(expected, rel=0.15)


def test_the_water_s_inertia_and_drag_scale():
    nominal = TrackEnv()
    env = TrackEnv(plant_mismatch=fixed(added_mass_scale=1.5, drag_scale=0.5))
    for e in (nominal, env):
        e.reset(seed=0)
    hull = [nominal.model.geom(name).id for name in mjcf.LINK_NAMES]
    np.testing.assert_allclose(env.model.geom_fluid[hull, 1:6],
                               0.5 * nominal.model.geom_fluid[hull, 1:6], rtol=1e-12)
    np.testing.assert_allclose(env.model.geom_fluid[hull, 6:12],
                               1.5 * nominal.model.geom_fluid[hull, 6:12], rtol=1e-12)
    added = env._plant_parameters._added_mass
    np.testing.assert_allclose(added.matrix(env.data),
                               1.5 * TrackEnv(plant_mismatch=NOMINAL_RANGES)
                               ._plant_parameters._added_mass.matrix(nominal.data),
                               rtol=1e-10, atol=1e-12)


def test_sensor_biases_offset_their_readings_and_nothing_else():
    biases = {"joint_pos_bias": 0.004, "base_lin_vel_bias": -0.003, "base_ang_vel_bias": 0.001}
    nominal, env = TrackEnv(), TrackEnv(plant_mismatch=fixed(**biases))
    first, _ = nominal.reset(seed=0)
    biased, _ = env.reset(seed=0)
    structure = env.observation_structure
    expected = first.astype(np.float64)
    for name, value in biases.items():
        expected[structure[name.removesuffix("_bias")]] += value
    np.testing.assert_allclose(biased, expected, atol=2e-7)


def test_a_mismatched_env_passes_gymnasium_s_checker():
    env = gym.make("usm_gym/Track-v1", plant_mismatch="random", episode_seconds=1.0)
    check_env(env.unwrapped, skip_render_check=True)
    assert PlantDraw.nominal().is_nominal
