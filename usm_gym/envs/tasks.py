"""Tasks: what an episode asks of the robot (dm_control's Physics/Task split).

A :class:`Task` owns the reference (its trajectory and the observation groups that carry it),
the reward and the task's part of ``info``. The environment (:class:`usm_gym.envs.USMEnv`) owns
the physics, the action, the sensors and the energy, and asks its task at each step. A new task
is a :class:`Task` subclass plus an environment class that names it in ``task_class``; nothing in
the environment changes.

The registered tasks: :class:`TrackingTask` (3-DOF end-effector position tracking),
:class:`ReachTask` (reach a point and hold it) and :class:`PoseTrackingTask` (6-DOF pose).
"""

from __future__ import annotations

import dataclasses
import inspect
import math
from collections.abc import Callable, Mapping
from typing import ClassVar

import mujoco
import numpy as np

from usm_gym import trajectories
from usm_gym.envs.observations import ObservationGroup
from usm_gym.robot import RobotModel
from usm_gym.spatial import matrix_to_quat, rotation_from_vector
from usm_gym.validation import as_finite_number

TrajectorySetting = (
    str
    | trajectories.Trajectory
    | Callable[[float], object]
    | tuple[np.ndarray, ...]
    | Mapping[str, np.ndarray]
)
TRAJECTORY_NAMES = ("thesis", "random")

POSITION_REFERENCE_GROUPS = (
    ObservationGroup("ref_pos", 3, "m", "F_I", "reference end-effector position"),
    ObservationGroup("ref_vel", 3, "m/s", "F_I", "reference end-effector velocity"),
)
ORIENTATION_REFERENCE_GROUPS = (
    ObservationGroup("ref_quat", 4, "-", "F_I", "reference end-effector orientation (w, x, y, z)"),
    ObservationGroup("ref_ang_vel", 3, "rad/s", "F_I", "reference end-effector angular velocity"),
)
PHASE_GROUP = ObservationGroup("phase", 1, "-", "-", "fraction of the reference motion done, 0..1")

MAX_EPISODE_SECONDS = 3600.0
"""Longest episode accepted [s]: an hour, 180,000 steps at the default 20 ms (the reference is
tabulated per step at reset)."""

TRACKING_WEIGHT = 10.0
"""Default reward weight per metre of position error [1/m]."""
ORIENTATION_WEIGHT = 1.0
"""Default reward weight per radian of orientation error, 6-DOF tasks [1/rad]."""
ENERGY_WEIGHT = 1e-3
"""Default reward weight per joule drawn [1/J]."""
ACTION_RATE_WEIGHT = 1e-2
"""Default reward weight per squared action change."""
MAX_REWARD_WEIGHT = 1e6
"""Largest reward weight (and divergence penalty) accepted: a weight near the largest float
turns an ordinary step's reward into -inf."""
DIVERGENCE_PENALTY = 100.0
"""Default penalty, once, on the step the simulation diverges."""


@dataclasses.dataclass(frozen=True)
class EpisodeStart:
    """What a task needs to lay out an episode's reference.

    Attributes:
        robot: the design model of the simulated variant.
        rng: the environment's random generator (seeded by ``reset(seed=...)``).
        joint_positions: (8,) start configuration q [rad].
        base_rotation: (3, 3) start ^IR_0.
        ee_rotation: (3, 3) start ^IR_E.
        ee_position: (3,) start end-effector position in F_I [m].
        control_dt: seconds per env step.
        steps: number of env steps in the episode.
    """

    robot: RobotModel
    rng: np.random.Generator
    joint_positions: np.ndarray
    base_rotation: np.ndarray
    ee_rotation: np.ndarray
    ee_position: np.ndarray
    control_dt: float
    steps: int


@dataclasses.dataclass(frozen=True)
class StepOutcome:
    """What the environment measured over one step, for the reward.

    Attributes:
        action: (15,) the clipped action applied.
        previous_action: (15,) the action of the step before (zeros after reset).
        energy: joules drawn by thrusters and joint motors during the step.
        diverged: the simulation diverged during the step.
    """

    action: np.ndarray
    previous_action: np.ndarray
    energy: float
    diverged: bool


class Task:
    """A reference for the end-effector, and the reward for following it.

    The reward has four terms, each in ``info["reward_terms"]``:
    ``tracking = -tracking_weight * |e_p|`` (plus ``-orientation_weight * angle`` for 6-DOF
    tasks), ``energy = -energy_weight * E`` with E the joules drawn in the step,
    ``action_rate = -action_rate_weight * |a_t - a_{t-1}|^2`` and
    ``divergence = -divergence_penalty`` on the step the simulation diverges.

    Args:
        trajectory: ``"thesis"``, ``"random"``, a :class:`~usm_gym.trajectories.Trajectory`, a
            callable ``t -> (position, velocity)`` (offsets in F_I from the start pose), sampled
            arrays ``(times, positions[, velocities])``, or a dict of
            :class:`~usm_gym.trajectories.SampledTrajectory`'s arguments; the task's default
            when None.
        episode_seconds: horizon [s], at most :data:`MAX_EPISODE_SECONDS`; the task's default
            when None.
        tracking_weight: per metre of position error [1/m].
        orientation_weight: per radian of orientation error (6-DOF tasks) [1/rad].
        energy_weight: per joule [1/J].
        action_rate_weight: per squared action change.
        divergence_penalty: once, on the step the simulation diverges.
    """

    dof: ClassVar[int] = 3
    default_trajectory: ClassVar[str] = "thesis"
    default_episode_seconds: ClassVar[float] = 16.0

    def __init__(
        self,
        trajectory: TrajectorySetting | None = None,
        episode_seconds: float | None = None,
        tracking_weight: float = TRACKING_WEIGHT,
        orientation_weight: float = ORIENTATION_WEIGHT,
        energy_weight: float = ENERGY_WEIGHT,
        action_rate_weight: float = ACTION_RATE_WEIGHT,
        divergence_penalty: float = DIVERGENCE_PENALTY,
    ) -> None:
        self.trajectory_setting = self.default_trajectory if trajectory is None else trajectory
        _check_trajectory_setting(self.trajectory_setting)
        seconds = self.default_episode_seconds if episode_seconds is None else episode_seconds
        self.episode_seconds = as_finite_number(
            seconds, "episode_seconds", minimum=0.0, strict=True, maximum=MAX_EPISODE_SECONDS
        )
        self.tracking_weight = _weight(tracking_weight, "tracking_weight")
        self.orientation_weight = _weight(orientation_weight, "orientation_weight")
        self.energy_weight = _weight(energy_weight, "energy_weight")
        self.action_rate_weight = _weight(action_rate_weight, "action_rate_weight")
        self.divergence_penalty = _weight(divergence_penalty, "divergence_penalty")
        self.trajectory: trajectories.Trajectory | None = None
        self.position_error = np.zeros(3)
        self._true_reference = np.zeros(0)

    # --- layout ------------------------------------------------------------------------------
    @property
    def observation_groups(self) -> tuple[ObservationGroup, ...]:
        """The groups the task appends to the measured observation."""
        orientation = ORIENTATION_REFERENCE_GROUPS if self.dof == 6 else ()
        return POSITION_REFERENCE_GROUPS + orientation + (PHASE_GROUP,)

    def bind(self, structure: Mapping[str, slice]) -> None:
        """Learn where the measured and reference groups lie in the flat observation."""
        self._ee_pos, self._ee_quat = structure["ee_pos"], structure["ee_quat"]
        self._ref_pos, self._ref_vel = structure["ref_pos"], structure["ref_vel"]
        self._ref_quat = structure.get("ref_quat")

    # --- the reference -----------------------------------------------------------------------
    def begin_episode(self, start: EpisodeStart) -> None:
        """Draw the episode's trajectory and tabulate its reference at every step."""
        self._start = start
        self.trajectory = self.make_trajectory(start)
        times = np.arange(start.steps + 1) * start.control_dt
        self._table = np.array([self._reference_row(t) for t in times])

    def make_trajectory(self, start: EpisodeStart) -> trajectories.Trajectory:
        """The episode's trajectory from the ``trajectory`` setting (override for new kinds)."""
        setting = self.trajectory_setting
        if isinstance(setting, trajectories.Trajectory):
            return setting
        if setting == "thesis":
            return trajectories.thesis_maneuver()
        if setting == "random":
            duration = max(1.0, min(6.0, self.episode_seconds - 2.0))
            return trajectories.random_reachable_trajectory(
                start.robot,
                start.rng,
                start.joint_positions,
                base_rotation=start.base_rotation,
                start=1.0,
                duration=duration,
            )
        if isinstance(setting, Mapping):
            return trajectories.SampledTrajectory(**setting)
        if isinstance(setting, tuple):
            return trajectories.SampledTrajectory(*setting)
        return trajectories.FunctionTrajectory(setting, start=0.0, end=self.episode_seconds)

    def reference(self, step: int) -> np.ndarray:
        """The task's part of the observation at env step ``step``."""
        if step < len(self._table):
            return self._table[step]
        return self._reference_row(step * self._start.control_dt)

    def reference_pose(self, step: int) -> tuple[np.ndarray, np.ndarray]:
        """The reference ^IR_d (3, 3) and position (3,) [m] in F_I at env step ``step``."""
        point = self.trajectory(step * self._start.control_dt)
        return self._reference_rotation(point.rotation), self._start.ee_position + point.position

    def _reference_row(self, t: float) -> np.ndarray:
        point = self.trajectory(t)
        row = [self._start.ee_position + point.position, point.velocity]
        if self.dof == 6:
            row += [
                matrix_to_quat(self._reference_rotation(point.rotation)),
                point.angular_velocity,
            ]
        return np.concatenate([*row, [self.trajectory.phase(t)]])

    def _reference_rotation(self, rotation: np.ndarray) -> np.ndarray:
        """^IR_d from the reference's orientation offset (a rotation vector in F_I)."""
        return rotation_from_vector(rotation) @ self._start.ee_rotation

    # --- errors, reward, info ----------------------------------------------------------------
    def measure(self, true_observation: np.ndarray) -> None:
        """Compute the tracking errors from the noise-free observation."""
        self._true_reference = true_observation
        self.position_error = true_observation[self._ref_pos] - true_observation[self._ee_pos]

    def reward_terms(self, outcome: StepOutcome) -> dict[str, float]:
        """The reward's terms for the step (their sum is the reward)."""
        error = self.position_error
        change = outcome.action - outcome.previous_action
        return {
            "tracking": -self.tracking_weight * math.sqrt(error @ error),
            "energy": -self.energy_weight * outcome.energy,
            "action_rate": -self.action_rate_weight * float(change @ change),
            "divergence": -self.divergence_penalty if outcome.diverged else 0.0,
        }

    def info(self) -> dict:
        """The task's ``info`` entries: ``position_error``, ``reference_position`` and
        ``reference_velocity`` (3,) in F_I [m, m/s]."""
        true = self._true_reference
        return {
            "position_error": self.position_error,
            "reference_position": true[self._ref_pos],
            "reference_velocity": true[self._ref_vel],
        }


class TrackingTask(Task):
    """3-DOF end-effector position tracking; the thesis maneuver by default, 16 s."""


class ReachTask(Task):
    """Reach a random reachable point and hold it, 10 s.

    The target (``ref_pos``, with ``ref_vel`` zero) is where the end-effector of the free-floating
    robot ends up after a random joint motion of up to 0.25 rad per joint from the start
    configuration, so it is reachable by construction.
    """

    default_trajectory = "random"
    default_episode_seconds = 10.0

    def make_trajectory(self, start: EpisodeStart) -> trajectories.Trajectory:
        if self.trajectory_setting != "random":
            return super().make_trajectory(start)
        path = trajectories.random_reachable_trajectory(
            start.robot,
            start.rng,
            start.joint_positions,
            base_rotation=start.base_rotation,
            start=0.0,
            duration=3.0,
            segments=1,
        )
        target = path(path.end)
        return trajectories.SampledTrajectory(
            np.array([0.0, 1.0]),
            np.tile(target.position, (2, 1)),
            rotations=np.tile(target.rotation, (2, 1)),
        )


class PoseTrackingTask(Task):
    """6-DOF end-effector pose tracking of a random reachable trajectory, 16 s.

    Adds ``ref_quat`` and ``ref_ang_vel`` to the observation, ``-orientation_weight * angle`` to
    the tracking term and ``orientation_error`` (rotation vector of ^IR_d ^IR_E^T in F_I [rad])
    to ``info``.
    """

    dof = 6
    default_trajectory = "random"

    def __init__(self, *args, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        self.orientation_error = np.zeros(3)

    def measure(self, true_observation: np.ndarray) -> None:
        super().measure(true_observation)
        conjugate, difference, error = np.empty(4), np.empty(4), np.empty(3)
        mujoco.mju_negQuat(conjugate, true_observation[self._ee_quat])
        mujoco.mju_mulQuat(difference, true_observation[self._ref_quat], conjugate)
        mujoco.mju_quat2Vel(error, difference, 1.0)
        self.orientation_error = error

    def reward_terms(self, outcome: StepOutcome) -> dict[str, float]:
        terms = super().reward_terms(outcome)
        angle = math.sqrt(self.orientation_error @ self.orientation_error)
        terms["tracking"] -= self.orientation_weight * angle
        return terms

    def info(self) -> dict:
        return {**super().info(), "orientation_error": self.orientation_error}


def _check_trajectory_setting(setting: TrajectorySetting) -> None:
    if isinstance(setting, str) and setting not in TRAJECTORY_NAMES:
        raise ValueError(f"unknown trajectory {setting!r}; valid names: {list(TRAJECTORY_NAMES)}")
    if not isinstance(setting, str | trajectories.Trajectory | tuple | Mapping) and not callable(
        setting
    ):
        raise ValueError(
            "trajectory must be a name, a Trajectory, a callable t -> (position, velocity), "
            f"or sampled arrays; got {type(setting).__name__}"
        )


def _weight(value: object, name: str) -> float:
    """A reward weight: a finite real number in [0, :data:`MAX_REWARD_WEIGHT`]."""
    return as_finite_number(value, name, minimum=0.0, maximum=MAX_REWARD_WEIGHT)


def task_kwargs(task_class: type[Task]) -> dict[str, inspect.Parameter]:
    """The kwargs a task class takes: the named parameters of each ``__init__`` along its
    MRO, down to the first that takes no ``**kwargs`` (a subclass forwarding to its base)."""
    found: dict[str, inspect.Parameter] = {}
    for cls in task_class.__mro__:
        if "__init__" not in vars(cls):
            continue
        parameters = inspect.signature(vars(cls)["__init__"]).parameters
        for name, parameter in parameters.items():
            named = parameter.kind in (parameter.POSITIONAL_OR_KEYWORD, parameter.KEYWORD_ONLY)
            if named and name != "self":
                found.setdefault(name, parameter)
        if not any(p.kind is p.VAR_KEYWORD for p in parameters.values()):
            break
    return found
