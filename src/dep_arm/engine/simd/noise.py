"""Sensor noise that depends on nothing but its key: ξ ~ N(0, 1) for (seed, stream, step t, neuron i).

A counter-based generator (splitmix64 of the key, then Box–Muller), so a rollout's noise is the
same in any lane, block or thread. Its last bits go through libm's log: outside the arithmetic
contract, on purpose (it is a perturbation).
"""

from __future__ import annotations

import math

import numpy as np

from dep_arm.numerics.fastmath import sin_cos
from dep_arm.numerics.jit import jit

_TWO_PI = 2.0 * math.pi
_U53 = 2.0**-53


@jit(forceinline=True, cache=False)
def _splitmix64(z):
    """splitmix64's finaliser (Steele, Lea & Flood 2014) of z + golden gamma: a bijection of uint64."""
    z = z + np.uint64(0x9E3779B97F4A7C15)
    z = (z ^ (z >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
    z = (z ^ (z >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
    return z ^ (z >> np.uint64(31))


@jit(forceinline=True, cache=False)
def _gaussian(seed, stream, t, i):
    """ξ ~ N(0, 1) for (seed, stream, step t, neuron i): a hash of the counter, then Box–Muller."""
    base = _splitmix64(_splitmix64(_splitmix64(np.uint64(seed)) ^ np.uint64(stream)) ^ np.uint64(t))
    a = _splitmix64(base ^ np.uint64(2 * i + 1))
    b = _splitmix64(base ^ np.uint64(2 * i + 2))
    u1 = (np.float64(a >> np.uint64(11)) + 1.0) * _U53  # (0, 1]: log(u1) is finite
    u2 = np.float64(b >> np.uint64(11)) * _U53  # [0, 1)
    # libm's log: the noise is a perturbation, outside the arithmetic contract (module docstring).
    radius = math.sqrt(-2.0 * math.log(u1))
    return radius * sin_cos(_TWO_PI * u2)[1]


@jit
def sensor_noise(seed, stream, t, i):
    """ξ_i ~ N(0, 1) of stream ``stream`` at step t, callable from Python: the sensor noise of the module
    docstring uses t ≥ 1, :func:`dep_arm.robustness.perturbed_starts` t = 0 for its x0 directions."""
    return _gaussian(seed, stream, t, i)
