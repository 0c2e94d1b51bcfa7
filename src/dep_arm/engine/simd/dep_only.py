"""DEP alone, no arm: many two-neuron runs side by side in the engine's lanes, stepped by the
engine's one DEP step (:func:`dep_arm.engine.simd.stages._dep_step`), so they are the reference
stepper's runs bit for bit (tested). What the attractor experiment keeps of each run: its last
outputs, C and Ĉ at the end, and Ĉ averaged over the last two windows of steps.

Every lane of a block is at the same step t, so the C-reset variant zeroes every lane's C at once,
and no lane queue is needed: a block runs ``steps`` steps and is written out.
"""

from __future__ import annotations

import numpy as np

from dep_arm.dep import C_RESET_STEP
from dep_arm.engine.simd.lanes import LANES, _layout
from dep_arm.engine.simd.stages import _dep_step
from dep_arm.numerics.jit import jit, parallel_jit, prange


@jit
def _block(x0s, C0s, first, count, tau, kappa, rho, h, c_reset, steps, keep, window,
           xs, C_out, C_hat_out, mean_now, mean_before):
    """Runs first … first+count−1 in the lanes of one block (spare lanes repeat the last run)."""
    rows = _layout(2)
    xp, x, xn, c, den = rows.x_prev, rows.x, rows.x_next, rows.c, rows.den
    S = np.empty((rows.count, LANES))
    m = np.zeros((2, 4, LANES))  # Ĉ summed over the last window (slot 0) and the one before (slot 1)
    for lane in range(LANES):
        k = first + min(lane, count - 1)
        for i in range(2):
            S[xp + i, lane] = x0s[k, i]
            S[x + i, lane] = x0s[k, i]
            S[xn + i, lane] = x0s[k, i]
            for j in range(2):
                S[c + 2 * i + j, lane] = C0s[k, i, j]
    first_kept = steps + 1 - keep
    if first_kept <= 0:
        for lane in range(min(LANES, count)):
            xs[first + lane, 0, 0] = S[xn, lane]
            xs[first + lane, 0, 1] = S[xn + 1, lane]
    for t in range(1, steps + 1):
        if c_reset and t == C_RESET_STEP + 1:  # the state after C_RESET_STEP steps has C zeroed
            for e in range(4):
                for lane in range(LANES):
                    S[c + e, lane] = 0.0
        _dep_step(S, 2, tau, kappa, rho, h)
        if t >= first_kept:
            for lane in range(min(LANES, count)):
                xs[first + lane, t - first_kept, 0] = S[xn, lane]
                xs[first + lane, t - first_kept, 1] = S[xn + 1, lane]
        age = steps - t  # 0 at the last step
        if age < 2 * window:
            slot = 0 if age < window else 1
            for e in range(4):
                for lane in range(LANES):
                    # Ĉ = (κ C) / (‖C‖ + ρ), eq 6, as the reference's normalise rounds it
                    m[slot, e, lane] += kappa * S[c + e, lane] / S[den, lane]
    for lane in range(min(LANES, count)):
        k = first + lane
        for e in range(4):
            C_out[k, e // 2, e % 2] = S[c + e, lane]
            C_hat_out[k, e // 2, e % 2] = kappa * S[c + e, lane] / S[den, lane]
            mean_now[k, e // 2, e % 2] = m[0, e, lane] / window
            mean_before[k, e // 2, e % 2] = m[1, e, lane] / window


@parallel_jit
def dep_tails_kernel(x0s, C0s, tau, kappa, rho, h, c_reset, steps, keep, window):
    """N two-neuron runs from x0s (N, 2) and C0s (N, 2, 2) for ``steps`` steps → (x at the last
    ``keep`` steps (N, keep, 2), C (N, 2, 2), Ĉ (N, 2, 2), Ĉ averaged over the last ``window``
    steps and over the ``window`` before them (N, 2, 2) each). Inputs are checked by the caller."""
    N = x0s.shape[0]
    xs = np.empty((N, keep, 2))
    C = np.empty((N, 2, 2))
    C_hat = np.empty((N, 2, 2))
    mean_now = np.empty((N, 2, 2))
    mean_before = np.empty((N, 2, 2))
    blocks = (N + LANES - 1) // LANES
    for b in prange(blocks):
        first = b * LANES
        _block(x0s, C0s, first, min(LANES, N - first), tau, kappa, rho, h, c_reset, steps, keep, window,
               xs, C, C_hat, mean_now, mean_before)
    return xs, C, C_hat, mean_now, mean_before
