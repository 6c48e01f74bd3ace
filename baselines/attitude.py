"""Quaternion PD control of the base: attitude (thesis section 3.2.7) and full-pose
stationkeeping (Case 0), after Fjellstad and Fossen's singularity-free controller; and keeping
the robot's momentum centre (not in the thesis). Pure numpy."""

from __future__ import annotations

import numpy as np

from usm_gym.spatial import matrix_to_quat, quat_multiply


def quaternion_error(quat: np.ndarray, desired: np.ndarray) -> np.ndarray:
    """h~ = conj(h_d) h (eq. 3.32), unit quaternions (w, x, y, z); identity when h = h_d.

    Its vector part is the same in the desired and the current body frame (it is the axis of
    the error rotation).
    """
    conjugate = desired * np.array([1.0, -1.0, -1.0, -1.0])
    return quat_multiply(conjugate, quat)


def attitude_pd(
    R_I0: np.ndarray,
    R_desired: np.ndarray,
    angular_velocity: np.ndarray,
    kp: float | np.ndarray,
    kd: float | np.ndarray,
    restoring_moment: np.ndarray | None = None,
) -> np.ndarray:
    """Commanded moment m on the base, in the base frame [N m] (eq. 3.33-3.34):

        m = -K_d omega - K_p sgn(eta~) eps~ + g_rot.

    The text writes ^IR_0^T K_p sgn(eta~) eps~; with h~ = conj(h_d) h the error vector eps~ is
    already in the body frame (Fjellstad and Fossen put ^IR_0^T on the position error only).
    sgn(eta~) picks the shorter way round. ``restoring_moment`` is the rotational part of g
    (eq. 3.16, Fossen's sign): adding it cancels the hydrostatic moment.

    h~ = conj(h_d) h is the quaternion of ^dR_0 = ^IR_d^T ^IR_0; taken with eta~ >= 0 (as
    :func:`~usm_gym.spatial.matrix_to_quat` returns it) it already is sgn(eta~) h~.
    """
    error = matrix_to_quat(R_desired.T @ R_I0)  # sgn(eta~) h~, eq. 3.32 and 3.34
    moment = -kd * angular_velocity - kp * error[1:]
    return moment if restoring_moment is None else moment + restoring_moment


def stationkeeping_pd(
    R_I0: np.ndarray,
    position: np.ndarray,
    R_desired: np.ndarray,
    position_desired: np.ndarray,
    body_velocity: np.ndarray,
    kp: float = 200.0,
    ko: float = 400.0,
    kd: float = 50.0,
    restoring: np.ndarray | None = None,
    ki: float = 0.0,
    integral: np.ndarray | None = None,
) -> np.ndarray:
    """Full-pose quaternion PD of the base (thesis Case 0: K_p = 200 I, K_o = 400 I, K_d = 50 I),
    with an optional integral term.

    tau = -K_d nu - (^IR_0^T (K_p (p - p_d) + K_i int (p - p_d) dt), K_o sgn(eta~) eps~) + g, a
    wrench on the base in its frame [N, N m]; ``body_velocity`` nu = (v, omega) of the base in
    its frame, positions and the ``integral`` [m s] in F_I.
    """
    force = -kp * (R_I0.T @ (position - position_desired))
    if integral is not None:
        force = force - ki * (R_I0.T @ integral)
    moment = attitude_pd(R_I0, R_desired, np.zeros(3), ko, 0.0)
    wrench = np.concatenate([force, moment]) - kd * body_velocity
    return wrench if restoring is None else wrench + restoring


def mass_center_keeping(
    R_I0: np.ndarray,
    offset: np.ndarray,
    momentum_velocity: np.ndarray,
    mass_center: np.ndarray,
    angular_velocity: np.ndarray,
    kp: float,
    kd: float,
    ki: float = 0.0,
    integral: np.ndarray | None = None,
    rate_kd: float = 0.0,
    reach_kp: float = 0.0,
    reach_error: np.ndarray | None = None,
    ko: float = 0.0,
    R_hold: np.ndarray | None = None,
) -> np.ndarray:
    """A force on the robot's momentum centre back to where it started, as a base wrench in the
    base frame [N, N m] (not in the thesis; :class:`baselines.MassCenterKeeping`):

        f = -^IR_0^T (K_p e + K_i int e dt) - K_d P / m + K_r (x_0 . e_p) x_0,
        m = ^0r_c x f - K_w omega - K_o sgn(eta~) eps~,

    ``offset`` e and ``integral`` [m, m s] in F_I; ``momentum_velocity`` P / m [m/s] in F_0,
    the robot's linear momentum (:func:`usm_gym.kinematics.momentum_matrix`'s linear rows) over its
    mass; ``mass_center`` ^0r_c [m] in F_0, where the force acts (so it turns nothing);
    ``angular_velocity`` omega [rad/s] in F_0, damped by ``rate_kd`` K_w [N m s]; the reach
    push: ``reach_error`` e_p [m] in F_I, the reference minus the (estimated) end-effector
    position, whose component along the base's x axis x_0 pushes the robot along it with
    ``reach_kp`` K_r [N/m] (the nearly straight arm cannot reach further out along its axis:
    ``benchmarks/current_heading.py``); the attitude hold ``ko`` K_o [N m] toward ``R_hold``
    (3, 3), eq. 3.33's quaternion error: :class:`baselines.MassCenterKeeping` holds the
    hydrostatic equilibrium (eq. 3.24) of the present configuration nearest the attitude at
    the episode's start (a current's moment turns the slender robot off its axis, and the arm
    runs out of reach; ``benchmarks/endurance.py``).
    """
    force = -R_I0.T @ (kp * offset) - kd * momentum_velocity
    if integral is not None:
        force = force - ki * (R_I0.T @ integral)
    if reach_error is not None:
        force[0] += reach_kp * float(R_I0[:, 0] @ reach_error)
    moment = np.cross(mass_center, force) - rate_kd * angular_velocity
    if R_hold is not None:
        moment = moment + attitude_pd(R_I0, R_hold, np.zeros(3), ko, 0.0)
    return np.concatenate([force, moment])
