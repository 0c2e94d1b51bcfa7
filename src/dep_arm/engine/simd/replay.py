"""Compiled replays of whole rollouts: the reference rollout's answers at the SIMD engine's speed.

:func:`dep_arm.rollout.simulate` steps one candidate in Python and keeps every state (~1.5 KB
per step). The kernels here replay up to :data:`LANES` rollouts per block (any number of
blocks, in parallel) with the search engine's own lane stages — :func:`stages._dep_step`, the
reach driver (eq 11) or the circle driver (eq 12), the SIMD forward kinematics and the task
tests of :mod:`dep_arm.engine.simd` — and keep only what is asked for: per rollout its hit step,
its best error and the step of it, when its outcome was decided, and optionally its DEP path,
C, joint angles, end-effector position and task error at every ``every``-th step, written into
arrays allocated once. Without paths the memory does not grow with the steps.

Equal to the reference. The DEP arithmetic is ``dep.dep_step``'s, operation for operation (it is
the engine's ``_dep_step``, unchanged), so x, C and the joint angles are bit-identical to
``simulate``'s and the hit steps identical (tests/test_trajectory.py); positions and errors come
from the engine's forward kinematics, a few ulps from Pinocchio's, as in the search kernels.

Per-rollout perturbations (for :mod:`dep_arm.robustness`), each off by default:

* its own x0 (the initial state is x_prev = x = x_next = x0, C = C0);
* ``libm_tanh``: x^{t+2} = libm's tanh (``math.tanh``) of the same pre-activation Ĉx + h instead
  of the engine's ``fast_tanh`` — a different, equally valid rounding. It is a separate stage after
  the unchanged ``_dep_step``, run only when some lane asks for it, so the ordinary step is as fast
  as ever. It is outside the arithmetic contract on purpose: it *is* the perturbation.
* ``sigma``: sensor noise. After each DEP step t → t + 1 (after the tanh, before the driver reads
  it) the newest output becomes x^{t+1} + σ ξ, ξ ~ N(0, I): the noisy value is the state from then
  on — the driver's input, and the x that the next C update (eq 8) and activation (eq 7) see. So a
  sensor reads the output, and DEP learns from and acts on what it sensed. ξ_i at step t comes from
  :func:`sensor_noise` (seed, stream, t, i): a counter-based generator (splitmix64 → Box–Muller), so
  the noise of a rollout depends on its seed and stream only, never on threads or blocks. Its last
  bits go through libm's log (outside the arithmetic contract, like the tanh perturbation).

``reference``: per rollout, the index of another rollout *in the same block of LANES* (or -1).
Its ``divergence_step`` is the first step t >= 1 at which max_i |x^{t+1}_i − x_ref^{t+1}_i|
exceeds ``band`` (the newest DEP output, what :attr:`Rollout.x` holds), or -1 if it never does.

Repeats. As in the search kernels, a deterministic lane whose DEP state equals an earlier one
exactly has a sealed fate (package docstring of :mod:`dep_arm.engine.simd`): reach can hit no
more; a circle's errors repeat from 2T + lcm(p, T) steps after the repeat. A lane's outcome is
"decided" there, at its hit, or after ``steps``; its divergence once it leaves the band, or once it
and its reference both repeat and their pair has gone through a whole common period inside it.
With ``until="decided"`` a block stops once every rollout's outcome and divergence are decided
(within :data:`REFILL_CHECK` steps), with ``until="steps"`` it runs all steps. A noisy lane never counts as repeating.

numba's cache does not see the helpers inlined here: this file, the stages' and the noise's are in
``KERNEL_SOURCES``.
"""

from __future__ import annotations

import math

import numpy as np

from dep_arm.drivers import DEGENERATE_SPEED
from dep_arm.engine.simd.circle import _note_circle_repeats, _update_windows
from dep_arm.engine.simd.kinematics import _forward_kinematics
from dep_arm.engine.simd.lanes import (
    LANES,
    REFILL_CHECK,
    _layout,
    _note_repeats,
    _queue_layout,
    _reset_lanes_at_c_reset_step,
)
from dep_arm.engine.simd.reach import _step_and_distance
from dep_arm.engine.simd.stages import _dep_step, _elbow, _reach_angles
from dep_arm.numerics.fastmath import sin_cos
from dep_arm.engine.simd.replay_stages import (
    _all_decided, _forget_noisy_repeats, _load_block, _note_divergence, _perturb, _record_circle, _record_reach,
    _replay_layout, _write_out,
)
from dep_arm.numerics.jit import jit, parallel_jit, prange


@jit
def _reach_block(shape_n, lo, hi, X0, C0s, libm_in, sigma_in, stream_in, ref_in, seed, tau, kappa, rho, h,
                 c_reset, steps, centre, half, chain, target, d2_hit, band, every, cycle_window, stop_early,
                 hit_out, best_out, best_step_out, div_out, decided_out, ran_out, xs_out, C_out, q_out, ee_out,
                 err_out):
    # shape_n: a tuple of n zeros, so that every row index is a compile-time constant (see reach._reach_queue).
    n = len(shape_n)
    rows = _layout(n)
    xn, cos_row, sin_row = rows.x_next, rows.cos_row, rows.sin_row
    fk, best, hit, scr = rows.fk, rows.best, rows.hit, rows.scr
    queue = _queue_layout(n, 0)
    lane_t, cycled = queue.lane_t, queue.cycled
    replay = _replay_layout(n, 0)
    best_t = replay.best_t
    S = np.empty((replay.count, LANES))
    stream = np.zeros(LANES, dtype=np.int64)
    ref_lane = np.full(LANES, -1, dtype=np.int64)
    flagged, counts = _load_block(S, n, 0, lo, hi, X0, C0s, libm_in, sigma_in, stream_in, ref_in, stream, ref_lane)
    tx, ty, tz = target[0], target[1], target[2]
    if every > 0:  # the start pose, row 0
        _reach_angles(S, n, xn, cos_row, sin_row, centre, half, scr)
        _forward_kinematics(S, cos_row, sin_row, fk, chain)
        _record_reach(S, n, lo, hi, 0, centre, half, target, xs_out, C_out, q_out, ee_out, err_out)
    t = 0
    while t < steps:
        t += 1
        if c_reset:
            _reset_lanes_at_c_reset_step(S, n, 0)
        _dep_step(S, n, tau, kappa, rho, h)
        _perturb(S, n, 0, seed, stream, t, flagged, counts)
        _reach_angles(S, n, xn, cos_row, sin_row, centre, half, scr)
        _forward_kinematics(S, cos_row, sin_row, fk, chain)
        for lane in range(LANES):  # reach._reach_queue's test, and the step of the best distance
            step, d2 = _step_and_distance(S, lane, lane_t, fk, tx, ty, tz)
            active = S[hit, lane] < 0.0 and S[cycled, lane] == 0.0
            b = S[best, lane]
            better = active and d2 < b
            S[best, lane] = d2 if better else b
            S[best_t, lane] = step if better else S[best_t, lane]
            S[hit, lane] = step if (active and d2 <= d2_hit) else S[hit, lane]
        if counts[2] > 0:
            _note_divergence(S, n, 0, ref_lane, band, t, flagged[2], counts[2])
        if cycle_window > 0:
            _note_repeats(S, n, 0, 0, 0, t % cycle_window == 0)
            if counts[1] > 0:
                _forget_noisy_repeats(S, n, 0)
        if every > 0 and t % every == 0:
            _record_reach(S, n, lo, hi, t // every, centre, half, target, xs_out, C_out, q_out, ee_out, err_out)
        if t % REFILL_CHECK == 0 and _all_decided(S, n, 0, hi - lo, ref_lane, 0, steps) and stop_early:
            break
    _all_decided(S, n, 0, hi - lo, ref_lane, 0, steps)
    _write_out(S, n, 0, lo, hi, 0, steps, t, hit_out, best_out, best_step_out, div_out, decided_out, ran_out)


@jit
def _circle_block(shape_n, lo, hi, X0, C0s, libm_in, sigma_in, stream_in, ref_in, seed, tau, kappa, rho, h,
                  c_reset, steps, q_start, omega, chain, arm_chain, radius, T, sum_hit, miss, band, every,
                  cycle_window, stop_early, hit_out, best_out, best_step_out, div_out, decided_out, ran_out,
                  xs_out, C_out, q_out, ee_out, err_out, floor):
    # circle._circle_queue's step, with every lane starting at t = 0 (so slot = (t - 1) % T in every lane).
    n = len(shape_n)
    rows = _layout(n)
    cos_row, sin_row, fk, best = rows.cos_row, rows.sin_row, rows.fk, rows.best
    hit, window, sum_at_hit, tmp = rows.hit, rows.window, rows.sum_at_hit, rows.tmp
    lane_t = _queue_layout(n, 2).lane_t
    replay = _replay_layout(n, 2)
    best_t, elbow_set = replay.best_t, replay.elbow_set
    S = np.empty((replay.count, LANES))
    ring = np.zeros((T, LANES))
    last_uncounted = np.zeros(LANES)
    stream = np.zeros(LANES, dtype=np.int64)
    ref_lane = np.full(LANES, -1, dtype=np.int64)
    flagged, counts = _load_block(S, n, 2, lo, hi, X0, C0s, libm_in, sigma_in, stream_in, ref_in, stream, ref_lane)
    for k in range(1, n):  # θ_1 starts at q_start_1 (held while degenerate); θ_k>=2 stay there
        si, co = sin_cos(q_start[k])
        for lane in range(LANES):
            S[cos_row + k, lane] = co
            S[sin_row + k, lane] = si
    if every > 0:
        _forward_kinematics(S, cos_row, sin_row, fk, arm_chain)
        _record_circle(S, n, lo, hi, 0, 0, q_start, omega, T, last_uncounted, chain, xs_out, C_out, q_out, ee_out,
                       err_out)
    t = 0
    while t < steps:
        t += 1
        if c_reset:
            _reset_lanes_at_c_reset_step(S, n, 2)
        _dep_step(S, n, tau, kappa, rho, h)
        _perturb(S, n, 2, seed, stream, t, flagged, counts)
        _elbow(S, n, cos_row + 1, sin_row + 1, tmp, miss, floor)
        _forward_kinematics(S, cos_row, sin_row, fk, arm_chain)
        if every > 0:  # θ2 has been read from the triangle once a step was not degenerate (under its rule)
            for lane in range(LANES):
                moving = (S[tmp + 3, lane] == 0.0 and S[tmp, lane] != 0.0 and S[tmp + 1, lane] != 0.0) if miss else (
                    math.sqrt(S[tmp, lane]) >= DEGENERATE_SPEED and math.sqrt(S[tmp + 1, lane]) >= DEGENERATE_SPEED)
                S[elbow_set, lane] = 1.0 if moving else S[elbow_set, lane]
        slot = (t - 1) % T
        _update_windows(S, slot, T, ring, radius, fk, window, lane_t, tmp, last_uncounted)
        for lane in range(LANES):
            step = S[lane_t, lane]
            s = S[window, lane]
            active = S[hit, lane] < 0.0 and step >= T and step - last_uncounted[lane] >= T
            b = S[best, lane]
            better = active and s < b
            S[best, lane] = s if better else b
            S[best_t, lane] = step if better else S[best_t, lane]
            now = active and s < sum_hit
            S[hit, lane] = step if now else S[hit, lane]
            S[sum_at_hit, lane] = s if now else S[sum_at_hit, lane]
        if counts[2] > 0:
            _note_divergence(S, n, 2, ref_lane, band, t, flagged[2], counts[2])
        if cycle_window > 0:
            _note_circle_repeats(S, n, t % cycle_window == 0)
            if counts[1] > 0:
                _forget_noisy_repeats(S, n, 2)
        if every > 0 and t % every == 0:
            _record_circle(S, n, lo, hi, t // every, t, q_start, omega, T, last_uncounted, chain, xs_out, C_out,
                           q_out, ee_out, err_out)
        if t % REFILL_CHECK == 0 and _all_decided(S, n, 2, hi - lo, ref_lane, T, steps) and stop_early:
            break
    _all_decided(S, n, 2, hi - lo, ref_lane, T, steps)
    _write_out(S, n, 2, lo, hi, T, steps, t, hit_out, best_out, best_step_out, div_out, decided_out, ran_out)


@parallel_jit
def _reach_kernel(shape_n, X0, C0s, libm_in, sigma_in, stream_in, ref_in, seed, tau, kappa, rho, h, c_reset, steps,
                  centre, half, chain, target, d2_hit, band, every, cycle_window, stop_early,
                  hit_out, best_out, best_step_out, div_out, decided_out, ran_out, xs_out, C_out, q_out, ee_out,
                  err_out):
    L = X0.shape[0]
    for b in prange((L + LANES - 1) // LANES):
        _reach_block(shape_n, b * LANES, min((b + 1) * LANES, L), X0, C0s, libm_in, sigma_in, stream_in, ref_in,
                     seed, tau, kappa, rho, h, c_reset, steps, centre, half, chain, target, d2_hit, band, every,
                     cycle_window, stop_early, hit_out, best_out, best_step_out, div_out, decided_out, ran_out,
                     xs_out, C_out, q_out, ee_out, err_out)


@parallel_jit
def _circle_kernel(shape_n, X0, C0s, libm_in, sigma_in, stream_in, ref_in, seed, tau, kappa, rho, h, c_reset, steps,
                   q_start, omega, chain, arm_chain, radius, T, sum_hit, miss, band, every, cycle_window, stop_early,
                   hit_out, best_out, best_step_out, div_out, decided_out, ran_out, xs_out, C_out, q_out, ee_out,
                   err_out, floor):
    L = X0.shape[0]
    for b in prange((L + LANES - 1) // LANES):
        _circle_block(shape_n, b * LANES, min((b + 1) * LANES, L), X0, C0s, libm_in, sigma_in, stream_in, ref_in,
                      seed, tau, kappa, rho, h, c_reset, steps, q_start, omega, chain, arm_chain, radius, T, sum_hit,
                      miss, band, every, cycle_window, stop_early, hit_out, best_out, best_step_out, div_out,
                      decided_out, ran_out, xs_out, C_out, q_out, ee_out, err_out, floor)
