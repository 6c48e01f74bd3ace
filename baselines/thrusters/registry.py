"""Which thruster parts exist and what each hands its compiled kernel.

A thruster part is a named tuple of its parameters (SI units) with a ``checked(control_dt)``
method that validates them, plus a compiled ``thrust`` kernel that numba types by that named
tuple; :func:`register_thruster_part` adds it, and a :class:`~baselines.controller.Controller`
takes any registered part. The kernel runs after the joint part, once per ``predict`` for the
whole batch, and reads the rows of :class:`ThrusterInputs`.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, NamedTuple


class ThrusterInputs(NamedTuple):
    """What the joint part leaves a thruster part, one row per environment of the batch:
    ``observations`` (n, obs_dim) as the controller acts on them (the end-effector position
    fused where the controller fuses it), the design model's total COM and COB (n, 3) [m] and
    the thrust configuration matrix B(q) (n, 6, n_t) in F_0, and for parts that read them
    (``mass_center=True``, else zeros) the COM's Jacobian (n, 3, n_q) in F_0 and the base rows
    of the design model's mass matrix (n, 6, 6 + n_q)."""

    observations: Any
    com: Any
    cob: Any
    thrust_matrix: Any
    com_jacobian: Any
    momentum: Any


class Plant(NamedTuple):
    """The design model's constants a thruster part reads: the control step [s], the weight
    g m_tot and the buoyancy rho g V_tot [N], and the total mass m_tot [kg]."""

    control_dt: float
    weight: float
    buoyancy: float
    total_mass: float


class ThrusterKernel(NamedTuple):
    """A registered part's compiled ``thrust(part, inputs, fields, plant, allocation, switches,
    base_state, thrusts)``, which writes thruster actions in [-1, 1] into ``thrusts`` (n, n_t)
    and may keep per-environment state in ``switches`` (n, 4) and ``base_state`` (n, 18);
    ``mass_center``: it reads the COM's Jacobian and the momentum of :class:`ThrusterInputs`."""

    thrust: Callable
    mass_center: bool


THRUSTER_PARTS: dict[type, ThrusterKernel] = {}
"""Every registered thruster part: its class -> its :class:`ThrusterKernel`."""


def register_thruster_part(part: type, thrust: Callable, mass_center: bool = False) -> None:
    """Register the thruster part ``part`` (a named tuple class with ``checked``) with its
    compiled ``thrust`` kernel (:class:`ThrusterKernel`)."""
    if not (isinstance(part, type) and issubclass(part, tuple) and hasattr(part, "_fields")):
        raise TypeError(f"a thruster part is a NamedTuple class, got {part!r}")
    if not callable(getattr(part, "checked", None)):
        raise TypeError(f"{part.__name__} needs a checked(control_dt) method")
    THRUSTER_PARTS[part] = ThrusterKernel(thrust, bool(mass_center))


def thruster_kernel(part: object) -> ThrusterKernel:
    """The kernel of a registered part's instance; ``ValueError`` naming the registered parts
    otherwise."""
    kernel = THRUSTER_PARTS.get(type(part))
    if kernel is None:
        names = ", ".join(f"{cls.__name__}(...)" for cls in THRUSTER_PARTS)
        raise ValueError(f"thrusters must be one of {names}, got {part!r}")
    return kernel
