"""One step's stage loops: the DEP step, tanh, the reach angles and the circle's elbow.

Each transcendental function runs as several lane loops (fastmath's stages), not one: a lane
loop with a short dependency chain and few live registers lets the out-of-order core overlap
many lanes; one long loop body spills registers and waits on its own latency.
"""

from __future__ import annotations

import math

from dep_arm.numerics.jit import jit
from dep_arm.drivers import DEGENERATE_SPEED
from dep_arm.numerics.fastmath import (
    reduce_pio2,
    sin_cos_reduced,
    tanh_expm1,
    tanh_finish,
    tanh_reduce,
    tanh_small,
)
from dep_arm.engine.simd.lanes import LANES, _layout


@jit(forceinline=True, cache=False)
def _tanh_rows(S, src, dst, count, scr):
    """S[dst + i] = tanh(S[src + i]) for i < count (fastmath.fast_tanh, bit for bit)."""
    for i in range(count):
        a, b = src + i, dst + i
        for lane in range(LANES):
            r, r_tail, q = tanh_reduce(S[a, lane])
            S[scr, lane] = r
            S[scr + 1, lane] = r_tail
            S[scr + 2, lane] = q
        for lane in range(LANES):
            S[scr + 3, lane] = tanh_expm1(S[scr, lane], S[scr + 1, lane], S[scr + 2, lane])
        for lane in range(LANES):
            S[scr + 4, lane] = tanh_small(S[a, lane])
        for lane in range(LANES):
            S[b, lane] = tanh_finish(S[a, lane], S[scr + 3, lane], S[scr + 4, lane])


@jit(forceinline=True, cache=False)
def _reach_angles(S, n, xn, cos_row, sin_row, centre, half, scr):
    """cos, sin of θ_k = centre_k + half_k x_next_k (eq 11) (fastmath.sin_cos, bit for bit)."""
    for k in range(n):
        ck, hk = centre[k], half[k]
        for lane in range(LANES):
            y0, y1, q = reduce_pio2(ck + hk * S[xn + k, lane])
            S[scr, lane] = y0
            S[scr + 1, lane] = y1
            S[scr + 2, lane] = q
        for lane in range(LANES):
            s, co = sin_cos_reduced(S[scr, lane], S[scr + 1, lane], S[scr + 2, lane])
            S[cos_row + k, lane] = co
            S[sin_row + k, lane] = s


@jit(forceinline=True, cache=False)
def _dep_step_2(S, tau, kappa, rho, h):
    """One DEP step (eqs 6-8) of every lane, n = 2, on constant rows."""
    rows = _layout(2)
    xp, x, xn, pre, c, den, scr = rows.x_prev, rows.x, rows.x_next, rows.pre, rows.c, rows.den, rows.scr
    for lane in range(LANES):
        x0, x1 = S[x, lane], S[x + 1, lane]
        xn0, xn1 = S[xn, lane], S[xn + 1, lane]
        new0, new1 = xn0 - x0, xn1 - x1
        old0, old1 = x0 - S[xp, lane], x1 - S[xp + 1, lane]
        c00 = S[c, lane]
        c01 = S[c + 1, lane]
        c10 = S[c + 2, lane]
        c11 = S[c + 3, lane]
        c00 = c00 + (new0 * old0 - c00) / tau
        c01 = c01 + (new0 * old1 - c01) / tau
        c10 = c10 + (new1 * old0 - c10) / tau
        c11 = c11 + (new1 * old1 - c11) / tau
        S[c, lane] = c00
        S[c + 1, lane] = c01
        S[c + 2, lane] = c10
        S[c + 3, lane] = c11
        S[den, lane] = math.sqrt(((c00 * c00 + c01 * c01) + c10 * c10) + c11 * c11) + rho
        S[xp, lane] = x0
        S[xp + 1, lane] = x1
        S[x, lane] = xn0
        S[x + 1, lane] = xn1
    for lane in range(LANES):
        d = S[den, lane]
        xn0, xn1 = S[xn, lane], S[xn + 1, lane]
        S[pre, lane] = (kappa * S[c, lane] / d * xn0 + kappa * S[c + 1, lane] / d * xn1) + h
        S[pre + 1, lane] = (kappa * S[c + 2, lane] / d * xn0 + kappa * S[c + 3, lane] / d * xn1) + h
    _tanh_rows(S, pre, xn, 2, scr)


@jit(forceinline=True, cache=False)
def _dep_step_n(S, n, tau, kappa, rho, h):
    """One DEP step (eqs 6-8) of every lane, any n."""
    rows = _layout(n)
    xp, x, xn, pre = rows.x_prev, rows.x, rows.x_next, rows.pre
    c, acc, den, tmp, scr = rows.c, rows.acc, rows.den, rows.tmp, rows.scr
    for i in range(n):
        for j in range(n):
            cij = c + i * n + j
            for lane in range(LANES):
                v = S[cij, lane]
                S[cij, lane] = v + ((S[xn + i, lane] - S[x + i, lane]) * (S[x + j, lane] - S[xp + j, lane]) - v) / tau
    _frobenius_sq(S, n * n, c, acc, tmp)
    for lane in range(LANES):
        S[den, lane] = math.sqrt(S[acc, lane]) + rho
    for i in range(n):
        out = pre + i
        for lane in range(LANES):
            S[out, lane] = kappa * S[c + i * n, lane] / S[den, lane] * S[xn, lane]
        for j in range(1, n):
            cij = c + i * n + j
            for lane in range(LANES):
                S[out, lane] = S[out, lane] + kappa * S[cij, lane] / S[den, lane] * S[xn + j, lane]
        for lane in range(LANES):
            S[out, lane] = S[out, lane] + h
    for i in range(n):
        for lane in range(LANES):
            S[xp + i, lane] = S[x + i, lane]
            S[x + i, lane] = S[xn + i, lane]
    _tanh_rows(S, pre, xn, n, scr)


@jit(forceinline=True, cache=False)
def _frobenius_sq(S, count, c, acc, tmp):
    """Σ C_ij² into row acc, left to right in row-major order, as ``dep.frobenius``."""
    for lane in range(LANES):
        S[acc, lane] = S[c, lane] * S[c, lane]
    for q in range(1, count):
        for lane in range(LANES):
            S[acc, lane] = S[acc, lane] + S[c + q, lane] * S[c + q, lane]


@jit(forceinline=True, cache=False)
def _dep_step(S, n, tau, kappa, rho, h):
    """One DEP step of every lane (the C-reset variant's reset: :func:`_reset_lanes_at_c_reset_step`)."""
    if n == 2:
        _dep_step_2(S, tau, kappa, rho, h)
    else:
        _dep_step_n(S, n, tau, kappa, rho, h)


@jit(forceinline=True, cache=False)
def _elbow(S, n, cos1, sin1, tmp, miss, floor):
    """cos θ_1, sin θ_1 of the circle driver (eq 12) into rows cos1, sin1, held where the triangle is
    degenerate; row tmp + 3 gets 1.0 where the step must not count (the "miss" rule), else 0.0.

    "miss": degenerate where b² or c² is exactly 0, b or c is below the motion floor ``floor``
    (0: never) or the cosine is not finite; "hold": where b or c is below DEGENERATE_SPEED, and the
    step counts (drivers.CircleDriver)."""
    rows = _layout(n)
    xp, x, xn = rows.x_prev, rows.x, rows.x_next
    b2, c2, a2, uncounted = tmp, tmp + 1, tmp + 2, tmp + 3
    for lane in range(LANES):
        new = S[xn, lane] - S[x, lane]
        old = S[x, lane] - S[xp, lane]
        far = S[xn, lane] - S[xp, lane]
        S[b2, lane] = new * new
        S[c2, lane] = old * old
        S[a2, lane] = far * far
    for i in range(1, n):
        for lane in range(LANES):
            new = S[xn + i, lane] - S[x + i, lane]
            old = S[x + i, lane] - S[xp + i, lane]
            far = S[xn + i, lane] - S[xp + i, lane]
            S[b2, lane] = S[b2, lane] + new * new
            S[c2, lane] = S[c2, lane] + old * old
            S[a2, lane] = S[a2, lane] + far * far
    for lane in range(LANES):
        bb, cc = S[b2, lane], S[c2, lane]
        b = math.sqrt(bb)
        c = math.sqrt(cc)
        raw = (bb + cc - S[a2, lane]) / (2.0 * b * c)
        u = min(1.0, max(-1.0, raw))
        degenerate = bb == 0.0 or cc == 0.0 or b < floor or c < floor or not abs(raw) <= math.inf
        moving = not degenerate if miss else (b >= DEGENERATE_SPEED and c >= DEGENERATE_SPEED)
        S[cos1, lane] = u if moving else S[cos1, lane]
        S[sin1, lane] = math.sqrt((1.0 - u) * (1.0 + u)) if moving else S[sin1, lane]
        S[uncounted, lane] = 1.0 if miss and degenerate else 0.0
