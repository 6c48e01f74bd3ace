"""The registered environments: :class:`USMEnv` with one task each."""

from __future__ import annotations

from usm_gym.envs.tasks import PoseTrackingTask, ReachTask, TrackingTask
from usm_gym.envs.usm_env import USMEnv


class TrackEnv(USMEnv):
    """``usm_gym/Track-v1``: 3-DOF end-effector position tracking in F_I
    (:class:`~usm_gym.envs.tasks.TrackingTask`).

    Default reference: the thesis maneuver (back-left-up, 0.566 m summed over the axes, motion
    from t = 1 s to t = 7 s), 16 s episodes (800 steps). ``trajectory="random"`` draws a smooth
    reachable trajectory per episode from the env's RNG. See :class:`USMEnv` for the spaces,
    reward and every keyword argument.
    """

    task_class = TrackingTask


class ReachEnv(USMEnv):
    """``usm_gym/Reach-v1``: reach a random reachable point and hold it, 10 s episodes
    (:class:`~usm_gym.envs.tasks.ReachTask`). See :class:`USMEnv`."""

    task_class = ReachTask


class PoseTrackEnv(USMEnv):
    """``usm_gym/PoseTrack-v1``: 6-DOF tracking of end-effector position and orientation
    (:class:`~usm_gym.envs.tasks.PoseTrackingTask`).

    Default reference: a smooth reachable pose trajectory drawn per episode, 16 s episodes. The
    observation adds ``ref_quat`` and ``ref_ang_vel``; the reward adds
    ``-orientation_weight * angle``. See :class:`USMEnv`.
    """

    task_class = PoseTrackingTask
