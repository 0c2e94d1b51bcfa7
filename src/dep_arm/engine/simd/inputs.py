"""Checked, kernel-ready inputs for the SIMD wrappers."""

from __future__ import annotations

import numpy as np

from dep_arm.errors import ParameterError


def _array(a, dtype=np.float64):
    """C-contiguous and writeable (copied if not): a read-only input would compile a second kernel."""
    return np.require(np.asarray(a, dtype=dtype), requirements=["C", "W"])


def _common(C0s, x0, tau, kappa, rho, h, steps):
    C0s = _array(C0s)
    x0 = _array(x0)
    if x0.ndim != 1 or C0s.ndim != 3 or C0s.shape[1:] != (x0.shape[0], x0.shape[0]):
        raise ParameterError("C0s", C0s.shape, f"must have shape (K, n, n) with n = len(x0) = {x0.shape}")
    steps = int(steps)
    if steps < 0:
        raise ParameterError("steps", steps, "must be >= 0")
    return C0s, x0, float(tau), float(kappa), float(rho), float(h), steps
