"""benchmarks/hand_gates.py: the hand-set gate g = a + b l sets the gate each step applies."""

import gymnasium as gym
import numpy as np
import pytest
from conftest import load_benchmark

import usm_gym  # noqa: F401  (registers the environments)


def _module():
    return load_benchmark("hand_gates")


def test_the_hand_gate_opens_with_the_mass_centres_drift():
    kwargs = {"observe_drift_norms": True, "sensor_noise": "ideal",
              "current": [0.15, 0.0, 0.0], "episode_seconds": 2.0}
    with pytest.raises(ValueError, match="observe_history=0"):  # the default has a history
        _module().HandGate(gym.make("usm_gym/TrackResidual-v1", **kwargs), 0.25, 10.0)
    env = gym.make("usm_gym/TrackResidual-v1", **kwargs, observe_history=0)
    policy = _module().HandGate(env, 0.25, 10.0)
    observation, _ = env.reset(seed=1)
    gates, lengths = [], []
    for _ in range(80):
        lengths.append(float(observation[-2]))
        action, _ = policy.predict(observation)
        observation, *_, info = env.step(action)
        gates.append(info["gate"])
    np.testing.assert_allclose(gates, 0.25 + 10.0 * np.array(lengths), rtol=1e-5)
    # no drift yet: g = a (to the float32 action's precision); then the current pushes
    assert abs(gates[0] - 0.25) < 1e-6 and gates[-1] > 0.4


@pytest.mark.rl
@pytest.mark.slow
def test_a_floor_lifts_a_hand_gate_and_runs_an_agent_on_its_own_env(capsys):
    """--floor L0,K applies gate_floor to every row: a constant gate of 0 in a current is
    lifted (the same episodes cost energy; without a floor, 0,0, none), and an agent row runs
    the shipped agent."""
    module = _module()
    kwargs = {"sensor_noise": "ideal", "current": [0.15, 0.0, 0.0], "episode_seconds": 2.0}
    plain = module.episodes((0.0, 0.0), {**kwargs, "gate_floor": (0.0, 0.0)}, 3, 1)[0]
    lifted = module.episodes((0.0, 0.0), {**kwargs, "gate_floor": (0.0, 20.0)}, 3, 1)[0]
    assert plain["thruster_energy"] == 0.0 < lifted["thruster_energy"]
    agent = module.load_agent("track-residual", "best")
    assert module.episodes(agent, kwargs, 3, 1)[0]["thruster_energy"] > 0.0
    module.main(["0,0", "--floor", "0,20", "--episodes", "1"])
    assert "| 0.0 + 0.0 l, floor 0,20 |" in capsys.readouterr().out


def test_env_kwargs_give_the_hand_gates_another_ladder_and_conditions_keep_the_residuals_own(
        monkeypatch):
    """--env-kwargs reaches the hand gates' env (here a one-rung ladder: gate 1 is that rung,
    the default ladder's gate 1 another controller); with --conditions only the residual's
    kwargs pass, the condition setting the plant."""
    module = _module()
    seen = []
    real = module.episodes

    def recording(gate, kwargs, seed, count):
        seen.append(kwargs)
        return real(gate, {**kwargs, "episode_seconds": 0.5}, seed, count)

    monkeypatch.setattr(module, "episodes", recording)
    rung = "stable-hydro-damped-soft-mass-center"
    module.main(["1,0", "--episodes", "1", "--env-kwargs", f"gate_policy=['{rung}']",
                 "gate_policy_kwargs=[None]", "energy_weight=0.01"])
    assert seen[-1] == {"gate_policy": [rung], "gate_policy_kwargs": [None],
                        "energy_weight": 0.01}
    seen.clear()
    module.main(["1,0", "--episodes", "1", "--conditions", "--env-kwargs",
                 f"gate_policy=['{rung}']", "gate_policy_kwargs=[None]", "plant_mismatch=random"])
    assert len(seen) == 4 and all(kwargs["gate_policy"] == [rung] for kwargs in seen)
    assert [kwargs.get("plant_mismatch") for kwargs in seen] == [None, None, None, "random"]
