"""Closed-loop stability: the linearisation, the thesis controller's growing roll mode, and the
stabilised controller (thesis section 4.6.3; beyond the thesis)."""

import numpy as np
import pytest

from baselines import ReferencePolicy, rollout, tracking_metrics
from baselines.cases import CASES, make_environment
from baselines.policies import make_named_policy
from baselines.stability import (
    NEUTRAL_TOLERANCE,
    hold_env,
    linearize,
    modes,
    quasi_static_loop_gains,
)
from usm_gym import mjcf

Q0 = np.array(mjcf.keyframe_joint_positions("twitch"))


def fastest(env, q, **kwargs):
    policy = ReferencePolicy(env, attitude_damping=False, **kwargs)
    jacobian, residual = linearize(env, policy, q)
    return modes(jacobian, env.dt), residual


def test_without_restoring_forces_no_mode_grows():
    """In water without inertia (the thesis's rigid-body model) nothing grows at all."""
    result, residual = fastest(hold_env(hydrostatics=False, added_mass=False), Q0)
    assert residual < 1e-12  # an exact fixed point: nothing pulls on the still robot
    assert result[0].growth_rate < NEUTRAL_TOLERANCE


@pytest.mark.parametrize("gjm", ["rigid", "hydrodynamic"])
def test_without_restoring_forces_nothing_grows_in_water_with_added_mass(gjm):
    result, residual = fastest(hold_env(hydrostatics=False), Q0, gjm=gjm)
    assert residual < 1e-12
    assert result[0].growth_rate < NEUTRAL_TOLERANCE


@pytest.mark.parametrize("epsilon", [3e-4, 3e-5])
def test_the_rates_do_not_depend_on_the_difference_step(epsilon):
    """Central differences of the water's |v| v drag and of float32-rounded observations and
    actions split the neutral Jordan pairs by about sqrt(perturbation) / dt: at this hold
    without restoring forces the drag made a real mode of +0.082/s at a step of 3e-4 and
    +0.027/s at 3e-5 (the rounding, at q0, +0.013/s whatever the step). Taken at rest without
    the drag (whose slope there is zero) and in full precision, nothing grows at either step."""
    env = hold_env(hydrostatics=False)
    q = np.random.default_rng(0).uniform(-0.4, 0.4, (8, 8))[7]
    policy = ReferencePolicy(env, attitude_damping=False, stabilize=True, position_gain=6.0)
    jacobian, _ = linearize(env, policy, q, epsilon=epsilon)
    assert modes(jacobian, env.dt)[0].growth_rate < 2 * NEUTRAL_TOLERANCE


def test_the_thesis_controller_has_a_growing_roll_oscillation_at_q0():
    """The hydrostatic roll pendulum: a complex pair, base roll rate dominant, period near the
    0.81 s of the uncontrolled roll (tests/test_envs.py), growing at about 0.04/s."""
    result, _ = fastest(hold_env(hydrostatics=True), Q0)
    roll = [mode for mode in result if mode.shape[0][0] == "base_rate_x"]
    assert roll and 0.03 < roll[0].growth_rate < 0.2
    assert 0.7 < roll[0].period < 1.0


def test_stabilize_removes_the_growing_modes_at_q0():
    result, _ = fastest(hold_env(hydrostatics=True), Q0, stabilize=True)
    assert result[0].growth_rate < NEUTRAL_TOLERANCE
    assert not any(mode.shape[0][0].startswith("base_rate") for mode in result[:6])


def test_linearisation_is_taken_at_the_closed_loops_fixed_point():
    """At a random hold with restoring forces the hold drifts (servo sag, the design model's
    equilibrium): without the Newton steps |F(x) - x| is about 1e-3, with them rounding."""
    env = hold_env(hydrostatics=True)
    q = np.random.default_rng(0).uniform(-0.4, 0.4, (2, 8))[1]
    policy = ReferencePolicy(env, attitude_damping=False, stabilize=True)
    _, drift = linearize(env, policy, q, fixed_point=False)
    _, residual = linearize(env, policy, q)
    assert drift > 1e-4
    assert residual < 1e-10


def test_linearisation_predicts_the_simulated_growth():
    """The thesis controller kicked at q0: the roll oscillation's envelope grows at the rate the
    linearisation gives (within 30 %)."""
    env = hold_env(hydrostatics=True, hydrodynamics=False)
    result, _ = fastest(env, Q0)
    rate = next(mode for mode in result if mode.shape[0][0] == "base_rate_x").growth_rate
    qpos, qvel, servo = env.unwrapped.physics_state()
    qvel[3] += 1e-4  # a roll-rate kick
    observation = env.unwrapped.set_physics_state(qpos, qvel, servo)
    policy = ReferencePolicy(env, attitude_damping=False)
    rolls = []
    for _ in range(round(12.0 / env.dt)):
        action, _ = policy.predict(observation)
        observation, *_ = env.step(action)
        rolls.append(observation[env.observation_structure["base_ang_vel"]][0])
    rolls = np.abs(np.array(rolls))
    window = round(2.0 / env.dt)  # envelopes over 2 s windows centred at t = 3 s and 11 s
    early, late = rolls[window : 2 * window].max(), rolls[-window:].max()
    measured = np.log(late / early) / 8.0
    assert measured == pytest.approx(rate, rel=0.3)


@pytest.mark.parametrize("key", ["7", "8"])
def test_stabilised_cases_halve_the_thesis_controller_error(key):
    case = next(c for c in CASES if c.key == key)
    env = make_environment(case)
    errors = [
        tracking_metrics(
            rollout(
                ReferencePolicy(env, attitude_damping=case.attitude_damping, stabilize=stable),
                env,
                seed=0,
            )
        )["rms_position_error_m"]
        for stable in (False, True)
    ]
    assert errors[1] < 0.5 * errors[0]


def test_velocity_damping_takes_out_the_slow_oscillation_of_the_arm_without_thrusters():
    """At the hold where stable-hydro-no-thrusters is least stable (an 11 s oscillation of the
    arm and the base's roll, +0.27/s), the damped arm of stable-hydro-damped (the measured
    end-effector velocity error in CLIK, a gentler base-rate task) lets nothing grow."""
    env = hold_env(hydrostatics=True)
    q = np.random.default_rng(0).uniform(-0.4, 0.4, (2, 8))[1]
    rates = {}
    for name in ("stable-hydro-no-thrusters", "stable-hydro-damped"):
        policy = make_named_policy(name, env)
        jacobian, residual = linearize(env, policy, q)
        assert residual < 1e-10
        rates[name] = modes(jacobian, env.dt)[0]
    assert rates["stable-hydro-no-thrusters"].growth_rate > 0.2
    assert 5.0 < rates["stable-hydro-no-thrusters"].period < 20.0
    assert rates["stable-hydro-damped"].growth_rate < 0.02


def test_a_negative_quasi_static_loop_gain_marks_a_hold_that_drifts():
    """At benchmarks/stability.py's random hold 70 the damped arm commands, for one direction
    of end-effector correction, joint rates that move the end-effector the other way once the
    base has settled at its equilibrium (an eigenvalue of J_eq J# at -0.11): CLIK integrates
    that into a real, non-oscillating growth (+0.22/s). At q0 every eigenvalue is positive
    and nothing grows."""
    env = hold_env(hydrostatics=True)
    drifting = np.random.default_rng(0).uniform(-0.4, 0.4, (71, 8))[70]
    for q, drifts in ((drifting, True), (Q0, False)):
        policy = make_named_policy("stable-hydro-damped", env)
        gains = quasi_static_loop_gains(env, policy, q)
        top = modes(linearize(env, make_named_policy("stable-hydro-damped", env), q)[0],
                    env.dt)[0]
        if drifts:
            assert gains.real.min() < -0.05
            assert top.growth_rate > 0.1 and top.period == np.inf
        else:
            assert gains.real.min() > 0.3
            assert top.growth_rate < NEUTRAL_TOLERANCE


def test_the_quasi_static_secondary_task_takes_out_the_drift_of_a_negative_loop_gain():
    """At random hold 70 (+0.22/s on the damped arm, a negative quasi-static loop gain) the
    secondary task that asks J_eq for the commanded velocity in the GJM's null space
    (quasi_static_weight 0.3) leaves no mode above +0.02/s and the loop gains positive."""
    env = hold_env(hydrostatics=True)
    q = np.random.default_rng(0).uniform(-0.4, 0.4, (71, 8))[70]
    policy = make_named_policy("stable-hydro-damped", env, quasi_static_weight=0.3)
    assert quasi_static_loop_gains(env, policy, q).real.min() > 0.0
    top = modes(linearize(env, policy, q)[0], env.dt)[0]
    assert top.growth_rate < 0.02


def test_the_eigenvalue_figure_draws_every_controller(tmp_path, monkeypatch):
    """benchmarks/stability.py's figure: one legend entry per controller of the spectra (it
    once zipped them with three markers and drew only the first three of nine)."""
    import types

    import matplotlib.figure
    from conftest import load_benchmark

    script = load_benchmark("stability")
    drawn = []
    monkeypatch.setattr(matplotlib.figure.Figure, "savefig",
                        lambda self, *a, **k: drawn.append(self.axes[0]))
    mode = types.SimpleNamespace(growth_rate=-0.1, period=2.0)
    spectra = {name: [mode] for name in script.VARIANTS}
    script.write_figures(tmp_path, spectra, {3.0: (0.1, 0.0), 6.0: (0.2, 0.0)})
    legend = [text.get_text() for text in drawn[0].get_legend().get_texts()]
    assert legend == list(script.VARIANTS) and len(legend) > 3
