"""The reach kernel: lane queues under the reach driver (eq 11) and the distance test."""

from __future__ import annotations

import math

import numpy as np

from dep_arm.numerics.jit import jit, parallel_jit, prange
from dep_arm.engine.arguments import chain_arrays, dep_constants, joint_arrays
from dep_arm.engine.simd.inputs import _array, _common
from dep_arm.engine.simd.kinematics import _chain_in_axis_frames, _forward_kinematics
from dep_arm.engine.simd.lanes import (
    CYCLE_WINDOW,
    LANES,
    REFILL_CHECK,
    _layout,
    _note_repeats,
    _queue_layout,
    _queues,
    _reset_lanes_at_c_reset_step,
    _retire_and_refill,
    _start_queue,
    _steps_out,
)
from dep_arm.engine.simd.stages import _dep_step, _reach_angles


@jit(forceinline=True, cache=False)
def _step_to_pose(S, n, c_reset, tau, kappa, rho, h, centre, half, chain):
    """One DEP step of every lane (the C reset per lane), then its pose under the reach driver
    (eq 11): the end-effector position in rows fk … fk + 2."""
    rows = _layout(n)
    xn, cos_row, sin_row, fk, scr = rows.x_next, rows.cos_row, rows.sin_row, rows.fk, rows.scr
    if c_reset:
        _reset_lanes_at_c_reset_step(S, n, 0)
    _dep_step(S, n, tau, kappa, rho, h)
    _reach_angles(S, n, xn, cos_row, sin_row, centre, half, scr)
    _forward_kinematics(S, cos_row, sin_row, fk, chain)


@jit(forceinline=True, cache=False)
def _step_and_distance(S, lane, lane_t, fk, tx, ty, tz):
    """One step more on the lane's clock; (its step, |p − target|² [m²]) summed as ReachTask sums it."""
    step = S[lane_t, lane] + 1.0
    S[lane_t, lane] = step
    dx = S[fk, lane] - tx
    dy = S[fk + 1, lane] - ty
    dz = S[fk + 2, lane] - tz
    return step, (dx * dx + dy * dy) + dz * dz


@jit
def _reach_queue(shape_n, C0s, lo, hi, x0, tau, kappa, rho, h, c_reset, steps, centre, half,
                 chain, target, d2_hit, hit_out, best_out, steps_out, cycle_window, first_hit, first_only):
    # shape_n is a tuple of n zeros: its length is part of its type, so each n gets its own
    # compiled block in which every row index of the layout is a constant. That is what lets
    # LLVM vectorise the stage loops without run-time overlap checks.
    n = len(shape_n)
    rows = _layout(n)
    fk, best, hit = rows.fk, rows.best, rows.hit
    queue = _queue_layout(n, 0)
    lane_t, cycled = queue.lane_t, queue.cycled
    S = np.empty((queue.count, LANES))
    next_k = _start_queue(S, n, 0, C0s, lo, hi, x0)
    tx, ty, tz = target[0], target[1], target[2]
    block_t = 0
    while True:
        _step_to_pose(S, n, c_reset, tau, kappa, rho, h, centre, half, chain)
        for lane in range(LANES):
            step, d2 = _step_and_distance(S, lane, lane_t, fk, tx, ty, tz)
            active = S[hit, lane] < 0.0 and S[cycled, lane] == 0.0 and step <= steps
            b = S[best, lane]
            S[best, lane] = min(b, d2) if active else b
            S[hit, lane] = step if (active and d2 <= d2_hit) else S[hit, lane]
        block_t += 1
        if cycle_window > 0:
            _note_repeats(S, n, 0, 0, 0, block_t % cycle_window == 0)
        if block_t % REFILL_CHECK == 0:
            next_k, busy = _retire_and_refill(S, n, 0, C0s, next_k, hi, x0, steps, 0,  # T = 0: reach, no MSE
                                              hit_out, best_out, best_out, steps_out, first_hit, first_only)
            if not busy:
                break


@parallel_jit
def _reach_kernel(shape_n, C0s, x0, tau, kappa, rho, h, c_reset, steps, centre, half,
                  chain, target, d2_hit, hit_out, best_out, steps_out, queues, cycle_window, first_only):
    K = C0s.shape[0]
    first_hit = np.full(1, K, dtype=np.int64)
    for q in prange(queues):
        _reach_queue(shape_n, C0s, q * K // queues, (q + 1) * K // queues, x0, tau, kappa, rho, h, c_reset,
                     steps, centre, half, chain, target, d2_hit, hit_out, best_out, steps_out, cycle_window,
                     first_hit, first_only)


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


def reach_search(C0s, x0, dep, steps, joints, chain, target, tol, *, cycles=True, steps_out=None, first_only=False):
    """Roll out every candidate under the reach driver (eq 11) and test |p_t − target| <= tol.

    Args:
        C0s: (K, n, n) initial weights; x0: (n,) initial DEP input (zero initial velocities).
        dep: DEP parameters (:class:`~dep_arm.params.DepParams`).
        steps: rollout length [steps].
        joints: the joint range (:class:`~dep_arm.drivers.JointRange`): θ = centre + half_range · y.
        chain: the kinematic chain (:class:`~dep_arm.kinematics.chain.KinematicChain`).
        target: (3,) [m]; tol: [m].
        cycles: finish a candidate once its DEP state repeats exactly (the results are the
            same either way; False simulates every step, for benchmarks and tests).
        steps_out: optional (K,) int64 array, set to the steps each candidate needed: its hit
            step, the step at which its state repeated an earlier one exactly, or ``steps``.
        first_only: only the first success in candidate order matters (the search's "first"
            objective): candidates after the lowest one that hits are dropped, with steps_out 0,
            hit_step -1 and best inf (not simulated); every candidate before it is complete.

    Returns:
        hit_step: (K,) int64, the first t >= 1 with |p_t − target| <= tol, or -1.
        best: (K,) float64 [m], min |p_t − target| over t = 1 … hit_step (or … steps).
    """
    tau, kappa, rho, h, c_reset = dep_constants(dep)
    centre, half = joint_arrays(joints)
    joint_origin, joint_rot, joint_axis, joint_index, ee_offset = chain_arrays(chain)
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
                      CYCLE_WINDOW if cycles else 0, bool(first_only))
    return hit, best
