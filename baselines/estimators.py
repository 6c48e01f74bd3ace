"""The estimator parts of a controller and their compiled kernels (not in the thesis; the
equations are :mod:`baselines.estimation`'s, which the tests hold these kernels equal to).

:class:`EndEffectorFix` is the controller's estimator part: the end-effector position every
other part acts on (CLIK, the reach push of :class:`~baselines.MassCenterKeeping`). The
complementary filter (:func:`complementary_position`) serves the reach push alone, so its time
constant is that thruster part's parameter (``reach_time_constant``) and its kernel is here.
"""

from __future__ import annotations

from typing import NamedTuple

import numba

from baselines.observation_fields import BASE_POS, EE_POS
from usm_gym.validation import as_finite_number


class EndEffectorFix(NamedTuple):
    """The end-effector position the controller acts on: with ``weight`` w < 1 the measured
    one is replaced by its fusion with the base's fix through the design model's forward
    kinematics, w p_E,meas + (1 - w) (p_0,meas + ^IR_0 ^0p_E(q))
    (:func:`baselines.estimation.fused_end_effector_fix`); w = 1 (the default): the measured
    fix alone, the thesis."""

    weight: float = 1.0

    def checked(self) -> EndEffectorFix:
        """``weight`` in [0, 1] (``ValueError`` naming ``fix_weight`` otherwise)."""
        return EndEffectorFix(as_finite_number(self.weight, "fix_weight", minimum=0.0,
                                               maximum=1.0))

    @property
    def fused(self) -> bool:
        """Whether the fix is fused (it reads the design model's end-effector position)."""
        return self.weight != 1.0


DEFAULT_ESTIMATOR = EndEffectorFix()
"""The thesis's estimator: the measured end-effector fix as it comes."""


@numba.njit(cache=True, error_model="numpy")
def fused_fix_observation(observation, fields, fix, R_I0, ee_0):  # pragma: no cover
    """A copy of ``observation`` whose end-effector position is w p_E,meas + (1 - w) (p_0,meas
    + ^IR_0 ^0p_E(q)), w = ``fix.weight`` (:class:`EndEffectorFix`), ``ee_0`` = ^0p_E (3,)
    of the design model (:func:`baselines.estimation.fused_end_effector_fix`)."""
    fused = observation.copy()
    ee, base, weight = fields[EE_POS], fields[BASE_POS], fix.weight
    for r in range(3):
        kinematic = observation[base + r]
        for k in range(3):
            kinematic += R_I0[r, k] * ee_0[k]
        fused[ee + r] = weight * observation[ee + r] + (1.0 - weight) * kinematic
    return fused


@numba.njit(cache=True, error_model="numpy")
def complementary_position(
    estimate, measured_position, measured_velocity, dt, time_constant
):  # pragma: no cover - compiled
    """One step of the complementary filter into ``estimate`` (3,) [m]:
    p^- = p^ + dt v, p^ <- p^- + (dt / T) (p_meas - p^-)
    (:func:`baselines.estimation.complementary_position`; T > dt checked by the part)."""
    share = dt / time_constant
    for i in range(3):
        predicted = estimate[i] + dt * measured_velocity[i]
        estimate[i] = predicted + share * (measured_position[i] - predicted)
