"""The classical frontier's controllers: every named classical controller and the sweeps of
stationkeeping gains (rigid and hydrodynamic GJM, the damped arm, constant thrust shares and
the constant gates of the soft-to-stiff ladder), of mass-centre keeping's gains, the constant
gates of the mass-centre ladders, the reach push's gains and the fused end-effector fix, each
under the label the frontier's table shows (``benchmarks/frontier.py`` runs them)."""

from __future__ import annotations

from collections.abc import Callable, Sequence

import gymnasium as gym
import numpy as np

import usm_gym  # noqa: F401  (registers the environments)
from baselines import Controller, ReferencePolicy, Stationkeeping
from baselines.evaluation import BENCHMARK_CONDITIONS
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
``agents.residual_config.RESIDUAL_DEFAULTS``): g <= 1 the soft gains (and K_r) times g, g = 1 + t
the gains (1 - t) soft + t default (mass-centre keeping is linear in its gains, its states are
not); g = 1 and 2 are named controllers already."""


REACH_SWEEP = (500.0, 1000.0, 2000.0)
"""Reach-push gains K_r [N/m] (``reach_kp``, :class:`baselines.MassCenterKeeping`; its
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
    soft = [getattr(SOFT_MASS_CENTER, k) for k in ("kp", "kd", "ki", "rate_kd")]
    d = MASS_CENTER_DEFAULTS
    return _ladder(gate, soft, [d.kp, d.kd, d.ki, d.rate_kd])


def controller_settings(entries: dict[str, Callable[[gym.Env], Controller]]) -> dict[str, str]:
    """Each label's controller as text, the repr of its parts (equal parts, design model and
    GJM: the same controller): what a saved result was run with, so that a result whose
    controller has changed since is not taken for the current one's."""
    env = gym.make("usm_gym/Track-v1")
    settings = {label: repr(make(env).parts) for label, make in entries.items()}
    env.close()
    return settings


def same_controllers(settings: dict[str, str]) -> dict[str, str]:
    """Each label of :func:`controller_settings` mapped to the first label whose controller is
    the same: the named controllers and the sweeps overlap (``stable-station`` is the sweep's
    K = 8 default, ``stable-hydro-soft-station`` its softest hydrodynamic point), and one
    evaluation serves them all."""
    first: dict[str, str] = {}
    return {label: first.setdefault(text, label) for label, text in settings.items()}


def ladder_label(gate: float) -> str:
    """The frontier's label of the ladder held at ``gate`` (:func:`ladder_gains`)."""
    kp, ko, kd, ki, c = ladder_gains(gate)
    share = f" c {c:g}" if c < 1.0 else ""
    return (f"stable-station kp {kp:g} ko {ko:g} kd {kd:g} ki {ki:g}{share} "
            f"K {HYDRO_CLIK_GAIN:g} {HYDRO}")


def ladder_gains(gate: float) -> tuple[float, float, float, float, float]:
    """(K_p, K_o, K_d, K_i, restoring share) of the ladder held at ``gate`` (0-2)."""
    soft = [getattr(SOFT_STATION, k) for k in ("kp", "ko", "kd", "ki")]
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
            thrusters=Stationkeeping(kp, ko, kd, ki, integral_limit=0.5, restoring=restoring),
            gjm=gjm,
        )

    return make


def _mass_center(
    kp: float, kd: float, ki: float, kw: float, arm: str = DAMPED, reach: float = 0.0,
    fix_weight: float = 1.0,
) -> Callable[[gym.Env], Controller]:
    def make(env: gym.Env) -> Controller:
        return ReferencePolicy(
            env, **MASS_CENTER_ARMS[arm], fix_weight=fix_weight,
            thrusters=MASS_CENTER_DEFAULTS._replace(kp=kp, kd=kd, ki=ki, rate_kd=kw,
                                                    reach_kp=reach),
        )

    return make
