"""The fast search engine: DEP rollouts of many C0 candidates at once, in SIMD lanes.

:func:`reach_search` and :func:`circle_search` take the same arguments and return the same
results as the straightforward kernels of :mod:`dep_arm.search.scalar`; the maths is the
contract of DESIGN.md §1-4 (``dep.dep_step``, ``drivers``), computed as below.

How it vectorises. Candidates go in blocks of :data:`LANES`; a block's state is one float64
array ``S[row, lane]`` (structure of arrays: a row per variable, a column per candidate). Each
step is a sequence of short *stage loops* ``for lane in range(LANES)`` (the step loop outside,
the lane loop inside, the same arithmetic in every lane), which LLVM turns into packed AVX2
(or AVX-512) code. What made that work, in numba 0.68:

* one 2-D state array whose row length is the compile-time constant ``LANES``, and row indices
  that are compile-time constants: the block is compiled once per n (``shape_n``, a tuple of n
  zeros, carries n in its type), so LLVM sees that rows never overlap and needs no run-time
  alias checks (separate arrays per variable, or rows at run-time offsets, either do not
  vectorise — "cannot identify array bounds" — or need checks in every loop);
* every helper compiled with ``forceinline=True`` (LLVM ``alwaysinline``) and not cached, so it
  is inlined into the block; numba's own ``inline="always"`` also works but made compilation
  5× slower, and a cached helper is linked as object code, which cannot be inlined;
* sin/cos/tanh from :mod:`fastmath` (branch-free, < 1 ulp), each run as 2-4 lane loops over its
  stages rather than one: on this Zen 2 a long loop body spills registers and waits on its own
  latency, and the split made tanh 1.5× faster;
* the hit step kept as a float row of ``S`` (an int array next to it blocked vectorisation).

``tests/test_simd.py`` checks the machine code for packed divisions, square roots and FMAs.

Lane queues. The candidates are split into one contiguous queue per thread (``prange``); a
block of :data:`LANES` lanes works through its queue, each lane with its own step count, and
every :data:`REFILL_CHECK` steps (circle: every T) writes out the lanes whose candidate is
finished and loads the next candidates into them. Memory is O(n² + T) rows per block, never
O(steps). A candidate is finished at its hit, after ``steps``, or when its fate is sealed:

* Repeats. The DEP step map is deterministic and, after the C reset, does not depend on t; so
  once a lane's state (x_prev, x, x_next, C) equals an earlier one exactly, its future is the
  cycle between the two. Every :data:`CYCLE_WINDOW` steps each lane's state is copied aside, and
  every step compared with that copy. On the paper's grid from (0.6, 0.3) m, 3,887 of the 4,096
  candidates repeat within 20,000 steps (314 fixed points, 2,932 of period 2, 607 of period 4,
  the longest 248), most by step 513, so the steps a search needs are 11 % of all its steps.
  Reach: the pose and the distance depend on the state only, so every later pose is one
  already tested: the candidate is finished, with the results of running every step. Circle:
  the error e_t depends on the state and on θ_0 = q_start_0 + ω t, but only through the tip's
  distance from the first joint's axis, which θ_0 does not change. The kernel therefore
  computes it from the tip in the first joint's axis frame, where θ_0 does not enter at all
  (not from the world position: there θ_0's rotation rounds differently at every step). Then
  e_t repeats with the state's period p, the ring of the last T errors from T steps later,
  and the running window sum (reset at every T-th step) once it has been re-summed: from
  there on it repeats with period lcm(p, T). So the candidate is finished 2T + lcm(p, T)
  steps after the first state of the repeat.
  ``cycles=False`` compares nothing and simulates every step; the tests check that the
  results are the same to the bit.

Rounding. The DEP arithmetic is the reference's (``dep.dep_step``), operation for operation,
with true divisions: the C update as ``C + (np.outer(dn, do) - C) / tau``; ‖C‖² summed left to
right in row-major order (``dep.frobenius``); ``Ĉ = kappa C / (‖C‖ + rho)`` elementwise;
y_i = tanh((Σ_j Ĉ_ij x_j, left to right) + h) with the shared :func:`fastmath.fast_tanh`.
Subnormal numbers are kept, as in the reference (a decayed candidate's C stalls at a few
multiples of 2^-1074, because C − C/tau rounds back to C; that costs ~8 % on such blocks).
DEP amplifies last-bit differences by 10^12 … 10^15 within the first ~200 steps of many
candidates (measured: numpy's tanh against libm's moves 6 of 12 random grid candidates by
4e-4 … 7e-2), so this exactness is what makes the engine agree with the reference on every
candidate's hit step; the tests check the DEP state bit for bit.

Forward kinematics. Each joint's axis is turned into z once, Rot(a, q) = Q Rz(q) Qᵀ with Q
orthonormal and Q e_z = a, and the constant matrices of neighbouring joints are merged, so a
joint costs a planar rotation and a 3×3 product per lane (with fused multiply-adds):
w ← B_j + G_j Rz(θ_j) w. This rounds differently from Rodrigues' formula (a few ulps of |p|).
Where G_j = I (every joint of a planar arm, flagged ``turn_only``), the product is skipped:
multiplying by its ones and zeros is exact, so the result is the same to the bit, at a third of
the cost. The FK's constants are read as scalars (a NumPy view per joint and step, such as
``G[j].ravel()``, cost as much as the arithmetic of a 64-lane block).

Tasks, evaluated exactly as the drivers define them:

* reach: hit at the first t >= 1 with |p_t − target| <= tol. The kernel compares |d|² with the
  largest double whose correctly rounded square root is <= tol, which is the same test, and
  keeps min |d|², whose square root is the min distance (sqrt is monotone).
* circle: θ_1 by the law of cosines, cos θ_1 = clip((b² + c² − a²)/(2bc), −1, 1) and
  sin θ_1 = √((1 − u)(1 + u)) (no arccos); θ_1 holds its value while b or c < 1e-12; θ_k>=2
  stay at q_start_k. e_t = (radial_t − radius)², radial_t = |(w_x, w_y)| for the tip w in the
  first joint's axis frame (θ_0 = q_start_0 + ω t turns w about that axis, which leaves the
  distance as it is; the world-frame computation of the reference rounds differently, by
  ~1e-16 m), and mse_t = (sum of the last T errors)/T. The sum is a running
  one (subtract the error leaving the window, add the new one; a ring of T rows per block),
  re-summed from scratch, oldest first, every T steps. Between re-sums it drifts by at most
  2(T − 1) roundings of the largest window sum since the last re-sum, |Δmse| <= 2Tε·max mse
  (ε = 2^-53; T = 100: 2.2e-14 max mse). The reference, ``np.mean`` of the window, sums
  pairwise; the two agree to that bound. Hit at the first t >= T with mse_t < tol, tested as
  "sum < the smallest double s with s/T >= tol" (the same test); best = (min sum)/T.

numba's cache does not track what a kernel inlines from other modules; :mod:`dep_arm._jit`
drops the cached kernels when any of their sources (this file, :mod:`fastmath`, …) changes.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from dep_arm._jit import jit, parallel_jit, prange
from dep_arm.dep import C_RESET_STEP
from dep_arm.drivers import DEGENERATE_SPEED
from dep_arm.errors import ParameterError
from dep_arm.search.fastmath import (
    fma,
    reduce_pio2,
    sin_cos_reduced,
    tanh_expm1,
    tanh_finish,
    tanh_reduce,
    tanh_small,
)

#: Candidates per block: 16 AVX2 vectors of 4 doubles. A compile-time constant, so that the
#: rows of a block's state are a constant stride apart and LLVM can prove they never overlap.
#: (32: 13 % slower, 128: 5 % faster but coarser early exit, on the 2-core Zen 2.)
LANES = 64
#: Reach: steps between the checks that write out finished candidates and refill their lanes.
REFILL_CHECK = 16
#: Reach: steps between the snapshots of every lane's state that later states are compared with;
#: a cycle of the DEP state up to this period is noticed within two windows of entering it.
CYCLE_WINDOW = 256
#: Reach: lane queues per thread (the candidates are split into contiguous queues).
QUEUES_PER_THREAD = 1

# --------------------------------------------------------------------------- layout


@jit(forceinline=True, cache=False)
def _layout(n):
    """Row indices of a block's state ``S[row, lane]`` for n neurons, and the row count."""
    xp = 0  # x_prev, n rows
    x = xp + n  # x, n rows
    xn = x + n  # x_next, n rows
    pre = xn + n  # pre-activations (Ĉ x)_i + h, n rows
    cos_row = pre + n  # cos θ_k, n rows
    sin_row = cos_row + n  # sin θ_k, n rows
    c = sin_row + n  # C_ij in row c + i n + j
    acc = c + n * n  # ‖C‖²
    den = acc + 1  # ‖C‖ + rho
    fk = den + 1  # 3 rows: the FK vector, finally the end-effector position [m]
    best = fk + 3  # min |d|² (reach) or min window sum (circle)
    hit = best + 1  # hit step, -1 before the hit (a float: exact, and in the same array)
    window = hit + 1  # circle: the window sum
    sum_at_hit = window + 1  # circle: the window sum at the hit
    tmp = sum_at_hit + 1  # 8 scratch rows: the elbow's sums
    scr = tmp + 8  # 5 rows: intermediate results between the stages of sin/cos and tanh
    rows = scr + 5
    return xp, x, xn, pre, cos_row, sin_row, c, acc, den, fk, best, hit, window, sum_at_hit, tmp, scr, rows


# --------------------------------------------------------------------------- stages
#
# Each transcendental function runs as several lane loops (fastmath's stages), not one: a
# lane loop with a short dependency chain and few live registers lets the out-of-order core
# overlap many lanes; one long loop body spills registers and waits on its own latency.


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
    xp, x, xn, pre, _, _, c, _, den, _, _, _, _, _, _, scr, _ = _layout(2)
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
    xp, x, xn, pre, _, _, c, acc, den, _, _, _, _, _, tmp, scr, _ = _layout(n)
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


# --------------------------------------------------------------------------- kinematics


@jit(forceinline=True, cache=False)
def _forward_kinematics(S, cos_row, sin_row, fk, chain):
    """End-effector position of every lane into rows fk … fk + 2 (see the module docstring).

    The joints are applied last to first, to the tip vector and then to the vector so far. While
    they only turn (``turn_only``), the vector's z is the same in every lane: it stays a scalar,
    summed in the same order as the general joints would, until a general joint needs its row.
    """
    joint_index, G, B, w_tip, turn_only = chain
    m = joint_index.shape[0]
    w2 = w_tip[2]
    z_in_row = False
    for lane in range(LANES):
        S[fk, lane] = w_tip[0]
        S[fk + 1, lane] = w_tip[1]
    for j in range(m - 1, -1, -1):
        cr, sr = cos_row + joint_index[j], sin_row + joint_index[j]
        b0, b1, b2 = B[j, 0], B[j, 1], B[j, 2]
        if turn_only[j]:  # G_j = I: its products are exact, so this rounds as the general case
            for lane in range(LANES):
                co, si = S[cr, lane], S[sr, lane]
                w0, w1 = S[fk, lane], S[fk + 1, lane]
                S[fk, lane] = fma(co, w0, -(si * w1)) + b0
                S[fk + 1, lane] = fma(si, w0, co * w1) + b1
            if z_in_row:
                for lane in range(LANES):
                    S[fk + 2, lane] = S[fk + 2, lane] + b2
            else:
                w2 = w2 + b2
            continue
        if not z_in_row:
            for lane in range(LANES):
                S[fk + 2, lane] = w2
            z_in_row = True
        g00, g01, g02 = G[j, 0, 0], G[j, 0, 1], G[j, 0, 2]
        g10, g11, g12 = G[j, 1, 0], G[j, 1, 1], G[j, 1, 2]
        g20, g21, g22 = G[j, 2, 0], G[j, 2, 1], G[j, 2, 2]
        for lane in range(LANES):
            co, si = S[cr, lane], S[sr, lane]
            w0, w1, w2_lane = S[fk, lane], S[fk + 1, lane], S[fk + 2, lane]
            u0 = fma(co, w0, -(si * w1))
            u1 = fma(si, w0, co * w1)
            S[fk, lane] = fma(g00, u0, fma(g01, u1, fma(g02, w2_lane, b0)))
            S[fk + 1, lane] = fma(g10, u0, fma(g11, u1, fma(g12, w2_lane, b1)))
            S[fk + 2, lane] = fma(g20, u0, fma(g21, u1, fma(g22, w2_lane, b2)))
    if not z_in_row:
        for lane in range(LANES):
            S[fk + 2, lane] = w2


def _chain_in_axis_frames(joint_origin, joint_rot, joint_axis, joint_index, ee_offset):
    """The kernels' FK form: (joint_index, G (m, 3, 3), B (m, 3), w_tip (3,), turn_only (m,))."""
    joint_origin = np.asarray(joint_origin, dtype=np.float64).reshape(-1, 3)
    joint_rot = np.asarray(joint_rot, dtype=np.float64).reshape(-1, 3, 3)
    joint_axis = np.asarray(joint_axis, dtype=np.float64).reshape(-1, 3)
    joint_index = _array(joint_index, np.int64).reshape(-1)
    ee_offset = np.asarray(ee_offset, dtype=np.float64).reshape(3)
    m = joint_index.shape[0]
    if not (joint_origin.shape[0] == joint_rot.shape[0] == joint_axis.shape[0] == m):
        raise ParameterError("chain arrays", (joint_origin.shape, joint_rot.shape, joint_axis.shape, joint_index.shape),
                             "must describe the same number of joints m: (m, 3), (m, 3, 3), (m, 3), (m,)")
    Q = np.empty((m, 3, 3))
    for j in range(m):
        a = joint_axis[j] / np.linalg.norm(joint_axis[j])
        helper = np.array([1.0, 0.0, 0.0]) if abs(a[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
        e0 = helper - (helper @ a) * a
        e0 /= np.linalg.norm(e0)
        Q[j] = np.column_stack([e0, np.cross(a, e0), a])
    G = np.empty((m, 3, 3))
    B = np.empty((m, 3))
    for j in range(m):
        if j == 0:
            G[j] = joint_rot[0] @ Q[0]
            B[j] = joint_origin[0]
        else:
            G[j] = Q[j - 1].T @ joint_rot[j] @ Q[j]
            B[j] = Q[j - 1].T @ joint_origin[j]
    w_tip = Q[m - 1].T @ ee_offset if m else ee_offset.copy()
    # turn_only[j]: G_j = I, the joint only turns the vector about its axis before B_j is added
    # (every joint of a planar arm after the first; the first too when it is the base's z).
    turn_only = np.array([np.array_equal(g, np.eye(3)) for g in G], dtype=np.bool_)
    return joint_index, G, B, _array(w_tip), turn_only


# --------------------------------------------------------------------------- reach


@jit(forceinline=True, cache=False)
def _queue_layout(n, held):
    """Rows of a lane queue after :func:`_layout`'s: the lanes' bookkeeping.

    A lane's state is x_prev, x, x_next (rows 0 … 3n-1), C, and ``held`` more rows that carry
    over from step to step (the circle's held elbow: cos and sin of θ_1).
    """
    first = _layout(n)[-1]
    tort = first  # the state rows at the last snapshot (NaN: none yet)
    tort_t = tort + 3 * n + n * n + held  # the lane's step at that snapshot
    lane_t = tort_t + 1  # steps the lane's candidate has made
    cand = lane_t + 1  # the lane's candidate (an index into C0s), -1 once the queue is empty
    cycled = cand + 1  # the step at which the lane's state repeated the snapshot exactly, or 0
    finish = cycled + 1  # circle: the step after which the repeat can show nothing new
    rows = finish + 1
    return tort, tort_t, lane_t, cand, cycled, finish, rows


@jit(forceinline=True, cache=False)
def _load_lane(S, n, held, lane, C0s, k, x0):
    """Lane ``lane`` starts candidate k from the initial state (x0, x0, x0, C0s[k]) at t = 0."""
    xp, x, xn, _, _, _, c, _, _, _, best, hit, window, sum_at_hit, _, _, _ = _layout(n)
    tort, tort_t, lane_t, cand, cycled, finish, _ = _queue_layout(n, held)
    for i in range(n):
        S[xp + i, lane] = x0[i]
        S[x + i, lane] = x0[i]
        S[xn + i, lane] = x0[i]
        for j in range(n):
            S[c + i * n + j, lane] = C0s[k, i, j]
    for r in range(3 * n + n * n + held):
        S[tort + r, lane] = np.nan  # equal to nothing: no repeat before the first snapshot
    S[tort_t, lane] = 0.0
    S[best, lane] = np.inf
    S[hit, lane] = -1.0
    S[window, lane] = 0.0
    S[sum_at_hit, lane] = np.inf
    S[lane_t, lane] = 0.0
    S[cand, lane] = k
    S[cycled, lane] = 0.0
    S[finish, lane] = np.inf


@jit(forceinline=True, cache=False)
def _reset_lanes_at_c_reset_step(S, n, held):
    """The C-reset variant: C = 0 in the lanes about to make step t = C_RESET_STEP → + 1."""
    c = _layout(n)[6]
    lane_t = _queue_layout(n, held)[2]
    for r in range(c, c + n * n):
        for lane in range(LANES):
            S[r, lane] = 0.0 if S[lane_t, lane] == C_RESET_STEP else S[r, lane]


@jit(forceinline=True, cache=False)
def _state_row(n, r, held_first):
    """Row of the r-th state variable: x_prev, x, x_next, then C, then the held rows."""
    c = _layout(n)[6]
    if r < 3 * n:
        return r
    if r < 3 * n + n * n:
        return c + r - 3 * n
    return held_first + r - 3 * n - n * n


@jit(forceinline=True, cache=False)
def _note_repeats(S, n, held, held_first, snapshot):
    """Mark the lanes whose state equals their snapshot; take new snapshots if ``snapshot``.

    ``==`` leaves NaN equal to nothing (no snapshot yet); it takes -0.0 for +0.0, which is safe:
    no DEP operation turns zeros of different sign into different non-zero numbers (there is no
    division by a state value), and poses and errors depend on squares and sums of them.
    """
    tort, tort_t, lane_t, _, cycled, _, _ = _queue_layout(n, held)
    count = 3 * n + n * n + held
    for lane in range(LANES):
        same = S[0, lane] == S[tort, lane]
        for r in range(1, count):
            same = same & (S[_state_row(n, r, held_first), lane] == S[tort + r, lane])
        S[cycled, lane] = S[lane_t, lane] if (same and S[cycled, lane] == 0.0) else S[cycled, lane]
    if snapshot:
        # A lane that has repeated keeps its snapshot (the circle needs its step); the others
        # take one once the step map no longer depends on t (after the C reset).
        for r in range(count):
            src = _state_row(n, r, held_first)
            for lane in range(LANES):
                now = S[src, lane] if S[lane_t, lane] > C_RESET_STEP else np.nan
                S[tort + r, lane] = S[tort + r, lane] if S[cycled, lane] > 0.0 else now
        for lane in range(LANES):
            S[tort_t, lane] = S[tort_t, lane] if S[cycled, lane] > 0.0 else S[lane_t, lane]


@jit(forceinline=True, cache=False)
def _retire_and_refill(S, n, held, C0s, next_k, hi, x0, steps, T, hit_out, best_out, mse_out, steps_out):
    """Write out the lanes whose candidate is finished and give them the next ones.

    Reach (T = 0): finished at its hit, at its first repeat, or after ``steps``. Circle: the
    window and its running sum repeat too, but only later (see the module docstring), so a
    lane finishes at its ``finish`` step. Returns (next_k, whether any lane holds a candidate).
    """
    best, hit, sum_at_hit = _layout(n)[10], _layout(n)[11], _layout(n)[13]
    _, tort_t, lane_t, cand, cycled, finish, _ = _queue_layout(n, held)
    busy = False
    for lane in range(LANES):
        k = np.int64(S[cand, lane])
        if k < 0:
            continue
        repeated = S[cycled, lane] > 0.0
        if T > 0 and repeated and S[finish, lane] == np.inf:
            period = np.int64(S[cycled, lane] - S[tort_t, lane])
            S[finish, lane] = S[tort_t, lane] + 2 * T + period * T // math.gcd(period, T)
        done = S[hit, lane] >= 0.0 or S[lane_t, lane] >= steps
        done = done or (repeated and (T == 0 or S[lane_t, lane] >= S[finish, lane]))
        if not done:
            busy = True
            continue
        hit_out[k] = np.int64(S[hit, lane])
        if T == 0:
            best_out[k] = math.sqrt(S[best, lane])
        else:
            best_out[k] = S[best, lane] / T
            mse_out[k] = S[sum_at_hit, lane] / T
        if S[hit, lane] >= 0.0:
            steps_out[k] = np.int64(S[hit, lane])
        elif repeated:
            steps_out[k] = np.int64(min(S[cycled, lane] if T == 0 else S[finish, lane], steps))
        else:
            steps_out[k] = steps
        if next_k < hi:
            _load_lane(S, n, held, lane, C0s, next_k, x0)
            next_k += 1
            busy = True
        else:
            S[cand, lane] = -1.0  # idle: keeps stepping its last state, which nothing reads
    return next_k, busy


@jit(forceinline=True, cache=False)
def _start_queue(S, n, held, C0s, lo, hi, x0):
    """Load lanes with candidates lo, lo + 1, …; lanes beyond hi repeat the last one, idle."""
    cand = _queue_layout(n, held)[3]
    for lane in range(LANES):
        _load_lane(S, n, held, lane, C0s, min(lo + lane, hi - 1), x0)
        if lo + lane >= hi:
            S[cand, lane] = -1.0
    return min(lo + LANES, hi)


@jit
def _reach_queue(shape_n, C0s, lo, hi, x0, tau, kappa, rho, h, c_reset, steps, centre, half,
                 chain, target, d2_hit, hit_out, best_out, steps_out, cycle_window):
    # shape_n is a tuple of n zeros: its length is part of its type, so each n gets its own
    # compiled block in which every row index of the layout is a constant. That is what lets
    # LLVM vectorise the stage loops without run-time overlap checks.
    n = len(shape_n)
    _, _, xn, _, cos_row, sin_row, _, _, _, fk, best, hit, _, _, _, scr, _ = _layout(n)
    _, _, lane_t, _, cycled, _, rows = _queue_layout(n, 0)
    S = np.empty((rows, LANES))
    next_k = _start_queue(S, n, 0, C0s, lo, hi, x0)
    tx, ty, tz = target[0], target[1], target[2]
    block_t = 0
    while True:
        if c_reset:
            _reset_lanes_at_c_reset_step(S, n, 0)
        _dep_step(S, n, tau, kappa, rho, h)
        _reach_angles(S, n, xn, cos_row, sin_row, centre, half, scr)
        _forward_kinematics(S, cos_row, sin_row, fk, chain)
        for lane in range(LANES):
            step = S[lane_t, lane] + 1.0
            S[lane_t, lane] = step
            dx = S[fk, lane] - tx
            dy = S[fk + 1, lane] - ty
            dz = S[fk + 2, lane] - tz
            d2 = (dx * dx + dy * dy) + dz * dz
            active = S[hit, lane] < 0.0 and S[cycled, lane] == 0.0 and step <= steps
            b = S[best, lane]
            S[best, lane] = min(b, d2) if active else b
            S[hit, lane] = step if (active and d2 <= d2_hit) else S[hit, lane]
        block_t += 1
        if cycle_window > 0:
            _note_repeats(S, n, 0, 0, block_t % cycle_window == 0)
        if block_t % REFILL_CHECK == 0:
            next_k, busy = _retire_and_refill(S, n, 0, C0s, next_k, hi, x0, steps, 0,
                                              hit_out, best_out, best_out, steps_out)
            if not busy:
                break


@parallel_jit
def _reach_kernel(shape_n, C0s, x0, tau, kappa, rho, h, c_reset, steps, centre, half,
                  chain, target, d2_hit, hit_out, best_out, steps_out, queues, cycle_window):
    K = C0s.shape[0]
    for q in prange(queues):
        _reach_queue(shape_n, C0s, q * K // queues, (q + 1) * K // queues, x0, tau, kappa, rho, h, c_reset,
                     steps, centre, half, chain, target, d2_hit, hit_out, best_out, steps_out, cycle_window)


# --------------------------------------------------------------------------- circle


@jit(forceinline=True, cache=False)
def _elbow(S, n, cos1, sin1, tmp):
    """cos θ_1, sin θ_1 of the circle driver (eq 12) into rows cos1, sin1; held if degenerate."""
    xp, x, xn = _layout(n)[:3]
    b2, c2, a2 = tmp, tmp + 1, tmp + 2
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
        u = min(1.0, max(-1.0, (bb + cc - S[a2, lane]) / (2.0 * b * c)))
        moving = b >= DEGENERATE_SPEED and c >= DEGENERATE_SPEED
        S[cos1, lane] = u if moving else S[cos1, lane]
        S[sin1, lane] = math.sqrt((1.0 - u) * (1.0 + u)) if moving else S[sin1, lane]


@jit
def _circle_queue(shape_n, C0s, lo, hi, x0, tau, kappa, rho, h, c_reset, steps, q_start,
                  arm_chain, radius, T, sum_hit, hit_out, best_out, mse_out, steps_out, cycle_window):
    # shape_n: see _reach_queue. arm_chain is the chain after the first joint: its FK gives the
    # tip in the first joint's axis frame, whose distance from the axis is independent of θ_0.
    n = len(shape_n)
    _, _, _, _, cos_row, sin_row, _, _, _, fk, best, hit, window, sum_at_hit, tmp, _, _ = _layout(n)
    _, _, lane_t, _, cycled, _, rows = _queue_layout(n, 2)
    S = np.empty((rows, LANES))
    ring = np.zeros((T, LANES))  # e_t of the last T steps; e_t in row (t - 1) % T of every lane
    next_k = _start_queue(S, n, 2, C0s, lo, hi, x0)
    for k in range(1, n):  # θ_1 starts at q_start_1 (held while degenerate); θ_k>=2 stay there
        co, si = math.cos(q_start[k]), math.sin(q_start[k])
        for lane in range(LANES):
            S[cos_row + k, lane] = co
            S[sin_row + k, lane] = si
    block_t = 0
    while True:
        if c_reset:
            _reset_lanes_at_c_reset_step(S, n, 2)
        _dep_step(S, n, tau, kappa, rho, h)
        _elbow(S, n, cos_row + 1, sin_row + 1, tmp)
        _forward_kinematics(S, cos_row, sin_row, fk, arm_chain)
        block_t += 1
        slot = (block_t - 1) % T  # lanes start at multiples of T, so this is (t - 1) % T for each
        for lane in range(LANES):
            w0, w1 = S[fk, lane], S[fk + 1, lane]
            e = math.sqrt(w0 * w0 + w1 * w1) - radius
            e = e * e
            S[window, lane] = max((S[window, lane] - ring[slot, lane]) + e, 0.0)
            ring[slot, lane] = e
            S[lane_t, lane] = S[lane_t, lane] + 1.0
        if slot == T - 1:  # the window is rows 0 … T-1, oldest first: re-sum it exactly
            for lane in range(LANES):
                S[window, lane] = ring[0, lane]
            for r in range(1, T):
                for lane in range(LANES):
                    S[window, lane] = S[window, lane] + ring[r, lane]
        for lane in range(LANES):
            step = S[lane_t, lane]
            s = S[window, lane]
            active = S[hit, lane] < 0.0 and step >= T and step <= steps
            b = S[best, lane]
            S[best, lane] = min(b, s) if active else b
            now = active and s < sum_hit
            S[hit, lane] = step if now else S[hit, lane]
            S[sum_at_hit, lane] = s if now else S[sum_at_hit, lane]
        if cycle_window > 0:
            _note_repeats(S, n, 2, cos_row + 1, block_t % cycle_window == 0)
        if slot == T - 1:  # refill only here, so that every lane's window starts at row 0
            before = next_k
            next_k, busy = _retire_and_refill(S, n, 2, C0s, next_k, hi, x0, steps, T,
                                              hit_out, best_out, mse_out, steps_out)
            if not busy:
                break
            if next_k > before:
                for lane in range(LANES):
                    if S[lane_t, lane] == 0.0:  # just loaded: an empty window, the start pose
                        for r in range(T):
                            ring[r, lane] = 0.0
                        S[cos_row + 1, lane] = math.cos(q_start[1])
                        S[sin_row + 1, lane] = math.sin(q_start[1])


@parallel_jit
def _circle_kernel(shape_n, C0s, x0, tau, kappa, rho, h, c_reset, steps, q_start,
                   arm_chain, radius, T, sum_hit, hit_out, best_out, mse_out, steps_out, queues, cycle_window):
    K = C0s.shape[0]
    for q in prange(queues):
        _circle_queue(shape_n, C0s, q * K // queues, (q + 1) * K // queues, x0, tau, kappa, rho, h, c_reset,
                      steps, q_start, arm_chain, radius, T, sum_hit, hit_out, best_out, mse_out, steps_out,
                      cycle_window)


# --------------------------------------------------------------------------- wrappers


def _largest_square_at_most(tol: float) -> float:
    """The largest double v with sqrt(v) <= tol (correctly rounded sqrt), or -1 if none."""
    if not tol >= 0.0:
        return -1.0
    if math.isinf(tol):
        return math.inf
    v = tol * tol
    while math.sqrt(v) > tol:
        v = math.nextafter(v, -math.inf)
    while v < math.inf and math.sqrt(math.nextafter(v, math.inf)) <= tol:
        v = math.nextafter(v, math.inf)
    return v


def _smallest_sum_reaching(tol: float, T: int) -> float:
    """The smallest double s >= 0 with s / T >= tol (rounded): "s / T < tol" is "s < this"."""
    if not tol > 0.0:
        return 0.0  # a mean square is never below 0 (nor below NaN)
    if math.isinf(tol):
        return math.inf
    s = tol * T
    while s / T >= tol:
        s = math.nextafter(s, -math.inf)
    while s / T < tol:
        s = math.nextafter(s, math.inf)
    return s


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


def reach_search(C0s, x0, tau, kappa, rho, h, c_reset, steps, centre, half,
                 joint_origin, joint_rot, joint_axis, joint_index, ee_offset, target, tol, *, cycles=True,
                 steps_out=None):
    """Roll out every candidate under the reach driver (eq 11) and test |p_t − target| <= tol.

    Args:
        C0s: (K, n, n) initial weights; x0: (n,) initial DEP input (zero initial velocities).
        tau [steps], kappa, rho, h, c_reset: DEP parameters (:class:`~dep_arm.params.DepParams`).
        steps: rollout length [steps].
        centre, half: (n,) [rad] joint range centres and half ranges: θ = centre + half · y.
        joint_origin … ee_offset: the kinematic chain (:class:`~dep_arm.kinematics.chain.KinematicChain`).
        target: (3,) [m]; tol: [m].
        cycles: finish a candidate once its DEP state repeats exactly (the results are the
            same either way; False simulates every step, for benchmarks and tests).
        steps_out: optional (K,) int64 array, set to the steps each candidate needed: its hit
            step, the step at which its state repeated an earlier one exactly, or ``steps``.

    Returns:
        hit_step: (K,) int64, the first t >= 1 with |p_t − target| <= tol, or -1.
        best: (K,) float64 [m], min |p_t − target| over t = 1 … hit_step (or … steps).
    """
    C0s, x0, tau, kappa, rho, h, steps = _common(C0s, x0, tau, kappa, rho, h, steps)
    n = x0.shape[0]
    centre = _array(centre).reshape(n)
    half = _array(half).reshape(n)
    chain = _chain_in_axis_frames(joint_origin, joint_rot, joint_axis, joint_index, ee_offset)
    target = _array(target).reshape(3)
    K = C0s.shape[0]
    hit = np.full(K, -1, dtype=np.int64)
    best = np.full(K, np.inf)
    steps_out = _steps_out(steps_out, K)
    if K and steps:
        _reach_kernel((0,) * n, C0s, x0, tau, kappa, rho, h, bool(c_reset), steps, centre, half,
                      chain, target, _largest_square_at_most(float(tol)), hit, best, steps_out, _queues(K),
                      CYCLE_WINDOW if cycles else 0)
    return hit, best


def _steps_out(steps_out, K):
    """The caller's steps_out array (checked and zeroed), or a scratch one."""
    if steps_out is None:
        return np.zeros(K, dtype=np.int64)
    if not (isinstance(steps_out, np.ndarray) and steps_out.shape == (K,) and steps_out.dtype == np.int64):
        raise ParameterError("steps_out", getattr(steps_out, "shape", steps_out), f"must be an int64 array of shape ({K},)")
    steps_out[:] = 0
    return steps_out


def _queues(K: int) -> int:
    """How many lane queues to split K candidates into: at least a block's worth each, and
    enough for every thread; fewer, longer queues keep more lanes busy (see the module docstring)."""
    threads = numba.get_num_threads()
    return max(1, min(threads * QUEUES_PER_THREAD, -(-K // LANES)))


def circle_search(C0s, x0, tau, kappa, rho, h, c_reset, steps, q_start, omega,
                  joint_origin, joint_rot, joint_axis, joint_index, ee_offset,
                  axis_origin, axis_dir, radius, tol, *, cycles=True, steps_out=None):
    """Roll out every candidate under the circle driver (eq 12) and test the windowed MSE.

    Args:
        C0s, x0, tau … steps: as :func:`reach_search`; n >= 2.
        q_start: (n,) [rad] start pose; omega: [rad/step] > 0; T = ceil(2π/omega) [steps].
        joint_origin … ee_offset: the kinematic chain.
        axis_origin, axis_dir: (3,) [m], (3,) unit: the first joint's axis; radius [m]; tol [m²].
        cycles, steps_out: as :func:`reach_search`.

    Returns:
        hit_step: (K,) int64, the first t >= T with mse_t < tol, or -1.
        best: (K,) float64 [m²], min mse_t over t = T … hit_step (or … steps); inf if steps < T.
        mse_at_hit: (K,) float64 [m²], mse at hit_step, inf where there is none.
    """
    C0s, x0, tau, kappa, rho, h, steps = _common(C0s, x0, tau, kappa, rho, h, steps)
    n = x0.shape[0]
    if n < 2:
        raise ParameterError("n", n, "the circle driver needs at least 2 joints")
    omega = float(omega)
    if not (math.isfinite(omega) and omega > 0):
        raise ParameterError("omega", omega, "must be a finite angular speed > 0 [rad/step]")
    T = math.ceil(2 * math.pi / omega)
    q_start = _array(q_start).reshape(n)
    joint_index, G, B, w_tip, turn_only = _chain_in_axis_frames(joint_origin, joint_rot, joint_axis,
                                                                 joint_index, ee_offset)
    axis_origin = _array(axis_origin).reshape(3)
    axis_dir = _array(axis_dir).reshape(3)
    first_axis = G[0][:, 2]  # the first joint's axis in the base frame; its origin is B[0]
    if not (np.allclose(axis_dir, first_axis, rtol=0, atol=1e-12)
            and np.linalg.norm(np.cross(axis_origin - B[0], first_axis)) <= 1e-12):
        raise ParameterError("axis", (axis_origin.tolist(), axis_dir.tolist()),
                             f"must be the first joint's axis (through {B[0].tolist()} along "
                             f"{first_axis.tolist()}): the circle is traced about it")
    arm_chain = (joint_index[1:].copy(), G[1:].copy(), B[1:].copy(), w_tip, turn_only[1:].copy())
    K = C0s.shape[0]
    hit = np.full(K, -1, dtype=np.int64)
    best = np.full(K, np.inf)
    mse = np.full(K, np.inf)
    steps_out = _steps_out(steps_out, K)
    if K and steps >= T:  # fewer steps than one rotation: no window, no score
        _circle_kernel((0,) * n, C0s, x0, tau, kappa, rho, h, bool(c_reset), steps, q_start,
                       arm_chain, float(radius), T, _smallest_sum_reaching(float(tol), T),
                       hit, best, mse, steps_out, _queues(K), CYCLE_WINDOW if cycles else 0)
    return hit, best, mse
