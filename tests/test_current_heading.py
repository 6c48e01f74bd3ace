"""benchmarks/current_heading.py: a current's heading to the robot's axis, and why it matters."""


import gymnasium as gym
import numpy as np
import pytest
from conftest import load_benchmark

import usm_gym  # noqa: F401  (registers the environments)
from baselines.evaluation import rollout
from baselines.policies import make_named_policy


def _module():
    return load_benchmark("current_heading")


def test_the_current_along_the_axis_names_its_class():
    heading = _module()
    axis = np.array([0.6, 0.8, 0.0])
    assert heading.axial_current(np.array([0.3, 0.4, 0.05]), axis) == pytest.approx(0.5)
    assert heading.axial_current(np.array([-0.8, 0.6, 0.0]), axis) == pytest.approx(0.0)
    values = (-0.1, -0.031, -0.03, 0.0, 0.03, 0.031)
    assert [heading.current_class(v) for v in values] == [
        "toward the base", "toward the base", "across", "across", "across",
        "toward the end-effector"]
    with pytest.raises(ValueError, match="finite"):
        heading.current_class(float("nan"))


@pytest.fixture(scope="module")
def records():
    """The same seeded 6 s episode of soft mass-centre keeping in a 0.15 m/s current along the
    robot's axis and against it."""
    runs = {}
    for name, speed in (("with", 0.15), ("against", -0.15)):
        env = gym.make("usm_gym/Track-v1", trajectory="random", sensor_noise="ideal",
                       current=[speed, 0.0, 0.0], episode_seconds=6.0)
        policy = make_named_policy("stable-hydro-quasi-static-soft-mass-center", env)
        runs[name] = rollout(policy, env, seed=3)
        env.close()
    return runs


def test_the_error_splits_into_its_axial_and_across_parts(records):
    heading = _module()
    for record in records.values():
        metrics = heading.heading_metrics(record)
        assert metrics["axial_rms_error"] ** 2 + metrics["across_rms_error"] ** 2 == (
            pytest.approx(metrics["rms_position_error_m"] ** 2, rel=1e-9))
        axis = heading.heading_axis(metrics["axis_heading"])
        np.testing.assert_allclose(axis, heading.start_axis(record), atol=1e-12)


def test_a_head_on_current_takes_the_reference_out_of_the_straight_arm_s_reach(records):
    """The same current reversed: toward the end-effector the arm pulls its tip back and the
    error stays small; toward the base (head on) the error grows several-fold, and nearly all
    of it lies along the axis, where the straight arm cannot reach further."""
    heading = _module()
    with_arm = heading.heading_metrics(records["with"])
    head_on = heading.heading_metrics(records["against"])
    axis = heading.start_axis(records["against"])
    axial = heading.axial_current(np.array([-0.15, 0.0, 0.0]), axis)
    assert heading.current_class(axial) == "toward the base" and axial < -0.14
    assert head_on["rms_position_error_m"] > 3.0 * with_arm["rms_position_error_m"]
    assert head_on["axial_rms_error"] > 0.9 * head_on["rms_position_error_m"]


def test_the_reach_push_brings_the_reference_back_within_reach_from_noisy_measurements():
    """The head-on episode again, with realistic sensors (the end-effector fixed to 2 cm): the
    same controller with the reach push (thrust along the axis on the estimated end-effector
    error) takes its RMS error to less than half (1.91 -> 0.62 cm; what it leaves is still
    mostly along the axis, 89 % against 99 % of the RMS)."""
    heading = _module()
    runs = {}
    for name in ("stable-hydro-quasi-static-soft-mass-center",
                 "stable-hydro-quasi-static-soft-mass-center-reach"):
        env = gym.make("usm_gym/Track-v1", trajectory="random", sensor_noise="realistic",
                       current=[-0.15, 0.0, 0.0], episode_seconds=6.0)
        runs[name] = heading.heading_metrics(rollout(make_named_policy(name, env), env, seed=3))
        env.close()
    plain, pushed = runs.values()
    assert plain["axial_rms_error"] > 0.9 * plain["rms_position_error_m"]
    assert pushed["rms_position_error_m"] < 0.5 * plain["rms_position_error_m"]


def test_the_figure_draws_every_row_even_beyond_its_markers(tmp_path, monkeypatch):
    """More rows than markers (the default rows and the agent are nine): each row still gets
    its scatter and its legend entry (a zip with the marker string once dropped the last rows,
    the shipped agent among them)."""
    import matplotlib.figure

    heading = _module()
    drawn = []
    monkeypatch.setattr(matplotlib.figure.Figure, "savefig",
                        lambda self, *a, **k: drawn.append(self.axes[0]))
    rows = {f"policy {k}": {"axial_current": [0.01 * k], "rms_position_error_m": [0.005]}
            for k in range(len(heading.MARKERS) + 3)}
    heading.figure(rows, tmp_path / "heading.png")
    (axes,) = drawn
    assert len(axes.collections) == len(rows)
    assert [text.get_text() for text in axes.get_legend().get_texts()] == list(rows)
