"""The classical energy-accuracy frontier: every classical controller, a sweep of the
stationkeeping gains (rigid and hydrodynamic GJM, the damped arm, constant thrust shares and
constant gates of the soft-to-stiff ladder), one of the mass-centre keeping gains (the
damped arm), the constant gates of the mass-centre ladder (the damped and the quasi-static
arm, and the quasi-static arm's with the reach push), the reach push's gains, and mass-centre
keeping on the fused end-effector fix (:data:`FUSED`), four conditions, held-out seeds.

Run: ``python benchmarks/frontier.py [--episodes 12] [--seed 20000] [--out docs/frontier]
[--page docs/controllers.md]`` (about 20 minutes on one core); ``--add`` runs only the
controllers that ``--out``'s ``frontier.json`` (same seeds, episodes and length) does not
have yet, or has with other settings (the record keeps each controller's parts as text), and
writes everything again with them (the simulation is deterministic: the same numbers as a
full run). Conditions, all Track-v1 with restoring
forces: (a) still water, random reachable trajectories, realistic sensor noise; (b) the same
with a random current of up to 0.2 m/s; (c) the thesis maneuver (ideal sensors, no current);
(d) (b) on a plant drawn per episode away from the design model (``plant_mismatch="random"``),
as ``benchmarks/residual_comparison.py``. Each controller's mean RMS position error is drawn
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
import json
from collections.abc import Sequence
from pathlib import Path

import usm_gym  # noqa: F401  (registers the environments)
from baselines.frontier_report import evaluate_condition, figure, select_defaults, table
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


def _saved_results(path: Path, args: argparse.Namespace,
                   settings: dict[str, str]) -> dict[str, dict[str, dict]]:
    """The results of the record ``path`` (for ``--add``; a condition it lacks, none yet),
    refused unless it exists and ran on the seeds, episodes and episode length asked for,
    without the rows whose controller's settings differ from ``settings``' (or were not
    recorded): those run again."""
    if not path.is_file():
        raise SystemExit(f"--add: {path} does not exist; run without --add first")
    record = json.loads(path.read_text())
    asked = {"seed": args.seed, "episodes": args.episodes, "episode_seconds": args.episode_seconds}
    saved = {key: record.get(key) for key in asked}
    if saved != asked:
        raise SystemExit(f"--add: {path} ran with {saved}, not {asked}")
    recorded = record.get("controllers", {})
    results = {key: record["results"].get(key, {}) for key in CONDITIONS}
    changed = sorted({label for rows in results.values() for label in rows
                      if recorded.get(label) != settings.get(label)})
    if changed:
        print(f"--add: {len(changed)} saved rows ran with other settings (or unrecorded ones), "
              f"running them again: {changed}")
    return {key: {label: row for label, row in rows.items() if label not in changed}
            for key, rows in results.items()}


def main(argv: Sequence[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--episodes", type=int, default=12)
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
    args = parser.parse_args(argv)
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
        results = _saved_results(Path(args.out) / "frontier.json", args, settings)
    same = same_controllers(settings)
    jobs = [(key, label) for label in entries if same[label] == label for key in CONDITIONS
            if label not in results[key]]
    for key, label in tqdm(jobs, desc="frontier", unit="run"):
        results[key][label] = evaluate_condition(
            entries[label], CONDITIONS[key][1], args.episodes, args.seed, args.episode_seconds
        )
    for key in CONDITIONS:  # in the controllers' order, each with its evaluated twin's row
        results[key] = {label: results[key][same[label]] for label in entries}
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    text = table(results)
    seeds = f"seeds {args.seed}-{args.seed + args.episodes - 1}"
    summary = (
        f"Mean over {args.episodes} episodes per condition ({seeds}): RMS position error, "
        "energy (thrusters + joints) per episode; * on the condition's Pareto front. "
        "Command: `python benchmarks/frontier.py`."
    )
    (out / "frontier.md").write_text(f"{summary}\n\n{text}\n")
    record = {"seed": args.seed, "episodes": args.episodes,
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
