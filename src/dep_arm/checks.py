"""Checks of user-given values (spec keys, options, arguments): each returns the value normalised or
raises a ParameterError that names the key, the value and what is valid."""

from __future__ import annotations

import math
import numbers

from dep_arm.errors import ParameterError


def check_length(name: str, value) -> float:
    if not _real(value) or not math.isfinite(value) or value <= 0:
        raise ParameterError(name, value, "must be a finite length > 0 [m]")
    return float(value)


def check_positive(name: str, value) -> float:
    if not _real(value) or not math.isfinite(value) or value <= 0:
        raise ParameterError(name, value, "must be a finite number > 0")
    return float(value)


def check_finite(name: str, value) -> float:
    if not _real(value) or not math.isfinite(value):
        raise ParameterError(name, value, "must be a finite number")
    return float(value)


def check_count(name: str, value) -> int:
    if isinstance(value, bool) or not isinstance(value, numbers.Integral) or value < 1:
        raise ParameterError(name, value, "must be a whole number ≥ 1")
    return int(value)


def check_whole(name: str, value) -> int:
    if isinstance(value, bool) or not isinstance(value, numbers.Integral) or value < 0:
        raise ParameterError(name, value, "must be a whole number ≥ 0")
    return int(value)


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
    if (not isinstance(value, list) or len(value) not in (2, 3) or not all(_real(v) for v in value)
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


def _real(value) -> bool:
    return isinstance(value, numbers.Real) and not isinstance(value, bool)
