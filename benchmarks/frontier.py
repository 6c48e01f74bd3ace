"""The classical energy-accuracy frontier: every classical controller, a sweep of the
stationkeeping gains (rigid and hydrodynamic GJM, the damped arm, constant thrust shares and
constant gates of the soft-to-stiff ladder), one of the mass-centre keeping gains (the
damped arm), the constant gates of the mass-centre ladder (the damped and the quasi-static
arm, and the quasi-static arm's with the reach push), the reach push's gains, and mass-centre
keeping on the fused end-effector fix (:data:`FUSED`), four conditions, held-out seeds.

Run: ``python benchmarks/frontier.py [--episodes N] [--seed 20000] [--out docs/frontier]
[--page docs/controllers.md] [--workers 2]`` (the (d) rows alone, 48 episodes each, took 41
minutes on two workers beside a training run); ``--episodes`` N runs N episodes in every
condition instead of :data:`~baselines.evaluation.BENCHMARK_EPISODES` (12, and 48 in (d)).
``--add`` runs only the controllers that ``--out``'s ``frontier.json`` (same seeds and
length) does not have yet, or has with other settings (the record keeps each controller's
parts as text), and a condition the record ran with other episodes again, and writes
everything again with them (the simulation is deterministic: the same numbers as a full run,
on any number of workers). Conditions, all Track-v1 with restoring forces: (a) still water,
random reachable trajectories, realistic sensor noise; (b) the same with a random current of
up to 0.2 m/s; (c) the thesis maneuver (ideal sensors, no current); (d) (b) on a plant drawn
per episode away from the design model (``plant_mismatch="random"``), as
``benchmarks/residual_comparison.py``. Each controller's mean RMS position error is drawn
against its mean energy (thrusters plus joints) per 16 s episode, one panel per condition, with
the Pareto front (no other controller both more accurate and cheaper). Writes
``frontier.md``, ``frontier.json`` and ``frontier.png`` to ``--out`` and, with ``--page``,
the page's block between the frontier markers. The default stationkeeping gains of
``ReferencePolicy`` were chosen by running this sweep on validation seeds (``--seed 10000``),
by the lowest mean of the RMS errors of conditions (a)-(c), before (d) existed
(:func:`baselines.frontier_report.select_defaults`), and so were its mass-centre keeping
gains among :data:`MASS_CENTER_SWEEP`; the manual's table is on held-out seeds.
"""

from __future__ import annotations

import argparse
import functools
import json
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor
from contextlib import nullcontext
from pathlib import Path

import gymnasium as gym

import usm_gym  # noqa: F401  (registers the environments)
from baselines import Controller
from baselines.evaluation import benchmark_episodes
from baselines.frontier_report import (
    evaluate_condition,
    figure,
    recorded_episodes,
    seeds_text,
    select_defaults,
    table,
)
from baselines.frontier_sweep import (
    CONDITIONS,
    MASS_CENTER_SWEEP,
    controller_settings,
    controllers,
    mass_center_label,
    same_controllers,
)
from baselines.pages import check_block, link, rewrite_block

BLOCK_START = "<!-- frontier:start (written by benchmarks/frontier.py --page) -->"
BLOCK_END = "<!-- frontier:end -->"


def _saved_results(path: Path, args: argparse.Namespace, episodes: dict[str, int],
                   settings: dict[str, str]) -> dict[str, dict[str, dict]]:
    """The results of the record ``path`` (for ``--add``; a condition it lacks or ran with
    other ``episodes``, none yet), refused unless it exists and ran on the seeds and episode
    length asked for, without the rows whose controller's settings differ from ``settings``'
    (or were not recorded): those run again."""
    if not path.is_file():
        raise SystemExit(f"--add: {path} does not exist; run without --add first")
    record = json.loads(path.read_text())
    asked = {"seed": args.seed, "episode_seconds": args.episode_seconds}
    saved = {key: record.get(key) for key in asked}
    if saved != asked:
        raise SystemExit(f"--add: {path} ran with {saved}, not {asked}")
    ran = recorded_episodes(record)
    rerun = [key for key in CONDITIONS if ran.get(key) != episodes[key]]
    if rerun:
        print(f"--add: conditions {rerun} ran with other episodes ({ran}), running them again")
    recorded = record.get("controllers", {})
    results = {key: {} if key in rerun else record["results"].get(key, {})
               for key in CONDITIONS}
    changed = sorted({label for rows in results.values() for label in rows
                      if recorded.get(label) != settings.get(label)})
    if changed:
        print(f"--add: {len(changed)} saved rows ran with other settings (or unrecorded ones), "
              f"running them again: {changed}")
    return {key: {label: row for label, row in rows.items() if label not in changed}
            for key, rows in results.items()}


@functools.cache
def _controller(label: str) -> Callable[[gym.Env], Controller]:
    """The frontier's controller ``label`` (built once per process)."""
    return controllers()[label]


def _evaluate(job: tuple[str, str, int, int, float | None]) -> tuple[str, str, dict]:
    """One controller in one condition: (condition, label, its row); ``job`` is (condition,
    label, episodes, first seed, episode seconds)."""
    key, label, episodes, seed, seconds = job
    row = evaluate_condition(_controller(label), CONDITIONS[key][1], episodes, seed, seconds)
    return key, label, row


def main(argv: Sequence[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--episodes", type=int, default=None,
                        help="episodes in every condition (default: 12, and 48 in (d))")
    parser.add_argument("--seed", type=int, default=20_000, help="first seed (held-out)")
    parser.add_argument("--out", default="docs/frontier", help="folder for table and figure")
    parser.add_argument("--page", default=None,
                        help="Markdown page whose frontier block to rewrite (docs/controllers.md)")
    which = parser.add_mutually_exclusive_group()
    which.add_argument("--only", nargs="*", default=None, help="controller labels to run")
    which.add_argument(
        "--add", action="store_true",
        help="run only the controllers missing from --out's frontier.json and add them",
    )
    parser.add_argument(
        "--episode-seconds", type=float, default=None, help="shorter episodes (quick checks)"
    )
    parser.add_argument("--workers", type=int, default=2,
                        help="processes (default: %(default)s; the numbers do not depend on it)")
    args = parser.parse_args(argv)
    if args.workers < 1:
        parser.error(f"--workers must be at least 1, got {args.workers}")
    try:
        episodes = benchmark_episodes(args.episodes)
    except ValueError as error:
        parser.error(str(error))
    if args.page:
        try:
            check_block(Path(args.page), BLOCK_START, BLOCK_END)
        except ValueError as error:
            raise SystemExit(str(error)) from None
    from tqdm import tqdm

    entries = controllers()
    if args.only:
        unknown = sorted(set(args.only) - set(entries))
        if unknown:
            raise SystemExit(f"unknown controllers {unknown}; valid: {list(entries)}")
        entries = {label: entries[label] for label in args.only}
    settings = controller_settings(entries)
    results: dict[str, dict[str, dict]] = {key: {} for key in CONDITIONS}
    if args.add:
        results = _saved_results(Path(args.out) / "frontier.json", args, episodes, settings)
    same = same_controllers(settings)
    jobs = [(key, label, episodes[key], args.seed, args.episode_seconds)
            for label in entries if same[label] == label for key in CONDITIONS
            if label not in results[key]]
    with ProcessPoolExecutor(args.workers) if args.workers > 1 else nullcontext() as pool:
        rows = pool.map(_evaluate, jobs) if pool else map(_evaluate, jobs)
        for key, label, row in tqdm(rows, total=len(jobs), desc="frontier", unit="run"):
            results[key][label] = row
    for key in CONDITIONS:  # in the controllers' order, each with its evaluated twin's row
        results[key] = {label: results[key][same[label]] for label in entries}
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    text = table(results)
    summary = (
        f"Mean over {seeds_text(args.seed, episodes)}: RMS position error, "
        "energy (thrusters + joints) per episode; * on the condition's Pareto front. "
        "Command: `python benchmarks/frontier.py`."
    )
    (out / "frontier.md").write_text(f"{summary}\n\n{text}\n")
    record = {"seed": args.seed, "episodes": episodes,
              "episode_seconds": args.episode_seconds, "results": results,
              "controllers": settings}
    (out / "frontier.json").write_text(json.dumps(record, indent=2) + "\n")
    figure(results, out / "frontier.png")
    print(f"{summary}\n\n{text}")
    for candidates in (None, [mass_center_label(*gains) for gains in MASS_CENTER_SWEEP]):
        chosen = select_defaults(results, candidates)
        if chosen is not None:
            print(f"\nlowest mean RMS at no more mean energy than `reference`: {chosen}")
    if args.page:
        page = Path(args.page)
        figure_link = f"![The classical frontier]({link(page, out / 'frontier.png')})"
        rewrite_block(page, BLOCK_START, BLOCK_END, f"{summary}\n\n{text}\n\n{figure_link}")
        print(f"rewrote the frontier block of {page}")


if __name__ == "__main__":
    main()
