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
from typing import NamedTuple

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


class Rollouts(NamedTuple):
    """What each of the L rollouts (index k) starts from and how it is perturbed."""

    x0: np.ndarray  # (L, n) the initial DEP input (x_prev = x = x_next = x0)
    C0: np.ndarray  # (L, n, n) the initial C
    libm_tanh: np.ndarray  # (L,) bool: libm's tanh instead of the engine's
    sigma: np.ndarray  # (L,) the sensor noise's σ, 0.0: none
    stream: np.ndarray  # (L,) int64, the noise's stream
    reference: np.ndarray  # (L,) int64, the rollout (same block) its divergence is measured from, or -1


class Schedule(NamedTuple):
    """How long the replay runs, what it keeps and when a block may stop."""

    seed: int  # the sensor noise's seed
    steps: int  # [steps]
    band: float  # the divergence threshold, max-abs in DEP space
    every: int  # keep paths at every every-th step, 0: none
    cycle_window: int  # steps between the repeat test's snapshots, 0: never finish a lane on a repeat
    stop_early: bool  # a block stops once every rollout is decided (until="decided")


class ReachTest(NamedTuple):
    """The reach driver (eq 11) and its success test |p − target|² <= d2_hit. (The chains are
    arguments of their own: numba's parallel loops take a tuple of arrays, not one nested in another.)"""

    centre: np.ndarray  # (n,) [rad]
    half: np.ndarray  # (n,) [rad]
    target: np.ndarray  # (3,) [m]
    d2_hit: float  # [m²], the largest squared distance that counts as a hit


class CircleTest(NamedTuple):
    """The circle driver (eq 12) and its windowed test: the window's sum of squares < sum_hit."""

    q_start: np.ndarray  # (n,) [rad] the start pose
    omega: float  # [rad/step]
    radius: float  # [m]
    T: int  # the window, ceil(2π/ω) [steps]
    sum_hit: float  # [m²], the smallest window sum that is no hit
    miss: bool  # eq 12's "miss" rule, else "hold"
    floor: float  # the "miss" rule's motion floor [DEP units/step], 0.0: none


class Outputs(NamedTuple):
    """What the kernels write, per rollout k (named as :class:`dep_arm.engine.trajectory.Trajectories`)."""

    hit_step: np.ndarray  # (L,) int64
    best: np.ndarray  # (L,)
    best_step: np.ndarray  # (L,) int64
    divergence_step: np.ndarray  # (L,) int64
    decided_step: np.ndarray  # (L,) int64
    steps_run: np.ndarray  # (L,) int64
    x: np.ndarray  # (L, m, n), m rows of paths (0 without them)
    C: np.ndarray  # (L, m, n, n)
    joint_angles: np.ndarray  # (L, m, n)
    ee: np.ndarray  # (L, m, 3)
    error: np.ndarray  # (L, m)


@jit
def _reach_block(shape_n, lo, hi, rollouts, dep, run, test, chain, out):
    # shape_n: a tuple of n zeros, so that every row index is a compile-time constant (see reach._reach_queue).
    n = len(shape_n)
    tau, kappa, rho, h, c_reset = dep
    steps, every, cycle_window = run.steps, run.every, run.cycle_window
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
    flagged, counts = _load_block(S, n, 0, lo, hi, rollouts, stream, ref_lane)
    tx, ty, tz = test.target[0], test.target[1], test.target[2]
    if every > 0:  # the start pose, row 0
        _reach_angles(S, n, xn, cos_row, sin_row, test.centre, test.half, scr)
        _forward_kinematics(S, cos_row, sin_row, fk, chain)
        _record_reach(S, n, lo, hi, 0, test, out)
    t = 0
    while t < steps:
        t += 1
        if c_reset:
            _reset_lanes_at_c_reset_step(S, n, 0)
        _dep_step(S, n, tau, kappa, rho, h)
        _perturb(S, n, 0, run.seed, stream, t, flagged, counts)
        _reach_angles(S, n, xn, cos_row, sin_row, test.centre, test.half, scr)
        _forward_kinematics(S, cos_row, sin_row, fk, chain)
        for lane in range(LANES):  # reach._reach_queue's test, and the step of the best distance
            step, d2 = _step_and_distance(S, lane, lane_t, fk, tx, ty, tz)
            active = S[hit, lane] < 0.0 and S[cycled, lane] == 0.0
            b = S[best, lane]
            better = active and d2 < b
            S[best, lane] = d2 if better else b
            S[best_t, lane] = step if better else S[best_t, lane]
            S[hit, lane] = step if (active and d2 <= test.d2_hit) else S[hit, lane]
        if counts[2] > 0:
            _note_divergence(S, n, 0, ref_lane, run.band, t, flagged[2], counts[2])
        if cycle_window > 0:
            _note_repeats(S, n, 0, 0, 0, t % cycle_window == 0)
            if counts[1] > 0:
                _forget_noisy_repeats(S, n, 0)
        if every > 0 and t % every == 0:
            _record_reach(S, n, lo, hi, t // every, test, out)
        if t % REFILL_CHECK == 0 and _all_decided(S, n, 0, hi - lo, ref_lane, 0, steps) and run.stop_early:
            break
    _all_decided(S, n, 0, hi - lo, ref_lane, 0, steps)
    _write_out(S, n, 0, lo, hi, 0, steps, t, out)


@jit
def _circle_block(shape_n, lo, hi, rollouts, dep, run, test, chain, arm_chain, out):
    # circle._circle_queue's step, with every lane starting at t = 0 (so slot = (t - 1) % T in every lane).
    n = len(shape_n)
    tau, kappa, rho, h, c_reset = dep
    steps, every, cycle_window = run.steps, run.every, run.cycle_window
    T, miss = test.T, test.miss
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
    flagged, counts = _load_block(S, n, 2, lo, hi, rollouts, stream, ref_lane)
    for k in range(1, n):  # θ_1 starts at q_start_1 (held while degenerate); θ_k>=2 stay there
        si, co = sin_cos(test.q_start[k])
        for lane in range(LANES):
            S[cos_row + k, lane] = co
            S[sin_row + k, lane] = si
    if every > 0:
        _forward_kinematics(S, cos_row, sin_row, fk, arm_chain)
        _record_circle(S, n, lo, hi, 0, 0, test, chain, last_uncounted, out)
    t = 0
    while t < steps:
        t += 1
        if c_reset:
            _reset_lanes_at_c_reset_step(S, n, 2)
        _dep_step(S, n, tau, kappa, rho, h)
        _perturb(S, n, 2, run.seed, stream, t, flagged, counts)
        _elbow(S, n, cos_row + 1, sin_row + 1, tmp, miss, test.floor)
        _forward_kinematics(S, cos_row, sin_row, fk, arm_chain)
        if every > 0:  # θ2 has been read from the triangle once a step was not degenerate (under its rule)
            for lane in range(LANES):
                moving = (S[tmp + 3, lane] == 0.0 and S[tmp, lane] != 0.0 and S[tmp + 1, lane] != 0.0) if miss else (
                    math.sqrt(S[tmp, lane]) >= DEGENERATE_SPEED and math.sqrt(S[tmp + 1, lane]) >= DEGENERATE_SPEED)
                S[elbow_set, lane] = 1.0 if moving else S[elbow_set, lane]
        slot = (t - 1) % T
        _update_windows(S, slot, T, ring, test.radius, fk, window, lane_t, tmp, last_uncounted)
        for lane in range(LANES):
            step = S[lane_t, lane]
            s = S[window, lane]
            active = S[hit, lane] < 0.0 and step >= T and step - last_uncounted[lane] >= T
            b = S[best, lane]
            better = active and s < b
            S[best, lane] = s if better else b
            S[best_t, lane] = step if better else S[best_t, lane]
            now = active and s < test.sum_hit
            S[hit, lane] = step if now else S[hit, lane]
            S[sum_at_hit, lane] = s if now else S[sum_at_hit, lane]
        if counts[2] > 0:
            _note_divergence(S, n, 2, ref_lane, run.band, t, flagged[2], counts[2])
        if cycle_window > 0:
            _note_circle_repeats(S, n, t % cycle_window == 0)
            if counts[1] > 0:
                _forget_noisy_repeats(S, n, 2)
        if every > 0 and t % every == 0:
            _record_circle(S, n, lo, hi, t // every, t, test, chain, last_uncounted, out)
        if t % REFILL_CHECK == 0 and _all_decided(S, n, 2, hi - lo, ref_lane, T, steps) and run.stop_early:
            break
    _all_decided(S, n, 2, hi - lo, ref_lane, T, steps)
    _write_out(S, n, 2, lo, hi, T, steps, t, out)


@parallel_jit
def _reach_kernel(shape_n, rollouts, dep, run, test, chain, out):
    """Replays rollouts (:class:`Rollouts`) under DEP constants ``dep`` (engine.arguments.DepConstants),
    ``run`` (:class:`Schedule`) and ``test`` (:class:`ReachTest`) into ``out`` (:class:`Outputs`);
    ``chain``: the arm's chain in its joints' axis frames (kinematics._chain_in_axis_frames)."""
    L = rollouts.x0.shape[0]
    for b in prange((L + LANES - 1) // LANES):
        _reach_block(shape_n, b * LANES, min((b + 1) * LANES, L), rollouts, dep, run, test, chain, out)


@parallel_jit
def _circle_kernel(shape_n, rollouts, dep, run, test, chain, arm_chain, out):
    """As :func:`_reach_kernel`, with ``test`` a :class:`CircleTest`; ``arm_chain``: the chain after
    the first joint (circle._circle_inputs)."""
    L = rollouts.x0.shape[0]
    for b in prange((L + LANES - 1) // LANES):
        _circle_block(shape_n, b * LANES, min((b + 1) * LANES, L), rollouts, dep, run, test, chain, arm_chain, out)
