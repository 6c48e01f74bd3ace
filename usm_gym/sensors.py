"""Sensor-noise settings of the environments' observations (pure numpy).

Noise is zero-mean Gaussian, drawn from the environment's RNG, with one standard deviation per
observation group. The "realistic" preset uses figures typical of the sensors a USM carries:
joint encoders, an IMU (orientation, gyroscope), a DVL (base velocity) and an acoustic or
camera position fix; they are this project's assumptions, not thesis values.
"""

from __future__ import annotations

from collections.abc import Mapping

from usm_gym.validation import as_finite_number

NOISY_GROUPS = (
    "joint_pos",  # rad
    "joint_vel",  # rad/s
    "base_pos",  # m
    "base_quat",  # rad (small rotation about a random axis)
    "base_lin_vel",  # m/s
    "base_ang_vel",  # rad/s
    "ee_pos",  # m
    "ee_quat",  # rad
    "ee_twist",  # m/s and rad/s
)

MAX_NOISE_STD = 10.0
"""Largest standard deviation accepted, in each group's unit (10 m, 10 rad, 10 m/s): far beyond
any sensor, and small enough that a noisy observation stays finite in float32."""

PRESETS: dict[str, dict[str, float]] = {
    "ideal": {},
    "realistic": {
        "joint_pos": 1e-3,
        "joint_vel": 1e-2,
        "base_pos": 0.02,
        "base_quat": 0.005,
        "base_lin_vel": 0.01,
        "base_ang_vel": 0.002,
        "ee_pos": 0.02,
        "ee_quat": 0.005,
        "ee_twist": 0.01,
    },
}


def resolve_sensor_noise(setting: str | Mapping[str, float]) -> dict[str, float]:
    """Standard deviations per observation group from a preset name or an explicit mapping.

    Raises:
        ValueError: for an unknown preset or group name, or a standard deviation that is
            negative, above :data:`MAX_NOISE_STD`, infinite or not a number.
    """
    if isinstance(setting, str):
        if setting not in PRESETS:
            raise ValueError(f"unknown sensor_noise preset {setting!r}; valid: {sorted(PRESETS)}")
        return dict(PRESETS[setting])
    if not isinstance(setting, Mapping):
        raise ValueError(f"sensor_noise must be a preset name or a mapping, got {setting!r}")
    noise = {}
    for name, std in setting.items():
        if name not in NOISY_GROUPS:
            raise ValueError(f"unknown sensor_noise group {name!r}; valid: {list(NOISY_GROUPS)}")
        noise[name] = as_finite_number(
            std, f"sensor_noise[{name!r}]", minimum=0.0, maximum=MAX_NOISE_STD
        )
    return noise
