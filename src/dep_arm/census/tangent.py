"""The tangent map of one short-circuit DEP step: the readable reference of the kernel's tangent.

A DEP state s = {x^{t+1}, x^t, x^{t-1}, C} (eq 9) is a point of R^{3n + n²}; a tangent vector is a
:class:`~dep_arm.dep.DepState` of perturbations (its ``t`` unused). With a = x^{t+1} − x^t,
b = x^t − x^{t-1}, C' the updated C, N = ‖C'‖_F and D = N + ρ, differentiating eqs 6-8 gives::

    dC' = dC + (da bᵀ + a dbᵀ − dC) / τ
    dN  = Σ C'_ij dC'_ij / N
    dĈ  = κ dC' / D − κ C' dN / D²
    dy  = (1 − y²) ⊙ (dĈ x^{t+1} + Ĉ dx^{t+1})

and the new tangent is (dx^t, dx^{t+1}, dy, dC') in the state's order (x_prev, x, x_next, C). The C
reset (C ← 0 at t = 2) is constant in C, so it zeroes dC too. ``tests/test_census.py`` checks this
against finite differences of :func:`dep_arm.dep.dep_step`.
"""

from __future__ import annotations

import math

import numpy as np

from dep_arm.dep import C_RESET_STEP, DepState, dep_step
from dep_arm.params import DepParams


def as_vector(state: DepState) -> np.ndarray:
    """(x_prev, x, x_next, C row-major) as one vector of length 3n + n²."""
    return np.concatenate([state.x_prev, state.x, state.x_next, np.asarray(state.C).ravel()])


def from_vector(v: np.ndarray, n: int, t: int = 0) -> DepState:
    """The inverse of :func:`as_vector` (``t`` is the step count to give the state)."""
    v = np.asarray(v, dtype=float)
    return DepState(v[:n].copy(), v[n:2 * n].copy(), v[2 * n:3 * n].copy(), v[3 * n:].reshape(n, n).copy(), t)


def dep_tangent(state: DepState, params: DepParams, d: DepState) -> DepState:
    """The derivative of :func:`~dep_arm.dep.dep_step` at ``state`` applied to the perturbation ``d``.

    Written as loops in the census kernel's order (row-major, sums left to right from 0.0), so that the
    kernel's tangent is this one bit for bit (tested), as its DEP state is the reference stepper's.
    """
    n = len(state.x)
    C, dC = np.asarray(state.C, dtype=float), np.asarray(d.C, dtype=float)
    if params.c_reset and state.t == C_RESET_STEP:
        C, dC = np.zeros_like(C), np.zeros_like(dC)
    tau, kappa = params.tau, params.kappa
    C_new, dC_new = np.empty((n, n)), np.empty((n, n))
    total = dot = 0.0
    for i in range(n):
        a, da = state.x_next[i] - state.x[i], d.x_next[i] - d.x[i]
        for j in range(n):
            b, db = state.x[j] - state.x_prev[j], d.x[j] - d.x_prev[j]
            C_new[i, j] = C[i, j] + (a * b - C[i, j]) / tau
            dC_new[i, j] = dC[i, j] + (da * b + a * db - dC[i, j]) / tau
            total += C_new[i, j] * C_new[i, j]
            dot += C_new[i, j] * dC_new[i, j]
    N = math.sqrt(total)  # = frobenius(C_new)
    D = N + params.rho
    dN = dot / N if N > 0.0 else 0.0
    y = dep_step(state, params).x_next
    dy = np.empty(n)
    for i in range(n):
        dz = 0.0
        for j in range(n):
            dC_hat = kappa * dC_new[i, j] / D - kappa * C_new[i, j] * dN / (D * D)
            dz += dC_hat * state.x_next[j] + kappa * C_new[i, j] / D * d.x_next[j]
        dy[i] = (1.0 - y[i] * y[i]) * dz
    return DepState(d.x.copy(), d.x_next.copy(), dy, dC_new, d.t)
