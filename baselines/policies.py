"""The thesis's controllers as presets of :class:`~baselines.controller.Controller` (chapter 3).

Both act from the observation alone (plus internal state such as the attitude-damping switch),
through the same action space an RL agent uses, and follow Stable-Baselines3's
``predict(obs, state=None, episode_start=None, deterministic=True) -> (action, state)`` for
single and batched observations.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any, NamedTuple

import gymnasium as gym

from baselines.controller import Controller, ThrusterPart
from baselines.controller_kernels import SOLVERS
from baselines.estimators import DEFAULT_ESTIMATOR, EndEffectorFix
from baselines.joints import (
    DEFAULT_JOINTS,
    BaseRateTask,
    EndEffectorTask,
    JointCentering,
    JointLimitKeeping,
    JointPart,
    JointSolver,
    gain,
)
from baselines.thrusters import AttitudeDamping, MassCenterKeeping, NoThrusters, Stationkeeping
from usm_gym.validation import as_bool, as_choice, refuse_unknown_kwargs

STATION_CLIK_GAIN = 8.0
"""The CLIK gain K [1/s] of the named "stable-station" controller, chosen with
:data:`STATION_DEFAULTS` (how: ``docs/experiments/controller-gains.md``)."""
STATION_DEFAULTS = Stationkeeping(100.0, 200.0, 100.0, 30.0, 0.5)
"""ReferencePolicy's stationkeeping gains (thrusters="stationkeeping"), chosen by the sweep
of ``benchmarks/frontier.py`` on validation seeds (``docs/experiments/controller-gains.md``)."""

MASS_CENTER_DEFAULTS = MassCenterKeeping(100.0, 100.0, 5.0, 0.5, 200.0)
"""ReferencePolicy's mass-centre keeping gains (thrusters="mass_center"), chosen by
``benchmarks/frontier.py``'s ``MASS_CENTER_SWEEP`` on validation seeds, the rule of
:data:`STATION_DEFAULTS` (``docs/experiments/controller-gains.md``)."""

SOFT_MASS_CENTER = MASS_CENTER_DEFAULTS._replace(rate_kd=30.0)
"""Soft mass-centre keeping (K_p 100, K_d 100, K_i 5, K_w 30), a point of the frontier's
sweep and the first rung of the residual env's default ladder
(``docs/experiments/controller-gains.md``)."""

HOLD_ATTITUDE_GAIN = 100.0
HOLD_INTEGRAL_LIMIT = 5.0
HOLD_CENTERING_GAIN = 1.0
HOLD_WATER_LEAK = 0.01
HOLD_LIMIT_MARGIN = 0.02
"""The hold of the named "...-hold" controller: mass-centre keeping's attitude hold K_o [N m]
(``MassCenterKeeping.ko``), its integral's clamp [m s] (``integral_limit``, 0.5 by default,
which a 0.2 m/s current along the axis outgrows), the joint-centering task's k [1/s]
(``centering_gain``), the water share's leak [1/s] (``water_leak``) and the margin of the
joint limits the solver keeps (``limit_margin``, a fraction of each range), chosen by
``benchmarks/endurance.py`` on validation seeds (``docs/experiments/endurance.md``)."""

REACH_GAIN = 500.0
"""K_r [N/m] of the reach push (``MassCenterKeeping.reach_kp``) of the named "...-reach"
controllers, chosen by ``benchmarks/frontier.py``'s ``REACH_SWEEP`` on validation seeds
(``docs/experiments/controller-gains.md``)."""
STIFF_REACH_GAIN = 2000.0
"""K_r [N/m] of the named "stable-hydro-damped-mass-center-stiff-reach": the largest push of
``REACH_SWEEP``, with which mass-centre keeping on the damped arm is the frontier's most
accurate classical controller on a mismatched plant (``docs/frontier/``), the base of the
residual agent ``track-mismatch``."""

SOFT_STATION = STATION_DEFAULTS._replace(kp=25.0, ko=50.0, kd=15.0, ki=0.0)
"""The softest stationkeeping gains of the frontier's sweep (``benchmarks/frontier.py``;
``docs/experiments/controller-gains.md``)."""

HYDRO_CLIK_GAIN = 6.0
"""The CLIK gain K [1/s] of the named "stable-hydro-no-thrusters" controller (the
hydrodynamic GJM, the base-rate task, no thrusters), chosen on validation seeds
(``docs/experiments/controller-gains.md``)."""

DAMPED_VELOCITY_GAIN = 8.0
DAMPED_BASE_RATE_GAIN = 0.15
"""D (``velocity_gain``, :data:`DAMPED_VELOCITY_GAIN`) and the base-rate task's k
(``stabilize_gain`` [1/s]) of the named "stable-hydro-damped" controller: the arm of
"stable-hydro-no-thrusters" with the measured end-effector velocity's error added to CLIK,
chosen by ``python benchmarks/velocity_damping.py`` and ``benchmarks/stability.py``
(``docs/stability/velocity_damping.md``, ``docs/experiments/controller-gains.md``)."""

QUASI_STATIC_WEIGHT = 0.3
"""b of the quasi-static secondary task (:func:`baselines.ik.quasi_static_correction`) of the
named "stable-hydro-quasi-static" controller, chosen by ``python benchmarks/stability.py
--random 100`` (``docs/experiments/controller-gains.md``)."""

IK_METHODS = SOLVERS
"""The ``ik`` methods (:mod:`baselines.ik`'s solvers)."""


_TASK, _SOLVER, _BASE_RATE = EndEffectorTask(), JointSolver(), BaseRateTask()
_CASE_0 = Stationkeeping()
"""The parts' own defaults, which the presets' flat kwargs take (declared once, there)."""


class ReferencePolicy(Controller):
    """The thesis's full controller: GJM inverse kinematics with feedback and attitude damping.

    Each step: the generalized Jacobian J*(q, ^IR_0) (eq. 3.1-3.12) of the observed configuration;
    a task velocity from the reference with ``feedback`` ("none", "velocity": eq. 3.27,
    "position": CLIK eq. 3.29 with K = ``position_gain`` I); joint rates from ``ik`` (default
    weighted damped least squares with adaptive damping and joint-limit weights, eq. 3.43-3.45,
    3.52-3.54). With ``attitude_damping``, once the reference has ended (phase 1, t = 7 s for the
    thesis maneuver) the thrusters drive the base toward its predicted hydrostatic equilibrium
    (eq. 3.24) with the quaternion PD of eq. 3.33, through B(q) allocation (eq. 3.60). As parts:
    ``JointPart(EndEffectorTask("generalized", ...), BaseRateTask(...) if stabilize,
    JointSolver(ik, ...))`` and the thruster part ``thrusters``, e.g.
    ``ReferencePolicy(env, thrusters=Stationkeeping(kp=100.0, ko=200.0, kd=100.0, ki=30.0))``.

    Args:
        env: a usm-gym environment (wrapped or not).
        feedback: "none", "velocity" or "position".
        ik: one of :data:`IK_METHODS`.
        position_gain: K of the CLIK law [1/s].
        orientation_gain: the same for orientation, 6-DOF tasks [1/s].
        velocity_gain: D, the measured end-effector velocity's error added to CLIK, t_c =
            t_d_dot + K (t_d - t_m) + D (t_d_dot - t_m_dot) (dimensionless; 0 in the thesis).
        quasi_static_weight: b of the quasi-static secondary task (0-1; 0 in the thesis):
            :class:`~baselines.joints.EndEffectorTask`.
        fix_weight: w of the measured end-effector position in the fix the controller acts
            on, fused with the base's fix through forward kinematics (0-1; 1, the measured
            fix alone, in the thesis): :class:`~baselines.estimators.EndEffectorFix`.
        attitude_damping: switch the attitude controller on when the reference ends
            (``thrusters=None``; the thesis's Case 8, gains K_p 100 N m and K_d 20 N m s).
        task_dof: 3 (position) or 6 (pose); the env's task by default.
        epsilon: singular-value threshold of the adaptive damping (eq. 3.43).
        lambda_max: largest damping factor (eq. 3.43).
        lambda_w: weight of the joint-limit term (eq. 3.44).
        lambda_min: floor of the damping in weighted DLS (see
            :func:`baselines.ik.weighted_damped_least_squares`).
        limit_alpha: alpha of the normalised joint-limit gradient (eq. 3.52).
        servo_compensation: invert the joints' first-order servo lag (not in the thesis).
        kinematics: "mujoco" or "numpy" (see :class:`~baselines.controller.Controller`).
        gjm: "rigid" (the thesis) or "hydrodynamic" (not in the thesis).
        stabilize: add the base-rate task (:class:`~baselines.joints.BaseRateTask`).
        stabilize_weight, stabilize_gain: its weight w and rate k [1/s].
        thrusters: the thruster part (:mod:`baselines.thrusters`), or a preset by name:
            "attitude" (the thesis's attitude damping, :class:`~baselines.AttitudeDamping`),
            "stationkeeping" (the thrusters hold the base at its start pose,
            :class:`~baselines.Stationkeeping` with :data:`STATION_DEFAULTS`), "mass_center"
            (they hold the robot's momentum centre where it started,
            :class:`~baselines.MassCenterKeeping` with :data:`MASS_CENTER_DEFAULTS`) or
            "none"; or a preset with some of its parameters changed, ``{"stationkeeping":
            {"kp": 50.0}}`` (the form a JSON configuration can hold); when None,
            ``attitude_damping`` decides.
        jacobian: "generalized" (the GJM, the thesis) or "equilibrium" (the GJM blended with the
            equilibrium-aware Jacobian, weight ``blend``: :class:`~baselines.EndEffectorTask`).
        centering_gain: k [1/s] of the joint-centering task in the end-effector task's null
            space (:class:`~baselines.joints.JointCentering`; 0, none, in the thesis);
            ``centering_after_reference``: only once the reference holds its last point,
            rising to k over ``centering_ramp`` [s].
        limit_margin: the joint limits the solver keeps, less this fraction of each range
            (:class:`~baselines.joints.JointLimitKeeping`; None, in the thesis: the env clips
            the setpoints).
        compiled: True, False or "auto" (see :class:`~baselines.controller.Controller`).
    """

    def __init__(
        self,
        env: gym.Env,
        feedback: str = _TASK.feedback,
        ik: str = _SOLVER.method,
        position_gain: float = _TASK.position_gain,
        orientation_gain: float = _TASK.orientation_gain,
        attitude_damping: bool = True,
        task_dof: int | None = _TASK.task_dof,
        epsilon: float = _SOLVER.epsilon,
        lambda_max: float = _SOLVER.lambda_max,
        lambda_w: float = _SOLVER.lambda_w,
        lambda_min: float = _SOLVER.lambda_min,
        limit_alpha: float = _SOLVER.limit_alpha,
        servo_compensation: bool = DEFAULT_JOINTS.servo_compensation,
        kinematics: str = "mujoco",
        gjm: str = "rigid",
        stabilize: bool = False,
        stabilize_weight: float = _BASE_RATE.weight,
        stabilize_gain: float = _BASE_RATE.gain,
        thrusters: str | ThrusterPart | Mapping[str, Mapping[str, float]] | None = None,
        jacobian: str = _TASK.jacobian,
        blend: float = _TASK.blend,
        velocity_gain: float = _TASK.velocity_gain,
        quasi_static_weight: float = _TASK.quasi_static_weight,
        fix_weight: float = DEFAULT_ESTIMATOR.weight,
        centering_gain: float = 0.0,
        centering_after_reference: bool = False,
        centering_ramp: float = 0.0,
        limit_margin: float | None = None,
        compiled: bool | str = True,
    ) -> None:
        if jacobian == "fixed_base":
            raise ValueError("the reference controller's Jacobian is 'generalized' or "
                             "'equilibrium' (TraditionalPolicy is the fixed-base one)")
        base_rate = BaseRateTask(
            gain(stabilize_weight, "stabilize_weight"), gain(stabilize_gain, "stabilize_gain")
        )
        joints = JointPart(
            EndEffectorTask(jacobian, feedback, position_gain, orientation_gain, task_dof, blend,
                            velocity_gain, quasi_static_weight),
            base_rate if as_bool(stabilize, "stabilize") else None,
            JointSolver(ik, epsilon, lambda_max, lambda_w, lambda_min, limit_alpha),
            servo_compensation,
            _centering(centering_gain, centering_after_reference, centering_ramp),
            None if limit_margin is None else JointLimitKeeping(limit_margin),
        )
        part = thruster_part(thrusters, as_bool(attitude_damping, "attitude_damping"))
        super().__init__(
            env, joints, part, estimator=EndEffectorFix(fix_weight), kinematics=kinematics,
            gjm=gjm, compiled=as_compiled(compiled),
        )


def _centering(centering_gain: object, after_reference: object,
               ramp: object) -> JointCentering | None:
    """ReferencePolicy's ``centering_gain``, ``centering_after_reference`` and
    ``centering_ramp`` as the joint-centering task (None at k = 0)."""
    after = as_bool(after_reference, "centering_after_reference")
    centering = JointCentering(centering_gain, after, ramp).checked()
    return centering if centering.gain > 0.0 else None


class TraditionalPolicy(Controller):
    """The thesis's Case 0: stationkeeping of the base with thrusters plus fixed-base IK.

    The thrusters hold the base at its pose at the start of the episode with the full-pose
    quaternion PD (K_p = 200 I, K_o = 400 I, K_d = 50 I, restoring forces compensated) allocated
    through B(q); the arm moves as if the base were fixed, by damped least squares on the
    fixed-base Jacobian ^IR_0 J_g^0 (eq. 2.11, 3.42), with ``feedback`` as in
    :class:`ReferencePolicy` ("none" in the thesis). As parts: ``JointPart(EndEffectorTask(
    "fixed_base", ...), None, JointSolver("dls", ...))`` and ``Stationkeeping(kp, ko, kd)``.
    """

    def __init__(
        self,
        env: gym.Env,
        feedback: str = "none",
        position_gain: float = _TASK.position_gain,
        orientation_gain: float = _TASK.orientation_gain,
        kp: float = _CASE_0.kp,
        ko: float = _CASE_0.ko,
        kd: float = _CASE_0.kd,
        task_dof: int | None = _TASK.task_dof,
        epsilon: float = _SOLVER.epsilon,
        lambda_max: float = _SOLVER.lambda_max,
        servo_compensation: bool = DEFAULT_JOINTS.servo_compensation,
        kinematics: str = "mujoco",
        compiled: bool | str = True,
    ) -> None:
        joints = JointPart(
            EndEffectorTask("fixed_base", feedback, position_gain, orientation_gain, task_dof),
            None,
            JointSolver("dls", epsilon, lambda_max),
            servo_compensation,
        )
        super().__init__(
            env,
            joints,
            Stationkeeping(kp, ko, kd),
            kinematics=kinematics,
            compiled=as_compiled(compiled),
        )


THRUSTER_PRESETS: dict[str, ThrusterPart] = {
    "attitude": AttitudeDamping(),
    "stationkeeping": STATION_DEFAULTS,
    "mass_center": MASS_CENTER_DEFAULTS,
    "none": NoThrusters(),
}
"""ReferencePolicy's thruster parts by name (its ``thrusters``)."""


def thruster_part(
    thrusters: object, attitude_damping: bool = True, start: ThrusterPart | None = None
) -> ThrusterPart:
    """ReferencePolicy's ``thrusters`` as a part: a part as it is, a name of
    :data:`THRUSTER_PRESETS`, or ``{name: {parameter: value}}`` (that preset with those
    parameters, or ``start`` with them where ``start`` is that preset's kind); None: attitude
    damping or none, as ``attitude_damping`` says."""
    if thrusters is None:
        thrusters = "attitude" if attitude_damping else "none"
    if isinstance(thrusters, Mapping):
        if len(thrusters) != 1:
            raise ValueError(f"thrusters as a mapping is {{name: {{parameter: value}}}}, got "
                             f"{thrusters!r}")
        ((name, changes),) = thrusters.items()
        preset = thruster_part(as_choice(name, "thrusters", tuple(THRUSTER_PRESETS)))
        if type(start) is type(preset):
            preset = start
        if not isinstance(changes, Mapping):
            raise ValueError(f"thrusters {{{name!r}: ...}} takes a mapping of parameters, got "
                             f"{changes!r}")
        refuse_unknown_kwargs(changes, {"parameters": list(preset._fields)},
                              f"{type(preset).__name__}")
        part = preset._replace(**changes)
    elif isinstance(thrusters, str):
        part = THRUSTER_PRESETS[as_choice(thrusters, "thrusters", tuple(THRUSTER_PRESETS))]
    else:
        part = thrusters
    if not attitude_damping and isinstance(part, AttitudeDamping):
        raise ValueError("attitude_damping=False contradicts thrusters='attitude'")
    return part


def as_compiled(value: object) -> bool | str:
    """``compiled``: True, False or "auto" (no string or number stands for a bool)."""
    if value == "auto" and isinstance(value, str):
        return value
    return as_bool(value, "compiled")


class NamedPolicy(NamedTuple):
    """A classical controller by name: what it is, its class and its settings."""

    description: str
    cls: type[Controller]
    kwargs: dict[str, Any]

    def make(self, env: gym.Env, **overrides: Any) -> Controller:
        """The controller on ``env``, with ``overrides`` on top of its settings; ``thrusters``
        as ``{name: {parameter: value}}`` changes those parameters of the named controller's
        own part where it is that preset's kind (:func:`thruster_part`)."""
        kwargs = {**self.kwargs, **overrides}
        named, changes = self.kwargs.get("thrusters"), overrides.get("thrusters")
        if isinstance(changes, Mapping) and isinstance(named, tuple):
            kwargs["thrusters"] = thruster_part(changes, start=named)
        return self.cls(env, **kwargs)


DAMPED_ARM = {
    "stabilize": True, "gjm": "hydrodynamic", "position_gain": HYDRO_CLIK_GAIN,
    "velocity_gain": DAMPED_VELOCITY_GAIN, "stabilize_gain": DAMPED_BASE_RATE_GAIN,
}
"""ReferencePolicy settings of the damped arm (:data:`DAMPED_VELOCITY_GAIN`)."""
QUASI_STATIC_ARM = {**DAMPED_ARM, "quasi_static_weight": QUASI_STATIC_WEIGHT}
"""ReferencePolicy settings of the damped arm with the quasi-static secondary task
(:data:`QUASI_STATIC_WEIGHT`)."""
FUSED_FIX_WEIGHT = 0.6
"""w of the measured end-effector fix in the fused fix (``fix_weight``,
:func:`baselines.estimation.fused_end_effector_fix`) of the frontier's "fused" controllers: the
least-variance weight sigma_K^2 / (sigma_E^2 + sigma_K^2) of the "realistic" sensors' two fixes
(how it was chosen: ``docs/experiments/controller-gains.md``)."""


def _mass_center_keeping(arm_name: str, arm: dict[str, Any]) -> dict[str, NamedPolicy]:
    """``{arm_name}-mass-center`` (the default gains) and ``{arm_name}-soft-mass-center``
    (:data:`SOFT_MASS_CENTER`) on the arm of the named controller ``arm_name``, each with
    the reach push (:data:`REACH_GAIN`), ``...-reach``, and all four on the fused end-effector
    fix (:data:`FUSED_FIX_WEIGHT`), ``...-fused``."""
    soft = ", ".join(f"{symbol} {getattr(SOFT_MASS_CENTER, key):g}" for symbol, key in (
        ("K_p", "kp"), ("K_d", "kd"), ("K_i", "ki"), ("K_w", "rate_kd")))
    keeping = {**arm, "thrusters": MASS_CENTER_DEFAULTS}
    plain = {
        f"{arm_name}-mass-center": NamedPolicy(
            f"the arm of {arm_name}, the thrusters holding the robot's momentum centre",
            ReferencePolicy, keeping,
        ),
        f"{arm_name}-soft-mass-center": NamedPolicy(
            f"the arm of {arm_name}, soft mass-centre keeping ({soft})",
            ReferencePolicy, {**keeping, "thrusters": SOFT_MASS_CENTER},
        ),
    }
    reach = {
        f"{name}-reach": NamedPolicy(
            f"{named.description}, and the reach push (K_r {REACH_GAIN:g})",
            ReferencePolicy,
            {**named.kwargs, "thrusters": named.kwargs["thrusters"]._replace(reach_kp=REACH_GAIN)},
        )
        for name, named in plain.items()
    }
    fused = {
        f"{name}-fused": NamedPolicy(
            f"{named.description}, on the fused end-effector fix (w {FUSED_FIX_WEIGHT:g})",
            ReferencePolicy, {**named.kwargs, "fix_weight": FUSED_FIX_WEIGHT},
        )
        for name, named in {**plain, **reach}.items()
    }
    return {**plain, **reach, **fused}


NAMED_POLICIES: dict[str, NamedPolicy] = {
    "reference": NamedPolicy(
        "the thesis's controller: GJM + CLIK, attitude damping after the reference",
        ReferencePolicy, {},
    ),
    "reference-stable": NamedPolicy(
        "the same with the base-rate task (stabilize=True)",
        ReferencePolicy, {"stabilize": True},
    ),
    "stable-no-thrusters": NamedPolicy(
        "GJM + CLIK + base-rate task, thrusters off",
        ReferencePolicy, {"stabilize": True, "thrusters": "none"},
    ),
    "stable-hydro-no-thrusters": NamedPolicy(
        "hydrodynamic GJM (added mass) + CLIK (K = 6) + base-rate task, thrusters off",
        ReferencePolicy,
        {"stabilize": True, "thrusters": "none", "gjm": "hydrodynamic",
         "position_gain": HYDRO_CLIK_GAIN},
    ),
    "stable-hydro-damped": NamedPolicy(
        "the arm of stable-hydro-no-thrusters with end-effector velocity damping (D = 8, base-rate"
        " k = 0.15), thrusters off",
        ReferencePolicy, {**DAMPED_ARM, "thrusters": "none"},
    ),
    "stable-hydro-quasi-static": NamedPolicy(
        "the arm of stable-hydro-damped with the quasi-static secondary task (b = 0.3), "
        "thrusters off",
        ReferencePolicy, {**QUASI_STATIC_ARM, "thrusters": "none"},
    ),
    "stable-hydro-quasi-static-fused": NamedPolicy(
        f"stable-hydro-quasi-static on the fused end-effector fix (w {FUSED_FIX_WEIGHT:g}), "
        "thrusters off",
        ReferencePolicy,
        {**QUASI_STATIC_ARM, "thrusters": "none", "fix_weight": FUSED_FIX_WEIGHT},
    ),
    "stable-hydro-damped-station": NamedPolicy(
        "the arm of stable-hydro-damped, the default stationkeeping",
        ReferencePolicy, {**DAMPED_ARM, "thrusters": "stationkeeping"},
    ),
    **_mass_center_keeping("stable-hydro-damped", DAMPED_ARM),
    **_mass_center_keeping("stable-hydro-quasi-static", QUASI_STATIC_ARM),
    "stable-hydro-damped-mass-center-reach-fused-hold": NamedPolicy(
        "stable-hydro-damped-mass-center-reach-fused made to hold: the attitude hold (K_o "
        f"{HOLD_ATTITUDE_GAIN:g}), the integral's clamp at {HOLD_INTEGRAL_LIMIT:g} m s, "
        f"joint centering (k {HOLD_CENTERING_GAIN:g}), the water share leaking at "
        f"{HOLD_WATER_LEAK:g}/s and the joint limits kept {HOLD_LIMIT_MARGIN:g} of their "
        "range away",
        ReferencePolicy,
        {**DAMPED_ARM, "fix_weight": FUSED_FIX_WEIGHT, "centering_gain": HOLD_CENTERING_GAIN,
         "limit_margin": HOLD_LIMIT_MARGIN,
         "thrusters": MASS_CENTER_DEFAULTS._replace(
             reach_kp=REACH_GAIN, ko=HOLD_ATTITUDE_GAIN, integral_limit=HOLD_INTEGRAL_LIMIT,
             water_leak=HOLD_WATER_LEAK)},
    ),
    "stable-hydro-damped-mass-center-stiff-reach": NamedPolicy(
        "the arm of stable-hydro-damped, the thrusters holding the robot's momentum centre, "
        f"and the stiff reach push (K_r {STIFF_REACH_GAIN:g})",
        ReferencePolicy,
        {**DAMPED_ARM, "thrusters": MASS_CENTER_DEFAULTS._replace(reach_kp=STIFF_REACH_GAIN)},
    ),
    "reference-station": NamedPolicy(
        "GJM + CLIK, the thrusters holding the base (stationkeeping)",
        ReferencePolicy, {"thrusters": "stationkeeping"},
    ),
    "stable-station": NamedPolicy(
        "GJM + CLIK (K = 8) + base-rate task, the thrusters holding the base",
        ReferencePolicy,
        {"stabilize": True, "thrusters": "stationkeeping", "position_gain": STATION_CLIK_GAIN},
    ),
    "stable-hydro-soft-station": NamedPolicy(
        "the arm of stable-hydro-no-thrusters, soft stationkeeping (K_p 25, K_o 50, K_d 15)",
        ReferencePolicy,
        {"stabilize": True, "gjm": "hydrodynamic", "position_gain": HYDRO_CLIK_GAIN,
         "thrusters": SOFT_STATION},
    ),
    "traditional": NamedPolicy(
        "the thesis's Case 0: fixed-base IK + stationkeeping (K_p 200, K_o 400, K_d 50)",
        TraditionalPolicy, {},
    ),
}
"""The classical controllers by name (``usm-gym evaluate --policy``, the frontier, the base of
``usm_gym/TrackResidual-v1``)."""


def make_named_policy(name: str, env: gym.Env, **overrides: Any) -> Controller:
    """The controller :data:`NAMED_POLICIES` calls ``name`` on ``env``, with ``overrides``
    (its class's kwargs) on top of the named settings.

    Raises:
        ValueError: for an unknown name (the valid ones are listed).
    """
    as_choice(name, "policy", tuple(NAMED_POLICIES))
    return NAMED_POLICIES[name].make(env, **overrides)
