"""The thesis's controllers as policies on the usm-gym environments (thesis chapter 3).

Both policies act from the observation alone (plus internal state such as the attitude-damping
switch), through the same action space an RL agent uses, and follow Stable-Baselines3's
``predict(obs, state=None, episode_start=None, deterministic=True) -> (action, state)`` for
single and batched observations.
"""

from __future__ import annotations

import dataclasses

import gymnasium as gym
import numpy as np

from baselines import ik
from baselines.allocation import ALLOCATION_EPSILON, ALLOCATION_LAMBDA_N, allocate_thrust
from baselines.attitude import attitude_pd, stationkeeping_pd
from baselines.compiled_attitude import attitude_thrust_actions
from baselines.compiled_reference import CompiledReferenceStep, is_compilable
from baselines.feedback import position_feedback, velocity_feedback
from baselines.hydrostatics import equilibrium_from_centers
from baselines.joint_limits import DEFAULT_ALPHA, joint_limit_weights
from usm_gym.design_kinematics import KINEMATICS_BACKENDS
from usm_gym.spatial import quat_to_matrix, rotation_vector
from usm_gym.validation import as_bool, as_choice, as_finite_number, as_integer
from usm_gym.water import DEFAULT_ADDED_MASS_COEFFICIENT

FEEDBACK_MODES = ("none", "velocity", "position")
GJM_MODELS = ("rigid", "hydrodynamic")
"""The momentum the GJM keeps zero: the rigid body's (the thesis's) or body plus entrained water."""
IK_METHODS = (
    "pseudoinverse",
    "weighted_pseudoinverse",
    "dls",
    "weighted_dls",
    "numerical_filtering",
)


SHARED_SETTINGS = (
    "task_dof",
    "feedback",
    "position_gain",
    "orientation_gain",
    "epsilon",
    "lambda_max",
    "servo_compensation",
    "kinematics",
)
"""The constructor arguments both policies pass to their shared base."""


@dataclasses.dataclass
class _EpisodeState:
    """What a policy remembers within one episode."""

    attitude_damping: bool = False
    limit_magnitude: np.ndarray | None = None
    base_setpoint: tuple[np.ndarray, np.ndarray] | None = None
    servo_setpoint: np.ndarray | None = None


class _EnvPolicy:
    """Shared plumbing: reads the env's observation layout, action scaling and robot model."""

    def __init__(
        self,
        env: gym.Env,
        *,
        task_dof: int | None,
        feedback: str,
        position_gain: float,
        orientation_gain: float,
        epsilon: float,
        lambda_max: float,
        servo_compensation: bool,
        kinematics: str,
        design_added_mass: float | None = None,
    ) -> None:
        self.feedback = as_choice(feedback, "feedback", FEEDBACK_MODES)
        kinematics = as_choice(kinematics, "kinematics", tuple(KINEMATICS_BACKENDS))
        self.position_gain = _gain(position_gain, "position_gain")
        self.orientation_gain = _gain(orientation_gain, "orientation_gain")
        self.epsilon = as_finite_number(epsilon, "epsilon", minimum=0.0, strict=True)
        self.lambda_max = _gain(lambda_max, "lambda_max")
        self.servo_compensation = as_bool(servo_compensation, "servo_compensation")
        env = _raw_observation_env(env).unwrapped
        self.robot = env.robot
        self.kinematics = kinematics
        self.design = KINEMATICS_BACKENDS[kinematics](self.robot, design_added_mass)
        self.control_dt = env.dt
        self.structure = dict(env.observation_structure)
        self.task_dof = env.task_dof if task_dof is None else as_integer(task_dof, "task_dof")
        if self.task_dof not in (3, 6):
            raise ValueError(f"task_dof must be 3 or 6, got {task_dof}")
        if self.task_dof == 6 and "ref_quat" not in self.structure:
            raise ValueError("task_dof=6 needs an environment with an orientation reference")
        self.action_size = env.action_space.shape[0]
        self._states: list[_EpisodeState] = []

    def reset(self) -> None:
        """Forget the episode state (attitude-damping switch, joint-limit history, setpoints)."""
        self._states = []

    def predict(
        self,
        observation: np.ndarray,
        state: object = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, None]:
        """Action(s) for one observation (obs_dim,) or a batch (n_envs, obs_dim).

        ``episode_start`` (n_envs,) marks environments whose episode just began: their state is
        reset. ``state`` and ``deterministic`` exist for SB3 compatibility (the policy is
        deterministic and keeps its state itself); the returned state is None.
        """
        observation = np.asarray(observation, dtype=np.float64)
        single = observation.ndim == 1
        batch = observation[None] if single else observation
        if batch.ndim != 2 or batch.shape[1] != self.structure["phase"].stop:
            raise ValueError(
                f"observation must have shape ({self.structure['phase'].stop},) or "
                f"(n_envs, {self.structure['phase'].stop}), got {observation.shape}"
            )
        starts = None
        if episode_start is not None:
            starts = np.flatnonzero(np.asarray(episode_start, dtype=bool).reshape(-1))
        actions = self._batch_actions(batch, starts).astype(np.float32)
        return (actions[0] if single else actions), None

    def _batch_actions(self, batch: np.ndarray, starts: np.ndarray | None) -> np.ndarray:
        """Actions (n, action_size) for observations (n, obs_dim); the environments ``starts``
        begin a new episode."""
        while len(self._states) < len(batch):
            self._states.append(_EpisodeState())
        for index in [] if starts is None else starts:
            self._states[index] = _EpisodeState()
        return np.array([self._act(obs, self._states[i]) for i, obs in enumerate(batch)])

    def _act(self, observation: np.ndarray, state: _EpisodeState) -> np.ndarray:
        raise NotImplementedError

    def _get(self, observation: np.ndarray, name: str) -> np.ndarray:
        return observation[self.structure[name]]

    def _configuration(self, observation: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The observed joint positions q and base orientation ^IR_0; the design model is set
        to q."""
        q = self._get(observation, "joint_pos")
        self.design.set_configuration(q)
        return q, quat_to_matrix(self._get(observation, "base_quat"))

    def _task_velocity(self, observation: np.ndarray) -> np.ndarray:
        """Commanded task velocity from the reference and the chosen feedback (eq. 3.27, 3.29)."""
        feedback, gain, gain_o = self.feedback, self.position_gain, self.orientation_gain
        desired = self._get(observation, "ref_vel")
        measured = self._get(observation, "ee_twist")
        if feedback == "velocity":
            linear = velocity_feedback(desired, measured[:3])
        elif feedback == "position":
            linear = position_feedback(
                desired, self._get(observation, "ref_pos"), self._get(observation, "ee_pos"), gain
            )
        else:
            linear = desired
        if self.task_dof == 3:
            return linear
        desired_rate = self._get(observation, "ref_ang_vel")
        if feedback == "velocity":
            angular = velocity_feedback(desired_rate, measured[3:])
        elif feedback == "position":
            R_d = quat_to_matrix(self._get(observation, "ref_quat"))
            R_E = quat_to_matrix(self._get(observation, "ee_quat"))
            angular = desired_rate + gain_o * rotation_vector(R_d @ R_E.T)
        else:
            angular = desired_rate
        return np.concatenate([linear, angular])

    def _joint_action(
        self, joint_rates: np.ndarray, q: np.ndarray, state: _EpisodeState
    ) -> np.ndarray:
        """Joint rates [rad/s] as actions in [-1, 1], scaled down together if one saturates.

        With ``servo_compensation`` the policy inverts the first-order servo (time constant tau,
        read from the MJCF): it moves the setpoint s (which it tracks, as the env integrates its
        actions from the episode's start configuration) to q + q_dot dt / (1 - exp(-dt / tau)),
        so that the joints move by q_dot dt over the step instead of lagging by tau.
        """
        robot = self.robot
        if not self.servo_compensation:
            action = joint_rates / robot.max_joint_speed
            peak = np.abs(action).max()
            return action / peak if peak > 1.0 else action
        if state.servo_setpoint is None:
            state.servo_setpoint = q.copy()
        dt = self.control_dt
        lead = dt / -np.expm1(-dt / robot.servo_time_constant)
        target = np.clip(q + joint_rates * lead, robot.joint_lower, robot.joint_upper)
        action = (target - state.servo_setpoint) / (robot.max_joint_speed * dt)
        peak = np.abs(action).max()
        action = action / peak if peak > 1.0 else action
        state.servo_setpoint = np.clip(
            state.servo_setpoint + action * robot.max_joint_speed * dt,
            robot.joint_lower,
            robot.joint_upper,
        )
        return action

    def _thrust_action(self, wrench: np.ndarray) -> np.ndarray:
        """Thruster actions for a wrench on the base (base frame) through B(q) (eq. 3.55-3.61)."""
        B = self.design.thrust_configuration_matrix()
        return allocate_thrust(B, wrench, self.robot.max_thrust) / self.robot.max_thrust


class ReferencePolicy(_EnvPolicy):
    """The thesis's full controller: GJM inverse kinematics with feedback and attitude damping.

    Each step: the generalized Jacobian J*(q, ^IR_0) (eq. 3.1-3.12) of the observed configuration;
    a task velocity from the reference with ``feedback`` ("none", "velocity": eq. 3.27,
    "position": CLIK eq. 3.29 with K = ``position_gain`` I); joint rates from ``ik`` (default
    weighted damped least squares with adaptive damping and joint-limit weights, eq. 3.43-3.45,
    3.52-3.54). With ``attitude_damping``, once the reference has ended (phase 1, t = 7 s for the
    thesis maneuver) the thrusters drive the base toward its predicted hydrostatic equilibrium
    (eq. 3.24) with the quaternion PD of eq. 3.33, through B(q) allocation (eq. 3.60).

    Args:
        env: a usm-gym environment (wrapped or not).
        feedback: "none", "velocity" or "position".
        ik: one of :data:`IK_METHODS`.
        position_gain: K of the CLIK law [1/s].
        orientation_gain: the same for orientation, 6-DOF tasks [1/s].
        attitude_damping: switch the attitude controller on when the reference ends.
        attitude_kp: K_p of eq. 3.33 [N m].
        attitude_kd: K_d of eq. 3.33 [N m s].
        task_dof: 3 (position) or 6 (pose); the env's task by default.
        epsilon: singular-value threshold of the adaptive damping (eq. 3.43).
        lambda_max: largest damping factor (eq. 3.43).
        lambda_w: weight of the joint-limit term (eq. 3.44).
        lambda_min: floor of the damping in weighted DLS (see
            :func:`baselines.ik.weighted_damped_least_squares`).
        limit_alpha: alpha of the normalised joint-limit gradient (eq. 3.52).
        servo_compensation: invert the joints' first-order servo lag (not in the thesis).
        kinematics: "mujoco" (:class:`~usm_gym.design_kinematics.DesignKinematics`, a private
            MuJoCo copy of the design model) or "numpy" (the reference implementation); they
            agree to rounding.
        gjm: "rigid" (the thesis: zero momentum of the robot) or "hydrodynamic" (zero momentum
            of the robot plus the water it entrains, strip-theory added mass with C_a = 1:
            :mod:`usm_gym.water`). Not in the thesis.
        stabilize: add the base-damping secondary task (:meth:`_with_base_damping`).
        stabilize_weight, stabilize_gain: its weight w and rate k [1/s].
        compiled: run the whole step as one compiled call per ``predict``, for a batch too
            (:mod:`baselines.compiled_reference`), where it covers the settings (see
            :attr:`is_compiled`); False always runs the numpy path, the reference it is tested
            against.
    """

    def __init__(
        self,
        env: gym.Env,
        feedback: str = "position",
        ik: str = "weighted_dls",
        position_gain: float = 3.0,
        orientation_gain: float = 1.0,
        attitude_damping: bool = True,
        attitude_kp: float = 100.0,
        attitude_kd: float = 20.0,
        task_dof: int | None = None,
        epsilon: float = ik.EPSILON,
        lambda_max: float = ik.LAMBDA_MAX,
        lambda_w: float = ik.LAMBDA_W,
        lambda_min: float = ik.LAMBDA_MIN,
        limit_alpha: float = DEFAULT_ALPHA,
        servo_compensation: bool = False,
        kinematics: str = "mujoco",
        gjm: str = "rigid",
        stabilize: bool = False,
        stabilize_weight: float = 0.1,
        stabilize_gain: float = 1.0,
        compiled: bool = True,
    ) -> None:
        arguments = locals()
        gjm = as_choice(gjm, "gjm", GJM_MODELS)
        design_added_mass = DEFAULT_ADDED_MASS_COEFFICIENT if gjm == "hydrodynamic" else None
        super().__init__(
            env,
            **{name: arguments[name] for name in SHARED_SETTINGS},
            design_added_mass=design_added_mass,
        )
        self.ik = as_choice(ik, "ik", IK_METHODS)
        self.gjm = gjm
        self.stabilize = as_bool(stabilize, "stabilize")
        self.stabilize_weight = _gain(stabilize_weight, "stabilize_weight")
        self.stabilize_gain = _gain(stabilize_gain, "stabilize_gain")
        self.attitude_damping = as_bool(attitude_damping, "attitude_damping")
        self.attitude_kp = _gain(attitude_kp, "attitude_kp")
        self.attitude_kd = _gain(attitude_kd, "attitude_kd")
        self.lambda_w = _gain(lambda_w, "lambda_w")
        self.lambda_min = _gain(lambda_min, "lambda_min")
        self.limit_alpha = as_finite_number(limit_alpha, "limit_alpha", minimum=0.0, strict=True)
        compiled = as_bool(compiled, "compiled")
        robot = self.robot  # the attitude step's weight g m_tot and buoyancy rho g V_tot [N]
        self.hydrostatic_forces = (
            robot.gravity * robot.total_mass,
            robot.water_density * robot.gravity * float(robot.volumes.sum()),
        )
        self._compiled = None
        if compiled and is_compilable(self):
            self._compiled = CompiledReferenceStep(self)

    def __getstate__(self) -> dict:
        """Pickling and copying leave out the compiled step (it holds addresses into its own
        MjData) and keep its episode state; :meth:`__setstate__` rebuilds it."""
        state = self.__dict__.copy()
        compiled = state.pop("_compiled")
        state["_compiled_episodes"] = None if compiled is None else compiled.episode_state()
        return state

    def __setstate__(self, state: dict) -> None:
        episodes = state.pop("_compiled_episodes")
        self.__dict__.update(state)
        self._compiled = None
        if episodes is not None:
            self._compiled = CompiledReferenceStep(self)
            self._compiled.restore(episodes)

    @property
    def is_compiled(self) -> bool:
        """Whether ``predict`` runs the compiled step (the settings of
        :data:`baselines.compiled_reference.COMPILED_SETTINGS`, ``lambda_min`` > 0, and MuJoCo's
        library found) rather than the numpy path."""
        return self._compiled is not None

    def reset(self) -> None:
        super().reset()
        if self._compiled is not None:
            self._compiled.reset()

    def _batch_actions(self, batch: np.ndarray, starts: np.ndarray | None) -> np.ndarray:
        if self._compiled is None:
            return super()._batch_actions(batch, starts)
        if starts is not None:
            self._compiled.reset(starts)
        return self._compiled(batch)

    def _act(self, observation: np.ndarray, state: _EpisodeState) -> np.ndarray:
        robot = self.robot
        q, R_I0 = self._configuration(observation)
        J = self.design.generalized_jacobian(R_I0)[: self.task_dof]
        t_dot = self._task_velocity(observation)
        if self.stabilize:
            J, t_dot = self._with_base_damping(J, t_dot, observation, R_I0)
        action = np.zeros(self.action_size)
        action[: robot.n_joints] = self._joint_action(self._solve(J, t_dot, q, state), q, state)
        if self.attitude_damping and (
            state.attitude_damping or self._get(observation, "phase")[0] >= 1.0
        ):
            state.attitude_damping = True
            action[robot.n_joints :] = self._attitude_thrust(observation, R_I0)
        return action

    def _with_base_damping(
        self, J: np.ndarray, t_dot: np.ndarray, observation: np.ndarray, R_I0: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """The stabilising secondary task (not in the thesis): also ask the arm to damp the
        base's rotation through the reaction, omega_0 = J_b qdot -> -k omega_0.

        J_b (3, 8) is the angular part of the free-floating base Jacobian (section 3.1.1): how
        joint rates turn the base at zero momentum. Stacked as a soft task with weight w,

            [J*; w J_b] qdot = [t_c; -w k omega_0],

        one weighted DLS solve trades end-effector tracking against a base angular velocity
        that decays at rate k. The restoring moment turns the base whenever the arm shifts the
        COM under the COB; with CLIK alone that base rotation moves the end-effector, the arm
        corrects, and the loop has a growing oscillation (the hydrostatic roll pendulum). The
        secondary task feeds the base's rate back through the arm, which damps that mode.
        """
        J_b = self.design.base_angular_jacobian(R_I0)
        omega = R_I0 @ self._get(observation, "base_ang_vel")  # in F_I
        w, k = self.stabilize_weight, self.stabilize_gain
        return np.vstack([J, w * J_b]), np.concatenate([t_dot, -w * k * omega])

    def _solve(self, J: np.ndarray, t_dot: np.ndarray, q: np.ndarray, state: _EpisodeState):
        robot = self.robot
        if self.ik == "pseudoinverse":
            return ik.pseudoinverse(J, t_dot)
        if self.ik == "dls":
            return ik.damped_least_squares(J, t_dot, self.epsilon, self.lambda_max)
        if self.ik == "numerical_filtering":
            return ik.numerical_filtering(J, t_dot, self.epsilon)
        offset = self.ik == "weighted_dls"
        weights, state.limit_magnitude = joint_limit_weights(
            q,
            robot.joint_lower,
            robot.joint_upper,
            state.limit_magnitude,
            self.limit_alpha,
            offset=offset,
        )
        if offset:
            return ik.weighted_damped_least_squares(
                J, t_dot, weights, self.lambda_w, self.epsilon, self.lambda_max, self.lambda_min
            )
        return ik.weighted_pseudoinverse(J, t_dot, weights)

    def _attitude_thrust(self, observation: np.ndarray, R_I0: np.ndarray):
        """Thrusts that turn the base toward its predicted equilibrium (eq. 3.24, 3.33); with
        the MuJoCo design model in one compiled call (:mod:`baselines.compiled_attitude`)."""
        if self.kinematics == "mujoco":
            design = self.design
            return attitude_thrust_actions(
                R_I0,
                self._get(observation, "base_ang_vel"),
                *design.mass_and_buoyancy_centers(),
                design.data.site_xmat,
                design.data.site_xpos,
                design.thruster_sites,
                self.robot.max_thrust,
                self.attitude_kp,
                self.attitude_kd,
                *self.hydrostatic_forces,
                ALLOCATION_EPSILON,
                ALLOCATION_LAMBDA_N,
            )
        setpoint = equilibrium_from_centers(*self.design.mass_and_buoyancy_centers(), R_I0)
        restoring = self.design.restoring_forces(R_I0)[3:]
        moment = attitude_pd(
            R_I0,
            setpoint,
            self._get(observation, "base_ang_vel"),
            self.attitude_kp,
            self.attitude_kd,
            restoring,
        )
        return self._thrust_action(np.concatenate([np.zeros(3), moment]))


class TraditionalPolicy(_EnvPolicy):
    """The thesis's Case 0: stationkeeping of the base with thrusters plus fixed-base IK.

    The thrusters hold the base at its pose at the start of the episode with the full-pose
    quaternion PD (K_p = 200 I, K_o = 400 I, K_d = 50 I, restoring forces compensated) allocated
    through B(q); the arm moves as if the base were fixed, by damped least squares on the
    fixed-base Jacobian ^IR_0 J_g^0 (eq. 2.11, 3.42), with ``feedback`` as in
    :class:`ReferencePolicy` ("none" in the thesis).
    """

    def __init__(
        self,
        env: gym.Env,
        feedback: str = "none",
        position_gain: float = 3.0,
        orientation_gain: float = 1.0,
        kp: float = 200.0,
        ko: float = 400.0,
        kd: float = 50.0,
        task_dof: int | None = None,
        epsilon: float = ik.EPSILON,
        lambda_max: float = ik.LAMBDA_MAX,
        servo_compensation: bool = False,
        kinematics: str = "mujoco",
    ) -> None:
        arguments = locals()
        super().__init__(env, **{name: arguments[name] for name in SHARED_SETTINGS})
        self.kp, self.ko, self.kd = _gain(kp, "kp"), _gain(ko, "ko"), _gain(kd, "kd")

    def _act(self, observation: np.ndarray, state: _EpisodeState) -> np.ndarray:
        robot = self.robot
        q, R_I0 = self._configuration(observation)
        position = self._get(observation, "base_pos")
        if state.base_setpoint is None:
            state.base_setpoint = (R_I0.copy(), position.copy())
        fixed_base = self.design.base_jacobian()
        J = np.vstack([R_I0 @ fixed_base[:3], R_I0 @ fixed_base[3:]])[: self.task_dof]
        t_dot = self._task_velocity(observation)
        body_velocity = np.concatenate(
            [self._get(observation, "base_lin_vel"), self._get(observation, "base_ang_vel")]
        )
        wrench = stationkeeping_pd(
            R_I0,
            position,
            *state.base_setpoint,
            body_velocity,
            self.kp,
            self.ko,
            self.kd,
            self.design.restoring_forces(R_I0),
        )
        action = np.zeros(self.action_size)
        action[: robot.n_joints] = self._joint_action(
            ik.damped_least_squares(J, t_dot, self.epsilon, self.lambda_max), q, state
        )
        action[robot.n_joints :] = self._thrust_action(wrench)
        return action


def _raw_observation_env(env: gym.Env) -> gym.Env:
    """``env`` if its observations are the usm-gym env's own; otherwise raise.

    The policies index the observation by the env's ``observation_structure``, in SI units: a
    wrapper that changes the observation (NormalizeObservation, FrameStack, ...) would make them
    act on wrong numbers without a sign of it.
    """
    if not isinstance(env, gym.Env):
        if hasattr(env, "num_envs"):
            raise TypeError(
                f"got a vectorised environment ({type(env).__name__}, {env.num_envs} envs); "
                "pass one of its environments instead (e.g. vec_env.envs[0], or gym.make(id) "
                "with the same kwargs): predict() takes the batched observations (n_envs, "
                "obs_dim) and episode_start"
            )
        raise TypeError(f"expected a usm-gym gymnasium.Env, got {type(env).__name__}")
    layer = env
    while isinstance(layer, gym.Wrapper):
        inner = layer.env
        if isinstance(layer, gym.ObservationWrapper) or layer.observation_space != getattr(
            inner, "observation_space", layer.observation_space
        ):
            raise ValueError(
                f"{type(layer).__name__} changes the observations, and the policy reads the raw "
                "usm-gym observation: build the policy on the env inside that wrapper (the "
                "residual wrapper in agents does so for you)"
            )
        layer = inner
    if not hasattr(layer, "observation_structure"):
        raise TypeError(f"expected a usm-gym environment, got {type(layer).__name__}")
    return env


def _gain(value: object, name: str) -> float:
    """A gain, weight or damping factor: a finite real number >= 0 (``ValueError`` naming it
    otherwise)."""
    return as_finite_number(value, name, minimum=0.0)
