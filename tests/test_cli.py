"""The usm-gym command."""

import json

import pytest

from usm_gym.cli import main


@pytest.mark.parametrize(
    "command", [[], ["info"], ["cases"], ["train"], ["evaluate"], ["tune"], ["hyperparams"]]
)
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
    assert "added mass      74.9 kg lateral" in out


def test_cases_runs_a_selection_and_writes_its_table(tmp_path, capsys):
    assert main(["cases", "--cases", "3", "--no-plots", "--out", str(tmp_path)]) == 0
    report = json.loads((tmp_path / "cases.json").read_text())
    assert [entry["key"] for entry in report["cases"]] == ["3"]
    assert report["cases"][0]["value"] < 0.02  # position feedback: millimetres, as the thesis
    assert "| 3 |" in capsys.readouterr().out


@pytest.mark.parametrize(
    ("arguments", "message"),
    [
        (["--cases", "12"], "valid cases"),
        (["--cases", "5-3"], "descending range"),
        (["--cases", "4-medium"], "use keys"),
        (["--out", "/proc/nope"], "cannot write to --out"),
        (["--page", "missing/README.md"], "cannot read page"),
    ],
)
def test_cases_rejects_user_errors_in_one_line_before_simulating(
    arguments, message, capsys, monkeypatch, tmp_path
):
    import baselines.cases

    def no_simulation(*args, **kwargs):
        raise AssertionError("simulated before checking the arguments")

    monkeypatch.setattr(baselines.cases, "run_cases", no_simulation)
    monkeypatch.chdir(tmp_path)
    assert main(["cases", "--no-plots", *arguments]) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1 and "Traceback" not in err


def test_cases_rejects_a_page_without_the_block(tmp_path, capsys):
    readme = tmp_path / "README.md"
    readme.write_text("# no block here\n")
    arguments = ["cases", "--no-plots", "--out", str(tmp_path / "out"), "--page", str(readme)]
    assert main(arguments) == 2
    assert "has no" in capsys.readouterr().err


def test_case_keys_select_one_variant(tmp_path):
    assert main(["cases", "--cases", "4-slow", "--no-plots", "--out", str(tmp_path)]) == 0
    report = json.loads((tmp_path / "cases.json").read_text())
    assert [entry["key"] for entry in report["cases"]] == ["4-slow"]


def test_version(capsys):
    import usm_gym

    with pytest.raises(SystemExit) as exit_info:
        main(["--version"])
    assert exit_info.value.code == 0
    assert capsys.readouterr().out.strip() == f"usm-gym {usm_gym.__version__}"
