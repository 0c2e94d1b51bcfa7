"""Batched reach segments for the environments: many DEP states, each with its own target, in SIMD lanes.

The search kernels (:mod:`dep_arm.engine.simd.reach`) start every candidate from one x0 towards one
target. An environment batch has a state and a target per sub-environment, and the sequential
variant continues from wherever the last segment left the DEP state (x^{t-1}, x^t, x^{t+1}, C, t).
This kernel is the search kernel's step — the engine's ``_step_to_pose`` (DEP eqs 6-8, the reach
driver eq 11, the SIMD forward kinematics) and its distance test, operation for operation — with
the state, the global step t (for the C reset) and the target loaded per lane, so each lane's
answer is bit for bit the one the search kernel gives for the same candidate, whatever else is in
the batch (lanes never mix).

A segment runs ``steps`` DEP steps or, with a hit (|p_t − target| ≤ tol at a step t ≥ 1), stops that
lane there: its state is the state at the hit. ``cycles`` finishes a lane whose DEP state repeats
an earlier one exactly (its later poses are ones already tested: the hit and the minimum are
sealed); its final state is then not the state after ``steps``, so only a caller that needs no
final state (one rollout per episode) asks for it.
"""

from __future__ import annotations

import math

import numpy as np

from dep_arm.engine.arguments import chain_arrays, dep_constants, joint_arrays
from dep_arm.engine.simd.inputs import _array
from dep_arm.engine.simd.kinematics import _chain_in_axis_frames
from dep_arm.engine.simd.lanes import CYCLE_WINDOW, LANES, REFILL_CHECK, _layout, _note_repeats, _queue_layout
from dep_arm.engine.simd.reach import _largest_square_at_most, _step_to_pose
from dep_arm.numerics.jit import jit, parallel_jit, prange


@jit(forceinline=True, cache=False)
def _write_lane(S, n, lane, k, t, XP_out, X_out, XN_out, C_out, ee_out, ran_out):
    rows = _layout(n)
    xp, x, xn, c, fk = rows.x_prev, rows.x, rows.x_next, rows.c, rows.fk
    for i in range(n):
        XP_out[k, i] = S[xp + i, lane]
        X_out[k, i] = S[x + i, lane]
        XN_out[k, i] = S[xn + i, lane]
        for j in range(n):
            C_out[k, i, j] = S[c + i * n + j, lane]
    for d in range(3):
        ee_out[k, d] = S[fk + d, lane]
    ran_out[k] = t


@jit
def _segment_block(shape_n, lo, hi, XP, X, XN, C, T0, targets, tau, kappa, rho, h, c_reset, steps, centre, half,
                   chain, d2_hit, cycle_window, hit_out, best_out, best_t_out, ee_best_out, XP_out, X_out, XN_out,
                   C_out, ee_out, ran_out):
    n = len(shape_n)
    rows = _layout(n)
    xp, x, xn, c, fk, best, hit = rows.x_prev, rows.x, rows.x_next, rows.c, rows.fk, rows.best, rows.hit
    queue = _queue_layout(n, 0)
    tort, tort_t, lane_t, cand, cycled, finish = queue.tort, queue.tort_t, queue.lane_t, queue.cand, queue.cycled, \
        queue.finish
    best_t = queue.count  # local step of the best distance
    eb = best_t + 1  # 3 rows: the end effector there [m]
    tg = eb + 3  # 3 rows: the lane's target [m]
    written = tg + 3  # 1 once the lane's outputs are final
    S = np.empty((written + 1, LANES))
    live = hi - lo
    for lane in range(LANES):
        k = min(lo + lane, hi - 1)  # idle lanes repeat the last one and are never written
        for i in range(n):
            S[xp + i, lane] = XP[k, i]
            S[x + i, lane] = X[k, i]
            S[xn + i, lane] = XN[k, i]
            for j in range(n):
                S[c + i * n + j, lane] = C[k, i, j]
        for r in range(3 * n + n * n):
            S[tort + r, lane] = np.nan
        S[tort_t, lane] = 0.0
        S[best, lane] = np.inf
        S[hit, lane] = -1.0 if lane < live else 0.0
        S[lane_t, lane] = T0[k]
        S[cand, lane] = k
        S[cycled, lane] = 0.0
        S[finish, lane] = np.inf
        S[best_t, lane] = 0.0
        for d in range(3):
            S[eb + d, lane] = np.nan
            S[tg + d, lane] = targets[k, d]
        S[written, lane] = 0.0 if lane < live else 1.0
    t = 0
    while t < steps:
        t += 1
        _step_to_pose(S, n, c_reset, tau, kappa, rho, h, centre, half, chain)
        for lane in range(LANES):  # reach._step_and_distance and the search kernel's test, per-lane target
            S[lane_t, lane] = S[lane_t, lane] + 1.0
            dx = S[fk, lane] - S[tg, lane]
            dy = S[fk + 1, lane] - S[tg + 1, lane]
            dz = S[fk + 2, lane] - S[tg + 2, lane]
            d2 = (dx * dx + dy * dy) + dz * dz
            active = S[hit, lane] < 0.0 and S[cycled, lane] == 0.0
            better = active and d2 < S[best, lane]
            S[best, lane] = d2 if better else S[best, lane]
            S[best_t, lane] = t if better else S[best_t, lane]
            for d in range(3):
                S[eb + d, lane] = S[fk + d, lane] if better else S[eb + d, lane]
            S[hit, lane] = t if (active and d2 <= d2_hit) else S[hit, lane]
        for lane in range(live):  # a hit ends the lane's segment: its state is final now
            if S[hit, lane] == t and S[written, lane] == 0.0:
                _write_lane(S, n, lane, lo + lane, t, XP_out, X_out, XN_out, C_out, ee_out, ran_out)
                S[written, lane] = 1.0
        if cycle_window > 0:
            _note_repeats(S, n, 0, 0, 0, t % cycle_window == 0)
            if t % REFILL_CHECK == 0:
                sealed = True
                for lane in range(live):
                    sealed = sealed and (S[hit, lane] >= 0.0 or S[cycled, lane] > 0.0)
                if sealed:
                    break
    for lane in range(live):
        k = lo + lane
        if S[written, lane] == 0.0:
            _write_lane(S, n, lane, k, t, XP_out, X_out, XN_out, C_out, ee_out, ran_out)
        hit_out[k] = np.int64(S[hit, lane])
        best_out[k] = math.sqrt(S[best, lane])
        best_t_out[k] = np.int64(S[best_t, lane])
        for d in range(3):
            ee_best_out[k, d] = S[eb + d, lane]


@parallel_jit
def _segment_kernel(shape_n, XP, X, XN, C, T0, targets, tau, kappa, rho, h, c_reset, steps, centre, half, chain,
                    d2_hit, cycle_window, hit_out, best_out, best_t_out, ee_best_out, XP_out, X_out, XN_out, C_out,
                    ee_out, ran_out):
    L = XP.shape[0]
    for b in prange((L + LANES - 1) // LANES):
        _segment_block(shape_n, b * LANES, min((b + 1) * LANES, L), XP, X, XN, C, T0, targets, tau, kappa, rho, h,
                       c_reset, steps, centre, half, chain, d2_hit, cycle_window, hit_out, best_out, best_t_out,
                       ee_best_out, XP_out, X_out, XN_out, C_out, ee_out, ran_out)


def reach_segments(x_prev, x, x_next, C, t0, targets, dep, steps, joints, chain, tol, *, cycles=False) -> dict:
    """Run L reach segments of at most ``steps`` DEP steps, each from its own state to its own target.

    Args:
        x_prev, x, x_next: (L, n) the DEP states x^{t-1}, x^t, x^{t+1}; C: (L, n, n) the weights C^t.
        t0: (L,) the steps each state has taken [steps] (the C reset acts at t = 2).
        targets: (L, 3) [m]; tol: [m]; steps: ≥ 1 [steps].
        dep, joints, chain: as :func:`dep_arm.engine.simd.reach.reach_search`.
        cycles: finish a lane whose state repeats exactly (its final state is then not reported).

    Returns a dict of arrays: ``hit_step`` (L,) the first local step ≥ 1 within tol, or -1;
    ``best`` (L,) [m] the least distance up to the hit (or over the segment); ``best_step`` (L,) its
    local step; ``ee_best`` (L, 3) [m] the end effector there; ``x_prev``, ``x``, ``x_next``, ``C``
    the state after the segment (at the hit if any); ``ee`` (L, 3) [m] its end effector;
    ``steps_run`` (L,) the segment's steps.
    """
    tau, kappa, rho, h, c_reset = dep_constants(dep)
    centre, half = joint_arrays(joints)
    XP, X, XN = _array(x_prev), _array(x), _array(x_next)
    C, targets = _array(C), _array(targets)
    L, n = XP.shape
    T0 = _array(t0, np.float64).reshape(L)
    out = {"hit_step": np.full(L, -1, dtype=np.int64), "best": np.full(L, np.inf),
           "best_step": np.zeros(L, dtype=np.int64), "ee_best": np.full((L, 3), np.nan),
           "x_prev": np.empty((L, n)), "x": np.empty((L, n)), "x_next": np.empty((L, n)), "C": np.empty((L, n, n)),
           "ee": np.empty((L, 3)), "steps_run": np.zeros(L, dtype=np.int64)}
    if L:
        _segment_kernel((0,) * n, XP, X, XN, C, T0, targets.reshape(L, 3), tau, kappa, rho, h, bool(c_reset),
                        int(steps), _array(centre).reshape(n), _array(half).reshape(n),
                        _chain_in_axis_frames(*chain_arrays(chain)), _largest_square_at_most(float(tol)),
                        CYCLE_WINDOW if cycles else 0, out["hit_step"], out["best"], out["best_step"], out["ee_best"],
                        out["x_prev"], out["x"], out["x_next"], out["C"], out["ee"], out["steps_run"])
    return out
