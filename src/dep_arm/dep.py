"""Short-circuit DEP: the readable reference stepper of paper eqs 6-8 (DESIGN.md §1).

The network's output is its next input, x^{t+1} = y^t, so the whole system is the state
s^t = {x^{t+1}, x^t, x^{t-1}, C^t} (eq 9) and one step s^{t+1} = DEP(s^t) is::

    xdot_new = x^{t+1} - x^t              xdot_old = x^t - x^{t-1}
    C^{t+1}  = C^t + (xdot_new ⊗ xdot_old - C^t) / tau     # eq 8, Euler step, M = I
    Ĉ^{t+1}  = kappa C^{t+1} / (‖C^{t+1}‖_F + rho)          # eq 6
    x^{t+2}  = tanh(Ĉ^{t+1} x^{t+1} + h)                     # eq 7

This follows the time indexing of lpzrobots' ``dep.cpp``: store the newest sensor value,
update C, then act with the fresh C; the newer velocity is the row (motor) index.

Everything fast in dep_arm (the search kernels) is tested equal to :func:`dep_step`.

Rounding. DEP transients are chaotic: a last-bit difference in tanh grows to O(1) in DEP space
within a few hundred steps for many C0 (measured: 3 of 12 random grid candidates between
numpy's and libm's tanh). Candidates' hit steps then differ between implementations that round
differently, so the arithmetic here is part of the contract and every engine performs the same
IEEE operations in the same order: the C update elementwise as written, ‖C‖² summed in
row-major order, Ĉx summed left to right, and one tanh (``fastmath.fast_tanh``, tested against
libm and a correctly rounded reference over its whole domain). The engines' DEP trajectories
are then bit-identical to this stepper's.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from dep_arm.params import DepParams

#: The tanh of eq 7, shared by every engine (see "Rounding" below): branch-free, < 1 ulp from the
#: correctly rounded value, and the same on every machine, unlike libm's or numpy's.
from dep_arm.numerics.scalar_math import tanh

#: The step whose C the C-reset variant replaces by zero (paper: "at t = 2").
C_RESET_STEP = 2


class DepState(NamedTuple):
    """State s^t of short-circuit DEP after t steps (eq 9).

    Attributes:
        x_prev: x^{t-1}, shape (n,).
        x: x^t, shape (n,).
        x_next: x^{t+1} = y^t, the newest output, shape (n,). Drivers read this.
        C: C^t, the unnormalised weight matrix, shape (n, n).
        t: steps taken from the initial state [steps].
    """

    x_prev: np.ndarray
    x: np.ndarray
    x_next: np.ndarray
    C: np.ndarray
    t: int = 0


def initial_state(x0: np.ndarray, C0: np.ndarray) -> DepState:
    """The convention of DESIGN.md §1: zero initial velocities, x^{-1} = x^0 = x^1 = x0."""
    x0 = np.asarray(x0, dtype=float)
    C0 = np.asarray(C0, dtype=float)
    n = x0.shape[0]
    if x0.shape != (n,) or C0.shape != (n, n):
        raise ValueError(f"x0 must have shape (n,) and C0 (n, n); got {x0.shape} and {C0.shape}")
    return DepState(x0.copy(), x0.copy(), x0.copy(), C0.copy(), 0)


def frobenius(C: np.ndarray) -> float:
    """‖C‖_F, its squares summed left to right in row-major order.

    The order is part of the contract: every kernel sums in the same order, so all engines
    round identically (DEP transients are chaotic; see :mod:`dep_arm.dep`).
    """
    total = 0.0
    for value in C.ravel():
        total += float(value) * float(value)
    return math.sqrt(total)


def normalise(C: np.ndarray, params: DepParams) -> np.ndarray:
    """Ĉ = kappa C / (‖C‖_F + rho) (eq 6)."""
    return params.kappa * C / (frobenius(C) + params.rho)


def activate(C_hat: np.ndarray, x: np.ndarray, h: float) -> np.ndarray:
    """y = tanh(Ĉ x + h) (eq 7), each row's products summed left to right."""
    z = np.zeros(len(x))
    for j in range(len(x)):
        z = z + C_hat[:, j] * x[j]
    return np.array([tanh(v + h) for v in z])


def dep_step(state: DepState, params: DepParams) -> DepState:
    """One step s^{t+1} = DEP(s^t) of eqs 6-8, with the time indexing above."""
    C = state.C
    if params.c_reset and state.t == C_RESET_STEP:
        C = np.zeros_like(C)
    xdot_new = state.x_next - state.x
    xdot_old = state.x - state.x_prev
    C_new = C + (np.outer(xdot_new, xdot_old) - C) / params.tau
    y = activate(normalise(C_new, params), state.x_next, params.h)
    return DepState(state.x, state.x_next, y, C_new, state.t + 1)


def rollout(state: DepState, params: DepParams, steps: int) -> list[DepState]:
    """The states s^0 ... s^steps (steps + 1 of them), starting from ``state``."""
    states = [state]
    for _ in range(steps):
        state = dep_step(state, params)
        states.append(state)
    return states
