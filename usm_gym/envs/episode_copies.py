"""Copies and pickles of a USM env that continue its episode: MuJoCo's integration state and
the env's own episode state (:data:`EPISODE_ATTRIBUTES`) travel with them."""

from __future__ import annotations

import mujoco
import numpy as np
from gymnasium.error import ResetNeeded
from gymnasium.utils import EzPickle

from usm_gym import frames, mjcf
from usm_gym.validation import (
    as_finite_array,
)

EPISODE_PHYSICS_STATE = mujoco.mjtState.mjSTATE_INTEGRATION
"""MuJoCo's state that a copy of an env carries (time, qpos, qvel, act, warm start, ctrl,
applied forces, mocap, user data); everything else MuJoCo derives from it in ``mj_step1``."""

EPISODE_ATTRIBUTES = (
    "_servo_target",
    "_previous_action",
    "_step_index",
    "_thrusts",
    "_thruster_energy",
    "_joint_energy",
    "_saturations",
    "_observation",
    "_true",
    "current",
    "plant",
    "task",
    "_np_random",
    "_np_random_seed",
)
"""The env's own episode state beside MuJoCo's (servos, counters, the task with its reference,
the RNG), which copies and pickles carry."""


class EpisodeCopies:
    """A mixin of :class:`~usm_gym.envs.USMEnv`: ``copy.deepcopy`` and ``pickle`` of an env taken
    mid-episode continue it bit for bit."""

    def physics_state(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The full simulation state: MuJoCo's ``qpos`` and ``qvel`` and the servo setpoints
        (8,) [rad] (copies); :meth:`set_physics_state` restores it."""
        return self.data.qpos.copy(), self.data.qvel.copy(), self._servo_target.copy()

    def set_physics_state(
        self, qpos: np.ndarray, qvel: np.ndarray, servo_target: np.ndarray, exact: bool = False
    ) -> np.ndarray:
        """Put the simulation in a given state within the current episode (for analysis such
        as linearising the closed loop) and return its observation; with ``exact`` the
        noise-free one in float64 (the sensors' readings before noise and float32 rounding).
        The reference, time and energy counters carry on."""
        if not self._ready:
            raise ResetNeeded("call reset() before set_physics_state()")
        self.data.qpos[:] = as_finite_array(qpos, (self.model.nq,), "qpos")
        self.data.qvel[:] = as_finite_array(qvel, (self.model.nv,), "qvel")
        self._servo_target = as_finite_array(servo_target, (mjcf.N_JOINTS,), "servo_target")
        self.physics.set_servo_targets(self._servo_target)
        mujoco.mj_forward(self.model, self.data)
        self._observation = self._observe(self._step_index)
        return self._true.copy() if exact else self._observation.copy()

    def __getstate__(self) -> dict:
        """EzPickle's constructor arguments and, within an episode, the episode itself
        (MuJoCo's :data:`EPISODE_PHYSICS_STATE`, :data:`EPISODE_ATTRIBUTES`): a copy or an
        unpickled env continues the episode bit for bit. Physics step hooks are not carried."""
        state = EzPickle.__getstate__(self)
        if self._ready:
            physics = np.empty(mujoco.mj_stateSize(self.model, EPISODE_PHYSICS_STATE))
            mujoco.mj_getState(self.model, self.data, physics, EPISODE_PHYSICS_STATE)
            episode = {name: getattr(self, name) for name in EPISODE_ATTRIBUTES}
            state["episode"] = {"physics": physics, **episode}
        return state

    def __setstate__(self, state: dict) -> None:
        """Rebuild from the constructor arguments, then restore the episode if there was one."""
        state = dict(state)
        episode = state.pop("episode", None)
        EzPickle.__setstate__(self, state)
        if episode is None:
            return
        for name in EPISODE_ATTRIBUTES:
            setattr(self, name, episode[name])
        self.model.opt.wind[:] = frames.inertial_vector_to_world(self.current)
        if self._plant_parameters is not None:
            self._set_plant(self.plant)
        mujoco.mj_setState(self.model, self.data, episode["physics"], EPISODE_PHYSICS_STATE)
        mujoco.mj_step1(self.model, self.data)  # what the last step left derived
        self._ready = True
