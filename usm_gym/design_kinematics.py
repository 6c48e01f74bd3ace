"""The controller's design model as a private MuJoCo model: the kinematics of
:mod:`usm_gym.kinematics` computed by MuJoCo's C routines (as mink does).

:mod:`usm_gym.kinematics` is the documented reference implementation of the thesis's equations;
:class:`DesignKinematics` gives the same quantities (``tests/test_design_kinematics.py`` holds
them equal to 1e-10) several times faster, which matters because the reference policy runs
inside every step of a residual-RL environment.

The private model is compiled from the same MJCF as the robot (without the simulation's
buoyancy bodies) and never touches the plant's ``MjData``. MuJoCo computes the kinematics, the
mass matrix and the Jacobians; the thesis's quantities built from them (the GJM, the centres,
the restoring forces, B(q)) are the compiled kernels of :mod:`usm_gym.design_kernels`, the same
the compiled controllers call. Its base sits at the world origin
with the identity orientation, so MuJoCo's world coordinates *are* the base frame F_0: no
z-up/z-down mapping happens here, and results in F_I are rotated by ^IR_0 at the end.
"""

from __future__ import annotations

import mujoco
import numpy as np

from usm_gym import design_kernels, kinematics, mjcf
from usm_gym.robot import RobotModel, load_robot
from usm_gym.water import AddedMass


class DesignKinematics:
    """Kinematic queries on the design model at one joint configuration.

    Call :meth:`set_configuration` once per control step, then any of the queries; each is
    computed at most once per configuration.

    Args:
        robot: the design model whose variant (with or without restoring forces) to compile;
            :func:`~usm_gym.robot.load_robot`'s default when None.
        added_mass_coefficient: C_a of the water the GJM accounts for (the hydrodynamic GJM,
            zero momentum of body plus entrained water, :class:`usm_gym.water.AddedMass`);
            None: the rigid body's GJM of the thesis.
    """

    def __init__(
        self, robot: RobotModel | None = None, added_mass_coefficient: float | None = None
    ) -> None:
        self.robot = load_robot() if robot is None else robot
        self.model = mjcf.load_model(restoring=self.robot.restoring)
        self.data = mujoco.MjData(self.model)
        model = self.model
        self.added_mass_coefficient = added_mass_coefficient
        self._added_mass = None
        if added_mass_coefficient is not None:
            self._added_mass = AddedMass(model, added_mass_coefficient, self.robot.water_density)
        root = model.joint(mjcf.ROOT_JOINT)
        self._root_qpos = int(root.qposadr[0])
        base_dof = int(root.dofadr[0])
        self._base_dof = base_dof
        self._joint_qpos = np.array([model.joint(n).qposadr[0] for n in mjcf.JOINT_NAMES])
        self._joint_dofs = np.array([int(model.joint(n).dofadr[0]) for n in mjcf.JOINT_NAMES])
        self._base_body = model.body(mjcf.LINK_NAMES[0]).id
        self._ee_site = model.site(mjcf.EE_SITE).id
        self._cob_sites = np.array([model.site(n).id for n in mjcf.COB_SITE_NAMES])
        self._thruster_sites = np.array([model.site(n).id for n in mjcf.THRUSTER_NAMES])
        self._volume_weights = self.robot.volumes / self.robot.volumes.sum()
        robot = self.robot
        self._weight = float(robot.gravity * robot.total_mass)
        self._buoyancy = float(robot.water_density * robot.gravity * robot.volumes.sum())
        self._jacobian = np.zeros((6, model.nv))
        self._mass_matrix = np.zeros((model.nv, model.nv))
        self.data.qpos[self._root_qpos : self._root_qpos + 7] = [0, 0, 0, 1, 0, 0, 0]
        self._jacobians_0: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None
        self._momentum_rows = np.zeros((6, 6 + self.robot.n_joints))
        self._centers: tuple[np.ndarray, np.ndarray] | None = None
        self._thrust_matrix: np.ndarray | None = None

    @property
    def thruster_sites(self) -> np.ndarray:
        """Site ids of the thrusters in the design model (their poses in ``data`` are in F_0)."""
        return self._thruster_sites

    def set_configuration(self, q: np.ndarray) -> None:
        """Joint positions q [rad], shape (8,); runs MuJoCo's forward kinematics once."""
        if q.shape != (self.robot.n_joints,) or not np.isfinite(q).all():
            raise ValueError(f"q must be a finite array of shape (8,), got {q!r}")
        data = self.data
        data.qpos[self._joint_qpos] = q
        mujoco.mj_kinematics(self.model, data)
        mujoco.mj_comPos(self.model, data)
        self._jacobians_0 = None
        self._centers = None
        self._thrust_matrix = None

    def generalized_jacobian(self, R_I0: np.ndarray) -> np.ndarray:
        """J*(q, ^IR_0) in F_I, shape (6, 8): as :func:`usm_gym.kinematics.generalized_jacobian`.

        From MuJoCo's mass matrix M (plus the added mass M_A for the hydrodynamic GJM) and the
        end-effector Jacobian J = [J_b, J_q] (base and joint columns): zero base momentum,
        M_bb nu_b + M_bq qdot = 0, gives the base motion nu_b = -M_bb^-1 M_bq qdot and
        J* = J_q - J_b M_bb^-1 M_bq (eq. 3.5), in F_0
        (:func:`~usm_gym.design_kernels.free_floating_jacobians`); then rotated into F_I.
        """
        gjm_0 = self._free_floating_jacobians()[0]
        J = np.empty((6, self.robot.n_joints))
        J[:3] = R_I0 @ gjm_0[:3]
        J[3:] = R_I0 @ gjm_0[3:]
        return J

    def base_angular_jacobian(self, R_I0: np.ndarray) -> np.ndarray:
        """Base angular velocity in F_I per joint rate at zero momentum, shape (3, 8): the
        angular rows of :func:`usm_gym.kinematics.free_floating_base_jacobian`,
        -R_I0 [M_bb^-1 M_bq]_angular (section 3.1.1)."""
        return R_I0 @ self._free_floating_jacobians()[1]

    def base_jacobian(self) -> np.ndarray:
        """J_g^0(q) in F_0, shape (6, 8): as :func:`usm_gym.kinematics.base_jacobian` (eq. 2.11),
        the joint columns of MuJoCo's end-effector Jacobian with the base held."""
        return self._free_floating_jacobians()[2].copy()

    def center_jacobians(self) -> tuple[np.ndarray, np.ndarray]:
        """Fixed-base Jacobians of the total COM and COB in F_0, (3, 8) each: as
        :func:`usm_gym.kinematics.center_jacobians` (MuJoCo's subtree-COM Jacobian of the base,
        and the volume-weighted COB sites' Jacobians, joint columns)."""
        model, data = self.model, self.data
        com = np.zeros((3, model.nv))
        mujoco.mj_jacSubtreeCom(model, data, com, self._base_body)
        cob, site = np.zeros((3, model.nv)), np.zeros((3, model.nv))
        for weight, site_id in zip(self._volume_weights, self._cob_sites, strict=True):
            mujoco.mj_jacSite(model, data, site, None, site_id)
            cob += weight * site
        return com[:, self._joint_dofs], cob[:, self._joint_dofs]

    def end_effector_position(self) -> np.ndarray:
        """^0p_E [m], (3,)."""
        return self.data.site_xpos[self._ee_site].copy()

    def equilibrium_aware_jacobian(self, R_I0: np.ndarray) -> np.ndarray:
        """J_eq in F_I, (3, 8): as :func:`usm_gym.kinematics.equilibrium_aware_jacobian`
        (:func:`~usm_gym.design_kernels.equilibrium_aware_jacobian`)."""
        com, cob = self.mass_and_buoyancy_centers()
        return design_kernels.equilibrium_aware_jacobian(
            np.ascontiguousarray(R_I0, dtype=np.float64), self.base_jacobian()[:3],
            *self.center_jacobians(), self.end_effector_position(), com, cob,
            self.momentum_matrix(),
        )

    def momentum_matrix(self) -> np.ndarray:
        """Momentum in F_0 per (v_0, omega_0, qdot), shape (6, 14): as
        :func:`usm_gym.kinematics.momentum_matrix`, the base rows of MuJoCo's mass matrix M
        (plus the added mass M_A for the hydrodynamic GJM) with the base at identity, so that
        the world's axes are F_0's (the free joint's linear velocity is the origin's, its
        angular velocity the body's, and its rows the momentum about the origin)."""
        self._free_floating_jacobians()
        return self._momentum_rows.copy()

    def mass_and_buoyancy_centers(self) -> tuple[np.ndarray, np.ndarray]:
        """Total COM and COB in F_0 [m], (3,) each (eq. 3.17-3.20)."""
        if self._centers is None:
            data = self.data
            self._centers = design_kernels.mass_and_buoyancy_centers(
                data.subtree_com, data.site_xpos, self._base_body, self._cob_sites,
                self._volume_weights,
            )
        return self._centers

    def restoring_forces(self, R_I0: np.ndarray) -> np.ndarray:
        """^0g(^IR_0, q) in F_0, shape (6,) [N, N m]: as
        :func:`usm_gym.kinematics.restoring_forces` (eq. 3.13-3.16)."""
        com, cob = self.mass_and_buoyancy_centers()
        return design_kernels.restoring_forces(
            np.ascontiguousarray(R_I0, dtype=np.float64), com, cob, self._weight, self._buoyancy
        )

    def thrust_configuration_matrix(self) -> np.ndarray:
        """B(q) in F_0, shape (6, 7): as :func:`usm_gym.kinematics.thrust_configuration_matrix`
        (eq. 3.55-3.58); column i is (direction, position x direction) of thruster i."""
        if self._thrust_matrix is None:
            data = self.data
            self._thrust_matrix = design_kernels.thrust_matrix(
                data.site_xmat, data.site_xpos, self._thruster_sites
            )
        return self._thrust_matrix

    def _free_floating_jacobians(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(J*_0, base angular Jacobian, J_g^0) in F_0 at this configuration, once each."""
        if self._jacobians_0 is None:
            model, data = self.model, self.data
            mujoco.mj_crb(model, data)
            mujoco.mj_fullM(model, data, self._mass_matrix)
            jacobian = self._jacobian
            mujoco.mj_jacSite(model, data, jacobian[:3], jacobian[3:], self._ee_site)
            M = self._mass_matrix
            if self._added_mass is not None:
                M = M + self._added_mass.matrix(data)
            base = slice(self._base_dof, self._base_dof + 6)
            self._momentum_rows = np.hstack([M[base, base], M[base][:, self._joint_dofs]])
            self._jacobians_0 = design_kernels.free_floating_jacobians(
                np.ascontiguousarray(M), jacobian[:3], jacobian[3:], self._base_dof,
                self._joint_dofs,
            )
        return self._jacobians_0


class ReferenceKinematics:
    """The same queries as :class:`DesignKinematics` from the pure-numpy reference
    implementation (:mod:`usm_gym.kinematics`): slower, and the documented equations."""

    def __init__(
        self, robot: RobotModel | None = None, added_mass_coefficient: float | None = None
    ) -> None:
        self.robot = load_robot() if robot is None else robot
        self.added_mass_coefficient = added_mass_coefficient
        self._q = np.zeros(self.robot.n_joints)

    def set_configuration(self, q: np.ndarray) -> None:
        """Joint positions q [rad], shape (8,)."""
        self._q = kinematics.joint_positions(self.robot, q).copy()

    def generalized_jacobian(self, R_I0: np.ndarray) -> np.ndarray:
        """J*(q, ^IR_0) in F_I, shape (6, 8) (eq. 3.1-3.12)."""
        return kinematics.generalized_jacobian(
            self.robot, self._q, R_I0, self.added_mass_coefficient
        )

    def base_angular_jacobian(self, R_I0: np.ndarray) -> np.ndarray:
        """Base angular velocity in F_I per joint rate at zero momentum, shape (3, 8)."""
        return kinematics.free_floating_base_jacobian(
            self.robot, self._q, R_I0, self.added_mass_coefficient
        )[3:]

    def base_jacobian(self) -> np.ndarray:
        """J_g^0(q) in F_0, shape (6, 8) (eq. 2.11)."""
        return kinematics.base_jacobian(self.robot, self._q)

    def mass_and_buoyancy_centers(self) -> tuple[np.ndarray, np.ndarray]:
        """Total COM and COB in F_0 [m] (eq. 3.17-3.20)."""
        return kinematics.mass_and_buoyancy_centers(self.robot, self._q)

    def center_jacobians(self) -> tuple[np.ndarray, np.ndarray]:
        """Fixed-base Jacobians of the total COM and COB in F_0, (3, 8) each."""
        return kinematics.center_jacobians(self.robot, self._q)

    def end_effector_position(self) -> np.ndarray:
        """^0p_E [m], (3,)."""
        return kinematics.forward_kinematics(self.robot, self._q).ee_position

    def equilibrium_aware_jacobian(self, R_I0: np.ndarray) -> np.ndarray:
        """J_eq in F_I, (3, 8) (:func:`usm_gym.kinematics.equilibrium_aware_jacobian`)."""
        return kinematics.equilibrium_aware_jacobian(
            self.robot, self._q, R_I0, self.added_mass_coefficient
        )

    def restoring_forces(self, R_I0: np.ndarray) -> np.ndarray:
        """^0g(^IR_0, q) in F_0, shape (6,) (eq. 3.13-3.16)."""
        return kinematics.restoring_forces(self.robot, self._q, R_I0)

    def momentum_matrix(self) -> np.ndarray:
        """Momentum in F_0 per (v_0, omega_0, qdot), (6, 14)
        (:func:`usm_gym.kinematics.momentum_matrix`)."""
        return kinematics.momentum_matrix(self.robot, self._q, self.added_mass_coefficient)

    def thrust_configuration_matrix(self) -> np.ndarray:
        """B(q) in F_0, shape (6, 7) (eq. 3.55-3.58)."""
        return kinematics.thrust_configuration_matrix(self.robot, self._q)


KINEMATICS_BACKENDS = {"mujoco": DesignKinematics, "numpy": ReferenceKinematics}
"""Interchangeable implementations of the design model's queries, by name."""
