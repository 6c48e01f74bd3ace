"""The USM under water as a Gymnasium MuJoCo environment: the shared physics, action, observation,
energy and reward; the tasks in :mod:`usm_gym.envs.tasks` supply the reference trajectory."""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence

import mujoco
import numpy as np
from gymnasium import spaces
from gymnasium.envs.mujoco.mujoco_env import MujocoEnv

from usm_gym import frames, mjcf, trajectories
from usm_gym.energy import EnergyModel
from usm_gym.envs.observations import BASE_GROUPS, PHASE_GROUP, POSE_GROUPS, layout
from usm_gym.physics import USMPhysics
from usm_gym.robot import load_robot
from usm_gym.sensors import resolve_sensor_noise
from usm_gym.spatial import (
    matrix_to_quat,
    quat_multiply,
    rotation_from_vector,
)

TWITCH = np.deg2rad([0.0, 5.0, 0.0, -5.0, 0.0, 5.0, 0.0, -5.0])
"""The twitch configuration q0 of thesis eq. 4.3 [rad]: the start of every episode."""

DIVERGED_SPEED = 100.0
"""A generalized velocity above this [m/s or rad/s] counts as a diverged simulation."""

TrajectorySetting = (
    str
    | trajectories.Trajectory
    | Callable[[float], object]
    | tuple[np.ndarray, ...]
    | Mapping[str, np.ndarray]
)


class USMEnv(MujocoEnv):
    """End-effector tracking with the free-floating USM under water.

    The robot floats in water with reaction forces (MuJoCo's rigid-body dynamics), hydrostatic
    forces (buoyancy at each link's centre of buoyancy, inside MuJoCo's step) and hydrodynamic
    forces (MuJoCo's ellipsoid fluid model). Every episode starts at rest in the twitch
    configuration (thesis eq. 4.3) with the base level. Subclasses choose the reference.

    ## Action space
    ``Box(-1, 1, (15,), float32)``; values outside [-1, 1] are clipped, a wrong shape or a
    non-finite value raises ``ValueError``.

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
    | ref_pos, ref_vel | 3, 3 | m, m/s | F_I |
    | ref_quat, ref_ang_vel (PoseTrack only) | 4, 3 | -, rad/s | F_I |
    | phase | 1 | fraction of the reference motion done | - |

    F_I is the inertial frame of the thesis: x forward along the robot's initial axis, y right,
    z down (MuJoCo's world rotated 180 deg about x).

    ## Reward
    ``reward = tracking + energy + action_rate + divergence``, each term in
    ``info["reward_terms"]``: ``-tracking_weight * |e_p|`` [1/m] (plus
    ``-orientation_weight * angle`` for PoseTrack), ``-energy_weight * E`` with E the joules the
    thrusters and joint motors drew this step, ``-action_rate_weight * |a_t - a_{t-1}|^2``, and
    ``-divergence_penalty`` on the step the simulation diverges (which terminates the episode).

    ## Arguments
    | kwarg | default | meaning |
    | --- | --- | --- |
    | trajectory | task's | ``"thesis"``, ``"random"``, a :class:`~usm_gym.trajectories.Trajectory`, a callable ``t -> (position, velocity)`` (offsets in F_I from the start pose), or sampled arrays ``(times, positions[, velocities])`` or a dict of :class:`~usm_gym.trajectories.SampledTrajectory`'s arguments |
    | hydrostatics | True | False: the thesis's model without restoring forces (every COM z = 0) |
    | hydrodynamics | True | MuJoCo's fluid forces (drag, lift) on or off |
    | current | None | constant water velocity (3,) in F_I [m/s], or ``"random"`` (horizontal, up to ``max_current_speed``, drawn per episode); needs hydrodynamics |
    | max_current_speed | 0.2 | [m/s], for ``current="random"`` |
    | sensor_noise | "ideal" | ``"ideal"``, ``"realistic"`` or ``{group: std}`` (see :mod:`usm_gym.sensors`) |
    | control_dt | 0.02 | [s], a multiple of the 2 ms physics step |
    | episode_seconds | task's | horizon of the reference [s]; the registry's time limit matches the default, so pass ``max_episode_steps`` with another value |
    | tracking_weight | 10.0 | per metre of position error |
    | orientation_weight | 1.0 | per radian of orientation error (PoseTrack) |
    | energy_weight | 1e-3 | per joule |
    | action_rate_weight | 1e-2 | per squared action change |
    | divergence_penalty | 100.0 | once, when the simulation diverges |
    | energy_model | EnergyModel() | thruster and joint power model (:mod:`usm_gym.energy`) |
    | render_mode, width, height, camera_name | None, 640, 480, "track" | Gymnasium rendering; ``"track"`` follows the robot |

    ## Info
    ``time`` [s], ``position_error`` (3,) [m] in F_I, ``reference_position`` (3,) [m],
    ``reference_velocity`` (3,) [m/s], ``thruster_energy`` and ``joint_energy`` (cumulative,
    J), ``joint_limit_saturations`` (cumulative count of servo setpoints clipped at a limit),
    ``diverged``, ``reward_terms``, and the true base pose (``base_position``, ``base_quat``).
    """

    metadata = {"render_modes": ["human", "rgb_array", "depth_array"]}
    task_dof = 3
    default_trajectory = "thesis"
    default_episode_seconds = 16.0

    def __init__(
        self,
        trajectory: TrajectorySetting | None = None,
        hydrostatics: bool = True,
        hydrodynamics: bool = True,
        current: Sequence[float] | str | None = None,
        max_current_speed: float = 0.2,
        sensor_noise: str | Mapping[str, float] = "ideal",
        control_dt: float = 0.02,
        episode_seconds: float | None = None,
        tracking_weight: float = 10.0,
        orientation_weight: float = 1.0,
        energy_weight: float = 1e-3,
        action_rate_weight: float = 1e-2,
        divergence_penalty: float = 100.0,
        energy_model: EnergyModel | None = None,
        render_mode: str | None = None,
        width: int = 640,
        height: int = 480,
        camera_name: str = "track",
    ) -> None:
        self.hydrostatics = bool(hydrostatics)
        self.hydrodynamics = bool(hydrodynamics)
        self.robot = load_robot(restoring=self.hydrostatics)
        self._trajectory_setting = self.default_trajectory if trajectory is None else trajectory
        _check_trajectory_setting(self._trajectory_setting)
        self._current_setting = _check_current(current, self.hydrodynamics)
        self.max_current_speed = float(max_current_speed)
        self.sensor_noise = resolve_sensor_noise(sensor_noise)
        self.episode_seconds = float(episode_seconds or self.default_episode_seconds)
        if self.episode_seconds <= 0.0:
            raise ValueError(f"episode_seconds must be positive, got {episode_seconds}")
        for name, value in (
            ("tracking_weight", tracking_weight),
            ("orientation_weight", orientation_weight),
            ("energy_weight", energy_weight),
            ("action_rate_weight", action_rate_weight),
            ("divergence_penalty", divergence_penalty),
        ):
            if not value >= 0.0:
                raise ValueError(f"{name} must be >= 0, got {value}")
        self.tracking_weight = float(tracking_weight)
        self.orientation_weight = float(orientation_weight)
        self.energy_weight = float(energy_weight)
        self.action_rate_weight = float(action_rate_weight)
        self.divergence_penalty = float(divergence_penalty)
        self.energy_model = EnergyModel() if energy_model is None else energy_model

        timestep = mjcf.load_spec().option.timestep
        frame_skip = round(control_dt / timestep)
        if frame_skip < 1 or abs(frame_skip * timestep - control_dt) > 1e-9:
            raise ValueError(
                f"control_dt must be a positive multiple of the physics timestep {timestep} s, "
                f"got {control_dt}"
            )
        self.metadata = {**type(self).metadata, "render_fps": round(1.0 / control_dt)}
        groups = BASE_GROUPS + (POSE_GROUPS if self.task_dof == 6 else ()) + (PHASE_GROUP,)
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
        self.physics = USMPhysics(self.model, self.data)
        self.control_dt = self.dt  # a plain float: MujocoEnv.dt is a property
        self._max_joint_step = self.robot.max_joint_speed * self.control_dt
        self._servo_ids = np.array([self.model.actuator(n).id for n in mjcf.SERVO_NAMES])
        self._joint_damping = self.model.dof_damping[self.physics.joint_dofs].copy()
        self._joint_vel_sensors = _sensor_addresses(self.model, mjcf.JOINT_VEL_SENSORS)
        self._marker = self.model.body("reference").mocapid[0]
        self._sensor_index, self._sensor_sign = _measurement_map(self.model)
        self._measured = len(self._sensor_index)
        structure = self.observation_structure
        self._quat_starts = [structure[name].start for name in ("base_quat", "ee_quat")]
        self._ee_pos, self._ref_pos = structure["ee_pos"], structure["ref_pos"]
        self._reset_state()

    # --- MujocoEnv hooks -------------------------------------------------------------------
    def _initialize_simulation(self) -> tuple[mujoco.MjModel, mujoco.MjData]:
        spec = mjcf.load_spec(
            restoring=self.hydrostatics, buoyancy=True, hydrodynamics=self.hydrodynamics
        )
        _add_reference_marker(spec)
        spec.visual.global_.offwidth = max(spec.visual.global_.offwidth, self.width)
        spec.visual.global_.offheight = max(spec.visual.global_.offheight, self.height)
        model = spec.compile()
        return model, mujoco.MjData(model)

    def _set_action_space(self) -> spaces.Box:
        self.action_space = spaces.Box(-1.0, 1.0, (mjcf.N_JOINTS + mjcf.N_THRUSTERS,), np.float32)
        return self.action_space

    # --- Gymnasium API ---------------------------------------------------------------------
    def reset_model(self) -> np.ndarray:
        self.physics.set_configuration(TWITCH)
        self._set_current()
        self._reset_state()
        self._start_rotation, self._start_position = self.physics.ee_pose()
        self.trajectory = self._make_trajectory()
        times = np.arange(self._horizon_steps + 1) * self.dt
        self._reference_table = np.array([self._reference_row(t) for t in times])
        self._observation = self._observe(0)
        return self._observation.copy()

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict]:
        action = self._check_action(action)
        robot = self.robot
        target = self._servo_target + action[: mjcf.N_JOINTS] * self._max_joint_step
        clipped = np.minimum(np.maximum(target, robot.joint_lower), robot.joint_upper)
        self._saturations += int(np.count_nonzero(clipped != target))
        self._servo_target = clipped
        thrusts = action[mjcf.N_JOINTS :] * robot.max_thrust
        self.physics.set_servo_targets(clipped)
        self.physics.set_thrusts(thrusts)
        self._simulate()
        self._step_index += 1

        diverged = self._diverged()
        step_energy = 0.0
        if not diverged:
            step_energy = self._account_energy(thrusts)
            self._observation = self._observe(self._step_index)
        terms = self._reward_terms(action, step_energy, diverged)
        self._previous_action = action
        info = self._info(terms, diverged)
        if self.render_mode == "human":
            self.render()
        return self._observation.copy(), sum(terms.values()), diverged, False, info

    def _get_reset_info(self) -> dict:
        return self._info({}, False)

    def render(self):
        """Render with the reference marker at the current reference pose."""
        reference = self._reference(self._step_index)
        self.data.mocap_pos[self._marker] = frames.inertial_vector_to_world(reference[:3])
        R_d = self._reference_rotation(self.trajectory(self._step_index * self.dt).rotation)
        self.data.mocap_quat[self._marker] = matrix_to_quat(frames.inertial_rotation_to_world(R_d))
        return super().render()

    def _simulate(self) -> None:
        """Advance ``frame_skip`` physics steps and leave sensors and kinematics current.

        ``mj_step2`` finishes the step that the previous ``mj_step1`` began (with the new
        controls), ``mj_step`` runs the middle ones and a last ``mj_step1`` computes positions,
        velocities and sensors of the final state: ``frame_skip`` steps of physics in all,
        equivalent to ``mj_step`` under the Euler integrator.
        """
        model, data = self.model, self.data
        mujoco.mj_step2(model, data)
        if self.frame_skip > 1:
            mujoco.mj_step(model, data, nstep=self.frame_skip - 1)
        mujoco.mj_step1(model, data)

    # --- pieces of a step ------------------------------------------------------------------
    @property
    def _horizon_steps(self) -> int:
        return round(self.episode_seconds / self.dt)

    def _reset_state(self) -> None:
        self._servo_target = TWITCH.copy()
        self._previous_action = np.zeros(self.action_space.shape, dtype=np.float32)
        self._step_index = 0
        self._thruster_energy = 0.0
        self._joint_energy = 0.0
        self._saturations = 0
        self._bad_acceleration = self.data.warning[mujoco.mjtWarning.mjWARN_BADQACC]
        self._bad_acceleration_warnings = self._bad_acceleration.number

    def _check_action(self, action: np.ndarray) -> np.ndarray:
        action = np.asarray(action, dtype=np.float64)
        if action.shape != self.action_space.shape:
            raise ValueError(
                f"action must have shape {self.action_space.shape}, got {action.shape}"
            )
        if not math.isfinite(action.sum()):  # NaN or inf anywhere makes the sum non-finite
            raise ValueError(f"action must be finite, got {action}")
        return np.minimum(np.maximum(action, -1.0), 1.0)

    def _set_current(self) -> None:
        current = self._current_setting
        if isinstance(current, str):  # "random": horizontal, uniform direction and speed
            heading = self.np_random.uniform(-np.pi, np.pi)
            speed = self.np_random.uniform(0.0, self.max_current_speed)
            current = speed * np.array([np.cos(heading), np.sin(heading), 0.0])
        self.current = np.zeros(3) if current is None else np.asarray(current, dtype=np.float64)
        self.model.opt.wind[:] = frames.inertial_vector_to_world(self.current)

    def _make_trajectory(self) -> trajectories.Trajectory:
        return make_trajectory(self._trajectory_setting, self)

    def _diverged(self) -> bool:
        data = self.data
        warnings = self._bad_acceleration.number
        bad = warnings != self._bad_acceleration_warnings
        self._bad_acceleration_warnings = warnings
        # NaN fails every comparison, so "not <=" also catches a non-finite state
        return bool(bad or not np.abs(data.qvel).max() <= DIVERGED_SPEED)

    def _account_energy(self, thrusts: np.ndarray) -> float:
        """Add this step's thruster and joint energy [J]; return their sum."""
        joint_velocity = self.data.sensordata[self._joint_vel_sensors]
        # the torque reaching the links: servo force plus the servo's own damping
        torque = self.data.actuator_force[self._servo_ids] - self._joint_damping * joint_velocity
        power = self.energy_model.thruster_power(thrusts, self.robot.max_thrust)
        thruster = power.sum() * self.control_dt
        joint = self.energy_model.joint_power(torque, joint_velocity).sum() * self.control_dt
        self._thruster_energy += thruster
        self._joint_energy += joint
        return thruster + joint

    def _reference_row(self, t: float) -> np.ndarray:
        """The reference part of the observation at time ``t``: absolute pose, rates, phase."""
        point = self.trajectory(t)
        row = [self._start_position + point.position, point.velocity]
        if self.task_dof == 6:
            R_d = self._reference_rotation(point.rotation)
            row += [matrix_to_quat(R_d), point.angular_velocity]
        return np.concatenate([*row, [self.trajectory.phase(t)]])

    def _reference(self, step: int) -> np.ndarray:
        if step < len(self._reference_table):
            return self._reference_table[step]
        return self._reference_row(step * self.dt)

    def _observe(self, step: int) -> np.ndarray:
        """The observation after a step; keeps the noise-free values for ``info``."""
        true = np.empty(self.observation_space.shape)
        measured = self._measured
        true[:measured] = self._sensor_sign * self.data.sensordata[self._sensor_index]
        for start in self._quat_starts:  # one sign convention for quaternions: w >= 0
            if true[start] < 0.0:
                true[start : start + 4] *= -1.0
        true[measured:] = self._reference(step)
        self._true = true
        self._position_error = true[self._ref_pos] - true[self._ee_pos]
        if self.task_dof == 6:
            self._orientation_error = self._orientation_error_of(true)
        observation = true
        if self.sensor_noise:
            observation = true.copy()
            self._add_noise(observation)
        return observation.astype(np.float32)

    def _orientation_error_of(self, true: np.ndarray) -> np.ndarray:
        """Rotation vector of ^IR_d ^IR_E^T [rad] in F_I (MuJoCo's quaternion routines)."""
        structure = self.observation_structure
        conjugate, difference, error = np.empty(4), np.empty(4), np.empty(3)
        mujoco.mju_negQuat(conjugate, true[structure["ee_quat"]])
        mujoco.mju_mulQuat(difference, true[structure["ref_quat"]], conjugate)
        mujoco.mju_quat2Vel(error, difference, 1.0)
        return error

    def _reference_rotation(self, rotation: np.ndarray) -> np.ndarray:
        """^IR_d from the reference's orientation offset (a rotation vector in F_I)."""
        return rotation_from_vector(rotation) @ self._start_rotation

    def _add_noise(self, observation: np.ndarray) -> None:
        for name, std in self.sensor_noise.items():
            if std == 0.0 or name not in self.observation_structure:
                continue
            part = self.observation_structure[name]
            if name.endswith("_quat"):  # a small random rotation, kept a unit quaternion
                half_angle = 0.5 * self.np_random.normal(0.0, std, 3)
                perturbation = np.concatenate([[1.0], half_angle])
                quat = quat_multiply(perturbation / np.linalg.norm(perturbation), observation[part])
                observation[part] = quat if quat[0] >= 0.0 else -quat
            else:
                observation[part] += self.np_random.normal(0.0, std, part.stop - part.start)

    def _reward_terms(self, action: np.ndarray, energy: float, diverged: bool) -> dict[str, float]:
        error = self._position_error
        tracking = -self.tracking_weight * math.sqrt(error @ error)
        if self.task_dof == 6:
            tracking -= self.orientation_weight * float(np.linalg.norm(self._orientation_error))
        change = action - self._previous_action
        return {
            "tracking": tracking,
            "energy": -self.energy_weight * energy,
            "action_rate": -self.action_rate_weight * float(change @ change),
            "divergence": -self.divergence_penalty if diverged else 0.0,
        }

    def _info(self, terms: dict[str, float], diverged: bool) -> dict:
        true, structure = self._true, self.observation_structure
        info = {
            "time": self._step_index * self.control_dt,
            "position_error": self._position_error,
            "reference_position": true[structure["ref_pos"]],
            "reference_velocity": true[structure["ref_vel"]],
            "end_effector_position": true[structure["ee_pos"]],
            "end_effector_velocity": true[structure["ee_twist"]][:3],
            "base_position": true[structure["base_pos"]],
            "base_quat": true[structure["base_quat"]],
            "thruster_energy": self._thruster_energy,
            "joint_energy": self._joint_energy,
            "joint_limit_saturations": self._saturations,
            "diverged": diverged,
            "reward_terms": terms,
        }
        if self.task_dof == 6:
            info["orientation_error"] = self._orientation_error
        return info


def _sensor_addresses(model: mujoco.MjModel, names: Sequence[str]) -> np.ndarray:
    """Indices in ``sensordata`` of the named scalar or vector sensors, concatenated."""
    return np.concatenate(
        [model.sensor(n).adr[0] + np.arange(model.sensor(n).dim[0]) for n in names]
    )


def _measurement_map(model: mujoco.MjModel) -> tuple[np.ndarray, np.ndarray]:
    """(index, sign) with measured groups = sign * sensordata[index], in F_I where it applies.

    World vectors and quaternions go through :mod:`usm_gym.frames`' signed permutations; joint
    and base-frame (IMU, DVL) readings pass unchanged.
    """
    one = np.ones(3)
    groups = (
        (mjcf.JOINT_POS_SENSORS, np.ones(mjcf.N_JOINTS), None),
        (mjcf.JOINT_VEL_SENSORS, np.ones(mjcf.N_JOINTS), None),
        (("base_pos",), frames.VECTOR_SIGNS, None),
        (("base_quat",), frames.QUAT_SIGNS, frames.QUAT_INDEX),
        (("base_lin_vel",), one, None),
        (("base_ang_vel",), one, None),
        (("ee_pos",), frames.VECTOR_SIGNS, None),
        (("ee_quat",), frames.QUAT_SIGNS, frames.QUAT_INDEX),
        (("ee_lin_vel",), frames.VECTOR_SIGNS, None),
        (("ee_ang_vel",), frames.VECTOR_SIGNS, None),
    )
    indices, signs = [], []
    for names, sign, permutation in groups:
        address = _sensor_addresses(model, names)
        indices.append(address if permutation is None else address[permutation])
        signs.append(sign)
    return np.concatenate(indices), np.concatenate(signs)


def _add_reference_marker(spec: mujoco.MjSpec) -> None:
    """A mocap body showing the reference: a green sphere with a short bar along its x axis."""
    body = spec.worldbody.add_body(name="reference", mocap=True)
    for geom_type, size, pos, rgba in (
        (mujoco.mjtGeom.mjGEOM_SPHERE, [0.03, 0, 0], [0, 0, 0], [0.1, 0.9, 0.2, 0.8]),
        (mujoco.mjtGeom.mjGEOM_BOX, [0.06, 0.006, 0.006], [0.06, 0, 0], [0.1, 0.9, 0.2, 0.8]),
    ):
        body.add_geom(
            type=geom_type,
            size=size,
            pos=pos,
            rgba=rgba,
            contype=0,
            conaffinity=0,
            group=0,
            density=0,
        )


def _check_current(current: Sequence[float] | str | None, hydrodynamics: bool):
    if current is None:
        return None
    if isinstance(current, str):
        if current != "random":
            raise ValueError(f"current must be None, a 3-vector or 'random', got {current!r}")
    else:
        current = np.asarray(current, dtype=np.float64)
        if current.shape != (3,) or not np.isfinite(current).all():
            raise ValueError(f"current must be a finite 3-vector in F_I [m/s], got {current}")
    if not hydrodynamics:
        raise ValueError(
            "a water current acts through the fluid model: it needs hydrodynamics=True"
        )
    return current


TRAJECTORY_NAMES = ("thesis", "random")


def _check_trajectory_setting(setting: TrajectorySetting) -> None:
    if isinstance(setting, str) and setting not in TRAJECTORY_NAMES:
        raise ValueError(f"unknown trajectory {setting!r}; valid names: {list(TRAJECTORY_NAMES)}")
    if not isinstance(setting, str | trajectories.Trajectory | tuple | Mapping) and not callable(
        setting
    ):
        raise ValueError(
            "trajectory must be a name, a Trajectory, a callable t -> (position, velocity), "
            f"or sampled arrays; got {type(setting).__name__}"
        )


def make_trajectory(setting: TrajectorySetting, env: USMEnv) -> trajectories.Trajectory:
    """Turn a ``trajectory=`` setting into a :class:`~usm_gym.trajectories.Trajectory`."""
    if isinstance(setting, trajectories.Trajectory):
        return setting
    if setting == "thesis":
        return trajectories.thesis_maneuver()
    if setting == "random":
        duration = max(1.0, min(6.0, env.episode_seconds - 2.0))
        return trajectories.random_reachable_trajectory(
            env.robot, env.np_random, TWITCH, start=1.0, duration=duration
        )
    if isinstance(setting, Mapping):
        return trajectories.SampledTrajectory(**setting)
    if isinstance(setting, tuple):
        return trajectories.SampledTrajectory(*setting)
    return trajectories.FunctionTrajectory(setting, start=0.0, end=env.episode_seconds)
