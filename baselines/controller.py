"""Controllers composed from parts, as mink composes tasks and limits (thesis chapter 3).

A :class:`Controller` has a joint part and a thruster part:

- :class:`JointPart`: an :class:`EndEffectorTask` on the generalized Jacobian (eq. 3.5, the
  free-floating robot) or the fixed-base one (eq. 2.11), with the reference's feedback (eq.
  3.27, 3.29); an optional :class:`BaseRateTask` stacked under it; a :class:`JointSolver`
  (weighted damped least squares with adaptive damping and joint-limit weights, eq. 3.43-3.54,
  or another solver of :mod:`baselines.ik`); optional servo compensation.
- a thruster part: :class:`NoThrusters`, :class:`AttitudeDamping` toward the predicted
  hydrostatic equilibrium (eq. 3.24, 3.33), :class:`Stationkeeping` of the base pose (Case 0) or
  :class:`MassCenterKeeping` of the robot's centre of mass, each allocated through B(q) (eq.
  3.55-3.61).

Every composition runs the kernels of :mod:`baselines.controller_kernels`: compiled, one call
per ``predict`` (``compiled=True``), or from Python with the design model's Python queries
(``compiled=False``). :class:`~baselines.ReferencePolicy` and
:class:`~baselines.TraditionalPolicy` are presets. Every part is a named tuple of its settings.
"""

from __future__ import annotations

import dataclasses
import math
from typing import NamedTuple

import gymnasium as gym
import numpy as np

from baselines import ik
from baselines.allocation import ALLOCATION_EPSILON, ALLOCATION_LAMBDA_N
from baselines.compiled_controller import CompiledStep
from baselines.controller_kernels import (
    FEEDBACK_MODES,
    FIELDS,
    JACOBIANS,
    SOLVERS,
    STATE_SWITCHES,
    Composition,
    Gains,
    control_step,
)
from baselines.joint_limits import DEFAULT_ALPHA
from usm_gym import mjcf, mujoco_c
from usm_gym.design_kinematics import KINEMATICS_BACKENDS
from usm_gym.validation import (
    as_bool,
    as_choice,
    as_episode_starts,
    as_finite_number,
    as_integer,
    as_real_array,
)
from usm_gym.water import DEFAULT_ADDED_MASS_COEFFICIENT

GJM_MODELS = ("rigid", "hydrodynamic")
"""The momentum the GJM keeps zero: the rigid body's (the thesis's) or body plus entrained water."""
COMPILED_MODES = (True, False, "auto")
MAX_DAMPING = 1e3
"""Largest damping factor of the IK (``lambda_max``, ``lambda_w``, ``lambda_min``): they enter
squared, and 1e155 overflows (NaN actions)."""
MAX_BASE_RATE_WEIGHT = 1e3
"""Largest base-rate task weight: its rows enter squared beside the end-effector task's, and
1e6 made the solve lose every digit (NaN actions from the second step)."""
EXACT_SOLVERS = ("pseudoinverse", "weighted_pseudoinverse")
"""Solvers without damping (eq. 3.36-3.40): they need no more task rows than joints."""


class EndEffectorTask(NamedTuple):
    """The end-effector's task. ``jacobian``: "generalized" (the GJM, eq. 3.5), "fixed_base"
    (^IR_0 J_g^0, eq. 2.11, as if the base did not move) or "equilibrium" (position tasks: the
    GJM blended with the equilibrium-aware Jacobian of the slowly moving robot that stays at
    its hydrostatic equilibrium, :func:`usm_gym.kinematics.equilibrium_aware_jacobian`,
    J = (1 - ``blend``) J* + ``blend`` J_eq; not in the thesis); ``feedback``: "none",
    "velocity" (eq. 3.27) or "position" (CLIK, eq. 3.29, K = ``position_gain`` I [1/s], and
    ``orientation_gain`` for 6-DOF tasks, plus ``velocity_gain`` D times the velocity error of
    eq. 3.27, position and orientation, not in the thesis); ``task_dof``: 3 or 6, the env's task
    when None; ``quasi_static_weight`` b > 0 adds a secondary task in the null space of the
    end-effector task that asks the equilibrium-aware Jacobian for the same velocity
    (:func:`baselines.ik.quasi_static_correction`, position tasks, not in the thesis);
    ``fix_weight`` w < 1 replaces the measured end-effector position, wherever the controller
    reads it (CLIK here, the reach push of :class:`MassCenterKeeping`), by its fusion with the
    base's fix through the design model's forward kinematics
    (:func:`baselines.estimation.fused_end_effector_fix`; 1: the measured fix alone, the
    thesis)."""

    jacobian: str = "generalized"
    feedback: str = "position"
    position_gain: float = 3.0
    orientation_gain: float = 1.0
    task_dof: int | None = None
    blend: float = 1.0
    velocity_gain: float = 0.0
    quasi_static_weight: float = 0.0
    fix_weight: float = 1.0


class BaseRateTask(NamedTuple):
    """A secondary task that damps the base's rotation through the arm's reaction (not in the
    thesis): [J; w J_b] qdot = [t_c; -w k omega_0], J_b (3, 8) the base's angular velocity per
    joint rate at zero momentum (section 3.1.1), ``weight`` w, ``gain`` k [1/s]. One solve
    trades end-effector tracking against a base rotation decaying at rate k; it damps the
    hydrostatic roll pendulum that CLIK alone excites."""

    weight: float = 0.1
    gain: float = 1.0


class JointSolver(NamedTuple):
    """The velocity-level IK (:data:`~baselines.controller_kernels.SOLVERS`, defaults
    :mod:`baselines.ik`'s): adaptive damping ``epsilon`` and ``lambda_max`` (eq. 3.43) with
    the floor ``lambda_min``; joint-limit term weight ``lambda_w`` (eq. 3.44) and gradient
    scale ``limit_alpha`` (eq. 3.52)."""

    method: str = "weighted_dls"
    epsilon: float = ik.EPSILON
    lambda_max: float = ik.LAMBDA_MAX
    lambda_w: float = ik.LAMBDA_W
    lambda_min: float = ik.LAMBDA_MIN
    limit_alpha: float = DEFAULT_ALPHA


class JointPart(NamedTuple):
    """What the joints do: the end-effector task, an optional base-rate task, the solver, and
    ``servo_compensation`` (lead the first-order servo: setpoint q + qdot dt / (1 -
    exp(-dt / tau)), not in the thesis)."""

    task: EndEffectorTask = EndEffectorTask()
    base_rate: BaseRateTask | None = None
    solver: JointSolver = JointSolver()
    servo_compensation: bool = False


class NoThrusters(NamedTuple):
    """The thrusters stay off."""


class AttitudeDamping(NamedTuple):
    """Quaternion PD of the base orientation toward its predicted hydrostatic equilibrium
    (eq. 3.24, 3.33), K_p = ``kp`` [N m], K_d = ``kd`` [N m s], restoring moment compensated;
    from the step the reference ends (phase 1, the thesis's Case 8) with ``after_reference``,
    else always."""

    kp: float = 100.0
    kd: float = 20.0
    after_reference: bool = True


class Stationkeeping(NamedTuple):
    """Full-pose quaternion PID of the base toward its pose at the episode's first step
    (thesis Case 0: K_p = 200 I [N/m], K_o = 400 I [N m], K_d = 50 I [N s/m, N m s], and no
    integral): the force -^IR_0^T (K_p e + K_i int e dt) with e = p - p_d in F_I, the moment
    -K_o sgn(eta~) eps~ (eq. 3.33's error), both damped by -K_d nu, plus ``restoring`` times
    the restoring forces g (1: compensated, 0: not). The integral ``ki`` [N/(m s)] removes the
    steady offset a constant push (a current) leaves; its state is clamped to
    +-``integral_limit`` [m s] per axis (anti-windup)."""

    kp: float = 200.0
    ko: float = 400.0
    kd: float = 50.0
    ki: float = 0.0
    integral_limit: float = 0.5
    restoring: float = 1.0


class MassCenterKeeping(NamedTuple):
    """PID of the robot's centre of mass (eq. 3.17-3.20, from the measured base pose and joints)
    toward where it was at the episode's first step, the force applied at the centre of mass
    (not in the thesis; :func:`baselines.attitude.mass_center_keeping`): K_p = ``kp`` [N/m],
    K_d = ``kd`` [N s/m] on its velocity, K_i = ``ki`` [N/(m s)] with the integral clamped to
    +-``integral_limit`` [m s] per axis, and a damping moment -K_w omega, K_w = ``rate_kd``
    [N m s]. Without thrust the GJM's zero momentum keeps the centre of mass where it is however
    the arm swings the base; a current carries it away. So the thrust answers the outside push
    and leaves the arm's reactions (which the GJM plans with) alone, where stationkeeping holds
    the base's pose against them too.

    ``reach_kp`` K_r [N/m] adds the reach push (0: none): a force along the base's x axis of K_r
    times the end-effector's position error along it, the error estimated by the complementary
    filter of the measured end-effector position and velocity with time constant
    ``reach_time_constant`` [s] (:func:`baselines.estimation.complementary_position`; the
    2 cm position fix alone makes the push mostly noise). The nearly straight arm cannot reach
    further out along its axis, so a reference out there (a current carrying the robot back
    from the end-effector towards the base) is the thrusters' to bring within reach."""

    kp: float = 100.0
    kd: float = 40.0
    ki: float = 15.0
    integral_limit: float = 0.5
    rate_kd: float = 0.0
    reach_kp: float = 0.0
    reach_time_constant: float = 1.0


ThrusterPart = NoThrusters | AttitudeDamping | Stationkeeping | MassCenterKeeping
DEFAULT_JOINTS = JointPart()
"""The thesis's joint part: GJM, CLIK (K = 3 I), weighted DLS with joint-limit weights."""
DEFAULT_THRUSTERS = AttitudeDamping()
"""The thesis's thruster part (Case 8): attitude damping once the reference has ended."""
THRUSTER_CODES = {NoThrusters: 0, AttitudeDamping: 1, Stationkeeping: 2, MassCenterKeeping: 3}


@dataclasses.dataclass
class ControllerState:
    """What a controller remembers per environment within an episode (see
    :data:`~baselines.controller_kernels.STATE_SWITCHES`)."""

    switches: np.ndarray = dataclasses.field(
        default_factory=lambda: np.zeros((0, len(STATE_SWITCHES)), dtype=np.bool_)
    )
    limit_magnitude: np.ndarray = dataclasses.field(
        default_factory=lambda: np.zeros((0, mjcf.N_JOINTS))
    )
    base_state: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros((0, 18)))
    servo_setpoint: np.ndarray = dataclasses.field(
        default_factory=lambda: np.zeros((0, mjcf.N_JOINTS))
    )

    def grow(self, n: int) -> None:
        """Room for ``n`` environments (new ones start a fresh episode)."""
        extra = n - len(self.switches)
        if extra <= 0:
            return
        for field in dataclasses.fields(self):
            array = getattr(self, field.name)
            zeros = np.zeros((extra, *array.shape[1:]), dtype=array.dtype)
            setattr(self, field.name, np.concatenate([array, zeros]))

    def reset(self, indices: np.ndarray | None = None) -> None:
        """Forget the episode of the environments ``indices`` (all when None)."""
        if indices is None:
            self.switches[:] = False
        else:
            self.switches[indices[indices < len(self.switches)]] = False


class Controller:
    """A controller composed from a joint part and a thruster part, with SB3's ``predict``.

    Args:
        env: a usm-gym environment (wrapped or not, with its raw observations).
        joints: the :class:`JointPart`.
        thrusters: :class:`NoThrusters`, :class:`AttitudeDamping`, :class:`Stationkeeping` or
            :class:`MassCenterKeeping`.
        kinematics: "mujoco" (:class:`~usm_gym.design_kinematics.DesignKinematics`, a private
            MuJoCo copy of the design model) or "numpy" (the reference implementation).
        gjm: "rigid" (the thesis: zero momentum of the robot) or "hydrodynamic" (of the robot
            plus the water it entrains, C_a = 1, :mod:`usm_gym.water`).
        compiled: True: one compiled call per ``predict`` (needs ``kinematics="mujoco"`` and
            MuJoCo's C library, else ``ValueError``); False: the same kernels called from
            Python, with the design model's Python queries; "auto": compiled where it can be.
    """

    def __init__(
        self,
        env: gym.Env,
        joints: JointPart = DEFAULT_JOINTS,
        thrusters: ThrusterPart = DEFAULT_THRUSTERS,
        *,
        kinematics: str = "mujoco",
        gjm: str = "rigid",
        compiled: bool | str = True,
    ) -> None:
        self.joints = _check_joint_part(joints)
        self.thrusters = _check_thruster_part(thrusters)
        self.kinematics = as_choice(kinematics, "kinematics", tuple(KINEMATICS_BACKENDS))
        self.gjm = as_choice(gjm, "gjm", GJM_MODELS)
        if compiled not in COMPILED_MODES or not isinstance(compiled, bool | str):
            raise ValueError(f"compiled must be True, False or 'auto', got {compiled!r}")
        env = raw_env(env).unwrapped
        self.robot = env.robot
        added_mass = DEFAULT_ADDED_MASS_COEFFICIENT if self.gjm == "hydrodynamic" else None
        self.design = KINEMATICS_BACKENDS[self.kinematics](self.robot, added_mass)
        self.control_dt = env.dt
        if isinstance(self.thrusters, MassCenterKeeping) and not (
            self.thrusters.reach_time_constant > self.control_dt
        ):
            raise ValueError(
                f"reach_time_constant must exceed the control step {self.control_dt} s, got "
                f"{self.thrusters.reach_time_constant}"
            )
        self.structure = dict(env.observation_structure)
        task = self.joints.task
        self.task_dof = env.task_dof if task.task_dof is None else task.task_dof
        if self.task_dof == 6 and "ref_quat" not in self.structure:
            raise ValueError("task_dof=6 needs an environment with an orientation reference")
        if self.task_dof == 6 and task.jacobian == "equilibrium":
            raise ValueError("jacobian='equilibrium' is a position Jacobian: it needs task_dof=3")
        if self.task_dof == 6 and task.quasi_static_weight > 0.0:
            raise ValueError("quasi_static_weight is for position tasks: it needs task_dof=3")
        rows = self.task_dof + (3 if self.joints.base_rate is not None else 0)
        if self.joints.solver.method in EXACT_SOLVERS and rows > self.robot.n_joints:
            raise ValueError(
                f"ik={self.joints.solver.method!r} inverts J J^T, which needs at most as many "
                f"task rows as joints ({self.robot.n_joints}); this task has {rows} "
                f"({self.task_dof} of the end effector"
                f"{' and 3 of the base-rate task' if rows > self.task_dof else ''}): use a "
                "damped solver (ik='dls' or 'weighted_dls') or a 3-DOF task without it"
            )
        self.action_size = env.action_space.shape[0]
        self.kernel_settings = self._kernel_settings()
        self.state = ControllerState()
        self._compiled_mode = compiled
        self._compiled = self._compile()

    # --- SB3's interface -------------------------------------------------------------------
    def reset(self) -> None:
        """Forget every environment's episode state."""
        self.state.reset()

    def predict(
        self,
        observation: np.ndarray,
        state: object = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, None]:
        """Action(s) for one observation (obs_dim,) or a batch (n_envs, obs_dim).

        ``episode_start`` (n_envs,) marks environments whose episode just began: their state is
        reset (a single bool marks every row). ``state`` and ``deterministic`` exist for SB3
        compatibility (the controller is deterministic and keeps its state itself); the
        returned state is None.

        Raises:
            ValueError: for another shape, entries that are not real numbers (bools, strings,
                objects and complex numbers are not coerced), a non-finite entry, a zero
                quaternion (any other is normalised), or an ``episode_start`` that does not fit
                the batch.
        """
        batch, single = self._check_observation(observation)
        starts = as_episode_starts(episode_start, len(batch))
        starts = None if starts is None else np.flatnonzero(starts)
        actions = self._batch_actions(batch, starts)
        self._check_actions(batch, actions)
        actions = actions.astype(np.float32)
        return (actions[0] if single else actions), None

    def exact_action(self, observation: np.ndarray) -> np.ndarray:
        """The action (action_size,) for one observation in float64, not rounded to float32
        as :meth:`predict` rounds it (for analysis: central differences of the closed loop
        resolve what the rounding would drown)."""
        batch, single = self._check_observation(observation)
        if not single:
            raise ValueError(f"exact_action takes one observation, got shape {batch.shape}")
        actions = self._batch_actions(batch, None)
        self._check_actions(batch, actions)
        return actions[0]

    def _check_observation(self, observation: object) -> tuple[np.ndarray, bool]:
        """The observations as a float64 batch (n, obs_dim), and whether one was given (on
        every step of every controller: the cheap checks only, messages only on error)."""
        size = self.structure["phase"].stop
        array = as_real_array(observation, "observation")
        single = array.ndim == 1
        batch = array[None] if single else array
        if batch.ndim != 2 or batch.shape[1] != size or not len(batch):
            raise ValueError(f"observation must have shape ({size},) or (n_envs, {size}), "
                             f"got {array.shape}")
        if not math.isfinite(batch.sum()) and not np.isfinite(batch).all():  # (sum: cheap)
            rows = sorted(set(np.nonzero(~np.isfinite(batch))[0].tolist()))
            raise ValueError(f"observation must be finite; rows {rows} are not")
        return batch, single

    def _check_actions(self, batch: np.ndarray, actions: np.ndarray) -> None:
        """Raise if the actions are not finite: the kernels normalise each quaternion (as
        MuJoCo does), so only a zero one is no orientation, and it gives NaN."""
        if math.isfinite(actions.sum()):
            return
        zero = [name for name in ("base_quat", "ee_quat", "ref_quat") if name in self.structure
                and not np.linalg.norm(batch[:, self.structure[name]], axis=1).all()]
        what = f"a zero quaternion in {zero}" if zero else "no valid observation"
        raise ValueError(f"observation gave non-finite actions: {what} (each quaternion must be "
                         "a unit quaternion (w, x, y, z), or at least not zero)")

    @property
    def parts(self) -> tuple:
        """(joint part, thruster part, design kinematics, GJM model): what makes two
        controllers the same controller (compiled or not, they act alike)."""
        return self.joints, self.thrusters, self.kinematics, self.gjm

    @property
    def is_compiled(self) -> bool:
        """Whether ``predict`` runs the compiled step (else the kernels from Python)."""
        return self._compiled is not None

    # --- copies ----------------------------------------------------------------------------
    def __getstate__(self) -> dict:
        """Copies and pickles leave out the compiled step (it holds addresses into its own
        MjData) and rebuild it; the episode state travels."""
        state = self.__dict__.copy()
        state["_compiled"] = None
        return state

    def __setstate__(self, state: dict) -> None:
        self.__dict__.update(state)
        self._compiled = self._compile()

    # --- pieces ----------------------------------------------------------------------------
    def _batch_actions(self, batch: np.ndarray, starts: np.ndarray | None) -> np.ndarray:
        """Actions (n, action_size), float64, for observations (n, obs_dim); the environments
        ``starts`` begin a new episode."""
        self.state.grow(len(batch))
        if starts is not None:
            self.state.reset(starts)
        actions = np.zeros((len(batch), self.action_size))
        if self._compiled is not None:
            self._compiled(self, batch, actions)
            return actions
        for row, observation in enumerate(batch):
            self._python_step(np.ascontiguousarray(observation), row, actions[row])
        return actions

    def _python_step(self, observation: np.ndarray, row: int, action: np.ndarray) -> None:
        """The design model's quantities from its Python queries, then the kernel."""
        design, identity = self.design, np.eye(3)
        design.set_configuration(observation[self.structure["joint_pos"]].copy())
        com, cob = design.mass_and_buoyancy_centers()
        n = self.robot.n_joints
        com_jacobian, cob_jacobian, ee = np.zeros((3, n)), np.zeros((3, n)), np.zeros(3)
        momentum = np.zeros((6, 6 + n))
        task = self.joints.task
        if task.jacobian == "equilibrium" or isinstance(
            self.thrusters, MassCenterKeeping
        ) or task.quasi_static_weight > 0.0:
            com_jacobian, cob_jacobian = design.center_jacobians()
            momentum = design.momentum_matrix()
        if task.jacobian == "equilibrium" or task.quasi_static_weight > 0.0 or (
            task.fix_weight < 1.0
        ):
            ee = design.end_effector_position()
        state = self.state
        control_step(
            observation, *self.kernel_settings[:3],
            np.ascontiguousarray(design.generalized_jacobian(identity)),
            np.ascontiguousarray(design.base_angular_jacobian(identity)),
            np.ascontiguousarray(design.base_jacobian()), np.array(com), np.array(cob),
            np.ascontiguousarray(design.thrust_configuration_matrix()),
            np.ascontiguousarray(com_jacobian), np.ascontiguousarray(cob_jacobian),
            np.array(ee, dtype=np.float64), np.ascontiguousarray(momentum),
            *self.kernel_settings[3:], state.switches[row], state.limit_magnitude[row],
            state.base_state[row], state.servo_setpoint[row], action,
        )

    def _compile(self) -> CompiledStep | None:
        mode = self._compiled_mode
        if mode is False:
            return None
        reason = None
        if self.kinematics != "mujoco":
            reason = "the compiled step uses the MuJoCo design model (kinematics='mujoco')"
        elif mujoco_c.c_functions() is None:
            reason = "MuJoCo's C library was not found"
        if reason is None:
            return CompiledStep(self)
        if mode == "auto":
            return None
        raise ValueError(f"compiled=True is not possible: {reason}; pass compiled='auto'")

    def _kernel_settings(self) -> tuple:
        """(fields, composition, gains, joint lower and upper limits, max thrust)."""
        joints, thrusters, robot = self.joints, self.thrusters, self.robot
        task, solver, base_rate = joints.task, joints.solver, joints.base_rate
        structure = self.structure
        fields = np.array([structure[n].start if n in structure else -1 for n in FIELDS])
        composition = Composition(
            task_dof=int(self.task_dof),
            feedback=FEEDBACK_MODES.index(task.feedback),
            jacobian=JACOBIANS.index(task.jacobian),
            base_rate=base_rate is not None,
            solver=SOLVERS.index(solver.method),
            servo_compensation=bool(joints.servo_compensation),
            thrusters=THRUSTER_CODES[type(thrusters)],
            attitude_after_reference=bool(getattr(thrusters, "after_reference", True)),
        )
        base_rate = base_rate or BaseRateTask()
        attitude = thrusters if isinstance(thrusters, AttitudeDamping) else AttitudeDamping()
        station = thrusters if isinstance(thrusters, Stationkeeping) else Stationkeeping()
        center = thrusters if isinstance(thrusters, MassCenterKeeping) else MassCenterKeeping()
        gains = Gains(
            position_gain=task.position_gain,
            orientation_gain=task.orientation_gain,
            epsilon=solver.epsilon,
            lambda_max=solver.lambda_max,
            lambda_min=solver.lambda_min,
            lambda_w=solver.lambda_w,
            limit_alpha=solver.limit_alpha,
            base_rate_weight=base_rate.weight,
            base_rate_gain=base_rate.gain,
            attitude_kp=attitude.kp,
            attitude_kd=attitude.kd,
            **{f"station_{name}": value for name, value in station._asdict().items()},
            max_joint_speed=float(robot.max_joint_speed),
            control_dt=float(self.control_dt),
            servo_time_constant=float(robot.servo_time_constant),
            weight=float(robot.gravity * robot.total_mass),
            buoyancy=float(robot.water_density * robot.gravity * robot.volumes.sum()),
            allocation_epsilon=ALLOCATION_EPSILON,
            allocation_lambda_n=ALLOCATION_LAMBDA_N,
            numerical_lambda_n=ik.LAMBDA_N,
            numerical_lambda_d=ik.LAMBDA_MIN,
            equilibrium_blend=task.blend,
            velocity_gain=task.velocity_gain,
            **{f"center_{name}": value for name, value in center._asdict().items()},
            total_mass=float(robot.total_mass),
            quasi_static_weight=task.quasi_static_weight,
            fix_weight=task.fix_weight,
        )
        return (fields, composition, gains, robot.joint_lower, robot.joint_upper,
                robot.max_thrust)


_CHANGING_WRAPPERS = (
    (gym.ObservationWrapper, "observation_space", "observations",
     "the policy reads the raw usm-gym observation: build the policy on the env inside that "
     "wrapper (the residual wrapper in agents does so for you)"),
    (gym.ActionWrapper, "action_space", "actions",
     "the policy's actions are the usm-gym env's own: build the policy on the env inside that "
     "wrapper and step that env with them"),
)
"""Wrappers a policy must not be built through: (class, space, what changes, what to do)."""


def raw_env(env: gym.Env) -> gym.Env:
    """``env`` if its observations are the usm-gym env's own; otherwise raise.

    The policies index the observation by the env's ``observation_structure``, in SI units, and
    their actions are the env's normalised ones: a wrapper that changes the observation
    (NormalizeObservation, FrameStack, ...) would make them act on wrong numbers, and one that
    changes the action (RescaleAction, ClipAction, ...) would make the env receive other
    commands than they compute, both without a sign of it.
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
        for kind, space, what, advice in _CHANGING_WRAPPERS:
            if isinstance(layer, kind) or getattr(layer, space) != getattr(
                inner, space, getattr(layer, space)
            ):
                raise ValueError(f"{type(layer).__name__} changes the {what}, and {advice}")
        layer = inner
    if not hasattr(layer, "observation_structure"):
        raise TypeError(f"expected a usm-gym environment, got {type(layer).__name__}")
    return env


def gain(value: object, name: str) -> float:
    """A gain, weight or damping factor: a finite real number >= 0 (``ValueError`` naming it
    otherwise)."""
    return as_finite_number(value, name, minimum=0.0)


def _check_joint_part(joints: JointPart) -> JointPart:
    if not isinstance(joints, JointPart):
        raise ValueError(f"joints must be a JointPart, got {joints!r}")
    task, solver = joints.task, joints.solver
    if not isinstance(task, EndEffectorTask) or not isinstance(solver, JointSolver):
        raise ValueError(f"joints needs an EndEffectorTask and a JointSolver, got {joints!r}")
    task_dof = None if task.task_dof is None else as_integer(task.task_dof, "task_dof")
    if task_dof not in (None, 3, 6):
        raise ValueError(f"task_dof must be 3 or 6, got {task.task_dof}")
    task = EndEffectorTask(
        as_choice(task.jacobian, "jacobian", JACOBIANS),
        as_choice(task.feedback, "feedback", FEEDBACK_MODES),
        gain(task.position_gain, "position_gain"),
        gain(task.orientation_gain, "orientation_gain"),
        task_dof,
        as_finite_number(task.blend, "blend", minimum=0.0, maximum=1.0),
        gain(task.velocity_gain, "velocity_gain"),
        as_finite_number(task.quasi_static_weight, "quasi_static_weight", minimum=0.0,
                         maximum=1.0),
        as_finite_number(task.fix_weight, "fix_weight", minimum=0.0, maximum=1.0),
    )
    solver = JointSolver(
        as_choice(solver.method, "ik", SOLVERS),
        as_finite_number(solver.epsilon, "epsilon", minimum=0.0, strict=True),
        as_finite_number(solver.lambda_max, "lambda_max", minimum=0.0, maximum=MAX_DAMPING),
        as_finite_number(solver.lambda_w, "lambda_w", minimum=0.0, maximum=MAX_DAMPING),
        as_finite_number(solver.lambda_min, "lambda_min", minimum=0.0, maximum=MAX_DAMPING),
        as_finite_number(solver.limit_alpha, "limit_alpha", minimum=0.0, strict=True),
    )
    base_rate = joints.base_rate
    if base_rate is not None:
        if not isinstance(base_rate, BaseRateTask):
            raise ValueError(f"base_rate must be a BaseRateTask or None, got {base_rate!r}")
        base_rate = BaseRateTask(
            as_finite_number(base_rate.weight, "stabilize_weight", minimum=0.0,
                             maximum=MAX_BASE_RATE_WEIGHT),
            gain(base_rate.gain, "stabilize_gain"),
        )
    servo = as_bool(joints.servo_compensation, "servo_compensation")
    return JointPart(task, base_rate, solver, servo)


def _check_thruster_part(thrusters: ThrusterPart) -> ThrusterPart:
    if isinstance(thrusters, NoThrusters):
        return thrusters
    if isinstance(thrusters, AttitudeDamping):
        return AttitudeDamping(
            gain(thrusters.kp, "attitude_kp"),
            gain(thrusters.kd, "attitude_kd"),
            as_bool(thrusters.after_reference, "after_reference"),
        )
    if isinstance(thrusters, Stationkeeping | MassCenterKeeping):
        checked = {name: gain(value, name) for name, value in thrusters._asdict().items()
                   if name != "restoring"}
        if isinstance(thrusters, Stationkeeping):
            checked["restoring"] = as_finite_number(
                thrusters.restoring, "restoring", minimum=0.0, maximum=1.0
            )
        return type(thrusters)(**checked)
    raise ValueError(
        "thrusters must be NoThrusters(), AttitudeDamping(...), Stationkeeping(...) or "
        "MassCenterKeeping(...), "
        f"got {thrusters!r}"
    )
