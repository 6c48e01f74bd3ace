"""The classical controllers under a residual agent: the base, the gate's ladder of rungs, the
base named as a classical controller, and the base's own allocation for a wrench residual."""

from __future__ import annotations

import inspect
from collections.abc import Mapping
from typing import Any

import gymnasium as gym
import numpy as np

from agents.residual_config import RESIDUAL_DEFAULTS
from baselines.controller import Controller
from baselines.policies import NAMED_POLICIES
from baselines.thrusters import allocate_thrust
from usm_gym.design_kinematics import DesignKinematics
from usm_gym.validation import (
    as_choice,
)


def gate_rungs(gate_policy: Any) -> tuple:
    """The gate's controllers as a tuple (none, one or a sequence of them)."""
    if gate_policy is None:
        return ()
    if isinstance(gate_policy, list | tuple):
        if not gate_policy:
            raise ValueError("gate_policy: give at least one controller")
        return tuple(gate_policy)
    return (gate_policy,)


class WrenchAllocation:
    """Thruster actions for a base wrench through a controller's own allocation: B(q) of its
    design model (a private MuJoCo copy) and its compiled filtered pseudoinverse."""

    def __init__(self, controller: Any) -> None:
        if not isinstance(controller, Controller):
            raise ValueError(
                "residual_space='wrench' allocates through the base controller's allocation: "
                f"the base must be a baselines Controller, got {type(controller).__name__}"
            )
        self.design = DesignKinematics(controller.robot)
        self.allocation = controller.allocation

    def __call__(self, q: np.ndarray, wrench: np.ndarray) -> np.ndarray:
        """Thruster actions (7,) (thrusts over their limits) realising ``wrench`` (6,) in F_0."""
        self.design.set_configuration(np.asarray(q, dtype=np.float64))
        out = np.zeros(self.allocation.max_thrust.shape)
        B = np.ascontiguousarray(self.design.thrust_configuration_matrix())
        allocate_thrust(B, np.ascontiguousarray(wrench), self.allocation, out)
        return out


def make_base_policy(
    env: gym.Env, name: str, overrides: object = None, role: str = "base_policy"
) -> Controller:
    """The classical controller ``name`` (:data:`baselines.policies.NAMED_POLICIES`) on
    ``env``, with ``overrides`` (a dict of its class's kwargs) on top of the named settings;
    ``role`` (``"base_policy"`` or ``"gate_policy"``) names the kwarg in error messages.

    Raises:
        ValueError: for an unknown name or kwarg (the valid ones listed), or a non-dict.
    """
    as_choice(name, role, tuple(NAMED_POLICIES))
    overrides = {} if overrides is None else overrides
    if not isinstance(overrides, Mapping):
        raise ValueError(f"{role}_kwargs must be a dict, got {overrides!r}")
    named = NAMED_POLICIES[name]
    valid = [key for key in inspect.signature(named.cls).parameters if key != "env"]
    unknown = sorted(set(overrides) - set(valid))
    if unknown:
        raise ValueError(f"unknown {role}_kwargs {unknown} of {name!r}; valid: {valid}")
    try:
        return named.make(env, **overrides)
    except ValueError as error:  # a named setting that does not fit this env (its control_dt)
        raise ValueError(
            f"{role} {name!r} does not fit this env: {error} (change it with {role}_kwargs, "
            f"or name another {role})"
        ) from None


def base_policy_name(env_kwargs: Mapping[str, Any]) -> str:
    """The named classical controller that a saved run's base is: ``base_policy`` (the
    default when not given) with its ``base_policy_kwargs``, matched part by part
    (:attr:`baselines.Controller.parts`) among :data:`baselines.policies.NAMED_POLICIES`, so
    that a run trained on ``stable-hydro-quasi-static`` with ``{"fix_weight": 0.6}`` is
    compared with ``stable-hydro-quasi-static-fused``, never with its namesake.

    Raises:
        ValueError: when no named controller is that base (the comparison would have no
            classical row for it).
    """
    name = env_kwargs.get("base_policy", RESIDUAL_DEFAULTS["base_policy"])
    overrides = env_kwargs.get("base_policy_kwargs")
    if not overrides:
        return as_choice(name, "base_policy", tuple(NAMED_POLICIES))
    from usm_gym.envs import TrackEnv

    env = TrackEnv()
    try:
        parts = make_base_policy(env, name, overrides).parts
        match = next((other for other, named in NAMED_POLICIES.items()
                      if named.make(env).parts == parts), None)
    finally:
        env.close()
    if match is not None:
        return match
    raise ValueError(
        f"base_policy {name!r} with base_policy_kwargs {dict(overrides)} is no named "
        f"controller; valid: {list(NAMED_POLICIES)} with the kwargs that make one of them"
    )


def make_gate_policies(env: gym.Env, names: object, overrides: object = None) -> list[Controller]:
    """The gate's controllers: one name (and a dict of its kwargs) or a list of names (and a
    list of dicts or None, one per name), the ladder's rungs in order.

    Raises:
        ValueError: for an unknown name or kwarg, an empty list, or kwargs that do not pair
            with the names.
    """
    if isinstance(names, str):
        return [make_base_policy(env, names, overrides, "gate_policy")]
    if not isinstance(names, list | tuple) or not names:
        raise ValueError(f"gate_policy must be a name or a non-empty list of names, got {names!r}")
    overrides = [None] * len(names) if overrides is None else overrides
    if not isinstance(overrides, list | tuple) or len(overrides) != len(names):
        raise ValueError(
            f"gate_policy_kwargs for {len(names)} gate policies must be a list of {len(names)} "
            f"dicts (or None), got {overrides!r}"
        )
    return [make_base_policy(env, name, kwargs, "gate_policy")
            for name, kwargs in zip(names, overrides, strict=True)]
