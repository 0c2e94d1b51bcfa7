"""Checks of user-given values (spec keys, options, arguments): each returns the value normalised or
raises a ParameterError that names the key, the value and what is valid."""

from __future__ import annotations

import math
import numbers

from dep_arm.errors import ParameterError


def check_length(name: str, value) -> float:
    if not is_real(value) or not math.isfinite(value) or value <= 0:
        raise ParameterError(name, value, "must be a finite length > 0 [m]")
    return float(value)


def check_positive(name: str, value) -> float:
    if not is_real(value) or not math.isfinite(value) or value <= 0:
        raise ParameterError(name, value, "must be a finite number > 0")
    return float(value)


def check_finite(name: str, value) -> float:
    if not is_real(value) or not math.isfinite(value):
        raise ParameterError(name, value, "must be a finite number")
    return float(value)


def check_count(name: str, value) -> int:
    return check_integer(name, value, 1)


def check_whole(name: str, value) -> int:
    return check_integer(name, value, 0)


def check_bool(name: str, value) -> bool:
    if not isinstance(value, bool):
        raise ParameterError(name, value, "must be true or false")
    return value


def check_lengths(name: str, value) -> list:
    values = value if isinstance(value, list) else [value]
    if not values:
        raise ParameterError(name, value, "must list at least one length [m]")
    out = sorted({check_length(name, v) for v in values})
    if len(out) != len(values):
        raise ParameterError(name, value, "lists a value twice; give each value once")
    return out


def check_point(name: str, value) -> list:
    if (not isinstance(value, list) or len(value) not in (2, 3) or not all(is_real(v) for v in value)
            or not all(math.isfinite(v) for v in value)):
        raise ParameterError(name, value, "must be a position [x, y] or [x, y, z] [m]")
    return [float(v) for v in value] + [0.0] * (3 - len(value))


def choice(*valid):
    def check(name: str, value):
        if value not in valid:
            raise ParameterError(name, value, f"must be one of {', '.join(map(str, valid))}")
        return value

    return check


def check_text(name: str, value) -> str:
    if not isinstance(value, str) or not value:
        raise ParameterError(name, value, "must be a non-empty string")
    return value


def is_whole(value) -> bool:
    """Whether ``value`` is a whole number (a Python or numpy integer; not a bool, not a float)."""
    return isinstance(value, numbers.Integral) and not isinstance(value, bool)


def is_real(value) -> bool:
    """Whether ``value`` is a real number (a Python or numpy integer or float; not a bool)."""
    return isinstance(value, numbers.Real) and not isinstance(value, bool)


def check_integer(name: str, value, low: int, high: int | None = None, valid: str | None = None) -> int:
    """``value`` as an int when it is a whole number from ``low`` to ``high`` (None: no bound), else a
    ParameterError saying ``valid`` (default: the range)."""
    if not is_whole(value) or value < low or (high is not None and value > high):
        bound = f"≥ {low}" if high is None else f"from {low} to {high:,}"
        raise ParameterError(name, value, valid or f"must be a whole number {bound}")
    return int(value)
