"""Residual policies: a learned correction on top of a classical controller (a Gymnasium wrapper).

The agent's action is a residual r in [-1, 1]^k. Where it goes is the residual space:

| residual_space | k | what the environment receives |
| --- | --- | --- |
| ``"thrusters"`` | 7 | thrusts ``clip(a_base + s r, -1, 1)``, joints ``a_base`` |
| ``"joints"`` | 8 | joint setpoints ``clip(a_base + s r, -1, 1)``, thrusts ``a_base`` |
| ``"all"`` | 15 | every component ``clip(a_base + s r, -1, 1)`` |
| ``"wrench"`` | 6 | thrusts ``clip(a_base + B(q)^+ w / u_max, -1, 1)``, w below |
| ``"gate"`` | 1 | thrusts ``clip(a_base + g (a_gate - a_base), -1, 1)``, g below |

(with several gate controllers a_1, ..., a_n, rungs of a ladder above a_0 = a_base, the thrusts
are ``a_k + (g - k) (a_k+1 - a_k)`` for k = min(floor(g), n - 1): the gate walks up the ladder,
g = 1 the first rung's thrusts, g = n the last's; ``gate_floor`` holds g above a floor that
grows with the centre of mass's drift, a shield under the agent)

with g = clip(g_0 + s r, 0, n) (n the top rung), s = ``residual_scale``, g_0 = ``gate_offset``
(0: a zero residual is the base, any r <= 0 too), the base wrench w = s (f r_1:3, m r_4:6)
in F_0 (f, m: ``wrench_limits``) and ``a_base`` the base controller's action for the raw
observation of the wrapped environment. So observation normalisation applied *outside* this wrapper
(VecNormalize, NormalizeObservation) never reaches the base controller, and a zero residual
reproduces the base bit for bit. The wrench space allocates through the base controller's own
allocation (the thrust configuration matrix B(q) of eq. 3.55-3.58 at the measured joint
positions, its numerical filtering, eq. 3.46, and the pseudoinverse of eq. 3.60, compiled):
six meaningful directions instead of seven thrusters, whose B(q) couples them. The gate space
blends the thrusts of a second classical controller (``gate_policy``, its own design and
state, on the same raw observation) into the base's: a learned gain schedule between, say, no
thrust and stationkeeping, with g = 0 (any r <= 0) the base alone and g = 1 the second
controller's thrusts; the joints stay the base's. Several gate controllers make a ladder: say
no thrust, soft stationkeeping, stiff stationkeeping, each blend between neighbours keeping
the restoring-force compensation of the stationkeeping rungs whole.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from agents.hold import ActionHold, decision_steps
from agents.residual_config import (
    ACTION_SIZES,
    DRIFT_NORM_FEATURES,
    MASS_CENTER_FEATURES,
    MAX_DRIFT_SHAPING,
    OFFSET_FEATURES,
    RESIDUAL_DEFAULTS,
    RESIDUAL_SPACES,
    TRACK_RESIDUAL_DEFAULTS,
    checked_gate_floor,
    checked_smoothing,
    checked_wrench_limits,
    default_gate_floor,
)
from agents.residual_controllers import (
    WrenchAllocation,
    gate_rungs,
    make_base_policy,
    make_gate_policies,
)
from agents.residual_features import Drift, History, MassCenter
from baselines.controller import raw_env
from baselines.policies import make_named_policy
from usm_gym.envs.tasks import MAX_REWARD_WEIGHT
from usm_gym.validation import (
    as_bool,
    as_choice,
    as_finite_number,
    as_real_array,
    refuse_unknown_kwargs,
)


class ResidualWrapper(gym.Wrapper):
    """Act as the base controller plus ``residual_scale`` times the agent's residual.

    Args:
        env: a usm-gym environment, with its raw observations (no observation wrapper).
        base_policy: an SB3-style policy acting on ``env``'s observations, with ``reset()``
            (a :class:`~baselines.controller.Controller` for ``residual_space="wrench"``); the
            named ``RESIDUAL_DEFAULTS["base_policy"]`` controller on ``env`` when None.
        residual_space: one of :data:`RESIDUAL_SPACES` (see the module's table).
        gate_policy: for ``residual_space="gate"``, the controller whose thrusts the gate
            blends in (an SB3-style policy on ``env``'s observations, with ``reset()``), or a
            sequence of them (the ladder's rungs, in order); ``RESIDUAL_DEFAULTS``'s ladder on
            ``env`` when None; refused by other spaces.
        residual_scale: s, the largest change of each action component the residual can make
            (of the wrench, the share of ``wrench_limits``; of the gate, its largest g); 0-2,
            for the gate up to its number of rungs + 1 (the gate itself stops at the top rung
            n, :meth:`gate`). None: 1, and for the gate its number of
            rungs less ``gate_offset`` (so that g = g_0 + s at r = 1 is the top rung).
            :meth:`set_residual_scale` changes it during training (a growing residual).
        gate_offset: g_0, the gate of a zero residual (0 to the number of rungs; 0: the base):
            a residual around a constant gate, so that the agent starts from that classical
            controller (the frontier's ladder held at g_0) and learns where to leave it, with
            no dead half of its action (with g_0 = 0 every r <= 0 is the base). None: for the
            gate ``RESIDUAL_DEFAULTS``'s 0.5, the shipped agent's; other spaces have none (None
            or 0).
        gate_floor: for ``residual_space="gate"``, (l_0 [m], k [1/m]): a shield under the
            agent, the gate is at least ``min(k (l - l_0), n)``, l the horizontal length of the
            centre of mass's drift from its start (what ``observe_drift_norms`` observes first)
            and n the top rung: however low the agent holds the gate, a current that carries
            the robot past l_0 raises it (the robot in still water hardly moves its mass
            centre, :data:`MASS_CENTER_FEATURES`). k = 0 (:data:`NO_FLOOR`): no floor. None:
            for the gate ``RESIDUAL_DEFAULTS``'s (0.05, 10.0), the shipped agent's; other
            spaces have none (a slope k > 0 is refused there).
        wrench_limits: (force [N], moment [N m]) of a residual of 1 in the wrench space.
        residual_weight: the reward gets ``-residual_weight * |r|^2`` (term ``"residual"`` in
            ``info["reward_terms"]``), so that the agent leaves alone what needs no fixing.
        observe_env: begin the observation with the wrapped env's own (which the base and
            gate controllers always get); False leaves the agent only the features below, say
            a gate that sees nothing but the drift's lengths (nothing that turns with the
            current's heading).
        observe_base_action: append the base action (15,) to the observation.
        observe_offsets: append :data:`OFFSET_FEATURES` (the base's drift and its integral,
            the end-effector's error): what a current shows of itself, since the agent sees
            nothing of the water's velocity.
        observe_mass_center: append :data:`MASS_CENTER_FEATURES` (the centre of mass's drift
            and its integral), which the arm's reaction alone hardly moves.
        observe_drift_norms: append :data:`DRIFT_NORM_FEATURES` (the horizontal lengths of
            the centre of mass's drift and of its integral; the shipped agent observes them).
        observe_history: h (0-:data:`MAX_HISTORY`), the number of past observations appended
            to the present one: a short history, from which a policy can read rates and
            filter the sensors' noise (a linear policy on it is a linear filter).
        history_stride: the control steps between them (1-
            :data:`~agents.hold.MAX_DECISION_STEPS`): the observations of ``history_stride``,
            2 ``history_stride``, ..., h ``history_stride`` steps ago; with ``decision_steps``
            k and a stride of k, the agent's previous h decisions' observations.
        residual_smoothing: T [s], a first-order low-pass between the agent and the env: the
            residual that acts is u <- u + (dt / T) (r - u) each control step (dt the env's
            step, u = 0 at each reset), so the sensors' noise that a policy passes into r
            reaches the thrusts attenuated, and a held decision is approached over about T.
            0: none (u = r); otherwise at least dt. A zero residual stays zero, the base bit
            for bit; ``gate_floor`` acts on the gate at once.
        drift_shaping: w [1/m] of potential-based reward shaping (Ng, Harada and Russell 1999)
            with the potential Phi = -w |d|, d the base's measured drift from its start: the
            reward gets ``shaping_gamma * Phi(s') - Phi(s)`` (term ``"drift_shaping"``), which
            credits a thrust that stops the drift at once, not seconds later through the
            tracking error, and leaves the optimal policy unchanged when ``shaping_gamma`` is
            the algorithm's discount. 0: none.
        shaping_gamma: that discount.

    The observation is ``[env observation if observed, base action (15) if observed, offsets
    (9) if observed, mass-centre features (6) if observed, their horizontal lengths (2) if
    observed]``, at least one of them, followed by ``observe_history`` past ones (before the
    episode's first step the first observation stands in for the ones it has not had, as
    Gymnasium's ``FrameStackObservation`` pads with the reset's). ``info`` gains
    ``base_action``, ``residual_action`` (the agent's r, clipped to [-1, 1]),
    ``acting_residual`` (u, the residual that acted: r unless ``residual_smoothing``),
    ``applied_action`` (what the environment received) and, in the gate space, ``gate`` (g,
    :meth:`gate`).
    """

    def __init__(
        self,
        env: gym.Env,
        base_policy: Any = None,
        residual_space: str = RESIDUAL_DEFAULTS["residual_space"],
        gate_policy: Any = None,
        residual_scale: float | None = RESIDUAL_DEFAULTS["residual_scale"],
        gate_offset: float | None = None,
        gate_floor: tuple[float, float] | None = None,
        wrench_limits: tuple[float, float] = RESIDUAL_DEFAULTS["wrench_limits"],
        residual_weight: float = RESIDUAL_DEFAULTS["residual_weight"],
        observe_env: bool = RESIDUAL_DEFAULTS["observe_env"],
        observe_base_action: bool = RESIDUAL_DEFAULTS["observe_base_action"],
        observe_offsets: bool = RESIDUAL_DEFAULTS["observe_offsets"],
        observe_mass_center: bool = RESIDUAL_DEFAULTS["observe_mass_center"],
        observe_drift_norms: bool = RESIDUAL_DEFAULTS["observe_drift_norms"],
        observe_history: int = RESIDUAL_DEFAULTS["observe_history"],
        history_stride: int = RESIDUAL_DEFAULTS["history_stride"],
        residual_smoothing: float = RESIDUAL_DEFAULTS["residual_smoothing"],
        drift_shaping: float = RESIDUAL_DEFAULTS["drift_shaping"],
        shaping_gamma: float = RESIDUAL_DEFAULTS["shaping_gamma"],
    ) -> None:
        super().__init__(raw_env(env))
        self.residual_space = as_choice(residual_space, "residual_space", tuple(RESIDUAL_SPACES))
        self._part = RESIDUAL_SPACES[self.residual_space]
        if base_policy is None:
            base_policy = make_named_policy(RESIDUAL_DEFAULTS["base_policy"], env)
        self.base_policy = base_policy
        if self.residual_space == "gate" and gate_policy is None:
            gate_policy = make_gate_policies(
                env, RESIDUAL_DEFAULTS["gate_policy"], RESIDUAL_DEFAULTS["gate_policy_kwargs"]
            )
        elif self.residual_space != "gate" and gate_policy is not None:
            raise ValueError(
                f"gate_policy is for residual_space='gate', not {self.residual_space!r}"
            )
        self.gate_policies = gate_rungs(gate_policy)
        gate = self.residual_space == "gate"
        if gate_offset is None:
            gate_offset = RESIDUAL_DEFAULTS["gate_offset"] if gate else 0.0
        elif not gate and gate_offset != 0.0:
            raise ValueError(
                f"gate_offset is for residual_space='gate', not {self.residual_space!r}"
            )
        self.gate_offset = as_finite_number(
            gate_offset, "gate_offset", minimum=0.0, maximum=float(len(self.gate_policies))
        )
        floor = checked_gate_floor(default_gate_floor(self.residual_space) if gate_floor is None
                            else gate_floor)
        if floor[1] > 0.0 and not gate:
            raise ValueError(
                f"gate_floor is for residual_space='gate', not {self.residual_space!r}"
            )
        self.gate_floor = floor if floor[1] > 0.0 else None
        if residual_scale is None:
            residual_scale = len(self.gate_policies) - self.gate_offset if gate else 1.0
        self.set_residual_scale(residual_scale)
        self.wrench_limits = checked_wrench_limits(wrench_limits)
        self._wrench_scale = np.repeat(self.wrench_limits, 3)  # (f, f, f, m, m, m)
        self.residual_weight = as_finite_number(
            residual_weight, "residual_weight", minimum=0.0, maximum=MAX_REWARD_WEIGHT
        )
        self.observe_env = as_bool(observe_env, "observe_env")
        self.observe_base_action = as_bool(observe_base_action, "observe_base_action")
        self.observe_offsets = as_bool(observe_offsets, "observe_offsets")
        self.observe_mass_center = as_bool(observe_mass_center, "observe_mass_center")
        self.observe_drift_norms = as_bool(observe_drift_norms, "observe_drift_norms")
        self._track_center = (self.observe_mass_center or self.observe_drift_norms
                              or self.gate_floor is not None)
        self.drift_shaping = as_finite_number(
            drift_shaping, "drift_shaping", minimum=0.0, maximum=MAX_DRIFT_SHAPING
        )
        self.shaping_gamma = as_finite_number(
            shaping_gamma, "shaping_gamma", minimum=0.0, maximum=1.0
        )
        raw = env.unwrapped
        self._structure = dict(raw.observation_structure)
        self._dt = float(raw.dt)
        self.residual_smoothing = checked_smoothing(residual_smoothing, self._dt)
        if self.residual_space == "wrench":
            self._allocation = WrenchAllocation(base_policy)
        part = self._part
        size = ACTION_SIZES.get(self.residual_space, part.stop - part.start)
        self.action_space = spaces.Box(-1.0, 1.0, (size,), np.float32)
        inner = env.action_space
        low, high = [], []
        if self.observe_env:
            low.append(env.observation_space.low)
            high.append(env.observation_space.high)
        if self.observe_base_action:
            low.append(inner.low)
            high.append(inner.high)
        if self.observe_offsets:
            low.append(np.full(OFFSET_FEATURES, -np.inf, np.float32))
            high.append(np.full(OFFSET_FEATURES, np.inf, np.float32))
        if self._track_center:
            self._mass_center = MassCenter(raw.robot, self._structure)
        if self.observe_mass_center:
            low.append(np.full(MASS_CENTER_FEATURES, -np.inf, np.float32))
            high.append(np.full(MASS_CENTER_FEATURES, np.inf, np.float32))
        if self.observe_drift_norms:
            low.append(np.zeros(DRIFT_NORM_FEATURES, np.float32))
            high.append(np.full(DRIFT_NORM_FEATURES, np.inf, np.float32))
        if not low:
            raise ValueError(
                "the agent must observe something: set at least one of observe_env, "
                "observe_base_action, observe_offsets, observe_mass_center, observe_drift_norms"
            )
        self._history = History(observe_history, history_stride)
        self.observe_history, self.history_stride = self._history.length, self._history.stride
        copies = self._history.length + 1
        self.observation_space = spaces.Box(np.tile(np.concatenate(low), copies),
                                            np.tile(np.concatenate(high), copies),
                                            dtype=np.float32)
        self._base_action = np.zeros(inner.shape, dtype=np.float32)
        self._acting = np.zeros(self.action_space.shape, np.float32)
        self._gate_actions = np.zeros((len(self.gate_policies), *inner.shape), np.float32)
        self._observation = np.zeros(env.observation_space.shape)
        self._base_drift = Drift(self._dt)
        self._center_drift = Drift(self._dt)

    def set_residual_scale(self, residual_scale: float) -> None:
        """Set s (0-2; a gate's up to its rungs + 1): a growing residual lets a critic learn
        before the actor's changes are large."""
        self.residual_scale = as_finite_number(
            residual_scale, "residual_scale", minimum=0.0,
            maximum=max(2.0, len(self.gate_policies) + 1.0),
        )

    def set_max_current_speed(self, speed: float) -> None:
        """Set the wrapped env's largest random current speed [m/s] (a curriculum)."""
        from usm_gym.envs.env_checks import MAX_CURRENT_SPEED

        self.env.unwrapped.max_current_speed = as_finite_number(
            speed, "max_current_speed", minimum=0.0, maximum=MAX_CURRENT_SPEED
        )

    def reset(self, *, seed: int | None = None, options: Mapping | None = None):
        observation, info = self.env.reset(seed=seed, options=options)
        self.base_policy.reset()
        for policy in self.gate_policies:
            policy.reset()
        self._base_drift.restart(observation[self._structure["base_pos"]])
        self._acting[:] = 0.0
        if self._track_center:
            self._center_drift.restart(self._mass_center(observation))
        self._remember(observation, episode_start=True)
        present = self._features()
        self._history.restart(present)
        return self._history.observe(present), info

    def step(self, residual: np.ndarray):
        shape = self.action_space.shape
        residual = as_real_array(residual, f"residual of shape {shape}")
        if residual.shape != shape or not np.isfinite(residual).all():
            raise ValueError(f"residual must be a finite array of shape {shape}, got {residual!r}")
        residual = np.clip(residual, -1.0, 1.0).astype(np.float32)  # as Track-v1 clips
        acting = self._smoothed(residual)
        gate = self.gate(acting) if self.residual_space == "gate" else None
        base = self._base_action
        action = base.copy()
        part = self._part
        action[part] = np.clip(base[part] + self._change(acting, gate), -1.0, 1.0)
        before = self._potential() if self.drift_shaping else 0.0
        observation, reward, terminated, truncated, info = self.env.step(action)
        self._remember(observation, episode_start=False)
        penalty = -self.residual_weight * float(residual @ residual)
        shaping = self.shaping_gamma * self._potential() - before if self.drift_shaping else 0.0
        info = {
            **info,
            **({} if gate is None else {"gate": gate}),
            "base_action": base,
            "residual_action": residual,
            "acting_residual": acting,
            "applied_action": action,
            "reward_terms": {
                **info.get("reward_terms", {}), "residual": penalty, "drift_shaping": shaping
            },
            "reward_residual": penalty,
            "reward_drift_shaping": shaping,
        }
        observed = self._history.observe(self._features())
        return observed, reward + penalty + shaping, terminated, truncated, info

    def _smoothed(self, residual: np.ndarray) -> np.ndarray:
        """The residual u that acts this step: ``residual_smoothing``'s low-pass of r."""
        if not self.residual_smoothing:
            return residual
        self._acting += np.float32(self._dt / self.residual_smoothing) * (residual - self._acting)
        return self._acting.copy()

    def _potential(self) -> float:
        """Phi = -drift_shaping |d| of the latest observation."""
        return -self.drift_shaping * float(np.linalg.norm(self._base_drift.drift))

    def requested_wrench(self, residual: np.ndarray) -> np.ndarray:
        """The base wrench (6,) [N, N m] in F_0 that a wrench-space residual asks for."""
        return self.residual_scale * self._wrench_scale * np.asarray(residual, dtype=np.float64)

    def gate(self, residual: np.ndarray) -> float:
        """The gate g = clip(g_0 + s r, 0, n) of a gate-space residual r (1,) in [-1, 1]: 0 the
        base, k the k-th rung of the ladder, never past the top rung n (the thrusts are not
        extrapolated beyond it); with ``gate_floor`` at least the floor (:meth:`floor`)."""
        gate = self.gate_offset + self.residual_scale * float(residual[0])
        return min(max(gate, self.floor()), float(len(self.gate_policies)))

    def floor(self) -> float:
        """``gate_floor``'s least gate min(k (l - l_0), n) at the latest observation (0
        without a floor)."""
        if self.gate_floor is None:
            return 0.0
        start, slope = self.gate_floor
        length = float(np.linalg.norm(self._center_drift.drift[:2]))
        return float(np.clip(slope * (length - start), 0.0, len(self.gate_policies)))

    def residual_at_gate(self, gate: float) -> float:
        """The residual r = (g - g_0) / s that holds the gate at g (the inverse of
        :meth:`gate` for g > 0 and above the floor)."""
        return (gate - self.gate_offset) / self.residual_scale

    def _change(self, residual: np.ndarray, gate: float | None) -> np.ndarray:
        """The residual's change of the action components it acts on (``gate``: its gate g in
        the gate space, None in the others)."""
        if gate is not None:
            return self._gate_change(gate)
        if self.residual_space != "wrench":
            return np.float32(self.residual_scale) * residual
        q = self._observation[self._structure["joint_pos"]]
        return self._allocation(q, self.requested_wrench(residual)).astype(np.float32)

    def _gate_change(self, gate: float) -> np.ndarray:
        """The thrusts' change at gate g: up the ladder base, rung 1, ..., rung n."""
        part, base = self._part, self._base_action[self._part]
        rung = min(int(gate), len(self.gate_policies) - 1)
        upper = self._gate_actions[rung, part]
        if rung == 0:
            return np.float32(gate) * (upper - base)
        lower = self._gate_actions[rung - 1, part]
        return (lower - base) + np.float32(gate - rung) * (upper - lower)

    def _remember(self, observation: np.ndarray, episode_start: bool) -> None:
        """Keep the observation, the offsets' state and the base (and gate) action for it."""
        self._observation = observation
        if not episode_start:
            self._base_drift.update(observation[self._structure["base_pos"]])
            if self._track_center:
                self._center_drift.update(self._mass_center(observation))
        action, _ = self.base_policy.predict(observation, episode_start=np.array([episode_start]))
        self._base_action = np.asarray(action, dtype=np.float32)
        for k, policy in enumerate(self.gate_policies):
            action, _ = policy.predict(observation, episode_start=np.array([episode_start]))
            self._gate_actions[k] = action

    def _features(self) -> np.ndarray:
        """The present observation (without the history)."""
        parts = [self._observation] if self.observe_env else []
        if self.observe_base_action:
            parts.append(self._base_action)
        if self.observe_offsets:
            s, observation = self._structure, self._observation
            error = observation[s["ref_pos"]] - observation[s["ee_pos"]]
            parts += [self._base_drift.drift, self._base_drift.integral, error]
        if self.observe_mass_center:
            parts += [self._center_drift.drift, self._center_drift.integral]
        if self.observe_drift_norms:
            drift = self._center_drift
            parts.append([np.linalg.norm(drift.drift[:2]), np.linalg.norm(drift.integral[:2])])
        return np.concatenate(parts).astype(np.float32)


def make_track_residual(**kwargs: Any) -> ResidualWrapper:
    """``usm_gym/TrackResidual-v1``: Track-v1 under a classical base controller plus a residual.

    Takes every Track-v1 kwarg (defaults: :data:`TRACK_RESIDUAL_DEFAULTS`, the training
    conditions) and the residual's (:data:`RESIDUAL_DEFAULTS`): ``base_policy`` names the base
    controller (:data:`baselines.policies.NAMED_POLICIES`; default
    ``"stable-hydro-quasi-static-fused"``, the hydrodynamic GJM arm with the quasi-static
    secondary task on the fused end-effector fix and the thrusters off, which tracks the thesis
    maneuver to 0.27 cm without thrust, so every joule of thrust is the gate's),
    ``base_policy_kwargs`` (a dict) change its settings; ``gate_policy`` and
    ``gate_policy_kwargs`` name the gate space's second controller the same way, or a list of
    names and a list of dicts (or None) its ladder's rungs (:func:`make_gate_policies`; when
    ``gate_policy`` is given, ``gate_policy_kwargs`` defaults to None);
    ``decision_steps`` > 1 holds each action that many control steps (:mod:`agents.hold`). With
    ``hydrodynamics=False`` and no ``current`` given, the default current is dropped (a current
    needs the water's forces).
    """
    from usm_gym.envs import TrackEnv
    from usm_gym.envs.usm_env import kwarg_defaults

    residual = {key: kwargs.pop(key) for key in list(kwargs) if key in RESIDUAL_DEFAULTS}
    name = residual.pop("base_policy", RESIDUAL_DEFAULTS["base_policy"])
    overrides = residual.pop("base_policy_kwargs", None)
    steps = decision_steps(residual.pop("decision_steps", RESIDUAL_DEFAULTS["decision_steps"]))
    gate_given = [key for key in ("gate_policy", "gate_policy_kwargs") if key in residual]
    default_overrides = None if "gate_policy" in residual else RESIDUAL_DEFAULTS[
        "gate_policy_kwargs"]
    gate_name = residual.pop("gate_policy", RESIDUAL_DEFAULTS["gate_policy"])
    gate_overrides = residual.pop("gate_policy_kwargs", default_overrides)
    defaults = dict(TRACK_RESIDUAL_DEFAULTS)
    if kwargs.get("hydrodynamics") is False and "current" not in kwargs:
        defaults["current"] = None
    refuse_unknown_kwargs(kwargs, {"Track kwargs": list(kwarg_defaults(TrackEnv)),
                                   "residual kwargs": list(RESIDUAL_DEFAULTS)}, "TrackResidual")
    env = TrackEnv(**{**defaults, **kwargs})
    gate = None
    if residual.get("residual_space", RESIDUAL_DEFAULTS["residual_space"]) == "gate":
        gate = make_gate_policies(env, gate_name, gate_overrides)
    elif gate_given:
        raise ValueError("gate_policy and gate_policy_kwargs are for residual_space='gate'")
    wrapper = ResidualWrapper(
        env, make_base_policy(env, name, overrides), gate_policy=gate, **residual
    )
    return wrapper if steps == 1 else ActionHold(wrapper, steps)
