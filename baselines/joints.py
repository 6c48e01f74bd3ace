"""The joint part of a controller: the end-effector task, the base-rate task and the solver,
each a named tuple of its settings with their validation (``checked``); the joint kernels of
:mod:`baselines.controller_kernels` read them as they are
(:class:`~baselines.controller_kernels.JointKernelParts`, their choices as codes), and what
their composition adds (:class:`~baselines.controller_kernels.Composition`)."""

from __future__ import annotations

from typing import NamedTuple

from baselines import ik
from baselines.controller_kernels import FEEDBACK_MODES, JACOBIANS, SOLVERS
from baselines.joint_limits import DEFAULT_ALPHA
from baselines.reference_hold import hold_level
from usm_gym.validation import as_bool, as_choice, as_finite_number, as_integer

MAX_DAMPING = 1e3
"""Largest damping factor of the IK (``lambda_max``, ``lambda_w``, ``lambda_min``): they enter
squared, and 1e155 overflows (NaN actions)."""
MAX_BASE_RATE_WEIGHT = 1e3
"""Largest base-rate task weight: its rows enter squared beside the end-effector task's, and
1e6 made the solve lose every digit (NaN actions from the second step)."""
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
    (:func:`baselines.ik.quasi_static_correction`, position tasks, not in the thesis). CLIK
    acts on the end-effector position of the controller's estimator part
    (:class:`~baselines.estimators.EndEffectorFix`)."""

    jacobian: str = "generalized"
    feedback: str = "position"
    position_gain: float = 3.0
    orientation_gain: float = 1.0
    task_dof: int | None = None
    blend: float = 1.0
    velocity_gain: float = 0.0
    quasi_static_weight: float = 0.0

    def checked(self) -> EndEffectorTask:
        """The task with its choices among the valid ones and its gains finite and >= 0,
        ``blend`` and ``quasi_static_weight`` in [0, 1] (``ValueError`` naming
        the field)."""
        task_dof = None if self.task_dof is None else as_integer(self.task_dof, "task_dof")
        if task_dof not in (None, 3, 6):
            raise ValueError(f"task_dof must be 3 or 6, got {self.task_dof}")
        return EndEffectorTask(
            as_choice(self.jacobian, "jacobian", JACOBIANS),
            as_choice(self.feedback, "feedback", FEEDBACK_MODES),
            gain(self.position_gain, "position_gain"),
            gain(self.orientation_gain, "orientation_gain"),
            task_dof,
            as_finite_number(self.blend, "blend", minimum=0.0, maximum=1.0),
            gain(self.velocity_gain, "velocity_gain"),
            as_finite_number(self.quasi_static_weight, "quasi_static_weight", minimum=0.0,
                             maximum=1.0),
        )


class BaseRateTask(NamedTuple):
    """A secondary task that damps the base's rotation through the arm's reaction (not in the
    thesis): [J; w J_b] qdot = [t_c; -w k omega_0], J_b (3, 8) the base's angular velocity per
    joint rate at zero momentum (section 3.1.1), ``weight`` w, ``gain`` k [1/s]. One solve
    trades end-effector tracking against a base rotation decaying at rate k; it damps the
    hydrostatic roll pendulum that CLIK alone excites."""

    weight: float = 0.1
    gain: float = 1.0

    def checked(self) -> BaseRateTask:
        """The weight in [0, :data:`MAX_BASE_RATE_WEIGHT`] and the rate finite and >= 0."""
        return BaseRateTask(
            as_finite_number(self.weight, "stabilize_weight", minimum=0.0,
                             maximum=MAX_BASE_RATE_WEIGHT),
            gain(self.gain, "stabilize_gain"),
        )


class JointCentering(NamedTuple):
    """A secondary task that pulls the joints toward the middle of their range in the null
    space of the end-effector task, at rate ``gain`` k [1/s] (:func:`baselines.ik.joint_centering`,
    not in the thesis): the end-effector's motion is unchanged, and the redundant joints no
    longer wander into their limits over a long hold. With ``after_reference`` it acts only
    once the reference has reached its end (the observation's phase is 1) and holds its last
    point, its rate rising linearly from 0 to k over the first ``ramp`` [s] of the hold (0: at
    once), and leaves the tracking of a moving reference alone."""

    gain: float = 0.5
    after_reference: bool = False
    ramp: float = 0.0

    def checked(self) -> JointCentering:
        """The rate finite and >= 0, the ramp finite and >= 0 and only after the reference."""
        checked = JointCentering(gain(self.gain, "centering_gain"),
                                 as_bool(self.after_reference, "after_reference"),
                                 as_finite_number(self.ramp, "centering_ramp", minimum=0.0))
        if checked.ramp > 0.0 and not checked.after_reference:
            raise ValueError("centering_ramp needs after_reference: the ramp starts where the "
                             "reference ends")
        return checked

    def rate(self, phase: float, seconds_held: float) -> float:
        """k [1/s] at the reference's ``phase`` after it has held its last point for
        ``seconds_held`` [s] (:func:`baselines.reference_hold.hold_level`)."""
        return self.gain * hold_level(self.after_reference, self.ramp, phase, seconds_held)


MAX_LIMIT_MARGIN = 0.25
"""Largest margin of :class:`JointLimitKeeping`, a fraction of each joint's range: half the
range would leave the setpoint no room."""


class JointLimitKeeping(NamedTuple):
    """A bound the solver keeps (not in the thesis): no servo setpoint goes closer to a joint
    limit than ``margin`` times the joint's range, the end-effector task's velocity that a
    bounded joint cannot give asked of the others (:func:`baselines.ik.keep_joint_limits`; the
    setpoint estimated as q + tau q_dot from the measured joint positions and rates, tau the
    servo's time constant). Without it the env clips the setpoints the rates would push past a
    limit, and that part of the task is lost."""

    margin: float = 0.02

    def checked(self) -> JointLimitKeeping:
        """The margin in [0, :data:`MAX_LIMIT_MARGIN`]."""
        return JointLimitKeeping(as_finite_number(self.margin, "limit_margin", minimum=0.0,
                                                  maximum=MAX_LIMIT_MARGIN))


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

    def checked(self) -> JointSolver:
        """A solver of :data:`~baselines.controller_kernels.SOLVERS`, thresholds > 0, damping
        factors in [0, :data:`MAX_DAMPING`]."""
        return JointSolver(
            as_choice(self.method, "ik", SOLVERS),
            as_finite_number(self.epsilon, "epsilon", minimum=0.0, strict=True),
            as_finite_number(self.lambda_max, "lambda_max", minimum=0.0, maximum=MAX_DAMPING),
            as_finite_number(self.lambda_w, "lambda_w", minimum=0.0, maximum=MAX_DAMPING),
            as_finite_number(self.lambda_min, "lambda_min", minimum=0.0, maximum=MAX_DAMPING),
            as_finite_number(self.limit_alpha, "limit_alpha", minimum=0.0, strict=True),
        )


class JointPart(NamedTuple):
    """What the joints do: the end-effector task, an optional base-rate task, the solver,
    ``servo_compensation`` (lead the first-order servo: setpoint q + qdot dt / (1 -
    exp(-dt / tau)), not in the thesis), an optional joint-centering task and optional joint
    limits the solver keeps."""

    task: EndEffectorTask = EndEffectorTask()
    base_rate: BaseRateTask | None = None
    solver: JointSolver = JointSolver()
    servo_compensation: bool = False
    centering: JointCentering | None = None
    limits: JointLimitKeeping | None = None

    def checked(self) -> JointPart:
        """Each part checked (``ValueError`` naming what is wrong)."""
        task, solver, base_rate = self.task, self.solver, self.base_rate
        if not isinstance(task, EndEffectorTask) or not isinstance(solver, JointSolver):
            raise ValueError(f"joints needs an EndEffectorTask and a JointSolver, got {self!r}")
        if base_rate is not None and not isinstance(base_rate, BaseRateTask):
            raise ValueError(f"base_rate must be a BaseRateTask or None, got {base_rate!r}")
        centering = self.centering
        if centering is not None and not isinstance(centering, JointCentering):
            raise ValueError(f"centering must be a JointCentering or None, got {centering!r}")
        limits = self.limits
        if limits is not None and not isinstance(limits, JointLimitKeeping):
            raise ValueError(f"limits must be a JointLimitKeeping or None, got {limits!r}")
        return JointPart(
            task.checked(), None if base_rate is None else base_rate.checked(), solver.checked(),
            as_bool(self.servo_compensation, "servo_compensation"),
            None if centering is None else centering.checked(),
            None if limits is None else limits.checked(),
        )


DEFAULT_JOINTS = JointPart()
"""The thesis's joint part: GJM, CLIK (K = 3 I), weighted DLS with joint-limit weights."""


def gain(value: object, name: str) -> float:
    """A gain, weight or damping factor: a finite real number >= 0 (``ValueError`` naming it
    otherwise)."""
    return as_finite_number(value, name, minimum=0.0)
