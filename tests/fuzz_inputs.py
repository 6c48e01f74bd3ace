"""Adversarial inputs to every public constructor, the reset options and the actions.

Run: ``python tests/fuzz_inputs.py [--steps 5]`` (about a minute). Each keyword argument
of the envs (Track, Reach, PoseTrack, TrackResidual), of both classical policies, of
``EnergyModel`` and of the residual wrapper gets values of the wrong type (booleans for numbers,
strings, None, lists, objects), non-finite and huge numbers and unknown names; reset options and
actions get wrong dtypes, shapes and values. Every try ends in one of:

- refused: a ``ValueError`` (or ``TypeError`` for an unknown keyword), as it should for these
  values;
- ran: accepted, and ``--steps`` random steps gave finite observations and rewards;
- silent: a value of the wrong type accepted (a bool or a string taken as a number, a
  non-bool as a bool, a non-name as a choice);
- non-finite: accepted, and an observation or reward was not finite;
- exception: any other exception.

The goal of the hardening issue: zero of the last three. The script prints the counts and every
try in the last three categories, and exits 1 if there is one.
"""

from __future__ import annotations

import argparse
import inspect
import sys
import warnings
from collections import Counter

import gymnasium as gym
import numpy as np

import usm_gym  # noqa: F401  (registers the environments)
from agents.residual import ResidualWrapper
from agents.residual_config import RESIDUAL_DEFAULTS
from baselines import ReferencePolicy, TraditionalPolicy
from usm_gym.energy import EnergyModel
from usm_gym.envs import USMEnv
from usm_gym.envs.tasks import Task

ENV_IDS = (
    "usm_gym/Track-v1",
    "usm_gym/Reach-v1",
    "usm_gym/PoseTrack-v1",
    "usm_gym/TrackResidual-v1",
)
NOT_A_NUMBER = (True, "1", "nan", None, [1.0], {}, object(), 1j)
NOT_FINITE = (np.nan, np.inf, -np.inf, 1e300, -1e300)
NOT_A_BOOL = (1, 0, "False", "yes", None, 0.0, [True])
NOT_A_NAME = (5, "no-such-name", ["position"], b"position")
SKIPPED = {"trajectory", "energy_model", "render_mode", "current"}
"""Arguments whose own tests cover their several forms (names, callables, arrays)."""


def kind(default: object) -> str | None:
    """'bool', 'number' or 'name' from a parameter's default (None: not fuzzed)."""
    if isinstance(default, bool):
        return "bool"
    if isinstance(default, int | float):
        return "number"
    if isinstance(default, str):
        return "name"
    return None


def values_for(kind_: str) -> list[tuple[object, bool]]:
    """(value, wrong type) pairs for an argument of this kind."""
    if kind_ == "number":
        return [(v, True) for v in NOT_A_NUMBER] + [(v, False) for v in NOT_FINITE]
    if kind_ == "bool":
        return [(v, True) for v in NOT_A_BOOL]
    return [(v, True) for v in NOT_A_NAME]


def fuzz_arguments(function, fixed: dict):
    """(name, value, wrong type) for each fuzzed keyword of ``function``'s signature."""
    for name, parameter in inspect.signature(function).parameters.items():
        if name in fixed or name in SKIPPED or parameter.kind is parameter.VAR_KEYWORD:
            continue
        kind_ = kind(parameter.default)
        if kind_ is not None:
            for value, wrong in values_for(kind_):
                yield name, value, wrong


def run_steps(env, steps: int, policy=None) -> bool:
    """Whether ``steps`` random (or policy) steps give finite observations and rewards."""
    rng = np.random.default_rng(0)
    observation, _ = env.reset(seed=0)
    for _ in range(steps):
        if policy is None:
            action = rng.uniform(-1, 1, env.action_space.shape)
        else:
            action, _ = policy.predict(observation)
        observation, reward, terminated, truncated, _ = env.step(action)
        if not (np.isfinite(observation).all() and np.isfinite(reward)):
            return False
        if terminated or truncated:
            observation, _ = env.reset()
    return True


def classify(try_, wrong: bool, steps: int) -> str:
    """Run one try (a callable returning (env, policy)) and name its outcome."""
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            env, policy = try_()
            finite = run_steps(env, steps, policy)
    except (ValueError, TypeError) as error:
        if isinstance(error, TypeError) and "unexpected keyword" not in str(error):
            return f"exception: TypeError: {str(error).splitlines()[0]}"
        return "refused"
    except Exception as error:  # the category this script exists to find
        return f"exception: {type(error).__name__}: {str(error).splitlines()[0]}"
    if wrong:
        return "silent"
    return "ran" if finite else "non-finite"


def tries():
    """(label, callable -> (env, policy or None), wrong type) of every fuzzed input."""
    short = {"episode_seconds": 1.0}
    for env_id in ENV_IDS:
        for name, value, wrong in fuzz_arguments(USMEnv.__init__, {"self": 0, **short}):
            yield f"{env_id} {name}={value!r}", _env(env_id, {**short, name: value}), wrong
        for name, value, wrong in fuzz_arguments(Task.__init__, {"self": 0, **short}):
            yield f"{env_id} {name}={value!r}", _env(env_id, {**short, name: value}), wrong
    accepts_none = {name for name, parameter in inspect.signature(ResidualWrapper).parameters
                    .items() if parameter.default is None}  # None: the documented default
    for key, default in RESIDUAL_DEFAULTS.items():
        for value, wrong in values_for(kind(default)):
            if value is None and key in accepts_none:
                continue
            kwargs = {"episode_seconds": 1.0, key: value}
            yield f"TrackResidual {key}={value!r}", _env("usm_gym/TrackResidual-v1", kwargs), wrong
    for policy_class in (ReferencePolicy, TraditionalPolicy):
        for name, value, wrong in fuzz_arguments(policy_class, {"env": 0}):
            label = f"{policy_class.__name__}({name}={value!r})"
            yield label, _policy(policy_class, {name: value}), wrong
    for name, value, wrong in fuzz_arguments(EnergyModel, {}):
        yield f"EnergyModel({name}={value!r})", _energy(name, value), wrong
    for name, value, wrong in _reset_options():
        yield f"reset options {name}={value!r}", _reset(name, value), wrong
    for label, action, wrong in _actions():
        yield f"action {label}", _step(action), wrong


def _env(env_id: str, kwargs: dict):
    def make():
        return gym.make(env_id, **kwargs), None

    return make


def _energy(name: str, value: object):
    def make():
        model = EnergyModel(**{name: value})
        return gym.make("usm_gym/Track-v1", episode_seconds=1.0, energy_model=model), None

    return make


def _policy(policy_class, kwargs: dict):
    def make():
        env = gym.make("usm_gym/Track-v1", episode_seconds=1.0)
        return env, policy_class(env, **kwargs)

    return make


def _reset_options():
    for name, size in (("joint_pos", 8), ("base_quat", 4), ("servo_target", 8)):
        for value in (["0"] * size, [True] * size, [object()] * size, [np.nan] * size, 0.0):
            yield name, value, not isinstance(value, float)


def _reset(name: str, value: object):
    def make():
        env = gym.make("usm_gym/Track-v1", episode_seconds=1.0)
        env.reset(seed=0, options={name: value})
        return env, None

    return make


def _actions():
    for dtype in ("float16", ">f8", "<f4", "int8", "uint16"):
        yield dtype, np.zeros(15, dtype=dtype), False
    for label, action in (
        ("strings", np.array(["0"] * 15)),
        ("bools", np.zeros(15, dtype=bool)),
        ("objects", np.array([object()] * 15)),
        ("(14,)", np.zeros(14)),
        ("nan", np.full(15, np.nan)),
    ):
        yield label, action, True


def _step(action: np.ndarray):
    class Fixed:
        def predict(self, observation):
            return action, None

    def make():
        return gym.make("usm_gym/Track-v1", episode_seconds=1.0), Fixed()

    return make


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=5, help="steps per accepted try")
    args = parser.parse_args()
    counts: Counter[str] = Counter()
    findings = []
    for label, try_, wrong in tries():
        outcome = classify(try_, wrong, args.steps)
        counts[outcome.split(":")[0]] += 1
        if outcome not in ("refused", "ran"):
            findings.append(f"{outcome:<12} {label}")
    print("\n".join(findings))
    total = sum(counts.values())
    print(f"{total} tries: " + ", ".join(f"{k} {v}" for k, v in sorted(counts.items())))
    return 1 if findings else 0


if __name__ == "__main__":
    sys.exit(main())
