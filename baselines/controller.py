"""Controllers composed from parts, as mink composes tasks and limits (thesis chapter 3).

A :class:`Controller` has a joint part, a thruster part and an estimator part:

- :class:`JointPart`: an :class:`EndEffectorTask` on the generalized Jacobian (eq. 3.5, the
  free-floating robot) or the fixed-base one (eq. 2.11), with the reference's feedback (eq.
  3.27, 3.29); an optional :class:`BaseRateTask` stacked under it; a :class:`JointSolver`
  (weighted damped least squares with adaptive damping and joint-limit weights, eq. 3.43-3.54,
  or another solver of :mod:`baselines.ik`); optional servo compensation; an optional
  :class:`JointCentering` in the end-effector task's null space.
- a thruster part (:mod:`baselines.thrusters`, one module a part, each with its parameters,
  their validation and its compiled kernel): :class:`NoThrusters`, :class:`AttitudeDamping`
  toward the predicted hydrostatic equilibrium (eq. 3.24, 3.33), :class:`Stationkeeping` of the
  base pose (Case 0) or :class:`MassCenterKeeping` of the robot's centre of mass, each allocated
  through B(q) (eq. 3.55-3.61), or any part registered there.
- the estimator part :class:`~baselines.estimators.EndEffectorFix`: the end-effector position
  the other two act on (measured, or fused with the base's fix).

Every composition runs the joint kernels of :mod:`baselines.controller_kernels` and its thruster
part's kernel: compiled (``compiled=True``: one call for the joints and one for the thrusters
per ``predict``, a batch too), or from Python with the design model's Python queries
(``compiled=False``). :class:`~baselines.ReferencePolicy` and
:class:`~baselines.TraditionalPolicy` are presets. Every part is a named tuple of its settings.
"""

from __future__ import annotations

import dataclasses
import math

import gymnasium as gym
import numpy as np

from baselines.allocation import ALLOCATION_EPSILON, ALLOCATION_LAMBDA_N
from baselines.compiled_controller import CompiledStep
from baselines.controller_kernels import (
    FEEDBACK_MODES,
    JACOBIANS,
    SOLVERS,
    STATE_SWITCHES,
    Composition,
    JointConstants,
    JointKernelParts,
    control_step,
)
from baselines.estimators import DEFAULT_ESTIMATOR, EndEffectorFix
from baselines.joints import (
    DEFAULT_JOINTS,
    BaseRateTask,
    JointCentering,
    JointLimitKeeping,
    JointPart,
)
from baselines.observation_fields import FIELDS
from baselines.thrusters import (
    Allocation,
    AttitudeDamping,
    MassCenterKeeping,
    NoThrusters,
    Plant,
    Stationkeeping,
    ThrusterInputs,
    thruster_kernel,
)
from usm_gym import mjcf, mujoco_c
from usm_gym.design_kinematics import KINEMATICS_BACKENDS
from usm_gym.validation import (
    as_choice,
    as_episode_starts,
    as_real_array,
)
from usm_gym.water import DEFAULT_ADDED_MASS_COEFFICIENT

GJM_MODELS = ("rigid", "hydrodynamic")
"""The momentum the GJM keeps zero: the rigid body's (the thesis's) or body plus entrained water."""
COMPILED_MODES = (True, False, "auto")
EXACT_SOLVERS = ("pseudoinverse", "weighted_pseudoinverse")
"""Solvers without damping (eq. 3.36-3.40): they need no more task rows than joints."""


ThrusterPart = NoThrusters | AttitudeDamping | Stationkeeping | MassCenterKeeping | tuple
"""A thruster part: a built-in one or any registered in :mod:`baselines.thrusters`."""
DEFAULT_THRUSTERS = AttitudeDamping()
"""The thesis's thruster part (Case 8): attitude damping once the reference has ended."""


@dataclasses.dataclass
class ControllerState:
    """What a controller remembers per environment within an episode (see
    :data:`~baselines.controller_kernels.STATE_SWITCHES`; ``held``: how long the reference has
    held its last point [s], for the joint centering's ramp)."""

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
    held: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros((0, 1)))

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
            self.held[:] = 0.0
        else:
            known = indices[indices < len(self.switches)]
            self.switches[known] = False
            self.held[known] = 0.0


class Controller:
    """A controller composed from a joint part and a thruster part, with SB3's ``predict``.

    Args:
        env: a usm-gym environment (wrapped or not, with its raw observations).
        joints: the :class:`JointPart`.
        thrusters: :class:`NoThrusters`, :class:`AttitudeDamping`, :class:`Stationkeeping`,
            :class:`MassCenterKeeping` or another part of :mod:`baselines.thrusters`.
        estimator: the :class:`~baselines.estimators.EndEffectorFix`, the end-effector
            position both parts act on (measured, or fused with the base's fix).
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
        estimator: EndEffectorFix = DEFAULT_ESTIMATOR,
        kinematics: str = "mujoco",
        gjm: str = "rigid",
        compiled: bool | str = True,
    ) -> None:
        if not isinstance(joints, JointPart):
            raise ValueError(f"joints must be a JointPart, got {joints!r}")
        self.joints = joints.checked()
        if not isinstance(estimator, EndEffectorFix):
            raise ValueError(f"estimator must be an EndEffectorFix, got {estimator!r}")
        self.estimator = estimator.checked()
        self.kinematics = as_choice(kinematics, "kinematics", tuple(KINEMATICS_BACKENDS))
        self.gjm = as_choice(gjm, "gjm", GJM_MODELS)
        if compiled not in COMPILED_MODES or not isinstance(compiled, bool | str):
            raise ValueError(f"compiled must be True, False or 'auto', got {compiled!r}")
        env = raw_env(env).unwrapped
        self.robot = env.robot
        added_mass = DEFAULT_ADDED_MASS_COEFFICIENT if self.gjm == "hydrodynamic" else None
        self.design = KINEMATICS_BACKENDS[self.kinematics](self.robot, added_mass)
        self.control_dt = env.dt
        thruster_kernel(thrusters)  # a registered part, or the registered ones are listed
        self.thrusters = thrusters.checked(self.control_dt)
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
        robot = self.robot
        self.plant = Plant(float(self.control_dt), float(robot.gravity * robot.total_mass),
                           float(robot.water_density * robot.gravity * robot.volumes.sum()),
                           float(robot.total_mass))
        self.allocation = Allocation(np.ascontiguousarray(robot.max_thrust, dtype=np.float64),
                                     ALLOCATION_EPSILON, ALLOCATION_LAMBDA_N)
        self.state = ControllerState()
        self._thruster_inputs: ThrusterInputs | None = None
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
        """(joint part, thruster part, estimator part, design kinematics, GJM model): what
        makes two controllers the same controller (compiled or not, they act alike)."""
        return self.joints, self.thrusters, self.estimator, self.kinematics, self.gjm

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
        inputs = self.thruster_inputs(len(batch))
        for row, observation in enumerate(batch):
            self._python_step(np.ascontiguousarray(observation), row, actions[row], inputs)
        self.thrust(inputs, actions)
        return actions

    def thruster_inputs(self, n: int) -> ThrusterInputs:
        """:class:`~baselines.thrusters.ThrusterInputs` for a batch of ``n``, which the joint
        part fills row by row (every entry of every row, each step): buffers kept for the
        batch size last asked for."""
        inputs = self._thruster_inputs
        if inputs is None or len(inputs.com) != n:
            n_joints, n_thrusters = self.robot.n_joints, len(self.allocation.max_thrust)
            inputs = self._thruster_inputs = ThrusterInputs(
                np.zeros((n, self.structure["phase"].stop)), np.zeros((n, 3)), np.zeros((n, 3)),
                np.zeros((n, 6, n_thrusters)), np.zeros((n, 3, n_joints)),
                np.zeros((n, 6, 6 + n_joints)),
            )
        return inputs

    def thrust(self, inputs: ThrusterInputs, actions: np.ndarray) -> None:
        """The thruster part's kernel over the batch: thruster actions into
        ``actions[:, n_joints:]``."""
        state = self.state
        thruster_kernel(self.thrusters).thrust(
            self.thrusters, inputs, self.kernel_settings[0], self.plant, self.allocation,
            state.switches, state.base_state, actions[:, self.robot.n_joints:],
        )

    def _python_step(self, observation: np.ndarray, row: int, action: np.ndarray,
                     inputs: ThrusterInputs) -> None:
        """The design model's quantities from its Python queries, then the joint kernel; what
        the thruster part reads into row ``row`` of ``inputs``."""
        design, identity = self.design, np.eye(3)
        design.set_configuration(observation[self.structure["joint_pos"]].copy())
        com, cob = design.mass_and_buoyancy_centers()
        n = self.robot.n_joints
        com_jacobian, cob_jacobian, ee = np.zeros((3, n)), np.zeros((3, n)), np.zeros(3)
        momentum = np.zeros((6, 6 + n))
        task = self.joints.task
        if self.kernel_settings[1].center_quantities:
            com_jacobian, cob_jacobian = design.center_jacobians()
            momentum = design.momentum_matrix()
        if task.jacobian == "equilibrium" or task.quasi_static_weight > 0.0 or (
            self.estimator.fused
        ):
            ee = design.end_effector_position()
        state = self.state
        control_step(
            observation, *self.kernel_settings,
            np.ascontiguousarray(design.generalized_jacobian(identity)),
            np.ascontiguousarray(design.base_angular_jacobian(identity)),
            np.ascontiguousarray(design.base_jacobian()), np.array(com), np.array(cob),
            np.ascontiguousarray(com_jacobian), np.ascontiguousarray(cob_jacobian),
            np.array(ee, dtype=np.float64), np.ascontiguousarray(momentum),
            state.switches[row], state.limit_magnitude[row], state.servo_setpoint[row],
            state.held[row], action,
            inputs.observations[row],
        )
        inputs.com[row], inputs.cob[row] = com, cob
        inputs.thrust_matrix[row] = design.thrust_configuration_matrix()
        inputs.com_jacobian[row], inputs.momentum[row] = com_jacobian, momentum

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
        """The joint kernels' settings: (fields, :class:`Composition`,
        :class:`JointKernelParts`)."""
        joints, robot = self.joints, self.robot
        task, solver, base_rate = joints.task, joints.solver, joints.base_rate
        structure = self.structure
        fields = np.array([structure[n].start if n in structure else -1 for n in FIELDS])
        composition = Composition(
            base_rate=base_rate is not None,
            centering=joints.centering is not None,
            limit_keeping=joints.limits is not None,
            servo_compensation=bool(joints.servo_compensation),
            center_quantities=bool(
                task.jacobian == "equilibrium" or task.quasi_static_weight > 0.0
                or thruster_kernel(self.thrusters).mass_center
            ),
        )
        parts = JointKernelParts(
            task._replace(jacobian=JACOBIANS.index(task.jacobian),
                          feedback=FEEDBACK_MODES.index(task.feedback),
                          task_dof=int(self.task_dof)),
            base_rate or BaseRateTask(), joints.centering or JointCentering(),
            joints.limits or JointLimitKeeping(),
            solver._replace(method=SOLVERS.index(solver.method)),
            self.estimator,
            JointConstants(float(robot.max_joint_speed), float(self.control_dt),
                           float(robot.servo_time_constant),
                           np.ascontiguousarray(robot.joint_lower, dtype=np.float64),
                           np.ascontiguousarray(robot.joint_upper, dtype=np.float64)),
        )
        return fields, composition, parts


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
