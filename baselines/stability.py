"""Closed-loop stability of a controller holding the USM still (linearisation of physics plus
policy about a hold configuration).

The closed loop is the map x_{k+1} = F(x_k) of one env step with the policy's action computed
from the observation of x_k. Its state (36 for the USM) is MuJoCo's position in tangent
coordinates (base position, base rotation vector, 8 joints: 14), its velocity (14) and the
servo setpoints (8). :func:`linearize` takes the Jacobian A = dF/dx by central differences
at the closed loop's fixed point next to a hold (the robot at rest in configuration q, the base
at its predicted hydrostatic equilibrium, eq. 3.24, the reference held at the end-effector),
and :func:`modes` turns A's eigenvalues lambda into continuous-time rates s = ln(lambda) / dt:
a mode grows when Re(s) > 0.

Quadratic drag has zero slope at rest, so the water does not damp small motions here; it only
caps how far a growing mode gets. Its exact Jacobian at the (resting) fixed point is zero, and
the linearisation takes it so, with the drag and lift coefficients switched off: central
differences of a force like |v| v give a slope of order epsilon, and on the neutral modes of a
free-floating robot (a drifting position and its velocity, a Jordan block) a perturbation of
order epsilon shifts the eigenvalues by order sqrt(epsilon) (measured before this: a real
"mode" of +0.129, +0.046, +0.016/s at steps 1e-3, 1e-4, 1e-5 at one hold, gone without drag).
The water's viscous (linear) resistance and its inertia stay. The policy is linearised as a
memoryless map: its joint-limit history is reset before each evaluation (every joint counts as
approaching its limit).

A free-floating redundant robot has neutral modes (s = 0): its position, its heading (every yaw
is a hydrostatic equilibrium) and the arm's null space, some of them Jordan pairs (a drift and
its rate). A perturbation delta of A splits a Jordan pair into rates of about +-sqrt(delta) /
dt, so the differences are taken in full precision: the observation noise-free in float64
(``set_physics_state(..., exact=True)``) and the action unrounded (:func:`exact_action`).
Rounded to float32, as an agent sees them, they left a real "mode" of +0.013/s at q0 without
restoring forces whatever the step, which a kick along it shows to be a linear drift (the
state's projection on it grows by the same 0.27 every 20 s, where +0.013/s would multiply
it by 1.3). With a step of 1e-5 the neutral modes come out within +-0.001/s (+0.005/s at
1e-4: the step's own second-order error), so "stable" below means no rate above
:data:`NEUTRAL_TOLERANCE`.
"""

from __future__ import annotations

import contextlib
import dataclasses
from collections.abc import Callable

import mujoco
import numpy as np

from baselines.hydrostatics import equilibrium_orientation
from usm_gym import trajectories
from usm_gym.envs import TrackEnv
from usm_gym.kinematics import equilibrium_aware_jacobian
from usm_gym.spatial import matrix_to_quat
from usm_gym.water import DEFAULT_ADDED_MASS_COEFFICIENT, DRAG_AND_LIFT_COEFFICIENTS

STATE_NAMES = (
    *(f"base_pos_{a}" for a in "xyz"),
    *(f"base_rot_{a}" for a in "xyz"),
    *(f"q{i}" for i in range(1, 9)),
    *(f"base_vel_{a}" for a in "xyz"),
    *(f"base_rate_{a}" for a in "xyz"),
    *(f"qdot{i}" for i in range(1, 9)),
    *(f"servo{i}" for i in range(1, 9)),
)
"""Names of the 36 closed-loop states (MuJoCo's world axes for the base)."""

NEUTRAL_TOLERANCE = 0.005
"""Rates within +-0.005/s are neutral modes as far as the finite differences resolve them."""
FIXED_POINT_ITERATIONS = 8
FIXED_POINT_TOLERANCE = 1e-12
"""Newton steps toward the hold's fixed point, and the residual |F(x) - x| that ends them."""


@dataclasses.dataclass(frozen=True)
class Mode:
    """One closed-loop mode.

    Attributes:
        growth_rate: Re(s) [1/s]; > 0 grows.
        period: 2 pi / |Im(s)| [s] (inf for a real mode).
        shape: the states that dominate the eigenvector, largest first (name, weight).
    """

    growth_rate: float
    period: float
    shape: tuple[tuple[str, float], ...]


def hold_env(hydrostatics: bool = True, **kwargs) -> TrackEnv:
    """A Track env whose reference holds the end-effector where it starts (phase 1 from t = 0,
    so attitude damping, if on, acts at once); ideal sensors, no current."""
    hold = trajectories.FunctionTrajectory(lambda t: (np.zeros(3), np.zeros(3)), 0.0, 0.0)
    return TrackEnv(trajectory=hold, hydrostatics=hydrostatics, episode_seconds=100.0, **kwargs)


def linearize(
    env: TrackEnv, policy, q: np.ndarray, epsilon: float = 1e-5, fixed_point: bool = True
) -> tuple[np.ndarray, float]:
    """A = dF/dx (36, 36) about the hold at ``q``, and |F(x) - x| there (how far from a fixed
    point the linearisation is taken).

    The hold itself is close to but not exactly a fixed point: the servos sag under the links'
    hydrostatic torques and the base's predicted equilibrium (eq. 3.24, the design model at the
    commanded q) is not the plant's at the sagged q, so the robot starts to swing (|F(x0) - x0|
    about 1e-3 at random holds). With ``fixed_point`` the state is first moved to the closed
    loop's fixed point near the hold by Newton steps x <- x - (A - I)^+ (F(x) - x), the
    pseudo-inverse because the neutral modes make A - I singular (a least-squares step in them),
    and A is taken there. The water's drag and lift are off meanwhile: quadratic in the
    velocity, their slope at rest is zero (see the module docstring).
    """
    with _without_drag_and_lift(env.unwrapped.model):
        return _linearize(env, policy, q, epsilon, fixed_point)


@contextlib.contextmanager
def _without_drag_and_lift(model: mujoco.MjModel):
    """Zero the model's quadratic fluid coefficients while the context runs."""
    saved = model.geom_fluid[:, DRAG_AND_LIFT_COEFFICIENTS].copy()
    model.geom_fluid[:, DRAG_AND_LIFT_COEFFICIENTS] = 0.0
    try:
        yield
    finally:
        model.geom_fluid[:, DRAG_AND_LIFT_COEFFICIENTS] = saved


def _linearize(env, policy, q, epsilon, fixed_point) -> tuple[np.ndarray, float]:
    R_eq = equilibrium_orientation(env.robot, q, np.eye(3))
    env.reset(seed=0, options={"joint_pos": q, "base_quat": matrix_to_quat(R_eq)})
    qpos0, qvel0, servo0 = env.unwrapped.physics_state()
    closed_loop = _closed_loop_map(env, policy, qpos0, qvel0, servo0)
    x = np.zeros(len(STATE_NAMES))
    jacobian = _jacobian(closed_loop, x, epsilon)
    for _ in range(FIXED_POINT_ITERATIONS if fixed_point else 0):
        residual = closed_loop(x) - x
        if np.linalg.norm(residual) < FIXED_POINT_TOLERANCE:
            break
        step = np.linalg.lstsq(jacobian - np.eye(len(x)), residual, rcond=1e-6)[0]
        x = x - step
        jacobian = _jacobian(closed_loop, x, epsilon)
    return jacobian, float(np.linalg.norm(closed_loop(x) - x))


def _jacobian(closed_loop: Callable[[np.ndarray], np.ndarray], x: np.ndarray, epsilon: float):
    """Central differences of the closed-loop map at ``x``."""
    columns = [
        (closed_loop(x + step) - closed_loop(x - step)) / (2 * epsilon)
        for step in epsilon * np.eye(len(x))
    ]
    return np.column_stack(columns)


def modes(jacobian: np.ndarray, dt: float, top: int = 4) -> list[Mode]:
    """The closed-loop modes, fastest-growing first."""
    eigenvalues, vectors = np.linalg.eig(jacobian)
    rates = np.log(eigenvalues.astype(complex)) / dt
    result = []
    for index in np.argsort(-rates.real):
        weights = np.abs(vectors[:, index])
        weights = weights / weights.sum()
        order = np.argsort(-weights)[:top]
        shape = tuple((STATE_NAMES[j], float(weights[j])) for j in order)
        frequency = abs(rates[index].imag)
        period = 2 * np.pi / frequency if frequency > 1e-9 else np.inf
        result.append(Mode(float(rates[index].real), float(period), shape))
    return result


def quasi_static_loop_gains(env: TrackEnv, policy, q: np.ndarray, step: float = 1e-4) -> np.ndarray:
    """Eigenvalues (3,) of J_eq J#: the end-effector's motion, once the base has settled at its
    hydrostatic equilibrium, per end-effector velocity the policy commands, at the hold ``q``.

    J# (8, 3) is the policy's joint rates per reference velocity at rest (central differences
    of its action in ``ref_vel``, divided by 1 + D for its velocity damping D, so that it maps
    a commanded task velocity), J_eq the plant's quasi-static Jacobian
    (:func:`usm_gym.kinematics.equilibrium_aware_jacobian` with the plant's water). CLIK
    integrates the position error through J_eq J# at low frequency: an eigenvalue with a
    negative real part turns a correction into a drift away (a slow real mode), where the
    GJM's J* J# (the fast response) is about the identity.
    """
    unwrapped = env.unwrapped
    R_eq = equilibrium_orientation(unwrapped.robot, q, np.eye(3))
    env.reset(seed=0, options={"joint_pos": q, "base_quat": matrix_to_quat(R_eq)})
    qpos, qvel, servo = unwrapped.physics_state()
    observation = unwrapped.set_physics_state(qpos, qvel, servo, exact=True)
    reference = unwrapped.observation_structure["ref_vel"]
    n = unwrapped.robot.n_joints
    columns = []
    for axis in range(3):
        actions = []
        for sign in (1.0, -1.0):
            shifted = observation.copy()
            shifted[reference.start + axis] += sign * step
            policy.reset()
            actions.append(exact_action(policy, shifted)[:n])
        columns.append((actions[0] - actions[1]) / (2.0 * step))
    damping = 1.0 + policy.joints.task.velocity_gain
    inverse = np.array(columns).T * unwrapped.robot.max_joint_speed / damping
    J_eq = equilibrium_aware_jacobian(unwrapped.robot, q, R_eq, DEFAULT_ADDED_MASS_COEFFICIENT)
    return np.linalg.eigvals(J_eq @ inverse)


def exact_action(policy, observation: np.ndarray) -> np.ndarray:
    """The policy's action in full precision where it offers one (``exact_action``, as
    :class:`~baselines.controller.Controller` does), else its ``predict``."""
    if hasattr(policy, "exact_action"):
        return policy.exact_action(observation)
    return policy.predict(observation)[0]


def _closed_loop_map(env, policy, qpos0, qvel0, servo0) -> Callable[[np.ndarray], np.ndarray]:
    unwrapped = env.unwrapped
    model = unwrapped.model
    nv = model.nv

    def closed_loop(dx: np.ndarray) -> np.ndarray:
        qpos = qpos0.copy()
        mujoco.mj_integratePos(model, qpos, dx[:nv], 1.0)
        observation = unwrapped.set_physics_state(
            qpos, qvel0 + dx[nv : 2 * nv], servo0 + dx[2 * nv :], exact=True
        )
        policy.reset()
        action = exact_action(policy, observation)
        unwrapped.step(action)
        qpos1, qvel1, servo1 = unwrapped.physics_state()
        tangent = np.empty(nv)
        mujoco.mj_differentiatePos(model, tangent, 1.0, qpos0, qpos1)
        return np.concatenate([tangent, qvel1 - qvel0, servo1 - servo0])

    return closed_loop
