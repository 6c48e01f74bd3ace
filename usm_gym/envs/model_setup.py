"""What the env builds into its MuJoCo model: the sensors it reads and how they map to the
observation, the reference marker, and the water model."""

from __future__ import annotations

from collections.abc import Sequence

import mujoco
import numpy as np

from usm_gym import frames, mjcf
from usm_gym.validation import (
    as_bool,
)
from usm_gym.water import (
    WaterModel,
)


def sensor_addresses(model: mujoco.MjModel, names: Sequence[str]) -> np.ndarray:
    """Indices in ``sensordata`` of the named scalar or vector sensors, concatenated."""
    return np.concatenate(
        [model.sensor(n).adr[0] + np.arange(model.sensor(n).dim[0]) for n in names]
    )


def measurement_map(model: mujoco.MjModel) -> tuple[np.ndarray, np.ndarray]:
    """(index, sign) with measured groups = sign * sensordata[index], in F_I where it applies.

    World vectors and quaternions go through :mod:`usm_gym.frames`' signed permutations; joint
    and base-frame (IMU, DVL) readings pass unchanged. The order is :data:`MEASURED_GROUPS`'.
    """
    one = np.ones(3)
    groups = (
        (mjcf.JOINT_POS_SENSORS, np.ones(mjcf.N_JOINTS), None),
        (mjcf.JOINT_VEL_SENSORS, np.ones(mjcf.N_JOINTS), None),
        (("base_pos",), frames.VECTOR_SIGNS, None),
        (("base_quat",), frames.QUAT_SIGNS, frames.QUAT_INDEX),
        (("base_lin_vel",), one, None),
        (("base_ang_vel",), one, None),
        (("ee_pos",), frames.VECTOR_SIGNS, None),
        (("ee_quat",), frames.QUAT_SIGNS, frames.QUAT_INDEX),
        (("ee_lin_vel",), frames.VECTOR_SIGNS, None),
        (("ee_ang_vel",), frames.VECTOR_SIGNS, None),
    )
    indices, signs = [], []
    for names, sign, permutation in groups:
        address = sensor_addresses(model, names)
        indices.append(address if permutation is None else address[permutation])
        signs.append(sign)
    return np.concatenate(indices), np.concatenate(signs)


def add_reference_marker(spec: mujoco.MjSpec) -> None:
    """A mocap body showing the reference: a green sphere with a short bar along its x axis."""
    body = spec.worldbody.add_body(name="reference", mocap=True)
    for geom_type, size, pos, rgba in (
        (mujoco.mjtGeom.mjGEOM_SPHERE, [0.03, 0, 0], [0, 0, 0], [0.1, 0.9, 0.2, 0.8]),
        (mujoco.mjtGeom.mjGEOM_BOX, [0.06, 0.006, 0.006], [0.06, 0, 0], [0.1, 0.9, 0.2, 0.8]),
    ):
        body.add_geom(
            type=geom_type,
            size=size,
            pos=pos,
            rgba=rgba,
            contype=0,
            conaffinity=0,
            group=0,
            density=0,
        )


def water_model(
    hydrodynamics: bool,
    added_mass: bool | None,
    added_mass_coefficient: float,
    drag_coefficient: float,
    drag_and_lift: bool,
) -> WaterModel | None:
    """The water model, or None without hydrodynamics (then asking for added mass is an error)."""
    if not hydrodynamics:
        if added_mass is not None and as_bool(added_mass, "added_mass"):
            raise ValueError("added mass is part of the fluid model: it needs hydrodynamics=True")
        return None
    added_mass = True if added_mass is None else added_mass
    return WaterModel(added_mass, added_mass_coefficient, drag_coefficient, drag_and_lift)
