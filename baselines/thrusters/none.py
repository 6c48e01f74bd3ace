"""No thrust: the thrusters stay off (the thesis's Cases 1-7)."""

from __future__ import annotations

from typing import NamedTuple

import numba

from baselines.thrusters.registry import register_thruster_part


class NoThrusters(NamedTuple):
    """The thrusters stay off."""

    def checked(self, control_dt: float) -> NoThrusters:
        """Nothing to check."""
        return self


@numba.njit(cache=True, error_model="numpy")
def no_thrust(
    part, inputs, fields, plant, allocation, switches, base_state, thrusts
):  # pragma: no cover - compiled
    """Zero thrust: ``thrusts`` stays as it is (zeros)."""


register_thruster_part(NoThrusters, no_thrust)
