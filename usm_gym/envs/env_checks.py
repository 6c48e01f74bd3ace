"""The checks of the env's own kwargs (control step, energy model, horizon, rendering, the
current), each raising ``ValueError`` that says what is expected."""

from __future__ import annotations

import dataclasses
import os
import sys
from collections.abc import Sequence

import mujoco
import numpy as np

from usm_gym.energy import EnergyModel
from usm_gym.validation import (
    as_finite_number,
    as_real_array,
)

MAX_CURRENT_SPEED = 3.0
"""Largest water current accepted [m/s]: above the strongest tidal streams (about 2.5-3 m/s)."""


MAX_CONTROL_DT = 1.0
"""Longest control step accepted [s] (500 physics steps; rendering needs at least 1 frame/s)."""


MAX_RENDER_SIZE = 8192
"""Largest render width or height accepted [pixels] (within OpenGL's framebuffer limits)."""


def frame_skip(control_dt: float, timestep: float) -> int:
    control_dt = as_finite_number(
        control_dt, "control_dt", minimum=0.0, strict=True, maximum=MAX_CONTROL_DT
    )
    frame_skip = round(control_dt / timestep)
    if frame_skip < 1 or abs(frame_skip * timestep - control_dt) > 1e-9:
        raise ValueError(
            f"control_dt must be a positive multiple of the physics timestep {timestep} s, "
            f"got {control_dt}"
        )
    return frame_skip


def checked_energy_model(energy_model: EnergyModel | None) -> EnergyModel:
    """The model (default when None); the compiled step evaluates EnergyModel's own formulas,
    so a subclass that overrides them is refused rather than ignored."""
    if energy_model is None:
        return EnergyModel()
    formulas = ("thruster_power", "joint_power")
    if not isinstance(energy_model, EnergyModel) or any(
        getattr(type(energy_model), name) is not getattr(EnergyModel, name) for name in formulas
    ):
        raise ValueError(
            "energy_model must be an EnergyModel with its own formulas (set its fields: "
            f"{[f.name for f in dataclasses.fields(EnergyModel)]}), got {energy_model!r}"
        )
    return energy_model


def has_display() -> bool:
    """False on Linux without an X or Wayland display (other systems always have one)."""
    if not sys.platform.startswith("linux"):
        return True
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def check_horizon(episode_seconds: float, control_dt: float) -> None:
    """Raise unless an episode holds at least one control step."""
    if round(episode_seconds / control_dt) < 1:
        raise ValueError(
            f"episode_seconds ({episode_seconds:g} s) must hold at least one control step "
            f"(control_dt = {control_dt:g} s)"
        )


def check_render_size(width: int, height: int) -> None:
    for name, value in (("width", width), ("height", height)):
        if (
            isinstance(value, bool)
            or not isinstance(value, int | np.integer)
            or not 1 <= value <= MAX_RENDER_SIZE
        ):
            raise ValueError(
                f"{name} must be an integer number of pixels in [1, {MAX_RENDER_SIZE}], "
                f"got {value!r}"
            )


def check_camera(model: mujoco.MjModel, camera_name: str | None) -> None:
    """Raise unless the model has the camera (None stands for MuJoCo's free camera)."""
    names = [model.camera(i).name for i in range(model.ncam)]
    if camera_name is not None and camera_name not in names:
        raise ValueError(f"unknown camera_name {camera_name!r}; valid: {names}")


def checked_current(current: Sequence[float] | str | None, hydrodynamics: bool):
    if current is None:
        return None
    if isinstance(current, str):
        if current != "random":
            raise ValueError(f"current must be None, a 3-vector or 'random', got {current!r}")
    else:
        current = as_real_array(current, "current")
        if current.shape != (3,) or not np.isfinite(current).all():
            raise ValueError(f"current must be a finite 3-vector in F_I [m/s], got {current}")
        if np.linalg.norm(current) > MAX_CURRENT_SPEED:
            raise ValueError(
                f"current must be at most {MAX_CURRENT_SPEED} m/s, got {np.linalg.norm(current):g}"
            )
    if not hydrodynamics:
        raise ValueError(
            "a water current acts through the fluid model: it needs hydrodynamics=True"
        )
    return current
