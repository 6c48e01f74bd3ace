"""The USM under water as a Gymnasium MuJoCo environment: physics, action, sensors and energy.

What an episode asks (reference, reward, the task's ``info``) lives in a
:class:`~usm_gym.envs.tasks.Task`; :class:`USMEnv` asks its task at every step.
"""

from __future__ import annotations

import inspect
from collections.abc import Callable, Mapping, Sequence
from typing import Any

import mujoco
import numpy as np
from gymnasium import spaces
from gymnasium.envs.mujoco.mujoco_env import MujocoEnv
from gymnasium.error import ResetNeeded
from gymnasium.utils import EzPickle

from usm_gym import frames, mjcf
from usm_gym.energy import EnergyModel
from usm_gym.envs import step_kernels
from usm_gym.envs.env_checks import (
    MAX_CURRENT_SPEED,
    check_camera,
    check_horizon,
    check_render_size,
    checked_current,
    checked_energy_model,
    has_display,
)
from usm_gym.envs.env_checks import frame_skip as checked_frame_skip
from usm_gym.envs.episode_copies import EpisodeCopies
from usm_gym.envs.measurements import Measurements
from usm_gym.envs.model_setup import (
    add_reference_marker,
    measurement_map,
    water_model,
)
from usm_gym.envs.observations import MEASURED_GROUPS, layout
from usm_gym.envs.plant import PlantMismatch
from usm_gym.envs.reset_options import ResetOptions
from usm_gym.envs.tasks import (
    StepOutcome,
    Task,
    TrackingTask,
    task_kwargs,
)
from usm_gym.physics import USMPhysics
from usm_gym.robot import load_robot
from usm_gym.sensors import resolve_sensor_noise
from usm_gym.spatial import matrix_to_quat
from usm_gym.validation import (
    as_bool,
    as_choice,
    as_finite_number,
    refuse_unknown_kwargs,
)
from usm_gym.water import (
    DEFAULT_ADDED_MASS_COEFFICIENT,
    DEFAULT_DRAG_COEFFICIENT,
    AddedMass,
    apply_water_model,
)

DIVERGED_SPEED = 100.0
"""A generalized velocity above this [m/s or rad/s] counts as a diverged simulation."""


DIVERGENCE_WARNINGS = (
    mujoco.mjtWarning.mjWARN_BADQACC,
    mujoco.mjtWarning.mjWARN_BADQPOS,
    mujoco.mjtWarning.mjWARN_BADQVEL,
)
"""MuJoCo's warnings that it reset a diverged state (bad acceleration, position, velocity)."""

PhysicsStepHook = Callable[[mujoco.MjModel, mujoco.MjData], None]


class USMEnv(EpisodeCopies, ResetOptions, PlantMismatch, Measurements, MujocoEnv, EzPickle):
    """End-effector tracking with the free-floating USM under water.

    The robot floats in water with reaction forces (MuJoCo's rigid-body dynamics), hydrostatic
    forces (buoyancy at each link's centre of buoyancy, inside MuJoCo's step) and hydrodynamic
    forces (MuJoCo's ellipsoid fluid model for drag and lift, and strip-theory added mass applied
    implicitly in every physics step: :mod:`usm_gym.water`). Every episode starts at rest in the twitch
    configuration (thesis eq. 4.3, the MJCF's ``twitch`` keyframe) with the base level, unless
    ``reset(options=...)`` says otherwise. The task (``task_class``) chooses the reference.

    ## Action space
    ``Box(-1, 1, (15,), float32)``; values outside [-1, 1] are clipped; a wrong shape, a
    non-numeric dtype (bool, string, object) or a non-finite value raises ``ValueError``; every
    integer and float dtype is accepted (float16 and big-endian arrays are converted).

    | index | action | unit after scaling |
    | --- | --- | --- |
    | 0-7 | joint velocity commands, times the max joint speed (1 rad/s); integrated into servo setpoints, clipped to the joint limits (+-60 deg) | rad/s |
    | 8-14 | thruster forces, times the max thrust (50 N), along each thruster's +x (Table A.3) | N |

    ## Observation space
    A flat float32 ``Box``; ``env.observation_structure`` maps group names to slices. All of it
    is measurable on a real USM (or is the task's reference); ground truth goes to ``info``.

    | group | size | unit | frame |
    | --- | --- | --- | --- |
    | joint_pos, joint_vel | 8, 8 | rad, rad/s | joint |
    | base_pos | 3 | m | F_I |
    | base_quat | 4 | unit quaternion (w, x, y, z) of ^IR_0 | F_I |
    | base_lin_vel, base_ang_vel | 3, 3 | m/s, rad/s | base frame F_0 |
    | ee_pos, ee_quat, ee_twist | 3, 4, 6 | m, -, (m/s, rad/s) | F_I |
    | ref_pos, ref_vel (task) | 3, 3 | m, m/s | F_I |
    | ref_quat, ref_ang_vel (6-DOF tasks) | 4, 3 | -, rad/s | F_I |
    | phase (task) | 1 | fraction of the reference motion done | - |

    F_I is the inertial frame of the thesis: x forward along the robot's initial axis, y right,
    z down (MuJoCo's world rotated 180 deg about x).

    ## Reward
    ``reward = tracking + energy + action_rate + divergence``, each term in
    ``info["reward_terms"]``: ``-tracking_weight * |e_p|`` [1/m] (plus
    ``-orientation_weight * angle`` for PoseTrack), ``-energy_weight * E`` with E the joules the
    thrusters and joint motors drew this step, ``-action_rate_weight * |a_t - a_{t-1}|^2``, and
    ``-divergence_penalty`` on the step the simulation diverges (which terminates the episode).

    ## Episode end
    ``terminated`` when the simulation diverges (a MuJoCo bad-position, bad-velocity or
    bad-acceleration reset, or a generalized velocity above 100); ``truncated`` after
    ``episode_seconds`` (the environment owns its time limit; the registry adds none).

    ## Arguments
    Keyword arguments only. Those the env does not take itself (``trajectory``,
    ``episode_seconds`` and the reward weights below) go to its task (``task_class``, dm_control's
    split), so a task with a new kwarg needs no change here; an unknown kwarg raises
    ``ValueError`` listing both sets (:func:`env_kwargs`, :func:`task_kwargs`).

    | kwarg | default | meaning |
    | --- | --- | --- |
    | trajectory | task's | ``"thesis"``, ``"random"``, a :class:`~usm_gym.trajectories.Trajectory`, a callable ``t -> (position, velocity)`` (offsets in F_I from the start pose), or sampled arrays ``(times, positions[, velocities])`` or a dict of :class:`~usm_gym.trajectories.SampledTrajectory`'s arguments |
    | hydrostatics | True | False: the thesis's model without restoring forces (every COM z = 0) |
    | hydrodynamics | True | the water's forces (drag, lift, added mass) on or off |
    | added_mass | None | strip-theory added mass (:mod:`usm_gym.water`); None: on with hydrodynamics; False: the fluid has no inertia |
    | added_mass_coefficient | 1.0 | C_a, lateral added mass C_a rho pi r^2 L per link (0-2) |
    | drag_coefficient | 1.2 | cross-flow C_D of each link as a circular cylinder (0-3) |
    | drag_and_lift | True | False: an ideal fluid, only the water's inertia acts (no drag, lift or viscous resistance) |
    | current | None | constant water velocity (3,) in F_I [m/s], at most 3 m/s, or ``"random"`` (horizontal, up to ``max_current_speed``, drawn per episode); needs hydrodynamics |
    | max_current_speed | 0.2 | [m/s], for ``current="random"``; 0-3 |
    | still_water_probability | 0.0 | for ``current="random"``: the chance that an episode has no current (training mixes) |
    | sensor_noise | "ideal" | ``"ideal"``, ``"realistic"`` or ``{group: std}`` (see :mod:`usm_gym.sensors`) |
    | plant_mismatch | None | the plant differs from the design model: ``"random"`` or ``{parameter: (low, high)}``, drawn per episode, the draw in ``info["plant"]`` (see :mod:`usm_gym.plant_mismatch`) |
    | control_dt | 0.02 | [s], a multiple of the 2 ms physics step, at most 1 s |
    | episode_seconds | task's | episode length [s], at least one control step and at most 3600 s; the env truncates after it |
    | tracking_weight | 10.0 | per metre of position error (each weight 0-1e6) |
    | orientation_weight | 1.0 | per radian of orientation error (PoseTrack) |
    | energy_weight | 1e-3 | per joule |
    | action_rate_weight | 1e-2 | per squared action change |
    | divergence_penalty | 100.0 | once, when the simulation diverges (0-1e6) |
    | energy_model | EnergyModel() | thruster and joint power model (:mod:`usm_gym.energy`); the env evaluates its formulas, compiled, at its fields |
    | render_mode, width, height, camera_name | None, 640, 480, "track" | Gymnasium rendering (``"human"``, ``"rgb_array"`` or ``"depth_array"``; width and height 1-8192 pixels); ``"track"`` follows the robot, ``"side"`` and ``"top"`` are fixed |

    ## Reset options
    ``reset(seed=..., options={...})`` with any of ``joint_pos`` (8,) [rad] within the joint
    limits (the start configuration, default the twitch keyframe), ``base_quat`` (4,) unit
    quaternion (w, x, y, z) of ^IR_0 in F_I (default level), ``servo_target`` (8,) [rad], the
    servos' first setpoint (default ``joint_pos``). Random trajectories start from that pose.

    ## Info
    | key | shape, unit | meaning |
    | --- | --- | --- |
    | time | s | time since reset |
    | position_error | (3,) m, F_I | reference minus end-effector position (true, noise-free) |
    | reference_position, reference_velocity | (3,) m, m/s, F_I | the reference |
    | orientation_error | (3,) rad, F_I | rotation vector of ^IR_d ^IR_E^T (6-DOF tasks only) |
    | end_effector_position, end_effector_velocity | (3,) m, m/s, F_I | true end-effector state |
    | base_position, base_quat | (3,) m, (4,) | true base pose in F_I |
    | thrusts | (7,) N | the thrusts commanded in this step (zero at reset) |
    | thruster_energy, joint_energy | J | cumulative since reset |
    | joint_limit_saturations | count | cumulative servo setpoints clipped at a joint limit |
    | diverged | bool | the simulation diverged on this step |
    | plant (reset only) | dict | this episode's plant: each parameter of :mod:`usm_gym.plant_mismatch` (nominal without a mismatch) |
    | reward_terms | dict | the reward's terms (empty at reset) |
    | reward_<term> | float | each term also as a flat key (Gymnasium v5's convention; ``Monitor(info_keywords=...)`` logs them), after a step |

    ## Extra forces
    :meth:`add_physics_step_hook` registers ``hook(model, data)``, called before every physics
    step with positions, velocities and sensors current; it may write ``qfrc_applied`` or
    ``xfrc_applied``. Hooks are not pickled. Without hooks a control step's physics steps run
    in one compiled call; with one they run from Python, a few microseconds dearer each.
    """

    metadata = {"render_modes": ["human", "rgb_array", "depth_array"]}
    task_class: type[Task] = TrackingTask

    def __init__(
        self,
        *,
        hydrostatics: bool = True,
        hydrodynamics: bool = True,
        added_mass: bool | None = None,
        added_mass_coefficient: float = DEFAULT_ADDED_MASS_COEFFICIENT,
        drag_coefficient: float = DEFAULT_DRAG_COEFFICIENT,
        drag_and_lift: bool = True,
        current: Sequence[float] | str | None = None,
        max_current_speed: float = 0.2,
        still_water_probability: float = 0.0,
        sensor_noise: str | Mapping[str, float] = "ideal",
        plant_mismatch: str | Mapping[str, Any] | None = None,
        control_dt: float = 0.02,
        energy_model: EnergyModel | None = None,
        render_mode: str | None = None,
        width: int = 640,
        height: int = 480,
        camera_name: str = "track",
        **task_kwargs: Any,
    ) -> None:
        arguments = {
            k: v for k, v in locals().items() if k not in ("self", "__class__", "task_kwargs")
        }
        EzPickle.__init__(self, **arguments, **task_kwargs)  # pickles and copies rebuild from these
        self.hydrostatics = as_bool(hydrostatics, "hydrostatics")
        self.hydrodynamics = as_bool(hydrodynamics, "hydrodynamics")
        self.water = water_model(
            self.hydrodynamics, added_mass, added_mass_coefficient, drag_coefficient, drag_and_lift
        )
        self.robot = load_robot(restoring=self.hydrostatics)
        self.task = _make_task(type(self), task_kwargs)
        self._current_setting = checked_current(current, self.hydrodynamics)
        self.max_current_speed = as_finite_number(
            max_current_speed, "max_current_speed", minimum=0.0, maximum=MAX_CURRENT_SPEED
        )
        self.still_water_probability = as_finite_number(
            still_water_probability, "still_water_probability", minimum=0.0, maximum=1.0
        )
        self.sensor_noise = resolve_sensor_noise(sensor_noise)
        self.energy_model = checked_energy_model(energy_model)
        self._energy_parameters = self.energy_model.parameters
        timestep = mjcf.load_spec().option.timestep
        frame_skip = checked_frame_skip(control_dt, timestep)
        check_horizon(self.task.episode_seconds, frame_skip * timestep)
        check_render_size(width, height)
        if render_mode is not None:
            as_choice(render_mode, "render_mode", self.metadata["render_modes"])
        if render_mode == "human" and not has_display():
            raise ValueError(
                "render_mode='human' opens a window and needs a display (DISPLAY or "
                "WAYLAND_DISPLAY); without one use 'rgb_array', rendered offscreen"
            )
        if camera_name is not None and not isinstance(camera_name, str):
            raise ValueError(f"camera_name must be a camera's name or None, got {camera_name!r}")
        self.metadata = {**type(self).metadata, "render_fps": round(1.0 / control_dt)}
        groups = MEASURED_GROUPS + self.task.observation_groups
        self.observation_groups = groups
        self.observation_structure = layout(groups)
        size = sum(group.size for group in groups)
        observation_space = spaces.Box(-np.inf, np.inf, (size,), np.float32)
        super().__init__(
            mjcf.asset_path("scene.xml"),
            frame_skip,
            observation_space,
            render_mode=render_mode,
            width=width,
            height=height,
            camera_name=camera_name,
        )
        check_camera(self.model, camera_name)
        self.physics = USMPhysics(self.model, self.data)
        self.control_dt = self.dt  # a plain float: MujocoEnv.dt is a property
        self._time_tolerance = 0.5 * self.model.opt.timestep
        self.task.bind(self.observation_structure)
        self._physics_step_hooks: list[PhysicsStepHook] = []
        self._added_mass_steps, added_mass = None, None
        if self.water is not None and self.water.added_mass:
            added_mass = AddedMass(
                self.model, self.water.added_mass_coefficient, self.model.opt.density
            )
            self._added_mass_steps = added_mass.compiled_steps(self.data)
        self._setup_plant(plant_mismatch, added_mass)
        self._max_joint_step = self.robot.max_joint_speed * self.control_dt
        self._servos = self.physics.servo_actuators
        self._thrusters = self.physics.thruster_actuators
        self._joint_damping = self.model.dof_damping[self.physics.joint_dofs].copy()
        self._marker = self.model.body("reference").mocapid[0]
        self._sensor_index, self._sensor_sign = measurement_map(self.model)
        self._measured = len(self._sensor_index)
        structure = self.observation_structure
        self._quat_starts = np.array([structure[name].start for name in ("base_quat", "ee_quat")])
        self._joint_vel = structure["joint_vel"]
        self._ready = False

    @property
    def episode_seconds(self) -> float:
        """Episode length [s] (the task's); the env truncates after it."""
        return self.task.episode_seconds

    @property
    def task_dof(self) -> int:
        """3 (position) or 6 (pose) task-space degrees of freedom."""
        return self.task.dof

    @property
    def trajectory(self):
        """This episode's reference trajectory (offsets from the start pose, F_I)."""
        return self.task.trajectory

    def add_physics_step_hook(self, hook: PhysicsStepHook) -> None:
        """Call ``hook(model, data)`` before each physics step (see the class docstring)."""
        if not callable(hook):
            raise ValueError(f"a physics step hook must be callable, got {hook!r}")
        self._physics_step_hooks.append(hook)


    # --- MujocoEnv hooks -------------------------------------------------------------------
    def _initialize_simulation(self) -> tuple[mujoco.MjModel, mujoco.MjData]:
        spec = mjcf.load_spec(
            restoring=self.hydrostatics, buoyancy=True, hydrodynamics=self.hydrodynamics
        )
        add_reference_marker(spec)
        spec.visual.global_.offwidth = max(spec.visual.global_.offwidth, self.width)
        spec.visual.global_.offheight = max(spec.visual.global_.offheight, self.height)
        model = spec.compile()
        if self.water is not None:
            apply_water_model(model, self.water)
        return model, mujoco.MjData(model)

    def _set_action_space(self) -> spaces.Box:
        self.action_space = spaces.Box(-1.0, 1.0, (mjcf.N_JOINTS + mjcf.N_THRUSTERS,), np.float32)
        return self.action_space

    # --- Gymnasium API ---------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: Mapping | None = None):
        """Start an episode; ``options`` may set the start pose (see the class docstring)."""
        start = self._start_from_options(options)
        super(MujocoEnv, self).reset(seed=seed)
        mujoco.mj_resetData(self.model, self.data)
        self._draw_plant()
        observation = self._reset_to(*start)
        info = self._get_reset_info()
        if self.render_mode == "human":
            self.render()
        return observation, info

    def reset_model(self) -> np.ndarray:
        """Reset to the default start (twitch configuration, level base)."""
        return self._reset_to(*self._start_from_options(None))

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict]:
        if not self._ready:
            raise ResetNeeded("call reset() before step()")
        action = self._command(action)
        self._simulate()
        self._step_index += 1

        true = np.empty(self.observation_space.shape)
        bounded, thruster_energy, joint_energy = step_kernels.measure(
            self.data.qvel, DIVERGED_SPEED, self.data.sensordata, self._sensor_index,
            self._sensor_sign, self._quat_starts, true, self._joint_vel.start, action,
            self.data.actuator_force, self._servos, self._joint_damping,
            self._energy_parameters, self.control_dt,
        )
        diverged = self._reset_by_mujoco() or not bounded
        step_energy = 0.0
        if not diverged:
            self._observation = self._observe(self._step_index, true)
            self._thruster_energy += thruster_energy
            self._joint_energy += joint_energy
            step_energy = thruster_energy + joint_energy
        outcome = StepOutcome(action, self._previous_action, step_energy, diverged)
        terms = self.task.reward_terms(outcome)
        self._previous_action = action
        info = self._info(terms, diverged)
        truncated = not diverged and self._step_index >= self._horizon_steps
        if self.render_mode == "human":
            self.render()
        return self._observation.copy(), sum(terms.values()), diverged, truncated, info

    def _get_reset_info(self) -> dict:
        return {**self._info({}, False), "plant": self.plant.as_info()}

    def render(self):
        """Render with the reference marker at the current reference pose."""
        if not self._ready:
            raise ResetNeeded("call reset() before render()")
        R_d, p_d = self.task.reference_pose(self._step_index)
        self.data.mocap_pos[self._marker] = frames.inertial_vector_to_world(p_d)
        self.data.mocap_quat[self._marker] = matrix_to_quat(frames.inertial_rotation_to_world(R_d))
        return super().render()

    def _simulate(self) -> None:
        """Advance ``frame_skip`` physics steps and leave sensors and kinematics current.

        ``mj_step2`` finishes the step that the previous ``mj_step1`` began (with the new
        controls), ``mj_step`` runs the middle ones and a last ``mj_step1`` computes positions,
        velocities and sensors of the final state: ``frame_skip`` steps of physics in all,
        equivalent to ``mj_step`` under the Euler integrator. With added mass each step is
        ``added mass; mj_step2; mj_step1`` (the added mass enters the mass matrix that
        ``mj_step1`` computed, :meth:`usm_gym.water.AddedMass.compiled_steps`), all
        ``frame_skip`` of them in one compiled call; physics step hooks run before each step.
        """
        model, data = self.model, self.data
        added_mass_steps = self._added_mass_steps
        if self._physics_step_hooks:
            for _ in range(self.frame_skip):
                for hook in self._physics_step_hooks:
                    hook(model, data)
                if added_mass_steps is not None:
                    added_mass_steps(1)
                else:
                    mujoco.mj_step2(model, data)
                    mujoco.mj_step1(model, data)
        elif added_mass_steps is not None:
            added_mass_steps(self.frame_skip)
        else:
            mujoco.mj_step2(model, data)
            if self.frame_skip > 1:
                mujoco.mj_step(model, data, nstep=self.frame_skip - 1)
            mujoco.mj_step1(model, data)

    # --- pieces of a reset -----------------------------------------------------------------

    def _set_current(self) -> None:
        current = self._current_setting
        if isinstance(current, str):  # "random": horizontal, uniform direction and speed
            heading = self.np_random.uniform(-np.pi, np.pi)
            speed = self.np_random.uniform(0.0, self.max_current_speed)
            # drawn only when used, so that seeded episodes without the mix stay as they were
            if (
                self.still_water_probability
                and self.np_random.uniform() < self.still_water_probability
            ):
                speed = 0.0
            current = speed * np.array([np.cos(heading), np.sin(heading), 0.0])
        self.current = np.zeros(3) if current is None else np.asarray(current, dtype=np.float64)
        self.model.opt.wind[:] = frames.inertial_vector_to_world(self.current)

    # --- pieces of a step ------------------------------------------------------------------
    @property
    def _horizon_steps(self) -> int:
        return round(self.episode_seconds / self.control_dt)

    def _command(self, action: np.ndarray) -> np.ndarray:
        """Check the action, clip it to [-1, 1] and send it (servo setpoints, thrusts) to
        ``ctrl``; returns the clipped action (float64)."""
        array = action if type(action) is np.ndarray else np.asarray(action)
        if array.dtype.kind not in "iuf":
            raise ValueError(f"action must be a numeric array, got dtype {array.dtype}")
        if array.dtype not in _COMPILED_ACTION_DTYPES:  # float16, big-endian, ...
            array = array.astype(np.float64)
        if array.shape != self.action_space.shape:
            raise ValueError(f"action must have shape {self.action_space.shape}, got {array.shape}")
        robot = self.robot
        clipped = np.empty(array.shape)
        self._thrusts = np.empty(mjcf.N_THRUSTERS)  # a new array: info["thrusts"] keeps it
        saturations = step_kernels.command(
            array, clipped, self._servo_target, self._max_joint_step, robot.joint_lower,
            robot.joint_upper, robot.max_thrust, self.data.ctrl, self._servos, self._thrusters,
            self._thrusts,
        )
        if saturations < 0:
            raise ValueError(f"action must be finite, got {array}")
        self._saturations += saturations
        return clipped

    def _reset_by_mujoco(self) -> bool:
        """Whether MuJoCo reset a diverged state during the step. Each of its divergence resets
        (the warnings in :data:`DIVERGENCE_WARNINGS`) restarts ``data.time`` at zero, so the
        simulated time falling short of the steps taken shows one with a single comparison;
        :func:`~usm_gym.envs.step_kernels.measure` bounds the speeds."""
        return self.data.time < self._step_index * self.control_dt - self._time_tolerance


_COMPILED_ACTION_DTYPES = tuple(
    np.dtype(name) for name in ("float64", "float32", "int64", "int32")
)
"""Action dtypes (native byte order) the compiled command takes as they are; others are
converted to float64 first."""


def env_kwargs() -> dict[str, inspect.Parameter]:
    """The env's own kwargs (physics, sensors, time, energy model, rendering): those of
    :class:`USMEnv`'s signature; every other kwarg goes to the task."""
    parameters = inspect.signature(USMEnv.__init__).parameters
    return {k: p for k, p in parameters.items() if p.kind is p.KEYWORD_ONLY}


def kwarg_defaults(env_class: type[USMEnv]) -> dict[str, Any]:
    """Every kwarg of ``env_class`` (physics and its task's) with its default."""
    parameters = {**env_kwargs(), **task_kwargs(env_class.task_class)}
    return {name: parameter.default for name, parameter in parameters.items()}


def _make_task(env_class: type[USMEnv], kwargs: dict) -> Task:
    """The env's task from the kwargs that are not the env's own (dm_control's split: the task
    owns its settings, so a task with a new kwarg needs no change here)."""
    refuse_unknown_kwargs(kwargs, {
        "env kwargs": list(env_kwargs()),
        f"task kwargs ({env_class.task_class.__name__})": list(task_kwargs(env_class.task_class)),
    }, env_class.__name__)
    return env_class.task_class(**kwargs)


