"""Registration of the environments with Gymnasium (string entry points: nothing is imported
until ``gym.make``). Time limits live here, as in Gymnasium's own MuJoCo environments."""

from __future__ import annotations

from gymnasium.envs.registration import register, registry

CONTROL_DT = 0.02
ENVIRONMENTS = {
    "usm_gym/Track-v0": ("usm_gym.envs.tasks:TrackEnv", 16.0),
    "usm_gym/Reach-v0": ("usm_gym.envs.tasks:ReachEnv", 10.0),
    "usm_gym/PoseTrack-v0": ("usm_gym.envs.tasks:PoseTrackEnv", 16.0),
}


def register_environments() -> None:
    """Register every usm-gym environment once."""
    for env_id, (entry_point, seconds) in ENVIRONMENTS.items():
        if env_id not in registry:
            register(
                id=env_id, entry_point=entry_point, max_episode_steps=round(seconds / CONTROL_DT)
            )
