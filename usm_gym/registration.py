"""Registration of the environments with Gymnasium (string entry points: nothing is imported
until ``gym.make``). The registry sets no time limit: each environment truncates its episodes
after its own ``episode_seconds``, so that ``gym.make(id, episode_seconds=5)`` runs 5 s.

Versions follow Gymnasium's rule: a change that can change results (physics, defaults,
observations, rewards) bumps the version, and ``tests/test_env_versions.py`` pins each id's
default kwargs and a digest of one seeded episode, so that such a change fails until it does.

Version history:

- ``usm_gym/Track``, ``Reach``, ``PoseTrack``: v1 (usm-gym 0.2.0), the definitions of
  2026-12-22; v0 (retired), every release before, whose physics and defaults changed with them.
- ``usm_gym/TrackResidual``: v1 (0.2.0), Track-v1 under the ``stable-hydro-quasi-static-fused``
  base with the reach-push mass-centre ladder on the fused fix, the drift floor, the drift
  lengths and a 1 s history (the shipped agent's); v0 (retired), redefined with each shipped
  agent (base, ladder, floor, history).
"""

from __future__ import annotations

from gymnasium.envs.registration import register, registry

ENVIRONMENTS = {
    "usm_gym/Track-v1": "usm_gym.envs.registered:TrackEnv",
    "usm_gym/Reach-v1": "usm_gym.envs.registered:ReachEnv",
    "usm_gym/PoseTrack-v1": "usm_gym.envs.registered:PoseTrackEnv",
    # the residual-RL env lives a layer up (agents); its string entry point imports it lazily
    "usm_gym/TrackResidual-v1": "agents.residual:make_track_residual",
}
RETIRED = {env_id.replace("-v1", "-v0"): env_id for env_id in ENVIRONMENTS}
"""Ids no longer registered, and what replaced them: ``-v0`` named each env before versioned
ids, whatever its definitions were at the time, so a run on it says nothing exact."""


def register_environments() -> None:
    """Register every usm-gym environment once."""
    for env_id, entry_point in ENVIRONMENTS.items():
        if env_id not in registry:
            register(id=env_id, entry_point=entry_point)


def check_env_id(env_id: object) -> str:
    """``env_id`` if it is a registered usm-gym id.

    Raises:
        ValueError: listing the valid ids; for a retired id, naming what replaced it and the
            usm-gym release that still runs it.
    """
    if isinstance(env_id, str) and env_id in ENVIRONMENTS:
        return env_id
    if isinstance(env_id, str) and env_id in RETIRED:
        raise ValueError(
            f"{env_id} is retired: before versioned ids its meaning changed with each release "
            f"(usm-gym 0.1.x runs what it meant then); today's definitions are "
            f"{RETIRED[env_id]}"
        )
    raise ValueError(f"unknown env {env_id!r}; valid: {sorted(ENVIRONMENTS)}")
