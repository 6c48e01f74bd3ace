"""How far a secondary task that serves a long hold is on: off while the reference moves, then
rising linearly over a ramp once the reference holds its last point (not in the thesis). The
joint centering (:class:`baselines.joints.JointCentering`) and mass-centre keeping's attitude
hold (:class:`baselines.MassCenterKeeping`) use it to leave the tracking of a moving reference
alone."""

from __future__ import annotations

import numba


def hold_level(after_reference: bool, ramp: float, phase: float, seconds_held: float) -> float:
    """The task's share in [0, 1]: 1 without ``after_reference``; else 0 while the reference's
    ``phase`` is below 1, then ``seconds_held`` / ``ramp`` [s] up to 1 (1 at once with ``ramp``
    0), ``seconds_held`` [s] the time the reference has held its last point."""
    if not after_reference:
        return 1.0
    if phase < 1.0:
        return 0.0
    return 1.0 if ramp == 0.0 else min(1.0, seconds_held / ramp)


@numba.njit(cache=True, error_model="numpy")
def counted_hold_level(after_reference, ramp, phase, control_dt, held, index):  # pragma: no cover
    """:func:`hold_level`, counting the time held in ``held[index]`` [s]: zero while the
    reference moves, one ``control_dt`` [s] more each step it holds (compiled)."""
    if not after_reference:
        return 1.0
    if phase < 1.0:
        held[index] = 0.0
        return 0.0
    held[index] += control_dt
    return 1.0 if ramp == 0.0 else min(1.0, held[index] / ramp)
