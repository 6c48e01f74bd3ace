"""benchmarks/endurance.py: holding the thesis maneuver's last point in a steady current."""

import math

import numpy as np
import pytest
from conftest import load_benchmark


def _module():
    return load_benchmark("endurance")


def test_the_conditions_are_still_water_and_one_speed_from_evenly_spaced_headings():
    endurance = _module()
    waters = endurance.conditions(0.2, 8, 100)
    assert waters[0].current is None and waters[0].label == "still water"
    currents = np.array([w.current for w in waters[1:]])
    np.testing.assert_allclose(np.linalg.norm(currents, axis=1), 0.2)
    headings = np.degrees(np.arctan2(currents[:, 1], currents[:, 0])) % 360
    np.testing.assert_allclose(headings, np.arange(8) * 45.0, atol=1e-9)
    assert [w.seed for w in waters] == list(range(100, 109))  # one seed a condition
    for speed, headings in ((0.0, 8), (-0.1, 8), (math.nan, 8), (3.5, 8), (0.2, 0)):
        with pytest.raises(ValueError, match="--speed|--headings"):
            endurance.conditions(speed, headings, 0)


def test_a_hold_is_summarised_by_its_last_minute_its_worst_instant_and_its_last_half():
    """Two minutes at 0.5 s a step: a spike during the maneuver is not the worst instant, the
    last minute's RMS is that of its errors, saturations and energy count the last half."""
    endurance = _module()
    dt, steps = 0.5, 240
    errors = np.full(steps, 0.01)
    errors[3] = 5.0  # t = 1.5 s, within the maneuver
    errors[100] = 0.04
    errors[-120:] = np.tile([0.03, 0.04], 60)
    energy = np.arange(1, steps + 1) * 10.0  # 20 J/s
    saturations = np.minimum(np.arange(steps), 50)  # stop growing at step 50
    summary = endurance.summarize(errors, energy, saturations, dt, steps, False)
    assert summary["rms_last_minute_m"] == pytest.approx(np.sqrt((0.03**2 + 0.04**2) / 2))
    assert summary["worst_after_maneuver_m"] == pytest.approx(0.04)
    assert summary["saturations"] == 50 and summary["saturations_last_half"] == 0
    assert summary["energy_per_minute_j"] == pytest.approx(1200.0)
    assert len(summary["window_max_m"]) == 12 and summary["window_max_m"][0] == 5.0
    assert not summary["diverged"]


def test_a_diverged_hold_counts_its_missing_steps_as_infinitely_wrong():
    endurance = _module()
    errors = np.full(400, np.nan)
    errors[:200] = 0.01
    summary = endurance.summarize(errors, np.zeros(400), np.zeros(400), 0.5, 200, True)
    assert summary["diverged"] and summary["worst_after_maneuver_m"] == math.inf
    assert endurance.centimetres(math.inf) == "diverged"


def test_without_the_hold_an_axial_current_turns_the_robot_out_of_reach():
    """0.15 m/s along the robot's axis, 90 s: mass-centre keeping with the reach push loses
    the point (the current's moment pitches the slender robot until its arm cannot reach);
    the same controller with the hold (attitude hold, a wider integral clamp, joint
    centering: the named "...-hold") keeps it, and the thesis's controller drifts away with
    the current."""
    endurance = _module()
    water = endurance.Condition("axial", (0.15, 0.0, 0.0), 10_000)
    name = "stable-hydro-damped-mass-center-reach-fused"
    free = endurance.hold(name, water, 1.5)
    held = endurance.hold(f"{name}-hold", water, 1.5)
    assert free["worst_after_maneuver_m"] > 0.10
    assert held["worst_after_maneuver_m"] < 0.03 and held["rms_last_minute_m"] < 0.01
    assert held["saturations_last_half"] == 0
    thesis = endurance.hold("reference", water, 1.0)
    assert thesis["rms_last_minute_m"] > 1.0  # metres: it goes where the water goes


def test_bad_arguments_are_refused_before_anything_runs(tmp_path, capsys):
    endurance = _module()
    for argv, message in ((["--agents", "nope"], "no agent 'nope'"),
                          (["--minutes", "0.5"], "--minutes must be in"),
                          (["--speed", "-1"], "--speed must be in"),
                          (["--overrides", "[1]"], "must be a JSON object")):
        with pytest.raises(SystemExit):
            endurance.main([*argv, "--out", str(tmp_path)])
        assert message in capsys.readouterr().err
    assert not list(tmp_path.iterdir())
