"""Policies side by side on held-out episodes: ``usm-gym evaluate`` and the README comparison.

Every policy runs the same seeded episodes of the same condition (a usm-gym env id and its
kwargs): the classical policies on that env, a trained agent on the env it was trained on
(``usm_gym/TrackResidual-v1`` wraps Track-v1 with the same kwargs, so the trajectory, noise and
current of each seed are the same).
"""

from __future__ import annotations

import dataclasses
import json
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

from agents.pretrained import Agent, load_agent
from agents.residual_config import RESIDUAL_DEFAULTS, RESIDUAL_ENV_ID, TRACK_RESIDUAL_DEFAULTS
from agents.training import HELD_OUT_SEED, PERIODIC_EVAL_SEEDS
from baselines.evaluation import Rollout, rollout, tracking_metrics
from baselines.policies import NAMED_POLICIES, make_named_policy

CLASSICAL_POLICIES = tuple(NAMED_POLICIES)
"""The classical controllers ``usm-gym evaluate --policy`` runs by name
(:data:`baselines.policies.NAMED_POLICIES`)."""
BASE_ENVS = ("usm_gym/Track-v1", "usm_gym/Reach-v1", "usm_gym/PoseTrack-v1")
AGENT_CONDITION_ENVS = {"usm_gym/TrackResidual-v1": "usm_gym/Track-v1"}
"""The base env whose conditions an agent's env runs (an agent trained on a base env itself
runs on that one)."""
ZERO_RESIDUAL = ":zero-residual"
"""An agent's name with this suffix: its env with a zero residual, the classical controller the
residual sits on (for a gated agent, its ladder held at the gate a zero residual sets)."""
METRICS = (
    ("rms_position_error_m", "RMS error [cm]", 100.0),
    ("final_position_error_m", "final error [cm]", 100.0),
    ("thruster_energy", "thruster energy [J]", 1.0),
    ("joint_energy", "joint energy [J]", 1.0),
    ("return", "return", 1.0),
)


@dataclasses.dataclass
class PolicyResult:
    """One policy's episodes: per-episode metrics, the first episode's record, and the env
    (id and the kwargs that differ from its defaults) they ran on."""

    label: str
    episodes: list[dict[str, float]]
    first: Rollout
    env_id: str = ""
    env_kwargs: dict = dataclasses.field(default_factory=dict)

    def mean(self, key: str) -> float:
        return float(np.mean([episode[key] for episode in self.episodes]))


class ZeroResidual:
    """A policy whose action is zero on ``action_space``: a residual agent's zero residual."""

    def __init__(self, action_space: gym.spaces.Box) -> None:
        self._zero = np.zeros(action_space.shape, dtype=action_space.dtype)

    def reset(self) -> None:
        """Nothing to forget: the zero residual keeps no state."""

    def predict(self, observation, state=None, episode_start=None, deterministic=True):
        return self._zero.copy(), None


def load_agent_or_zero(name: str, checkpoint: str = "best") -> Agent:
    """The agent ``name`` names (a shipped name or a run folder, its ``checkpoint`` of
    :data:`~agents.pretrained.CHECKPOINTS`; by default the one the validation chose), with or
    without :data:`ZERO_RESIDUAL`."""
    return load_agent(name.removesuffix(ZERO_RESIDUAL), checkpoint)


def agent_on_condition(name: str, agent: Agent, condition: dict) -> tuple[gym.Env, Any, dict]:
    """(env, policy, env kwargs): ``agent``'s own env running the base-env ``condition``
    (:func:`condition_kwargs`'s full kwargs), and the agent, or its :class:`ZeroResidual` where
    ``name`` ends in :data:`ZERO_RESIDUAL`."""
    kwargs = agent.condition_kwargs(**condition)
    env = gym.make(agent.env_id, **kwargs)
    policy = ZeroResidual(env.action_space) if name.endswith(ZERO_RESIDUAL) else agent
    return env, policy, kwargs


def episode_differences(agent: PolicyResult, other: PolicyResult,
                        key: str = "rms_position_error_m") -> dict[str, float | int]:
    """Episode by episode, ``agent``'s ``key`` minus ``other``'s on the same seeds: how many
    episodes the agent is better in (lower), the mean and the largest difference (the agent's
    worst episode against the other)."""
    if len(agent.episodes) != len(other.episodes):
        raise ValueError(f"{agent.label} and {other.label} ran different numbers of episodes")
    difference = np.array([a[key] - b[key] for a, b in zip(agent.episodes, other.episodes,
                                                             strict=True)])
    return {"episodes": len(difference), "better": int((difference < 0).sum()),
            "mean_difference": float(difference.mean()),
            "worst_difference": float(difference.max())}


def condition_kwargs(kwargs: dict) -> dict:
    """A Track-v1 condition with every kwarg that TrackResidual-v1 sets otherwise made explicit,
    so that an agent's env runs exactly the condition the classical policies run."""
    from usm_gym.envs import TrackEnv
    from usm_gym.envs.usm_env import kwarg_defaults

    defaults = kwarg_defaults(TrackEnv)
    full = {key: defaults[key] for key in TRACK_RESIDUAL_DEFAULTS}
    return {**full, **kwargs}


def condition_env(agent: Agent) -> str:
    """The base env whose conditions ``agent`` runs (:data:`AGENT_CONDITION_ENVS`)."""
    return AGENT_CONDITION_ENVS.get(agent.env_id, agent.env_id)


def check_agent_condition(label: str, agent: Agent, env_id: str) -> None:
    """Refuse an agent whose env does not run the ``env_id`` condition, with the reason."""
    base = condition_env(agent)
    if base != env_id:
        raise ValueError(
            f"agent {label!r} acts on {agent.env_id} (the {base} task), not on {env_id}: its "
            f"observations and reward are that task's; evaluate it with --env {base}"
        )


def check_seeds(seed: int, episodes: int, agents: Sequence[Agent]) -> None:
    """Held-out seeds must avoid the periodic-evaluation seeds and every agent's training seeds."""
    held_out = set(range(seed, seed + episodes))
    clashes = held_out & set(PERIODIC_EVAL_SEEDS)
    for agent in agents:
        clashes |= held_out & set(agent.training_seeds)
    if clashes:
        raise ValueError(
            f"evaluation seeds {sorted(clashes)} are training or periodic-evaluation seeds; "
            f"held-out episodes start at {HELD_OUT_SEED} by default"
        )


def compare(
    policies: Sequence[str],
    agents: Sequence[str],
    env_id: str,
    kwargs: dict,
    episodes: int,
    seed: int = HELD_OUT_SEED,
    progress: Callable | None = None,
    metrics: Callable[[Rollout], dict[str, float]] = tracking_metrics,
    checkpoint: str = "best",
) -> list[PolicyResult]:
    """Run each classical policy (:data:`CLASSICAL_POLICIES`) and each agent (a run folder, its
    ``checkpoint``, or a shipped name; with :data:`ZERO_RESIDUAL` appended, its zero residual)
    on ``episodes`` seeded episodes (seeds ``seed``, ``seed + 1``, ...), each episode's record
    summed up by ``metrics``."""
    unknown = [name for name in policies if name not in CLASSICAL_POLICIES]
    if unknown:
        raise ValueError(f"unknown policy {unknown}; valid: {list(CLASSICAL_POLICIES)}")
    if env_id not in BASE_ENVS:
        raise ValueError(f"unknown env {env_id!r}; valid: {list(BASE_ENVS)}")
    if episodes < 1:
        raise ValueError(f"episodes must be >= 1, got {episodes}")
    loaded = [(Path(name).name, load_agent_or_zero(name, checkpoint)) for name in agents]
    for label, agent in loaded:
        check_agent_condition(label, agent, env_id)
    check_seeds(seed, episodes, [agent for _, agent in loaded])
    condition = condition_kwargs(kwargs)
    entries: list[tuple[str, Any, gym.Env, str, dict]] = []
    for name in policies:
        env = gym.make(env_id, **condition)
        entries.append((name, make_named_policy(name, env), env, env_id, condition))
    for label, agent in loaded:
        env, policy, agent_kwargs = agent_on_condition(label, agent, condition)
        entries.append((label, policy, env, agent.env_id, agent_kwargs))
    results = []
    iterator = progress(entries) if progress is not None else entries
    for label, policy, env, ran_id, ran_kwargs in iterator:
        records = [rollout(policy, env, seed=seed + k) for k in range(episodes)]
        episodes_metrics = [metrics(record) for record in records]
        results.append(PolicyResult(label, episodes_metrics, records[0], ran_id, ran_kwargs))
        env.close()
    return results


def results_table(results: Sequence[PolicyResult]) -> str:
    """Markdown: one row per policy, the mean of each metric over the episodes, and the env
    each row ran on. The kwargs every row shares head the table; a row's own come with its
    env."""
    shared = _shared_kwargs([result.env_kwargs for result in results])
    header = ["policy", "env", "episodes"] + [title for _, title, _ in METRICS]
    rows = [
        f"Condition (every row): {_format_kwargs(shared) or 'the env defaults'}",
        "",
        "| " + " | ".join(header) + " |",
        "|" + " --- |" * len(header),
    ]
    for result in results:
        own = {k: v for k, v in result.env_kwargs.items() if k not in shared
               and not _is_default(result.env_id, k, v)}
        env = result.env_id.removeprefix("usm_gym/")
        env += f" ({_format_kwargs(own)})" if own else ""
        values = [f"{result.mean(key) * scale:.2f}" for key, _, scale in METRICS]
        cells = [result.label, env, str(len(result.episodes)), *values]
        rows.append("| " + " | ".join(cells) + " |")
    return "\n".join(rows)


def _is_default(env_id: str, key: str, value: object) -> bool:
    """Whether ``value`` is the residual env's default for ``key`` (as JSON holds it): the
    versioned id says it, so the table leaves it out."""
    return env_id == RESIDUAL_ENV_ID and key in RESIDUAL_DEFAULTS and json.loads(
        json.dumps(RESIDUAL_DEFAULTS[key])) == json.loads(json.dumps(value))


def _shared_kwargs(kwargs: Sequence[dict]) -> dict:
    """The key-value pairs that every one of ``kwargs`` holds, in the first one's order."""
    if not kwargs:
        return {}
    return {k: v for k, v in kwargs[0].items() if all(k in d and d[k] == v for d in kwargs)}


def _format_kwargs(kwargs: dict) -> str:
    return ", ".join(f"{key}={value!r}" for key, value in kwargs.items())


def write_figures(results: Sequence[PolicyResult], out: Path, title: str = "") -> list[Path]:
    """``error.png`` (position error over time, first episode of each policy) and ``rms.png``
    (RMS error per episode and its mean, per policy)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out.mkdir(parents=True, exist_ok=True)
    figure, axis = plt.subplots(figsize=(7, 3.2))
    for result in results:
        error = np.linalg.norm(result.first.position_error, axis=1) * 100
        axis.plot(result.first.times, error, label=result.label)
    axis.set(xlabel="time [s]", ylabel="|e_p| [cm]", title=title or "first held-out episode")
    axis.legend()
    figure.tight_layout()
    error_path = out / "error.png"
    figure.savefig(error_path, dpi=110)
    plt.close(figure)

    figure, axis = plt.subplots(figsize=(7, 3.2))
    for index, result in enumerate(results):
        values = [episode["rms_position_error_m"] * 100 for episode in result.episodes]
        axis.bar(index, np.mean(values), color="0.8", edgecolor="0.3")
        axis.plot(np.full(len(values), index), values, "k.", alpha=0.6)
    axis.set_xticks(range(len(results)), [result.label for result in results],
                    rotation=20 if len(results) > 2 else 0, ha="right" if len(results) > 2
                    else "center")  # long controller names would overlap level
    axis.set(ylabel="RMS |e_p| [cm]", title=title or "held-out episodes")
    figure.tight_layout()
    rms_path = out / "rms.png"
    figure.savefig(rms_path, dpi=110)
    plt.close(figure)
    return [error_path, rms_path]
