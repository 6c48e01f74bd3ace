"""End-effector reference trajectories (pure numpy).

A trajectory gives, at time t [s], the reference as an offset from the end-effector's pose at the
start of the episode, in F_I: position offset [m], velocity [m/s], orientation offset (rotation
vector of ^IR_d ^IR_E(0)^T) [rad] and angular velocity [rad/s]. Position references are integrals
of the velocity references (thesis eq. 4.4-4.6).

* :func:`thesis_maneuver`: the thesis's back-left-up maneuver (section 4.4).
* :func:`random_reachable_trajectory`: smooth trajectories that the free-floating robot can
  follow, made by moving its joints and recording where the end-effector goes.
* :class:`SampledTrajectory` and :class:`FunctionTrajectory`: user-supplied arrays or callables.
"""

from __future__ import annotations

import abc
import dataclasses
from collections.abc import Callable
from typing import NamedTuple

import numpy as np

from usm_gym import kinematics
from usm_gym.robot import RobotModel
from usm_gym.spatial import rotation_from_vector, rotation_vector
from usm_gym.validation import as_finite_array, as_rotation_matrix


class ReferencePoint(NamedTuple):
    """The reference at one instant, as offsets from the start pose, in F_I (shapes (3,))."""

    position: np.ndarray
    velocity: np.ndarray
    rotation: np.ndarray
    angular_velocity: np.ndarray

    def stacked(self) -> np.ndarray:
        """The four parts as one (12,) array."""
        return np.concatenate(self)


class Trajectory(abc.ABC):
    """A reference trajectory; ``start`` and ``end`` [s] bound the motion (for the phase)."""

    start: float
    end: float

    @abc.abstractmethod
    def __call__(self, t: float) -> ReferencePoint:
        """The reference at time ``t`` [s]."""

    def phase(self, t: float) -> float:
        """Fraction of the motion done at time ``t``: 0 before ``start``, 1 after ``end``."""
        if self.end <= self.start:
            return float(t >= self.start)
        return float(np.clip((t - self.start) / (self.end - self.start), 0.0, 1.0))

    def sample(self, times: np.ndarray) -> np.ndarray:
        """The stacked reference (k, 12) at each of ``times`` (k,)."""
        return np.array([self(float(t)).stacked() for t in times])


@dataclasses.dataclass(frozen=True)
class SmoothTrapezoidTrajectory(Trajectory):
    """Straight-line motion with a trapezoidal velocity profile and cosine-smoothed ramps.

    The velocity rises as (1 - cos) over ``ramp`` seconds from ``start``, cruises, and falls over
    the last ``ramp`` seconds before ``end``; position and orientation offsets reach
    ``displacement`` and ``rotation`` at ``end`` and hold them.

    Attributes:
        displacement: (3,) total position change in F_I [m].
        start: motion start [s].
        end: motion end [s].
        ramp: duration of each velocity ramp [s], at most half the motion.
        rotation: (3,) total orientation change as a rotation vector in F_I [rad].
    """

    displacement: np.ndarray
    start: float = 1.0
    end: float = 7.0
    ramp: float = 1.0
    rotation: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(3))

    def __post_init__(self) -> None:
        object.__setattr__(
            self, "displacement", as_finite_array(self.displacement, (3,), "displacement")
        )
        object.__setattr__(self, "rotation", as_finite_array(self.rotation, (3,), "rotation"))
        if not 0.0 < self.ramp <= 0.5 * (self.end - self.start):
            raise ValueError(
                f"need 0 < ramp <= (end - start) / 2, got ramp={self.ramp}, "
                f"start={self.start}, end={self.end}"
            )

    @property
    def peak_speed(self) -> float:
        """Largest speed of the position reference [m/s]."""
        return float(np.linalg.norm(self.displacement)) / (self.end - self.start - self.ramp)

    def __call__(self, t: float) -> ReferencePoint:
        fraction, rate = self._profile(t)
        return ReferencePoint(
            self.displacement * fraction,
            self.displacement * rate,
            self.rotation * fraction,
            self.rotation * rate,
        )

    def _profile(self, t: float) -> tuple[float, float]:
        """Fraction s(t) in [0, 1] of the motion done, and its rate ds/dt [1/s]."""
        start, end, ramp = self.start, self.end, self.ramp
        total = end - start - ramp  # integral of the unit-height velocity shape
        if t <= start:
            return 0.0, 0.0
        if t >= end:
            return 1.0, 0.0
        if t < start + ramp:
            tau = t - start
            shape = 0.5 * (1.0 - np.cos(np.pi * tau / ramp))
            area = 0.5 * (tau - ramp / np.pi * np.sin(np.pi * tau / ramp))
        elif t > end - ramp:
            sigma = end - t
            shape = 0.5 * (1.0 - np.cos(np.pi * sigma / ramp))
            area = total - 0.5 * (sigma - ramp / np.pi * np.sin(np.pi * sigma / ramp))
        else:
            shape = 1.0
            area = 0.5 * ramp + (t - start - ramp)
        return area / total, shape / total


THESIS_DISPLACEMENT_SUM = 0.566
"""Sum of the three axis changes of the thesis maneuver [m] (56.6 cm, section 4.4)."""


def thesis_maneuver(speed_scale: float = 1.0, size_scale: float = 1.0) -> SmoothTrapezoidTrajectory:
    """The thesis's reference maneuver (section 4.4): end-effector back, left and up.

    From rest at the twitch configuration, the motion starts at t = 1 s and is over by t = 7 s;
    each axis changes by 0.566 / 3 m toward -x, -y, -z in F_I (z down: up), with 1 s velocity
    ramps, a peak speed of 6.5 cm/s (3.8 cm/s per axis). The thesis describes the maneuver only
    in words; reading its 56.6 cm as the sum of three equal axis changes is the
    reading the free-floating kinematics can reach.

    Args:
        speed_scale: > 1 compresses the motion into ``6 / speed_scale`` seconds from t = 1 s,
            < 1 stretches it.
        size_scale: scales the displacement (and so the speeds).
    """
    if speed_scale <= 0.0 or size_scale <= 0.0:
        raise ValueError(f"scales must be positive, got {speed_scale}, {size_scale}")
    duration = 6.0 / speed_scale
    return SmoothTrapezoidTrajectory(
        displacement=np.full(3, -size_scale * THESIS_DISPLACEMENT_SUM / 3.0),
        start=1.0,
        end=1.0 + duration,
        ramp=duration / 6.0,
    )


class SampledTrajectory(Trajectory):
    """A trajectory given by samples, linearly interpolated and held after the last one.

    Args:
        times: (k,) increasing sample times [s], k >= 2.
        positions: (k, 3) position offsets [m].
        velocities: (k, 3) [m/s]; central differences of ``positions`` when omitted.
        rotations: (k, 3) orientation offsets as rotation vectors [rad]; zero when omitted.
        angular_velocities: (k, 3) [rad/s]; differences of ``rotations`` when omitted.
    """

    def __init__(
        self,
        times: np.ndarray,
        positions: np.ndarray,
        velocities: np.ndarray | None = None,
        rotations: np.ndarray | None = None,
        angular_velocities: np.ndarray | None = None,
    ) -> None:
        times = np.asarray(times, dtype=np.float64)
        if times.ndim != 1 or times.size < 2 or np.any(np.diff(times) <= 0.0):
            raise ValueError(f"times must be an increasing 1-D array of >= 2 samples, got {times}")
        k = times.size
        positions = as_finite_array(positions, (k, 3), "positions")
        rotations = (
            np.zeros((k, 3))
            if rotations is None
            else as_finite_array(rotations, (k, 3), "rotations")
        )
        if velocities is None:
            velocities = np.gradient(positions, times, axis=0)
        if angular_velocities is None:
            angular_velocities = np.gradient(rotations, times, axis=0)
        velocities = as_finite_array(velocities, (k, 3), "velocities")
        angular_velocities = as_finite_array(angular_velocities, (k, 3), "angular_velocities")
        self.times = times
        self.values = np.hstack([positions, velocities, rotations, angular_velocities])
        moving = np.flatnonzero(
            np.any(np.abs(self.values[:, 3:6]) > 0.0, axis=1)
            | np.any(np.abs(self.values[:, 9:]) > 0.0, axis=1)
        )
        self.start = float(times[moving[0]]) if moving.size else float(times[0])
        self.end = float(times[moving[-1]]) if moving.size else float(times[0])

    def __call__(self, t: float) -> ReferencePoint:
        if t >= self.times[-1]:
            values = self.values[-1].copy()
            values[3:6] = 0.0
            values[9:] = 0.0
        else:
            values = np.array([np.interp(t, self.times, column) for column in self.values.T])
        return ReferencePoint(values[0:3], values[3:6], values[6:9], values[9:12])


class FunctionTrajectory(Trajectory):
    """A trajectory from a callable ``t -> (position, velocity)`` or ``t -> ReferencePoint``.

    Args:
        function: deterministic in ``t``; positions and velocities are (3,) offsets in F_I.
        start: motion start [s], for the phase.
        end: motion end [s], for the phase.
    """

    def __init__(self, function: Callable[[float], object], start: float, end: float) -> None:
        self.function = function
        self.start = float(start)
        self.end = float(end)

    def __call__(self, t: float) -> ReferencePoint:
        value = self.function(t)
        if isinstance(value, ReferencePoint):
            parts = tuple(value)
        elif isinstance(value, tuple) and len(value) == 2:
            parts = (*value, np.zeros(3), np.zeros(3))
        else:
            raise ValueError(
                "a trajectory callable must return (position, velocity) or a ReferencePoint, "
                f"got {type(value).__name__}"
            )
        names = ReferencePoint._fields
        return ReferencePoint(
            *(as_finite_array(p, (3,), n) for p, n in zip(parts, names, strict=True))
        )


def minimum_jerk(fraction: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Minimum-jerk blend s = 10 u^3 - 15 u^4 + 6 u^5 and ds/du, for u in [0, 1]."""
    u = np.clip(fraction, 0.0, 1.0)
    return u**3 * (10.0 - 15.0 * u + 6.0 * u**2), 30.0 * u**2 * (1.0 - u) ** 2


def random_joint_path(
    robot: RobotModel,
    rng: np.random.Generator,
    q0: np.ndarray,
    *,
    start: float = 1.0,
    duration: float = 6.0,
    segments: int = 2,
    max_joint_change: float = 0.25,
) -> Callable[[float], np.ndarray]:
    """A smooth random joint motion ``t -> q`` [rad], at rest before ``start`` and after it ends.

    Draws ``segments`` configurations, each within ``max_joint_change`` [rad] per joint of the
    previous one and inside 80 % of the joint range, joined by minimum-jerk motions of equal
    length over ``duration`` seconds.
    """
    q0 = kinematics.joint_positions(robot, q0)
    if segments < 1 or duration <= 0.0:
        raise ValueError(f"need segments >= 1 and duration > 0, got {segments}, {duration}")
    middle = 0.5 * (robot.joint_upper + robot.joint_lower)
    half_range = 0.4 * (robot.joint_upper - robot.joint_lower)
    waypoints = [q0]
    for _ in range(segments):
        step = rng.uniform(-max_joint_change, max_joint_change, robot.n_joints)
        waypoints.append(np.clip(waypoints[-1] + step, middle - half_range, middle + half_range))
    segment_time = duration / segments

    def joint_path(t: float) -> np.ndarray:
        index = int(np.clip((t - start) // segment_time, 0, segments - 1))
        blend, _ = minimum_jerk(np.array((t - start - index * segment_time) / segment_time))
        return waypoints[index] + blend * (waypoints[index + 1] - waypoints[index])

    return joint_path


def free_floating_trajectory(
    robot: RobotModel,
    joint_path: Callable[[float], np.ndarray],
    times: np.ndarray,
    base_rotation: np.ndarray | None = None,
) -> SampledTrajectory:
    """The end-effector trajectory of the free-floating robot (zero momentum) moving its joints
    along ``joint_path``, sampled at ``times`` (k,), as offsets from the pose at ``times[0]``.

    The robot starts at rest with ^IR_0 = ``base_rotation`` (identity when None). The base
    rotation is integrated from the reaction
    (:func:`usm_gym.kinematics.free_floating_base_jacobian`, midpoint rule); the base translation
    follows from the fixed total COM. Under zero momentum the result depends only on the path
    in joint space, not on its timing.
    """
    rotation = np.eye(3) if base_rotation is None else as_rotation_matrix(base_rotation)
    q = joint_path(float(times[0]))
    com = kinematics.center_of_mass(robot, q)
    poses = []
    for k, t in enumerate(times):
        q_previous, q = q, joint_path(float(t))
        if k > 0:
            q_middle = joint_path(0.5 * float(times[k - 1] + t))
            base = kinematics.free_floating_base_jacobian(robot, q_middle, rotation)
            rotation = rotation_from_vector(base[3:] @ (q - q_previous)) @ rotation
        link_frames = kinematics.forward_kinematics(robot, q)
        base_position = com - rotation @ kinematics.frames_center_of_mass(robot, link_frames)
        poses.append(
            (rotation @ link_frames.ee_rotation, base_position + rotation @ link_frames.ee_position)
        )
    start_rotation, start_position = poses[0]
    positions = np.array([p for _, p in poses]) - start_position
    rotations = np.array([rotation_vector(R @ start_rotation.T) for R, _ in poses])
    return SampledTrajectory(times, positions, rotations=rotations)


def random_reachable_trajectory(
    robot: RobotModel,
    rng: np.random.Generator,
    q0: np.ndarray,
    *,
    dt: float = 0.05,
    base_rotation: np.ndarray | None = None,
    **path_options: float,
) -> SampledTrajectory:
    """A smooth end-effector trajectory that the free-floating robot can follow exactly:
    :func:`free_floating_trajectory` of a :func:`random_joint_path` from ``q0`` (which takes
    ``path_options``: start, duration, segments, max_joint_change), on a ``dt`` grid from 0 to
    the end of the motion [s], for a robot starting at ^IR_0 = ``base_rotation``."""
    options = {"start": 1.0, "duration": 6.0, **path_options}
    path = random_joint_path(robot, rng, q0, **options)
    end = options["start"] + options["duration"]
    times = np.arange(0.0, end + 0.5 * dt, dt)
    return free_floating_trajectory(robot, path, times, base_rotation)
