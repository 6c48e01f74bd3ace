"""The residual env's configuration: its spaces and sizes, its defaults and limits, what a run
records of it, and the checks of its compound kwargs (:mod:`agents.residual` uses them)."""

from __future__ import annotations

import copy
from collections.abc import Mapping
from typing import Any

from usm_gym.validation import (
    as_finite_number,
)

RESIDUAL_SPACES = {
    "thrusters": slice(8, 15),
    "joints": slice(0, 8),
    "all": slice(0, 15),
    "wrench": slice(8, 15),
    "gate": slice(8, 15),
}
"""The residual spaces and the components of the action each changes."""
WRENCH_SIZE = 6
ACTION_SIZES = {"wrench": WRENCH_SIZE, "gate": 1}
"""The residual's size where it is not the number of components it changes."""

OFFSET_FEATURES = 9
"""Observation features of ``observe_offsets``: the base's displacement from its first
measured position (3) [m], its time integral (3) [m s], clamped to +-``OFFSET_INTEGRAL_LIMIT``
per axis, and the end-effector's position error ref_pos - ee_pos (3) [m], all in F_I (the
network has the base's orientation beside them to turn them into F_0, where the wrench acts)."""
OFFSET_INTEGRAL_LIMIT = 5.0
"""Clamp of the displacement integrals [m s] per axis (the base's and the mass centre's)."""
MASS_CENTER_FEATURES = 6
"""Observation features of ``observe_mass_center``: the robot's centre of mass (eq. 3.17-3.20,
from the measured base pose and joints through the design model) displaced from its first
measured position (3) [m] and its time integral (3) [m s], clamped to
+-``OFFSET_INTEGRAL_LIMIT`` per axis, in F_I. Without thrust and current the total momentum
stays about zero, so the centre of mass stays about where it was however the arm swings the
base, and a current carries it away: a current detector that the base's own drift is not
(measured: ``docs/experiments/residual-defaults.md``)."""
DRIFT_NORM_FEATURES = 2
"""Observation features of ``observe_drift_norms``: the horizontal length (x, y in F_I) of the
centre of mass's displacement from its start [m] and of its time integral [m s] (the
:data:`MASS_CENTER_FEATURES`' two halves). A current of random heading pushes the mass centre
any way; a policy linear in the signed drift raises the gate for one heading and lowers it
for the opposite one, where these lengths grow with the push whatever its heading."""
MAX_FLOOR_SLOPE = 1e3
"""Steepest gate floor accepted [1/m] (the top rung at 2 mm of drift past its start)."""
NO_FLOOR = (0.0, 0.0)
"""``gate_floor`` without a floor: a slope k of 0 (any l_0), accepted by every space."""
MAX_DRIFT_SHAPING = 1e4
"""Largest drift-shaping weight accepted [1/m] (100 m of drift would cost 1e6 per step)."""
MAX_HISTORY = 10
"""Most past observations ``observe_history`` appends."""
MAX_RESIDUAL_SMOOTHING = 10.0
"""Longest ``residual_smoothing`` time constant accepted [s] (the episode lasts 16 s)."""

RESIDUAL_DEFAULTS = {
    "base_policy": "stable-hydro-quasi-static-fused",
    "base_policy_kwargs": None,
    "gate_policy": [
        "stable-hydro-quasi-static-soft-mass-center-reach-fused",
        "stable-hydro-quasi-static-mass-center-reach-fused",
    ],
    "gate_policy_kwargs": [None, None],
    "residual_space": "gate",
    "residual_scale": None,
    "gate_offset": 0.5,
    "gate_floor": (0.05, 10.0),
    "wrench_limits": (40.0, 20.0),
    "residual_weight": 0.0,
    "observe_env": True,
    "observe_base_action": True,
    "observe_offsets": True,
    "observe_mass_center": True,
    "observe_drift_norms": True,
    "observe_history": 1,
    "history_stride": 50,
    "residual_smoothing": 0.0,
    "drift_shaping": 0.0,
    "shaping_gamma": 0.99,
    "decision_steps": 1,
}
"""Residual kwargs of :func:`make_track_residual` (``TrackResidual-v1``) and their defaults (see
:class:`ResidualWrapper`): a gate g = clip(0.5 + 1.5 r, 0, 2) up a ladder from the base
``stable-hydro-quasi-static-fused`` (no thrust) through soft mass-centre keeping with the reach
push to the default one with it, every rung on the fused end-effector fix
(:data:`baselines.policies.FUSED_FIX_WEIGHT`); a floor that lifts the gate from 5 cm of the
mass centre's horizontal drift (the first rung at 15 cm, the top one at 25 cm); the
observation with the base action, the offsets, the mass centre's drift and its horizontal
lengths, and the observation of 50 control steps (1 s) before; no penalty on the residual.
The shipped agent's recipe on it: its model card. Read-only: the lists are shared."""

RESIDUAL_ENV_ID = "usm_gym/TrackResidual-v1"
"""The env of :func:`make_track_residual` (the residual schedules of :mod:`agents.schedules`
need it)."""
GATE_KWARGS = ("gate_policy", "gate_policy_kwargs", "gate_offset")
"""Residual kwargs of the gate space alone (the other spaces refuse them)."""


def recorded_env_kwargs(env_id: str, env_kwargs: Mapping[str, Any]) -> dict:
    """A new run's ``env_kwargs`` with every residual kwarg (:data:`RESIDUAL_DEFAULTS`) that
    it leaves out set to the value its env runs with (on ``RESIDUAL_ENV_ID``; the gate space's
    own, :data:`GATE_KWARGS`, only in that space; ``gate_floor=None`` as the space's floor),
    so that a run's ``config.json`` says what it ran with."""
    kwargs = dict(env_kwargs)
    if env_id != RESIDUAL_ENV_ID:
        return kwargs
    space = kwargs.get("residual_space", RESIDUAL_DEFAULTS["residual_space"])
    if kwargs.get("gate_floor") is None:  # None: the space's default floor
        kwargs["gate_floor"] = default_gate_floor(space)
    if "gate_policy" in kwargs and "gate_policy_kwargs" not in kwargs:  # none for each rung
        names = kwargs["gate_policy"]
        rungs = len(names) if isinstance(names, list | tuple) else None
        kwargs["gate_policy_kwargs"] = None if rungs is None else [None] * rungs
    for key, value in RESIDUAL_DEFAULTS.items():
        if space == "gate" or key not in GATE_KWARGS:
            kwargs.setdefault(key, copy.deepcopy(value))
    return kwargs


def default_gate_floor(residual_space: str) -> tuple[float, float]:
    """The floor that ``gate_floor=None`` means: ``RESIDUAL_DEFAULTS``'s for the gate space,
    :data:`NO_FLOOR` for the others."""
    return RESIDUAL_DEFAULTS["gate_floor"] if residual_space == "gate" else NO_FLOOR


TRACK_RESIDUAL_DEFAULTS = {
    "trajectory": "random",
    "hydrostatics": True,
    "sensor_noise": "realistic",
    "current": "random",
    "max_current_speed": 0.2,
    "still_water_probability": 0.3,
    "energy_weight": 0.05,
}
"""Track-v1 kwargs that ``usm_gym/TrackResidual-v1`` sets differently: the training conditions
(random reachable trajectories, restoring forces, realistic sensor noise, and in 70 % of the
episodes a horizontal current of 0-0.2 m/s, in 30 % still water), and an energy weight of
0.05 per joule, 50 times Track-v1's: at 10 per metre of tracking error per step, 1 cm of RMS
error over a 16 s episode (800 steps) is worth 1,600 J (how the default ladder scores at that
price: ``docs/experiments/residual-defaults.md``)."""


def number_pair(value: object, kwarg: str, parts: tuple[str, str],
                 maxima: tuple[float, float]) -> tuple[float, float]:
    """Two non-negative finite numbers, ``parts`` naming them (with units) in errors."""
    try:
        first, second = value  # type: ignore[misc]
    except (TypeError, ValueError):
        raise ValueError(f"{kwarg} must be ({parts[0]}, {parts[1]}), got {value!r}") from None
    return tuple(  # type: ignore[return-value]
        as_finite_number(number, f"{kwarg} {part.split(' [')[0]}", minimum=0.0, maximum=limit)
        for number, part, limit in zip((first, second), parts, maxima, strict=True)
    )


def checked_smoothing(value: object, dt: float) -> float:
    """``residual_smoothing``: 0, or a time constant [s] from the env's step ``dt`` to
    :data:`MAX_RESIDUAL_SMOOTHING`."""
    smoothing = as_finite_number(value, "residual_smoothing", minimum=0.0,
                                 maximum=MAX_RESIDUAL_SMOOTHING)
    if 0.0 < smoothing < dt:
        raise ValueError(f"residual_smoothing must be 0 or at least the env's step {dt} s, "
                         f"got {smoothing}")
    return smoothing


def checked_gate_floor(value: object) -> tuple[float, float]:
    return number_pair(value, "gate_floor", ("l_0 [m]", "k [1/m]"), (100.0, MAX_FLOOR_SLOPE))


def checked_wrench_limits(value: object) -> tuple[float, float]:
    return number_pair(value, "wrench_limits", ("force [N]", "moment [N m]"), (1000.0, 1000.0))
