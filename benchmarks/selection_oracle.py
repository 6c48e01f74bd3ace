"""How far a gate between classical controllers could get: the hindsight oracle per episode.

Run: ``python benchmarks/selection_oracle.py [LABEL ...] [--condition b] [--seed 10000]
[--episodes 24] [--replicas 7] [--out docs/oracle]`` (about 3 minutes for the defaults on one
core). LABELs are the frontier's (:func:`frontier.controllers`; default :data:`CONTROLLERS`,
the most accurate controllers in a current, all on the fused end-effector fix). Every controller
runs the same seeded episodes of one of the comparison's conditions
(:data:`baselines.evaluation.BENCHMARK_CONDITIONS`); the oracle then picks, in each episode,
the controller whose RMS position error came out lowest, knowing the outcome, which no gate
acting during the episode can know. Its mean error bounds what a gate that chooses one of them
per episode could reach; its energy is the picked episodes'.

Part of the oracle's margin is luck: in closed loop the sensors' noise makes each controller's
error vary from episode to episode, and the least of several draws is below their mean whatever
they are. To measure that part, the most accurate controller also runs ``--replicas`` copies
of each episode that differ only in the noise drawn after the reset
(:class:`noise_replicas.NoiseReplica`: the same trajectory, current and start), and the same
oracle picks among those copies. Whatever the oracle over the controllers gains beyond the
oracle over the replicas is what distinguishes the controllers in an episode: the most a gate
could learn to use. Writes ``oracle.md`` and ``oracle.json`` to ``--out``.

Validation seeds are the default (10000): the script chooses nothing, it bounds what a learned
gate (``TrackResidual-v1``'s gate space) can win; ``--seed 20000`` gives the held-out seeds.
"""

from __future__ import annotations

import argparse
import json
import shlex
import sys
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from tqdm import tqdm

import usm_gym  # noqa: F401  (registers the environments)
from baselines.evaluation import BENCHMARK_CONDITIONS
from baselines.frontier_report import episode_metrics
from baselines.frontier_sweep import controllers
from baselines.noise_replica import NoiseReplica

CONTROLLERS = (
    "mass-center kp 100 kd 100 ki 5 kw 200 reach 2000 damped fused 0.6",
    "mass-center kp 100 kd 100 ki 5 kw 200 reach 1000 damped fused 0.6",
    "mass-center kp 100 kd 100 ki 5 kw 200 reach 500 damped fused 0.6",
    "mass-center kp 100 kd 100 ki 5 kw 30 reach 2000 damped fused 0.6",
    "mass-center kp 100 kd 100 ki 5 kw 30 reach 2000 quasi-static fused 0.6",
    "mass-center kp 100 kd 100 ki 5 kw 30 reach 500 quasi-static fused 0.6",
    "mass-center kp 100 kd 100 ki 5 kw 200 reach 500 quasi-static fused 0.6",
)
"""The damped arm's keeping at the default and the soft rate gain with each reach push, and the
quasi-static arm's with the reach push (the shipped agent's ladder's rungs at g = 1 and 2):
the most accurate controllers of the frontier in a current, all on the fused fix."""


def hindsight_oracle(errors: np.ndarray, energies: np.ndarray) -> dict[str, float | list[int]]:
    """The per-episode best of C alternatives: ``errors`` and ``energies`` (C, E), each row one
    alternative's per-episode RMS error [m] and energy [J] over the same E episodes. Returns the
    mean of each episode's least error [m], the mean energy of the picked episodes [J], and how
    often each alternative was picked (C counts)."""
    errors, energies = np.asarray(errors, float), np.asarray(energies, float)
    if errors.ndim != 2 or errors.shape != energies.shape or errors.size == 0:
        raise ValueError(
            f"need equal (alternatives, episodes) arrays, got {errors.shape} and {energies.shape}")
    picks = np.argmin(errors, axis=0)
    episodes = np.arange(errors.shape[1])
    return {
        "rms_position_error_m": float(errors[picks, episodes].mean()),
        "energy": float(energies[picks, episodes].mean()),
        "picks": np.bincount(picks, minlength=errors.shape[0]).tolist(),
    }


def per_episode(
    label: str, condition: str, episodes: int, seed: int, replica: int = 0,
    episode_seconds: float | None = None,
) -> dict[str, list[float]]:
    """Per-episode RMS position error [m] and energy (thrusters + joints) [J] of one frontier
    controller on ``condition``'s seeded episodes (noise replica ``replica``)."""
    metrics = episode_metrics(
        controllers()[label], BENCHMARK_CONDITIONS[condition][1], episodes, seed, episode_seconds,
        wrapper=lambda env: NoiseReplica(env, replica))
    return {"rms_position_error_m": [m["rms_position_error_m"] for m in metrics],
            "energy": [m["thruster_energy"] + m["joint_energy"] for m in metrics]}


def measure(
    labels: Sequence[str], condition: str, episodes: int, seed: int, replicas: int,
    episode_seconds: float | None = None,
) -> dict:
    """Every controller's episodes, the most accurate one's noise replicas, and both oracles."""
    valid = controllers()
    unknown = [label for label in labels if label not in valid]
    if unknown:
        raise ValueError(f"unknown controller {unknown}; valid: {list(valid)}")
    if condition not in BENCHMARK_CONDITIONS:
        raise ValueError(f"unknown condition {condition!r}; valid: {list(BENCHMARK_CONDITIONS)}")
    if episodes < 1 or replicas < 2:
        raise ValueError(f"need episodes >= 1 and replicas >= 2, got {episodes} and {replicas}")
    runs = {label: per_episode(label, condition, episodes, seed, 0, episode_seconds)
            for label in tqdm(labels, desc="controllers", unit="controller")}
    best = min(runs, key=lambda label: np.mean(runs[label]["rms_position_error_m"]))
    copies = [runs[best]] + [per_episode(best, condition, episodes, seed, k, episode_seconds)
                             for k in tqdm(range(1, replicas), desc="replicas", unit="replica")]
    return {
        "controllers": runs,
        "most_accurate": best,
        "replicas": copies,
        "oracle": _oracle(list(runs.values())),
        "replica_oracle": _oracle(copies),
    }


def _oracle(rows: Sequence[dict[str, list[float]]]) -> dict:
    return hindsight_oracle([r["rms_position_error_m"] for r in rows], [r["energy"] for r in rows])


def table(result: dict, condition: str, episodes: int, seed: int, command: str) -> str:
    """Markdown: each controller's mean, the oracle over them, the replicas' oracle, and the
    ``command`` that made them."""
    def cell(error: float, energy: float) -> str:
        return f"{error * 100:.3f} cm | {energy:.0f} J"

    runs, best = result["controllers"], result["most_accurate"]
    lines = [
        f"({condition}) {BENCHMARK_CONDITIONS[condition][0]}, {episodes} episodes (seeds "
        f"{seed}-{seed + episodes - 1}): mean RMS position error and energy (thrusters + joints) "
        f"per episode. Command: `{command}`.",
        "",
        "| selection | mean RMS error | energy | picks |",
        "| --- | --- | --- | --- |",
    ]
    for label, run in runs.items():
        lines.append(f"| `{label}` | "
                     f"{cell(np.mean(run['rms_position_error_m']), np.mean(run['energy']))} | |")
    oracle, replica = result["oracle"], result["replica_oracle"]
    picks = " / ".join(map(str, oracle["picks"]))
    lines.append(f"| hindsight oracle over the {len(runs)} controllers | "
                 f"{cell(oracle['rms_position_error_m'], oracle['energy'])} | {picks} |")
    lines.append(f"| hindsight oracle over {len(result['replicas'])} noise replicas of `{best}` | "
                 f"{cell(replica['rms_position_error_m'], replica['energy'])} | "
                 f"{' / '.join(map(str, replica['picks']))} |")
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("labels", nargs="*", default=list(CONTROLLERS),
                        help="frontier labels (benchmarks/frontier.py; default the seven most "
                             "accurate in a current)")
    parser.add_argument("--condition", choices=list(BENCHMARK_CONDITIONS), default="b")
    parser.add_argument("--seed", type=int, default=10_000, help="first seed")
    parser.add_argument("--episodes", type=int, default=24)
    parser.add_argument("--replicas", type=int, default=len(CONTROLLERS),
                        help="noise replicas of the most accurate controller (the first is its "
                             "own episodes)")
    parser.add_argument("--out", default="docs/oracle", help="folder for table and JSON")
    parser.add_argument(
        "--episode-seconds", type=float, default=None, help="shorter episodes (quick checks)"
    )
    args = parser.parse_args(argv)
    try:
        result = measure(args.labels, args.condition, args.episodes, args.seed, args.replicas,
                         args.episode_seconds)
    except ValueError as error:
        parser.error(str(error))
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    command = shlex.join(["python", "benchmarks/selection_oracle.py",
                          *(sys.argv[1:] if argv is None else argv)])
    text = table(result, args.condition, args.episodes, args.seed, command)
    (out / "oracle.md").write_text(text + "\n")
    (out / "oracle.json").write_text(json.dumps(
        {"condition": args.condition, "seed": args.seed, "episodes": args.episodes, **result},
        indent=1))
    print(text)


if __name__ == "__main__":
    main()
