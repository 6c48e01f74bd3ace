"""The controller's design model of the USM (thesis section 4.3, Appendix A), read from the MJCF.

Nothing here is retyped from the thesis: :func:`load_robot` compiles ``envs_assets/usm`` and copies
the numbers out of the compiled :class:`mujoco.MjModel`. The result is an immutable numpy
dataclass that the pure-numpy modules (:mod:`usm_gym.kinematics`, the controllers) work on.
"""

from __future__ import annotations

import dataclasses
from functools import cache

import mujoco
import numpy as np

from usm_gym import mjcf
from usm_gym.spatial import quat_to_matrix


@dataclasses.dataclass(frozen=True, eq=False)
class RobotModel:
    """Kinematic, inertial and hydrostatic parameters of the USM, in SI units and link frames.

    Link ``i`` (0 = base/tail, 8 = head) has frame F_i, with its origin on joint i's axis. Shapes
    use ``n = 8`` joints and ``n_t = 7`` thrusters.

    Attributes:
        joint_offsets: (n, 3) origin of F_i in F_{i-1} [m] (Table A.1, "next link pos.").
        joint_rotations: (n, 3, 3) orientation of F_i in F_{i-1} at q_i = 0 (identity here).
        joint_axes: (n, 3) unit rotation axis of joint i in F_i (odd: z, yaw; even: y, pitch).
        ee_position: (3,) end-effector frame F_E origin in F_n [m].
        ee_rotation: (3, 3) orientation of F_E in F_n.
        masses: (n + 1,) link masses [kg] (Table A.2).
        inertias: (n + 1, 3, 3) inertia tensors about each link's COM, in F_i axes [kg m^2].
        coms: (n + 1, 3) centre of mass of each link in F_i [m] (Table A.1).
        cobs: (n + 1, 3) centre of buoyancy of each link in F_i [m] (Table A.1).
        volumes: (n + 1,) displaced volume of each link [m^3].
        hull_centers: (n + 1, 3) centre of each link's cylindrical hull in F_i [m]; the hull's
            axis is F_i's x.
        hull_radii: (n + 1,) hull radius [m].
        hull_lengths: (n + 1,) hull length [m].
        thruster_links: (n_t,) index of the link each thruster is fixed to (Table A.3).
        thruster_positions: (n_t, 3) thruster origin in its link's frame [m].
        thruster_rotations: (n_t, 3, 3) thruster orientation in its link's frame; thrust along +x.
        joint_lower: (n,) lower joint limits [rad].
        joint_upper: (n,) upper joint limits [rad].
        max_joint_speed: largest commanded joint speed [rad/s].
        max_thrust: (n_t,) largest thrust magnitude of each thruster [N].
        servo_time_constant: first-order time constant of the joint servos [s] (damping / kp).
        water_density: rho [kg/m^3].
        gravity: g [m/s^2].
        restoring: False for the variant without restoring forces (every COM z = 0).
    """

    joint_offsets: np.ndarray
    joint_rotations: np.ndarray
    joint_axes: np.ndarray
    ee_position: np.ndarray
    ee_rotation: np.ndarray
    masses: np.ndarray
    inertias: np.ndarray
    coms: np.ndarray
    cobs: np.ndarray
    volumes: np.ndarray
    hull_centers: np.ndarray
    hull_radii: np.ndarray
    hull_lengths: np.ndarray
    thruster_links: np.ndarray
    thruster_positions: np.ndarray
    thruster_rotations: np.ndarray
    joint_lower: np.ndarray
    joint_upper: np.ndarray
    max_joint_speed: float
    max_thrust: np.ndarray
    servo_time_constant: float
    water_density: float
    gravity: float
    restoring: bool

    def __post_init__(self) -> None:
        for field in dataclasses.fields(self):
            value = getattr(self, field.name)
            if isinstance(value, np.ndarray):
                value.setflags(write=False)

    @property
    def n_joints(self) -> int:
        """Number of joints n."""
        return self.joint_offsets.shape[0]

    @property
    def n_thrusters(self) -> int:
        """Number of thrusters n_t."""
        return self.thruster_positions.shape[0]

    @property
    def total_mass(self) -> float:
        """m_tot [kg], base included."""
        return float(self.masses.sum())

    @property
    def length(self) -> float:
        """Length of the straight robot from the base frame origin to F_E [m]."""
        return float(self.joint_offsets[:, 0].sum() + self.ee_position[0])


@cache
def load_robot(restoring: bool = True) -> RobotModel:
    """Read the design model from the MJCF (``envs_assets/usm/scene.xml``).

    Args:
        restoring: False gives the thesis's model without restoring forces (every COM z = 0).

    Returns:
        The immutable :class:`RobotModel` (cached: one instance per variant).
    """
    return robot_from_model(mjcf.load_model(restoring=restoring), restoring=restoring)


def robot_from_model(model: mujoco.MjModel, restoring: bool) -> RobotModel:
    """Build a :class:`RobotModel` from a compiled USM model (without buoyancy bodies)."""
    link_ids = [_id(model, mujoco.mjtObj.mjOBJ_BODY, name) for name in mjcf.LINK_NAMES]
    joint_ids = [_id(model, mujoco.mjtObj.mjOBJ_JOINT, name) for name in mjcf.JOINT_NAMES]
    for joint_id, link_id in zip(joint_ids, link_ids[1:], strict=True):
        if model.jnt_bodyid[joint_id] != link_id or np.any(model.jnt_pos[joint_id] != 0.0):
            raise ValueError("each joint i must sit at the origin of body link<i>")
    ee_id = _id(model, mujoco.mjtObj.mjOBJ_SITE, mjcf.EE_SITE)
    cob_ids = [_id(model, mujoco.mjtObj.mjOBJ_SITE, name) for name in mjcf.COB_SITE_NAMES]
    thruster_site_ids = [_id(model, mujoco.mjtObj.mjOBJ_SITE, n) for n in mjcf.THRUSTER_NAMES]
    thruster_act_ids = [_id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, n) for n in mjcf.THRUSTER_NAMES]
    servo_ids = [_id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, n) for n in mjcf.SERVO_NAMES]
    link_index = {body_id: i for i, body_id in enumerate(link_ids)}
    dof_ids = model.jnt_dofadr[joint_ids]
    servo_kp = model.actuator_gainprm[servo_ids, 0]
    hull_ids = [_id(model, mujoco.mjtObj.mjOBJ_GEOM, name) for name in mjcf.LINK_NAMES]
    for hull_id, link_id in zip(hull_ids, link_ids, strict=True):
        axis = quat_to_matrix(model.geom_quat[hull_id])[:, 2]
        if model.geom_bodyid[hull_id] != link_id or not np.allclose(np.abs(axis), [1, 0, 0]):
            raise ValueError("each link<i> geom must be a cylinder along body link<i>'s x axis")
    return RobotModel(
        joint_offsets=model.body_pos[link_ids[1:]].copy(),
        joint_rotations=np.array([quat_to_matrix(model.body_quat[i]) for i in link_ids[1:]]),
        joint_axes=model.jnt_axis[joint_ids].copy(),
        ee_position=model.site_pos[ee_id].copy(),
        ee_rotation=quat_to_matrix(model.site_quat[ee_id]),
        masses=model.body_mass[link_ids].copy(),
        inertias=np.array([_inertia_tensor(model, i) for i in link_ids]),
        coms=model.body_ipos[link_ids].copy(),
        cobs=model.site_pos[cob_ids].copy(),
        volumes=mjcf.link_volumes(model),
        hull_centers=model.geom_pos[hull_ids].copy(),
        hull_radii=model.geom_size[hull_ids, 0].copy(),
        hull_lengths=2.0 * model.geom_size[hull_ids, 1],
        thruster_links=np.array([link_index[model.site_bodyid[i]] for i in thruster_site_ids]),
        thruster_positions=model.site_pos[thruster_site_ids].copy(),
        thruster_rotations=np.array(
            [quat_to_matrix(model.site_quat[i]) for i in thruster_site_ids]
        ),
        joint_lower=model.jnt_range[joint_ids, 0].copy(),
        joint_upper=model.jnt_range[joint_ids, 1].copy(),
        max_joint_speed=float(model.numeric("max_joint_speed").data[0]),
        max_thrust=np.abs(model.actuator_ctrlrange[thruster_act_ids]).max(axis=1),
        servo_time_constant=float(np.mean(model.dof_damping[dof_ids] / servo_kp)),
        water_density=float(model.opt.density),
        gravity=float(np.linalg.norm(model.opt.gravity)),
        restoring=restoring,
    )


def _id(model: mujoco.MjModel, kind: mujoco.mjtObj, name: str) -> int:
    index = mujoco.mj_name2id(model, kind, name)
    if index < 0:
        raise ValueError(f"the USM model has no {kind.name[6:].lower()} named {name!r}")
    return index


def _inertia_tensor(model: mujoco.MjModel, body_id: int) -> np.ndarray:
    """Full inertia tensor about the COM in the body frame, from MuJoCo's principal axes."""
    rotation = quat_to_matrix(model.body_iquat[body_id])
    return rotation @ np.diag(model.body_inertia[body_id]) @ rotation.T
