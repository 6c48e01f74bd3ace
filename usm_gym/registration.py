"""Registration of the environments with Gymnasium (string entry points: nothing is imported
until ``gym.make``). The registry sets no time limit: each environment truncates its episodes
after its own ``episode_seconds``, so that ``gym.make(id, episode_seconds=5)`` runs 5 s."""

from __future__ import annotations

from gymnasium.envs.registration import register, registry

ENVIRONMENTS = {
    "usm_gym/Track-v0": "usm_gym.envs.registered:TrackEnv",
    "usm_gym/Reach-v0": "usm_gym.envs.registered:ReachEnv",
    "usm_gym/PoseTrack-v0": "usm_gym.envs.registered:PoseTrackEnv",
    # the residual-RL env lives a layer up (agents); its string entry point imports it lazily
    "usm_gym/TrackResidual-v0": "agents.residual:make_track_residual",
}


def register_environments() -> None:
    """Register every usm-gym environment once."""
    for env_id, entry_point in ENVIRONMENTS.items():
        if env_id not in registry:
            register(id=env_id, entry_point=entry_point)
