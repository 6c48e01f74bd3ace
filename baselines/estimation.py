"""State estimation from the measurements a controller gets (not in the thesis).

The "realistic" sensors (:mod:`usm_gym.sensors`) fix the end-effector's position to 2 cm
(standard deviation, every control step) and its velocity to 1 cm/s: a position error of a few
millimetres, the size a tracking controller works at, is buried in the fix's noise. A
complementary filter trusts the velocity over short times and the position fix over long ones
(the reach push acts on it); the fused fix averages the end-effector's fix with the base's,
carried to the end effector by forward kinematics, two independent fixes (CLIK acts on it when
``fix_weight`` < 1).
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


def fused_end_effector_fix(
    measured_position: np.ndarray,
    base_position: np.ndarray,
    R_I0: np.ndarray,
    ee_in_base: np.ndarray,
    weight: float,
) -> np.ndarray:
    """The end-effector position [m] (3,) in F_I from its two independent fixes:

        p^ = w p_E,meas + (1 - w) (p_0,meas + ^IR_0 ^0p_E(q_meas)),

    the end-effector's own fix ``measured_position`` and the base's fix ``base_position``
    carried to the end effector by the forward kinematics ``ee_in_base`` = ^0p_E (3,) [m] of
    the measured joints and the measured orientation ``R_I0`` (3, 3). With fix noises
    sigma_E and sigma_K (the base fix's plus the orientation's times the lever |^0p_E|, plus the
    joints'), the variance w^2 sigma_E^2 + (1 - w)^2 sigma_K^2 is least at w = sigma_K^2 /
    (sigma_E^2 + sigma_K^2): at the "realistic" sensors (2 cm, 2 cm + 5 mrad at about 3 m)
    w is about 0.6 and the fused fix's noise about 0.78 of the end-effector fix's. ``weight``
    w in [0, 1]; 1 gives the measured fix.
    """
    kinematic = base_position + R_I0 @ ee_in_base
    return weight * measured_position + (1.0 - weight) * kinematic
