"""Robustness of a residual-RL recipe over training seeds: each run's agent on held-out seeds.

Run: ``python benchmarks/residual_seeds.py RUN [RUN ...] [--episodes N] [--out FILE]`` with
the run folders of one recipe trained with different ``--seed``. Each run contributes the agent
of its best periodic evaluation (``best_model.zip``: the validation seeds 10000-10005 chose
it), evaluated on held-out seeds in the four conditions of the comparison
(:data:`baselines.evaluation.BENCHMARK_CONDITIONS`; their episodes
:data:`~baselines.evaluation.BENCHMARK_EPISODES`, or ``--episodes`` N in each). Prints, per
run and as mean and standard deviation over the runs, the mean RMS position error and energy
(thrusters + joints) per condition, and names the run with the best validation return: the
one to ship (never chosen by the held-out numbers printed here).

With ``--seed 10000 --frontier FRONTIER_JSON`` (``benchmarks/frontier.py --seed 10000``, the
same seeds and episodes) the runs are checked against the residual-RL goals on validation
seeds (``benchmarks/residual_comparison.py``'s checks, each run in the shipped agent's place):
how recipes and runs are compared on the benchmark's conditions without touching the held-out
seeds. The runs' base must be a named controller (a row of the frontier), given by name or
by a name and the ``base_policy_kwargs`` that make it another named one.
"""

from __future__ import annotations

import argparse
import functools
import json
from collections.abc import Sequence
from pathlib import Path

import gymnasium as gym
import numpy as np

from agents.comparison import PolicyResult, condition_kwargs
from agents.pretrained import Agent
from agents.residual_controllers import base_policy_name
from agents.residual_goals import RESIDUAL_AGENT, goal_checks
from agents.run_config import read_evaluations
from agents.training import HELD_OUT_SEED
from baselines.evaluation import BENCHMARK_CONDITIONS, benchmark_episodes, evaluate
from baselines.frontier_report import condition_row, recorded_rows, seeds_text
from baselines.policies import make_named_policy


def validation_return(run: Path) -> float:
    """The best periodic evaluation's mean return (validation seeds) of a run."""
    return max(record["mean_return"] for record in read_evaluations(run))


def episodes_of(policy, env, episodes: int, seed: int) -> list[dict[str, float]]:
    """The per-episode tracking metrics of ``policy`` on seeded episodes of ``env``
    (:func:`baselines.evaluation.evaluate`)."""
    metrics = evaluate(policy, env, episodes, seed)["episodes"]
    env.close()
    return metrics


def agent_episodes(agent: Agent, kwargs: dict, episodes: int, seed: int) -> list[dict]:
    """The agent's episodes of a condition (its own env with the condition's kwargs)."""
    return episodes_of(agent, agent.make_env(**condition_kwargs(kwargs)), episodes, seed)


def base_name(run: Path) -> str:
    """The named controller a run's base is (:func:`agents.residual_controllers.base_policy_name`),
    refused when it is none (no row of the frontier)."""
    env_kwargs = json.loads((run / "config.json").read_text())["env_kwargs"]
    try:
        return base_policy_name(env_kwargs)
    except ValueError as error:
        raise SystemExit(f"{run}: {error}") from None


@functools.cache
def still_water_episodes(name: str, episodes: int, seed: int) -> list[dict[str, float]]:
    """The named controller's still-water episodes (once per name, for every run on it)."""
    env = gym.make("usm_gym/Track-v1", **condition_kwargs(BENCHMARK_CONDITIONS["a"][1]))
    return episodes_of(make_named_policy(name, env), env, episodes, seed)


def goals_met(run: Path, results: dict[str, list[dict]], classical: dict, args) -> str:
    """The residual-RL goals of ``run``'s agent against ``classical`` (the frontier's rows of
    the same seeds): the goals met and the ones missed, as one table cell each."""
    base = base_name(run)
    base_episodes = still_water_episodes(base, len(results["a"]), args.seed)  # the agent's
    rows = {key: {**classical[key], RESIDUAL_AGENT: condition_row(results[key])}
            for key in BENCHMARK_CONDITIONS}
    still = {RESIDUAL_AGENT: PolicyResult(RESIDUAL_AGENT, results["a"], None),
             base: PolicyResult(base, base_episodes, None)}
    checks = goal_checks(rows, {"a": still}, list(classical["a"]), base)
    met = [check.name for check in checks if check.met]
    missed = [check.name for check in checks if not check.met]
    return f"{len(met)} of {len(checks)}: " + ", ".join(met) + " | " + ", ".join(missed)


def main(argv: Sequence[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("runs", nargs="+", type=Path)
    parser.add_argument("--episodes", type=int, default=None,
                        help="episodes in every condition (default: 12, and 48 in (d))")
    parser.add_argument("--seed", type=int, default=HELD_OUT_SEED)
    parser.add_argument("--out", type=Path, default=None, help="write the table here too")
    parser.add_argument("--frontier", type=Path, default=None, metavar="FRONTIER_JSON",
                        help="check the goals against this benchmarks/frontier.py record (same "
                        "seeds and episodes)")
    args = parser.parse_args(argv)
    try:
        counts = benchmark_episodes(args.episodes)
    except ValueError as error:
        parser.error(str(error))
    classical = None
    if args.frontier is not None:
        labels = json.loads(args.frontier.read_text())["results"]["a"]
        classical = recorded_rows(args.frontier, list(labels), args.seed, counts)
    episodes, results = {}, {}
    for run in args.runs:
        agent = Agent(run, which="best")
        episodes[run] = {key: agent_episodes(agent, kwargs, counts[key], args.seed)
                         for key, (_, kwargs) in BENCHMARK_CONDITIONS.items()}
        results[run] = {key: condition_row(metrics) for key, metrics in episodes[run].items()}
    header = ["run", "seed", "validation return"]
    header += [f"({key}) {name}" for key, (name, _) in BENCHMARK_CONDITIONS.items()]
    header += ["goals met", "goals missed"] if classical is not None else []
    lines = ["| " + " | ".join(header) + " |", "|" + " --- |" * len(header)]
    for run, rows in results.items():
        config = json.loads((run / "config.json").read_text())
        cells = [f"`{run.name}`", str(config["seed"]), f"{validation_return(run):.0f}"]
        cells += [f"{rows[key]['rms_position_error_m'] * 100:.2f} cm, {rows[key]['energy']:.0f} J"
                  for key in BENCHMARK_CONDITIONS]
        if classical is not None:
            cells.append(goals_met(run, episodes[run], classical, args))
        lines.append("| " + " | ".join(cells) + " |")
    cells = ["mean +- std", "", ""]
    for key in BENCHMARK_CONDITIONS:
        errors = [rows[key]["rms_position_error_m"] * 100 for rows in results.values()]
        energies = [rows[key]["energy"] for rows in results.values()]
        cells.append(f"{np.mean(errors):.2f} +- {np.std(errors):.2f} cm, "
                     f"{np.mean(energies):.0f} +- {np.std(energies):.0f} J")
    cells += ["", ""] if classical is not None else []
    lines.append("| " + " | ".join(cells) + " |")
    best = max(args.runs, key=validation_return)
    kind = "held-out" if args.seed >= HELD_OUT_SEED else "validation"
    text = (f"Each run's best-validation agent, {kind}: {seeds_text(args.seed, counts)}, "
            "means; std over the runs.\n\n" + "\n".join(lines)
            + f"\n\nBest validation return: `{best.name}` (the one to ship).\n")
    print(text)
    if args.out is not None:
        args.out.write_text(text)


if __name__ == "__main__":
    main()
