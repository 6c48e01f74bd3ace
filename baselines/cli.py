"""The ``usm-gym cases`` and ``usm-gym controllers`` subcommands (this layer's), added to the
command by :mod:`usm_gym.cli`."""

from __future__ import annotations

import argparse
import importlib.util
import sys

CONTROLLERS_START = "<!-- controllers:start (written by usm-gym controllers --page) -->"
CONTROLLERS_END = "<!-- controllers:end -->"


def add_commands(commands: argparse._SubParsersAction) -> None:
    """Add ``cases`` and ``controllers`` to the ``usm-gym`` subcommands."""
    controllers = commands.add_parser(
        "controllers",
        help="list the named classical controllers",
        description="The named classical controllers (usm-gym evaluate --policy, the base of "
        "TrackResidual), as a Markdown table.",
    )
    controllers.add_argument(
        "--page", default=None,
        help="Markdown page whose controller block to rewrite (docs/controllers.md)",
    )
    controllers.set_defaults(handler=run_controllers_command)
    cases = commands.add_parser(
        "cases",
        help="rerun the thesis's simulation cases 0-8 and compare with its results",
        description="Simulate the thesis's cases 0-8 (chapter 4) in MuJoCo and write cases.json, "
        "cases.md (the comparison table) and figures to --out.",
    )
    cases.add_argument(
        "--cases", default=None, help="keys and ranges, e.g. 0,3,4-slow,5-8 (default: all)"
    )
    cases.add_argument(
        "--out", default="usm-gym-cases", help="output folder (default: %(default)s)"
    )
    cases.add_argument(
        "--no-plots", action="store_true", help="skip the figures (no plots extra needed)"
    )
    cases.add_argument(
        "--hydrodynamics",
        choices=("on", "off"),
        default="on",
        help="the water's forces, our stand-in for Vortex (default: on)",
    )
    cases.add_argument(
        "--added-mass",
        choices=("on", "off"),
        default="on",
        help="the water's inertia (usm_gym.water); off: the thesis's rigid-body water "
        "(default: on; off without hydrodynamics)",
    )
    cases.add_argument(
        "--page", default=None,
        help="Markdown page whose case block to rewrite (the manual's: docs/thesis-cases.md)",
    )
    cases.set_defaults(handler=run_cases_command)


def run_cases_command(args: argparse.Namespace) -> int:
    """``usm-gym cases``: every user error (and a missing plots extra) before simulating."""
    from pathlib import Path

    from baselines.case_report import check_output, update_page, write_report
    from baselines.cases import run_cases, select_cases

    plots = not args.no_plots
    if plots and importlib.util.find_spec("matplotlib") is None:
        print(
            "usm-gym cases: the figures need the plots extra: pip install 'usm-gym[plots]', "
            "or pass --no-plots",
            file=sys.stderr,
        )
        return 2
    out = Path(args.out)
    page = Path(args.page) if args.page else None
    try:  # every user error before the first simulation
        selected = select_cases(args.cases)
        check_output(out, page)
    except ValueError as error:
        print(f"usm-gym cases: {error}", file=sys.stderr)
        return 2
    hydrodynamics = args.hydrodynamics == "on"
    added_mass = hydrodynamics and args.added_mass == "on"
    results = run_cases(
        selected, hydrodynamics, snapshots=plots, progress=_progress(), added_mass=added_mass
    )
    written = write_report(results, out, plots, hydrodynamics, added_mass)
    if page is not None:
        update_page(page, out, results)
        written.append(page)
    print((out / "cases.md").read_text())
    print("wrote " + ", ".join(str(path) for path in written))
    return 0


def controllers_table() -> str:
    """The named controllers (:data:`baselines.policies.NAMED_POLICIES`) as a Markdown table."""
    from baselines.policies import NAMED_POLICIES

    lines = ["| name | what it is |", "| --- | --- |"]
    lines += [f"| `{name}` | {named.description} |" for name, named in NAMED_POLICIES.items()]
    return "\n".join(lines)


def run_controllers_command(args: argparse.Namespace) -> int:
    """``usm-gym controllers``: print the table, and with ``--page`` rewrite its block."""
    from pathlib import Path

    from baselines.pages import check_block, rewrite_block

    table = controllers_table()
    if args.page:
        try:
            check_block(Path(args.page), CONTROLLERS_START, CONTROLLERS_END)
        except ValueError as error:
            print(f"usm-gym controllers: {error}", file=sys.stderr)
            return 2
        rewrite_block(Path(args.page), CONTROLLERS_START, CONTROLLERS_END, table)
    print(table)
    return 0


def _progress():
    """A tqdm bar over the cases where tqdm is installed (the plots extra), else none."""
    if importlib.util.find_spec("tqdm") is None:
        return None
    from tqdm import tqdm

    return lambda items: tqdm(items, desc="cases", unit="case")
