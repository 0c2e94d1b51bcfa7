"""The fast coverage kernel: the SIMD engine's reach rollouts, cells marked lane by lane.

Same arguments and results as :func:`dep_arm.engine.scalar_coverage.coverage_kernel` (the scalar
kernel), and the same contract: cell (i, j) (i, j = −N … N) is reached at step t ≥ 1 when
|ee_t − centre(i, j)| ≤ tol; per cell, the first candidate (lowest index) to reach it and its
first step, and the fastest (fewest steps, ties to the lower index). The centre is computed
with the float operations of :meth:`CoverageMap.centre`, ``(o + (i·res)·e_u) + (j·res)·e_v``
per coordinate, and the test as the reach kernels do it (|d|² against the largest square whose
root is <= tol, as :func:`dep_arm.engine.simd.reach_search`).

How. Candidates go through lane queues as in the SIMD search engine's reach kernel, stepped by
its own helpers (``_start_queue``, ``_dep_step``, ``_reach_angles``, ``_forward_kinematics``), and
a candidate is finished once its DEP state repeats exactly (``_note_repeats``): from then on it
only revisits cells it has recorded, and recording a cell again changes nothing (below).
``cycles=False`` simulates every step; the maps are the same (tested). The steps:
DEP bit-identical to the reference and to the scalar kernels; FK rounds a few ulps differently
from Rodrigues' formula (``chain_position``), so a cell whose centre some ee lies within a few
ulps of tol from could differ from the scalar kernel's (none does in the tests). Per step,
after FK (lanes that are idle, repeated or past ``steps`` take the dummy cell):

1. a lane loop (vectorised) projects the ee on the map plane, u = ((ee − o)·e_u)/res and v
   likewise (fused and multiplied by 1/res: u, v only *select* cells), and takes the nearest
   cell (i, j) = (floor(u + ½), floor(v + ½)), clamped to the map. With r = tol/res and
   R = max(0, ⌈r − ½⌉), every cell within tol lies in the (2R+1)² stencil around (i, j)
   unless the lane is an *edge lane*, |u − i| or |v − j| >= R + 1 − r − ε (ε = 1e-6 cells; for
   the default tol = res/2, R = 0 and that is an ee within ε of a cell border, or off the
   map: ~1e-6 of the lane-steps). Edge lanes get a scalar search of every cell with
   |u − i|, |v − j| <= r + ε, as the scalar kernel does it. That is exact: a cell within tol
   has |u − i| <= r + O(1e-13) (the in-plane part of the distance; rounding of u, v and the
   centres), and extra candidates only cost a test.
2. R = 0 (tol <= res/2): only the nearest cell can be within tol. A lane skips it if
   it recorded that cell at one of its last HISTORY steps (recording it again would change
   nothing): DEP mostly settles on limit cycles of period 2 or 4 whose ee jumps ~0.1 m per
   step, so ~94 % of the lane-steps stop here. The others (a bit mask of lanes, walked with
   ``tzcnt``) get the exact test and the updates in scalar code.
3. R >= 1: per stencil offset, a lane loop does the exact test of that cell, and the lanes
   that pass (a bit mask) get the updates.

Several tolerances tol_0 < … < tol_{T−1} share one pass of rollouts: the hit sets are nested
(within tol_a implies within every larger one), so a lane's *level* at a cell, the number of
tolerances it is within, says which maps it updates (the last ``level`` ones). The R = 0 test
of step 2 is done in the lane loop (|d|² of the nearest cell against each tolerance's square),
and a history entry holds the level the cell was recorded at: a revisit at no higher level is
skipped. R is that of the largest tolerance.

Updates, per worker, order-independent: first: ``k < first_cand`` → (k, t) (a lane's steps
run forward, so its first record of a cell is at its first step there); fastest:
(t, k) < (fast_step, fast_cand) lexicographically; kept (``keep`` = K > 0): the K smallest
(first step of k, k) over the candidates k, a sorted list per cell into which (t, k) goes when
it beats the list's last entry and k is not in it yet (a candidate evicted once can never come
back: the last entry only improves, and k's later steps are larger). Re-applying an update changes nothing
(what lets step 2 skip, edge lanes be re-done in full, and repeated candidates stop). Worker w
takes candidates w, w + workers, … (chaotic and periodic candidates cluster in the grid: with
contiguous halves, one had 28× the other's lanes to test) and the workers merge by the same
rules.

Cost (default map: 4096 candidates × 20,000 steps, 0.02 m cells; 2-core Zen 2, idle):
0.152 s, against 0.148 s for the engine's reach search on the same rollouts and 9.0 s for the
scalar coverage kernel (``bench/bench_coverage.py``); 0.785 s before repeats were detected.
"""

from __future__ import annotations

import math

import numpy as np
from llvmlite import ir
from numba import types
from numba.extending import intrinsic

from dep_arm.numerics.jit import jit, parallel_jit, prange
from dep_arm.errors import ParameterError
from dep_arm.numerics.fastmath import fma
from dep_arm.engine.arguments import chain_arrays, dep_constants, joint_arrays
from dep_arm.engine.simd.inputs import _array
from dep_arm.engine.simd.kinematics import _chain_in_axis_frames
from dep_arm.engine.simd.lanes import (
    CYCLE_WINDOW,
    LANES,
    REFILL_CHECK,
    _layout,
    _load_lane,
    _note_repeats,
    _queue_layout,
    _start_queue,
)
from dep_arm.engine.simd.reach import _largest_square_at_most, _step_to_pose

NEVER = np.iinfo(np.int64).max
#: Margin [cells] of the stencil's cell selection against rounding in u, v and the centres
#: (those are ~1e-13 cells); lanes within it of a stencil border take the scalar path.
SELECT_MARGIN = 1e-6
#: Steps of a lane's recorded cells kept to skip its revisits (R = 0): limit cycles of period
#: 2 and 4 are the common ones (lane-steps left to test, keeping 1, 2, 4, 8 steps: 91 %, 20 %,
#: 3.7 %, 3.4 %; a sample of 256 candidates of the default map).
HISTORY = 4
#: Tolerances one pass of rollouts maps (more are mapped in further passes).
MAX_TOLERANCES = 4
#: Rows of a block's state after the engine's queue rows: i, j, the nearest cell, a stencil
#: cell, the nearest cell's level, the history's cells and their levels.
EXTRA_ROWS = 5 + 2 * HISTORY

# Columns of the per-worker record rec[cell, :].
FIRST_CAND, FIRST_STEP, FAST_STEP, FAST_CAND = 0, 1, 2, 3


@intrinsic
def _cttz(typingctx, x):
    """The number of trailing zero bits of x != 0 (``llvm.cttz.i64``: ``tzcnt``)."""
    if x == types.int64:

        def codegen(context, builder, signature, args):
            return builder.cttz(args[0], ir.Constant(ir.IntType(1), 1))

        return types.int64(types.int64), codegen
    return None


@jit(forceinline=True, cache=False)
def _lanes_not(S, row, value, count):
    """Bit mask of the lanes < count with S[row, lane] != value (an integer OR-reduction)."""
    m = np.int64(0)
    for lane in range(LANES):
        m |= (np.int64(1) << lane) if S[row, lane] != value else np.int64(0)
    if count < LANES:
        m &= (np.int64(1) << count) - 1
    return m


@jit(forceinline=True, cache=False)
def _record(rec, kept_c, kept_s, t, c, k, step):
    """First/fastest/kept updates of cell c of tolerance t by candidate k at ``step`` (see the
    module docstring)."""
    if k < rec[t, c, FIRST_CAND]:
        rec[t, c, FIRST_CAND] = k
        rec[t, c, FIRST_STEP] = step
    if step <= rec[t, c, FAST_STEP]:
        if step < rec[t, c, FAST_STEP] or k < rec[t, c, FAST_CAND]:
            rec[t, c, FAST_STEP] = step
            rec[t, c, FAST_CAND] = k
    K = kept_c.shape[2]
    if K == 0:
        return
    last_s, last_c = kept_s[t, c, K - 1], kept_c[t, c, K - 1]
    if step > last_s or (step == last_s and k >= last_c):
        return
    for q in range(K):
        if kept_c[t, c, q] == k:
            return
    q = K - 1
    while q > 0 and (kept_s[t, c, q - 1] > step or (kept_s[t, c, q - 1] == step and kept_c[t, c, q - 1] > k)):
        kept_s[t, c, q] = kept_s[t, c, q - 1]
        kept_c[t, c, q] = kept_c[t, c, q - 1]
        q -= 1
    kept_s[t, c, q] = step
    kept_c[t, c, q] = k


@jit(forceinline=True, cache=False)
def _record_levels(rec, kept_c, kept_s, c, k, step, d2, d2_hits):
    """:func:`_record` for every tolerance whose square |d|² = d2 is within."""
    for t in range(d2_hits.shape[0]):
        if d2 <= d2_hits[t]:
            _record(rec, kept_c, kept_s, t, c, k, step)


@jit(forceinline=True, cache=False)
def _all_cells(rec, kept_c, kept_s, k, step, p0, p1, p2, o0, o1, o2, eu0, eu1, eu2, ev0, ev1, ev2,
               res, inv_res, N, r_sel, d2_hits):
    """Every cell within a tolerance of (p0, p1, p2), by a scalar loop over its candidate range."""
    side = 2 * N + 1
    d0, d1, d2 = p0 - o0, p1 - o1, p2 - o2
    u = ((d0 * eu0 + d1 * eu1) + d2 * eu2) * inv_res
    v = ((d0 * ev0 + d1 * ev1) + d2 * ev2) * inv_res
    for i in range(max(-N, math.ceil(u - r_sel)), min(N, math.floor(u + r_sel)) + 1):
        si = i * res
        for j in range(max(-N, math.ceil(v - r_sel)), min(N, math.floor(v + r_sel)) + 1):
            sj = j * res
            dx = p0 - ((o0 + si * eu0) + sj * ev0)
            dy = p1 - ((o1 + si * eu1) + sj * ev1)
            dz = p2 - ((o2 + si * eu2) + sj * ev2)
            _record_levels(rec, kept_c, kept_s, (i + N) * side + (j + N), k, step, (dx * dx + dy * dy) + dz * dz,
                           d2_hits)


@jit(forceinline=True, cache=False)
def _d2(p0, p1, p2, i, j, o0, o1, o2, eu0, eu1, eu2, ev0, ev1, ev2, res):
    """|ee − centre(i, j)|² (i, j floats with integer values), tested against a tolerance's largest
    square as the reach kernels test it."""
    si, sj = i * res, j * res
    dx = p0 - ((o0 + si * eu0) + sj * ev0)
    dy = p1 - ((o1 + si * eu1) + sj * ev1)
    dz = p2 - ((o2 + si * eu2) + sj * ev2)
    return (dx * dx + dy * dy) + dz * dz


@jit(forceinline=True, cache=False)
def _level(d2, h0, h1, h2, h3):
    """How many of the (ascending, padded) squares h0 … h3 d2 is within: the tolerances it is
    within are the last ``level`` ones. Four fixed compares keep the lane loops vectorised (a
    loop over the tolerances there made a one-tolerance map 1.33× slower)."""
    return (((1.0 if d2 <= h0 else 0.0) + (1.0 if d2 <= h1 else 0.0)) + (1.0 if d2 <= h2 else 0.0)
            + (1.0 if d2 <= h3 else 0.0))


@jit
def _coverage_queue(shape_n, C0s, order, lo, hi, x0, tau, kappa, rho, h, c_reset, steps, centre, half,
                    chain, origin, e_u, e_v, res, inv_res, N, R, lim, r_sel, d2_hits, rec, kept_c, kept_s,
                    cycle_window):
    # shape_n: a tuple of n zeros, so that n (and every row index below) is a compile-time
    # constant, as in the engine's blocks. Candidates order[lo:hi] go through the lanes as in
    # the engine's reach queues: a lane whose state repeats can only revisit recorded cells.
    n = len(shape_n)
    fk = _layout(n).fk
    queue = _queue_layout(n, 0)
    lane_t, cand, cycled, rows = queue.lane_t, queue.cand, queue.cycled, queue.count
    iu_row, jv_row, cell_row, tested, level_row = rows, rows + 1, rows + 2, rows + 3, rows + 4
    hist, hist_level = rows + 5, rows + 5 + HISTORY
    S = np.empty((rows + EXTRA_ROWS, LANES))
    next_k = _start_queue(S, n, 0, C0s, lo, hi, x0)
    for r in range(hist, hist + HISTORY):
        for lane in range(LANES):
            S[r, lane] = -1.0
    side = 2 * N + 1
    dummy = float(side * side)  # rec's last row: the cell of lanes with nothing to record
    fN, fside = float(N), float(side)
    offset = fN * fside + fN  # cell (i, j) is row (i + N)·side + (j + N) of rec
    o0, o1, o2 = origin[0], origin[1], origin[2]
    eu0, eu1, eu2 = e_u[0], e_u[1], e_u[2]
    ev0, ev1, ev2 = e_v[0], e_v[1], e_v[2]
    padded = np.full(MAX_TOLERANCES, -1.0)  # -1 before the squares: never within
    padded[MAX_TOLERANCES - d2_hits.shape[0]:] = d2_hits
    h0, h1, h2, h3 = padded[0], padded[1], padded[2], padded[3]
    block_t = 0
    while True:
        _step_to_pose(S, n, c_reset, tau, kappa, rho, h, centre, half, chain)
        # The nearest cell (i, j) of every lane, clamped to the map (the map's other cells are
        # then farther still), and its level; edge lanes (cell −2) may have cells outside the
        # stencil. Lanes with nothing more to record (idle, repeated, or past ``steps``) get the
        # dummy cell.
        for lane in range(LANES):
            step = S[lane_t, lane] + 1.0
            S[lane_t, lane] = step
            p0, p1, p2 = S[fk, lane], S[fk + 1, lane], S[fk + 2, lane]
            q0, q1, q2 = p0 - o0, p1 - o1, p2 - o2
            u = fma(q2, eu2, fma(q1, eu1, q0 * eu0)) * inv_res
            v = fma(q2, ev2, fma(q1, ev1, q0 * ev0)) * inv_res
            i = min(max(np.floor(u + 0.5), -fN), fN)
            j = min(max(np.floor(v + 0.5), -fN), fN)
            S[iu_row, lane] = i
            S[jv_row, lane] = j
            edge = (abs(u - i) >= lim) | (abs(v - j) >= lim)
            cell = fma(i, fside, j) + offset
            live = S[cand, lane] >= 0.0 and S[cycled, lane] == 0.0 and step <= steps
            S[cell_row, lane] = (-2.0 if edge else cell) if live else dummy
            level = _level(_d2(p0, p1, p2, i, j, o0, o1, o2, eu0, eu1, eu2, ev0, ev1, ev2, res), h0, h1, h2, h3)
            S[level_row, lane] = level if (live and not edge) else 0.0
        if R == 0:
            _nearest_cell(S, iu_row, jv_row, cell_row, level_row, hist, hist_level, dummy, rec, kept_c, kept_s,
                          order, cand, lane_t, fk, o0, o1, o2, eu0, eu1, eu2, ev0, ev1, ev2, res, inv_res, N,
                          r_sel, d2_hits)
        else:
            _stencil(S, iu_row, jv_row, cell_row, tested, level_row, dummy, rec, kept_c, kept_s, order, cand,
                     lane_t, fk, o0, o1, o2, eu0, eu1, eu2, ev0, ev1, ev2, res, inv_res, N, R, r_sel, d2_hits,
                     h0, h1, h2, h3)
        block_t += 1
        if cycle_window > 0:
            _note_repeats(S, n, 0, 0, 0, block_t % cycle_window == 0)
        if block_t % REFILL_CHECK == 0:
            busy = False
            for lane in range(LANES):
                if S[cand, lane] < 0.0:
                    continue
                if S[cycled, lane] == 0.0 and S[lane_t, lane] < steps:
                    busy = True
                elif next_k < hi:
                    _load_lane(S, n, 0, lane, C0s, next_k, x0)
                    for r in range(hist, hist + HISTORY):
                        S[r, lane] = -1.0
                    next_k += 1
                    busy = True
                else:
                    S[cand, lane] = -1.0
            if not busy:
                break


@jit(forceinline=True, cache=False)
def _nearest_cell(S, iu_row, jv_row, cell_row, level_row, hist, hist_level, dummy, rec, kept_c, kept_s, order,
                  cand, lane_t, fk, o0, o1, o2, eu0, eu1, eu2, ev0, ev1, ev2, res, inv_res, N, r_sel, d2_hits):
    """R = 0: the nearest cell (row cell_row: its index, −2 for edge lanes) or nothing.

    Rows hist … hist + HISTORY − 1 hold, per lane and newest first, the cell it had at each of
    its last HISTORY steps if it recorded it there, else −1, and rows hist_level … the level it
    recorded it at: a cell among them at a level no lower than the lane's now needs nothing.
    The others get the updates of their level's tolerances, edge lanes the scalar search.
    """
    T = d2_hits.shape[0]
    for lane in range(LANES):
        cell = S[cell_row, lane]
        level = S[level_row, lane]
        h1, h2, h3, h4 = S[hist, lane], S[hist + 1, lane], S[hist + 2, lane], S[hist + 3, lane]
        l1, l2, l3, l4 = (S[hist_level, lane], S[hist_level + 1, lane], S[hist_level + 2, lane],
                          S[hist_level + 3, lane])
        seen = (((cell == h1) & (level <= l1)) | ((cell == h2) & (level <= l2)) | ((cell == h3) & (level <= l3))
                | ((cell == h4) & (level <= l4)))
        S[hist + 3, lane], S[hist_level + 3, lane] = h3, l3
        S[hist + 2, lane], S[hist_level + 2, lane] = h2, l2
        S[hist + 1, lane], S[hist_level + 1, lane] = h1, l1
        # A cell within some tolerance is recorded at this level now, or was already.
        S[hist, lane] = cell if level > 0.0 else -1.0
        S[hist_level, lane] = level
        S[cell_row, lane] = cell if ((level > 0.0) & (seen ^ True)) | (cell == -2.0) else dummy
    todo = _lanes_not(S, cell_row, dummy, LANES)
    while todo != 0:
        lane = _cttz(todo)
        todo &= todo - 1
        c = S[cell_row, lane]
        k = order[np.int64(S[cand, lane])]
        step = np.int64(S[lane_t, lane])
        if c >= 0.0:
            for t in range(T - np.int64(S[level_row, lane]), T):
                _record(rec, kept_c, kept_s, t, np.int64(c), k, step)
        else:
            _all_cells(rec, kept_c, kept_s, k, step, S[fk, lane], S[fk + 1, lane], S[fk + 2, lane], o0, o1, o2,
                       eu0, eu1, eu2, ev0, ev1, ev2, res, inv_res, N, r_sel, d2_hits)


@jit(forceinline=True, cache=False)
def _stencil(S, iu_row, jv_row, cell_row, tested, level_row, dummy, rec, kept_c, kept_s, order, cand, lane_t, fk,
             o0, o1, o2, eu0, eu1, eu2, ev0, ev1, ev2, res, inv_res, N, R, r_sel, d2_hits, h0, h1, h2, h3):
    """R >= 1 (largest tol > res/2): the exact test of the (2R+1)² cells around the nearest one,
    in lane loops, and the updates in scalar code; edge lanes (cell −2) get the scalar search."""
    T = d2_hits.shape[0]
    fN = float(N)
    fside = float(2 * N + 1)
    offset = fN * fside + fN
    for lane in range(LANES):
        if S[cell_row, lane] == -2.0:
            _all_cells(rec, kept_c, kept_s, order[np.int64(S[cand, lane])], np.int64(S[lane_t, lane]), S[fk, lane],
                       S[fk + 1, lane], S[fk + 2, lane], o0, o1, o2, eu0, eu1, eu2, ev0, ev1, ev2, res, inv_res, N,
                       r_sel, d2_hits)
    for di in range(-R, R + 1):
        for dj in range(-R, R + 1):
            for lane in range(LANES):
                i, j = S[iu_row, lane] + di, S[jv_row, lane] + dj
                level = _level(_d2(S[fk, lane], S[fk + 1, lane], S[fk + 2, lane], i, j, o0, o1, o2,
                                   eu0, eu1, eu2, ev0, ev1, ev2, res), h0, h1, h2, h3)
                hit = (level > 0.0) & (abs(i) <= fN) & (abs(j) <= fN)
                S[tested, lane] = fma(i, fside, j) + offset if (hit and S[cell_row, lane] >= 0.0
                                                                and S[cell_row, lane] != dummy) else dummy
                S[level_row, lane] = level
            todo = _lanes_not(S, tested, dummy, LANES)
            while todo != 0:
                lane = _cttz(todo)
                todo &= todo - 1
                for t in range(T - np.int64(S[level_row, lane]), T):
                    _record(rec, kept_c, kept_s, t, np.int64(S[tested, lane]), order[np.int64(S[cand, lane])],
                            np.int64(S[lane_t, lane]))


@parallel_jit
def _coverage_kernel(shape_n, C0s, order, x0, tau, kappa, rho, h, c_reset, steps, centre, half,
                     chain, origin, e_u, e_v, res, inv_res, N, R, lim, r_sel, d2_hits,
                     workers, cycle_window, keep):
    K = C0s.shape[0]
    T = d2_hits.shape[0]
    side = 2 * N + 1
    cells = side * side
    rec = np.empty((workers, T, cells + 1, 4), dtype=np.int64)
    kept_c = np.empty((workers, T, cells + 1, keep), dtype=np.int64)
    kept_s = np.empty((workers, T, cells + 1, keep), dtype=np.int64)
    for w in prange(workers):
        rec[w] = NEVER
        kept_c[w] = NEVER
        kept_s[w] = NEVER
        _coverage_queue(shape_n, C0s, order, w * K // workers, (w + 1) * K // workers, x0, tau, kappa, rho, h,
                        c_reset, steps, centre, half, chain, origin, e_u, e_v, res, inv_res, N, R, lim,
                        r_sel, d2_hits, rec[w], kept_c[w], kept_s[w], cycle_window)
    first_cand = np.full((T, side, side), -1, dtype=np.int64)
    first_step = np.full((T, side, side), NEVER, dtype=np.int64)
    fast_cand = np.full((T, side, side), -1, dtype=np.int64)
    fast_step = np.full((T, side, side), NEVER, dtype=np.int64)
    for t in range(T):
        for a in range(side):
            for b in range(side):
                c = a * side + b
                fc, fs, ss, sc = NEVER, NEVER, NEVER, NEVER
                for w in range(workers):
                    if rec[w, t, c, FIRST_CAND] < fc:
                        fc, fs = rec[w, t, c, FIRST_CAND], rec[w, t, c, FIRST_STEP]
                    s, k = rec[w, t, c, FAST_STEP], rec[w, t, c, FAST_CAND]
                    if s < ss or (s == ss and k < sc):
                        ss, sc = s, k
                if fc != NEVER:
                    first_cand[t, a, b], first_step[t, a, b] = fc, fs
                if ss != NEVER:
                    fast_cand[t, a, b], fast_step[t, a, b] = sc, ss
    return first_cand, first_step, fast_cand, fast_step, kept_c[:, :, :cells], kept_s[:, :, :cells]


def merge_kept(kept_c, kept_s, keep: int, side: int):
    """Lists of (step, candidate) pairs (…, M) per tolerance and cell, from several workers or
    chunks, stacked on the first axis as (W, T, cells, M) → the ``keep`` smallest per cell,
    (T, side, side, keep) each; NEVER / -1 where a list is shorter."""
    W, T, cells, M = kept_c.shape
    c = np.moveaxis(kept_c, 0, 2).reshape(T, cells, W * M)
    s = np.moveaxis(kept_s, 0, 2).reshape(T, cells, W * M)
    order = np.lexsort((c, s), axis=-1)[..., :keep]
    c, s = np.take_along_axis(c, order, -1), np.take_along_axis(s, order, -1)
    c = np.where(s == NEVER, -1, c)
    return c.reshape(T, side, side, keep), s.reshape(T, side, side, keep)


def coverage_kernel_multi(C0s, x0, dep, steps, joints, chain, origin, e_u, e_v, resolution, half_cells, tols,
                          workers, *, keep=0, cycles=True):
    """Every tolerance of ``tols`` in one pass of rollouts: as :func:`coverage_kernel`, each map
    with a leading axis of len(tols) in the order given, (T, side, side), and with ``keep`` = K
    > 0 also kept_candidate, kept_step (T, side, side, K): the K fewest-step candidates reaching
    the cell (each at its first step there; ties to the lower index), -1 / NEVER past the end."""
    tau, kappa, rho, h, c_reset = dep_constants(dep)
    centre, half = joint_arrays(joints)
    joint_origin, joint_rot, joint_axis, joint_index, ee_offset = chain_arrays(chain)
    C0s = _array(C0s)
    x0 = _array(x0)
    if x0.ndim != 1 or C0s.ndim != 3 or C0s.shape[1:] != (x0.shape[0], x0.shape[0]):
        raise ParameterError("C0s", C0s.shape, f"must have shape (K, n, n) with n = len(x0) = {x0.shape}")
    n = x0.shape[0]
    N = int(half_cells)
    steps = int(steps)
    if steps < 0:
        raise ParameterError("steps", steps, "must be >= 0")
    if isinstance(keep, bool) or not isinstance(keep, (int, np.integer)) or keep < 0:
        raise ParameterError("keep", keep, "must be a whole number of candidates ≥ 0 (0: first and fastest only)")
    keep = int(keep)
    res = float(resolution)
    tols = np.array([float(t) for t in np.atleast_1d(tols)])
    if not (math.isfinite(res) and res > 0):
        raise ParameterError("resolution", res, "must be a finite length > 0 [m]")
    if tols.size == 0 or len(set(tols.tolist())) != tols.size:
        raise ParameterError("tols", tols.tolist(), "must be one or more distinct tolerances [m]")
    side = 2 * N + 1
    T = tols.size
    K = C0s.shape[0]
    valid = tols >= 0.0  # a NaN or negative tolerance reaches nothing
    if K == 0 or steps == 0 or not valid.any():
        empty = np.full((T, side, side), -1, dtype=np.int64)
        never = np.full((T, side, side), NEVER, dtype=np.int64)
        return (empty, never, empty.copy(), never.copy(), np.full((T, side, side, keep), -1, dtype=np.int64),
                np.full((T, side, side, keep), NEVER, dtype=np.int64))
    if T > MAX_TOLERANCES:  # one pass per MAX_TOLERANCES tolerances
        passes = [coverage_kernel_multi(C0s, x0, dep, steps, joints, chain, origin, e_u, e_v, resolution, half_cells,
                                        tols[lo:lo + MAX_TOLERANCES], workers, keep=keep, cycles=cycles)
                  for lo in range(0, T, MAX_TOLERANCES)]
        return tuple(np.concatenate([p[m] for p in passes]) for m in range(6))
    chain = _chain_in_axis_frames(joint_origin, joint_rot, joint_axis, joint_index, ee_offset)
    # The kernel takes the tolerances ascending (nested hit sets); the maps come back in the order given.
    rank = np.argsort(np.where(valid, tols, -1.0), kind="stable")
    d2_hits = np.array([_largest_square_at_most(float(t)) if ok else -1.0 for t, ok in zip(tols[rank], valid[rank])])
    r = float(tols[valid].max()) / res
    R = max(0, math.ceil(r - 0.5))
    lim = R + 1 - r - SELECT_MARGIN
    workers = max(1, min(int(workers), (K + LANES - 1) // LANES))
    # Worker w's queue is candidates w, w + workers, …: periodic and chaotic candidates cluster
    # in the grid, so contiguous halves gave one worker 28× the other's lanes to test.
    order = np.concatenate([np.arange(w, K, workers) for w in range(workers)])
    fc, fs, qc, qs, kc, ks = _coverage_kernel(
        (0,) * n, np.ascontiguousarray(C0s[order]), order, x0, float(tau), float(kappa), float(rho), float(h),
        bool(c_reset), steps, _array(centre).reshape(n), _array(half).reshape(n), chain,
        _array(origin).reshape(3), _array(e_u).reshape(3), _array(e_v).reshape(3), res, 1.0 / res, N, R,
        float(lim), r + SELECT_MARGIN, d2_hits, workers, CYCLE_WINDOW if cycles else 0, keep)
    back = np.argsort(rank)
    kc, ks = merge_kept(kc, ks, keep, side)
    return fc[back], fs[back], qc[back], qs[back], kc[back], ks[back]


def coverage_kernel(C0s, x0, dep, steps, joints, chain, origin, e_u, e_v, resolution, half_cells, tol, workers, *,
                    cycles=True):
    """As :func:`dep_arm.engine.scalar_coverage.coverage_kernel`: per cell of the (2N+1)² map
    (N = ``half_cells``), first_candidate, first_step, fastest_candidate, fastest_step
    (0-based candidates; -1 / NEVER where nothing reaches the cell). ``cycles=False``
    simulates every step of every candidate (the same maps; for tests and benchmarks)."""
    maps = coverage_kernel_multi(C0s, x0, dep, steps, joints, chain, origin, e_u, e_v, resolution, half_cells,
                                 [tol], workers, cycles=cycles)
    return tuple(m[0] for m in maps[:4])
