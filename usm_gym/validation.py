"""Input checks for the numpy modules: each failure is a ``ValueError`` saying what was expected."""

from __future__ import annotations

import argparse

import numpy as np

ROTATION_TOLERANCE = 1e-6
_IDENTITY = np.eye(3)


def as_finite_array(value: object, shape: tuple[int, ...], name: str) -> np.ndarray:
    """Return ``value`` as a float64 array of ``shape``, or raise ``ValueError``.

    Args:
        value: real numbers (a sequence or an array of ints or floats); booleans, strings and
            other objects are refused rather than coerced (``True`` is not 1 m/s).
        shape: the required shape.
        name: the argument's name, used in the error message.
    """
    array = as_real_array(value, name)
    if array.shape != shape:
        raise ValueError(f"{name} must have shape {shape}, got {array.shape}")
    if not np.isfinite(array).all():
        raise ValueError(f"{name} must be finite, got {array}")
    return array


def as_real_array(value: object, name: str) -> np.ndarray:
    """``value`` as a float64 array if its entries are real numbers (ints or floats, of any
    width and byte order), else raise ``ValueError``: booleans, strings, objects and complex
    numbers are not coerced."""
    try:
        array = np.asarray(value)
    except (ValueError, TypeError) as error:  # ragged sequences
        raise ValueError(f"{name} must be an array of real numbers, got {value!r}") from error
    if array.dtype.kind not in "iuf":
        raise ValueError(
            f"{name} must hold real numbers (ints or floats), got dtype {array.dtype}: {value!r}"
        )
    return array.astype(np.float64)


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


def as_integer(value: object, name: str, *, minimum: int | None = None) -> int:
    """Return ``value`` as an int if it is a Python or numpy integer (not a bool) at least
    ``minimum``, else raise ``ValueError``."""
    if isinstance(value, bool | np.bool_) or not isinstance(value, int | np.integer):
        raise ValueError(f"{name} must be an integer, got {value!r}")
    if minimum is not None and value < minimum:
        raise ValueError(f"{name} must be >= {minimum}, got {value!r}")
    return int(value)


def as_choice(value: object, name: str, valid: tuple[str, ...] | list[str]) -> str:
    """Return ``value`` if it is one of the ``valid`` names, else raise ``ValueError`` naming
    the likeliest ones and listing them all (also for an unhashable or non-string value)."""
    if not isinstance(value, str) or value not in valid:
        hint = did_you_mean(value, valid) if isinstance(value, str) else ""  # a name misspelt
        raise ValueError(f"unknown {name} {value!r}{hint}; valid: {list(valid)}")
    return value


def did_you_mean(given: object, valid) -> str:
    """``" (did you mean 'x'?)"`` for the valid names closest to ``given`` (each of a list of
    given names), or ``""`` when none is close."""
    import difflib

    names = [given] if isinstance(given, str) else list(given) if isinstance(
        given, list | tuple | set) else []
    close = [match for name in names if isinstance(name, str)
             for match in difflib.get_close_matches(name, [str(v) for v in valid], n=1)]
    return f" (did you mean {', '.join(map(repr, close))}?)" if close else ""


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


def as_episode_starts(value: object, rows: int) -> np.ndarray | None:
    """SB3's ``episode_start`` for a batch of ``rows`` observations as a bool array (rows,):
    None stays None, a scalar marks every row, a sequence must have one entry per row.

    Raises:
        ValueError: for another length or entries that are not bools (or 0 and 1).
    """
    if value is None:
        return None
    array = np.asarray(value)
    if array.dtype.kind != "b" and not (
        array.dtype.kind in "iu" and ((array == 0) | (array == 1)).all()
    ):  # (np.isin costs 30 us, a call of every controller step)
        raise ValueError(f"episode_start must hold bools, got {value!r}")
    if array.ndim == 0:
        return np.full(rows, bool(array))
    array = array.reshape(-1)
    if array.size != rows:
        raise ValueError(
            f"episode_start must be a bool or have one entry per observation ({rows}), "
            f"got {array.size}"
        )
    return array.astype(bool)


def refuse_unknown_kwargs(given, groups: dict[str, list[str]], owner: str) -> None:
    """Raise ``ValueError`` if a key of ``given`` is in none of ``groups`` (a label -> the
    kwargs it holds): the unknown keys, the likely ones and every group."""
    valid = [name for names in groups.values() for name in names]
    unknown = sorted(set(given) - set(valid))
    if unknown:
        listed = "; ".join(f"{label}: {names}" for label, names in groups.items())
        raise ValueError(f"unknown kwargs {unknown} for {owner}{did_you_mean(unknown, valid)}; "
                         f"{listed}")


def number_pair_argument(text: str) -> tuple[float, float]:
    """A command-line argument "A,B" as two numbers (argparse's error for anything else)."""
    try:
        first, second = (float(part) for part in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"two numbers A,B, got {text!r}") from None
    return first, second
