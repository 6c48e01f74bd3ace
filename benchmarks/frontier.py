"""The classical energy-accuracy frontier: every classical controller, a sweep of the
stationkeeping gains (rigid and hydrodynamic GJM, the damped arm, constant thrust shares and
constant gates of the soft-to-stiff ladder), one of the mass-centre keeping gains (the
damped arm), the constant gates of the mass-centre ladder (the damped and the quasi-static
arm, and the quasi-static arm's with the reach push), the reach push's gains, and mass-centre
keeping on the fused end-effector fix (:data:`FUSED`), three conditions, held-out seeds.

Run: ``python benchmarks/frontier.py [--episodes 12] [--seed 20000] [--out docs/frontier]
[--page docs/controllers.md]`` (about 20 minutes on one core); ``--add`` runs only the
controllers
that ``--out``'s ``frontier.json`` (same seeds, episodes and length) does not have yet and
writes everything again with them (the simulation is deterministic: the same numbers as a
full run). Conditions, all Track-v1 with restoring
forces: (a) still water, random reachable trajectories, realistic sensor noise; (b) the same
with a random current of up to 0.2 m/s; (c) the thesis maneuver (ideal sensors, no current), as
``benchmarks/residual_comparison.py``. Each controller's mean RMS position error is drawn
against its mean energy (thrusters plus joints) per 16 s episode, one panel per condition, with
the Pareto front (no other controller both more accurate and cheaper). Writes
``frontier.md``, ``frontier.json`` and ``frontier.png`` to ``--out`` and, with ``--page``,
the page's block between the frontier markers. The default stationkeeping gains of
``ReferencePolicy`` were chosen by running this sweep on validation seeds (``--seed 10000``),
by the lowest mean of the three conditions' RMS errors, and so were its mass-centre keeping
gains among :data:`MASS_CENTER_SWEEP`; the manual's table is on held-out seeds.
"""

from __future__ import annotations

import argparse
import json
from collections.abc import Callable, Sequence
from pathlib import Path

import gymnasium as gym
import numpy as np

import usm_gym  # noqa: F401  (registers the environments)
from baselines import Controller, ReferencePolicy
from baselines.evaluation import BENCHMARK_CONDITIONS, evaluate
from baselines.pages import check_block, link, rewrite_block
from baselines.policies import (
    DAMPED_ARM,
    FUSED_FIX_WEIGHT,
    HYDRO_CLIK_GAIN,
    MASS_CENTER_DEFAULTS,
    NAMED_POLICIES,
    QUASI_STATIC_ARM,
    REACH_GAIN,
    SOFT_MASS_CENTER,
    SOFT_STATION,
    STATION_DEFAULTS,
)

CONDITIONS = BENCHMARK_CONDITIONS
STATION_SWEEP = (
    (25.0, 50.0, 15.0, 0.0),
    (50.0, 100.0, 25.0, 0.0),
    (100.0, 200.0, 35.0, 0.0),
    (200.0, 400.0, 50.0, 0.0),
    (50.0, 100.0, 40.0, 5.0),
    (100.0, 200.0, 60.0, 15.0),
    (200.0, 400.0, 100.0, 40.0),
    (200.0, 400.0, 150.0, 60.0),
    (100.0, 200.0, 100.0, 30.0),
    (200.0, 400.0, 200.0, 80.0),
    (300.0, 600.0, 200.0, 100.0),
)
"""(K_p, K_o, K_d, K_i) of the stabilised GJM arm with stationkeeping thrusters. Each K_i keeps
the loop m s^3 + K_d s^2 + K_p s + K_i stable for the robot and its added mass (about 160 kg):
K_d K_p / m > K_i."""
CLIK_SWEEP = (5.0, 8.0)
"""Higher CLIK gains K [1/s] tried with two of the gain sets: with the thrusters holding the
base the hydrostatic pendulum that limits K (``benchmarks/stability.py``) is held down."""
CLIK_SETS = ((50.0, 100.0, 40.0, 5.0), (100.0, 200.0, 100.0, 30.0))
HYDRO = "hydro"
"""Label suffix of the controllers with the hydrodynamic GJM (``gjm="hydrodynamic"``) at
K = :data:`baselines.policies.HYDRO_CLIK_GAIN`: the whole stationkeeping sweep again."""
DAMPED = "damped"
"""Label suffix of the stationkeeping sweep on the arm of ``stable-hydro-damped``
(:data:`baselines.policies.DAMPED_ARM`: end-effector velocity damping)."""
THRUST_SHARES = (0.25, 0.5, 0.75)
"""Shares c of the default stationkeeping (:data:`baselines.policies.STATION_DEFAULTS`): every
gain and the restoring-force compensation times c, so c times its thrust (before saturation),
on the arm of ``stable-no-thrusters`` (K = 3) and of ``stable-hydro-no-thrusters``: a constant
blend of the arm without thrusters and the stationkeeping, the classical counterpart of the
residual agents' learned gate (``residual_space="gate"``)."""
LADDER_GATES = (0.5, 1.25, 1.5, 1.75)
"""Constant gates g of the ladder no thrust -> ``stable-hydro-soft-station`` -> the default
stationkeeping on the arm of ``stable-hydro-no-thrusters`` (``gate_policy`` a list): g <= 1 the
soft gains and the restoring compensation times g, g = 1 + t the gains (1 - t) soft + t default
with the restoring forces compensated; the classical counterparts of a ladder agent held at one
g (g = 1 and 2 are in the hydrodynamic sweep already)."""
MASS_CENTER_SWEEP = (
    (100.0, 40.0, 5.0, 0.0),
    (25.0, 40.0, 5.0, 10.0),
    (50.0, 40.0, 5.0, 10.0),
    (50.0, 100.0, 5.0, 30.0),
    (100.0, 100.0, 5.0, 30.0),
    (50.0, 100.0, 5.0, 60.0),
    (100.0, 40.0, 5.0, 60.0),
    (50.0, 100.0, 5.0, 100.0),
    (100.0, 40.0, 5.0, 100.0),
    (50.0, 100.0, 5.0, 200.0),
    (100.0, 100.0, 5.0, 200.0),
)
"""(K_p, K_d, K_i, K_w) of mass-centre keeping (``thrusters="mass_center"``) on the damped arm,
integral limit :data:`~baselines.policies.MASS_CENTER_DEFAULTS`'s."""
MASS_CENTER_GATES = (0.25, 0.5, 0.75, 1.5)
"""Constant gates g of the ladder no thrust -> soft mass-centre keeping
(:data:`~baselines.policies.SOFT_MASS_CENTER`) -> the default one, on the damped arm
(``stable-hydro-damped-soft-mass-center`` -> ``stable-hydro-damped-mass-center``, the ladder
of the SAC agent shipped before) and on the quasi-static arm
(``stable-hydro-quasi-static-soft-mass-center`` -> ``stable-hydro-quasi-static-mass-center``,
the ladder of the ARS agent shipped before), and on the quasi-static arm with the reach push
(``stable-hydro-quasi-static-soft-mass-center-reach`` ->
``stable-hydro-quasi-static-mass-center-reach``, the ladder of the ARS agent shipped before),
and the same on the fused end-effector fix (:data:`FUSED`, the ladder of the shipped ARS agent,
``agents.residual.RESIDUAL_DEFAULTS``): g <= 1 the soft gains (and K_r) times g, g = 1 + t the
gains (1 - t) soft + t default (mass-centre keeping is linear in its gains, its states are
not); g = 1 and 2 are named controllers already."""
REACH_SWEEP = (500.0, 1000.0, 2000.0)
"""Reach-push gains K_r [N/m] (``center_reach_kp``, :class:`baselines.MassCenterKeeping`; its
end-effector estimate's time constant the default 1 s) tried on the soft
(:data:`~baselines.policies.SOFT_MASS_CENTER`) and the default mass-centre keeping gains, on
both arms of :data:`MASS_CENTER_ARMS`."""
FUSED = f"fused {FUSED_FIX_WEIGHT:g}"
"""Label suffix of mass-centre keeping on an arm whose end-effector fix is fused with the
base's (``fix_weight`` :data:`~baselines.policies.FUSED_FIX_WEIGHT`): the soft and the default
gains, with and without each reach push of :data:`REACH_SWEEP`, on both arms of
:data:`MASS_CENTER_ARMS`. The thesis maneuver has ideal sensors, where the fused fix is the
measured one."""
MASS_CENTER = "mass-center"
"""Label prefix of the mass-centre keeping sweep."""
QUASI_STATIC = "quasi-static"
"""Label suffix of mass-centre keeping on the arm of ``stable-hydro-quasi-static``
(:data:`baselines.policies.QUASI_STATIC_ARM`)."""
MASS_CENTER_ARMS = {DAMPED: DAMPED_ARM, QUASI_STATIC: QUASI_STATIC_ARM}
"""The arms of the mass-centre keeping entries, by label suffix."""
BLOCK_START = "<!-- frontier:start (written by benchmarks/frontier.py --page) -->"
BLOCK_END = "<!-- frontier:end -->"


def controllers() -> dict[str, Callable[[gym.Env], Controller]]:
    """Every named classical controller and the stationkeeping sweep, by label."""
    entries = {name: named.make for name, named in NAMED_POLICIES.items()}
    for kp, ko, kd, ki in STATION_SWEEP:
        label = f"stable-station kp {kp:g} ko {ko:g} kd {kd:g} ki {ki:g}"
        entries[label] = _station(kp, ko, kd, ki)
    for gain in CLIK_SWEEP:
        for kp, ko, kd, ki in CLIK_SETS:
            label = f"stable-station kp {kp:g} ko {ko:g} kd {kd:g} ki {ki:g} K {gain:g}"
            entries[label] = _station(kp, ko, kd, ki, gain)
    hydro = {"position_gain": HYDRO_CLIK_GAIN, "gjm": "hydrodynamic"}
    suffix = f"K {HYDRO_CLIK_GAIN:g} {HYDRO}"
    for kp, ko, kd, ki in STATION_SWEEP:
        label = f"stable-station kp {kp:g} ko {ko:g} kd {kd:g} ki {ki:g} {suffix}"
        entries[label] = _station(kp, ko, kd, ki, **hydro)
    d = STATION_DEFAULTS
    for c in THRUST_SHARES:
        kp, ko, kd, ki = c * d.kp, c * d.ko, c * d.kd, c * d.ki
        label = f"stable-station kp {kp:g} ko {ko:g} kd {kd:g} ki {ki:g} c {c:g}"
        entries[label] = _station(kp, ko, kd, ki, restoring=c)
        entries[f"{label} {suffix}"] = _station(
            kp, ko, kd, ki, restoring=c, **hydro
        )
    for g in LADDER_GATES:
        kp, ko, kd, ki, c = ladder_gains(g)
        entries[ladder_label(g)] = _station(kp, ko, kd, ki, restoring=c, **hydro)
    for kp, ko, kd, ki in STATION_SWEEP:
        label = f"stable-station kp {kp:g} ko {ko:g} kd {kd:g} ki {ki:g} {DAMPED}"
        entries[label] = _station(kp, ko, kd, ki, **DAMPED_ARM)
    gates = [mass_center_ladder_gains(g) for g in MASS_CENTER_GATES]
    for arm, sweep in ((DAMPED, (*MASS_CENTER_SWEEP, *gates)), (QUASI_STATIC, gates)):
        for kp, kd, ki, kw in sweep:
            entries[mass_center_label(kp, kd, ki, kw, arm)] = _mass_center(kp, kd, ki, kw, arm)
    for arm in MASS_CENTER_ARMS:
        for gains in map(mass_center_ladder_gains, (1.0, 2.0)):  # the soft and default gains
            for reach in REACH_SWEEP:
                entries[mass_center_label(*gains, arm, reach)] = _mass_center(*gains, arm, reach)
    for g in MASS_CENTER_GATES:
        gains, reach = mass_center_ladder_gains(g), REACH_GAIN * min(g, 1.0)
        label = mass_center_label(*gains, QUASI_STATIC, reach)
        entries[label] = _mass_center(*gains, QUASI_STATIC, reach)
        entries[f"{label} {FUSED}"] = _mass_center(*gains, QUASI_STATIC, reach, FUSED_FIX_WEIGHT)
    for arm in MASS_CENTER_ARMS:
        for gains in map(mass_center_ladder_gains, (1.0, 2.0)):
            for reach in (0.0, *REACH_SWEEP):
                label = f"{mass_center_label(*gains, arm, reach)} {FUSED}"
                entries[label] = _mass_center(*gains, arm, reach, FUSED_FIX_WEIGHT)
    return entries


def mass_center_label(
    kp: float, kd: float, ki: float, kw: float, arm: str = DAMPED, reach: float = 0.0
) -> str:
    """The frontier's label of mass-centre keeping with these gains (and reach push ``reach``
    [N/m], none at 0) on ``arm`` (a key of :data:`MASS_CENTER_ARMS`)."""
    push = f" reach {reach:g}" if reach else ""
    return f"{MASS_CENTER} kp {kp:g} kd {kd:g} ki {ki:g} kw {kw:g}{push} {arm}"


def mass_center_ladder_gains(gate: float) -> tuple[float, float, float, float]:
    """(K_p, K_d, K_i, K_w) of the mass-centre ladder held at ``gate`` (0-2)."""
    soft = [SOFT_MASS_CENTER[f"center_{k}"] for k in ("kp", "kd", "ki", "rate_kd")]
    d = MASS_CENTER_DEFAULTS
    return _ladder(gate, soft, [d.kp, d.kd, d.ki, d.rate_kd])


def same_controllers(entries: dict[str, Callable[[gym.Env], Controller]]) -> dict[str, str]:
    """Each label mapped to the first label whose controller is the same (equal parts, design
    model and GJM): the named controllers and the sweeps overlap (``stable-station`` is the
    sweep's K = 8 default, ``stable-hydro-soft-station`` its softest hydrodynamic point), and one
    evaluation serves them all."""
    env = gym.make("usm_gym/Track-v1")
    first: dict[tuple, str] = {}
    same = {}
    for label, make in entries.items():
        same[label] = first.setdefault(make(env).parts, label)
    env.close()
    return same


def ladder_label(gate: float) -> str:
    """The frontier's label of the ladder held at ``gate`` (:func:`ladder_gains`)."""
    kp, ko, kd, ki, c = ladder_gains(gate)
    share = f" c {c:g}" if c < 1.0 else ""
    return (f"stable-station kp {kp:g} ko {ko:g} kd {kd:g} ki {ki:g}{share} "
            f"K {HYDRO_CLIK_GAIN:g} {HYDRO}")


def ladder_gains(gate: float) -> tuple[float, float, float, float, float]:
    """(K_p, K_o, K_d, K_i, restoring share) of the ladder held at ``gate`` (0-2)."""
    soft = [SOFT_STATION[f"station_{k}"] for k in ("kp", "ko", "kd", "ki")]
    stiff = [STATION_DEFAULTS.kp, STATION_DEFAULTS.ko, STATION_DEFAULTS.kd, STATION_DEFAULTS.ki]
    return (*_ladder(gate, soft, stiff), float(min(gate, 1.0)))


def _ladder(gate: float, soft: Sequence[float], stiff: Sequence[float]) -> tuple[float, ...]:
    """Gains of a ladder no thrust -> ``soft`` -> ``stiff`` held at ``gate`` (0-2): g <= 1 the
    soft gains times g, g = 1 + t the gains (1 - t) soft + t stiff."""
    soft, stiff = np.asarray(soft, dtype=float), np.asarray(stiff, dtype=float)
    gains = gate * soft if gate <= 1.0 else soft + (gate - 1.0) * (stiff - soft)
    return tuple(float(value) for value in gains)


def _station(
    kp: float, ko: float, kd: float, ki: float, position_gain: float = 3.0,
    restoring: float = 1.0, gjm: str = "rigid", **arm: float,
) -> Callable[[gym.Env], Controller]:
    def make(env: gym.Env) -> Controller:
        return ReferencePolicy(
            env,
            **{"stabilize": True, **arm},
            position_gain=position_gain,
            thrusters="stationkeeping",
            station_kp=kp,
            station_ko=ko,
            station_kd=kd,
            station_ki=ki,
            station_integral_limit=0.5,
            station_restoring=restoring,
            gjm=gjm,
        )

    return make


def evaluate_condition(
    factory: Callable[[gym.Env], Controller],
    kwargs: dict,
    episodes: int,
    seed: int,
    episode_seconds: float | None = None,
) -> dict[str, float]:
    """Mean RMS error [m], thruster, joint and total energy [J] over seeded episodes."""
    return condition_row(episode_metrics(factory, kwargs, episodes, seed, episode_seconds))


def episode_metrics(
    factory: Callable[[gym.Env], Controller],
    kwargs: dict,
    episodes: int,
    seed: int,
    episode_seconds: float | None = None,
    wrapper: Callable[[gym.Env], gym.Env] | None = None,
) -> list[dict]:
    """:func:`baselines.evaluation.tracking_metrics` of each seeded episode (seeds ``seed``,
    ``seed + 1``, ...; :func:`baselines.evaluation.evaluate`) of the controller ``factory``
    builds on Track-v1 with ``kwargs`` (``wrapper``, if given, wraps the env the episodes run
    on; the controller is built on the plain one)."""
    extra = {} if episode_seconds is None else {"episode_seconds": episode_seconds}
    env = gym.make("usm_gym/Track-v1", **kwargs, **extra)
    policy = factory(env)
    run_env = env if wrapper is None else wrapper(env)
    metrics = evaluate(policy, run_env, episodes, seed)["episodes"]
    run_env.close()
    return metrics


def condition_row(metrics: Sequence[dict]) -> dict[str, float]:
    """The frontier's row of a condition from per-episode :func:`tracking_metrics`: mean RMS
    error [m], mean thruster, joint and total energy [J], and the number of episodes."""
    thrusters = float(np.mean([m["thruster_energy"] for m in metrics]))
    joints = float(np.mean([m["joint_energy"] for m in metrics]))
    return {
        "rms_position_error_m": float(np.mean([m["rms_position_error_m"] for m in metrics])),
        "thruster_energy": thrusters,
        "joint_energy": joints,
        "energy": thrusters + joints,
        "episodes": len(metrics),
    }


def _mass_center(
    kp: float, kd: float, ki: float, kw: float, arm: str = DAMPED, reach: float = 0.0,
    fix_weight: float = 1.0,
) -> Callable[[gym.Env], Controller]:
    def make(env: gym.Env) -> Controller:
        return ReferencePolicy(
            env, **MASS_CENTER_ARMS[arm], thrusters="mass_center", center_kp=kp, center_kd=kd,
            center_ki=ki, center_rate_kd=kw,
            center_integral_limit=MASS_CENTER_DEFAULTS.integral_limit, center_reach_kp=reach,
            fix_weight=fix_weight,
        )

    return make


def pareto_front(points: Sequence[tuple[float, float]]) -> list[int]:
    """Indices of the points (error, energy) that no other point dominates (both no larger,
    one smaller), in order of increasing energy."""
    front = []
    for i, (error, energy) in enumerate(points):
        dominated = any(
            e <= error and j <= energy and (e < error or j < energy)
            for k, (e, j) in enumerate(points)
            if k != i
        )
        if not dominated:
            front.append(i)
    return sorted(front, key=lambda i: points[i][1])


def select_defaults(
    results: dict[str, dict[str, dict]], candidates: Sequence[str] | None = None
) -> str | None:
    """Of ``candidates`` (labels; by default the swept stationkeeping gains), the one with the
    lowest mean of the conditions' RMS errors among those whose mean energy is at most the
    thesis controller's (``reference``): the rule that chose ``ReferencePolicy``'s defaults on
    validation seeds. None without the reference."""
    rows = next(iter(results.values()))
    if candidates is None:
        candidates = [label for label in rows
                      if label not in NAMED_POLICIES and label.startswith("stable-station")]
    labels = [label for label in candidates if label in rows]
    if "reference" not in rows or not labels:
        return None

    def mean(label: str, key: str) -> float:
        return float(np.mean([rows[label][key] for rows in results.values()]))

    budget = mean("reference", "energy")
    affordable = [label for label in labels if mean(label, "energy") <= budget]
    return min(affordable, key=lambda label: mean(label, "rms_position_error_m"), default=None)


def table(
    results: dict[str, dict[str, dict]], agents: Sequence[str] = (), front_only: bool = False
) -> str:
    """Markdown: a row per controller, RMS error [cm] and energy [J] per condition; the
    controllers on a condition's Pareto front (of the classical controllers alone) are marked.
    ``agents`` (labels of learned policies, in bold) come first and stay off the front; with
    ``front_only`` the other rows are those on some condition's front."""
    labels = [label for label in next(iter(results.values())) if label not in agents]
    fronts = {}
    for key, rows in results.items():
        points = [(rows[label]["rms_position_error_m"], rows[label]["energy"]) for label in labels]
        fronts[key] = {labels[i] for i in pareto_front(points)}
    if front_only:
        labels = [label for label in labels if any(label in f for f in fronts.values())]
    header = ["policy" if agents else "controller"]
    header += [f"({key}) {CONDITIONS[key][0]}" for key in results]
    lines = ["| " + " | ".join(header) + " |", "|" + " --- |" * len(header)]
    for label in [*agents, *labels]:
        cells = [f"**{label}**" if label in agents else f"`{label}`"]
        for key, rows in results.items():
            row = rows[label]
            mark = " *" if label in fronts[key] else ""
            cells.append(f"{row['rms_position_error_m'] * 100:.2f} cm, {row['energy']:.0f} J{mark}")
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def figure(
    results: dict[str, dict[str, dict]], path: Path, agents: Sequence[str] = ()
) -> None:
    """RMS error against energy per condition, the classical Pareto front joined, named
    controllers labelled; the ``agents`` (labels of learned policies) as stars, outside the
    front."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.ticker import LogLocator, NullFormatter, ScalarFormatter

    figure_, axes = plt.subplots(1, len(results), figsize=(5.2 * len(results), 4.6))
    for axis, (key, rows) in zip(np.atleast_1d(axes), results.items(), strict=True):
        labels = [label for label in rows if label not in agents]
        points = [
            (rows[label]["rms_position_error_m"] * 100, rows[label]["energy"]) for label in labels
        ]
        errors, energies = zip(*points, strict=True)
        swept = [i for i, label in enumerate(labels) if label not in NAMED_POLICIES]
        named = [i for i, label in enumerate(labels) if label in NAMED_POLICIES]
        for hydro, colour, name in ((False, "0.6", "stable-station, gain sweep"),
                                    (True, "C2", "the same, hydrodynamic GJM")):
            chosen = [i for i in swept if labels[i].endswith(HYDRO) == hydro]
            axis.scatter([energies[i] for i in chosen], [errors[i] for i in chosen], c=colour,
                         s=18, alpha=0.7, label=name)
        axis.scatter([energies[i] for i in named], [errors[i] for i in named], c="C0", s=30)
        for i in named:
            axis.annotate(labels[i], (energies[i], errors[i]), fontsize=7,
                          xytext=(4, 3), textcoords="offset points")
        front = pareto_front(points)
        axis.plot([energies[i] for i in front], [errors[i] for i in front], "C3-", lw=1.2,
                  label="Pareto front")
        for number, label in enumerate(label for label in agents if label in rows):
            energy, error = rows[label]["energy"], rows[label]["rms_position_error_m"] * 100
            axis.scatter([energy], [error], marker="*", s=140, c=f"C{number + 1}", zorder=3,
                         label=label)
        axis.set(xscale="log", yscale="log", xlabel="energy per episode [J] (thrusters + joints)",
                 ylabel="mean RMS position error [cm]", title=f"({key}) {CONDITIONS[key][0]}")
        axis.grid(True, which="both", alpha=0.3)
        for ticks in (axis.xaxis, axis.yaxis):
            ticks.set_major_locator(LogLocator(base=10, subs=(1.0, 2.0, 5.0)))
            ticks.set_major_formatter(ScalarFormatter())
            ticks.set_minor_formatter(NullFormatter())
    handles, names = np.atleast_1d(axes)[0].get_legend_handles_labels()
    figure_.legend(handles, names, loc="lower center", ncol=min(len(handles), 5), fontsize=8,
                   frameon=False)
    figure_.tight_layout(rect=(0, 0.05, 1, 1))
    figure_.savefig(path, dpi=110)
    plt.close(figure_)


def _saved_results(path: Path, args: argparse.Namespace) -> dict[str, dict[str, dict]]:
    """The results of the record ``path`` (for ``--add``), refused unless it exists and ran on
    the seeds, episodes and episode length asked for."""
    if not path.is_file():
        raise SystemExit(f"--add: {path} does not exist; run without --add first")
    record = json.loads(path.read_text())
    asked = {"seed": args.seed, "episodes": args.episodes, "episode_seconds": args.episode_seconds}
    saved = {key: record.get(key) for key in asked}
    if saved != asked:
        raise SystemExit(f"--add: {path} ran with {saved}, not {asked}")
    return record["results"]


def main(argv: Sequence[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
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
    results: dict[str, dict[str, dict]] = {key: {} for key in CONDITIONS}
    if args.add:
        results = _saved_results(Path(args.out) / "frontier.json", args)
    same = same_controllers(entries)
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
              "episode_seconds": args.episode_seconds, "results": results}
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
