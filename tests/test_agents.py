"""Residual RL: the wrapper's contract, training and resuming, evaluation, the shipped agent."""

import json
import subprocess
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env as gym_check_env

import usm_gym  # noqa: F401  (registers the environments)
from agents import load_pretrained
from agents.hold import per_step
from agents.pretrained import Agent, load_agent
from agents.residual import ResidualWrapper
from agents.residual_config import (
    DRIFT_NORM_FEATURES,
    MASS_CENTER_FEATURES,
    NO_FLOOR,
    OFFSET_FEATURES,
    RESIDUAL_DEFAULTS,
    TRACK_RESIDUAL_DEFAULTS,
)
from agents.residual_controllers import base_policy_name
from agents.training import TrainConfig, TrainingError, train, zero_output_layer
from baselines.policies import (
    MASS_CENTER_DEFAULTS,
    REACH_GAIN,
    STATION_DEFAULTS,
    make_named_policy,
)
from usm_gym import frames
from usm_gym.cli import main
from usm_gym.envs import TrackEnv
from usm_gym.mjcf import LINK_NAMES

pytestmark = pytest.mark.rl  # the agents need the rl extra

KWARGS = {
    "trajectory": "random",
    "sensor_noise": "realistic",
    "current": "random",
    "still_water_probability": 0.3,
}
TINY_PPO = {
    "n_envs": 1,
    "policy": "MlpPolicy",
    "normalize": "{'norm_obs': True, 'norm_reward': True}",
    "n_steps": 64,
    "batch_size": 32,
    "n_epochs": 2,
    "policy_kwargs": "dict(log_std_init=-2.0, net_arch=[16])",
}
REPO = Path(__file__).resolve().parents[1]


@pytest.mark.parametrize(
    ("space", "base"),
    [
        ("thrusters", "stable-no-thrusters"),
        ("wrench", "stable-no-thrusters"),
        ("joints", "reference"),
        ("all", "stable-station"),
        ("wrench", "traditional"),
        ("gate", "stable-no-thrusters"),
    ],
)
def test_zero_residual_reproduces_the_base_policy_bit_for_bit(space, base):
    weight = TRACK_RESIDUAL_DEFAULTS["energy_weight"]
    plain = TrackEnv(**KWARGS, episode_seconds=2.0, energy_weight=weight)
    policy = make_named_policy(base, plain)
    residual_env = gym.make(
        "usm_gym/TrackResidual-v1", **KWARGS, episode_seconds=2.0,
        base_policy=base, residual_space=space,
        gate_offset=0.0,  # the gate of a zero residual: the base (the default 0.5: test_frontier)
        gate_floor=NO_FLOOR,  # the default floor lifts it once the mass centre drifts 5 cm
    )
    observation, _ = plain.reset(seed=7)
    wrapped_observation, _ = residual_env.reset(seed=7)
    start = True
    for _ in range(100):
        action, _ = policy.predict(observation, episode_start=np.array([start]))
        start = False
        observation, reward, *_ = plain.step(action)
        zero = np.zeros(residual_env.action_space.shape)
        wrapped_observation, wrapped_reward, _, _, info = residual_env.step(zero)
        np.testing.assert_array_equal(info["applied_action"], action)
        np.testing.assert_allclose(info["thrusts"], action[8:] * 50.0, rtol=1e-6)
        np.testing.assert_array_equal(wrapped_observation[:49], observation)
        assert wrapped_reward == reward  # residual penalty is zero for a zero residual
    assert info["reward_terms"]["residual"] == 0.0
    holding = base in ("stable-station", "traditional")  # the others thrust later or never
    assert (np.abs(info["thrusts"]).max() > 0) == holding


def test_spaces_and_the_appended_base_action_and_offsets():
    env = gym.make("usm_gym/TrackResidual-v1", sensor_noise="ideal", residual_space="thrusters",
                   residual_scale=0.5, residual_weight=0.05, observe_mass_center=False,
                   observe_drift_norms=False, observe_history=0)
    assert env.action_space == gym.spaces.Box(-1, 1, (7,), np.float32)
    assert env.observation_space.shape == (49 + 15 + OFFSET_FEATURES,)
    observation, _ = env.reset(seed=0)
    structure = env.unwrapped.observation_structure
    start = observation[structure["base_pos"]]
    residual = np.full(7, 0.5, dtype=np.float32)
    integral = np.zeros(3)
    for _ in range(5):
        previous = observation
        observation, _, _, _, info = env.step(residual)
        np.testing.assert_array_equal(previous[49:64], info["base_action"])
        scale = 0.5
        expected = info["base_action"].copy()
        expected[8:] = np.clip(expected[8:] + scale * residual, -1, 1)
        np.testing.assert_allclose(info["applied_action"], expected, atol=1e-7)
        drift = observation[structure["base_pos"]] - start
        integral += drift * env.unwrapped.dt
        np.testing.assert_allclose(observation[64:67], drift, atol=1e-6)
        np.testing.assert_allclose(observation[67:70], integral, atol=1e-6)
        error = observation[structure["ref_pos"]] - observation[structure["ee_pos"]]
        np.testing.assert_allclose(observation[70:73], error, atol=1e-6)
    assert np.linalg.norm(drift) > 1e-4  # 50 % thrust on every thruster moves the base
    assert info["reward_terms"]["residual"] == pytest.approx(-0.05 * 7 * 0.25)
    assert gym.make("usm_gym/TrackResidual-v1", residual_space="all").action_space.shape == (15,)
    assert gym.make("usm_gym/TrackResidual-v1").action_space.shape == (1,)  # gate by default
    assert gym.make("usm_gym/TrackResidual-v1", residual_space="wrench").action_space.shape == (6,)
    bare = gym.make(
        "usm_gym/TrackResidual-v1", observe_base_action=False, observe_offsets=False,
        observe_mass_center=False, observe_drift_norms=False, observe_history=0,
    )
    assert bare.observation_space.shape == (49,)
    default = 49 + 15 + OFFSET_FEATURES + MASS_CENTER_FEATURES + DRIFT_NORM_FEATURES
    # and by default the one of 50 control steps before (observe_history=1, history_stride=50)
    shape = gym.make("usm_gym/TrackResidual-v1").observation_space.shape
    assert shape == (2 * default,) == (162,)
    with pytest.raises(ValueError, match="residual_scale"):
        gym.make("usm_gym/TrackResidual-v1", residual_scale=-1.0)
    spaces_named = "valid: \\['thrusters', 'joints', 'all', 'wrench', 'gate'\\]"
    with pytest.raises(ValueError, match=spaces_named):
        gym.make("usm_gym/TrackResidual-v1", residual_space="fins")
    with pytest.raises(ValueError, match="valid: \\['reference', 'reference-stable'"):
        gym.make("usm_gym/TrackResidual-v1", base_policy="oracle")
    with pytest.raises(ValueError, match="unknown base_policy_kwargs \\['gain'\\]"):
        gym.make("usm_gym/TrackResidual-v1", base_policy_kwargs={"gain": 3.0})
    with pytest.raises(ValueError, match="wrench_limits"):
        gym.make("usm_gym/TrackResidual-v1", wrench_limits=(40.0,))


def _plant_mass_center(env) -> np.ndarray:
    """The plant's centre of mass in F_I, from MuJoCo's own subtree COM of the base."""
    raw = env.unwrapped
    return frames.world_vector_to_inertial(raw.data.subtree_com[raw.model.body(LINK_NAMES[0]).id])


def test_the_mass_center_stays_put_without_external_force_and_follows_the_plants():
    # In vacuum, with no restoring forces and no thrust, momentum is conserved from rest: the
    # arm swings the base about, the centre of mass stays where it was (to the integrator's
    # precision), and the feature is MuJoCo's own subtree COM, not the design model's guess.
    env = gym.make("usm_gym/TrackResidual-v1", sensor_noise="ideal", hydrodynamics=False,
                   hydrostatics=False, observe_mass_center=True, episode_seconds=4.0,
                   gate_offset=0.0, gate_floor=NO_FLOOR,  # a zero gate, no floor: no thrust
                   observe_drift_norms=False, observe_history=0)  # mass-centre features last
    assert env.observation_space.shape == (49 + 15 + OFFSET_FEATURES + MASS_CENTER_FEATURES,)
    observation, _ = env.reset(seed=2)
    base_pos = env.unwrapped.observation_structure["base_pos"]
    base_start, center_start = observation[base_pos].copy(), _plant_mass_center(env)
    np.testing.assert_array_equal(observation[-6:], 0.0)
    integral = np.zeros(3)
    for _ in range(150):
        observation, *_ = env.step(np.zeros(1, np.float32))
        drift = _plant_mass_center(env) - center_start
        integral += drift * env.unwrapped.dt
        np.testing.assert_allclose(observation[-6:-3], drift, atol=2e-6)
        np.testing.assert_allclose(observation[-3:], integral, atol=2e-6)
    assert np.linalg.norm(observation[base_pos] - base_start) > 0.01
    assert np.linalg.norm(observation[-6:-3]) < 1e-4
    # a current carries the centre of mass downstream
    env = gym.make("usm_gym/TrackResidual-v1", sensor_noise="ideal", current=[0.0, 0.15, 0.0],
                   observe_mass_center=True, episode_seconds=4.0, gate_offset=0.0,
                   gate_floor=NO_FLOOR, observe_drift_norms=False, observe_history=0)
    env.reset(seed=2)
    for _ in range(150):
        observation, *_ = env.step(np.zeros(1, np.float32))
    assert observation[-5] > 0.1 > abs(observation[-6])


def test_drift_norms_are_the_horizontal_lengths_whatever_the_currents_heading():
    # Two currents of opposite heading: the signed drift features change sign, the lengths
    # (what a linear policy needs to answer both alike) are the horizontal norms of them.
    lengths, signed = [], []
    for current in ([0.15, 0.0, 0.0], [-0.15, 0.0, 0.0]):
        env = gym.make("usm_gym/TrackResidual-v1", sensor_noise="ideal", current=current,
                       observe_drift_norms=True, episode_seconds=2.0, gate_offset=0.0,
                       observe_history=0)
        assert env.observation_space.shape == (
            49 + 15 + OFFSET_FEATURES + MASS_CENTER_FEATURES + DRIFT_NORM_FEATURES,)
        observation, _ = env.reset(seed=3)
        np.testing.assert_array_equal(observation[-2:], 0.0)
        for _ in range(80):
            observation, *_ = env.step(np.zeros(1, np.float32))
            drift, integral = observation[-8:-5], observation[-5:-2]
            np.testing.assert_allclose(observation[-2:], [np.linalg.norm(drift[:2]),
                                                          np.linalg.norm(integral[:2])],
                                       rtol=1e-6)
        lengths.append(observation[-2:])
        signed.append(observation[-8])
        assert env.observation_space.contains(observation)
    assert signed[0] > 0.02 and signed[1] < -0.02  # downstream, either way
    assert lengths[0][0] > 0.02 and lengths[1][0] > 0.02


ONLY_LENGTHS = {"observe_env": False, "observe_base_action": False, "observe_offsets": False,
                "observe_mass_center": False, "observe_drift_norms": True}


def test_an_agent_can_observe_the_drift_lengths_alone():
    # Without the env's observation and the signed features the agent sees the two lengths
    # only, the same numbers as the full observation's last two (the plant and the base do not
    # depend on what the agent observes), while the controllers still get the raw observation.
    kwargs = {"sensor_noise": "ideal", "current": [0.0, -0.15, 0.0], "episode_seconds": 2.0,
              "observe_history": 0}
    full = gym.make("usm_gym/TrackResidual-v1", **kwargs, observe_drift_norms=True)
    alone = gym.make("usm_gym/TrackResidual-v1", **kwargs, **ONLY_LENGTHS)
    assert alone.observation_space.shape == (DRIFT_NORM_FEATURES,)
    full_observation, _ = full.reset(seed=5)
    observation, _ = alone.reset(seed=5)
    np.testing.assert_array_equal(observation, 0.0)
    for k in range(60):
        residual = np.array([np.sin(0.2 * k)], np.float32)
        full_observation, _, _, _, full_info = full.step(residual)
        observation, _, _, _, info = alone.step(residual)
        np.testing.assert_array_equal(info["applied_action"], full_info["applied_action"])
        np.testing.assert_allclose(observation, full_observation[-2:], rtol=1e-6)
    assert observation[0] > 0.02
    with pytest.raises(ValueError, match="observe something"):
        gym.make("usm_gym/TrackResidual-v1", **{**ONLY_LENGTHS, "observe_drift_norms": False})


def test_a_history_appends_the_past_observations_at_its_stride():
    # The history changes what the agent sees, nothing else: the present observation and the
    # applied actions are the plain env's, and the past ones are its observations 3 and 6
    # control steps earlier (the reset's standing in before the episode's first steps).
    kwargs = {**KWARGS, "episode_seconds": 1.0}
    plain = gym.make("usm_gym/TrackResidual-v1", **kwargs, observe_history=0)
    stacked = gym.make("usm_gym/TrackResidual-v1", **kwargs, observe_history=2,
                       history_stride=3)
    n = plain.observation_space.shape[0]
    assert stacked.observation_space.shape == (3 * n,)
    np.testing.assert_array_equal(stacked.observation_space.low[n:2 * n],
                                  plain.observation_space.low)
    seen = [plain.reset(seed=3)[0]]
    observation, _ = stacked.reset(seed=3)
    np.testing.assert_array_equal(observation, np.tile(seen[0], 3))
    for k in range(20):
        residual = np.array([np.sin(0.7 * k)], np.float32)
        present, _, _, _, info = plain.step(residual)
        observation, _, _, _, stacked_info = stacked.step(residual)
        seen.append(present)
        np.testing.assert_array_equal(stacked_info["applied_action"], info["applied_action"])
        for lag, part in ((0, 0), (3, 1), (6, 2)):
            np.testing.assert_array_equal(observation[part * n:(part + 1) * n],
                                          seen[max(k + 1 - lag, 0)])
    gym_check_env(stacked, skip_render_check=True)  # the wrapper: spaces, seeding, types
    for bad in ({"observe_history": -1}, {"observe_history": 11}, {"observe_history": 1.5},
                {"observe_history": True}, {"history_stride": 0}, {"history_stride": 101}):
        with pytest.raises(ValueError, match="observe_history|history_stride"):
            gym.make("usm_gym/TrackResidual-v1", **bad)


def test_residual_smoothing_low_passes_the_residual_and_leaves_a_zero_one_the_base():
    # u_k = u_{k-1} + (dt / T) (r - u_{k-1}) from u_0 = 0: a constant r is approached as
    # r (1 - (1 - dt / T)^k); a zero residual stays zero, so the env is the plain one bit for
    # bit; each reset starts u from zero again.
    kwargs = {**KWARGS, "episode_seconds": 1.0, "residual_space": "thrusters",
              "residual_scale": 0.5}
    plain = gym.make("usm_gym/TrackResidual-v1", **kwargs)
    smooth = gym.make("usm_gym/TrackResidual-v1", **kwargs, residual_smoothing=0.2)
    assert smooth.get_wrapper_attr("residual_smoothing") == 0.2
    plain.reset(seed=5)
    smooth.reset(seed=5)
    zero = np.zeros(7, np.float32)
    for _ in range(10):
        *_, info = plain.step(zero)
        *_, smooth_info = smooth.step(zero)
        np.testing.assert_array_equal(smooth_info["applied_action"], info["applied_action"])
        np.testing.assert_array_equal(smooth_info["acting_residual"], zero)
    residual = np.linspace(-0.6, 0.6, 7).astype(np.float32)
    for _ in range(2):  # the second reset restarts u from zero
        smooth.reset(seed=6)
        for k in range(1, 16):
            *_, info = smooth.step(residual)
            expected = residual * (1.0 - (1.0 - 0.02 / 0.2) ** k)
            np.testing.assert_allclose(info["acting_residual"], expected, rtol=1e-5, atol=1e-7)
            np.testing.assert_array_equal(info["residual_action"], residual)
            applied = np.clip(info["base_action"][8:] + 0.5 * info["acting_residual"], -1, 1)
            np.testing.assert_allclose(info["applied_action"][8:], applied, atol=1e-7)
    for bad in (-1.0, 0.01, 11.0, float("nan")):
        with pytest.raises(ValueError, match="residual_smoothing"):
            gym.make("usm_gym/TrackResidual-v1", residual_smoothing=bad)


def test_a_held_agent_with_a_history_sees_what_it_saw_in_training():
    # Trained on decision_steps=4 with a stride of 4, the agent's observation at a decision
    # holds its previous decisions' observations; evaluated on the per-step env through
    # HeldPolicy it decides at steps 0, 4, 8, ... from the same observations.
    kwargs = {**KWARGS, "episode_seconds": 1.0, "observe_history": 2, "history_stride": 4}
    seen = {"held": [], "per_step": []}

    class Recording:
        def __init__(self, key):
            self.key = key

        def predict(self, observation, state=None, episode_start=None, deterministic=True):
            seen[self.key].append(np.array(observation))
            return np.array([np.tanh(observation[:49].sum())], np.float32), state

    held = gym.make("usm_gym/TrackResidual-v1", **kwargs, decision_steps=4)
    agent = Recording("held")
    observation, _ = held.reset(seed=11)
    for _ in range(6):
        observation, *_ = held.step(agent.predict(observation)[0])
    policy, per_step_kwargs = per_step(Recording("per_step"), {**kwargs, "decision_steps": 4})
    env = gym.make("usm_gym/TrackResidual-v1", **per_step_kwargs)
    observation, _ = env.reset(seed=11)
    start = True
    for _ in range(21):
        action, _ = policy.predict(observation, episode_start=np.array([start]))
        observation, *_ = env.step(action)
        start = False
    assert len(seen["per_step"]) == len(seen["held"]) == 6
    for mine, theirs in zip(seen["per_step"], seen["held"], strict=True):
        np.testing.assert_array_equal(mine, theirs)
    assert not np.array_equal(seen["held"][3][:81], seen["held"][3][81:162])


def test_drift_shaping_is_the_potential_difference_of_the_base_drift():
    kwargs = {"sensor_noise": "ideal", "residual_space": "wrench", "episode_seconds": 1.0}
    shaped = gym.make("usm_gym/TrackResidual-v1", **kwargs, drift_shaping=50.0,
                      shaping_gamma=0.9)
    plain = gym.make("usm_gym/TrackResidual-v1", **kwargs)
    observation, _ = shaped.reset(seed=4)
    plain.reset(seed=4)
    base_pos = shaped.unwrapped.observation_structure["base_pos"]
    start = observation[base_pos].astype(np.float64)
    potential = 0.0  # Phi = -w |d|, and d = 0 at the start
    for _ in range(40):
        residual = np.full(6, 0.4, np.float32)
        observation, reward, _, _, info = shaped.step(residual)
        _, plain_reward, *_ = plain.step(residual)
        after = -50.0 * np.linalg.norm(observation[base_pos] - start)
        assert info["reward_drift_shaping"] == pytest.approx(0.9 * after - potential, abs=1e-6)
        assert reward - plain_reward == pytest.approx(info["reward_drift_shaping"], abs=1e-9)
        potential = after
    assert potential < -0.5  # the push moved the base by more than 1 cm: the test has a drift


def test_the_wrench_residual_realises_the_requested_wrench_through_b_of_q():
    """Where B(q) has full rank (a bent USM), the thrust change equals B(q)^+ w exactly, so
    B(q) times it is the requested wrench; B is the numpy reference of eq. 3.55-3.58."""
    from usm_gym.kinematics import thrust_configuration_matrix

    env = gym.make(
        "usm_gym/TrackResidual-v1", sensor_noise="ideal", residual_space="wrench",
        residual_scale=1.0,
    )
    wrapper = env.get_wrapper_attr("requested_wrench").__self__
    robot = env.unwrapped.robot
    q = np.array([0.8, 0.0, -0.8, 0.0, 0.8, 0.0, -0.8, 0.0])  # yaw-bent: it can roll
    env.reset(seed=1, options={"joint_pos": q})
    observed = wrapper._observation[env.unwrapped.observation_structure["joint_pos"]]
    B = thrust_configuration_matrix(robot, observed)
    assert np.linalg.svd(B, compute_uv=False).min() > 0.05  # full rank, no filtering
    rng = np.random.default_rng(0)
    for _ in range(5):
        residual = rng.uniform(-0.05, 0.05, 6).astype(np.float32)  # no thruster saturates
        requested = wrapper.requested_wrench(residual)
        _, _, _, _, info = env.step(residual)
        thrust_change = (info["applied_action"][8:] - info["base_action"][8:]) * robot.max_thrust
        tolerance = 1e-4 * np.abs(requested).max()
        np.testing.assert_allclose(B @ thrust_change, requested, atol=tolerance)
        observed = wrapper._observation[env.unwrapped.observation_structure["joint_pos"]]
        B = thrust_configuration_matrix(robot, observed)
    with pytest.raises(ValueError, match="must be a baselines Controller"):
        ResidualWrapper(TrackEnv(), base_policy=_ZeroPolicy(), residual_space="wrench")


def test_the_gate_blends_the_second_controllers_thrusts_into_the_base():
    """g = s max(r, 0): thrusts (1 - g) a_base + g a_gate, joints a_base's; the gate
    controller runs on the same raw observations as a plain copy of it does."""
    kwargs = {**KWARGS, "episode_seconds": 2.0}
    env = gym.make(
        "usm_gym/TrackResidual-v1", **kwargs, residual_space="gate", residual_scale=0.8,
        gate_offset=0.0, gate_policy="stable-station",
        gate_policy_kwargs={"thrusters": {"stationkeeping": {"kp": 150.0}}},
        gate_floor=NO_FLOOR,
    )
    assert env.action_space == gym.spaces.Box(-1, 1, (1,), np.float32)
    plain = TrackEnv(**kwargs)
    gate = make_named_policy("stable-station", plain,
                             thrusters={"stationkeeping": {"kp": 150.0}})
    assert gate.thrusters == STATION_DEFAULTS._replace(kp=150.0)
    base = make_named_policy(RESIDUAL_DEFAULTS["base_policy"], plain)
    observation, _ = env.reset(seed=3)
    start = True
    rng = np.random.default_rng(0)
    for _ in range(60):
        raw = observation[:49]
        gate_action, _ = gate.predict(raw, episode_start=np.array([start]))
        base_action, _ = base.predict(raw, episode_start=np.array([start]))
        start = False
        r = rng.uniform(-1.0, 1.0, 1).astype(np.float32)
        observation, _, _, _, info = env.step(r)
        g = 0.8 * max(float(r[0]), 0.0)
        np.testing.assert_array_equal(info["applied_action"][:8], base_action[:8])
        expected = np.clip(base_action[8:] + np.float32(g) * (gate_action[8:] - base_action[8:]),
                           -1, 1)
        np.testing.assert_allclose(info["applied_action"][8:], expected, atol=1e-6)
    assert np.abs(gate_action[8:]).max() > 0.01  # the gate controller is thrusting
    with pytest.raises(ValueError, match="unknown gate_policy_kwargs \\['gain'\\]"):
        gym.make("usm_gym/TrackResidual-v1", residual_space="gate", gate_policy="stable-station",
                 gate_policy_kwargs={"gain": 1.0})
    with pytest.raises(ValueError, match="valid: \\['reference'"):
        gym.make("usm_gym/TrackResidual-v1", residual_space="gate", gate_policy="oracle")
    with pytest.raises(ValueError, match="for residual_space='gate'"):
        gym.make("usm_gym/TrackResidual-v1", residual_space="thrusters",
                 gate_policy="traditional")
    # the gate is the default space: its kwargs apply to the default ladder without naming it
    changed = {"thrusters": {"mass_center": {"kp": 150.0}}}  # one gain of the named rung's part
    default = gym.make("usm_gym/TrackResidual-v1", gate_policy_kwargs=[changed, None])
    rungs = default.get_wrapper_attr("gate_policies")
    assert rungs[0].thrusters.kp == 150.0 and rungs[0].thrusters.reach_kp == REACH_GAIN
    assert rungs[1].thrusters == MASS_CENTER_DEFAULTS._replace(reach_kp=REACH_GAIN)


def test_a_gate_ladder_walks_from_the_base_through_its_rungs():
    """Two rungs: g in [0, 1] blends base and rung 1, g in [1, 2] rung 1 and rung 2, so
    g = 1 is rung 1's thrusts and g = 2 rung 2's; each rung runs as a plain copy of it."""
    kwargs = {**KWARGS, "episode_seconds": 2.0}
    soft = {"thrusters": {"stationkeeping": {"kp": 25.0, "ko": 50.0, "kd": 15.0, "ki": 0.0}}}
    env = gym.make(
        "usm_gym/TrackResidual-v1", **kwargs, residual_scale=2.0, gate_offset=0.0,
        gate_policy=["stable-station", "stable-station"], gate_policy_kwargs=[soft, None],
        gate_floor=NO_FLOOR,
    )
    plain = TrackEnv(**kwargs)
    rungs = [make_named_policy("stable-station", plain, **soft),
             make_named_policy("stable-station", plain)]
    base = make_named_policy(RESIDUAL_DEFAULTS["base_policy"], plain)
    observation, _ = env.reset(seed=4)
    start = True
    for r in np.linspace(-0.2, 1.0, 40):
        raw = observation[:49]
        ladder = [base.predict(raw, episode_start=np.array([start]))[0][8:]]
        ladder += [rung.predict(raw, episode_start=np.array([start]))[0][8:] for rung in rungs]
        start = False
        observation, _, _, _, info = env.step(np.array([r], np.float32))
        g = 2.0 * max(r, 0.0)
        assert info["gate"] == pytest.approx(g)
        k = min(int(g), 1)
        expected = ladder[k] + np.float32(g - k) * (ladder[k + 1] - ladder[k])
        np.testing.assert_allclose(info["applied_action"][8:], np.clip(expected, -1, 1),
                                   atol=1e-6)
    np.testing.assert_allclose(info["applied_action"][8:], np.clip(ladder[2], -1, 1), atol=1e-6)
    assert np.abs(ladder[2] - ladder[1]).max() > 0.01  # the rungs differ
    with pytest.raises(ValueError, match="must be a list of 2 dicts"):
        gym.make("usm_gym/TrackResidual-v1", gate_policy=["stable-station", "traditional"],
                 gate_policy_kwargs=soft)
    with pytest.raises(ValueError, match="non-empty list"):
        gym.make("usm_gym/TrackResidual-v1", gate_policy=[])
    with pytest.raises(ValueError, match="residual_scale"):
        gym.make("usm_gym/TrackResidual-v1", gate_policy=["stable-station"] * 2,
                 residual_scale=3.5)


class _ZeroPolicy:
    def predict(self, observation, state=None, episode_start=None, deterministic=True):
        return np.zeros(15, np.float32), None

    def reset(self):
        pass


def test_the_base_policy_sees_raw_observations_under_normalize_observation():
    normalized = gym.wrappers.NormalizeObservation(gym.make("usm_gym/TrackResidual-v1", **KWARGS))
    plain = gym.make("usm_gym/TrackResidual-v1", **KWARGS)
    normalized.reset(seed=3)
    plain.reset(seed=3)
    for _ in range(30):
        observation, _, _, _, info = normalized.step(np.zeros(1))
        _, _, _, _, expected = plain.step(np.zeros(1))
        np.testing.assert_array_equal(info["base_action"], expected["base_action"])
    assert np.abs(observation).max() < 20  # the agent does see normalised observations


def tiny_config(tmp_path, algo="ppo", timesteps=256, **extra):
    hyperparameters = dict(TINY_PPO)
    if algo == "sac":
        hyperparameters = {
            "n_envs": 1,
            "policy": "MlpPolicy",
            "normalize": "{'norm_obs': True, 'norm_reward': False}",
            "learning_starts": 64,
            "batch_size": 32,
            "policy_kwargs": "dict(log_std_init=-3.0, net_arch=[16])",
        }
    if algo == "ars":
        hyperparameters = {
            "policy": "LinearPolicy",
            "normalize": "{'norm_obs': True, 'norm_reward': False}",
            "n_delta": 2,
            "n_eval_episodes": 1,
            "policy_kwargs": "dict(with_bias=True)",
            "callback": "agents.scenarios.CommonScenarios",
        }
    return TrainConfig(
        algo=algo,
        env_id="usm_gym/TrackResidual-v1",
        timesteps=timesteps,
        env_kwargs={"episode_seconds": 1.0},
        hyperparameters=hyperparameters,
        eval_every=0,
        checkpoint_every=128,
        **extra,
    )


@pytest.mark.slow
@pytest.mark.parametrize("algo", ["ppo", "sac", "ars"])
def test_sac_ppo_and_ars_learn_and_a_saved_agent_predicts_the_same(algo, tmp_path):
    out = tmp_path / algo
    train(tiny_config(tmp_path, algo, timesteps=192), out, progress=False)
    agent = Agent(out)
    assert agent.model.num_timesteps >= 192
    head = {"ppo": lambda p: p.action_net, "sac": lambda p: p.actor.mu,
            "ars": lambda p: p.action_net[0]}[algo](agent.model.policy)
    assert np.abs(head.weight.detach().numpy()).max() > 0.0  # moved away from the zero start
    env = gym.make("usm_gym/TrackResidual-v1", episode_seconds=1.0)
    observation, _ = env.reset(seed=20_000)
    action, _ = agent.predict(observation)
    again, _ = load_agent(out).predict(observation)
    np.testing.assert_array_equal(action, again)
    raw, _ = agent.model.predict(agent.normalize(observation), deterministic=True)
    np.testing.assert_array_equal(action, raw)


def test_zero_output_layer_makes_the_first_residual_exactly_zero(tmp_path):
    import torch
    from sb3_contrib import ARS
    from stable_baselines3 import PPO

    env = gym.make("usm_gym/TrackResidual-v1")
    observation, _ = env.reset(seed=0)
    ars = ARS("MlpPolicy", env, zero_policy=False, device="cpu")  # ARS searches over a vector
    for model in (PPO("MlpPolicy", env, n_steps=64, device="cpu"), ars):
        assert np.abs(model.predict(observation, deterministic=True)[0]).max() > 0.0
        zero_output_layer(model)
        action, _ = model.predict(observation, deterministic=True)
        np.testing.assert_array_equal(action, 0.0)
    vector = torch.nn.utils.parameters_to_vector(ars.policy.parameters())
    np.testing.assert_array_equal(ars.weights.numpy(), vector.detach().numpy())


@pytest.mark.slow
def test_the_actor_warmup_keeps_the_residual_exactly_zero_until_it_ends(tmp_path):
    import torch

    out = tmp_path / "warmup"
    config = tiny_config(tmp_path, "sac", timesteps=160)
    warmup = [{"agents.schedules.ActorWarmup": {"steps": 200}}]
    hyperparameters = {**config.hyperparameters, "learning_starts": 32, "callback": warmup}
    config = TrainConfig(**{**config.__dict__, "hyperparameters": hyperparameters})
    train(config, out, progress=False)
    frozen = Agent(out).model
    head = frozen.policy.actor.mu
    assert not head.weight.detach().any() and not head.bias.detach().any()
    observations = torch.randn(64, frozen.observation_space.shape[0])
    assert not frozen.policy.actor(observations, deterministic=True).any()  # exactly zero
    assert frozen._n_updates > 100  # the critic has learned meanwhile
    train(TrainConfig(**{**config.__dict__, "timesteps": 320}), out, resume=True, progress=False)
    moved = Agent(out).model
    assert moved.policy.actor.mu.weight.detach().abs().max() > 0  # it learns once it ends
    assert moved.policy.actor(observations, deterministic=True).abs().max() > 0


@pytest.mark.slow
def test_the_residual_ramp_and_the_current_curriculum_reach_the_envs(tmp_path, monkeypatch):
    import agents.schedules
    import agents.training

    seen = []

    def record(model, venv, config):
        seen.append((model.num_timesteps, *venv.get_attr("residual_scale"),
                     *venv.get_attr("max_current_speed")))
        return {"mean_return": 0.0, "mean_rms_error_m": 0.0}

    monkeypatch.setattr(agents.training, "periodic_evaluation", record)
    monkeypatch.setattr(agents.schedules, "UPDATE_STEPS", 1)
    config = tiny_config(tmp_path, "sac", timesteps=256)
    schedules = [{"agents.schedules.ResidualRamp": {"steps": 128}},
                 {"agents.schedules.CurrentCurriculum": {"steps": 256}}]
    hyperparameters = {**config.hyperparameters, "callback": schedules}
    config = TrainConfig(**{**config.__dict__, "hyperparameters": hyperparameters,
                            "eval_every": 64})
    train(config, tmp_path / "ramp", progress=False)
    # the default None: from the default offset up to the ladder's top rung
    scale = len(RESIDUAL_DEFAULTS["gate_policy"]) - RESIDUAL_DEFAULTS["gate_offset"]
    speed = TRACK_RESIDUAL_DEFAULTS["max_current_speed"]
    # sent at the start of the rollout (one SAC step) that led to the evaluation's step t
    expected = [(t, scale * min(1.0, (t - 1) / 128), speed * (t - 1) / 256)
                for t in (64, 128, 192, 256)]
    np.testing.assert_allclose(seen, expected)
    with pytest.raises(TrainingError, match="need usm_gym/TrackResidual-v1"):
        TrainConfig("sac", "usm_gym/Track-v1", 10, hyperparameters=hyperparameters).resolved()
    for callback, message in [
        ({"agents.schedules.ActorWarmup": {"steps": 10}}, "works with \\['sac', 'td3'\\], not ppo"),
        ({"agents.schedules.ActorWarmup": {"steps": -1}}, "steps must be an integer >= 0"),
        ({"agents.schedules.ActorWarmup": {"step": 1}}, "unexpected keyword"),
        ("agents.schedules.Warmup", "no class 'agents.schedules.Warmup'"),
        ("agents.residual.ResidualWrapper", "is not an SB3 callback class"),
        ([3], "is neither"),
    ]:
        with pytest.raises(TrainingError, match=message):
            TrainConfig("ppo", "usm_gym/TrackResidual-v1", 10,
                        hyperparameters={**TINY_PPO, "callback": callback}).resolved()


@pytest.mark.slow
def test_the_ramps_hold_their_value_through_each_ars_iteration(tmp_path, monkeypatch):
    """Every candidate of one ARS iteration (mirrored pairs on common episodes) meets the same
    curriculum speed and residual scale: the value that the ramp gives at the iteration's
    first step; it moves only between iterations."""
    from stable_baselines3.common.callbacks import BaseCallback

    import agents.schedules
    import agents.training

    seen = []

    class Spy(BaseCallback):
        def _on_step(self) -> bool:
            seen.append((self.model._n_updates, *self.training_env.get_attr("max_current_speed"),
                         *self.training_env.get_attr("residual_scale")))
            return True

    make_callbacks = agents.training.make_callbacks
    monkeypatch.setattr(agents.training, "make_callbacks",
                        lambda spec, allowed=(): [*make_callbacks(spec, allowed), Spy()])
    monkeypatch.setattr(agents.schedules, "UPDATE_STEPS", 1)
    config = tiny_config(tmp_path, "ars", timesteps=1000)
    steps = 800
    schedules = ["agents.scenarios.CommonScenarios",
                 {"agents.schedules.CurrentCurriculum": {"steps": steps}},
                 {"agents.schedules.ResidualRamp": {"steps": steps}}]
    config = TrainConfig(**{**config.__dict__, "eval_every": 0, "hyperparameters": {
        **config.hyperparameters, "callback": schedules}})
    train(config, tmp_path / "ars", progress=False)
    speed = TRACK_RESIDUAL_DEFAULTS["max_current_speed"]
    scale = len(RESIDUAL_DEFAULTS["gate_policy"]) - RESIDUAL_DEFAULTS["gate_offset"]
    iterations = sorted({row[0] for row in seen})
    assert len(iterations) >= 4
    per_iteration = 4 * 50  # 2 n_delta candidates x 1 episode x 50 steps
    for iteration in iterations:
        rows = np.array([row[1:] for row in seen if row[0] == iteration])
        assert len(rows) == per_iteration
        start = iteration * per_iteration  # the steps done before the iteration began
        fraction = min(1.0, start / steps)
        np.testing.assert_allclose(rows, [[speed * fraction, scale * fraction]] * len(rows))


@pytest.mark.slow
def test_an_off_policy_resume_keeps_its_replay_buffer(tmp_path):
    from agents.checkpoints import REPLAY_BUFFER, saved_counters

    out = tmp_path / "sac"
    config = tiny_config(tmp_path, "sac", timesteps=128)
    train(config, out, progress=False)
    train(TrainConfig(**{**config.__dict__, "timesteps": 192}), out, resume=True, progress=False)
    assert saved_counters(out / "checkpoint.zip")["num_timesteps"] == 192
    with np.load(out / REPLAY_BUFFER) as buffer:  # the first run's 128 transitions came back
        assert int(buffer["pos"]) == 192 and not buffer["full"]
        assert np.abs(buffer["observations"][:192]).sum(axis=-1).min() > 0.0


@pytest.mark.slow
def test_train_is_interrupted_resumed_and_guards_its_checkpoint(tmp_path, monkeypatch):
    import agents.training

    out = tmp_path / "run"
    config = tiny_config(tmp_path, timesteps=512)
    calls = []

    def interrupt(model, venv, config):
        calls.append(model.num_timesteps)
        raise KeyboardInterrupt

    monkeypatch.setattr(agents.training, "periodic_evaluation", interrupt)
    interrupted = tiny_config(tmp_path, timesteps=512, seed=0)
    interrupted = TrainConfig(**{**interrupted.__dict__, "eval_every": 128})
    with pytest.raises(KeyboardInterrupt):
        train(interrupted, out, progress=False)
    assert calls and (out / "checkpoint.zip").is_file() and not (out / "model.zip").exists()
    monkeypatch.undo()

    with pytest.raises(TrainingError, match="eval_every: saved 128, now 0"):
        train(config, out, resume=True, progress=False)  # another configuration
    with pytest.raises(TrainingError, match="already holds a run"):
        train(interrupted, out, progress=False)
    train(interrupted, out, resume=True, progress=False)
    assert Agent(out).model.num_timesteps >= 512

    good = (out / "checkpoint.zip").read_bytes()
    corrupt = bytearray(good)
    corrupt[len(corrupt) // 2 : len(corrupt) // 2 + 200] = b"\0" * 200
    (out / "checkpoint.zip").write_bytes(bytes(corrupt))
    with pytest.raises(TrainingError, match="corrupt"):
        train(TrainConfig(**{**interrupted.__dict__, "timesteps": 1024}), out, resume=True)
    assert (out / "checkpoint.zip").read_bytes() == bytes(corrupt)  # left as it was


@pytest.mark.slow
def test_train_and_evaluate_commands_end_to_end(tmp_path, capsys):
    out = tmp_path / "cli-run"
    arguments = ["train", "--algo", "ppo", "--timesteps", "128", "--out", str(out)]
    arguments += ["--env-kwargs", "episode_seconds=1.0", "--n-envs", "1", "--eval-every", "64"]
    arguments += ["--hyperparams", "n_steps=64", "batch_size=32", "n_epochs=1"]
    assert main([*arguments, "--no-progress"]) == 0
    config = json.loads((out / "config.json").read_text())
    recorded = json.loads(json.dumps({**RESIDUAL_DEFAULTS, "episode_seconds": 1.0}))
    assert config["env_kwargs"] == recorded and config["n_envs"] == 1  # every default it ran
    assert config["hyperparameters"]["n_steps"] == 64
    evaluations = json.loads((out / "evaluations.json").read_text())
    assert len(evaluations) >= 1
    best = Agent(out, which="best")  # the best periodic evaluation's agent is kept
    assert best.model.num_timesteps <= Agent(out).model.num_timesteps
    assert list((out / "tb").rglob("events.out.tfevents*"))
    capsys.readouterr()

    report = tmp_path / "report"
    evaluate = ["evaluate", "--agent", str(out), "--policy", "reference", "traditional"]
    evaluate += ["--env-kwargs", "episode_seconds=1.0", "--episodes", "2", "--out", str(report)]
    assert main(evaluate) == 0
    table = capsys.readouterr().out
    assert "| reference | Track-v1 | 2 |" in table and "| traditional | Track-v1 | 2 |" in table
    assert "| cli-run | TrackResidual-v1 | 2 |" in table  # its id's defaults: none to list
    recorded_run = json.loads((report / "evaluation.json").read_text())
    assert recorded_run["checkpoint"] == "best"  # the run's best_model.zip, as it says
    ran = recorded_run["policies"]["cli-run"]
    assert ran["env"] == "usm_gym/TrackResidual-v1"
    for key in ("gate_floor", "observe_drift_norms", "base_policy", "observe_history",
                "history_stride", "gate_policy"):  # recorded, and what it ran with
        assert ran["env_kwargs"][key] == recorded[key], key
    assert "Condition (every row): " in table and "episode_seconds=1.0" in table
    for name in ("evaluation.md", "evaluation.json", "error.png", "rms.png"):
        assert (report / name).stat().st_size > 0


@pytest.mark.parametrize(
    ("arguments", "message"),
    [
        (["train", "--algo", "a2c", "--timesteps", "1", "--out", "x"], "valid: ['ppo', 'sac'"),
        (["train", "--env", "Ant-v5", "--timesteps", "1", "--out", "x"], "unknown env 'Ant-v5'"),
        (["evaluate", "--agent", "champion"], "shipped agents are ['track-residual'"),
        (["evaluate", "--policy", "oracle"], "valid: ['reference', 'reference-stable'"),
        (["evaluate", "--seed", "10000"], "periodic-evaluation seeds"),
        (["evaluate", "--agent", "track-residual", "--checkpoint", "last"],
         "unknown checkpoint 'last'; valid: ['best', 'final']"),
    ],
)
def test_bad_names_get_errors_that_list_the_valid_ones(arguments, message, capsys, tmp_path):
    assert main(arguments) == 2
    assert message in capsys.readouterr().err


def test_the_shipped_agent_acts_on_track_residual():
    """...and was trained on its defaults: every env kwarg it saved is the default, but the
    decision interval, which it applies itself on the per-step env, and its base, which it
    gave as a name and kwargs that make it the default base part by part."""
    agent = load_pretrained("track-residual")
    defaults = {**RESIDUAL_DEFAULTS, **TRACK_RESIDUAL_DEFAULTS}
    trained = dict(agent.config["env_kwargs"])
    assert base_policy_name(trained) == RESIDUAL_DEFAULTS["base_policy"]
    for key in ("base_policy", "base_policy_kwargs"):
        trained.pop(key, None)
    assert trained.pop("decision_steps") == 10
    assert "decision_steps" not in agent.condition_kwargs()
    env = gym.make("usm_gym/TrackResidual-v1")
    assert trained.pop("residual_scale", None) in (
        None, env.get_wrapper_attr("residual_scale")  # the default None: the ladder's two rungs
    )
    for key, value in trained.items():  # as JSON saved them (a pair is a list there)
        assert json.loads(json.dumps(defaults[key])) == value, key
    observation, _ = env.reset(seed=20_000)
    for _ in range(20):
        action, _ = agent.predict(observation)
        assert action.shape == env.action_space.shape and np.isfinite(action).all()
        observation, *_ = env.step(action)
    valid = "valid: \\['track-residual', 'track-mismatch', 'hold-mismatch', 'track-scratch'\\]"
    with pytest.raises(ValueError, match=valid):
        load_pretrained("track-champion")


@pytest.mark.slow
@pytest.mark.parametrize(
    ("algo", "small"),
    [
        ("ppo", ["n_envs:1", "n_steps:64", "batch_size:32", "n_epochs:1"]),
        ("sac", ["learning_starts:32", "batch_size:32", "buffer_size:1000"]),  # with callbacks
        ("ars", ["n_delta:2", "n_eval_episodes:1"]),  # with CommonScenarios
    ],
)
def test_rl_zoo3_trains_with_the_shipped_hyperparameters(algo, small, tmp_path):
    command = [sys.executable, "-m", "rl_zoo3.train", "--algo", algo]
    command += ["--env", "usm_gym/TrackResidual-v1", "--gym-packages", "usm_gym"]
    command += ["--conf-file", str(REPO / "agents" / "hyperparams" / f"{algo}.yml")]
    command += ["-n", "128", "--eval-freq", "-1", "--log-folder", str(tmp_path), "--seed", "0"]
    command += ["--hyperparams", *small]
    command += ["--env-kwargs", "episode_seconds:1.0"]
    result = subprocess.run(command, capture_output=True, text=True, timeout=300, cwd=tmp_path)
    assert result.returncode == 0, result.stderr[-2000:]
    assert list(tmp_path.rglob("usm_gym-TrackResidual-v1.zip"))  # rl-zoo3 names it so


def test_the_gate_offset_is_refused_outside_the_gate_space_and_beyond_the_ladder():
    """g_0 lies in [0, number of rungs] and belongs to the gate space only; None (the default:
    0.5 for the gate) and 0 are accepted by every space."""
    with pytest.raises(ValueError, match="gate_offset is for residual_space='gate'"):
        gym.make("usm_gym/TrackResidual-v1", residual_space="thrusters", gate_offset=0.5)
    with pytest.raises(ValueError, match="gate_offset must be .* <= 2.0, got 2.5"):
        gym.make("usm_gym/TrackResidual-v1", gate_offset=2.5)
    with pytest.raises(ValueError, match="gate_offset must be .* >= 0.0"):
        gym.make("usm_gym/TrackResidual-v1", gate_offset=-0.1)
    env = gym.make("usm_gym/TrackResidual-v1", residual_space="thrusters", gate_offset=0.0)
    assert env.get_wrapper_attr("gate_offset") == 0.0
    assert gym.make("usm_gym/TrackResidual-v1", residual_space="wrench").get_wrapper_attr(
        "gate_offset") == 0.0
    default = gym.make("usm_gym/TrackResidual-v1")
    assert default.get_wrapper_attr("gate_offset") == RESIDUAL_DEFAULTS["gate_offset"] == 0.5
    assert default.get_wrapper_attr("residual_scale") == 1.5  # g reaches the top rung at r = 1
    gate = default.get_wrapper_attr("gate")
    assert [gate(np.array([r])) for r in (-1.0, -1 / 3, 0.0, 1.0)] == pytest.approx(
        [0.0, 0.0, 0.5, 2.0])  # g = max(0.5 + 1.5 r, 0)
    at = default.get_wrapper_attr("residual_at_gate")
    assert [gate(np.array([at(g)])) for g in (0.25, 0.5, 1.0, 2.0)] == pytest.approx(
        [0.25, 0.5, 1.0, 2.0])
    assert at(0.5) == 0.0 and at(2.0) == pytest.approx(1.0)


def test_the_gate_floor_raises_a_low_gate_with_the_mass_centres_drift():
    """gate_floor (l_0, k): the gate is max(g_0 + s r, 0, min(k (l - l_0), n)), l the observed
    horizontal drift of the mass centre (the drift lengths' first); it lifts an agent that asks
    for no thrust in a current, and a floor that never binds leaves the env bit for bit."""
    kwargs = {"sensor_noise": "ideal", "current": [0.15, 0.0, 0.0], "episode_seconds": 2.0,
              "observe_drift_norms": True, "observe_history": 0}  # the lengths last
    floored = gym.make("usm_gym/TrackResidual-v1", **kwargs, gate_floor=(0.01, 20.0))
    far = gym.make("usm_gym/TrackResidual-v1", **kwargs, gate_floor=(100.0, 20.0))
    plain = gym.make("usm_gym/TrackResidual-v1", **kwargs, gate_floor=NO_FLOOR)
    observations = [env.reset(seed=6)[0] for env in (floored, far, plain)]
    none = np.array([-1.0], np.float32)  # g_0 + s r < 0: the agent asks for the base alone
    gates = []
    for _ in range(80):
        length = float(observations[0][-2])
        steps = [env.step(none) for env in (floored, far, plain)]
        expected = float(np.clip(20.0 * (length - 0.01), 0.0, 2.0))
        assert steps[0][4]["gate"] == pytest.approx(expected, rel=1e-5, abs=1e-6)
        gates.append(steps[0][4]["gate"])
        assert steps[1][4]["gate"] == steps[2][4]["gate"] == 0.0
        np.testing.assert_array_equal(steps[1][0], steps[2][0])
        assert steps[1][1] == steps[2][1]
        observations = [step[0] for step in steps]
    assert gates[0] == 0.0 and max(gates) > 0.3  # the current carried it past l_0
    high = np.array([1.0], np.float32)  # above the floor the agent's gate stands
    assert floored.step(high)[4]["gate"] == pytest.approx(2.0)
    with pytest.raises(ValueError, match="gate_floor is for residual_space='gate'"):
        gym.make("usm_gym/TrackResidual-v1", residual_space="thrusters", gate_floor=(0.0, 5.0))
    with pytest.raises(ValueError, match="gate_floor must be"):
        gym.make("usm_gym/TrackResidual-v1", gate_floor=5.0)
    with pytest.raises(ValueError, match="gate_floor k must be .* >= 0.0"):
        gym.make("usm_gym/TrackResidual-v1", gate_floor=(0.0, -1.0))


def test_the_default_floor_belongs_to_the_gate_and_a_zero_slope_is_none():
    """None (the default) is the shipped agent's floor in the gate space and none elsewhere; a
    slope of 0 is no floor in every space (and no drift tracked for it)."""
    default = gym.make("usm_gym/TrackResidual-v1")
    assert default.get_wrapper_attr("gate_floor") == RESIDUAL_DEFAULTS["gate_floor"]
    assert RESIDUAL_DEFAULTS["gate_floor"] == (0.05, 10.0)
    for space in ("thrusters", "joints", "all", "wrench"):
        env = gym.make("usm_gym/TrackResidual-v1", residual_space=space)
        assert env.get_wrapper_attr("gate_floor") is None, space
        env = gym.make("usm_gym/TrackResidual-v1", residual_space=space, gate_floor=NO_FLOOR)
        assert env.get_wrapper_attr("gate_floor") is None, space
    env = gym.make("usm_gym/TrackResidual-v1", gate_floor=(0.3, 0.0), observe_mass_center=False,
                   observe_drift_norms=False)
    assert env.get_wrapper_attr("gate_floor") is None
    assert not env.get_wrapper_attr("_track_center")
