"""Joint-limit avoidance weights for weighted inverse kinematics (thesis section 3.4)."""

from __future__ import annotations

import numpy as np

DEFAULT_ALPHA = 1e-3
"""Scaling alpha of the normalised gradient (eq. 3.52); the thesis's Figure 3.6 uses 0.001."""


def limit_gradient(
    q: np.ndarray, q_min: np.ndarray, q_max: np.ndarray, alpha: float = DEFAULT_ALPHA
) -> np.ndarray:
    """Range-normalised gradient dH/dq_i of the joint-limit criterion (eq. 3.52).

    alpha q_R^3 (2 q - q_max - q_min) / ((q - q_max)^2 (q - q_min)^2) with q_R = q_max - q_min. It
    equals alpha (2t - 1) / ((1 - t)^2 t^2) for q = q_min + t q_R (eq. 3.53): the same curve for
    every joint range and angle unit. Zero at mid-range, infinite at the limits.
    """
    span = q_max - q_min
    return alpha * span**3 * (2.0 * q - q_max - q_min) / ((q - q_max) ** 2 * (q - q_min) ** 2)


def joint_limit_weights(
    q: np.ndarray,
    q_min: np.ndarray,
    q_max: np.ndarray,
    previous_magnitude: np.ndarray | None = None,
    alpha: float = DEFAULT_ALPHA,
    offset: bool = True,
) -> tuple[np.ndarray, np.ndarray]:
    """Joint weights that penalise only joints moving toward a limit (eq. 3.50, 3.54).

    A joint moves toward its limit when the gradient's magnitude grows:
    Delta |dH/dq_i| >= 0 since ``previous_magnitude`` (every joint counts as approaching when it
    is None). Such joints get w_i = |dH/dq_i| (with ``offset``, eq. 3.54: zero at mid-range, for
    weighted damped least squares) or 1 + |dH/dq_i| (eq. 3.50, for the weighted pseudoinverse);
    the others get 0 or 1.

    Args:
        q, q_min, q_max: joint positions and limits, (n,) each, any angle unit.
        previous_magnitude: |dH/dq| (n,) at the previous control step, or None.
        alpha: scaling of the gradient (eq. 3.52).
        offset: True for eq. 3.54 (W_0 = 0), False for eq. 3.50 (W_0 = I).

    Returns:
        The weights (n,) and the current |dH/dq| (n,), to pass as ``previous_magnitude`` next.
    """
    magnitude = np.abs(limit_gradient(q, q_min, q_max, alpha))
    approaching = np.ones(q.shape, dtype=bool)
    if previous_magnitude is not None:
        approaching = magnitude >= previous_magnitude
    base = 0.0 if offset else 1.0
    return np.where(approaching, base + magnitude, base), magnitude
