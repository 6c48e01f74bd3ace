"""A gate agent's episodes one by one, beside its ladder held at constant gates.

Run: ``python benchmarks/gate_episodes.py [AGENT] [--condition b] [--seed 20000] [--episodes 12]
[--gates 0.5 0.75] [--floor L0,K]``, AGENT a shipped agent's name (default ``track-residual``)
or a run folder of ``usm-gym train`` (its ``best_model.zip``). The agent must act in the gate
space of ``TrackResidual-v1``. For each seeded episode of one of the comparison's conditions
(:data:`baselines.evaluation.BENCHMARK_CONDITIONS`) it prints the agent's RMS position error and
energy (thrusters + joints), its gate g over the episode's control steps (``info["gate"]``:
mean, least, largest, and the share of steps below ``--low``), and the RMS error and energy of the
same env with a constant residual that holds g at each of ``--gates``: which episodes the
agent loses, and whether a constant gate would have held them. ``--floor`` runs every row with
``gate_floor=(L0, K)`` instead of the agent's own (``0,0``: no floor).
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence

import gymnasium as gym
import numpy as np

from agents.comparison import condition_kwargs
from agents.pretrained import PRETRAINED, Agent, load_agent
from agents.training import HELD_OUT_SEED
from baselines.evaluation import BENCHMARK_CONDITIONS, rollout, tracking_metrics
from usm_gym.validation import number_pair_argument


class GateLog(gym.Wrapper):
    """Keeps the gate g that each step of ``env`` (a gate-space ``TrackResidual-v1``) applied,
    ``info["gate"]``, since its last reset."""

    def __init__(self, env: gym.Env) -> None:
        super().__init__(env)
        self.gates: list[float] = []

    def reset(self, **kwargs):
        self.gates = []
        return self.env.reset(**kwargs)

    def step(self, action):
        observation, reward, terminated, truncated, info = self.env.step(action)
        self.gates.append(info["gate"])
        return observation, reward, terminated, truncated, info


class ConstantResidual:
    """The residual r (1,) that holds the gate of ``env`` at ``gate`` in every step."""

    def __init__(self, env, gate: float) -> None:
        self.action = np.array([env.get_wrapper_attr("residual_at_gate")(gate)], np.float32)

    def predict(self, observation, state=None, episode_start=None, deterministic=True):
        return self.action, state


def episode_row(policy, env: GateLog, seed: int) -> dict[str, float | np.ndarray]:
    """RMS error [m], energy [J] and the gates of one seeded episode of ``policy``."""
    metrics = tracking_metrics(rollout(policy, env, seed))
    return {"rms_m": metrics["rms_position_error_m"],
            "energy": metrics["thruster_energy"] + metrics["joint_energy"],
            "gates": np.array(env.gates)}


def gate_episodes(agent: Agent, condition: str, seed: int, episodes: int,
                  gates: Sequence[float], floor: tuple[float, float] | None = None) -> list[dict]:
    """Per episode: the agent's row and the rows of the ladder held at each of ``gates``, all
    under ``floor`` (``gate_floor``; None: the agent's own)."""
    kwargs = condition_kwargs(BENCHMARK_CONDITIONS[condition][1])
    env = agent.make_env(**kwargs, **({} if floor is None else {"gate_floor": floor}))
    try:
        space = env.get_wrapper_attr("residual_space")
    except AttributeError:
        space = None
    if space != "gate":
        env.close()
        raise ValueError(f"the agent acts on {agent.env_id} in residual space {space!r}, "
                         "not 'gate'")
    env = GateLog(env)
    policies = [agent, *(ConstantResidual(env, g) for g in gates)]
    rows = [{"seed": seed + k, "runs": [episode_row(policy, env, seed + k)
                                        for policy in policies]}
            for k in range(episodes)]
    env.close()
    return rows


def table(rows: list[dict], gates: Sequence[float], low: float) -> str:
    """The episodes as a Markdown table."""
    header = ["seed", "agent", "its gate: mean, least, largest", f"share below {low}"]
    header += [f"g = {g}" for g in gates]
    lines = ["| " + " | ".join(header) + " |", "|" + " --- |" * len(header)]
    for row in rows:
        agent, *held = row["runs"]
        g = agent["gates"]
        cells = [str(row["seed"]), f"{agent['rms_m'] * 100:.2f} cm, {agent['energy']:.0f} J",
                 f"{g.mean():.2f}, {g.min():.2f}, {g.max():.2f}", f"{(g < low).mean():.2f}"]
        cells += [f"{run['rms_m'] * 100:.2f} cm, {run['energy']:.0f} J" for run in held]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("agent", nargs="?", default="track-residual",
                        help=f"a shipped agent ({', '.join(PRETRAINED)}) or a run folder")
    parser.add_argument("--condition", choices=list(BENCHMARK_CONDITIONS), default="b")
    parser.add_argument("--seed", type=int, default=HELD_OUT_SEED)
    parser.add_argument("--episodes", type=int, default=12)
    parser.add_argument("--gates", type=float, nargs="*", default=[0.5, 0.75])
    parser.add_argument("--low", type=float, default=0.25, help="the gate counted as low")
    parser.add_argument("--floor", type=number_pair_argument, default=None, metavar="L0,K",
                        help="gate_floor for every row instead of the agent's (0,0: none)")
    args = parser.parse_args(argv)
    try:
        agent = load_agent(args.agent, "best")
    except ValueError as error:
        parser.error(str(error))
    rows = gate_episodes(agent, args.condition, args.seed, args.episodes, args.gates, args.floor)
    name = BENCHMARK_CONDITIONS[args.condition][0]
    print(f"{args.agent}, condition ({args.condition}) {name}, seeds {args.seed}-"
          f"{args.seed + args.episodes - 1}: RMS position error and energy (thrusters + joints)\n")
    print(table(rows, args.gates, args.low))


if __name__ == "__main__":
    main()
