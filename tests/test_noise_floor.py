"""benchmarks/noise_floor.py: the sensors' noise, group by group, and the fused fix."""

import json

import pytest
from conftest import load_benchmark

PAIR = ["stable-hydro-damped-mass-center-reach", "stable-hydro-damped-mass-center-reach-fused"]


@pytest.fixture(scope="module")
def record(tmp_path_factory):
    """One 3 s episode in the random current, the damped arm's keeping with the reach push on
    the measured and on the fused fix, under every sensor setting."""
    out = tmp_path_factory.mktemp("noise")
    load_benchmark("noise_floor").main(
        ["--episodes", "1", "--episode-seconds", "3", "--conditions", "b", "--out", str(out),
         "--policies", *PAIR])
    return out, json.loads((out / "noise.json").read_text())


def test_the_fused_fix_changes_only_the_noise_and_the_realistic_row_is_the_frontiers(record):
    """With ideal sensors the fused and the measured fix agree, so the two controllers track
    alike; the realistic row is the frontier's run of the same episode (same seeds, same
    condition), so the table explains the frontier's numbers."""
    import gymnasium as gym

    from baselines.evaluation import BENCHMARK_CONDITIONS, rollout, tracking_metrics
    from baselines.policies import NAMED_POLICIES

    out, saved = record
    rows = saved["results"]["b"]
    assert list(rows[PAIR[0]]) == list(saved["settings"])
    plain, fused = (rows[name] for name in PAIR)
    assert fused["ideal"]["rms_position_error_m"] == pytest.approx(
        plain["ideal"]["rms_position_error_m"], rel=1e-3)
    assert fused["ideal"]["energy"] == pytest.approx(plain["ideal"]["energy"], rel=1e-3)
    assert fused["realistic"]["rms_position_error_m"] != pytest.approx(
        plain["realistic"]["rms_position_error_m"], rel=1e-3)  # the noise is where they differ
    env = gym.make("usm_gym/Track-v1", **BENCHMARK_CONDITIONS["b"][1], episode_seconds=3.0)
    direct = tracking_metrics(rollout(NAMED_POLICIES[PAIR[1]].make(env), env, saved["seed"]))
    assert fused["realistic"]["rms_position_error_m"] == pytest.approx(
        direct["rms_position_error_m"], rel=1e-9)
    text = (out / "noise.md").read_text()
    assert all(f"| `{name}` |" in text for name in PAIR)
    assert (out / "noise.png").stat().st_size > 10_000


def test_unknown_names_are_refused_with_the_valid_ones(tmp_path):
    module = load_benchmark("noise_floor")
    with pytest.raises(SystemExit):
        module.main(["--policies", "oracle", "--out", str(tmp_path)])
    with pytest.raises(ValueError, match="valid"):
        module.measure(["reference"], ["c"], 1, 0)
