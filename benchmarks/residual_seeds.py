"""Robustness of a residual-RL recipe over training seeds: each run's agent on held-out seeds.

Run: ``python benchmarks/residual_seeds.py RUN [RUN ...] [--episodes 12] [--out FILE]`` with
the run folders of one recipe trained with different ``--seed``. Each run contributes the agent
of its best periodic evaluation (``best_model.zip``: the validation seeds 10000-10005 chose
it), evaluated on held-out seeds in the three conditions of the comparison
(:data:`baselines.evaluation.BENCHMARK_CONDITIONS`). Prints, per run and as mean and standard
deviation over the runs, the mean RMS position error and energy (thrusters + joints) per
condition, and names the run with the best validation return: the one to ship (never chosen
by the held-out numbers printed here).
"""

from __future__ import annotations

import argparse
import json
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from agents.comparison import condition_kwargs
from agents.pretrained import Agent
from agents.training import HELD_OUT_SEED
from baselines.evaluation import BENCHMARK_CONDITIONS, rollout, tracking_metrics


def validation_return(run: Path) -> float:
    """The best periodic evaluation's mean return (validation seeds) of a run."""
    records = json.loads((run / "evaluations.json").read_text())
    return max(record["mean_return"] for record in records)


def held_out(agent: Agent, kwargs: dict, episodes: int, seed: int) -> dict[str, float]:
    """Mean RMS error [m] and energy [J] of ``agent`` over held-out episodes of a condition."""
    env = agent.make_env(**condition_kwargs(kwargs))
    metrics = [tracking_metrics(rollout(agent, env, seed + k)) for k in range(episodes)]
    env.close()
    return {
        "rms_position_error": float(np.mean([m["rms_position_error"] for m in metrics])),
        "energy": float(np.mean([m["thruster_energy"] + m["joint_energy"] for m in metrics])),
    }


def main(argv: Sequence[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("runs", nargs="+", type=Path)
    parser.add_argument("--episodes", type=int, default=12)
    parser.add_argument("--seed", type=int, default=HELD_OUT_SEED)
    parser.add_argument("--out", type=Path, default=None, help="write the table here too")
    args = parser.parse_args(argv)
    results = {}
    for run in args.runs:
        agent = Agent(run, which="best")
        results[run] = {key: held_out(agent, kwargs, args.episodes, args.seed)
                        for key, (_, kwargs) in BENCHMARK_CONDITIONS.items()}
    header = ["run", "seed", "validation return"]
    header += [f"({key}) {name}" for key, (name, _) in BENCHMARK_CONDITIONS.items()]
    lines = ["| " + " | ".join(header) + " |", "|" + " --- |" * len(header)]
    for run, rows in results.items():
        config = json.loads((run / "config.json").read_text())
        cells = [f"`{run.name}`", str(config["seed"]), f"{validation_return(run):.0f}"]
        cells += [f"{rows[key]['rms_position_error'] * 100:.2f} cm, {rows[key]['energy']:.0f} J"
                  for key in BENCHMARK_CONDITIONS]
        lines.append("| " + " | ".join(cells) + " |")
    cells = ["mean +- std", "", ""]
    for key in BENCHMARK_CONDITIONS:
        errors = [rows[key]["rms_position_error"] * 100 for rows in results.values()]
        energies = [rows[key]["energy"] for rows in results.values()]
        cells.append(f"{np.mean(errors):.2f} +- {np.std(errors):.2f} cm, "
                     f"{np.mean(energies):.0f} +- {np.std(energies):.0f} J")
    lines.append("| " + " | ".join(cells) + " |")
    best = max(args.runs, key=validation_return)
    seeds = f"held-out seeds {args.seed}-{args.seed + args.episodes - 1}"
    text = (f"Each run's best-validation agent, {args.episodes} episodes per condition "
            f"({seeds}), means; std over the runs.\n\n" + "\n".join(lines)
            + f"\n\nBest validation return: `{best.name}` (the one to ship).\n")
    print(text)
    if args.out is not None:
        args.out.write_text(text)


if __name__ == "__main__":
    main()
