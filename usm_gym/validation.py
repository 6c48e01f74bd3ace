"""Input checks for the numpy modules: each failure is a ``ValueError`` saying what was expected."""

from __future__ import annotations

import numpy as np

ROTATION_TOLERANCE = 1e-6
_IDENTITY = np.eye(3)


def as_finite_array(value: object, shape: tuple[int, ...], name: str) -> np.ndarray:
    """Return ``value`` as a float64 array of ``shape``, or raise ``ValueError``.

    Args:
        value: anything ``np.asarray`` accepts.
        shape: the required shape.
        name: the argument's name, used in the error message.
    """
    array = np.asarray(value, dtype=np.float64)
    if array.shape != shape:
        raise ValueError(f"{name} must have shape {shape}, got {array.shape}")
    if not np.isfinite(array).all():
        raise ValueError(f"{name} must be finite, got {array}")
    return array


def as_finite_number(
    value: object,
    name: str,
    *,
    minimum: float = -np.inf,
    strict: bool = False,
    maximum: float = np.inf,
) -> float:
    """Return ``value`` as a float if it is a finite real number within the bounds.

    Args:
        value: a Python or numpy real number (not a bool, string or array).
        name: the argument's name, used in the error message.
        minimum, maximum: inclusive bounds; ``strict`` makes the lower one exclusive.
    """
    if isinstance(value, bool | np.bool_) or not isinstance(
        value, int | float | np.integer | np.floating
    ):
        raise ValueError(f"{name} must be a real number, got {value!r}")
    number = float(value)
    above = number > minimum if strict else number >= minimum
    if not (np.isfinite(number) and above and number <= maximum):
        bound = f"> {minimum}" if strict else f">= {minimum}"
        limits = bound if maximum == np.inf else f"{bound} and <= {maximum}"
        raise ValueError(f"{name} must be finite and {limits}, got {value!r}")
    return number


def as_bool(value: object, name: str) -> bool:
    """Return ``value`` if it is a bool (Python's or numpy's), else raise ``ValueError``."""
    if not isinstance(value, bool | np.bool_):
        raise ValueError(f"{name} must be True or False, got {value!r}")
    return bool(value)


def as_rotation_matrix(value: object, name: str = "R") -> np.ndarray:
    """Return ``value`` as a 3x3 rotation matrix (orthonormal, det +1), or raise ``ValueError``."""
    rotation = np.asarray(value, dtype=np.float64)
    if rotation.shape != (3, 3):
        raise ValueError(f"{name} must have shape (3, 3), got {rotation.shape}")
    error = np.abs(rotation @ rotation.T - _IDENTITY).max()  # NaN for a non-finite matrix
    (a, b, c), (d, e, f), (g, h, i) = rotation.tolist()
    determinant = a * (e * i - f * h) - b * (d * i - f * g) + c * (d * h - e * g)
    if not (error <= ROTATION_TOLERANCE and determinant > 0.0):
        raise ValueError(
            f"{name} must be a finite rotation matrix (R R^T = I within {ROTATION_TOLERANCE}, "
            f"det R = +1); got |R R^T - I|max = {error:.3g}, det = {determinant:.3g}"
        )
    return rotation
