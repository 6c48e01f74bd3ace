"""Every registered id pinned: its default kwargs and a digest of one seeded episode. A change
that can move results (physics, defaults, observations, rewards) fails here until the id's
version is bumped (``usm_gym/registration.py``, the CHANGELOG) and the pins are written again:
``python tests/test_env_versions.py --write``. A new kwarg whose default keeps the seeded
episode is an addition, not a new version: the pins are written again to hold its default."""

import hashlib
import json
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import usm_gym  # noqa: F401  (registers the environments)
from usm_gym.registration import ENVIRONMENTS, RETIRED, check_env_id

PINS = Path(__file__).parent / "data" / "env_versions.json"
STEPS = 50
"""Control steps of the pinned episode (1 s)."""


def default_kwargs(env_id: str) -> dict[str, str]:
    """Every kwarg of ``env_id`` with the repr of its default."""
    from usm_gym.envs import PoseTrackEnv, ReachEnv, TrackEnv
    from usm_gym.envs.usm_env import kwarg_defaults

    classes = {"Track": TrackEnv, "Reach": ReachEnv, "PoseTrack": PoseTrackEnv}
    name = env_id.removeprefix("usm_gym/").rsplit("-", 1)[0]
    if name == "TrackResidual":
        from agents.residual_config import RESIDUAL_DEFAULTS, TRACK_RESIDUAL_DEFAULTS

        defaults = {**kwarg_defaults(TrackEnv), **TRACK_RESIDUAL_DEFAULTS, **RESIDUAL_DEFAULTS}
    else:
        defaults = kwarg_defaults(classes[name])
    return {key: repr(value) for key, value in sorted(defaults.items())}


def episode_digest(env_id: str) -> str:
    """SHA-256 of the observations and rewards (6 significant digits) of seed 7 under a fixed
    sequence of actions."""
    env = gym.make(env_id)
    observation, _ = env.reset(seed=7)
    actions = np.random.default_rng(0).uniform(-1.0, 1.0, (STEPS, *env.action_space.shape))
    values = [observation]
    for action in actions:
        observation, reward, terminated, truncated, _ = env.step(action.astype(np.float32))
        values += [observation, np.array([reward])]
        if terminated or truncated:
            break
    env.close()
    text = " ".join(f"{x:.6g}" for x in np.concatenate(values).astype(np.float64))
    return hashlib.sha256(text.encode()).hexdigest()


def pins() -> dict:
    return {env_id: {"kwargs": default_kwargs(env_id), "digest": episode_digest(env_id)}
            for env_id in sorted(ENVIRONMENTS)}


@pytest.mark.parametrize("env_id", sorted(ENVIRONMENTS))
def test_each_id_keeps_its_defaults_and_its_episode(env_id):
    pinned = json.loads(PINS.read_text())
    assert sorted(pinned) == sorted(ENVIRONMENTS), "an id was added or bumped: write the pins"
    changed = {key: (value, default_kwargs(env_id).get(key))
               for key, value in pinned[env_id]["kwargs"].items()
               if default_kwargs(env_id).get(key) != value}
    added = set(default_kwargs(env_id)) - set(pinned[env_id]["kwargs"])
    assert not changed, f"{env_id}'s defaults changed ({changed}): bump its version"
    assert episode_digest(env_id) == pinned[env_id]["digest"], (
        f"{env_id}'s seeded episode changed: bump its version")
    assert not added, (  # a new kwarg whose default keeps the episode is an addition
        f"{env_id} has new kwargs {sorted(added)} that keep its episode: write the pins")


def test_a_retired_id_names_what_replaced_it():
    for old, new in RETIRED.items():
        with pytest.raises(ValueError, match=f"{old} is retired.*definitions are {new}"):
            check_env_id(old)
        with pytest.raises(gym.error.DeprecatedEnv):
            gym.make(old)
    with pytest.raises(ValueError, match="unknown env 'usm_gym/Swim-v1'; valid"):
        check_env_id("usm_gym/Swim-v1")


if __name__ == "__main__":
    if sys.argv[1:] != ["--write"]:
        sys.exit("usage: python tests/test_env_versions.py --write")
    PINS.write_text(json.dumps(pins(), indent=2) + "\n")
    print(f"wrote {PINS}")
