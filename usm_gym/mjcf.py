"""Loading the USM's MJCF into MuJoCo, with the variants the thesis simulates.

The XML in ``envs_assets/usm`` is the single source of truth for the robot. The variants are
edits made through :class:`mujoco.MjSpec` at load time, never second copies of the XML:

* ``restoring=False``: every link's COM on its centre line (COM z = 0), the thesis's model
  "without restoring forces" (section 4.5).
* ``buoyancy=True``: a welded 1 g body at each link's centre of buoyancy whose gravity
  compensation lifts rho * g * V_i there. MuJoCo has no buoyancy of its own, and this way it is
  applied inside ``mj_step``, for every substep.
* ``hydrodynamics=False``: MuJoCo's fluid model off (density and viscosity zero).
"""

from __future__ import annotations

from functools import cache
from importlib import resources

import mujoco
import numpy as np

N_JOINTS = 8
N_THRUSTERS = 7
LINK_NAMES = tuple(f"link{i}" for i in range(N_JOINTS + 1))
JOINT_NAMES = tuple(f"joint{i}" for i in range(1, N_JOINTS + 1))
COB_SITE_NAMES = tuple(f"cob{i}" for i in range(N_JOINTS + 1))
THRUSTER_NAMES = tuple(f"thruster{i}" for i in range(1, N_THRUSTERS + 1))
SERVO_NAMES = tuple(f"servo{i}" for i in range(1, N_JOINTS + 1))
JOINT_POS_SENSORS = tuple(f"{name}_pos" for name in JOINT_NAMES)
JOINT_VEL_SENSORS = tuple(f"{name}_vel" for name in JOINT_NAMES)
ROOT_JOINT = "root"
EE_SITE = "ee"
KEYFRAMES = ("home", "twitch")
BUOYANCY_BODY_MASS = 1e-3
"""Mass [kg] of each welded buoyancy body (its own weight is cancelled by its gravcomp)."""


def asset_path(name: str = "scene.xml") -> str:
    """Path of a file in ``envs_assets/usm`` (works from an installed wheel too)."""
    path = resources.files("envs_assets").joinpath("usm", name)
    if not path.is_file():
        available = sorted(p.name for p in resources.files("envs_assets").joinpath("usm").iterdir())
        raise ValueError(f"no asset {name!r}; available: {available}")
    return str(path)


def load_spec(
    restoring: bool = True, buoyancy: bool = False, hydrodynamics: bool = True
) -> mujoco.MjSpec:
    """The scene (robot in water) as an editable spec, with the requested variant applied."""
    spec = mujoco.MjSpec.from_file(asset_path("scene.xml"))
    if not restoring:
        remove_restoring_offsets(spec)
    if buoyancy:
        add_buoyancy_bodies(spec)
    if not hydrodynamics:
        spec.option.density = 0.0
        spec.option.viscosity = 0.0
    return spec


def load_model(
    restoring: bool = True, buoyancy: bool = False, hydrodynamics: bool = True
) -> mujoco.MjModel:
    """Compile the scene with the requested variant; see the module docstring for the flags."""
    return load_spec(restoring, buoyancy, hydrodynamics).compile()


@cache
def keyframe_joint_positions(name: str = "twitch") -> np.ndarray:
    """Joint positions q [rad], shape (8,) and read-only, of one of the MJCF's :data:`KEYFRAMES`.

    ``"twitch"`` is q0 of thesis eq. 4.3, (0, 5, 0, -5, 0, 5, 0, -5) deg, where every episode
    starts; ``"home"`` is the straight robot (a kinematic singularity).
    """
    if name not in KEYFRAMES:
        raise ValueError(f"unknown keyframe {name!r}; valid: {list(KEYFRAMES)}")
    model = load_model()
    addresses = [model.joint(joint).qposadr[0] for joint in JOINT_NAMES]
    q = model.key(name).qpos[addresses].copy()
    q.setflags(write=False)
    return q


def remove_restoring_offsets(spec: mujoco.MjSpec) -> None:
    """Put every link's COM on the link's centre line (COM z = 0, thesis section 4.5)."""
    for name in LINK_NAMES:
        body = spec.body(name)
        body.ipos = [body.ipos[0], body.ipos[1], 0.0]


def link_volumes(spec_or_model: mujoco.MjSpec | mujoco.MjModel) -> np.ndarray:
    """Displaced volume of each link [m^3], shape (9,), from the ``link_volumes`` custom numeric."""
    return np.array(spec_or_model.numeric("link_volumes").data, dtype=np.float64)


def add_buoyancy_bodies(spec: mujoco.MjSpec) -> None:
    """Add a welded body at each COB site that carries rho * g * V_i of lift.

    ``gravcomp`` applies an upward force of ``gravcomp * m * g`` at the body's COM. With
    ``gravcomp = rho * V_i / m + 1`` on a body of mass ``m``, the net force on it is rho * g * V_i
    upward at the COB: its own weight is cancelled, so only its (tiny) inertia is added. Each
    carries a 1 mm sphere in MuJoCo's ellipsoid fluid model with every coefficient zero, so
    that no fluid force acts on it, its 2 mg virtual mass aside (a body without such a geom
    would get the inertia-box model's drag, about 0.1 N in all at 0.5 m/s, on a point that is
    not in the water).
    """
    volumes = link_volumes(spec)
    density = spec.option.density
    for name, cob_name, volume in zip(LINK_NAMES, COB_SITE_NAMES, volumes, strict=True):
        cob = spec.site(cob_name)
        body = spec.body(name).add_body(name=f"buoyancy{name[4:]}", pos=cob.pos)
        body.ipos = [0.0, 0.0, 0.0]
        body.mass = BUOYANCY_BODY_MASS
        body.explicitinertial = True
        body.inertia = [1e-8, 1e-8, 1e-8]
        body.gravcomp = density * volume / BUOYANCY_BODY_MASS + 1.0
        body.add_geom(
            type=mujoco.mjtGeom.mjGEOM_SPHERE,
            size=[1e-3, 0.0, 0.0],
            density=0.0,
            contype=0,
            conaffinity=0,
            group=5,
            fluid_ellipsoid=1,
            fluid_coefs=[0.0] * 5,
        )
