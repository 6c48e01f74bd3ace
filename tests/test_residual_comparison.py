"""The residual-RL comparison: its goal checks, and a run end to end on a tiny budget."""

import json

import numpy as np
import pytest
from conftest import load_benchmark

from agents import residual_goals
from agents.comparison import PolicyResult
from baselines.policies import make_named_policy

STIFF_REACH = "stable-hydro-damped-mass-center-stiff-reach"


def load_comparison():
    return load_benchmark("residual_comparison")


def row(error_cm: float, energy: float) -> dict:
    return {"rms_position_error_m": error_cm / 100, "energy": energy}


def result(label: str, errors_cm: list[float]) -> PolicyResult:
    episodes = [{"rms_position_error_m": e / 100} for e in errors_cm]
    return PolicyResult(label, episodes, first=None)


def test_the_goals_say_met_exactly_where_the_numbers_meet_them():
    comparison = load_comparison()
    agent, base = comparison.RESIDUAL_AGENT, "base"
    classical = ["base", "cheap", "accurate"]
    rows = {
        "a": {agent: row(1.40, 50), "base": row(1.45, 26), "cheap": row(1.50, 20),
              "accurate": row(1.20, 200)},
        "b": {agent: row(1.30, 3000), "base": row(27.0, 130), "cheap": row(30.0, 100),
              "accurate": row(1.33, 4400)},
        "c": {agent: row(2.50, 300), "base": row(2.36, 67), "cheap": row(2.40, 60),
              "accurate": row(0.12, 320)},
        "d": {agent: row(2.00, 500), "base": row(60.0, 150), "cheap": row(61.0, 140),
              "accurate": row(2.10, 5000)},
    }
    episodes = {"a": {agent: result(agent, [1.0, 2.6]), "base": result(base, [1.2, 1.5])}}
    lines = residual_goals.goal_table(residual_goals.goal_checks(rows, episodes, classical, base))
    met = {line.split(" | ")[0].lstrip("| "): line.rstrip(" |").split(" | ")[-1]
           for line in lines[2:]}
    assert list(met.values()) == ["yes", "yes", "no", "yes", "no", "yes", "yes", "no", "yes",
                                  "yes"]
    assert "worst +1.10 cm" in lines[6]
    assert "dominated by `base`, `cheap` |" in lines[9]  # both more accurate and cheaper
    assert residual_goals.dominating(rows["c"], agent, classical) == ["base", "cheap"]


def test_the_mismatch_goals_say_met_exactly_where_the_numbers_meet_them():
    agent = residual_goals.MISMATCH_AGENT
    classical = ["cheap", "accurate"]
    rows = {key: {agent: row(1.0, 500), "cheap": row(2.0, 100), "accurate": row(1.1, 900)}
            for key in "abcd"}
    rows["c"]["cheap"] = row(0.9, 100)  # c: dominated
    rows["d"]["accurate"] = row(0.99, 900)  # d: not the most accurate
    def zero(mean: float, worst: float) -> dict:
        return {"episodes": 4, "better": 2, "mean_difference": mean / 100,
                "worst_difference": worst / 100}

    zeros = {"a": zero(-0.1, 0.5), "b": zero(0.01, 0.2), "c": zero(-0.2, 1.01),
             "d": zero(-3.0, 1.0)}
    checks = residual_goals.mismatch_goal_checks(rows, zeros, classical)
    assert [(c.name, c.met) for c in checks] == [
        ("M1", False), ("M2a", True), ("M2b", False), ("M2c", False), ("M2d", True),
        ("M3a", True), ("M3b", True), ("M3c", False), ("M3d", True)]
    assert "`accurate` 0.99 cm at 900 J" in checks[0].measured
    rows["d"]["accurate"] = row(1.01, 400)  # more accurate than it, but dearer: still missed
    assert not residual_goals.mismatch_goal_checks(rows, zeros, classical)[0].met
    rows["d"]["accurate"] = row(1.01, 600)
    assert residual_goals.mismatch_goal_checks(rows, zeros, classical)[0].met



def test_episode_differences_count_the_agents_better_episodes_and_its_worst():
    from agents.comparison import episode_differences

    agent, other = result("agent", [1.0, 2.6, 0.5]), result("zero", [1.2, 1.5, 0.5])
    difference = episode_differences(agent, other)
    assert difference["episodes"] == 3 and difference["better"] == 1  # a tie is not better
    assert difference["mean_difference"] == pytest.approx((-0.2 + 1.1 + 0.0) / 300)
    assert difference["worst_difference"] == pytest.approx(0.011)
    with pytest.raises(ValueError, match="different numbers"):
        episode_differences(agent, result("short", [1.0]))


@pytest.mark.rl
def test_the_mismatch_agents_zero_residual_is_the_most_accurate_classical_on_a_mismatch():
    """track-mismatch's base, the named stiff-reach mass-centre keeping, is the frontier's
    swept controller with K_r 2,000 on the damped arm (the most accurate on a mismatched
    plant), and the agent's zero residual is that controller on the same episode of a
    mismatched plant bit for bit (a zero wrench adds nothing to the base's thrusts); the agent
    itself acts otherwise."""
    import gymnasium as gym

    from agents.comparison import ZERO_RESIDUAL, compare, condition_kwargs
    from agents.residual_goals import MISMATCH_AGENT
    from baselines import frontier_sweep as sweep
    from baselines.evaluation import BENCHMARK_CONDITIONS, rollout, tracking_metrics

    kwargs = {**BENCHMARK_CONDITIONS["d"][1], "episode_seconds": 1.0}
    agent, zero = compare([], [MISMATCH_AGENT, MISMATCH_AGENT + ZERO_RESIDUAL],
                          "usm_gym/Track-v1", kwargs, 1)
    env = gym.make("usm_gym/Track-v1", **condition_kwargs(kwargs))
    label = sweep.mass_center_label(100, 100, 5, 200, sweep.DAMPED, 2000)
    swept = sweep.controllers()[label](env)
    assert swept.parts == make_named_policy(STIFF_REACH, env).parts
    classical = tracking_metrics(rollout(swept, env, seed=20_000))
    assert zero.episodes[0] == classical
    assert agent.episodes[0]["thruster_energy"] != pytest.approx(classical["thruster_energy"],
                                                                 rel=1e-6)


@pytest.mark.rl
def test_the_zero_residual_is_the_classical_controller_it_names_bit_for_bit():
    """The shipped agent's env with a zero action runs its ladder held at 0.5 (on the fused
    fix, as its base), the frontier's controller of that gate: the same episode to the bit."""
    import gymnasium as gym

    from agents.comparison import ZERO_RESIDUAL, compare, condition_kwargs
    from agents.residual_goals import RESIDUAL_AGENT
    from baselines import frontier_sweep as sweep
    from baselines.evaluation import rollout, tracking_metrics

    kwargs = {"trajectory": "random", "sensor_noise": "realistic", "current": "random",
              "episode_seconds": 1.0}
    zero, = compare([], [RESIDUAL_AGENT + ZERO_RESIDUAL], "usm_gym/Track-v1", kwargs, 1)
    assert zero.label == RESIDUAL_AGENT + ZERO_RESIDUAL
    env = gym.make("usm_gym/Track-v1", **condition_kwargs(kwargs))
    gains = sweep.mass_center_ladder_gains(0.5)
    label = f"{sweep.mass_center_label(*gains, sweep.QUASI_STATIC, sweep.REACH_GAIN * 0.5)} "
    for fused, same in ((sweep.FUSED, True), ("", False)):
        classical = tracking_metrics(rollout(sweep.controllers()[(label + fused).strip()](env),
                                             env, seed=20_000))
        error = classical["rms_position_error_m"]
        assert (zero.episodes[0]["rms_position_error_m"] == error) is same


def test_the_front_page_shows_the_most_accurate_named_controller_of_each_condition_once():
    comparison = load_comparison()
    agent, base = comparison.RESIDUAL_AGENT, "stable-hydro-quasi-static-fused"
    named = ["reference", base, "stable-hydro-damped-station", "traditional"]
    errors = {"a": [3.0, 1.4, 0.9, 6.0], "b": [31.0, 28.0, 0.97, 10.0], "c": [6.9, 0.27, 0.34, 10],
              "d": [60.0, 70.0, 3.0, 23.0]}
    rows = {key: {agent: row(0.5, 200), "mass-center kp 1 kd 1 ki 0 kw 0": row(0.1, 1),
                  **{label: row(e, 100) for label, e in zip(named, errors[key], strict=True)}}
            for key in errors}
    shown = comparison.glance_rows(rows, {agent: base})
    # the unnamed sweep point is more accurate everywhere, but the front page names names
    assert [label for label, _ in shown] == [agent, base, "reference",
                                             "stable-hydro-damped-station"]
    assert shown[3][1] == "the most accurate named controller in (a), (b), (d)"
@pytest.mark.rl
@pytest.mark.slow
def test_the_comparison_command_runs_end_to_end(tmp_path):
    comparison = load_comparison()
    page = tmp_path / "docs" / "residual-rl.md"
    page.parent.mkdir()
    page.write_text(f"# x\n{comparison.BLOCK_START}\nSTALE\n{comparison.BLOCK_END}\ntail\n")
    readme = tmp_path / "README.md"
    readme.write_text(f"# y\n{comparison.GLANCE_START}\nSTALE\n{comparison.GLANCE_END}\nend\n")
    endurance = tmp_path / "endurance.json"
    water = {"rms_last_minute_m": 0.004, "worst_after_maneuver_m": 0.01, "diverged": False,
             "energy_per_minute_j": 900.0}
    endurance.write_text(json.dumps({"minutes": 10.0, "speed": 0.2, "headings": 8,
                                     "seed": 20000, "rows": {"track-mismatch": {"still": water}}}))
    comparison.main(["--episodes", "1", "--episode-seconds", "0.5", "--out", str(tmp_path / "r"),
                     "--page", str(page), "--readme", str(readme), "--only", "traditional",
                     "--endurance-from", str(endurance)])
    record = json.loads((tmp_path / "r" / "comparison.json").read_text())
    base, bases = record["base"], record["bases"]
    hold = "stable-hydro-damped-mass-center-reach-fused-hold"
    assert bases == {"track-residual": base, "track-mismatch": STIFF_REACH,
                     "hold-mismatch": hold}
    for key, rows in record["results"].items():
        assert set(rows) == {"reference", base, STIFF_REACH, hold, "traditional",
                             "track-residual", "track-mismatch", "hold-mismatch",
                             "track-scratch"}
        for values in rows.values():
            assert values["energy"] == pytest.approx(
                values["thruster_energy"] + values["joint_energy"]
            )
        # the base through the frontier's evaluation and through compare: the same episodes
        base_episode = record["agent_episodes"][key][base][0]
        assert rows[base]["rms_position_error_m"] == pytest.approx(
            base_episode["rms_position_error_m"]
        )
    text = page.read_text()
    assert "STALE" not in text and "| **track-residual** |" in text and text.endswith("tail\n")
    assert "3. (b) more accurate than every classical controller" in text
    assert "(../r/frontier.png)" in text  # the figure linked relative to the page
    glance = readme.read_text()
    assert "STALE" not in glance and glance.endswith("end\n") and "(r/frontier.png)" in glance
    assert "| **track-residual** (the shipped agent) |" in glance
    assert f"| `{base}` (its base) |" in glance and "| `reference` (the thesis's" in glance
    assert "goals met" in glance
    assert (tmp_path / "r" / "frontier.png").stat().st_size > 10_000
    zero = record["zero_residual"]
    assert set(zero) == {"track-residual", "track-mismatch", "hold-mismatch"}
    for by_condition in zero.values():
        assert set(by_condition) == set(record["results"])
        assert all(z["episodes"] == 1 for z in by_condition.values())
    assert "`track-mismatch` episode by episode against its zero residual" in text
    assert "| `track-mismatch` | 1 of 1 | 0.40 cm | 0.40 cm | 900 J |" in text
    assert record["endurance"]["rows"]["track-mismatch"]["still"] == water
    assert "M1. (d) more accurate than every classical controller" in text
    assert "| E1. endurance: holds every water (10 min, " in text  # its one water, held
    assert "| 1 of 1 held | yes |" in text
    assert "| **track-mismatch** |" in text
    assert "| `track-mismatch` (trained on mismatched" in glance


@pytest.mark.rl
@pytest.mark.slow
def test_the_classical_rows_can_come_from_the_frontiers_record(tmp_path):
    """With --classical-from, the classical rows are the record's (here marked by an energy no
    run gives); a record of other seeds is refused."""
    comparison = load_comparison()
    bases = [comparison.agent_base(agent) for agent in comparison.RESIDUAL_AGENTS]
    marked = {"rms_position_error_m": 0.5, "thruster_energy": 1.0, "joint_energy": 2.0,
              "energy": 12345.0, "episodes": 1}
    labels = ("reference", *bases, "traditional")
    results = {key: {label: marked for label in labels} for key in comparison.CONDITIONS}
    record = {"seed": 20000, "episodes": 1, "episode_seconds": 0.5, "results": results}
    path = tmp_path / "frontier.json"
    path.write_text(json.dumps(record))
    args = ["--episodes", "1", "--episode-seconds", "0.5", "--only", "traditional",
            "--classical-from", str(path)]
    comparison.main([*args, "--out", str(tmp_path / "r")])
    rows = json.loads((tmp_path / "r" / "comparison.json").read_text())["results"]
    for key in comparison.CONDITIONS:
        assert all(rows[key][label]["energy"] == 12345.0 for label in labels)
        assert rows[key]["track-residual"]["energy"] != 12345.0
    path.write_text(json.dumps({**record, "seed": 10000}))
    with pytest.raises(SystemExit, match="ran \\(seed, episodes, episode seconds\\) = "
                       "\\(10000, \\{'a': 1, 'b': 1, 'c': 1, 'd': 1\\}, 0.5\\)"):
        comparison.main([*args, "--out", str(tmp_path / "s")])
    del results["a"]["traditional"]
    path.write_text(json.dumps(record))
    with pytest.raises(SystemExit, match="lacks \\['traditional'\\]"):
        comparison.main([*args, "--out", str(tmp_path / "t")])


def test_a_runs_goals_are_checked_against_a_frontier_of_its_seeds(tmp_path):
    """residual_seeds --frontier: the run's agent in the shipped agent's place, its base run on
    the same still-water seed for the per-episode bound; a base with kwargs counts as the
    named controller it is, and is refused when it is none."""
    import argparse

    from agents.residual_config import RESIDUAL_DEFAULTS
    from baselines.policies import FUSED_FIX_WEIGHT

    seeds = load_benchmark("residual_seeds")
    run = tmp_path / "run"
    run.mkdir()
    base = RESIDUAL_DEFAULTS["base_policy"]
    (run / "config.json").write_text(json.dumps({"env_kwargs": {"base_policy": base}}))
    args = argparse.Namespace(episodes=1, seed=10000)
    env_rows = {key: {base: row(e, 50.0), "cheap": row(c, 20.0)}
                for key, e, c in (("a", 1.5, 1.4), ("b", 27.0, 30.0), ("c", 1.0, 2.0),
                                  ("d", 70.0, 60.0))}

    def episode(error_cm, energy):
        return [{"rms_position_error_m": error_cm / 100, "thruster_energy": energy,
                 "joint_energy": 0.0}]

    # (a) better than the base but dominated by "cheap"; (b), (c), (d) better and not
    # dominated; (b) the most accurate, but dearer than the most accurate classical (the base
    # at 50 J)
    results = {"a": episode(1.45, 30.0), "b": episode(2.0, 1000.0), "c": episode(0.5, 300.0),
               "d": episode(3.0, 500.0)}
    cell = seeds.goals_met(run, results, env_rows, args)
    met, missed = cell.split(" | ")
    assert met == "8 of 10: 1a, 1b, 1c, 1d, 1a-episodes, 2b, 2c, 2d"
    assert missed == "2a, 3b"  # 1.45 cm at 30 J against "cheap" 1.40 cm at 20 J
    # the still-water bound compares with the base's own episode on seed 10000
    results["a"] = episode(50.0, 30.0)
    assert "1a-episodes" in seeds.goals_met(run, results, env_rows, args).split(" | ")[1]
    # a run that names no base ran on its versioned id's default
    (run / "config.json").write_text(json.dumps({"env_kwargs": {}}))
    assert seeds.base_name(run) == "stable-hydro-quasi-static-fused"
    # a base with kwargs is the named controller with the same parts, or refused
    (run / "config.json").write_text(json.dumps(
        {"env_kwargs": {"base_policy_kwargs": {"fix_weight": FUSED_FIX_WEIGHT}}}))
    assert seeds.base_name(run) == "stable-hydro-quasi-static-fused"
    (run / "config.json").write_text(json.dumps(
        {"env_kwargs": {"base_policy_kwargs": {"position_gain": 5.0}}}))
    with pytest.raises(SystemExit, match=r"is no named controller; valid: \['reference'"):
        seeds.goals_met(run, results, env_rows, args)


@pytest.mark.rl
@pytest.mark.slow
def test_gate_episodes_records_the_gate_each_action_sets(capsys):
    """gate_episodes: a constant residual holds g exactly at the asked gate in every step,
    the agent's own row is the agent's plain rollout, a given floor lifts every row, and an
    agent outside the gate space is refused."""
    script = load_benchmark("gate_episodes")
    from agents.comparison import condition_kwargs
    from agents.pretrained import load_pretrained
    from baselines.evaluation import BENCHMARK_CONDITIONS, rollout, tracking_metrics

    agent = load_pretrained("track-residual")
    (row_,) = script.gate_episodes(agent, "c", seed=3, episodes=1, gates=[0.75])
    own, held = row_["runs"]
    assert len(held["gates"]) == 800 and np.allclose(held["gates"], 0.75)
    assert own["gates"].min() >= 0.0 and own["gates"].max() <= 2.0
    assert np.ptp(own["gates"]) > 0.1  # the agent's gate moves: a schedule, not the constant
    env = agent.make_env(**condition_kwargs(BENCHMARK_CONDITIONS["c"][1]))
    plain = tracking_metrics(rollout(agent, env, 3))
    assert own["rms_m"] == plain["rms_position_error_m"]
    assert own["energy"] == plain["thruster_energy"] + plain["joint_energy"]
    assert held["rms_m"] != own["rms_m"]
    (floored,) = script.gate_episodes(agent, "c", 3, 1, [0.75], floor=(0.0, 100.0))
    lifted = floored["runs"][1]["gates"]  # every row under the given floor, the held one too
    assert lifted.min() >= 0.75 and lifted.max() > 0.75
    with pytest.raises(ValueError, match="residual space None, not 'gate'"):
        script.gate_episodes(load_pretrained("track-scratch"), "c", 3, 1, [0.5])
    script.main(["--condition", "c", "--seed", "3", "--episodes", "1", "--gates", "0.5"])
    assert "| 3 | " in capsys.readouterr().out


def test_the_endurance_table_counts_the_waters_held_and_refuses_other_holds(tmp_path):
    comparison = load_comparison()

    def water(rms_cm: float, worst_cm: float, diverged: bool = False) -> dict:
        return {"rms_last_minute_m": rms_cm / 100, "worst_after_maneuver_m": worst_cm / 100,
                "diverged": diverged, "energy_per_minute_j": 1000.0}

    head = {"minutes": 10.0, "speed": 0.2, "headings": 8, "seed": 20000, "overrides": {}}
    agent = {"rows": {"agent": {"still": water(0.4, 1.0), "east": water(1.0, 3.0),
                                "west": water(0.9, 3.1), "north": water(0.5, 2.0, True)}}}
    classical = {"rows": {"held": {"still": water(0.3, 0.5), "east": water(12.0, 40.0)}}}
    paths = []
    for name, record in (("a", agent), ("b", classical)):
        paths.append(tmp_path / f"{name}.json")
        paths[-1].write_text(json.dumps({**head, **record}))
    record = comparison.endurance_record(paths)
    table = comparison.endurance_table(record)
    assert "| `agent` | 2 of 4 | 0.70 cm | 1.00 cm | 1,000 J |" in table  # west's worst, north
    assert "| `held` | 1 of 2 | 6.15 cm | 12.00 cm |" in table
    assert "10-minute holds" in table and "0.2 m/s current from 8 headings" in table
    assert comparison.endurance_record([]) is None
    paths[1].write_text(json.dumps({**head, **classical, "minutes": 60.0}))
    with pytest.raises(SystemExit, match="'minutes': 60.0"):
        comparison.endurance_record(paths)
    paths[1].write_text(json.dumps({**head, **agent}))
    with pytest.raises(SystemExit, match="repeats the rows \\['agent'\\]"):
        comparison.endurance_record(paths)


def test_the_endurance_goals_count_the_waters_held_and_compare_with_the_zero_residual():
    """E1 needs every water held (the table's bar); E2 a lower mean RMS over the last minute
    than the zero residual's and no water worse by more than 1 cm; no holds, no goals."""
    def water(rms_cm: float, worst_cm: float = 1.0) -> dict:
        return {"rms_last_minute_m": rms_cm / 100, "worst_after_maneuver_m": worst_cm / 100,
                "diverged": False, "energy_per_minute_j": 1000.0}

    zero = {"still": water(0.5), "east": water(0.5), "west": water(3.0)}
    record = {"minutes": 10.0, "rows": {
        "a": {"still": water(0.4), "east": water(0.6), "west": water(0.9)},
        "a:zero-residual": zero,
        "b": {"still": water(0.4), "east": water(1.6), "west": water(0.9, 3.2)},
        "b:zero-residual": zero,
        "c": {"still": water(0.4)}}}
    a = residual_goals.endurance_goal_checks(record, "a", "a:zero-residual")
    assert [(c.name, c.met) for c in a] == [("E1", True), ("E2", True)]
    assert a[1].measured == "-0.70 cm on average, worst +0.10 cm"
    b = residual_goals.endurance_goal_checks(record, "b", "b:zero-residual")
    assert [(c.name, c.met) for c in b] == [("E1", False), ("E2", False)]  # east +1.1 cm
    assert b[0].measured == "1 of 3 held"
    c = residual_goals.endurance_goal_checks(record, "c", "c:zero-residual")
    assert [check.name for check in c] == ["E1"]  # no zero residual on its waters
    assert residual_goals.endurance_goal_checks(record, "d", "d:zero-residual") == []
    assert residual_goals.endurance_goal_checks(None, "a", "a:zero-residual") == []


def test_the_front_page_lists_each_residual_agent_with_its_base_once():
    comparison = load_comparison()
    hold, stiff = "stable-hydro-damped-mass-center-reach-fused-hold", STIFF_REACH
    agents = (comparison.RESIDUAL_AGENT, comparison.MISMATCH_AGENT, comparison.HOLD_AGENT)
    bases = dict(zip(agents, ("stable-hydro-quasi-static-fused", stiff, hold), strict=True))
    rows = {key: {label: row(1.0 + k, 100) for k, label in enumerate(
        (*agents, *bases.values(), "reference"))} for key in comparison.CONDITIONS}
    shown = comparison.glance_rows(rows, bases)
    assert shown[:6] == [(agents[0], "the shipped agent"), (bases[agents[0]], "its base"),
                         (agents[1], "trained on mismatched plants"), (stiff, "its base"),
                         (agents[2], "trained on mismatched plants, on the hold"),
                         (hold, "its base")]
    assert [label for label, _ in shown[6:]] == ["reference"]


def _run_with_a_zero_best(tmp_path):
    """A run folder: the shipped track-mismatch as its final model, and as its best the same
    model with a zero output layer (whose residual is exactly zero)."""
    import shutil
    from importlib import resources

    from agents import load_pretrained
    from agents.checkpoints import atomic_save_model
    from agents.residual_goals import MISMATCH_AGENT
    from agents.training import zero_output_layer

    shipped = resources.files("agents").joinpath("pretrained", MISMATCH_AGENT)
    run = tmp_path / "run"
    run.mkdir()
    for name in ("config.json", "model.zip", "normalization.npz"):
        shutil.copyfile(str(shipped.joinpath(name)), run / name)
    model = load_pretrained(MISMATCH_AGENT).model
    zero_output_layer(model)
    atomic_save_model(model, run / "best_model.zip")
    shutil.copyfile(run / "normalization.npz", run / "best_normalization.npz")
    return run


@pytest.mark.rl
def test_a_run_folder_is_compared_on_its_best_checkpoint_unless_told_otherwise(tmp_path):
    """A run folder stands for the model its validation chose (best_model.zip, as
    residual_seeds.py judges it): here a zero output layer, so the run is its zero residual
    bit for bit; ``checkpoint="final"`` runs model.zip, which acts. A run without a best model
    is refused by name, not silently replaced by its final one."""
    from agents.comparison import ZERO_RESIDUAL, compare, load_agent_or_zero
    from baselines.evaluation import BENCHMARK_CONDITIONS

    run = _run_with_a_zero_best(tmp_path)
    kwargs = {**BENCHMARK_CONDITIONS["d"][1], "episode_seconds": 1.0}
    best, zero = compare([], [str(run), str(run) + ZERO_RESIDUAL], "usm_gym/Track-v1",
                         kwargs, 1)
    final, = compare([], [str(run)], "usm_gym/Track-v1", kwargs, 1, checkpoint="final")
    assert best.episodes == zero.episodes
    assert final.episodes[0]["thruster_energy"] != pytest.approx(
        zero.episodes[0]["thruster_energy"], rel=1e-6)
    (run / "best_model.zip").unlink()
    with pytest.raises(ValueError, match="no best_model.zip .*final checkpoint"):
        load_agent_or_zero(str(run))
    with pytest.raises(ValueError, match=r"unknown checkpoint 'last'; valid: \['best', 'final'\]"):
        load_agent_or_zero(str(run), "last")


@pytest.mark.rl
def test_endurance_holds_a_run_folders_best_checkpoint_unless_told_otherwise(tmp_path, capsys):
    endurance = load_benchmark("endurance")
    run = _run_with_a_zero_best(tmp_path)
    water = endurance.Condition("axial", (0.15, 0.0, 0.0), 10_000)
    best = endurance.hold(str(run), water, 0.15)
    zero = endurance.hold(str(run) + ":zero-residual", water, 0.15)
    final = endurance.hold(str(run), water, 0.15, checkpoint="final")
    assert best == zero
    assert final["energy_per_minute_j"] != pytest.approx(zero["energy_per_minute_j"], rel=1e-6)
    (run / "best_model.zip").unlink()
    with pytest.raises(SystemExit):
        endurance.main(["--agents", str(run), "--out", str(tmp_path / "out")])
    assert "no best_model.zip" in capsys.readouterr().err
