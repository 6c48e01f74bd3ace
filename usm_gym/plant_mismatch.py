"""A plant that is not the design model: per-episode draws of the robot's physical parameters.

The controllers' design model is compiled from the MJCF as it is; with a mismatch the env's own
plant is changed after each reset, drawn from ranges, the way a real USM differs from its model:
a payload or a trim a few percent off neutral, fouling, thrusters that wear or fail, servos that
respond faster or slower, sensors with a bias. This is not in the thesis (which simulates its
design model). Each kind of parameter, its range in "random" and the bounds a range may take
are in :data:`PARAMETERS`:

| name | per | default range | unit | what it scales or moves |
| --- | --- | --- | --- | --- |
| mass_scale | link (9) | 0.97-1.03 | - | each link's mass and inertia (its weight too) |
| buoyancy_scale | link (9) | 0.97-1.03 | - | each link's buoyancy rho g V_i |
| com_offset | link (9) | -0.02-0.02 | m | each link's centre of mass along its axis |
| cob_offset | link (9) | -0.02-0.02 | m | each link's centre of buoyancy along its axis |
| added_mass_scale | episode | 0.5-1.5 | - | every link's added mass and inertia (C_a) |
| drag_scale | episode | 0.5-1.5 | - | every drag and lift coefficient of the hull |
| thrust_gain | thruster (7) | 0.7-1.1 | - | the force each thruster gives for its command |
| failed_thruster | episode | 0.1 | probability | one thruster, drawn uniformly, gives nothing |
| servo_time_constant_scale | joint (8) | 0.5-2.0 | - | each servo's first-order time constant |
| joint_pos_bias | joint (8) | -0.005-0.005 | rad | a constant offset of each encoder's reading |
| base_lin_vel_bias | axis (3) | -0.005-0.005 | m/s | a constant offset of the DVL's reading |
| base_ang_vel_bias | axis (3) | -0.001-0.001 | rad/s | a constant offset of the gyro's reading |

Each value is drawn uniformly from its range (``failed_thruster``: a chance), independently.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import NamedTuple

import mujoco
import numpy as np

from usm_gym import mjcf
from usm_gym.validation import as_finite_number
from usm_gym.water import DRAG_AND_LIFT_COEFFICIENTS, FLUID_VIRTUAL_INERTIA, AddedMass


class Parameter(NamedTuple):
    """One drawn parameter: how many values it has (``size``), its value on the design model's
    plant (``nominal``), its range in "random" (``default``) and the bounds a range may take
    (``bounds``; beyond them the plant is no longer a USM)."""

    size: int
    nominal: float
    default: tuple[float, float]
    bounds: tuple[float, float]


LINKS = mjcf.N_JOINTS + 1
PARAMETERS = {
    "mass_scale": Parameter(LINKS, 1.0, (0.97, 1.03), (0.5, 2.0)),
    "buoyancy_scale": Parameter(LINKS, 1.0, (0.97, 1.03), (0.5, 2.0)),
    "com_offset": Parameter(LINKS, 0.0, (-0.02, 0.02), (-0.1, 0.1)),
    "cob_offset": Parameter(LINKS, 0.0, (-0.02, 0.02), (-0.1, 0.1)),
    "added_mass_scale": Parameter(1, 1.0, (0.5, 1.5), (0.0, 2.0)),
    "drag_scale": Parameter(1, 1.0, (0.5, 1.5), (0.0, 3.0)),
    "thrust_gain": Parameter(mjcf.N_THRUSTERS, 1.0, (0.7, 1.1), (0.0, 2.0)),
    "servo_time_constant_scale": Parameter(mjcf.N_JOINTS, 1.0, (0.5, 2.0), (0.1, 10.0)),
    "joint_pos_bias": Parameter(mjcf.N_JOINTS, 0.0, (-0.005, 0.005), (-0.1, 0.1)),
    "base_lin_vel_bias": Parameter(3, 0.0, (-0.005, 0.005), (-0.1, 0.1)),
    "base_ang_vel_bias": Parameter(3, 0.0, (-0.001, 0.001), (-0.05, 0.05)),
}
"""The drawn parameters (the table in the module docstring)."""
FAILED_THRUSTER_CHANCE = 0.1
"""The chance of ``failed_thruster`` in "random" (any chance in [0, 1] may be asked for)."""

DEFAULT_RANGES: dict[str, tuple[float, float] | float] = {
    **{name: parameter.default for name, parameter in PARAMETERS.items()},
    "failed_thruster": FAILED_THRUSTER_CHANCE,
}
"""The ranges of ``plant_mismatch="random"``."""
BOUNDS = {**{name: parameter.bounds for name, parameter in PARAMETERS.items()},
          "failed_thruster": (0.0, 1.0)}
"""What a range (``failed_thruster``: a chance) may span, per parameter."""

SENSOR_BIASES = {
    "joint_pos_bias": "joint_pos",
    "base_lin_vel_bias": "base_lin_vel",
    "base_ang_vel_bias": "base_ang_vel",
}
"""The drawn sensor biases and the observation group each offsets."""


class PlantDraw(NamedTuple):
    """One episode's plant: every parameter of :data:`PARAMETERS` as an array of its size (the
    nominal plant: scales 1, offsets and biases 0), and ``failed_thruster``, the index of the
    thruster that gives nothing (-1: none)."""

    values: dict[str, np.ndarray]
    failed_thruster: int

    @classmethod
    def nominal(cls) -> PlantDraw:
        """The design model's plant."""
        return cls({name: np.full(parameter.size, parameter.nominal)
                    for name, parameter in PARAMETERS.items()}, -1)

    @property
    def is_nominal(self) -> bool:
        """Whether this is the design model's plant."""
        return self.failed_thruster < 0 and all(
            (self.values[name] == parameter.nominal).all()
            for name, parameter in PARAMETERS.items())

    def as_info(self) -> dict[str, np.ndarray | int]:
        """The drawn plant for ``info["plant"]``: read-only copies, scalars as floats."""
        info: dict[str, np.ndarray | int | float] = {}
        for name, value in self.values.items():
            array = value.copy()
            array.setflags(write=False)
            info[name] = float(array[0]) if PARAMETERS[name].size == 1 else array
        info["failed_thruster"] = self.failed_thruster
        return info


def resolve_mismatch(setting: object) -> dict[str, tuple[float, float] | float] | None:
    """``plant_mismatch`` as the ranges to draw from: None (the design model's plant),
    ``"random"`` (:data:`DEFAULT_RANGES`) or a mapping of some of its names to a range
    ``(low, high)`` (``failed_thruster``: a probability); parameters not named stay nominal.

    Raises:
        ValueError: for an unknown name or preset, a range that is not two finite numbers
            with low <= high inside :data:`BOUNDS`, or a probability outside [0, 1].
    """
    if setting is None:
        return None
    if isinstance(setting, str):
        if setting != "random":
            raise ValueError(f"unknown plant_mismatch preset {setting!r}; valid: ['random'] "
                             "or a mapping of ranges")
        return dict(DEFAULT_RANGES)
    if not isinstance(setting, Mapping):
        raise ValueError(f"plant_mismatch must be None, 'random' or a mapping, got {setting!r}")
    ranges: dict[str, tuple[float, float] | float] = {}
    for name, value in setting.items():
        if name not in BOUNDS:
            raise ValueError(f"unknown plant_mismatch parameter {name!r}; valid: {list(BOUNDS)}")
        low, high = BOUNDS[name]
        if name == "failed_thruster":
            ranges[name] = as_finite_number(value, f"plant_mismatch[{name!r}]", minimum=low,
                                            maximum=high)
            continue
        if not (isinstance(value, tuple | list) and len(value) == 2):
            raise ValueError(f"plant_mismatch[{name!r}] must be a range (low, high), got "
                             f"{value!r}")
        first, second = (as_finite_number(v, f"plant_mismatch[{name!r}]", minimum=low,
                                          maximum=high) for v in value)
        if first > second:
            raise ValueError(f"plant_mismatch[{name!r}] must have low <= high, got {value!r}")
        ranges[name] = (first, second)
    return ranges


def draw_plant(ranges: Mapping[str, tuple[float, float] | float],
               rng: np.random.Generator) -> PlantDraw:
    """One plant from ``ranges`` (as :func:`resolve_mismatch` returns them), drawn with
    ``rng``: every parameter of :data:`PARAMETERS` in order, each uniform in its range
    (nominal where ``ranges`` does not name it, and then no number is drawn for it), then the
    failed thruster."""
    draw = PlantDraw.nominal()
    for name, parameter in PARAMETERS.items():
        if name in ranges:
            low, high = ranges[name]
            draw.values[name][:] = rng.uniform(low, high, parameter.size)
    failed = -1
    chance = ranges.get("failed_thruster", 0.0)
    if chance and rng.uniform() < chance:
        failed = int(rng.integers(mjcf.N_THRUSTERS))
    return PlantDraw(draw.values, failed)


class PlantParameters:
    """The fields of a compiled USM model (with its buoyancy bodies) that a mismatch changes,
    their nominal values, and :meth:`apply`, which writes a draw into them.

    Args:
        model: the env's model (:func:`usm_gym.mjcf.load_spec` with ``buoyancy=True``).
        added_mass: the env's :class:`usm_gym.water.AddedMass`, or None without one.
    """

    def __init__(self, model: mujoco.MjModel, added_mass: AddedMass | None) -> None:
        self._links = np.array([model.body(name).id for name in mjcf.LINK_NAMES])
        self._buoyancy = np.array([model.body(f"buoyancy{name[4:]}").id
                                   for name in mjcf.LINK_NAMES])
        self._hull = np.array([model.geom(name).id for name in mjcf.LINK_NAMES])
        self._thrusters = np.array([model.actuator(name).id for name in mjcf.THRUSTER_NAMES])
        self._servos = np.array([model.actuator(name).id for name in mjcf.SERVO_NAMES])
        self._nominal = {
            "body_mass": model.body_mass[self._links].copy(),
            "body_inertia": model.body_inertia[self._links].copy(),
            "body_ipos": model.body_ipos[self._links].copy(),
            "buoyancy_gravcomp": model.body_gravcomp[self._buoyancy].copy(),
            "buoyancy_pos": model.body_pos[self._buoyancy].copy(),
            "geom_fluid": model.geom_fluid[self._hull].copy(),
            "actuator_gear": model.actuator_gear[self._thrusters].copy(),
            "servo_kp": model.actuator_gainprm[self._servos, 0].copy(),
        }
        self._added_mass = added_mass

    def apply(self, model: mujoco.MjModel, data: mujoco.MjData, draw: PlantDraw) -> None:
        """Write ``draw`` into ``model`` from the nominal values (so draws do not compound):
        masses and inertias scaled, centres moved along each link's x axis, the buoyancy
        bodies' lift rho g V_i (gravcomp - 1 of their own weight) scaled, thruster gears scaled
        (zero for the failed one), servo gains kp over the time-constant scale (tau = damping
        / kp); then ``mj_setConst`` (with ``data``) for the masses' derived quantities (the
        subtree masses the centre of mass is computed with), and last the fluid's drag and
        lift coefficients and its virtual mass, scaled (with the implicit added mass), which
        ``mj_setConst`` would otherwise recompute from the geoms' shapes."""
        values, nominal = draw.values, self._nominal
        links, buoyancy, hull = self._links, self._buoyancy, self._hull
        model.body_mass[links] = nominal["body_mass"] * values["mass_scale"]
        model.body_inertia[links] = nominal["body_inertia"] * values["mass_scale"][:, None]
        model.body_ipos[links] = nominal["body_ipos"]
        model.body_ipos[links, 0] += values["com_offset"]
        model.body_gravcomp[buoyancy] = 1.0 + (nominal["buoyancy_gravcomp"] - 1.0) * values[
            "buoyancy_scale"]
        model.body_pos[buoyancy] = nominal["buoyancy_pos"]
        model.body_pos[buoyancy, 0] += values["cob_offset"]
        gear = nominal["actuator_gear"] * values["thrust_gain"][:, None]
        if draw.failed_thruster >= 0:
            gear[draw.failed_thruster] = 0.0
        model.actuator_gear[self._thrusters] = gear
        kp = nominal["servo_kp"] / values["servo_time_constant_scale"]
        model.actuator_gainprm[self._servos, 0] = kp
        model.actuator_biasprm[self._servos, 1] = -kp
        mujoco.mj_setConst(model, data)
        fluid = nominal["geom_fluid"].copy()
        fluid[:, DRAG_AND_LIFT_COEFFICIENTS] *= values["drag_scale"][0]
        fluid[:, FLUID_VIRTUAL_INERTIA] *= values["added_mass_scale"][0]
        model.geom_fluid[hull] = fluid
        if self._added_mass is not None:
            self._added_mass.scale(values["added_mass_scale"][0])
