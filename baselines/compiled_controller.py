"""A controller's whole step as one compiled call per ``predict``, for one observation or a batch.

Per observation: the design model's kinematics through MuJoCo's C functions
(:mod:`usm_gym.mujoco_c`: ``mj_kinematics``, ``mj_comPos``, ``mj_crb``, ``mj_fullM``,
``mj_jacSite`` on a private ``MjData``; plus the added mass for the hydrodynamic GJM), the design
quantities (:func:`baselines.controller_kernels.design_quantities`) and the joint part's
control step (:func:`~baselines.controller_kernels.control_step`), the same kernel the Python
path calls, in one compiled call for the batch; then the thruster part's own compiled kernel
(:mod:`baselines.thrusters`) over the batch, from what the first left it.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, NamedTuple

import mujoco
import numba
import numpy as np

from baselines.controller_kernels import control_step, design_quantities
from usm_gym import mjcf, mujoco_c
from usm_gym.water import AddedMass, composite_added_mass

if TYPE_CHECKING:
    from baselines.controller import Controller


class DesignModel(NamedTuple):
    """What the compiled step reads of its private design model: MuJoCo's C functions and the
    addresses of the model and data, where the joint positions go, the added mass (for the
    hydrodynamic GJM), buffers for the full mass matrix and the site Jacobian, and the ids of
    the end-effector, base body, COB and thruster sites."""

    kinematics: int
    com_pos: int
    crb: int
    full_m: int
    jac_site: int
    jac_subtree_com: int
    model_address: int
    data_address: int
    qpos: np.ndarray
    joint_qpos: np.ndarray
    hydrodynamic: bool
    added_mass_arguments: tuple
    full: np.ndarray
    jacp: np.ndarray
    jacr: np.ndarray
    ee_site: int
    base_dof: int
    joint_dofs: np.ndarray
    subtree_com: np.ndarray
    site_xmat: np.ndarray
    site_xpos: np.ndarray
    base_body: int
    cob_sites: np.ndarray
    volume_weights: np.ndarray
    thruster_sites: np.ndarray
    com_full: np.ndarray
    site_full: np.ndarray


class CompiledStep:
    """The compiled step of a :class:`~baselines.controller.Controller` (with the MuJoCo design
    model); the controller keeps the per-environment state and passes it in.

    Raises:
        ValueError: where MuJoCo's C library is not found.
    """

    def __init__(self, controller: Controller) -> None:
        functions = mujoco_c.c_functions()
        if functions is None:
            raise ValueError("MuJoCo's C library was not found: the step cannot be compiled")
        design, robot = controller.design, controller.robot
        model = design.model
        self._data = data = mujoco.MjData(model)  # private: the Python path keeps design.data
        data.qpos[:] = design.data.qpos
        root = model.joint(mjcf.ROOT_JOINT)
        coefficient = design.added_mass_coefficient
        added_mass = AddedMass(model, 0.0 if coefficient is None else coefficient,
                               robot.water_density)
        self._passive = np.zeros(model.nv)  # the kernel's bias output: zero at qvel = 0
        self._design = DesignModel(
            functions.kinematics, functions.comPos, functions.crb, functions.fullM,
            functions.jacSite, functions.jacSubtreeCom, model._address, data._address, data.qpos,
            np.array([int(model.joint(n).qposadr[0]) for n in mjcf.JOINT_NAMES]),
            coefficient is not None, added_mass.kernel_arguments(data, data.M, self._passive),
            np.zeros((model.nv, model.nv)), np.zeros((3, model.nv)), np.zeros((3, model.nv)),
            model.site(mjcf.EE_SITE).id, int(root.dofadr[0]),
            np.array([int(model.joint(n).dofadr[0]) for n in mjcf.JOINT_NAMES]),
            data.subtree_com, data.site_xmat, data.site_xpos, model.body(mjcf.LINK_NAMES[0]).id,
            np.array([model.site(n).id for n in mjcf.COB_SITE_NAMES]),
            robot.volumes / robot.volumes.sum(), design.thruster_sites,
            np.zeros((3, model.nv)), np.zeros((3, model.nv)),
        )
        self._keep = (model, data)  # the addresses stay valid while this lives

    def __reduce__(self):
        raise TypeError(
            "a CompiledStep holds addresses into its own MjData and cannot be copied; copy or "
            "pickle the controller, which rebuilds it"
        )

    def __call__(self, controller: Controller, batch: np.ndarray, actions: np.ndarray) -> None:
        """Actions (n, action_size) for observations (n, obs_dim) into ``actions``."""
        state = controller.state
        inputs = controller.thruster_inputs(len(batch))
        _batch_actions(
            np.ascontiguousarray(batch, dtype=np.float64), actions, *controller.kernel_settings,
            state.switches, state.limit_magnitude, state.servo_setpoint, state.held, self._design,
            inputs,
        )
        controller.thrust(inputs, actions)


@numba.njit(cache=True, error_model="numpy")
def _batch_actions(
    batch, actions, fields, composition, parts, switches, limit_magnitude, servo_setpoint,
    held, design, inputs,
):  # pragma: no cover - compiled; the same control_step as the Python path
    """The design kinematics and :func:`control_step` for every row of ``batch``; ``design`` a
    :class:`DesignModel`; what the thruster part reads goes to the rows of ``inputs``
    (:class:`baselines.thrusters.ThrusterInputs`)."""
    d = design
    n_joints = d.joint_qpos.shape[0]
    # the equilibrium-aware Jacobian's ingredients (zero and unread by the other Jacobians;
    # mass-centre keeping reads the centre of mass's Jacobian, the fused fix ee)
    com_jacobian, cob_jacobian = np.zeros((3, n_joints)), np.zeros((3, n_joints))
    ee = np.zeros(3)
    momentum = np.zeros((6, 6 + n_joints))
    for row in range(batch.shape[0]):
        observation = batch[row]
        for i in range(n_joints):
            d.qpos[d.joint_qpos[i]] = observation[fields[0] + i]
        mujoco_c.call_model_data(d.kinematics, d.model_address, d.data_address)
        mujoco_c.call_model_data(d.com_pos, d.model_address, d.data_address)
        mujoco_c.call_model_data(d.crb, d.model_address, d.data_address)
        if d.hydrodynamic:  # M + M_A into the design data's M, which mj_crb rewrites each time
            composite_added_mass(*d.added_mass_arguments)
        mujoco_c.call_full_m(d.full_m, d.model_address, d.data_address, d.full.ctypes.data)
        mujoco_c.call_jac_site(d.jac_site, d.model_address, d.data_address, d.jacp.ctypes.data,
                               d.jacr.ctypes.data, d.ee_site)
        gjm, base_angular, fixed, com, cob, B = design_quantities(
            d.full, d.jacp, d.jacr, d.base_dof, d.joint_dofs, d.subtree_com, d.site_xmat,
            d.site_xpos, d.base_body, d.cob_sites, d.volume_weights, d.thruster_sites,
        )
        if composition.center_quantities:
            cob_jacobian[:] = 0.0
            mujoco_c.call_jac_subtree_com(d.jac_subtree_com, d.model_address, d.data_address,
                                          d.com_full.ctypes.data, d.base_body)
            for k in range(d.cob_sites.shape[0]):
                mujoco_c.call_jac_site(d.jac_site, d.model_address, d.data_address,
                                       d.site_full.ctypes.data, 0, d.cob_sites[k])
                for r in range(3):
                    for j in range(n_joints):
                        cob_jacobian[r, j] += d.volume_weights[k] * d.site_full[r, d.joint_dofs[j]]
            for r in range(3):
                for j in range(n_joints):
                    com_jacobian[r, j] = d.com_full[r, d.joint_dofs[j]]
            for r in range(6):
                for j in range(6):
                    momentum[r, j] = d.full[d.base_dof + r, d.base_dof + j]
                for j in range(n_joints):
                    momentum[r, 6 + j] = d.full[d.base_dof + r, d.joint_dofs[j]]
        for r in range(3):
            ee[r] = d.site_xpos[d.ee_site, r]
        control_step(
            observation, fields, composition, parts, gjm, base_angular, fixed, com, cob,
            com_jacobian, cob_jacobian, ee, momentum, switches[row], limit_magnitude[row],
            servo_setpoint[row], held[row], actions[row], inputs.observations[row],
        )
        inputs.com[row, :] = com
        inputs.cob[row, :] = cob
        inputs.thrust_matrix[row, :, :] = B
        inputs.com_jacobian[row, :, :] = com_jacobian
        inputs.momentum[row, :, :] = momentum
