"""The classical frontier benchmark: its Pareto front and a run end to end on a tiny budget."""

import json

import pytest
from conftest import load_benchmark

from baselines import frontier_report, frontier_sweep
from baselines.evaluation import DESIGN_PLANT_CONDITIONS


def make_env():
    import gymnasium as gym

    return gym.make("usm_gym/Track-v1")


def load_frontier():
    return load_benchmark("frontier")


def test_the_pareto_front_keeps_exactly_the_undominated_points():
    points = [(3.0, 10.0), (1.0, 50.0), (2.0, 20.0), (2.5, 30.0), (1.0, 60.0), (3.0, 10.0)]
    # (2.5, 30) is dominated by (2, 20), (1, 60) by (1, 50); equal points do not dominate
    assert frontier_report.pareto_front(points) == [0, 5, 2, 1]


@pytest.mark.slow
def test_the_same_controller_under_two_labels_is_evaluated_once():
    entries = frontier_sweep.controllers()
    same = frontier_sweep.same_controllers(frontier_sweep.controller_settings(entries))
    assert same["stable-station kp 100 ko 200 kd 100 ki 30 K 8"] == "stable-station"
    assert same["stable-station kp 25 ko 50 kd 15 ki 0 K 6 hydro"] == "stable-hydro-soft-station"
    assert same["stable-station kp 100 ko 200 kd 100 ki 30 damped"] == (
        "stable-hydro-damped-station"
    )
    # different gains, GJM or arm stay apart
    assert same["stable-station kp 100 ko 200 kd 100 ki 30 K 6 hydro"] == (
        "stable-station kp 100 ko 200 kd 100 ki 30 K 6 hydro"
    )
    assert same["stable-hydro-damped"] == "stable-hydro-damped"
    assert same["mass-center kp 100 kd 100 ki 5 kw 200 reach 500 damped"] == (
        "stable-hydro-damped-mass-center-reach"
    )
    assert same["stable-hydro-damped-mass-center-reach"] != "stable-hydro-damped-mass-center"
    fused = f"mass-center kp 100 kd 100 ki 5 kw 200 reach 500 damped {frontier_sweep.FUSED}"
    assert same[fused] == "stable-hydro-damped-mass-center-reach-fused"  # its named twin
    assert same[fused] != same["stable-hydro-damped-mass-center-reach"]  # another controller
    assert entries[fused](make_env()).estimator.weight == frontier_sweep.FUSED_FIX_WEIGHT < 1
    assert len(set(same.values())) < len(entries)


def test_the_benchmark_runs_48_episodes_on_the_mismatched_plant_and_says_which_seeds():
    from baselines.evaluation import BENCHMARK_CONDITIONS, benchmark_episodes

    assert benchmark_episodes() == {"a": 12, "b": 12, "c": 12, "d": 48}
    assert benchmark_episodes(3) == dict.fromkeys(BENCHMARK_CONDITIONS, 3)
    for bad in (0, -2, 2.5, True, "12"):
        with pytest.raises(ValueError, match="episodes must be an integer >= 1"):
            benchmark_episodes(bad)
    assert frontier_report.seeds_text(20000, benchmark_episodes()) == (
        "12 episodes per condition (seeds 20000-20011), 48 episodes in (d) "
        "(seeds 20000-20047)")
    assert frontier_report.seeds_text(10000, benchmark_episodes(1)) == (
        "1 episode per condition (seeds 10000-10000)")
    # a record written before (d) had its own count ran that count everywhere
    assert frontier_report.recorded_episodes({"episodes": 12}) == benchmark_episodes(12)


def test_the_defaults_rule_reads_the_design_plant_s_conditions_only():
    """The rule that chose ReferencePolicy's gains (on (a)-(c)) picks as it did when (d) came:
    a gain set far better on the mismatched plant does not move it."""
    def rows(x: float, y: float) -> dict:
        return {"reference": {"rms_position_error_m": 0.03, "energy": 2000.0},
                "stable-station x": {"rms_position_error_m": x, "energy": 1000.0},
                "stable-station y": {"rms_position_error_m": y, "energy": 1000.0}}

    results = {key: rows(0.010, 0.012) for key in DESIGN_PLANT_CONDITIONS}
    assert frontier_report.select_defaults(results) == "stable-station x"
    results["d"] = rows(0.300, 0.020)  # y's mean over the four would be the lower
    assert frontier_report.select_defaults(results) == "stable-station x"


@pytest.mark.slow
def test_the_frontier_command_runs_end_to_end(tmp_path):
    frontier = load_frontier()
    readme = tmp_path / "controllers.md"
    readme.write_text(f"# x\n{frontier.BLOCK_START}\nold\n{frontier.BLOCK_END}\ntail\n")
    only = ["reference", "traditional", "stable-station kp 50 ko 100 kd 40 ki 5"]
    frontier.main(["--episodes", "1", "--episode-seconds", "0.5", "--out", str(tmp_path / "f"),
                   "--page", str(readme), "--only", *only])
    record = json.loads((tmp_path / "f" / "frontier.json").read_text())
    assert set(record["results"]) == {"a", "b", "c", "d"}
    for rows in record["results"].values():
        assert list(rows) == only
        for row in rows.values():
            assert row["energy"] == pytest.approx(row["thruster_energy"] + row["joint_energy"])
            assert 0.0 <= row["rms_position_error_m"] < 0.2
    assert record["results"]["a"]["reference"]["thruster_energy"] == 0.0  # damping after 7 s
    assert record["results"]["a"]["traditional"]["thruster_energy"] > 0.0
    text = readme.read_text()
    assert "old" not in text and "| `traditional` |" in text and text.endswith("tail\n")
    assert "![The classical frontier](f/frontier.png)" in text
    assert (tmp_path / "f" / "frontier.png").stat().st_size > 10_000
    results = record["results"]
    chosen = frontier_report.select_defaults(results)
    design = [results[key] for key in DESIGN_PLANT_CONDITIONS]
    budget = sum(rows["reference"]["energy"] for rows in design)
    swept = sum(rows[only[2]]["energy"] for rows in design)
    assert chosen == (only[2] if swept <= budget else None)
    with pytest.raises(SystemExit, match="unknown controllers"):
        frontier.main(["--only", "oracle", "--out", str(tmp_path / "g")])


@pytest.mark.slow
def test_add_runs_only_the_missing_controllers_and_gives_a_full_runs_numbers(
    tmp_path, monkeypatch
):
    """``--add`` keeps the saved rows as they are (a doctored number stays), runs the missing
    controller, and that row equals a run of it alone (in one process, the others on two
    workers); a row whose recorded settings are not the controller's runs again, and so does
    every row of a condition the record ran with other episodes; it refuses a record of other
    seeds."""
    frontier = load_frontier()
    tiny = ["--episodes", "1", "--episode-seconds", "0.3"]
    out = tmp_path / "f"
    frontier.main([*tiny, "--out", str(out), "--only", "reference", "traditional"])
    path = out / "frontier.json"
    record = json.loads(path.read_text())
    record["results"]["a"]["reference"]["energy"] = -1.0  # kept, not rerun
    record["results"]["a"]["traditional"]["energy"] = -1.0  # rerun: it ran with other settings
    record["controllers"]["traditional"] = record["controllers"]["traditional"].replace(
        "kp=", "kp=1")
    record["results"]["d"]["reference"]["energy"] = -1.0  # rerun: (d) ran with 2 episodes
    record["episodes"]["d"] = 2
    path.write_text(json.dumps(record))
    added = "stable-no-thrusters"
    entries = frontier_sweep.controllers()
    kept = {label: entries[label] for label in ("reference", "traditional", added)}
    monkeypatch.setattr(frontier, "controllers", lambda: kept)
    frontier.main([*tiny, "--out", str(out), "--add"])
    monkeypatch.undo()
    results = json.loads(path.read_text())["results"]
    assert list(results["b"]) == ["reference", "traditional", added]
    assert results["a"]["reference"]["energy"] == -1.0
    assert json.loads(path.read_text())["episodes"] == dict.fromkeys("abcd", 1)
    frontier.main([*tiny, "--out", str(tmp_path / "alone"), "--only", added, "traditional",
                   "reference", "--workers", "1"])  # in this process: the same numbers
    alone = json.loads((tmp_path / "alone" / "frontier.json").read_text())["results"]
    for key in results:
        assert results[key][added] == alone[key][added]
        assert results[key]["traditional"] == alone[key]["traditional"]
        assert (results[key]["reference"] == alone[key]["reference"]) is (key != "a")
    with pytest.raises(SystemExit, match="ran with"):
        frontier.main(["--episodes", "1", "--seed", "10000", "--out", str(out), "--add"])


def assert_held_gate_is(ladder, classical, gate: float, residual: float | None = None) -> None:
    """A ladder env held at ``gate`` (by the constant ``residual``, gate / 2 by default: scale
    2, no offset) applies the ``classical`` controller's action, step by step (30 steps, no
    thruster saturated, the thrusters working)."""
    import numpy as np

    residual = gate / 2.0 if residual is None else residual
    observation, _ = ladder.reset(seed=5)
    start = True
    for _ in range(30):
        action, _ = classical.predict(observation[:49], episode_start=np.array([start]))
        start = False
        observation, _, _, _, info = ladder.step(np.array([residual], np.float32))
        assert np.abs(action[8:]).max() < 1.0
        np.testing.assert_allclose(info["applied_action"], action, atol=1e-5)
    assert np.abs(action[8:]).max() > 0.01


@pytest.mark.parametrize("gate", [0.5, 1.5])
def test_a_ladder_held_at_one_gate_is_its_frontier_controller(gate):
    """The frontier's constant-gate ladder controllers thrust what a ladder gate held at g
    does (stationkeeping is linear in its gains and restoring share; no saturation here)."""
    import gymnasium as gym

    kwargs = {"trajectory": "random", "current": "random", "episode_seconds": 1.0}
    ladder = gym.make("usm_gym/TrackResidual-v1", **kwargs, residual_scale=2.0, gate_offset=0.0,
                      base_policy="stable-hydro-no-thrusters",
                      gate_policy=["stable-hydro-soft-station", "stable-station"])
    plain = gym.make("usm_gym/Track-v1", **kwargs)
    held = frontier_sweep.controllers()[frontier_sweep.ladder_label(gate)]
    assert_held_gate_is(ladder, held(plain), gate)


@pytest.mark.parametrize("gate", [0.5, 1.5])
def test_the_damped_arm_mass_center_ladder_held_at_one_gate_is_its_frontier_controller(gate):
    """The mass-centre ladder on the damped arm (no thrust -> soft -> default keeping, the
    shipped SAC agent's before) held at g thrusts what the frontier's mass-centre controller
    with the interpolated gains does: the keeping is linear in its gains (no saturation)."""
    import gymnasium as gym

    from baselines.policies import SOFT_MASS_CENTER

    kwargs = {"trajectory": "random", "current": "random", "episode_seconds": 1.0}
    ladder = gym.make("usm_gym/TrackResidual-v1", **kwargs, base_policy="stable-hydro-damped",
                      gate_policy=["stable-hydro-damped-mass-center"] * 2,
                      gate_policy_kwargs=[{"thrusters": SOFT_MASS_CENTER}, None], gate_offset=0.0,
                      residual_scale=2.0)
    plain = gym.make("usm_gym/Track-v1", **kwargs)
    label = frontier_sweep.mass_center_label(*frontier_sweep.mass_center_ladder_gains(gate))
    assert_held_gate_is(ladder, frontier_sweep.controllers()[label](plain), gate)


QUASI_STATIC_LADDERS = {
    "fused fix": ["stable-hydro-quasi-static-soft-mass-center-reach-fused",
                  "stable-hydro-quasi-static-mass-center-reach-fused"],
    "reach push": ["stable-hydro-quasi-static-soft-mass-center-reach",
                   "stable-hydro-quasi-static-mass-center-reach"],
    "no reach push": ["stable-hydro-quasi-static-soft-mass-center",
                      "stable-hydro-quasi-static-mass-center"],
}
"""The quasi-static arm's ladders: the shipped agent's (the reach push on the fused fix) and
the two agents' before it."""


@pytest.mark.parametrize("gate", [0.5, 1.5])
@pytest.mark.parametrize("rungs", list(QUASI_STATIC_LADDERS))
def test_a_zero_residual_around_a_gate_offset_is_the_quasi_static_ladder_held_there(rungs, gate):
    """With ``gate_offset`` g_0 a zero residual holds the gate at g_0: on the quasi-static arm's
    ladders (with the reach push on the fused fix, the shipped agent's, on the measured fix and
    without the push, the agents' before) that is the frontier's mass-centre controller at the
    interpolated gains (the reach gain K_r times g up to the first rung, K_r above it; the arm
    and the rungs on the same fix); a residual of -g_0 / s turns the thrusters off (the base
    alone), +(2 - g_0) / s reaches the top rung. TrackResidual-v1's defaults are the fused
    ladder around g_0 = 0.5 with s = 1.5: a residual of (g - 0.5) / 1.5 holds them at g."""
    import gymnasium as gym
    import numpy as np

    from baselines.policies import REACH_GAIN

    kwargs = {"trajectory": "random", "current": "random", "episode_seconds": 1.0}
    fused = rungs == "fused fix"
    ladder_kwargs = {
        "base_policy": "stable-hydro-quasi-static" + ("-fused" if fused else ""),
        "gate_policy": QUASI_STATIC_LADDERS[rungs],
        "gate_policy_kwargs": [None, None], "gate_offset": gate, "residual_scale": 1.5,
    }
    reach = 0.0 if rungs == "no reach push" else REACH_GAIN * min(gate, 1.0)
    controllers = frontier_sweep.controllers()
    plain = gym.make("usm_gym/Track-v1", **kwargs)
    label = frontier_sweep.mass_center_label(*frontier_sweep.mass_center_ladder_gains(gate),
                                       frontier_sweep.QUASI_STATIC, reach)
    label += f" {frontier_sweep.FUSED}" if fused else ""
    assert_held_gate_is(gym.make("usm_gym/TrackResidual-v1", **kwargs, **ladder_kwargs),
                        controllers[label](plain), gate, residual=0.0)
    if fused:  # the defaults' ladder
        assert_held_gate_is(gym.make("usm_gym/TrackResidual-v1", **kwargs),
                            controllers[label](plain), gate, residual=(gate - 0.5) / 1.5)
    top = controllers[QUASI_STATIC_LADDERS[rungs][1]](plain)
    assert_held_gate_is(gym.make("usm_gym/TrackResidual-v1", **kwargs, **ladder_kwargs),
                        top, 2.0, residual=(2.0 - gate) / 1.5)
    off = gym.make("usm_gym/TrackResidual-v1", **kwargs, **ladder_kwargs)
    off.reset(seed=5)
    for residual in (-gate / 1.5, -1.0):
        info = off.step(np.array([residual], np.float32))[4]
        np.testing.assert_array_equal(info["applied_action"], info["base_action"])
        assert not info["applied_action"][8:].any()  # the quasi-static arm has no thrust
