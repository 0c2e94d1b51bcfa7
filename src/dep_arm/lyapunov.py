"""Finite-time largest Lyapunov exponent of the DEP step map along a rollout.

How fast do small differences grow along one solution's own path? The DEP step s^{t+1} = DEP(s^t)
(eqs 6-8, :func:`dep_arm.dep.dep_step`) is a smooth map of s = (x^{t-1}, x^t, x^{t+1}, C), so a
tangent vector v follows v ← J(s^t) v with J its Jacobian (:func:`dep_jacobian`, written out from
the equations below and tested against finite differences). Over T steps the finite-time largest
exponent is λ_T = (1/T) Σ_t ln |J(s^t) v_t| with v_t renormalised to unit length after every step
(Benettin's method for the largest exponent) [nats per DEP step]: λ > 0 means nearby states separate
by e^{λ t}; a difference δ reaches O(1) after about ln(1/δ)/λ steps.

Jacobian, with a = x^{t+1} − x^t, b = x^t − x^{t−1}, C' = C + (a bᵀ − C)/τ, D = ‖C'‖_F + ρ,
Ĉ = κ C'/D, y = tanh(Ĉ x^{t+1} + h), and s' = (x^t, x^{t+1}, y, C')::

    ∂C'_ij = (δ_ik b_j ∂x^{t+1}_k + (a_i δ_jk − δ_ik b_j) ∂x^t_k − a_i δ_jk ∂x^{t−1}_k)/τ + (1 − 1/τ) ∂C_ij
    ∂Ĉ    = κ ∂C'/D − κ C' (C' : ∂C')/(‖C'‖ D²)
    ∂y    = (1 − y²) ⊙ (∂Ĉ x^{t+1} + Ĉ ∂x^{t+1})

This is analysis, not the search's arithmetic: numpy's own products are used.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from dep_arm.dep import DepState, dep_step, initial_state
from dep_arm.errors import ParameterError
from dep_arm.params import DepParams


def flatten(state: DepState) -> np.ndarray:
    """s = (x^{t-1}, x^t, x^{t+1}, C row-major), shape (3n + n²,)."""
    return np.concatenate([state.x_prev, state.x, state.x_next, state.C.ravel()])


def dep_jacobian(state: DepState, params: DepParams) -> np.ndarray:
    """J = ∂DEP(s)/∂s at ``state`` (module docstring), shape (3n + n², 3n + n²), s as :func:`flatten`."""
    if params.c_reset:
        raise ParameterError("c_reset", True, "the Lyapunov exponent is of the strict DEP map (no reset)")
    n = len(state.x)
    xp, x, xn, C = state.x_prev, state.x, state.x_next, state.C
    tau, kappa, rho = params.tau, params.kappa, params.rho
    a, b = xn - x, x - xp
    Cn = C + (np.outer(a, b) - C) / tau
    N = math.sqrt(float((Cn * Cn).sum()))
    D = N + rho
    Ch = kappa * Cn / D
    y = np.tanh(Ch @ xn + params.h)
    m = 3 * n + n * n
    ixp, ix, ixn, ic = slice(0, n), slice(n, 2 * n), slice(2 * n, 3 * n), slice(3 * n, m)
    # dC' (n², m): rows are C'_ij row-major.
    dC = np.zeros((n, n, m))
    for i in range(n):
        for j in range(n):
            dC[i, j, 2 * n + i] += b[j] / tau          # ∂/∂x^{t+1}_i
            dC[i, j, n + i] -= b[j] / tau              # ∂/∂x^t_i (from a)
            dC[i, j, n + j] += a[i] / tau              # ∂/∂x^t_j (from b)
            dC[i, j, j] -= a[i] / tau                  # ∂/∂x^{t-1}_j
            dC[i, j, 3 * n + i * n + j] += 1.0 - 1.0 / tau
    dN = np.tensordot(Cn, dC, axes=([0, 1], [0, 1])) / N if N > 0 else np.zeros(m)
    dCh = kappa * dC / D - kappa * Cn[:, :, None] * dN[None, None, :] / (D * D)
    dz = np.einsum("ijm,j->im", dCh, xn)
    dz[:, ixn] += Ch
    dy = (1.0 - y * y)[:, None] * dz
    J = np.zeros((m, m))
    J[ixp, ix] = np.eye(n)
    J[ix, ixn] = np.eye(n)
    J[ixn, :] = dy
    J[ic, :] = dC.reshape(n * n, m)
    return J


def largest_exponent(step: Callable, jacobian: Callable, state, steps: int, *, seed: int = 0,
                     transient: int = 0) -> float:
    """(1/T) Σ ln |J(s^t) v_t| over the T = ``steps`` − ``transient`` steps after the first ``transient``
    (any map: ``step(s)`` → next s, ``jacobian(s)`` → its (m, m) Jacobian) [nats per step]. v_0 is a
    seeded random unit vector; the transient lets it turn into the most expanding direction (without
    one, λ_T is off by ln|⟨v_0, that direction⟩|/T). -inf if the tangent vector is annihilated."""
    if isinstance(steps, bool) or not isinstance(steps, int) or not 0 <= transient < steps:
        raise ParameterError("steps", steps, f"must be a whole number of steps > transient = {transient}")
    J = jacobian(state)
    v = np.random.default_rng(seed).normal(size=J.shape[0])
    v /= np.linalg.norm(v)
    total = 0.0
    for t in range(steps):
        v = jacobian(state) @ v
        grow = float(np.linalg.norm(v))
        if grow == 0.0 or not math.isfinite(grow):
            return -math.inf if grow == 0.0 else math.inf
        if t >= transient:
            total += math.log(grow)
        v /= grow
        state = step(state)
    return total / (steps - transient)


def dep_exponent(x0, C0, params: DepParams, steps: int, *, seed: int = 0, transient: int = 0) -> float:
    """λ_T of the DEP map along the rollout from the initial state (x0, x0, x0, C0) for ``steps`` steps."""
    return largest_exponent(lambda s: dep_step(s, params), lambda s: dep_jacobian(s, params),
                            initial_state(np.asarray(x0, dtype=float), np.asarray(C0, dtype=float)), int(steps),
                            seed=seed, transient=transient)
