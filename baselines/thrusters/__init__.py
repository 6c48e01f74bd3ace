"""Thruster parts: what a controller's thrusters do, one module a part.

Each part is a named tuple of its parameters (the tuple its compiled kernel reads, field by
field), their validation (``checked``) and a compiled ``thrust`` kernel, registered in one line
(:func:`register_thruster_part`). A new part is a new module of that shape; importing it
registers it. The built-in parts are imported below.
"""

from baselines.thrusters.allocation import Allocation, allocate_thrust
from baselines.thrusters.attitude import AttitudeDamping
from baselines.thrusters.mass_center import MassCenterKeeping
from baselines.thrusters.none import NoThrusters
from baselines.thrusters.registry import (
    THRUSTER_PARTS,
    Plant,
    ThrusterInputs,
    ThrusterKernel,
    register_thruster_part,
    thruster_kernel,
)
from baselines.thrusters.stationkeeping import Stationkeeping

__all__ = [
    "THRUSTER_PARTS",
    "Allocation",
    "AttitudeDamping",
    "MassCenterKeeping",
    "NoThrusters",
    "Plant",
    "Stationkeeping",
    "ThrusterInputs",
    "ThrusterKernel",
    "allocate_thrust",
    "register_thruster_part",
    "thruster_kernel",
]
