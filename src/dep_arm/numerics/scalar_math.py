"""The project's tanh and arccos for Python callers (the reference stepper, the drivers).

They are :func:`dep_arm.numerics.fastmath.reference_tanh` and ``reference_acos`` — the kernels'
own functions, compiled — loaded on the first call, so that ``import dep_arm.dep`` and
``import dep_arm.drivers`` do not load numba (0.5 s); the first DEP step pays for it instead.
"""

from __future__ import annotations

import functools
import importlib


@functools.cache
def _fastmath():
    return importlib.import_module("dep_arm.numerics.fastmath")


def tanh(x: float) -> float:
    """tanh x: ``fastmath.fast_tanh``, bit for bit (< 1 ulp; the same last bit on every machine)."""
    return _fastmath().reference_tanh(x)


def acos(x: float) -> float:
    """arccos x [rad] for x in [−1, 1]: ``fastmath.fixed_acos`` (fdlibm's method), bit for bit."""
    return _fastmath().reference_acos(x)
