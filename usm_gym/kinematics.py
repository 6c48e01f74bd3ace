"""Kinematics of the free-floating USM (thesis chapter 2 and sections 3.1, 3.2.1-3.2.2, 3.5).

Pure numpy: the functions take a :class:`~usm_gym.robot.RobotModel` and joint positions ``q``
(shape (n,), rad) and never touch MuJoCo. Twists and wrenches stack the linear part first:
``(v, omega)`` and ``(f, m)``. Frames: F_0 is the base link's frame, F_i link i's, F_E the
end-effector's and F_I the inertial frame (z down); ``R_I0`` is the base's orientation in F_I.
"""

from __future__ import annotations

from functools import cache
from typing import NamedTuple

import numpy as np

from usm_gym.robot import RobotModel
from usm_gym.spatial import cross, inverse_3x3, rotate, skew
from usm_gym.validation import as_finite_array, as_rotation_matrix
from usm_gym.water import strip_theory_added_inertia

_IDENTITY = np.eye(3)


class LinkFrames(NamedTuple):
    """Poses of every link frame and of F_E in the base frame F_0 (eq. 2.1-2.3).

    Attributes:
        rotations: (n + 1, 3, 3) ^0R_i for i = 0..n (``rotations[0]`` is the identity).
        positions: (n + 1, 3) ^0p_i [m], the origin of F_i, on joint i's axis.
        ee_rotation: (3, 3) ^0R_E.
        ee_position: (3,) ^0p_E [m].
    """

    rotations: np.ndarray
    positions: np.ndarray
    ee_rotation: np.ndarray
    ee_position: np.ndarray


def forward_kinematics(robot: RobotModel, q: np.ndarray) -> LinkFrames:
    """Poses of all link frames and the end-effector in F_0 (eq. 2.2-2.3).

    ^{i-1}T_i(q_i) rotates about joint i's axis and translates by the fixed offset ^{i-1}p_i; the
    chain product gives ^0T_i and ^0T_E = ^0T_n ^nT_E.
    """
    return _forward_kinematics(robot, joint_positions(robot, q))


def link_coms(robot: RobotModel, frames: LinkFrames) -> np.ndarray:
    """Centre of mass of every link in F_0 [m], shape (n + 1, 3) (eq. 3.18)."""
    return frames.positions + rotate(frames.rotations, robot.coms)


def link_cobs(robot: RobotModel, frames: LinkFrames) -> np.ndarray:
    """Centre of buoyancy of every link in F_0 [m], shape (n + 1, 3) (eq. 3.20)."""
    return frames.positions + rotate(frames.rotations, robot.cobs)


def joint_axes(robot: RobotModel, frames: LinkFrames) -> np.ndarray:
    """Unit rotation axis k_i of every joint in F_0, shape (n, 3)."""
    return rotate(frames.rotations[1:], robot.joint_axes)


def spatial_jacobian(robot: RobotModel, q: np.ndarray) -> np.ndarray:
    """Spatial geometric Jacobian J_g^S in F_0, shape (6, n) (eq. 2.7-2.10).

    Column i is the base joint twist X'_i = Ad(^0T_i) X_i^i = (p_i x k_i, k_i): the twist of the
    point at F_0's origin produced by a unit rate of joint i.
    """
    frames = _forward_kinematics(robot, joint_positions(robot, q))
    axes = joint_axes(robot, frames)
    return np.vstack([cross(frames.positions[1:], axes).T, axes.T])


def base_jacobian(robot: RobotModel, q: np.ndarray) -> np.ndarray:
    """Base geometric Jacobian J_g^0, shape (6, n) (eq. 2.5, 2.11).

    Maps joint rates to ^0v_{0,E}: the end-effector's velocity relative to the base, expressed in
    F_0. J_g^0 = [[I, -S(^0p_E)], [0, I]] J_g^S, whose columns are (k_i x (p_E - p_i), k_i); it is
    also J_m of eq. 3.2 when expressed in F_I.
    """
    frames = _forward_kinematics(robot, joint_positions(robot, q))
    return _base_jacobian(joint_axes(robot, frames), frames.positions[1:], frames.ee_position)


def end_effector_jacobian(robot: RobotModel, q: np.ndarray) -> np.ndarray:
    """End-effector (body) geometric Jacobian J_g^E, shape (6, n) (eq. 2.6, 2.12).

    Maps joint rates to ^Ev_{0,E}, the end-effector's velocity relative to the base expressed in
    F_E: J_g^E = Ad(^ET_0) J_g^S = blockdiag(^ER_0, ^ER_0) J_g^0.
    """
    frames = _forward_kinematics(robot, joint_positions(robot, q))
    jacobian = _base_jacobian(joint_axes(robot, frames), frames.positions[1:], frames.ee_position)
    R_E0 = frames.ee_rotation.T
    return np.vstack([R_E0 @ jacobian[:3], R_E0 @ jacobian[3:]])


def generalized_jacobian(
    robot: RobotModel,
    q: np.ndarray,
    R_I0: np.ndarray,
    added_mass_coefficient: float | None = None,
) -> np.ndarray:
    """Generalized Jacobian J*(q, ^IR_0), shape (6, n) (eq. 3.1-3.12).

    Maps joint rates to the end-effector twist (^Iv_E, ^Iomega_E) in F_I of the free-floating robot
    with zero linear and angular momentum: the base moves so that momentum stays zero. With
    ``added_mass_coefficient`` (C_a), the hydrodynamic GJM: zero momentum of the body plus the
    water it entrains (strip-theory added mass, :func:`hydrodynamic_base_motion`).

    J* = J^_m - J^_s I_s^-1 I_m (3.5): the fixed-base J_m (3.2) plus J_s (3.3) times the base motion
    that zero momentum forces (see :func:`_zero_momentum_base_motion`). All vectors are taken about
    the base link's COM r_0 and expressed in F_0; the result is rotated into F_I at the end, since
    J* depends on ^IR_0 only through that rotation.
    """
    R_I0 = as_rotation_matrix(R_I0, "R_I0")
    frames = _forward_kinematics(robot, joint_positions(robot, q))
    motion = _zero_momentum_base_motion(robot, frames, added_mass_coefficient)
    axes, joints, base_com, base_velocity, base_rate = motion
    ee = frames.ee_position - base_com  # p_0r
    jacobian = np.empty((6, robot.n_joints))
    # J* = J_m + J_s (v_0, omega_0), with J_m's columns (k_j x (p_r - p_j), k_j)
    jacobian[:3] = R_I0 @ (cross(axes, ee - joints).T + base_velocity - skew(ee) @ base_rate)
    jacobian[3:] = R_I0 @ (axes.T + base_rate)
    return jacobian


def free_floating_base_jacobian(
    robot: RobotModel,
    q: np.ndarray,
    R_I0: np.ndarray,
    added_mass_coefficient: float | None = None,
) -> np.ndarray:
    """Base twist per joint rate at zero momentum, shape (6, n) (section 3.1.1).

    Maps qdot to the velocity of F_0's origin and the base's angular velocity, both in F_I: the
    reaction motion the GJM compensates for. omega_0 = -I_s^-1 I_m qdot, and the base COM moves at
    v_0 = S(r_0g) omega_0 - J_Tw qdot / m_tot (from zero linear momentum). With
    ``added_mass_coefficient``, the momentum includes the entrained water's (as
    :func:`generalized_jacobian`).
    """
    R_I0 = as_rotation_matrix(R_I0, "R_I0")
    frames = _forward_kinematics(robot, joint_positions(robot, q))
    motion = _zero_momentum_base_motion(robot, frames, added_mass_coefficient)
    base_velocity, base_rate = motion[3], motion[4]
    jacobian = np.empty((6, robot.n_joints))
    # the origin sits at -c_0 from the base COM: v_origin = v_0 + omega_0 x (-c_0)
    jacobian[:3] = R_I0 @ (base_velocity + skew(robot.coms[0]) @ base_rate)
    jacobian[3:] = R_I0 @ base_rate
    return jacobian


def _zero_momentum_base_motion(
    robot: RobotModel, frames: LinkFrames, added_mass_coefficient: float | None = None
) -> tuple[np.ndarray, ...]:
    """Base motion per joint rate that keeps linear and angular momentum zero (eq. 3.4-3.12).

    With origin at the base COM r_0 and everything in F_0: omega_0 = -I_s^-1 I_m qdot, with
    I_s = I_w + m_tot S(r_g) S(r_0g) (3.6, read with the product S(r_g) S(r_0g)) and
    I_m = I_phi - S(r_g) J_Tw (3.7); the base COM velocity is v_0 = S(r_0g) omega_0 - J_Tw qdot /
    m_tot. The sums of 3.8-3.12 are evaluated as subtree sums (joint j moves links j..n), the
    same algebra in O(n).

    Returns:
        joint axes k_j (n, 3), joint positions p_j about r_0 (n, 3), r_0 (3,), v_0 per joint rate
        (3, n) and omega_0 per joint rate (3, n).
    """
    sums = _momentum_sums(robot, frames)
    axes, joints, base_com, m_tot, S_g, inertia, J_Tw, I_phi = sums
    if added_mass_coefficient is not None:
        momentum = _momentum_matrix(robot, frames, sums, added_mass_coefficient)
        motion = -np.linalg.solve(momentum[:, :6], momentum[:, 6:])
        return axes, joints, base_com, motion[:3], motion[3:]
    I_s = inertia + m_tot * (S_g @ S_g)  # (3.6), (3.8)
    I_m = I_phi - S_g @ J_Tw  # (3.7)
    base_rate = -inverse_3x3(I_s) @ I_m
    base_velocity = S_g @ base_rate - J_Tw / m_tot
    return axes, joints, base_com, base_velocity, base_rate


def _momentum_sums(robot: RobotModel, frames: LinkFrames) -> tuple:
    """The subtree sums of eq. 3.8-3.12 about the base COM r_0 in F_0: joint axes k_j (n, 3),
    joint positions p_j (n, 3), r_0 (3,), m_tot, S(r_0g), the whole robot's inertia about r_0
    (3, 3), J_Tw (3, n) and I_phi (3, n)."""
    axes = joint_axes(robot, frames)
    base_com = frames.positions[0] + robot.coms[0]
    coms = link_coms(robot, frames) - base_com  # r_i = r_0i (origin at r_0)
    joints = frames.positions[1:] - base_com  # p_j
    rotations = frames.rotations
    inertias = rotations @ robot.inertias @ rotations.transpose(0, 2, 1)

    # Per-link mass, first moment and inertia about r_0, summed over the subtree of each joint.
    masses = robot.masses
    com_skews = skew(coms)
    about_origin = inertias - masses[:, None, None] * (com_skews @ com_skews)
    per_link = np.concatenate(
        [masses[:, None], masses[:, None] * coms, about_origin.reshape(-1, 9)], axis=1
    )
    subtree = np.cumsum(per_link[::-1], axis=0)[::-1]
    subtree_mass, subtree_moment = subtree[:, 0], subtree[:, 1:4]
    subtree_inertia = subtree[:, 4:].reshape(-1, 3, 3)

    m_tot = subtree_mass[0]
    r_g = subtree_moment[0] / m_tot  # r_0g = r_g about r_0
    h = subtree_moment[1:]
    J_Tw = cross(axes, h - subtree_mass[1:, None] * joints).T  # (3.10), (3.12)
    # (3.9): I_phi e_j = A_j k_j + sum_i m_i r_i x (k_j x (r_i - p_j)), with h x (k x p) expanded
    I_phi = (
        rotate(subtree_inertia[1:], axes)
        - axes * (h * joints).sum(axis=1, keepdims=True)
        + joints * (h * axes).sum(axis=1, keepdims=True)
    ).T
    return axes, joints, base_com, m_tot, skew(r_g), subtree_inertia[0], J_Tw, I_phi


def _momentum_matrix(
    robot: RobotModel, frames: LinkFrames, sums: tuple, added_mass_coefficient: float | None
) -> np.ndarray:
    """Momentum (linear; angular about r_0) per (v_0, omega_0, qdot), (6, 6 + n) in F_0, v_0
    the base COM's velocity: the rigid body's, whose elimination of v_0 gives (3.6)-(3.7),
    plus the entrained water's with ``added_mass_coefficient``."""
    axes, _, base_com, m_tot, S_g, inertia, J_Tw, I_phi = sums
    momentum = np.zeros((6, 6 + robot.n_joints))
    momentum[:3, :3] = m_tot * _IDENTITY
    momentum[:3, 3:6] = -m_tot * S_g
    momentum[3:, :3] = m_tot * S_g
    momentum[3:, 3:6] = inertia
    momentum[:3, 6:], momentum[3:, 6:] = J_Tw, I_phi
    if added_mass_coefficient is not None:
        momentum += _fluid_momentum(robot, frames, base_com, axes, added_mass_coefficient)
    return momentum


def momentum_matrix(
    robot: RobotModel, q: np.ndarray, added_mass_coefficient: float | None = None
) -> np.ndarray:
    """Momentum of the robot in F_0 per (v_0, omega_0, qdot), shape (6, 6 + n): linear [kg,
    kg m] and angular about F_0's origin [kg m, kg m^2]; v_0 the velocity of F_0's origin and
    omega_0 the base's angular velocity, both in F_0 (the observation's ``base_lin_vel`` and
    ``base_ang_vel``).

    The rigid body's momentum of eq. 3.4-3.12 (:func:`_momentum_matrix`, about the base COM
    r_0 = c_0) moved to the origin: the columns of v_0 + omega_0 x c_0, the angular rows plus
    c_0 x the linear. With ``added_mass_coefficient`` the entrained water's is added (strip
    theory, as the hydrodynamic GJM counts it). Without outside forces (neutral buoyancy, no
    drag) the linear momentum stays what it was: zero for a robot that started at rest. Its
    linear rows are m_tot (I, -S(^0r_c), J_c) for the rigid body: m_tot times the COM's
    velocity.
    """
    frames = _forward_kinematics(robot, joint_positions(robot, q))
    momentum = _momentum_matrix(robot, frames, _momentum_sums(robot, frames),
                                added_mass_coefficient)
    offset = skew(robot.coms[0])  # c_0: the base COM in F_0
    momentum[:, 3:6] -= momentum[:, :3] @ offset
    momentum[3:] += offset @ momentum[:3]
    return momentum


def _fluid_momentum(
    robot: RobotModel,
    frames: LinkFrames,
    base_com: np.ndarray,
    axes: np.ndarray,
    coefficient: float,
) -> np.ndarray:
    """Momentum of the water each link entrains, (6, 6 + n): linear, then angular about r_0,
    per (v_0, omega_0, qdot), all in F_0.

    Strip theory (:func:`usm_gym.water.strip_theory_added_inertia`): link i's hull, centred at
    c_i with axis a_i (its x), carries m_A,i P_i v(c_i) and I_A,i P_i omega_i with the lateral
    projector P_i = I - a_i a_i^T. Its centre moves at v(c_i) = v_0 + omega_0 x d_i + sum over
    joints j <= i of qdot_j k_j x (c_i - p_j), with d_i = c_i - r_0.
    """
    n = robot.n_joints
    mass, inertia = strip_theory_added_inertia(
        robot.hull_radii, robot.hull_lengths, coefficient, robot.water_density
    )
    centers = frames.positions + rotate(frames.rotations, robot.hull_centers) - base_com
    hull_axes = frames.rotations[:, :, 0]
    lateral = _IDENTITY - hull_axes[:, :, None] * hull_axes[:, None, :]  # (n + 1, 3, 3)
    moves = np.tri(n + 1, n, -1, dtype=bool)  # joint j (0-based) moves links j + 1..n
    joint_points = frames.positions[1:] - base_com
    velocity = np.zeros((n + 1, 3, 6 + n))  # v(c_i) per (v_0, omega_0, qdot)
    velocity[:, :, :3] = _IDENTITY
    velocity[:, :, 3:6] = -skew(centers)
    lever = centers[:, None, :] - joint_points[None, :, :]  # c_i - p_j, (n + 1, n, 3)
    moving_axes = axes[None, :, :] * moves[..., None]  # k_j where joint j moves link i
    velocity[:, :, 6:] = cross(moving_axes, lever).transpose(0, 2, 1)
    rate = np.zeros((n + 1, 3, 6 + n))  # omega_i per (v_0, omega_0, qdot)
    rate[:, :, 3:6] = _IDENTITY
    rate[:, :, 6:] = moving_axes.transpose(0, 2, 1)
    linear = mass[:, None, None] * (lateral @ velocity)
    angular = inertia[:, None, None] * (lateral @ rate) + skew(centers) @ linear
    return np.concatenate([linear.sum(axis=0), angular.sum(axis=0)])


def center_of_mass(robot: RobotModel, q: np.ndarray) -> np.ndarray:
    """Total centre of mass ^0p_cm(q) in F_0 [m], shape (3,) (eq. 3.17-3.18), base included."""
    return frames_center_of_mass(robot, _forward_kinematics(robot, joint_positions(robot, q)))


def frames_center_of_mass(robot: RobotModel, frames: LinkFrames) -> np.ndarray:
    """Total centre of mass in F_0 [m] of already computed link frames (eq. 3.17)."""
    return robot.masses @ link_coms(robot, frames) / robot.total_mass


def center_of_buoyancy(robot: RobotModel, q: np.ndarray) -> np.ndarray:
    """Total centre of buoyancy ^0p_cb(q) in F_0 [m], shape (3,) (eq. 3.19-3.20), base included."""
    return mass_and_buoyancy_centers(robot, q)[1]


def mass_and_buoyancy_centers(robot: RobotModel, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Total COM and COB in F_0 [m] from one forward-kinematics pass (eq. 3.17-3.20): the
    mass-weighted mean of the link COMs and the volume-weighted mean of the link COBs."""
    frames = _forward_kinematics(robot, joint_positions(robot, q))
    cob = robot.volumes @ link_cobs(robot, frames) / robot.volumes.sum()
    return frames_center_of_mass(robot, frames), cob


def restoring_forces(robot: RobotModel, q: np.ndarray, R_I0: np.ndarray) -> np.ndarray:
    """Restoring force vector ^0g(^IR_0, q) in F_0, shape (6,) [N, N m] (eq. 3.13-3.16).

    Gravity W = g m_tot acts at the total COM and buoyancy B = rho g V_tot at the total COB, both
    along F_I's z (down). As in Fossen's convention, g is minus the hydrostatic wrench on the base
    about F_0's origin. The thesis writes ^IR_0 f; the forces, given in F_I, are expressed in F_0
    with ^0R_I = ^IR_0^T.
    """
    R_I0 = as_rotation_matrix(R_I0, "R_I0")
    com, cob = mass_and_buoyancy_centers(robot, q)
    down = R_I0.T[:, 2]  # F_I's z axis in F_0
    weight = robot.gravity * robot.total_mass * down
    buoyancy = -robot.water_density * robot.gravity * robot.volumes.sum() * down
    moment = cross(com, weight) + cross(cob, buoyancy)
    return -np.concatenate([weight + buoyancy, moment])


def thruster_poses(robot: RobotModel, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Thruster poses in F_0: rotations (n_t, 3, 3), positions (n_t, 3) [m] (eq. 3.55, 3.58)."""
    frames = _forward_kinematics(robot, joint_positions(robot, q))
    parent_rotations = frames.rotations[robot.thruster_links]
    positions = frames.positions[robot.thruster_links] + rotate(
        parent_rotations, robot.thruster_positions
    )
    return parent_rotations @ robot.thruster_rotations, positions


def thrust_configuration_matrix(robot: RobotModel, q: np.ndarray) -> np.ndarray:
    """Thrust configuration matrix B(q) in F_0, shape (6, n_t) (eq. 3.55-3.58).

    Column i, b_i = (^0R_ti e_x, ^0p_ti x ^0R_ti e_x), is the wrench on the base about F_0's
    origin from a unit thrust of thruster i; tau = B(q) u (3.59).
    """
    rotations, positions = thruster_poses(robot, q)
    directions = rotations[:, :, 0]
    return np.vstack([directions.T, cross(positions, directions).T])


def joint_positions(robot: RobotModel, q: np.ndarray) -> np.ndarray:
    """Validate joint positions: a finite (n,) array [rad]."""
    return as_finite_array(q, (robot.n_joints,), "q")


def _forward_kinematics(robot: RobotModel, q: np.ndarray) -> LinkFrames:
    n = robot.n_joints
    template, generator, generator_squared, ee_transform = _chain_constants(robot)
    transforms = template.copy()
    chain = transforms[1:]  # ^{i-1}T_i, then ^0T_i in place
    sin, cos = np.sin(q)[:, None, None], np.cos(q)[:, None, None]
    # Rodrigues' formula about each joint axis, after the joint frame's fixed rotation
    chain[:, :3, :3] += sin * generator + (1.0 - cos) * generator_squared
    # ^0T_i = ^0T_1 ... ^{i-1}T_i as an inclusive prefix product (Hillis-Steele scan, log2 n steps)
    step = 1
    while step < n:
        chain[step:] = chain[:-step] @ chain[step:]
        step *= 2
    ee = transforms[n] @ ee_transform
    return LinkFrames(transforms[:, :3, :3], transforms[:, :3, 3], ee[:3, :3], ee[:3, 3])


@cache
def _chain_constants(robot: RobotModel) -> tuple[np.ndarray, ...]:
    """What forward kinematics reuses, per robot.

    Returns the (n + 1, 4, 4) transforms at q = 0 (F_0's identity, then ^{i-1}T_i(0)); the fixed
    joint-frame rotations times S(k_i) and S(k_i)^2, (n, 3, 3) each; and ^nT_E, (4, 4).
    """
    template = np.zeros((robot.n_joints + 1, 4, 4))
    template[:, 3, 3] = 1.0
    template[0, :3, :3] = _IDENTITY
    template[1:, :3, :3] = robot.joint_rotations
    template[1:, :3, 3] = robot.joint_offsets
    generator = skew(robot.joint_axes)
    ee_transform = np.eye(4)
    ee_transform[:3, :3] = robot.ee_rotation
    ee_transform[:3, 3] = robot.ee_position
    return (
        template,
        robot.joint_rotations @ generator,
        robot.joint_rotations @ generator @ generator,
        ee_transform,
    )


def _base_jacobian(axes: np.ndarray, joints: np.ndarray, point: np.ndarray) -> np.ndarray:
    """Columns (k_i x (point - p_i), k_i): J_m of eq. 3.2 for the given point."""
    return np.vstack([cross(axes, point - joints).T, axes.T])


def center_jacobians(robot: RobotModel, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Fixed-base Jacobians of the total COM and COB in F_0, (3, n) each [m/rad]: joint j
    moves the links after it, so column j is sum_{i > j} w_i k_j x (c_i - p_j) with the links'
    mass (COM) or volume (COB) shares w_i (the derivatives of eq. 3.17-3.20)."""
    frames = _forward_kinematics(robot, joint_positions(robot, q))
    axes, joints = joint_axes(robot, frames), frames.positions[1:]
    columns = []
    for points, weights in (
        (link_coms(robot, frames), robot.masses / robot.total_mass),
        (link_cobs(robot, frames), robot.volumes / robot.volumes.sum()),
    ):
        jacobian = np.zeros((3, robot.n_joints))
        for j in range(robot.n_joints):
            moved = slice(j + 1, robot.n_joints + 1)
            lever = weights[moved] @ (points[moved] - joints[j])  # sum w_i (c_i - p_j)
            jacobian[:, j] = np.cross(axes[j], lever)
        columns.append(jacobian)
    return columns[0], columns[1]


def equilibrium_aware_jacobian(
    robot: RobotModel,
    q: np.ndarray,
    R_I0: np.ndarray,
    added_mass_coefficient: float | None = None,
) -> np.ndarray:
    """End-effector velocity in F_I per joint rate [m/s per rad/s], shape (3, n), of the robot
    whose arm moves slowly enough that its base stays at its hydrostatic equilibrium tilt (the
    quasi-static limit; not in the thesis).

    Of the six momentum equations of the GJM (eq. 3.4-3.12), hydrostatics overrides two: the
    restoring moment has no vertical component and no net force acts (neutral buoyancy), so the
    linear momentum and the angular momentum about the vertical stay zero, while the base's
    tilt follows the equilibrium of eq. 3.24 instead of the other two angular equations. The
    equilibrium keeps the COB straight above the COM: with d = ^0p_cb - ^0p_cm and u = d / |d|
    (the vertical, in F_0), keeping u upright as d changes turns the base at the horizontal
    rate W qdot, W = -S(u) (J_cb - J_cm) / |d|. So, in F_0 with the momentum (linear P, angular
    L) per (v_0, omega_0, qdot) of :func:`momentum_matrix` and its locked-arm elimination
    I_s = L_omega - L_v P_v^-1 P_omega, I_m = L_q - L_v P_v^-1 P_q (the thesis's eq. 3.6-3.7):

        omega_0 = W qdot + u s,   s = -u^T (I_s W + I_m) qdot / (u^T I_s u)
        v_0 = -P_v^-1 (P_omega omega_0 + P_q qdot)
        J_eq = ^IR_0 (J_E + v_0 - S(^0p_E) omega_0)

    the heading turning as the vertical angular momentum demands (without that the yaw joints
    would swing the whole arm about the COM: 2-17 times the plant's motion at a random hold)
    and the base moving as the linear momentum demands (with ``added_mass_coefficient``, that
    of body plus entrained water: the COM then moves). Exact where ^IR_0 is the equilibrium
    orientation; the plant's slow response to each joint matches it within a few per cent
    (``tests/test_kinematics.py``). Without restoring forces (d = 0) every momentum equation
    holds and J_eq is the GJM's position rows.
    """
    q = joint_positions(robot, q)
    R_I0 = as_rotation_matrix(R_I0, "R_I0")
    momentum = momentum_matrix(robot, q, added_mass_coefficient)
    linear, angular = momentum[:3], momentum[3:]
    P_v_inv = np.linalg.inv(linear[:, :3])
    I_s = angular[:, 3:6] - angular[:, :3] @ P_v_inv @ linear[:, 3:6]
    I_m = angular[:, 6:] - angular[:, :3] @ P_v_inv @ linear[:, 6:]
    J_cm, J_cb = center_jacobians(robot, q)
    com, cob = mass_and_buoyancy_centers(robot, q)
    offset = cob - com
    length = float(np.linalg.norm(offset))
    if length < 1e-12:
        rate = -np.linalg.solve(I_s, I_m)
    else:
        u = offset / length
        W = -np.cross(u, (J_cb - J_cm).T).T / length
        spin = -u @ (I_s @ W + I_m) / (u @ I_s @ u)
        rate = W + np.outer(u, spin)
    velocity = -P_v_inv @ (linear[:, 3:6] @ rate + linear[:, 6:])
    ee = _forward_kinematics(robot, q).ee_position
    return R_I0 @ (base_jacobian(robot, q)[:3] + velocity - skew(ee) @ rate)
