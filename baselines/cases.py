"""The thesis's simulation cases 0-8 (chapter 4) as a reproducible benchmark.

Each case is a controller setting on the Track environment following the thesis maneuver
(:func:`usm_gym.trajectories.thesis_maneuver`: from rest at the twitch configuration, end-effector
back-left-up by 0.566 m summed over the axes, motion from t = 1 s to t = 7 s). Cases 0-4 use the
model without restoring forces and last 8 s; cases 5-8 use the full model and last 16 s. The
water (:mod:`usm_gym.water`: MuJoCo's fluid model plus implicit added mass) stands in for
Vortex's. Beyond the thesis: "7-stable" and "8-stable" add the base-rate damping task,
"1-hydro", "5-hydro" and "7-hydro" use the hydrodynamic GJM (zero momentum of the robot plus
the water it entrains), "8-station" has the stabilised arm with the thrusters holding the
base (stationkeeping) instead of damping its attitude, and "7-stable-hydro" is Case 7 with both
the base-rate task and the hydrodynamic GJM, at the higher CLIK gain that GJM tolerates (the
named ``stable-hydro-no-thrusters`` controller).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Iterable

import numpy as np

from baselines.evaluation import Rollout, rollout, tracking_metrics
from baselines.policies import (
    DAMPED_ARM,
    DAMPED_VELOCITY_GAIN,
    HYDRO_CLIK_GAIN,
    QUASI_STATIC_WEIGHT,
    STATION_CLIK_GAIN,
    ReferencePolicy,
    TraditionalPolicy,
)
from usm_gym import trajectories
from usm_gym.envs import TrackEnv

THESIS_AXIS_PEAK_SPEED = trajectories.thesis_maneuver().peak_speed / np.sqrt(3)
"""Largest speed of each axis of the thesis maneuver [m/s] (3.8 cm/s)."""

SLOW_SIZE_SCALE = 0.01 / THESIS_AXIS_PEAK_SPEED
"""Case 4's slow maneuver: the same 6 s motion, scaled to at most 1 cm/s on each axis."""


@dataclasses.dataclass(frozen=True)
class Case:
    """One simulation case of the thesis.

    Attributes:
        key: "0" to "8", "4-slow" and "4-fast"; "7-stable", "8-stable" (the same settings with
            ``ReferencePolicy(stabilize=True)``) and "1-hydro", "5-hydro", "7-hydro" (with
            ``gjm="hydrodynamic"``), "8-station", "7-stable-hydro", "7-damped",
            "7-quasi-static" and "8-mass-center" go beyond the thesis.
        title: what the case tests.
        policy: "traditional" (Case 0) or "reference" (the GJM controller).
        feedback: "none", "velocity" or "position".
        hydrostatics: the full model (True) or the one without restoring forces.
        seconds: horizon [s].
        attitude_damping: thruster damping toward the predicted equilibrium after t = 7 s.
        speed_scale, size_scale: the maneuver's time compression and size (Case 4).
        stabilize: the arm also damps the base's rotation (not in the thesis).
        stationkeeping: the thrusters hold the base at its start pose instead of damping its
            attitude (``ReferencePolicy(thrusters="stationkeeping")``, not in the thesis).
        mass_center: the thrusters hold the robot's momentum centre instead
            (``ReferencePolicy(thrusters="mass_center")``, not in the thesis).
        position_gain: the CLIK gain K [1/s] (the thesis's 3).
        gjm: "rigid" (the thesis's GJM) or "hydrodynamic" (:data:`~baselines.policies.GJM_MODELS`).
        velocity_gain: D of the end-effector velocity damping added to CLIK (0 in the thesis).
        stabilize_gain: the base-rate task's k [1/s] when ``stabilize``.
        quasi_static_weight: b of the quasi-static secondary task (0 in the thesis).
        metric: the :func:`~baselines.evaluation.tracking_metrics` key the thesis reports.
        thesis_value: the thesis's value of ``metric`` (SI units), or None if only described.
        thesis_text: the thesis's result in words.
    """

    key: str
    title: str
    policy: str
    feedback: str
    hydrostatics: bool
    seconds: float
    metric: str
    thesis_value: float | None
    thesis_text: str
    attitude_damping: bool = False
    speed_scale: float = 1.0
    size_scale: float = 1.0
    stabilize: bool = False
    gjm: str = "rigid"
    stationkeeping: bool = False
    mass_center: bool = False
    position_gain: float = 3.0
    velocity_gain: float = 0.0
    stabilize_gain: float = 1.0
    quasi_static_weight: float = 0.0

    @property
    def setting(self) -> str:
        """A one-line description of the controller and model."""
        model = "with restoring forces" if self.hydrostatics else "no restoring forces"
        if self.policy == "traditional":
            control = "stationkeeping + fixed-base IK"
        else:
            control = {
                "none": "GJM open loop",
                "velocity": "GJM + velocity feedback",
                "position": "GJM + position feedback",
            }[self.feedback]
        if self.position_gain != 3.0:
            gain = f"position feedback (K = {self.position_gain:g})"
            control = control.replace("position feedback", gain)
        if self.stationkeeping:
            control += " + stationkeeping thrusters"
        elif self.mass_center:
            control += " + mass-centre keeping thrusters"
        elif self.attitude_damping:
            control += " + attitude damping"
        if self.gjm == "hydrodynamic":
            control = control.replace("GJM", "hydrodynamic GJM")
        if self.velocity_gain:
            control += f" + velocity damping (D = {self.velocity_gain:g})"
        if self.quasi_static_weight:
            control += f" + quasi-static secondary task (b = {self.quasi_static_weight:g})"
        if self.stabilize:
            control += " + base-rate damping (stabilize=True"
            control += f", k = {self.stabilize_gain:g})" if self.stabilize_gain != 1.0 else ")"
        return f"{control}, {model}, {self.seconds:g} s"


CASES: tuple[Case, ...] = (
    Case(
        "0",
        "traditional control",
        "traditional",
        "none",
        False,
        8.0,
        "max_thrust",
        5.0,
        "thruster forces within about +-5 N",
    ),
    Case(
        "1",
        "open loop",
        "reference",
        "none",
        False,
        8.0,
        "final_position_error_m",
        0.022,
        "position deviation about 2.2 cm at t = 8 s",
    ),
    Case(
        "2",
        "velocity feedback",
        "reference",
        "velocity",
        False,
        8.0,
        "final_position_error_m",
        0.015,
        "position deviation about 1.5 cm at t = 8 s",
    ),
    Case(
        "3",
        "position feedback",
        "reference",
        "position",
        False,
        8.0,
        "final_position_error_m",
        None,
        "position deviation of millimetres at t = 8 s",
    ),
    Case(
        "4-slow",
        "slow open loop",
        "reference",
        "none",
        False,
        8.0,
        "max_velocity_error_m_s",
        0.012,
        "largest velocity error 1.2 cm/s (slow, at most 1 cm/s commanded)",
        size_scale=SLOW_SIZE_SCALE,
    ),
    Case(
        "4-fast",
        "fast open loop",
        "reference",
        "none",
        False,
        8.0,
        "max_velocity_error_m_s",
        0.071,
        "largest velocity error 7.1 cm/s (fast)",
        speed_scale=3.0,
    ),
    Case(
        "5",
        "open loop",
        "reference",
        "none",
        True,
        16.0,
        "rms_position_error_m",
        0.263,
        "RMS of the position error norm 26.3 cm",
    ),
    Case(
        "6",
        "velocity feedback",
        "reference",
        "velocity",
        True,
        16.0,
        "rms_position_error_m",
        0.133,
        "RMS of the position error norm 13.3 cm",
    ),
    Case(
        "7",
        "position feedback",
        "reference",
        "position",
        True,
        16.0,
        "rms_position_error_m",
        0.011,
        "RMS of the position error norm 1.1 cm",
    ),
    Case(
        "8",
        "position feedback + attitude damping",
        "reference",
        "position",
        True,
        16.0,
        "rms_position_error_m",
        0.004,
        "RMS of the position error norm 0.4 cm",
        attitude_damping=True,
    ),
)


def _variant(case: Case, suffix: str, title: str, **changes) -> Case:
    """The same case with other controller settings (beyond the thesis), keyed
    ``<key>-<suffix>`` and compared with the thesis's value of the original case."""
    return dataclasses.replace(
        case,
        key=f"{case.key}-{suffix}",
        title=f"{case.title}, {title}",
        thesis_text=f"(Case {case.key}) {case.thesis_text}",
        **changes,
    )


CASES += tuple(
    _variant(case, "stable", "stabilised", stabilize=True)
    for case in CASES
    if case.key in ("7", "8")
)
CASES += tuple(
    _variant(case, "hydro", "hydrodynamic GJM", gjm="hydrodynamic")
    for case in CASES
    if case.key in ("1", "5", "7")
)
CASES += tuple(
    _variant(case, "station", "stabilised, the thrusters holding the base", stabilize=True,
             stationkeeping=True, position_gain=STATION_CLIK_GAIN)
    for case in CASES
    if case.key == "8"
)
CASES += tuple(
    _variant(case, "stable-hydro", f"stabilised, hydrodynamic GJM (K = {HYDRO_CLIK_GAIN:g})",
             stabilize=True, gjm="hydrodynamic", position_gain=HYDRO_CLIK_GAIN)
    for case in CASES
    if case.key == "7"
)
DAMPED_VARIANTS = (
    ("7", "damped", f"the arm of stable-hydro-damped (D = {DAMPED_VELOCITY_GAIN:g})", {}),
    ("7", "quasi-static", "the arm of stable-hydro-quasi-static (no thrusters)",
     {"quasi_static_weight": QUASI_STATIC_WEIGHT}),
    ("8", "mass-center", "the arm of stable-hydro-damped, mass-centre keeping thrusters",
     {"mass_center": True}),
)
CASES += tuple(
    _variant(case, suffix, title, **DAMPED_ARM, **changes)
    for key, suffix, title, changes in DAMPED_VARIANTS
    for case in CASES
    if case.key == key
)
CASE_KEYS = tuple(case.key for case in CASES)


def select_cases(spec: str | None) -> tuple[Case, ...]:
    """Cases from a list such as ``"0,3,5-8"`` or ``"4-slow,7"``: a number selects every
    variant of it (so "4" is 4-slow and 4-fast), a key one case; all of them for None.

    Raises:
        ValueError: for an unknown key, a number outside 0-8, a descending range or an empty
            selection, listing the valid keys.
    """
    if spec is None:
        return CASES
    keys: set[str] = set()
    numbers: set[int] = set()
    for part in spec.split(","):
        part = part.strip()
        if part in CASE_KEYS:
            keys.add(part)
            continue
        try:
            if "-" in part:
                low, high = (int(x) for x in part.split("-"))
                if low > high:
                    raise ValueError(f"descending range {part!r} in {spec!r}")
                numbers.update(range(low, high + 1))
            else:
                numbers.add(int(part))
        except ValueError as error:
            if "descending" in str(error):
                raise
            raise ValueError(
                f"bad case list {spec!r}; use keys {list(CASE_KEYS)} and ranges such as 5-8"
            ) from None
    unknown = sorted(n for n in numbers if not 0 <= n <= 8)
    if unknown:
        raise ValueError(f"no case {unknown}; valid cases: {list(CASE_KEYS)}")
    return tuple(
        case for case in CASES if case.key in keys or int(case.key.split("-")[0]) in numbers
    )


def make_environment(
    case: Case,
    hydrodynamics: bool = True,
    render: bool = False,
    trajectory: trajectories.Trajectory | None = None,
    added_mass: bool | None = None,
) -> TrackEnv:
    """The Track environment of a case (fixed side camera when rendering snapshots); the case's
    maneuver unless ``trajectory`` is given; ``added_mass`` as :class:`~usm_gym.envs.TrackEnv`'s
    (None: on with hydrodynamics)."""
    maneuver = trajectories.thesis_maneuver(case.speed_scale, case.size_scale)
    return TrackEnv(
        trajectory=maneuver if trajectory is None else trajectory,
        hydrostatics=case.hydrostatics,
        hydrodynamics=hydrodynamics,
        added_mass=added_mass,
        episode_seconds=case.seconds,
        render_mode="rgb_array" if render else None,
        camera_name="side",
        width=480,
        height=270,
    )


def make_policy(case: Case, env: TrackEnv) -> ReferencePolicy | TraditionalPolicy:
    """The controller of a case."""
    if case.policy == "traditional":
        return TraditionalPolicy(env, feedback=case.feedback)
    thrusters = "stationkeeping" if case.stationkeeping else None
    thrusters = "mass_center" if case.mass_center else thrusters
    return ReferencePolicy(
        env,
        feedback=case.feedback,
        attitude_damping=case.attitude_damping,
        stabilize=case.stabilize,
        gjm=case.gjm,
        thrusters=thrusters,
        position_gain=case.position_gain,
        velocity_gain=case.velocity_gain,
        stabilize_gain=case.stabilize_gain,
        quasi_static_weight=case.quasi_static_weight,
    )


@dataclasses.dataclass(frozen=True)
class CaseResult:
    """A case, its recorded episode and its metrics."""

    case: Case
    record: Rollout
    metrics: dict[str, float]

    @property
    def value(self) -> float:
        """The value of the metric the thesis reports."""
        return self.metrics[self.case.metric]


def run_case(
    case: Case,
    hydrodynamics: bool = True,
    snapshots: bool = False,
    added_mass: bool | None = None,
) -> CaseResult:
    """Simulate one case (seed 0); with ``snapshots``, render frames every 2 s."""
    env = make_environment(case, hydrodynamics, render=snapshots, added_mass=added_mass)
    frame_times = np.arange(0.0, case.seconds + 1e-9, 2.0) if snapshots else ()
    record = rollout(make_policy(case, env), env, seed=0, frame_times=frame_times)
    env.close()
    return CaseResult(case, record, tracking_metrics(record))


def run_cases(
    cases: Iterable[Case],
    hydrodynamics: bool = True,
    snapshots: bool = False,
    progress=None,
    added_mass: bool | None = None,
) -> list[CaseResult]:
    """Run cases in order; ``progress`` wraps the iterable (e.g. ``tqdm``) when given."""
    cases = list(cases)
    iterator = progress(cases) if progress is not None else cases
    return [run_case(case, hydrodynamics, snapshots, added_mass) for case in iterator]


METRIC_UNITS = {
    "max_thrust": ("max thrust", "N", 1.0),
    "final_position_error_m": ("final position error", "cm", 100.0),
    "rms_position_error_m": ("rms position error", "cm", 100.0),
    "max_velocity_error_m_s": ("max velocity error", "cm/s", 100.0),
}
"""How the table shows each case metric: its name, the unit shown and the factor from the
metric's own unit (the key's: metres, metres per second, newtons) to it."""


def results_table(results: Iterable[CaseResult]) -> str:
    """The Markdown table: case, setting, metric, usm-gym value, thesis value, energy."""
    header = (
        "case",
        "setting",
        "metric",
        "usm-gym",
        "thesis (Vortex)",
        "thruster energy [J]",
        "joint energy [J]",
    )
    rows = ["| " + " | ".join(header) + " |", "|" + " --- |" * len(header)]
    for result in results:
        case = result.case
        name, unit, scale = METRIC_UNITS[case.metric]
        thesis = case.thesis_text
        rows.append(
            f"| {case.key} | {case.setting} | {name} [{unit}] | {result.value * scale:.2f} | "
            f"{thesis} | {result.metrics['thruster_energy']:.1f} | "
            f"{result.metrics['joint_energy']:.1f} |"
        )
    return "\n".join(rows)


def results_json(
    results: Iterable[CaseResult], hydrodynamics: bool, added_mass: bool
) -> dict:
    """Every metric of every case, with the case definitions and the thesis values (SI units)."""
    return {
        "hydrodynamics": hydrodynamics,
        "added_mass": added_mass,
        "cases": [
            {
                **dataclasses.asdict(result.case),
                "setting": result.case.setting,
                "value": result.value,
                "metrics": result.metrics,
            }
            for result in results
        ],
    }
