"""The reference policy's whole control step compiled with numba, for one observation or a batch.

:meth:`baselines.policies.ReferencePolicy.predict` with its default kind of settings (the
MuJoCo design model, weighted damped least squares with the joint-limit weights, any feedback,
3- or 6-DOF tasks, the rigid or the hydrodynamic GJM, attitude damping on or off) runs as one
compiled call that loops over the batch: per observation the design model's kinematics through
MuJoCo's C functions (:mod:`usm_gym.mujoco_c`: ``mj_kinematics``, ``mj_comPos``, ``mj_crb``,
``mj_fullM``, ``mj_jacSite``, on a private ``MjData`` of the design model), the GJM
(eq. 3.5), the task velocity (eq. 3.27, 3.29), the joint-limit weights (eq. 3.52, 3.54), the
weighted DLS solve with adaptive damping (eq. 3.43-3.45), the joint-rate scaling and the attitude
step of :mod:`baselines.compiled_attitude`. The numpy path of the policy (its ``_act``) stays
the reference: ``tests/test_compiled_reference.py`` holds the two equal to 1e-10 over random
observations, episode states and batches. :data:`COMPILED_SETTINGS` says which settings it
covers; other settings, or a platform where MuJoCo's library is not found, use the numpy path.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import mujoco
import numba
import numpy as np

from baselines.allocation import ALLOCATION_EPSILON, ALLOCATION_LAMBDA_N
from baselines.compiled_attitude import (
    _cholesky_factor,
    _cholesky_solve,
    _cholesky_substitute,
    _matmul,
    _quaternion,
    _symmetric_eigen,
    attitude_thrust_actions,
)
from usm_gym import mjcf, mujoco_c
from usm_gym.water import AddedMass, composite_added_mass

if TYPE_CHECKING:
    from baselines.policies import ReferencePolicy

COMPILED_SETTINGS = {
    "kinematics": ("mujoco",),
    "ik": ("weighted_dls",),
    "stabilize": (False,),
    "servo_compensation": (False,),
}
"""The settings the compiled step covers (and ``lambda_min`` > 0, which keeps the normal matrix
of the weighted DLS positive definite); the others run the numpy path."""
FEEDBACK_CODES = {"none": 0, "velocity": 1, "position": 2}
OBSERVATION_FIELDS = (
    "joint_pos", "base_quat", "base_ang_vel", "ee_pos", "ee_quat", "ee_twist", "ref_pos",
    "ref_vel", "ref_quat", "ref_ang_vel", "phase",
)
"""The observation entries the step reads, passed as start indices (-1: not in this env)."""


def is_compilable(policy: ReferencePolicy) -> bool:
    """Whether the compiled step covers this policy's settings on this platform."""
    covered = all(getattr(policy, name) in values for name, values in COMPILED_SETTINGS.items())
    return covered and policy.lambda_min > 0.0 and mujoco_c.c_functions() is not None


class CompiledReferenceStep:
    """The compiled control step of a :class:`~baselines.policies.ReferencePolicy` and the
    per-environment state it keeps (attitude-damping switch, last joint-limit gradient).

    Args:
        policy: a policy whose settings :func:`is_compilable` accepts.
    """

    def __init__(self, policy: ReferencePolicy) -> None:
        functions = mujoco_c.c_functions()
        if functions is None or not is_compilable(policy):
            raise ValueError("the compiled reference step does not cover these settings")
        design, robot = policy.design, policy.robot
        model = design.model
        self._data = data = mujoco.MjData(model)  # private: the numpy path keeps design.data
        data.qpos[:] = design.data.qpos
        root = model.joint(mjcf.ROOT_JOINT)
        base_dof = int(root.dofadr[0])
        joint_dofs = np.array([int(model.joint(n).dofadr[0]) for n in mjcf.JOINT_NAMES])
        joint_qpos = np.array([int(model.joint(n).qposadr[0]) for n in mjcf.JOINT_NAMES])
        coefficient = design.added_mass_coefficient
        added_mass = AddedMass(model, 0.0 if coefficient is None else coefficient,
                               robot.water_density)
        self._passive = np.zeros(model.nv)  # the kernel's bias output: zero at qvel = 0
        structure = policy.structure
        self._settings = (
            policy.task_dof, FEEDBACK_CODES[policy.feedback], policy.attitude_damping,
            coefficient is not None,
            np.array([
                policy.position_gain, policy.orientation_gain, policy.epsilon,
                policy.lambda_max, policy.lambda_w, policy.lambda_min, policy.limit_alpha,
                robot.max_joint_speed, policy.attitude_kp, policy.attitude_kd,
                *policy.hydrostatic_forces, ALLOCATION_EPSILON, ALLOCATION_LAMBDA_N,
            ]),
            np.array([structure[name].start if name in structure else -1
                      for name in OBSERVATION_FIELDS]),
            robot.joint_lower, robot.joint_upper, robot.max_thrust,
        )
        self._design = (
            functions.kinematics, functions.comPos, functions.crb, functions.fullM,
            functions.jacSite, model._address, data._address, data.qpos, joint_qpos, base_dof,
            joint_dofs, np.zeros((model.nv, model.nv)),
            np.zeros((3, model.nv)), np.zeros((3, model.nv)), data.subtree_com, data.site_xmat,
            data.site_xpos,
            model.body(mjcf.LINK_NAMES[0]).id, model.site(mjcf.EE_SITE).id,
            np.array([model.site(n).id for n in mjcf.COB_SITE_NAMES]),
            robot.volumes / robot.volumes.sum(), design.thruster_sites,
            added_mass.kernel_arguments(data, data.M, self._passive),
        )
        self._keep = (model, data)  # the addresses stay valid while this lives
        self.action_size = policy.action_size
        self.reset()

    def reset(self, indices: np.ndarray | None = None) -> None:
        """Forget the episode state of the environments ``indices`` (all when None)."""
        if indices is None:
            self._attitude_on = np.zeros(0, dtype=np.bool_)
            self._limit_magnitude = np.zeros((0, mjcf.N_JOINTS))
            self._limit_known = np.zeros(0, dtype=np.bool_)
            return
        indices = indices[indices < len(self._attitude_on)]
        self._attitude_on[indices] = False
        self._limit_known[indices] = False

    def episode_state(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Copies of the per-environment state: attitude-damping switches (n,), last joint-limit
        gradient magnitudes (n, 8) and whether each is known (n,)."""
        return self._attitude_on.copy(), self._limit_magnitude.copy(), self._limit_known.copy()

    def restore(self, state: tuple[np.ndarray, np.ndarray, np.ndarray]) -> None:
        """Continue from an :meth:`episode_state`."""
        self._attitude_on, self._limit_magnitude, self._limit_known = (x.copy() for x in state)

    def __reduce__(self):
        raise TypeError(
            "a CompiledReferenceStep holds addresses into its own MjData and cannot be copied; "
            "copy or pickle the ReferencePolicy, which rebuilds it"
        )

    def __call__(self, batch: np.ndarray) -> np.ndarray:
        """Actions (n, action_size) for observations (n, obs_dim), float64."""
        n = len(batch)
        if n > len(self._attitude_on):
            grow = n - len(self._attitude_on)
            self._attitude_on = np.concatenate([self._attitude_on, np.zeros(grow, np.bool_)])
            self._limit_known = np.concatenate([self._limit_known, np.zeros(grow, np.bool_)])
            self._limit_magnitude = np.vstack(
                [self._limit_magnitude, np.zeros((grow, mjcf.N_JOINTS))]
            )
        actions = np.zeros((n, self.action_size))
        _reference_actions(
            np.ascontiguousarray(batch, dtype=np.float64), actions, self._attitude_on,
            self._limit_magnitude, self._limit_known, *self._settings, *self._design,
        )
        return actions


@numba.njit(cache=True, error_model="numpy")
def _reference_actions(
    batch, actions, attitude_on, limit_magnitude, limit_known, task_dof, feedback,
    attitude_damping, hydrodynamic, settings, fields, joint_lower, joint_upper, max_thrust,
    kinematics, com_pos, crb, full_m, jac_site, model_address, data_address, qpos, joint_qpos,
    base_dof, joint_dofs, full, jacp, jacr, subtree_com, site_xmat, site_xpos,
    base_body, ee_site, cob_sites, volume_weights, thruster_sites, added_mass_arguments,
):  # pragma: no cover - compiled; ReferencePolicy._act is the reference it is tested against
    """ReferencePolicy._act for every row of ``batch``, writing ``actions`` and the state."""
    n_joints = joint_qpos.shape[0]
    for row in range(batch.shape[0]):
        observation = batch[row]
        q = observation[fields[0] : fields[0] + n_joints]
        for i in range(n_joints):
            qpos[joint_qpos[i]] = q[i]
        mujoco_c.call_model_data(kinematics, model_address, data_address)
        mujoco_c.call_model_data(com_pos, model_address, data_address)
        mujoco_c.call_model_data(crb, model_address, data_address)
        if hydrodynamic:  # M + M_A into the design data's M, which mj_crb rewrites each time
            composite_added_mass(*added_mass_arguments)
        mujoco_c.call_full_m(full_m, model_address, data_address, full.ctypes.data)
        mujoco_c.call_jac_site(jac_site, model_address, data_address, jacp.ctypes.data,
                               jacr.ctypes.data, ee_site)
        R_I0 = _rotation(observation[fields[1] : fields[1] + 4])
        J = _generalized_jacobian(full, jacp, jacr, base_dof, joint_dofs, R_I0, task_dof)
        t_dot = _task_velocity(observation, fields, feedback, task_dof, settings[0], settings[1])
        weights = _limit_weights(
            q, joint_lower, joint_upper, settings[6], limit_magnitude[row], limit_known[row]
        )
        limit_known[row] = True
        rates = _weighted_dls(J, t_dot, weights, settings[4], settings[2], settings[3],
                              settings[5])
        peak = 0.0
        for i in range(n_joints):
            actions[row, i] = rates[i] / settings[7]
            peak = max(peak, abs(actions[row, i]))
        if peak > 1.0:
            for i in range(n_joints):
                actions[row, i] /= peak
        if attitude_damping and (attitude_on[row] or observation[fields[10]] >= 1.0):
            attitude_on[row] = True
            com = subtree_com[base_body].copy()
            cob = np.zeros(3)
            for k in range(cob_sites.shape[0]):
                for c in range(3):
                    cob[c] += volume_weights[k] * site_xpos[cob_sites[k], c]
            omega = observation[fields[2] : fields[2] + 3].copy()
            thrusts = attitude_thrust_actions(
                R_I0, omega, com, cob, site_xmat, site_xpos, thruster_sites, max_thrust,
                settings[8], settings[9], settings[10], settings[11], settings[12],
                settings[13],
            )
            for i in range(thrusts.shape[0]):
                actions[row, n_joints + i] = thrusts[i]


@numba.njit(cache=True, error_model="numpy")
def _rotation(quat):  # pragma: no cover - compiled
    """Rotation matrix of a quaternion (w, x, y, z), normalised first (as mju_quat2Mat)."""
    norm = math.sqrt(quat[0] ** 2 + quat[1] ** 2 + quat[2] ** 2 + quat[3] ** 2)
    w, x, y, z = quat[0] / norm, quat[1] / norm, quat[2] / norm, quat[3] / norm
    ww, xx, yy, zz = w * w, x * x, y * y, z * z
    R = np.empty((3, 3))
    R[0, 0], R[1, 1], R[2, 2] = ww + xx - yy - zz, ww - xx + yy - zz, ww - xx - yy + zz
    R[0, 1], R[1, 0] = 2.0 * (x * y - w * z), 2.0 * (x * y + w * z)
    R[0, 2], R[2, 0] = 2.0 * (x * z + w * y), 2.0 * (x * z - w * y)
    R[1, 2], R[2, 1] = 2.0 * (y * z - w * x), 2.0 * (y * z + w * x)
    return R


@numba.njit(cache=True, error_model="numpy")
def _generalized_jacobian(
    full, jacp, jacr, base_dof, joint_dofs, R_I0, task_dof
):  # pragma: no cover - compiled
    """J* = J_q - J_b M_bb^-1 M_bq (eq. 3.5) in F_0, rotated into F_I; its first task_dof rows."""
    n_joints = joint_dofs.shape[0]
    factor = _cholesky_factor(full[base_dof : base_dof + 6, base_dof : base_dof + 6])
    J0 = np.empty((6, n_joints))
    jacobian = np.empty((6, full.shape[0]))
    jacobian[:3], jacobian[3:] = jacp, jacr
    for j in range(n_joints):  # M_bb factored once, solved for each column of M_bq
        column = _cholesky_substitute(factor, full[base_dof : base_dof + 6, joint_dofs[j]])
        for r in range(6):
            value = jacobian[r, joint_dofs[j]]
            for b in range(6):
                value -= jacobian[r, base_dof + b] * column[b]
            J0[r, j] = value
    J = np.zeros((task_dof, n_joints))
    for block in range(task_dof // 3):
        for r in range(3):
            for j in range(n_joints):
                for k in range(3):
                    J[3 * block + r, j] += R_I0[r, k] * J0[3 * block + k, j]
    return J


@numba.njit(cache=True, error_model="numpy")
def _task_velocity(
    observation, fields, feedback, task_dof, gain, gain_o
):  # pragma: no cover - compiled
    """Commanded task velocity (eq. 3.27, 3.29), as ReferencePolicy._task_velocity."""
    t_dot = np.empty(task_dof)
    ref_vel, twist = fields[7], fields[5]
    for c in range(3):
        desired = observation[ref_vel + c]
        if feedback == 1:
            t_dot[c] = 2.0 * desired - observation[twist + c]
        elif feedback == 2:
            t_dot[c] = desired + gain * (observation[fields[6] + c] - observation[fields[3] + c])
        else:
            t_dot[c] = desired
    if task_dof == 6:
        error = np.zeros(3)
        if feedback == 2:
            R_d = _rotation(observation[fields[8] : fields[8] + 4])
            R_E = _rotation(observation[fields[4] : fields[4] + 4])
            error = _rotation_vector(_matmul(R_d, R_E.T))
        for c in range(3):
            desired = observation[fields[9] + c]
            if feedback == 1:
                t_dot[3 + c] = 2.0 * desired - observation[twist + 3 + c]
            else:
                t_dot[3 + c] = desired + gain_o * error[c]
    return t_dot


@numba.njit(cache=True, error_model="numpy")
def _rotation_vector(R):  # pragma: no cover - compiled
    """Axis times angle of a rotation (as usm_gym.spatial.rotation_vector)."""
    quat = _quaternion(R)
    sin_half = math.sqrt(quat[1] ** 2 + quat[2] ** 2 + quat[3] ** 2)
    if sin_half < 1e-12:
        return 2.0 * quat[1:]
    return quat[1:] * (2.0 * math.atan2(sin_half, quat[0]) / sin_half)


@numba.njit(cache=True, error_model="numpy")
def _limit_weights(q, lower, upper, alpha, magnitude, known):  # pragma: no cover - compiled
    """Joint-limit weights of eq. 3.54 (as joint_limit_weights with offset), updating the
    stored gradient magnitude; every joint counts as approaching when none is ``known``."""
    weights = np.zeros(q.shape[0])
    for i in range(q.shape[0]):
        span = upper[i] - lower[i]
        current = abs(alpha * span**3 * (2.0 * q[i] - upper[i] - lower[i])
                      / ((q[i] - upper[i]) ** 2 * (q[i] - lower[i]) ** 2))
        if not known or current >= magnitude[i]:
            weights[i] = current
        magnitude[i] = current
    return weights


@numba.njit(cache=True, error_model="numpy")
def _weighted_dls(
    J, t_dot, weights, lambda_w, epsilon, lambda_max, lambda_min
):  # pragma: no cover - compiled
    """Weighted damped least squares (eq. 3.43-3.45), as ik.weighted_damped_least_squares with a
    positive definite normal matrix (lambda_min > 0)."""
    m, n = J.shape
    sigma_min = 0.0
    if m <= n:
        values, _ = _symmetric_eigen(_matmul(J, J.T))
        sigma_min = math.sqrt(max(values.min(), 0.0))
    damping = 0.0
    if sigma_min < epsilon:
        damping = (1.0 - (sigma_min / epsilon) ** 2) * lambda_max**2
    normal = _matmul(J.T, J)
    rhs = np.zeros(n)
    for i in range(n):
        normal[i, i] += max(damping, lambda_min**2) + lambda_w**2 * weights[i]
        for r in range(m):
            rhs[i] += J[r, i] * t_dot[r]
    return _cholesky_solve(normal, rhs)
