"""A block's lanes: the state layout ``S[row, lane]`` and the lane queues.

Every kernel keeps a block's state in one float64 array ``S[row, lane]`` whose rows are
compile-time constants (see the package docstring), and feeds its lanes from a queue of
candidates: a lane finishes at its hit, after ``steps``, or once its DEP state repeats an
earlier one exactly; then it is written out and given the next candidate.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numba
import numpy as np

from dep_arm.numerics.jit import jit
from dep_arm.dep import C_RESET_STEP
from dep_arm.errors import ParameterError

#: Candidates per block: 16 AVX2 vectors of 4 doubles. A compile-time constant, so that the
#: rows of a block's state are a constant stride apart and LLVM can prove they never overlap.
#: (Every step simulated, on the 2-core Zen 2: 32 lanes 13 % slower, 128 about 1 % faster.)
LANES = 64
#: Steps between the checks that write out finished candidates and refill their lanes.
REFILL_CHECK = 16
#: Steps between the snapshots of every lane's state that later states are compared with;
#: a cycle of the DEP state up to this period is noticed within two windows of entering it.
CYCLE_WINDOW = 256
#: Lane queues per thread (the candidates are split into contiguous queues).
QUEUES_PER_THREAD = 1



class StateRows(NamedTuple):
    """Row indices of a block's state ``S[row, lane]`` (:func:`_layout`); each names its first row."""

    x_prev: int  # x^{t-1}, n rows
    x: int  # x^t, n rows
    x_next: int  # x^{t+1}, n rows
    pre: int  # pre-activations (Ĉ x)_i + h, n rows
    cos_row: int  # cos θ_k, n rows
    sin_row: int  # sin θ_k, n rows
    c: int  # C_ij in row c + i n + j
    acc: int  # ‖C‖²
    den: int  # ‖C‖ + rho
    fk: int  # 3 rows: the FK vector, finally the end-effector position [m]
    best: int  # min |d|² (reach) or min window sum (circle)
    hit: int  # hit step, -1 before the hit (a float: exact, and in the same array)
    window: int  # circle: the window sum
    sum_at_hit: int  # circle: the window sum at the hit
    tmp: int  # 8 scratch rows: the elbow's sums
    scr: int  # 5 rows: intermediate results between the stages of sin/cos and tanh
    count: int  # rows in all


class QueueRows(NamedTuple):
    """Rows of a lane queue's bookkeeping after the state's (:func:`_queue_layout`)."""

    tort: int  # the state rows at the last snapshot (NaN: none yet)
    tort_t: int  # the lane's step at that snapshot
    lane_t: int  # steps the lane's candidate has made
    cand: int  # the lane's candidate (an index into C0s), -1 once the queue is empty
    cycled: int  # the step at which the lane's state repeated the snapshot exactly, or 0
    finish: int  # circle: the step after which the repeat can show nothing new
    count: int  # rows in all (state and queue)


@jit(forceinline=True, cache=False)
def _layout(n):
    """Row indices of a block's state ``S[row, lane]`` for n neurons (:class:`StateRows`)."""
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
    return StateRows(xp, x, xn, pre, cos_row, sin_row, c, acc, den, fk, best, hit, window, sum_at_hit, tmp, scr, rows)


@jit(forceinline=True, cache=False)
def _queue_layout(n, held):
    """Rows of a lane queue after :func:`_layout`'s: the lanes' bookkeeping.

    A lane's state is x_prev, x, x_next (rows 0 … 3n-1), C, and ``held`` more rows that carry
    over from step to step (the circle's held elbow: cos and sin of θ_1).
    """
    first = _layout(n).count
    tort = first  # the state rows at the last snapshot (NaN: none yet)
    tort_t = tort + 3 * n + n * n + held  # the lane's step at that snapshot
    lane_t = tort_t + 1  # steps the lane's candidate has made
    cand = lane_t + 1  # the lane's candidate (an index into C0s), -1 once the queue is empty
    cycled = cand + 1  # the step at which the lane's state repeated the snapshot exactly, or 0
    finish = cycled + 1  # circle: the step after which the repeat can show nothing new
    rows = finish + 1
    return QueueRows(tort, tort_t, lane_t, cand, cycled, finish, rows)


@jit(forceinline=True, cache=False)
def _load_lane(S, n, held, lane, C0s, k, x0):
    """Lane ``lane`` starts candidate k from the initial state (x0, x0, x0, C0s[k]) at t = 0."""
    rows = _layout(n)
    xp, x, xn, c = rows.x_prev, rows.x, rows.x_next, rows.c
    best, hit, window, sum_at_hit = rows.best, rows.hit, rows.window, rows.sum_at_hit
    queue = _queue_layout(n, held)
    tort, tort_t, lane_t = queue.tort, queue.tort_t, queue.lane_t
    cand, cycled, finish = queue.cand, queue.cycled, queue.finish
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
def _start_queue(S, n, held, C0s, lo, hi, x0):
    """Load lanes with candidates lo, lo + 1, …; lanes beyond hi repeat the last one, idle."""
    cand = _queue_layout(n, held).cand
    for lane in range(LANES):
        _load_lane(S, n, held, lane, C0s, min(lo + lane, hi - 1), x0)
        if lo + lane >= hi:
            S[cand, lane] = -1.0
    return min(lo + LANES, hi)


@jit(forceinline=True, cache=False)
def _reset_lanes_at_c_reset_step(S, n, held):
    """The C-reset variant: C = 0 in the lanes about to make step t = C_RESET_STEP → + 1."""
    c = _layout(n).c
    lane_t = _queue_layout(n, held).lane_t
    for r in range(c, c + n * n):
        for lane in range(LANES):
            S[r, lane] = 0.0 if S[lane_t, lane] == C_RESET_STEP else S[r, lane]


@jit(forceinline=True, cache=False)
def _state_row(n, r, held_first, held_stride):
    """Row of the r-th state variable: x_prev, x, x_next, then C, then the held rows
    held_first, held_first + held_stride, … (the circle: cos θ_1 and sin θ_1, n rows apart)."""
    c = _layout(n).c
    if r < 3 * n:
        return r
    if r < 3 * n + n * n:
        return c + r - 3 * n
    return held_first + (r - 3 * n - n * n) * held_stride


@jit(forceinline=True, cache=False)
def _note_repeats(S, n, held, held_first, held_stride, snapshot):
    """Mark the lanes whose state equals their snapshot; take new snapshots if ``snapshot``.

    ``==`` leaves NaN equal to nothing (no snapshot yet); it takes -0.0 for +0.0, which is safe:
    no DEP operation turns zeros of different sign into different non-zero numbers (there is no
    division by a state value), and poses and errors depend on squares and sums of them.
    """
    queue = _queue_layout(n, held)
    tort, tort_t, lane_t, cycled = queue.tort, queue.tort_t, queue.lane_t, queue.cycled
    count = 3 * n + n * n + held
    for lane in range(LANES):
        same = S[0, lane] == S[tort, lane]
        for r in range(1, count):
            same = same & (S[_state_row(n, r, held_first, held_stride), lane] == S[tort + r, lane])
        S[cycled, lane] = S[lane_t, lane] if (same and S[cycled, lane] == 0.0) else S[cycled, lane]
    if snapshot:
        # A lane that has repeated keeps its snapshot (the circle needs its step); the others
        # take one once the step map no longer depends on t (after the C reset).
        for r in range(count):
            src = _state_row(n, r, held_first, held_stride)
            for lane in range(LANES):
                now = S[src, lane] if S[lane_t, lane] > C_RESET_STEP else np.nan
                S[tort + r, lane] = S[tort + r, lane] if S[cycled, lane] > 0.0 else now
        for lane in range(LANES):
            S[tort_t, lane] = S[tort_t, lane] if S[cycled, lane] > 0.0 else S[lane_t, lane]


@jit(forceinline=True, cache=False)
def _retire_and_refill(S, n, held, C0s, next_k, hi, x0, steps, T, hit_out, best_out, mse_out, steps_out,
                       first_hit, first_only):
    """Write out the lanes whose candidate is finished and give them the next ones.

    Reach (T = 0): finished at its hit, at its first repeat, or after ``steps``. Circle: the
    window and its running sum repeat too, but only later (see the package docstring), so a
    lane finishes at its ``finish`` step. Returns (next_k, whether any lane holds a candidate).

    ``first_only`` (the search's "first" objective): ``first_hit[0]``, shared by every queue, is
    the lowest candidate seen to hit so far; candidates above it are not started, and those
    running are dropped (their steps_out stays 0: not simulated). Every candidate below the
    lowest hit is still simulated to its end, so the first success in grid order is exactly the
    one a full scan finds. The cell is written without atomics: a write lost to a race leaves a
    larger value, which only stops fewer candidates.
    """
    rows = _layout(n)
    best, hit, sum_at_hit = rows.best, rows.hit, rows.sum_at_hit
    queue = _queue_layout(n, held)
    tort_t, lane_t, cand, cycled, finish = queue.tort_t, queue.lane_t, queue.cand, queue.cycled, queue.finish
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
            if first_only and k < first_hit[0]:
                first_hit[0] = k
        elif repeated:
            steps_out[k] = np.int64(min(S[cycled, lane] if T == 0 else S[finish, lane], steps))
        else:
            steps_out[k] = steps
        if next_k < hi and not (first_only and next_k > first_hit[0]):
            _load_lane(S, n, held, lane, C0s, next_k, x0)
            next_k += 1
            busy = True
        else:
            S[cand, lane] = -1.0  # idle: keeps stepping its last state, which nothing reads
    if first_only:
        limit = first_hit[0]
        if next_k > limit:
            next_k = hi  # nothing later in this queue can be the first success
        busy = False
        for lane in range(LANES):
            if S[cand, lane] > limit:
                S[cand, lane] = -1.0  # dropped: a lower candidate has hit
            busy = busy or S[cand, lane] >= 0.0
    return next_k, busy


def _queues(K: int) -> int:
    """How many lane queues to split K candidates into: at least a block's worth each, and
    enough for every thread; fewer, longer queues keep more lanes busy (see the package docstring)."""
    threads = numba.get_num_threads()
    return max(1, min(threads * QUEUES_PER_THREAD, -(-K // LANES)))


def _steps_out(steps_out, K):
    """The caller's steps_out array (checked and zeroed), or a scratch one."""
    if steps_out is None:
        return np.zeros(K, dtype=np.int64)
    if not (isinstance(steps_out, np.ndarray) and steps_out.shape == (K,) and steps_out.dtype == np.int64):
        raise ParameterError("steps_out", getattr(steps_out, "shape", steps_out),
                             f"must be an int64 array of shape ({K},)")
    steps_out[:] = 0
    return steps_out
