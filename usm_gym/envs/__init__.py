"""Gymnasium environments of the USM (registered as ``usm_gym/*`` on ``import usm_gym``)."""

from usm_gym.envs.registered import PoseTrackEnv, ReachEnv, TrackEnv
from usm_gym.envs.tasks import PoseTrackingTask, ReachTask, Task, TrackingTask
from usm_gym.envs.usm_env import USMEnv

__all__ = [
    "PoseTrackEnv",
    "PoseTrackingTask",
    "ReachEnv",
    "ReachTask",
    "Task",
    "TrackEnv",
    "TrackingTask",
    "USMEnv",
]
