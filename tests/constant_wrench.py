"""A thruster part that lives outside the package: a constant base wrench. It shows what a new
part is (this one file, registered by its last line) and is used by ``tests/test_thrusters.py``."""

from __future__ import annotations

from typing import NamedTuple

import numba
import numpy as np

from baselines.thrusters import allocate_thrust, register_thruster_part
from usm_gym.validation import as_finite_number


class ConstantWrench(NamedTuple):
    """The same base wrench in F_0 at every step: force [N] and moment [N m]."""

    fx: float = 0.0
    fy: float = 0.0
    fz: float = 0.0
    mx: float = 0.0
    my: float = 0.0
    mz: float = 0.0

    def checked(self, control_dt: float) -> ConstantWrench:
        """Every component finite (``ValueError`` naming the one that is not)."""
        return ConstantWrench(*(as_finite_number(value, name)
                                for name, value in self._asdict().items()))


@numba.njit(error_model="numpy")
def constant_thrust(
    part, inputs, fields, plant, allocation, switches, base_state, thrusts
):  # pragma: no cover - compiled
    """The part's wrench allocated through each row's B(q)."""
    wrench = np.array([part.fx, part.fy, part.fz, part.mx, part.my, part.mz])
    for row in range(thrusts.shape[0]):
        allocate_thrust(inputs.thrust_matrix[row], wrench, allocation, thrusts[row])


register_thruster_part(ConstantWrench, constant_thrust)
