"""The thesis-case benchmark: case selection, a shortened run of every case, the report files."""

import dataclasses
import json

import numpy as np
import pytest

from baselines.case_report import BLOCK_END, BLOCK_START, update_page, write_report
from baselines.cases import CASE_KEYS, CASES, CaseResult, results_table, run_cases, select_cases
from baselines.evaluation import tracking_metrics
from usm_gym import trajectories


def test_case_list_parsing():
    assert [c.key for c in select_cases("0,3,5-6")] == ["0", "3", "5", "6", "5-hydro"]
    assert [c.key for c in select_cases("7-8")] == [
        "7", "8", "7-stable", "8-stable", "7-hydro", "8-station", "7-stable-hydro", "7-damped",
        "7-quasi-static", "8-mass-center",
    ]
    assert [c.key for c in select_cases("1")] == ["1"]  # a key: that case alone
    assert [c.key for c in select_cases("4")] == ["4-slow", "4-fast"]
    assert select_cases(None) == CASES
    with pytest.raises(ValueError, match="valid cases"):
        select_cases("9")
    with pytest.raises(ValueError, match="bad case list"):
        select_cases("one")
    assert [c.key for c in select_cases("4-fast,1-hydro")] == ["4-fast", "1-hydro"]
    with pytest.raises(ValueError, match="descending range"):
        select_cases("5-3")


def test_case_definitions_follow_the_thesis():
    by_key = {case.key: case for case in CASES}
    assert CASE_KEYS[:10] == ("0", "1", "2", "3", "4-slow", "4-fast", "5", "6", "7", "8")
    assert CASE_KEYS[10:] == (
        "7-stable", "8-stable", "1-hydro", "5-hydro", "7-hydro", "8-station", "7-stable-hydro",
        "7-damped", "7-quasi-static", "8-mass-center",
    )
    assert by_key["8-station"].stationkeeping and by_key["8-station"].stabilize
    assert by_key["8-station"].position_gain == 8.0
    assert not any(by_key[k].position_gain != 3.0 for k in CASE_KEYS[:-5])
    quasi_static = by_key["7-quasi-static"]  # the damped arm with the secondary task
    assert dataclasses.replace(quasi_static, key="7-damped", quasi_static_weight=0.0,
                               title="", thesis_text="") == (
        dataclasses.replace(by_key["7-damped"], title="", thesis_text="")
    )
    stable_hydro = by_key["7-stable-hydro"]
    assert stable_hydro.position_gain == 6.0 and not stable_hydro.stationkeeping
    assert dataclasses.replace(stable_hydro, key="7", gjm="rigid", stabilize=False,
                               position_gain=3.0, title="", thesis_text="") == (
        dataclasses.replace(by_key["7"], title="", thesis_text="")
    )
    damped = by_key["7-damped"]  # the arm of stable-hydro-damped, otherwise Case 7
    assert damped.velocity_gain == 8.0 and damped.stabilize_gain == 0.15
    assert dataclasses.replace(damped, key="7-stable-hydro", velocity_gain=0.0,
                               stabilize_gain=1.0, title="", thesis_text="") == (
        dataclasses.replace(stable_hydro, title="", thesis_text="")
    )
    mass_center = by_key["8-mass-center"]  # the damped arm, mass-centre keeping, else Case 8
    assert mass_center.mass_center and not mass_center.stationkeeping
    assert dataclasses.replace(mass_center, key="7-damped", mass_center=False,
                               attitude_damping=False, thesis_value=damped.thesis_value,
                               title="", thesis_text="") == (
        dataclasses.replace(damped, title="", thesis_text="")
    )
    assert all(not by_key[k].hydrostatics and by_key[k].seconds == 8.0 for k in CASE_KEYS[:6])
    assert all(by_key[k].hydrostatics and by_key[k].seconds == 16.0 for k in CASE_KEYS[6:12])
    assert not any(by_key[k].stabilize or by_key[k].gjm != "rigid" for k in CASE_KEYS[:10])
    for key in ("1", "5", "7"):  # the same settings with the other GJM
        hydro = by_key[f"{key}-hydro"]
        assert hydro.gjm == "hydrodynamic"
        assert dataclasses.replace(hydro, key=key, gjm="rigid", title="", thesis_text="") == (
            dataclasses.replace(by_key[key], title="", thesis_text="")
        )
    assert by_key["8-stable"].attitude_damping and by_key["7-stable"].stabilize
    assert by_key["8"].attitude_damping and not by_key["7"].attitude_damping
    slow = trajectories.thesis_maneuver(by_key["4-slow"].speed_scale, by_key["4-slow"].size_scale)
    axis_speed = np.abs(slow.sample(np.linspace(0, 8, 801))[:, 3:6]).max()
    assert axis_speed == pytest.approx(0.01)  # "at most about 1 cm/s"
    fast = trajectories.thesis_maneuver(by_key["4-fast"].speed_scale)
    assert fast.end == pytest.approx(3.0)


@pytest.fixture(scope="module")
def short_results():
    """Every case, 2.2 s long: enough to exercise every path of the report."""
    short = [dataclasses.replace(case, seconds=2.2) for case in CASES]
    return run_cases(short)


def test_every_case_runs_and_writes_a_well_formed_report(short_results, tmp_path):
    written = write_report(
        short_results, tmp_path, plots=False, hydrodynamics=True, added_mass=True
    )
    assert written == [tmp_path / "cases.json", tmp_path / "cases.md"]
    report = json.loads((tmp_path / "cases.json").read_text())
    assert report["hydrodynamics"] is True and report["added_mass"] is True
    assert [entry["key"] for entry in report["cases"]] == list(CASE_KEYS)
    for entry, result in zip(report["cases"], short_results, strict=True):
        assert entry["value"] == result.metrics[entry["metric"]]
        assert np.isfinite(list(entry["metrics"].values())).all()
        assert entry["metrics"]["diverged"] == 0.0
    table = (tmp_path / "cases.md").read_text()
    assert table.count("\n| ") == len(CASE_KEYS) + 2  # header, separator, one row per case


@pytest.mark.slow
def test_the_report_figures_are_written(tmp_path):
    """The one figure test: a traditional and a restoring-force case, with snapshots."""
    cases = [dataclasses.replace(case, seconds=2.2) for case in select_cases("0,8")]
    results = run_cases(cases, snapshots=True)
    written = write_report(results, tmp_path, plots=True, hydrodynamics=True, added_mass=True)
    for name in (
        "case0_tracking.png",
        "case0_snapshots.png",
        "case0_thrusters.png",
        "case8_tracking.png",
        "case8_snapshots.png",
        "rms_cases_5_8.png",
        "energy.png",
    ):
        assert (tmp_path / name) in written
    for path in written:
        assert path.stat().st_size > 0
        if path.suffix == ".png":
            assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert all(len(result.record.frames) == 2 for result in results)  # t = 0 s and 2 s


def test_results_table_reports_the_thesis_metric_in_display_units(short_results):
    result = next(r for r in short_results if r.case.key == "5")
    changed = CaseResult(
        result.case, result.record, {**result.metrics, "rms_position_error_m": 0.1234}
    )
    row = results_table([changed]).splitlines()[-1]
    assert "| 5 |" in row and "| 12.34 |" in row and "26.3 cm" in row


def test_case0_traditional_control_keeps_thrusts_small_and_metrics_match_the_record(short_results):
    case0 = short_results[0]
    assert case0.case.policy == "traditional"
    assert 0.0 < case0.metrics["max_thrust"] < case0.record.thrusts.shape[1] * 50.0
    assert case0.metrics == tracking_metrics(case0.record)


def test_the_pages_block_is_rewritten_between_the_markers(short_results, tmp_path):
    out = tmp_path / "docs" / "cases"
    write_report(short_results, out, plots=False, hydrodynamics=True, added_mass=True)
    (out / "rms_cases_5_8.png").write_bytes(b"")  # a figure that exists is linked
    page = tmp_path / "docs" / "thesis-cases.md"
    page.write_text(f"intro\n{BLOCK_START}\nold table\n{BLOCK_END}\noutro\n")
    update_page(page, out, short_results)
    text = page.read_text()
    assert text.startswith("intro\n") and text.endswith("\noutro\n")
    assert "old table" not in text and "| 8 |" in text
    assert "| rms position error [cm] |" in text  # the metric's name, its unit apart
    assert "![rms_cases_5_8.png](cases/rms_cases_5_8.png)" in text  # relative to the page
    assert "case8_tracking.png" not in text  # a figure that was not written is not linked
    readme = tmp_path / "README.md"
    readme.write_text(f"{BLOCK_START}\n{BLOCK_END}\n")
    update_page(readme, out, short_results)
    assert "![rms_cases_5_8.png](docs/cases/rms_cases_5_8.png)" in readme.read_text()
    page.write_text(f"{BLOCK_END}\n{BLOCK_START}\n")  # the markers out of order
    with pytest.raises(ValueError, match="block"):
        update_page(page, out, short_results)
