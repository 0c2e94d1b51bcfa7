"""The circle kernel: lane queues under the circle driver (eq 12) and the windowed MSE test."""

from __future__ import annotations

import math

import numpy as np

from dep_arm.drivers import rotation_steps
from dep_arm.numerics.jit import jit, parallel_jit, prange
from dep_arm.errors import ParameterError
from dep_arm.numerics.fixed_order import norm
from dep_arm.numerics.fastmath import sin_cos
from dep_arm.engine.arguments import chain_arrays, dep_constants
from dep_arm.engine.simd.inputs import _array, _common
from dep_arm.engine.simd.kinematics import _chain_in_axis_frames, _forward_kinematics
from dep_arm.engine.simd.lanes import (
    CYCLE_WINDOW,
    LANES,
    _layout,
    _note_repeats,
    _queue_layout,
    _queues,
    _reset_lanes_at_c_reset_step,
    _retire_and_refill,
    _start_queue,
    _steps_out,
)
from dep_arm.engine.simd.stages import _dep_step, _elbow


@jit(forceinline=True, cache=False)
def _note_circle_repeats(S, n, snapshot):
    """:func:`_note_repeats` with the held elbow in the state: rows cos θ_1 and sin θ_1."""
    rows = _layout(n)
    cos_row, sin_row = rows.cos_row, rows.sin_row
    _note_repeats(S, n, 2, cos_row + 1, sin_row - cos_row, snapshot)


@jit(forceinline=True, cache=False)
def _update_windows(S, slot, T, ring, radius, fk, window, lane_t, tmp, last_uncounted):
    """Every lane's squared radius error e_t = (|p_t| − r)² (p_t in the first joint's axis frame) into
    ring row ``slot`` and the running window sum, one step more on each lane's clock, the step noted
    when it must not count (row tmp + 3, the "miss" rule); at the window's last row, the sum redone
    exactly, oldest first, as tasks.CircleTask sums it."""
    for lane in range(LANES):
        w0, w1 = S[fk, lane], S[fk + 1, lane]
        e = math.sqrt(w0 * w0 + w1 * w1) - radius
        e = e * e
        S[window, lane] = max((S[window, lane] - ring[slot, lane]) + e, 0.0)
        ring[slot, lane] = e
        S[lane_t, lane] = S[lane_t, lane] + 1.0
        last_uncounted[lane] = S[lane_t, lane] if S[tmp + 3, lane] > 0.0 else last_uncounted[lane]
    if slot == T - 1:  # the window is rows 0 … T-1, oldest first: re-sum it exactly
        for lane in range(LANES):
            S[window, lane] = ring[0, lane]
        for r in range(1, T):
            for lane in range(LANES):
                S[window, lane] = S[window, lane] + ring[r, lane]


@jit
def _circle_queue(shape_n, C0s, lo, hi, x0, tau, kappa, rho, h, c_reset, steps, q_start,
                  arm_chain, radius, T, sum_hit, hit_out, best_out, mse_out, steps_out, cycle_window, miss,
                  first_hit, first_only, floor):
    # shape_n: see _reach_queue. arm_chain is the chain after the first joint: its FK gives the
    # tip in the first joint's axis frame, whose distance from the axis is independent of θ_0.
    n = len(shape_n)
    rows = _layout(n)
    cos_row, sin_row, fk, best = rows.cos_row, rows.sin_row, rows.fk, rows.best
    hit, window, sum_at_hit, tmp = rows.hit, rows.window, rows.sum_at_hit, rows.tmp
    queue = _queue_layout(n, 2)
    lane_t = queue.lane_t
    S = np.empty((queue.count, LANES))
    ring = np.zeros((T, LANES))  # e_t of the last T steps; e_t in row (t - 1) % T of every lane
    # "miss": the lane's last step that must not count (degenerate); a window holding it never succeeds.
    # 0 is before every window (the first is steps 1 … T).
    last_uncounted = np.zeros(LANES)
    next_k = _start_queue(S, n, 2, C0s, lo, hi, x0)
    for k in range(1, n):  # θ_1 starts at q_start_1 (held while degenerate); θ_k>=2 stay there
        si, co = sin_cos(q_start[k])
        for lane in range(LANES):
            S[cos_row + k, lane] = co
            S[sin_row + k, lane] = si
    block_t = 0
    while True:
        if c_reset:
            _reset_lanes_at_c_reset_step(S, n, 2)
        _dep_step(S, n, tau, kappa, rho, h)
        _elbow(S, n, cos_row + 1, sin_row + 1, tmp, miss, floor)
        _forward_kinematics(S, cos_row, sin_row, fk, arm_chain)
        block_t += 1
        slot = (block_t - 1) % T  # lanes start at multiples of T, so this is (t - 1) % T for each
        _update_windows(S, slot, T, ring, radius, fk, window, lane_t, tmp, last_uncounted)
        for lane in range(LANES):
            step = S[lane_t, lane]
            s = S[window, lane]
            active = S[hit, lane] < 0.0 and step >= T and step <= steps and step - last_uncounted[lane] >= T
            b = S[best, lane]
            S[best, lane] = min(b, s) if active else b
            now = active and s < sum_hit
            S[hit, lane] = step if now else S[hit, lane]
            S[sum_at_hit, lane] = s if now else S[sum_at_hit, lane]
        if cycle_window > 0:
            _note_circle_repeats(S, n, block_t % cycle_window == 0)
        if slot == T - 1:  # refill only here, so that every lane's window starts at row 0
            before = next_k
            next_k, busy = _retire_and_refill(S, n, 2, C0s, next_k, hi, x0, steps, T,
                                              hit_out, best_out, mse_out, steps_out, first_hit, first_only)
            if not busy:
                break
            if next_k > before:
                for lane in range(LANES):
                    if S[lane_t, lane] == 0.0:  # just loaded: an empty window, the start pose
                        for r in range(T):
                            ring[r, lane] = 0.0
                        last_uncounted[lane] = 0.0
                        si, co = sin_cos(q_start[1])
                        S[cos_row + 1, lane] = co
                        S[sin_row + 1, lane] = si


@parallel_jit
def _circle_kernel(shape_n, C0s, x0, tau, kappa, rho, h, c_reset, steps, q_start,
                   arm_chain, radius, T, sum_hit, hit_out, best_out, mse_out, steps_out, queues, cycle_window, miss,
                   first_only, floor):
    K = C0s.shape[0]
    first_hit = np.full(1, K, dtype=np.int64)
    for q in prange(queues):
        _circle_queue(shape_n, C0s, q * K // queues, (q + 1) * K // queues, x0, tau, kappa, rho, h, c_reset,
                      steps, q_start, arm_chain, radius, T, sum_hit, hit_out, best_out, mse_out, steps_out,
                      cycle_window, miss, first_hit, first_only, floor)


def _floor(min_motion, miss) -> float:
    """The motion floor as the kernels take it: a finite float ≥ 0, and 0 unless the rule is "miss"."""
    floor = float(min_motion)
    if not (math.isfinite(floor) and floor >= 0.0):
        raise ParameterError("min_motion", min_motion, "must be a finite step size ≥ 0 [DEP units/step]")
    if floor > 0.0 and not miss:
        raise ParameterError("min_motion", min_motion, "applies to the miss rule only")
    return floor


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


def _circle_inputs(n, omega, chain, axis_origin, axis_dir):
    """Checked inputs of the circle driver's kernels: T = ceil(2π/ω) [steps], the chain in its axis
    frames, and the chain after the first joint (whose FK gives the tip in the first joint's axis
    frame); ParameterError unless n >= 2, ω > 0 and the axis is the chain's first joint's."""
    if n < 2:
        raise ParameterError("n", n, "the circle driver needs at least 2 joints")
    omega = float(omega)
    if not (math.isfinite(omega) and omega > 0):
        raise ParameterError("omega", omega, "must be a finite angular speed > 0 [rad/step]")
    joint_index, G, B, w_tip, turn_only = _chain_in_axis_frames(*chain_arrays(chain))
    axis_origin = _array(axis_origin).reshape(3)
    axis_dir = _array(axis_dir).reshape(3)
    first_axis = G[0][:, 2]  # the first joint's axis in the base frame; its origin is B[0]
    if not (np.allclose(axis_dir, first_axis, rtol=0, atol=1e-12)
            and norm(np.cross(axis_origin - B[0], first_axis)) <= 1e-12):
        raise ParameterError("axis", (axis_origin.tolist(), axis_dir.tolist()),
                             f"must be the first joint's axis (through {B[0].tolist()} along "
                             f"{first_axis.tolist()}): the circle is traced about it")
    arm_chain = (joint_index[1:].copy(), G[1:].copy(), B[1:].copy(), w_tip, turn_only[1:].copy())
    return rotation_steps(omega), (joint_index, G, B, w_tip, turn_only), arm_chain


def circle_search(C0s, x0, dep, steps, q_start, omega, chain, axis_origin, axis_dir, radius, tol, miss=True, *,
                  cycles=True, steps_out=None, first_only=False, min_motion=0.0):
    """Roll out every candidate under the circle driver (eq 12) and test the windowed MSE.

    Args:
        C0s, x0, dep, steps, chain: as :func:`~dep_arm.engine.simd.reach.reach_search`; n >= 2.
        q_start: (n,) [rad] start pose; omega: [rad/step] > 0; T = ceil(2π/omega) [steps].
        axis_origin, axis_dir: (3,) [m], (3,) unit: the first joint's axis; radius [m]; tol [m²].
        miss: eq 12's degenerate steps do not count (the driver's "miss" rule), else "hold".
        min_motion: the "miss" rule's motion floor F [DEP units/step]: b or c below it is degenerate
            (0: the exact rule; drivers.CircleDriver).
        cycles, steps_out, first_only: as :func:`~dep_arm.engine.simd.reach.reach_search`.

    Returns:
        hit_step: (K,) int64, the first t >= T with mse_t < tol, or -1.
        best: (K,) float64 [m²], min mse_t over t = T … hit_step (or … steps); inf if steps < T.
        mse_at_hit: (K,) float64 [m²], mse at hit_step, inf where there is none.
    """
    tau, kappa, rho, h, c_reset = dep_constants(dep)
    C0s, x0, tau, kappa, rho, h, steps = _common(C0s, x0, tau, kappa, rho, h, steps)
    n = x0.shape[0]
    T, chain, arm_chain = _circle_inputs(n, omega, chain, axis_origin, axis_dir)
    q_start = _array(q_start).reshape(n)
    omega = float(omega)
    K = C0s.shape[0]
    hit = np.full(K, -1, dtype=np.int64)
    best = np.full(K, np.inf)
    mse = np.full(K, np.inf)
    steps_out = _steps_out(steps_out, K)
    if K and steps >= T:  # fewer steps than one rotation: no window, no score
        _circle_kernel((0,) * n, C0s, x0, tau, kappa, rho, h, bool(c_reset), steps, q_start,
                       arm_chain, float(radius), T, _smallest_sum_reaching(float(tol), T),
                       hit, best, mse, steps_out, _queues(K), CYCLE_WINDOW if cycles else 0, bool(miss),
                       bool(first_only), _floor(min_motion, miss))
    return hit, best, mse
