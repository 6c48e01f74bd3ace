"""The residual-RL comparison: its goal checks, and a run end to end on a tiny budget."""

import importlib.util
import json
import sys
from pathlib import Path

import pytest

from agents.comparison import PolicyResult

REPO = Path(__file__).resolve().parents[1]


def load_comparison():
    sys.path.insert(0, str(REPO / "benchmarks"))
    path = REPO / "benchmarks" / "residual_comparison.py"
    spec = importlib.util.spec_from_file_location("residual_comparison", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def row(error_cm: float, energy: float) -> dict:
    return {"rms_position_error": error_cm / 100, "energy": energy}


def result(label: str, errors_cm: list[float]) -> PolicyResult:
    episodes = [{"rms_position_error": e / 100} for e in errors_cm]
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
    }
    episodes = {"a": {agent: result(agent, [1.0, 2.6]), "base": result(base, [1.2, 1.5])}}
    lines = comparison.goals(rows, episodes, classical, base)
    met = {line.split(" | ")[0].lstrip("| "): line.rstrip(" |").split(" | ")[-1]
           for line in lines[2:]}
    assert list(met.values()) == ["yes", "yes", "no", "no", "yes", "yes", "no", "yes"]
    assert "worst +1.10 cm" in lines[5]
    assert "dominated by `base`, `cheap` |" in lines[8]  # both more accurate and cheaper
    assert comparison.dominating(rows["c"], agent, classical) == ["base", "cheap"]


def test_the_comparison_command_runs_end_to_end(tmp_path):
    comparison = load_comparison()
    readme = tmp_path / "README.md"
    readme.write_text(f"# x\n{comparison.README_START}\nold\n{comparison.README_END}\ntail\n")
    comparison.main(["--episodes", "1", "--episode-seconds", "0.5", "--out", str(tmp_path / "r"),
                     "--readme", str(readme), "--only", "traditional"])
    record = json.loads((tmp_path / "r" / "comparison.json").read_text())
    base = record["base"]
    for key, rows in record["results"].items():
        assert set(rows) == {"reference", base, "traditional", "track-residual", "track-scratch"}
        for values in rows.values():
            assert values["energy"] == pytest.approx(
                values["thruster_energy"] + values["joint_energy"]
            )
        # the base through the frontier's evaluation and through compare: the same episodes
        base_episode = record["agent_episodes"][key][base][0]
        assert rows[base]["rms_position_error"] == pytest.approx(
            base_episode["rms_position_error"]
        )
    text = readme.read_text()
    assert "old" not in text and "| **track-residual** |" in text and text.endswith("tail\n")
    assert "3. (b) more accurate than every classical controller" in text
    assert (tmp_path / "r" / "frontier.png").stat().st_size > 10_000


def test_the_classical_rows_can_come_from_the_frontiers_record(tmp_path):
    """With --classical-from, the classical rows are the record's (here marked by an energy no
    run gives); a record of other seeds is refused."""
    comparison = load_comparison()
    base = comparison.agent_base(comparison.RESIDUAL_AGENT)
    marked = {"rms_position_error": 0.5, "thruster_energy": 1.0, "joint_energy": 2.0,
              "energy": 12345.0, "episodes": 1}
    labels = ("reference", base, "traditional")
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
    with pytest.raises(SystemExit, match="not \\(20000, 1, 0.5\\)"):
        comparison.main([*args, "--out", str(tmp_path / "s")])
    del results["a"]["traditional"]
    path.write_text(json.dumps(record))
    with pytest.raises(SystemExit, match="lacks \\['traditional'\\]"):
        comparison.main([*args, "--out", str(tmp_path / "t")])
