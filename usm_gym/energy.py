"""Electrical power of the USM's thrusters and joint motors (Eelume figures).

Thrusters draw ``thruster_max_power`` at full thrust, scaling with |thrust|^1.5 (the momentum
theory of a propeller: power ~ thrust^(3/2)). A joint motor draws the mechanical power it
delivers to the links over its efficiency, capped at ``joint_max_power``; power that flows back
from the links is not recovered. The formulas are numba-compiled functions, so that the env's
compiled step (:mod:`usm_gym.envs.step_kernels`) evaluates the same ones.
"""

from __future__ import annotations

import dataclasses

import numba
import numpy as np

from usm_gym.validation import as_finite_number

FIELD_BOUNDS = {
    "thruster_max_power": (0.0, False, np.inf),
    "thrust_exponent": (0.0, True, 4.0),
    "joint_efficiency": (0.0, True, 1.0),
    "joint_max_power": (0.0, False, np.inf),
}
"""(minimum, minimum excluded, maximum) of each field: powers are not negative, the exponent
is positive (a load of 0 draws nothing; 4 is far above propeller theory's 1.5) and an
efficiency lies in (0, 1]."""


@dataclasses.dataclass(frozen=True)
class EnergyModel:
    """Power model; every field in SI units, checked on construction (``ValueError`` for a
    non-number, a non-finite value or one outside :data:`FIELD_BOUNDS`).

    Attributes:
        thruster_max_power: power of one thruster at its maximum thrust [W] (Eelume: 350 W).
        thrust_exponent: exponent of |thrust| / max thrust in the thruster power.
        joint_efficiency: mechanical over electrical power of a joint motor.
        joint_max_power: largest electrical power of one joint motor [W] (Eelume: 70 W).
    """

    thruster_max_power: float = 350.0
    thrust_exponent: float = 1.5
    joint_efficiency: float = 0.7
    joint_max_power: float = 70.0

    def __post_init__(self) -> None:
        """Check every field (:data:`FIELD_BOUNDS`) and store it as a float."""
        for name, (minimum, strict, maximum) in FIELD_BOUNDS.items():
            number = as_finite_number(
                getattr(self, name), name, minimum=minimum, strict=strict, maximum=maximum
            )
            object.__setattr__(self, name, number)

    @property
    def parameters(self) -> tuple[float, float, float, float]:
        """The fields in order as floats, as the compiled env step takes them."""
        return (
            self.thruster_max_power,
            self.thrust_exponent,
            self.joint_efficiency,
            self.joint_max_power,
        )

    def thruster_power(self, load: np.ndarray) -> np.ndarray:
        """Electrical power [W] of each thruster at ``load`` = |thrust| / max thrust, (n_t,),
        each in [0, 1] (the environment's thruster actions are this load with a sign)."""
        return thruster_power(np.asarray(load, dtype=np.float64), *self.parameters[:2])

    def joint_power(self, torques: np.ndarray, velocities: np.ndarray) -> np.ndarray:
        """Electrical power [W] of each joint motor delivering ``torques`` [N m] at ``velocities``
        [rad/s], shape (n,): |tau qdot| / efficiency, capped at ``joint_max_power``."""
        torques, velocities = (np.asarray(x, dtype=np.float64) for x in (torques, velocities))
        return joint_power(torques, velocities, *self.parameters[2:])


@numba.njit(cache=True)
def thruster_power(load, max_power, exponent):  # pragma: no cover - compiled
    """P = P_max load^exponent, elementwise (:meth:`EnergyModel.thruster_power`)."""
    return max_power * load**exponent


@numba.njit(cache=True)
def joint_power(torques, velocities, efficiency, max_power):  # pragma: no cover - compiled
    """P = min(|tau qdot| / efficiency, P_max), elementwise (:meth:`EnergyModel.joint_power`)."""
    return np.minimum(np.abs(torques * velocities) / efficiency, max_power)
