"""benchmarks/selection_oracle.py: the per-episode hindsight oracle and its noise replicas."""

import json

import numpy as np
import pytest
from conftest import load_benchmark

from baselines import frontier_report, frontier_sweep
from baselines.evaluation import BENCHMARK_CONDITIONS


def load_oracle():
    return load_benchmark("selection_oracle")


def test_the_oracle_takes_each_episodes_least_error_and_that_episodes_energy():
    oracle = load_oracle().hindsight_oracle
    errors = [[1.0, 3.0, 2.0], [2.0, 1.0, 2.5]]
    energies = [[10.0, 20.0, 30.0], [40.0, 50.0, 60.0]]
    best = oracle(errors, energies)
    assert best["rms_position_error_m"] == pytest.approx((1.0 + 1.0 + 2.0) / 3)
    assert best["energy"] == pytest.approx((10.0 + 50.0 + 30.0) / 3)
    assert best["picks"] == [2, 1]
    alone = oracle(errors[:1], energies[:1])  # one alternative: its own means
    assert alone["rms_position_error_m"] == pytest.approx(2.0)
    assert alone["energy"] == pytest.approx(20.0)
    with pytest.raises(ValueError, match="alternatives, episodes"):
        oracle([1.0, 2.0], [1.0, 2.0])
    with pytest.raises(ValueError, match="alternatives, episodes"):
        oracle(errors, energies[:1])


def test_the_command_runs_the_frontiers_episodes_and_bounds_every_controller(tmp_path):
    module = load_oracle()
    labels = [module.CONTROLLERS[0], module.CONTROLLERS[5]]
    module.main([*labels, "--episodes", "2", "--episode-seconds", "2", "--replicas", "2",
                 "--seed", "10000", "--out", str(tmp_path)])
    record = json.loads((tmp_path / "oracle.json").read_text())
    runs = record["controllers"]
    for label in labels:  # the frontier's own numbers for the same episodes
        row = frontier_report.evaluate_condition(
            frontier_sweep.controllers()[label], BENCHMARK_CONDITIONS["b"][1], 2, 10_000, 2.0)
        assert np.mean(runs[label]["rms_position_error_m"]) == pytest.approx(
            row["rms_position_error_m"], rel=1e-9)
        assert np.mean(runs[label]["energy"]) == pytest.approx(row["energy"], rel=1e-9)
        oracle = record["oracle"]["rms_position_error_m"]
        assert oracle <= np.mean(runs[label]["rms_position_error_m"])
    best = record["most_accurate"]
    assert record["replicas"][0] == runs[best]
    assert record["replicas"][1]["rms_position_error_m"] != runs[best]["rms_position_error_m"]
    assert sum(record["oracle"]["picks"]) == 2 == sum(record["replica_oracle"]["picks"])
    text = (tmp_path / "oracle.md").read_text()
    assert all(f"| `{label}` |" in text for label in labels)
    assert "noise replicas" in text
    assert "--replicas 2 --seed 10000" in text  # the command that made it


def test_unknown_names_and_bad_counts_are_refused():
    module = load_oracle()
    with pytest.raises(ValueError, match="valid"):
        module.measure(["oracle"], "b", 1, 0, 2)
    with pytest.raises(ValueError, match="valid"):
        module.measure(list(module.CONTROLLERS[:1]), "z", 1, 0, 2)
    with pytest.raises(ValueError, match="replicas >= 2"):
        module.measure(list(module.CONTROLLERS[:1]), "b", 1, 0, 1)
    with pytest.raises(SystemExit):
        module.main(["oracle"])
