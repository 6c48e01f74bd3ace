"""Named queries on a MuJoCo USM simulation, in the controller's frame F_I.

Kept apart from task logic (as dm_control does): this is the only module that finds the robot's
entries in MuJoCo's ``qpos``/``qvel``/``ctrl`` arrays, and it maps every pose and velocity
through :mod:`usm_gym.frames`. (The env's compiled step, :mod:`usm_gym.envs.step_kernels`,
writes ``ctrl`` at the actuator ids :attr:`USMPhysics.servo_actuators` and
:attr:`USMPhysics.thruster_actuators` give it.)
"""

from __future__ import annotations

import mujoco
import numpy as np

from usm_gym import frames, mjcf
from usm_gym.spatial import matrix_to_quat


def compact_index(indices) -> slice | np.ndarray:
    """Indices as a slice when they are consecutive (a view, cheaper to read and write), else as
    an integer array."""
    indices = np.fromiter(indices, dtype=np.int64)
    if np.array_equal(indices, np.arange(indices[0], indices[0] + len(indices))):
        return slice(int(indices[0]), int(indices[-1]) + 1)
    return indices


class USMPhysics:
    """A USM ``MjModel``/``MjData`` pair with named, F_I-valued accessors.

    Args:
        model: a model compiled by :func:`usm_gym.mjcf.load_model`.
        data: its data; a new one when omitted.
    """

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData | None = None) -> None:
        self.model = model
        self.data = mujoco.MjData(model) if data is None else data
        root = model.joint(mjcf.ROOT_JOINT)
        self._root_qpos = int(root.qposadr[0])
        self._root_dof = int(root.dofadr[0])
        joints = [model.joint(name) for name in mjcf.JOINT_NAMES]
        self._joint_qpos = np.array([int(j.qposadr[0]) for j in joints])
        self._joint_dofs = np.array([int(j.dofadr[0]) for j in joints])
        self._servos = compact_index(model.actuator(name).id for name in mjcf.SERVO_NAMES)
        self._thrusters = compact_index(model.actuator(name).id for name in mjcf.THRUSTER_NAMES)
        self._base_body = model.body(mjcf.LINK_NAMES[0]).id
        self._ee_site = model.site(mjcf.EE_SITE).id

    # --- indices ---------------------------------------------------------------------------
    @property
    def base_dofs(self) -> slice:
        """The free joint's 6 dofs in ``qvel``: world-frame linear, then body-frame angular."""
        return slice(self._root_dof, self._root_dof + 6)

    @property
    def servo_actuators(self) -> np.ndarray:
        """Actuator ids (indices into ``ctrl``) of the eight joint servos, in joint order."""
        return np.arange(self.model.nu)[self._servos]

    @property
    def thruster_actuators(self) -> np.ndarray:
        """Actuator ids (indices into ``ctrl``) of the seven thrusters, in Table A.3's order."""
        return np.arange(self.model.nu)[self._thrusters]

    @property
    def joint_dofs(self) -> np.ndarray:
        """Indices of joint1..joint8 in ``qvel``."""
        return self._joint_dofs

    @property
    def ee_site(self) -> int:
        """Site id of the end-effector."""
        return self._ee_site

    # --- state -----------------------------------------------------------------------------
    def joint_positions(self) -> np.ndarray:
        """q [rad], shape (8,)."""
        return self.data.qpos[self._joint_qpos].copy()

    def joint_velocities(self) -> np.ndarray:
        """qdot [rad/s], shape (8,)."""
        return self.data.qvel[self._joint_dofs].copy()

    def base_rotation(self) -> np.ndarray:
        """^IR_0, orientation of the base frame in F_I, shape (3, 3)."""
        return frames.world_rotation_to_inertial(self.data.xmat[self._base_body].reshape(3, 3))

    def base_position(self) -> np.ndarray:
        """Origin of the base frame in F_I [m], shape (3,)."""
        return frames.world_vector_to_inertial(self.data.xpos[self._base_body])

    def base_velocity_body(self) -> tuple[np.ndarray, np.ndarray]:
        """Linear [m/s] and angular [rad/s] velocity of the base frame, in the base frame F_0."""
        qvel = self.data.qvel[self.base_dofs]
        R_W0 = self.data.xmat[self._base_body].reshape(3, 3)
        return R_W0.T @ qvel[:3], qvel[3:].copy()

    def site_pose(self, site: int | str) -> tuple[np.ndarray, np.ndarray]:
        """Rotation (3, 3) and position (3,) [m] of a site in F_I."""
        index = self.model.site(site).id if isinstance(site, str) else site
        rotation = frames.world_rotation_to_inertial(self.data.site_xmat[index].reshape(3, 3))
        return rotation, frames.world_vector_to_inertial(self.data.site_xpos[index])

    def ee_pose(self) -> tuple[np.ndarray, np.ndarray]:
        """^IR_E and ^Ip_E [m] of the end-effector frame."""
        return self.site_pose(self._ee_site)

    def ee_twist(self) -> np.ndarray:
        """End-effector twist (v [m/s], omega [rad/s]) in F_I, shape (6,)."""
        jacobian = self.site_jacobian(self._ee_site)
        return jacobian @ self.data.qvel

    def site_jacobian(self, site: int) -> np.ndarray:
        """(6, nv) Jacobian of a site's twist (v, omega) in F_I with respect to ``qvel``."""
        linear = np.zeros((3, self.model.nv))
        angular = np.zeros((3, self.model.nv))
        mujoco.mj_jacSite(self.model, self.data, linear, angular, site)
        return np.vstack([frames.R_IW @ linear, frames.R_IW @ angular])

    # --- setting the state -----------------------------------------------------------------
    def set_configuration(
        self,
        q: np.ndarray,
        R_I0: np.ndarray | None = None,
        p_I0: np.ndarray | None = None,
    ) -> None:
        """Put the robot at rest in joint configuration ``q`` with base pose (R_I0, p_I0) in F_I.

        Velocities are zeroed and the servo setpoints set to ``q``; kinematics are recomputed.
        """
        R_I0 = np.eye(3) if R_I0 is None else R_I0
        p_I0 = np.zeros(3) if p_I0 is None else p_I0
        data = self.data
        data.qvel[:] = 0.0
        data.qacc[:] = 0.0
        data.act[:] = 0.0
        data.qpos[self._root_qpos : self._root_qpos + 3] = frames.inertial_vector_to_world(p_I0)
        R_W0 = frames.inertial_rotation_to_world(np.asarray(R_I0, dtype=np.float64))
        data.qpos[self._root_qpos + 3 : self._root_qpos + 7] = matrix_to_quat(R_W0)
        data.qpos[self._joint_qpos] = q
        data.ctrl[self._servos] = q
        data.ctrl[self._thrusters] = 0.0
        mujoco.mj_forward(self.model, data)

    def set_servo_targets(self, q_target: np.ndarray) -> None:
        """Servo setpoints [rad], shape (8,)."""
        self.data.ctrl[self._servos] = q_target

    def set_thrusts(self, thrusts: np.ndarray) -> None:
        """Thruster forces [N] along each thruster's +x, shape (7,)."""
        self.data.ctrl[self._thrusters] = thrusts
