"""State estimation from the measurements a controller gets (not in the thesis).

The "realistic" sensors (:mod:`usm_gym.sensors`) fix the end-effector's position to 2 cm
(standard deviation, every control step) and its velocity to 1 cm/s: a position error of a few
millimetres, the size a tracking controller works at, is buried in the fix's noise. A
complementary filter trusts the velocity over short times and the position fix over long ones.
"""

from __future__ import annotations

import numpy as np


def complementary_position(
    estimate: np.ndarray,
    measured_position: np.ndarray,
    measured_velocity: np.ndarray,
    dt: float,
    time_constant: float,
) -> np.ndarray:
    """One step of the complementary filter of a position p [m] (3,) from its noisy fix and
    its measured velocity v [m/s] (3,):

        p^- = p^ + dt v,   p^ <- p^- + (dt / T) (p_meas - p^-),

    ``dt`` [s] the step, ``time_constant`` T [s] > dt. A constant velocity passes without
    lag; white fix noise sigma leaves sigma sqrt(a / (2 - a)) in the estimate, a = dt / T
    (0.1 sigma at dt = 0.02 s, T = 1 s), and white velocity noise sigma_v about sigma_v dt
    sqrt((1 - a) / (a (2 - a))).

    Raises:
        ValueError: for a time constant not above ``dt``.
    """
    if not time_constant > dt > 0.0:
        raise ValueError(f"need time_constant > dt > 0, got {time_constant} and {dt}")
    predicted = estimate + dt * measured_velocity
    return predicted + (dt / time_constant) * (measured_position - predicted)
