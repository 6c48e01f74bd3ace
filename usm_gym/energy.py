"""Electrical power of the USM's thrusters and joint motors (pure numpy; Eelume figures).

Thrusters draw ``thruster_max_power`` at full thrust, scaling with |thrust|^1.5 (the momentum
theory of a propeller: power ~ thrust^(3/2)). A joint motor draws the mechanical power it
delivers to the links over its efficiency, capped at ``joint_max_power``; power that flows back
from the links is not recovered.
"""

from __future__ import annotations

import dataclasses

import numpy as np


@dataclasses.dataclass(frozen=True)
class EnergyModel:
    """Power model; every field in SI units.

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

    def thruster_power(self, load: np.ndarray) -> np.ndarray:
        """Electrical power [W] of each thruster at ``load`` = |thrust| / max thrust, (n_t,),
        each in [0, 1] (the environment's thruster actions are this load with a sign)."""
        return self.thruster_max_power * load**self.thrust_exponent

    def joint_power(self, torques: np.ndarray, velocities: np.ndarray) -> np.ndarray:
        """Electrical power [W] of each joint motor delivering ``torques`` [N m] at ``velocities``
        [rad/s], shape (n,): |tau qdot| / efficiency, capped at ``joint_max_power``."""
        mechanical = np.abs(torques * velocities)
        return np.minimum(mechanical / self.joint_efficiency, self.joint_max_power)
