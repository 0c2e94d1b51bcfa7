"""The census's compiled stepper: short-circuit DEP of any dimension n, its tangent map and the
trackers the classifier reads, for many independent runs at once.

The DEP arithmetic is the reference stepper's (:func:`dep_arm.dep.dep_step`) operation for
operation, so the trajectories are bit for bit the reference's (``tests/test_census.py``): the C
update elementwise as written, ‖C‖² summed in row-major order, Ĉ = (κC)/(‖C‖ + ρ), each row of
Ĉx summed left to right from 0.0, and the project's tanh (``fastmath.fast_tanh``). The tangent map
(the derivative of one DEP step, :mod:`dep_arm.census.tangent` is its readable reference) rides
along; it never feeds the state, so it is outside the arithmetic contract.

Per run the kernel keeps, in one pass (no trajectory is stored):

* the last ``keep`` outputs y^t = x^{t+1} and Ĉ averaged over the last ``window`` steps and over the
  ``window`` before them;
* ``last_moved[p]``, p = 1 … max_period: the last step t at which some |y^t_i − y^{t−p}_i| ≥ ``same``
  (−1: never), from which the classifier reads fixed points, periods and settling steps exactly, and
  ``residual[p]``, the largest such difference over the last ``window`` steps;
* ``last_nonzero``: the last step at which some |y^t_i| ≥ ``zero``;
* the sums of log tangent growth over the two halves of steps ``lyap_from`` + 1 … ``steps`` (the
  tangent vector is renormalised every step), and whether it collapsed to zero or stopped being finite.
"""

from __future__ import annotations

import math

import numpy as np

from dep_arm.dep import C_RESET_STEP
from dep_arm.numerics.fastmath import fast_tanh
from dep_arm.numerics.jit import jit, parallel_jit, prange


@jit(inline="always")
def _log_growth(grow):
    """ln of a tangent's growth: the Lyapunov exponent's report, never part of a DEP state (libm's log)."""
    return math.log(grow)


@jit(inline="always")
def _tangent_norm(dxp, dx, dxn, dC):
    """|v| of the tangent v = (dx_prev, dx, dx_next, dC), its squares summed left to right in that order."""
    total = 0.0
    for part in (dxp, dx, dxn):
        for i in range(part.shape[0]):
            total += part[i] * part[i]
    for i in range(dC.shape[0]):
        for j in range(dC.shape[1]):
            total += dC[i, j] * dC[i, j]
    return math.sqrt(total)


@jit
def _run(x0, C0, v0, tau, kappa, rho, h, c_reset, steps, keep, window, max_period, same, zero, lyap_from,
         xs, C_out, mean_now, mean_before, last_moved, residual, last_nonzero, lyap, collapsed):
    """One run; writes its rows of the output arrays (the caller's slices)."""
    n = x0.shape[0]
    xp = x0.copy()
    x = x0.copy()
    xn = x0.copy()
    C = C0.copy()
    Cn = np.empty((n, n))
    Ch = np.empty((n, n))
    y = np.empty(n)
    # The tangent (dx_prev, dx, dx_next, dC), the state's order in tangent.py.
    dxp = v0[0:n].copy()
    dx = v0[n:2 * n].copy()
    dxn = v0[2 * n:3 * n].copy()
    dC = v0[3 * n:].copy().reshape((n, n))
    dCn = np.empty((n, n))
    first = _tangent_norm(dxp, dx, dxn, dC)
    for i in range(n):
        dxp[i] /= first
        dx[i] /= first
        dxn[i] /= first
        for j in range(n):
            dC[i, j] /= first
    dy = np.empty(n)
    ring = np.empty((max_period + 1, n))  # y^{t-p} for p = 0 … max_period, at slot (t - p) % (max_period + 1)
    for i in range(n):
        ring[0, i] = x0[i]
    for p in range(max_period + 1):
        last_moved[p] = -1
        residual[p] = 0.0
    tail_start = steps - window + 1
    last_nonzero[0] = -1
    for i in range(n):
        if abs(x0[i]) >= zero:
            last_nonzero[0] = 0
    mid = lyap_from + (steps - lyap_from) // 2
    lyap[0] = 0.0
    lyap[1] = 0.0
    collapsed[0] = False
    first_kept = steps + 1 - keep
    if first_kept <= 0:
        for i in range(n):
            xs[0, i] = x0[i]
    for i in range(n):
        for j in range(n):
            mean_now[i, j] = 0.0
            mean_before[i, j] = 0.0
    for t in range(steps):  # t: steps taken before this one (the reference's state.t)
        if c_reset and t == C_RESET_STEP:
            for i in range(n):
                for j in range(n):
                    C[i, j] = 0.0
                    dC[i, j] = 0.0
        total = 0.0
        dot = 0.0
        for i in range(n):
            a = xn[i] - x[i]
            da = dxn[i] - dx[i]
            for j in range(n):
                b = x[j] - xp[j]
                db = dx[j] - dxp[j]
                c = C[i, j] + (a * b - C[i, j]) / tau  # eq 8, as the reference rounds it
                Cn[i, j] = c
                dCn[i, j] = dC[i, j] + (da * b + a * db - dC[i, j]) / tau
                total += c * c
                dot += c * dCn[i, j]
        norm = math.sqrt(total)
        den = norm + rho
        dnorm = dot / norm if norm > 0.0 else 0.0
        for i in range(n):
            for j in range(n):
                Ch[i, j] = kappa * Cn[i, j] / den  # eq 6
        for i in range(n):
            z = 0.0
            dz = 0.0
            for j in range(n):
                z = z + Ch[i, j] * xn[j]
                dz += (kappa * dCn[i, j] / den - kappa * Cn[i, j] * dnorm / (den * den)) * xn[j] + Ch[i, j] * dxn[j]
            y[i] = fast_tanh(z + h)  # eq 7
            dy[i] = (1.0 - y[i] * y[i]) * dz
        # Shift the state and its tangent; renormalise the tangent, its log growth counted after lyap_from.
        for i in range(n):
            xp[i] = x[i]
            x[i] = xn[i]
            xn[i] = y[i]
            dxp[i] = dx[i]
            dx[i] = dxn[i]
            dxn[i] = dy[i]
        for i in range(n):
            for j in range(n):
                C[i, j] = Cn[i, j]
                dC[i, j] = dCn[i, j]
        grow = _tangent_norm(dxp, dx, dxn, dC)
        step = t + 1
        if not (grow > 0.0 and grow < math.inf):
            collapsed[0] = True
            grow = 1.0
        if step > lyap_from:
            lyap[0 if step <= mid else 1] += _log_growth(grow)
        for i in range(n):
            dxp[i] /= grow
            dx[i] /= grow
            dxn[i] /= grow
            for j in range(n):
                dC[i, j] /= grow
        # Trackers on y^step.
        slot = step % (max_period + 1)
        for i in range(n):
            ring[slot, i] = y[i]
            if abs(y[i]) >= zero:
                last_nonzero[0] = step
        for p in range(1, min(step, max_period) + 1):
            back = (step - p) % (max_period + 1)
            worst = 0.0
            for i in range(n):
                worst = max(worst, abs(y[i] - ring[back, i]))
            if worst >= same:
                last_moved[p] = step
            if step >= tail_start:
                residual[p] = max(residual[p], worst)
        if step >= first_kept:
            for i in range(n):
                xs[step - first_kept, i] = y[i]
        age = steps - step  # 0 at the last step
        if age < 2 * window:
            target = mean_now if age < window else mean_before
            for i in range(n):
                for j in range(n):
                    target[i, j] += Ch[i, j]
    for i in range(n):
        for j in range(n):
            C_out[i, j] = C[i, j]
            mean_now[i, j] /= window
            mean_before[i, j] /= window


@parallel_jit
def census_kernel(x0s, C0s, v0s, tau, kappa, rho, h, c_reset, steps, keep, window, max_period, same, zero,
                  lyap_from):
    """N runs from x0s (N, n), C0s (N, n, n) and tangent starts v0s (N, 3n + n²), ``steps`` steps each.

    Returns (xs (N, keep, n), C (N, n, n), Ĉ mean over the last window (N, n, n), over the window before
    (N, n, n), last_moved (N, max_period + 1), residual (N, max_period + 1), last_nonzero (N,),
    log-growth sums (N, 2), collapsed (N,)).
    Inputs are checked by the caller (:func:`dep_arm.census.run.census_runs`).
    """
    N, n = x0s.shape
    xs = np.empty((N, keep, n))
    C = np.empty((N, n, n))
    mean_now = np.empty((N, n, n))
    mean_before = np.empty((N, n, n))
    last_moved = np.empty((N, max_period + 1), dtype=np.int64)
    residual = np.empty((N, max_period + 1))
    last_nonzero = np.empty((N, 1), dtype=np.int64)
    lyap = np.empty((N, 2))
    collapsed = np.empty((N, 1), dtype=np.bool_)
    for k in prange(N):
        _run(x0s[k], C0s[k], v0s[k], tau, kappa, rho, h, c_reset, steps, keep, window, max_period, same, zero,
             lyap_from, xs[k], C[k], mean_now[k], mean_before[k], last_moved[k], residual[k], last_nonzero[k],
             lyap[k], collapsed[k])
    return xs, C, mean_now, mean_before, last_moved, residual, last_nonzero[:, 0], lyap, collapsed[:, 0]
