"""The largest Lyapunov exponent of a map by tangent dynamics, and when an estimate counts.

For a map s ↦ F(s) with derivative DF, a tangent vector v is carried along an orbit, v ← DF(s) v,
and renormalised every step; the exponent is the mean log growth per step,
λ = (1/T) Σ_t ln ‖DF(s_t) v_t‖ (Benettin et al. 1980). The first ``discard`` steps (the transient)
are not counted. The estimate is split into the two halves of the counted steps; :func:`judge`
uses the two halves as independent estimates of the same number:

* ``positive``: both halves ≥ ``band`` (chaos: the exponent is positive in each half on its own);
* ``neutral``: both halves within ±``band`` of 0 (a torus, or a marginal orbit: one zero exponent);
* ``negative``: both halves ≤ −``band`` (a stable orbit);
* ``unsettled``: otherwise (the halves disagree: the run is still in its transient).

The band is the resolution of a finite run: a neutral direction's tangent grows polynomially
(∝ t at most on a torus), which a half of length L shows as ≈ ln 2 / L, and the band must
be well above that (:data:`dep_arm.census.classify.Thresholds` sets it for the census).
This module is the readable reference; the census kernel fuses the same loop with DEP.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import NamedTuple

import numpy as np

POSITIVE, NEUTRAL, NEGATIVE, UNSETTLED = "positive", "neutral", "negative", "unsettled"


class LyapunovEstimate(NamedTuple):
    """``exponent``: λ over every counted step [1/step]; ``first``, ``second``: over each half;
    ``collapsed``: the tangent vector became 0 or non-finite (λ = −∞ there, not counted)."""

    exponent: float
    first: float
    second: float
    collapsed: bool


def largest_lyapunov(step: Callable, tangent: Callable, state, v0, steps: int, discard: int = 0) -> LyapunovEstimate:
    """λ of ``step`` along the orbit of ``state`` over steps discard + 1 … steps.

    Args:
        step: s → F(s). tangent: (s, v) → DF(s) v, with v a 1-D numpy array.
        v0: the first tangent vector (any non-zero vector; normalised here).
        steps: iterations [steps], > discard + 1.
    """
    if steps < discard + 2:
        raise ValueError(f"steps = {steps} must exceed discard + 1 = {discard + 1}")
    v = np.asarray(v0, dtype=float)
    v = v / _norm(v)
    mid = discard + (steps - discard) // 2
    sums, collapsed = [0.0, 0.0], False
    for t in range(1, steps + 1):
        v = np.asarray(tangent(state, v), dtype=float)
        state = step(state)
        grow = _norm(v)
        if not 0.0 < grow < math.inf:
            collapsed, grow = True, 1.0
        if t > discard:
            sums[0 if t <= mid else 1] += math.log(grow)
        v = v / grow
    return estimate(sums[0], sums[1], steps, discard, collapsed)


def _norm(v: np.ndarray) -> float:
    """|v|, its squares summed left to right (the census kernel's order: it is then this routine bit for bit)."""
    total = 0.0
    for value in v:
        total += float(value) * float(value)
    return math.sqrt(total)


def estimate(first_sum: float, second_sum: float, steps: int, discard: int, collapsed: bool) -> LyapunovEstimate:
    """The estimate from the two halves' sums of log growth (the kernel's output)."""
    mid = discard + (steps - discard) // 2
    first_len, second_len = mid - discard, steps - mid
    return LyapunovEstimate((first_sum + second_sum) / (steps - discard), first_sum / max(first_len, 1),
                            second_sum / second_len, bool(collapsed))


def judge(est: LyapunovEstimate, band: float) -> str:
    """:data:`POSITIVE`, :data:`NEUTRAL`, :data:`NEGATIVE` or :data:`UNSETTLED` (module docstring)."""
    if est.collapsed:
        return NEGATIVE  # the tangent was contracted to exactly zero: super-stable
    halves = (est.first, est.second)
    if all(h >= band for h in halves):
        return POSITIVE
    if all(abs(h) < band for h in halves):
        return NEUTRAL
    if all(h <= -band for h in halves):
        return NEGATIVE
    return UNSETTLED
