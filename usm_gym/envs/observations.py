"""The layout of the environments' flat observation vector: names, sizes, units and frames.

The environment measures :data:`MEASURED_GROUPS` (its sensors); the task appends its reference
groups (:mod:`usm_gym.envs.tasks`).
"""

from __future__ import annotations

from typing import NamedTuple


class ObservationGroup(NamedTuple):
    """One named slice of the observation."""

    name: str
    size: int
    unit: str
    frame: str
    description: str


MEASURED_GROUPS = (
    ObservationGroup("joint_pos", 8, "rad", "joint", "joint positions q1..q8"),
    ObservationGroup("joint_vel", 8, "rad/s", "joint", "joint velocities"),
    ObservationGroup("base_pos", 3, "m", "F_I", "base frame origin"),
    ObservationGroup(
        "base_quat", 4, "-", "F_I", "base orientation ^IR_0, unit quaternion (w, x, y, z)"
    ),
    ObservationGroup("base_lin_vel", 3, "m/s", "F_0 (body)", "base origin velocity"),
    ObservationGroup("base_ang_vel", 3, "rad/s", "F_0 (body)", "base angular velocity"),
    ObservationGroup("ee_pos", 3, "m", "F_I", "end-effector position"),
    ObservationGroup("ee_quat", 4, "-", "F_I", "end-effector orientation ^IR_E (w, x, y, z)"),
    ObservationGroup("ee_twist", 6, "m/s, rad/s", "F_I", "end-effector (v, omega)"),
)


def layout(groups: tuple[ObservationGroup, ...]) -> dict[str, slice]:
    """Map each group's name to its slice of the flat observation."""
    slices, offset = {}, 0
    for group in groups:
        slices[group.name] = slice(offset, offset + group.size)
        offset += group.size
    return slices
