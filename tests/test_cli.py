"""The usm-gym command."""

import json

import pytest

from usm_gym.cli import main


@pytest.mark.parametrize("command", [[], ["info"], ["cases"]])
def test_every_command_has_help(command, capsys):
    with pytest.raises(SystemExit) as exit_info:
        main([*command, "--help"])
    assert exit_info.value.code == 0
    assert "usage: usm-gym" in capsys.readouterr().out


def test_info_prints_the_model_summary(capsys):
    assert main(["info"]) == 0
    out = capsys.readouterr().out
    assert "total mass      81.300 kg" in out and "length          3.300 m" in out
    assert "generalized Jacobian" in out


def test_cases_runs_a_selection_and_writes_its_table(tmp_path, capsys):
    assert main(["cases", "--cases", "3", "--no-plots", "--out", str(tmp_path)]) == 0
    report = json.loads((tmp_path / "cases.json").read_text())
    assert [entry["key"] for entry in report["cases"]] == ["3"]
    assert report["cases"][0]["value"] < 0.02  # position feedback: millimetres, as the thesis
    assert "| 3 |" in capsys.readouterr().out


def test_cases_rejects_a_bad_selection(capsys):
    assert main(["cases", "--cases", "12", "--no-plots"]) == 2
    assert "valid cases" in capsys.readouterr().err
