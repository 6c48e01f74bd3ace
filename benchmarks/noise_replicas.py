"""The same episodes with the sensor noise drawn again: does a difference outlast the noise?

What a mean over seeded episodes moves by with the noise alone, and whether two policies'
difference is larger.

Run: ``python benchmarks/noise_replicas.py POLICY [POLICY ...] [--condition a] [--seed 20000]
[--episodes 12] [--replicas 7]`` (about 20 s per policy and replica on one core). A POLICY is a
shipped agent (``track-residual``), a run folder of ``usm-gym train`` (its best checkpoint) or a
label of the frontier (:func:`frontier.controllers`). Each runs the seeded episodes of one of
the comparison's conditions (:data:`baselines.evaluation.BENCHMARK_CONDITIONS`) once per replica
(:class:`NoiseReplica`; replica 0 is the comparison's and the frontier's own episodes, so its
row is theirs). Printed: each policy's mean RMS position error and energy (thrusters + joints)
per replica, their mean and standard deviation over the replicas, and each further policy's
paired difference from the first, replica by replica: its mean and standard error. A
difference within about two standard errors is the noise's; one beyond them the policies'.

Why: the issue's goals compare means over twelve held-out episodes, and at the most accurate
controllers the sensor noise moves such a mean by about as much as the controllers differ.
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence

import numpy as np
from tqdm import tqdm

import usm_gym  # noqa: F401  (registers the environments)
from baselines.evaluation import BENCHMARK_CONDITIONS, evaluate
from baselines.frontier_report import condition_row, episode_metrics
from baselines.frontier_sweep import controllers
from baselines.noise_replica import NoiseReplica


def replica_means(
    name: str, condition: str, episodes: int, seed: int, replicas: int,
    episode_seconds: float | None = None,
) -> list[dict[str, float]]:
    """Per replica 0, ..., ``replicas`` - 1: the frontier's row (:func:`frontier.condition_row`:
    mean RMS position error [m], thruster, joint and total energy [J]) of ``name`` (an agent or
    a frontier label) over the seeded episodes.

    Raises:
        ValueError: for a name that is neither (the shipped agents and the labels are listed),
            or an unknown condition.
    """
    if condition not in BENCHMARK_CONDITIONS:
        raise ValueError(f"unknown condition {condition!r}; valid: {list(BENCHMARK_CONDITIONS)}")
    kwargs = BENCHMARK_CONDITIONS[condition][1]
    extra = {} if episode_seconds is None else {"episode_seconds": episode_seconds}
    labels = controllers()
    if name in labels:
        def run(replica: int) -> list[dict]:
            return episode_metrics(labels[name], kwargs, episodes, seed, episode_seconds,
                                   wrapper=lambda env: NoiseReplica(env, replica))
    else:
        run = _agent_runner(name, kwargs, extra, episodes, seed, list(labels))
    return [condition_row(run(replica))
            for replica in tqdm(range(replicas), desc=name[:40], unit="replica")]


def _agent_runner(name: str, kwargs: dict, extra: dict, episodes: int, seed: int,
                  labels: list[str]):
    from agents.comparison import condition_kwargs
    from agents.pretrained import load_agent

    try:
        agent = load_agent(name, "best")
    except ValueError as error:
        raise ValueError(f"{error}; nor is it a frontier label: {labels}") from None

    def run(replica: int) -> list[dict]:
        env = NoiseReplica(agent.make_env(**condition_kwargs(kwargs), **extra), replica)
        metrics = evaluate(agent, env, episodes, seed)["episodes"]
        env.close()
        return metrics

    return run


def paired_difference(
    first: Sequence[dict[str, float]], other: Sequence[dict[str, float]]
) -> dict[str, tuple[float, float]]:
    """(mean, standard error) over the replicas of ``other`` minus ``first``, replica by
    replica, for the RMS error [m] and the energy [J]; at least two replicas."""
    if len(first) != len(other) or len(first) < 2:
        raise ValueError(f"need two equal runs of >= 2 replicas, got {len(first)} and "
                         f"{len(other)}")
    result = {}
    for key in ("rms_position_error_m", "energy"):
        d = np.array([o[key] - f[key] for f, o in zip(first, other, strict=True)])
        result[key] = (float(d.mean()), float(d.std(ddof=1) / np.sqrt(len(d))))
    return result


def report(runs: dict[str, list[dict[str, float]]]) -> str:
    """Each policy's replicas, mean and spread, and the paired differences from the first."""
    lines = []
    for name, rows in runs.items():
        errors = np.array([r["rms_position_error_m"] for r in rows]) * 100
        energies = np.array([r["energy"] for r in rows])
        each = ", ".join(f"{e:.3f} cm {j:.0f} J" for e, j in zip(errors, energies, strict=True))
        lines.append(f"{name}: {errors.mean():.3f} +- {errors.std(ddof=1):.3f} cm, "
                     f"{energies.mean():.0f} +- {energies.std(ddof=1):.0f} J  ({each})")
    first, *others = runs
    for name in others:
        d = paired_difference(runs[first], runs[name])
        (de, se), (dj, sj) = d["rms_position_error_m"], d["energy"]
        lines.append(f"{name} - {first}: {de * 100:+.3f} +- {se * 100:.3f} cm, "
                     f"{dj:+.0f} +- {sj:.0f} J (mean +- standard error over the replicas)")
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("policies", nargs="+",
                        help="shipped agents, run folders or frontier labels; the first is the "
                             "one the others are compared with")
    parser.add_argument("--condition", choices=list(BENCHMARK_CONDITIONS), default="a")
    parser.add_argument("--seed", type=int, default=20_000, help="first seed")
    parser.add_argument("--episodes", type=int, default=12)
    parser.add_argument("--replicas", type=int, default=7)
    parser.add_argument(
        "--episode-seconds", type=float, default=None, help="shorter episodes (quick checks)"
    )
    args = parser.parse_args(argv)
    if args.episodes < 1 or args.replicas < 2:
        parser.error(f"need --episodes >= 1 and --replicas >= 2, got {args.episodes} and "
                     f"{args.replicas}")
    try:
        runs = {name: replica_means(name, args.condition, args.episodes, args.seed,
                                    args.replicas, args.episode_seconds)
                for name in args.policies}
    except ValueError as error:
        parser.error(str(error))
    name = BENCHMARK_CONDITIONS[args.condition][0]
    print(f"({args.condition}) {name}, seeds {args.seed}-{args.seed + args.episodes - 1}, "
          f"{args.replicas} noise replicas: mean RMS position error and energy (thrusters + "
          "joints) per episode")
    print(report(runs))


if __name__ == "__main__":
    main()
