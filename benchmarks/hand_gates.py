"""Hand-set gates on a ladder (the default one, or ``--env-kwargs``'): g = a + b l, l the
horizontal length of the centre of mass's drift from its start [m] (``observe_drift_norms``);
b = 0 holds the ladder at a.

The reference points for the gate agents' model card: what a schedule of the drift alone, or a
constant gate, scores without learning, beside trained agents on the same episodes.

Run: ``python benchmarks/hand_gates.py A,B [A,B ...] [--agent RUN_OR_NAME ...] [--floor L0,K]
[--seed 10000] [--episodes 24] [--env-kwargs KEY=VALUE ...]`` for the training mix of
``usm_gym/TrackResidual-v1`` (mean return at its energy price, and RMS error [cm] and energy [J]
over its current and its still-water episodes), or with ``--conditions`` for the benchmark's
four conditions (12 episodes each by default). ``--agent`` adds a row per agent (a shipped name,
or a run folder's best checkpoint) on its own env; ``--floor`` runs every row with
``gate_floor=(L0, K)`` (a hand gate with a floor: g = max(a + b l, K (l - L0))), the agents too
(``0,0``: no floor); without it each row runs as it does by default, an agent with the floor it
was trained (or shipped) with, a hand gate over ``TrackResidual-v1``'s default floor.
``--env-kwargs`` gives the hand gates' env other kwargs, as ``usm-gym train --env-kwargs`` takes
them (another ladder, base or energy price, the training mix on a mismatched plant); with
``--conditions`` only the residual's own (:data:`agents.residual_config.RESIDUAL_DEFAULTS`'
keys) are kept, the condition setting the rest. The seeds default to the validation seeds (10000
on); held-out seeds start at 20000.
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence

import gymnasium as gym
import numpy as np

import usm_gym  # noqa: F401  (registers the environments)
from agents.comparison import condition_kwargs
from agents.pretrained import Agent, load_agent
from agents.residual_config import RESIDUAL_DEFAULTS
from agents.run_config import parse_env_kwargs
from baselines.evaluation import BENCHMARK_CONDITIONS, rollout, tracking_metrics
from usm_gym.validation import number_pair_argument


class HandGate:
    """The residual that sets g = a + b l from the observation's drift length l (its
    second-last entry, with ``observe_drift_norms``)."""

    def __init__(self, env: gym.Env, offset: float, slope: float) -> None:
        if env.get_wrapper_attr("observe_history"):
            raise ValueError("a hand gate reads the drift length second-last: make its env "
                             "with observe_history=0")
        self.residual_at_gate = env.get_wrapper_attr("residual_at_gate")
        self.offset, self.slope = offset, slope

    def predict(self, observation, state=None, episode_start=None, deterministic=True):
        gate = max(self.offset + self.slope * float(observation[-2]), 0.0)
        return np.array([self.residual_at_gate(gate)], np.float32).clip(-1.0, 1.0), state


def episodes(gate: tuple[float, float] | Agent, kwargs: dict, seed: int,
             count: int) -> list[dict]:
    """Per episode of a hand gate (a, b) or an agent: the metrics, energy [J] and whether a
    current flowed."""
    if isinstance(gate, Agent):
        env, policy = gate.make_env(**kwargs), gate
    else:
        env = gym.make("usm_gym/TrackResidual-v1", observe_drift_norms=True,
                       observe_history=0, **kwargs)  # the drift length second-last
        policy = HandGate(env, *gate)
    rows = []
    for k in range(count):
        metrics = tracking_metrics(rollout(policy, env, seed + k))
        rows.append({**metrics, "energy": metrics["thruster_energy"] + metrics["joint_energy"],
                     "current": bool(np.any(env.unwrapped.current))})
    env.close()
    return rows


def summary(rows: Sequence[dict]) -> str:
    """Mean RMS error [cm] / energy [J] of some episodes."""
    if not rows:
        return "-"
    rms = np.mean([row["rms_position_error_m"] for row in rows]) * 100
    return f"{rms:.2f} cm / {np.mean([row['energy'] for row in rows]):.0f} J"


def main(argv: Sequence[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("gates", nargs="*", type=number_pair_argument,
                        help="A,B: g = A + B l (B = 0: constant)")
    parser.add_argument("--agent", action="append", default=[], metavar="RUN_OR_NAME",
                        help="a shipped agent or a run folder (its best checkpoint)")
    parser.add_argument("--floor", type=number_pair_argument, default=None, metavar="L0,K",
                        help="gate_floor=(L0 [m], K [1/m]) for every row, the agents too "
                        "(0,0: no floor; default: each row's own)")
    parser.add_argument("--seed", type=int, default=10_000)
    parser.add_argument("--episodes", type=int, default=None,
                        help="24 for the training mix, 12 per condition")
    parser.add_argument("--conditions", action="store_true", help="the benchmark's four")
    parser.add_argument("--env-kwargs", nargs="*", default=[], metavar="KEY=VALUE",
                        help="the hand gates' env kwargs (a ladder, an energy price)")
    args = parser.parse_args(argv)
    floor = {} if args.floor is None else {"gate_floor": args.floor}
    extra = parse_env_kwargs(args.env_kwargs)
    if args.conditions:
        extra = {key: value for key, value in extra.items() if key in RESIDUAL_DEFAULTS}
    rows = [(f"{a} + {b} l", (a, b), extra) for a, b in args.gates]  # an agent: its own env
    try:
        rows += [(f"`{name}`", load_agent(name, "best"), {}) for name in args.agent]
    except ValueError as error:
        parser.error(str(error))
    if not rows:
        parser.error("give a gate or an --agent")
    suffix = "" if args.floor is None else f", floor {args.floor[0]:g},{args.floor[1]:g}"
    if args.conditions:
        count = args.episodes or 12
        print("| gate | " + " | ".join(name for name, _ in BENCHMARK_CONDITIONS.values()) + " |")
        print("|" + " --- |" * (len(BENCHMARK_CONDITIONS) + 1))
        for label, gate, own in rows:
            cells = [summary(episodes(gate, {**own, **condition_kwargs(kwargs), **floor},
                                      args.seed, count))
                     for _, kwargs in BENCHMARK_CONDITIONS.values()]
            print(f"| {label}{suffix} | " + " | ".join(cells) + " |")
        return
    count = args.episodes or 24
    print("| gate | mean return | currents | still water |\n| --- | --- | --- | --- |")
    for label, gate, own in rows:
        metrics = episodes(gate, {**own, **floor}, args.seed, count)
        ret = np.mean([row["return"] for row in metrics])
        flowing = [row for row in metrics if row["current"]]
        still = [row for row in metrics if not row["current"]]
        print(f"| {label}{suffix} | {ret:.2f} | {summary(flowing)} ({len(flowing)}) | "
              f"{summary(still)} ({len(still)}) |")


if __name__ == "__main__":
    main()
