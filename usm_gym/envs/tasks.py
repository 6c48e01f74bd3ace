"""The registered tasks: 3-DOF tracking, reaching, and 6-DOF pose tracking."""

from __future__ import annotations

import numpy as np

from usm_gym import trajectories
from usm_gym.envs.usm_env import TWITCH, USMEnv


class TrackEnv(USMEnv):
    """``usm_gym/Track-v0``: 3-DOF end-effector position tracking in F_I.

    Default reference: the thesis maneuver (back-left-up, 0.566 m summed over the axes, motion
    from t = 1 s to t = 7 s), 16 s episodes (800 steps). ``trajectory="random"`` draws a smooth
    reachable trajectory per episode from the env's RNG. See :class:`USMEnv` for the spaces,
    reward and every keyword argument.
    """

    default_trajectory = "thesis"
    default_episode_seconds = 16.0


class ReachEnv(USMEnv):
    """``usm_gym/Reach-v0``: reach a random reachable point and hold it, 10 s episodes.

    The target (``ref_pos``, with ``ref_vel`` zero) is where the end-effector of the
    free-floating robot ends up after a random joint motion of up to 0.25 rad per joint from the
    twitch configuration, so it is reachable by construction. See :class:`USMEnv`.
    """

    default_trajectory = "random"
    default_episode_seconds = 10.0

    def _make_trajectory(self) -> trajectories.Trajectory:
        if self._trajectory_setting != "random":
            return super()._make_trajectory()
        path = trajectories.random_reachable_trajectory(
            self.robot, self.np_random, TWITCH, start=0.0, duration=3.0, segments=1
        )
        target = path(path.end)
        return trajectories.SampledTrajectory(
            np.array([0.0, 1.0]),
            np.tile(target.position, (2, 1)),
            rotations=np.tile(target.rotation, (2, 1)),
        )


class PoseTrackEnv(USMEnv):
    """``usm_gym/PoseTrack-v0``: 6-DOF tracking of end-effector position and orientation.

    Default reference: a smooth reachable pose trajectory drawn per episode, 16 s episodes. The
    observation adds ``ref_quat`` and ``ref_ang_vel``; the reward adds
    ``-orientation_weight * angle``. See :class:`USMEnv`.
    """

    task_dof = 6
    default_trajectory = "random"
    default_episode_seconds = 16.0
