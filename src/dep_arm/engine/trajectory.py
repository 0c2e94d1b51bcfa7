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

numba's cache does not see the helpers inlined here: this file is in ``KERNEL_SOURCES``.
"""

from __future__ import annotations

import math
from typing import NamedTuple
from dataclasses import dataclass

import numpy as np

from dep_arm.drivers import DEGENERATE_SPEED, JointRange
from dep_arm.engine.arguments import chain_arrays, dep_constants, joint_arrays
from dep_arm.engine.simd.circle import _circle_inputs, _note_circle_repeats, _smallest_sum_reaching
from dep_arm.engine.simd.inputs import _array
from dep_arm.engine.simd.kinematics import _chain_in_axis_frames, _forward_kinematics
from dep_arm.engine.simd.lanes import (
    CYCLE_WINDOW,
    LANES,
    REFILL_CHECK,
    _layout,
    _load_lane,
    _note_repeats,
    _queue_layout,
    _reset_lanes_at_c_reset_step,
)
from dep_arm.engine.simd.reach import _largest_square_at_most
from dep_arm.engine.simd.stages import _dep_step, _elbow, _reach_angles
from dep_arm.errors import ParameterError
from dep_arm.numerics.fastmath import fixed_acos, fma, sin_cos
from dep_arm.numerics.jit import jit, parallel_jit, prange

#: Refuse recordings larger than this [bytes]: ask for a larger ``every`` instead.
MAX_RECORD_BYTES = 1 << 31
#: What a block does once every rollout's outcome is decided: stop, or run all ``steps``.
UNTIL = ("decided", "steps")

#: A lane's divergence row once it is known never to leave the band (reported as -1).
NEVER = -2.0
_TWO_PI = 2.0 * math.pi
_U53 = 2.0**-53

# --------------------------------------------------------------------------- sensor noise


@jit(forceinline=True, cache=False)
def _splitmix64(z):
    """splitmix64's finaliser (Steele, Lea & Flood 2014) of z + golden gamma: a bijection of uint64."""
    z = z + np.uint64(0x9E3779B97F4A7C15)
    z = (z ^ (z >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
    z = (z ^ (z >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
    return z ^ (z >> np.uint64(31))


@jit(forceinline=True, cache=False)
def _gaussian(seed, stream, t, i):
    """ξ ~ N(0, 1) for (seed, stream, step t, neuron i): a hash of the counter, then Box–Muller."""
    base = _splitmix64(_splitmix64(_splitmix64(np.uint64(seed)) ^ np.uint64(stream)) ^ np.uint64(t))
    a = _splitmix64(base ^ np.uint64(2 * i + 1))
    b = _splitmix64(base ^ np.uint64(2 * i + 2))
    u1 = (np.float64(a >> np.uint64(11)) + 1.0) * _U53  # (0, 1]: log(u1) is finite
    u2 = np.float64(b >> np.uint64(11)) * _U53  # [0, 1)
    # libm's log: the noise is a perturbation, outside the arithmetic contract (module docstring).
    radius = math.sqrt(-2.0 * math.log(u1))
    return radius * sin_cos(_TWO_PI * u2)[1]


@jit
def sensor_noise(seed, stream, t, i):
    """ξ_i ~ N(0, 1) of stream ``stream`` at step t, callable from Python: the sensor noise of the module
    docstring uses t ≥ 1, :func:`dep_arm.robustness.perturbed_starts` t = 0 for its x0 directions."""
    return _gaussian(seed, stream, t, i)


# --------------------------------------------------------------------------- lane stages


class ReplayRows(NamedTuple):
    """Rows of a replay lane's bookkeeping after the lane queue's (:func:`_replay_layout`)."""

    best_t: int  # the step of the best error (its first occurrence), 0 before any
    div: int  # the divergence step; -1.0 until the lane leaves the band, NEVER once it cannot
    libm: int  # 1.0: this lane's tanh is libm's
    sig: int  # σ of this lane's sensor noise, 0.0: none
    decided: int  # the step at which the lane's outcome was decided, 0.0 before
    elbow_set: int  # circle: 1.0 once θ2 has been read from eq 12's triangle
    count: int  # rows in all


@jit(forceinline=True, cache=False)
def _replay_layout(n, held):
    """Rows after the lane queue's (:func:`lanes._queue_layout`): a replay lane's bookkeeping."""
    first = _queue_layout(n, held).count
    best_t = first  # the step of the best error (its first occurrence), 0 before any
    div = best_t + 1  # the divergence step; -1.0 until the lane leaves the band, NEVER once it cannot
    libm = div + 1  # 1.0: this lane's tanh is libm's
    sig = libm + 1  # σ of this lane's sensor noise, 0.0: none
    decided = sig + 1  # the step at which the lane's outcome was decided, 0.0 before
    elbow_set = decided + 1  # circle: 1.0 once θ2 has been read from eq 12's triangle
    rows = elbow_set + 1
    return ReplayRows(best_t, div, libm, sig, decided, elbow_set, rows)


@jit(forceinline=True, cache=False)
def _libm_tanh_rows(S, n, lanes, count):
    """The "tanh" perturbation: x_next_i = libm tanh(Ĉx + h)_i in the lanes ``lanes[:count]``.

    ``_dep_step`` leaves the pre-activations in their rows; this stage only overwrites its result.
    Deliberately libm (outside the arithmetic contract): a different, equally valid rounding.
    Only the flagged lanes are visited: a branch per lane over all LANES cost more than the tanh.
    """
    xn, pre = _layout(n).x_next, _layout(n).pre
    for q in range(count):
        lane = lanes[q]
        for i in range(n):
            S[xn + i, lane] = math.tanh(S[pre + i, lane])


@jit(forceinline=True, cache=False)
def _add_sensor_noise(S, n, sig, seed, stream, t, lanes, count):
    """x_next_i += σ ξ_i(seed, stream, t) in the lanes ``lanes[:count]`` (the module docstring's noise)."""
    xn = _layout(n).x_next
    for q in range(count):
        lane = lanes[q]
        for i in range(n):
            S[xn + i, lane] = S[xn + i, lane] + S[sig, lane] * _gaussian(seed, stream[lane], t, i)


@jit(forceinline=True, cache=False)
def _perturb(S, n, held, seed, stream, t, flagged, counts):
    """The lanes' perturbations of this step's newest output, in this order: libm's tanh, then noise."""
    sig = _replay_layout(n, held).sig
    if counts[0] > 0:
        _libm_tanh_rows(S, n, flagged[0], counts[0])
    if counts[1] > 0:
        _add_sensor_noise(S, n, sig, seed, stream, t, flagged[1], counts[1])


@jit(forceinline=True, cache=False)
def _note_divergence(S, n, held, ref_lane, band, t, lanes, count):
    """Lanes ``lanes[:count]`` whose newest output first leaves the band around their reference's get
    divergence step t."""
    xn = _layout(n).x_next
    div = _replay_layout(n, held).div
    for q in range(count):
        lane = lanes[q]
        if S[div, lane] != -1.0:  # left the band already, or never will (NEVER)
            continue
        r = ref_lane[lane]
        far = 0.0
        for i in range(n):
            far = max(far, abs(S[xn + i, lane] - S[xn + i, r]))
        if far > band:
            S[div, lane] = t


@jit(forceinline=True, cache=False)
def _forget_noisy_repeats(S, n, held):
    """A noisy lane's state never seals its fate: its next step adds new noise."""
    cycled = _queue_layout(n, held).cycled
    sig = _replay_layout(n, held).sig
    for lane in range(LANES):
        S[cycled, lane] = 0.0 if S[sig, lane] > 0.0 else S[cycled, lane]


@jit(forceinline=True, cache=False)
def _all_decided(S, n, held, count, ref_lane, T, steps):
    """Note the lanes whose outcome is now decided; True once all ``count`` lanes' outcome and
    divergence are. Reach (T = 0): at the hit or the repeat; circle: at the hit or at the repeat's
    finish step (see :func:`lanes._retire_and_refill`)."""
    hit = _layout(n).hit
    queue = _queue_layout(n, held)
    tort_t, lane_t, cycled, finish = queue.tort_t, queue.lane_t, queue.cycled, queue.finish
    div, decided = _replay_layout(n, held).div, _replay_layout(n, held).decided
    every = True
    for lane in range(count):
        repeated = S[cycled, lane] > 0.0
        if T > 0 and repeated and S[finish, lane] == np.inf:
            period = np.int64(S[cycled, lane] - S[tort_t, lane])
            S[finish, lane] = S[tort_t, lane] + 2 * T + period * T // math.gcd(period, T)
        if S[decided, lane] == 0.0:
            if S[hit, lane] >= 0.0:
                S[decided, lane] = S[hit, lane]
            elif repeated and T == 0:
                S[decided, lane] = S[cycled, lane]
            elif repeated and S[lane_t, lane] >= S[finish, lane]:
                S[decided, lane] = min(S[finish, lane], steps)
        r = ref_lane[lane]
        if r >= 0 and S[div, lane] == -1.0 and repeated and S[cycled, r] > 0.0:
            # Both this lane and its reference repeat: from the later of their snapshots on, the pair
            # repeats with the lcm of their periods; not out of the band by then, it never will be.
            p, p_ref = np.int64(S[cycled, lane] - S[tort_t, lane]), np.int64(S[cycled, r] - S[tort_t, r])
            if S[lane_t, lane] >= max(S[tort_t, lane], S[tort_t, r]) + p * p_ref // math.gcd(p, p_ref):
                S[div, lane] = NEVER
        done = S[decided, lane] > 0.0 and (r < 0 or S[div, lane] != -1.0)
        every = every and done
    return every


@jit(forceinline=True, cache=False)
def _load_block(S, n, held, lo, hi, X0, C0s, libm_in, sigma_in, stream_in, ref_in, stream, ref_lane):
    """Lane l replays rollout lo + l; lanes past hi repeat the last one, and nothing reads them."""
    replay = _replay_layout(n, held)
    best_t, div, libm = replay.best_t, replay.div, replay.libm
    sig, decided, elbow_set = replay.sig, replay.decided, replay.elbow_set
    for lane in range(LANES):
        k = min(lo + lane, hi - 1)
        _load_lane(S, n, held, lane, C0s, k, X0[k])
        S[best_t, lane] = 0.0
        S[div, lane] = -1.0
        S[libm, lane] = 1.0 if libm_in[k] else 0.0
        S[sig, lane] = sigma_in[k]
        S[decided, lane] = 0.0
        S[elbow_set, lane] = 0.0
        stream[lane] = stream_in[k]
        ref_lane[lane] = ref_in[k] - lo if (ref_in[k] >= 0 and lo + lane < hi) else -1
    # The lanes each optional stage visits: 0 libm tanh, 1 noise, 2 divergence (idle lanes: none).
    counts = np.zeros(3, dtype=np.int64)
    flagged = np.empty((3, LANES), dtype=np.int64)
    for lane in range(hi - lo):
        k = lo + lane
        if libm_in[k]:
            flagged[0, counts[0]] = lane
            counts[0] += 1
        if sigma_in[k] > 0.0:
            flagged[1, counts[1]] = lane
            counts[1] += 1
        if ref_in[k] >= 0:
            flagged[2, counts[2]] = lane
            counts[2] += 1
    return flagged, counts


@jit(forceinline=True, cache=False)
def _write_out(S, n, held, lo, hi, T, steps, t_end, hit_out, best_out, best_step_out, div_out, decided_out, ran_out):
    best, hit = _layout(n).best, _layout(n).hit
    replay = _replay_layout(n, held)
    best_t, div, decided = replay.best_t, replay.div, replay.decided
    for lane in range(hi - lo):
        k = lo + lane
        hit_out[k] = np.int64(S[hit, lane])
        if T == 0:
            best_out[k] = math.sqrt(S[best, lane])
        else:
            best_out[k] = S[best, lane] / T
        best_step_out[k] = np.int64(S[best_t, lane])
        div_out[k] = -1 if S[div, lane] < 0.0 else np.int64(S[div, lane])
        decided_out[k] = np.int64(S[decided, lane]) if S[decided, lane] > 0.0 else steps
        ran_out[k] = t_end


@jit(forceinline=True, cache=False)
def _record_common(S, n, lo, hi, r, xs_out, C_out):
    xn, c = _layout(n).x_next, _layout(n).c
    for lane in range(hi - lo):
        k = lo + lane
        for i in range(n):
            xs_out[k, r, i] = S[xn + i, lane]
            for j in range(n):
                C_out[k, r, i, j] = S[c + i * n + j, lane]


@jit(forceinline=True, cache=False)
def _record_reach(S, n, lo, hi, r, centre, half, target, xs_out, C_out, q_out, ee_out, err_out):
    """Row r of the rollouts' paths: x, C, θ = centre + half · x_next (eq 11, as ReachDriver), p, |p − target|."""
    xn, fk = _layout(n).x_next, _layout(n).fk
    _record_common(S, n, lo, hi, r, xs_out, C_out)
    for lane in range(hi - lo):
        k = lo + lane
        for i in range(n):
            q_out[k, r, i] = centre[i] + half[i] * S[xn + i, lane]
        dx = S[fk, lane] - target[0]
        dy = S[fk + 1, lane] - target[1]
        dz = S[fk + 2, lane] - target[2]
        for a in range(3):
            ee_out[k, r, a] = S[fk + a, lane]
        err_out[k, r] = math.sqrt((dx * dx + dy * dy) + dz * dz)


@jit(forceinline=True, cache=False)
def _record_circle(S, n, lo, hi, r, t, q_start, omega, T, last_uncounted, chain,
                   xs_out, C_out, q_out, ee_out, err_out):
    """Row r at step t: x, C, θ as CircleDriver.readout (θ1 = q1(0) + ω t, θ2 = arccos of the last
    non-degenerate triangle, else its start value), p in the world frame, the window's mse (inf
    before a full rotation or with an uncounted step in the window, as CircleTask.evaluate)."""
    cos_row, fk, window = _layout(n).cos_row, _layout(n).fk, _layout(n).window
    elbow_set = _replay_layout(n, 2).elbow_set
    _record_common(S, n, lo, hi, r, xs_out, C_out)
    joint_index, G, B, _, turn_only = chain
    j0 = joint_index[0]
    theta0 = q_start[0] + omega * t
    for lane in range(hi - lo):
        k = lo + lane
        for i in range(n):
            q_out[k, r, i] = q_start[i]
        q_out[k, r, 0] = theta0
        q_out[k, r, 1] = fixed_acos(S[cos_row + 1, lane]) if S[elbow_set, lane] > 0.0 else q_start[1]
        # The tip in the first joint's axis frame, turned by that joint into the world frame: the
        # general joint of _forward_kinematics (its turn_only case rounds the same).
        si, co = sin_cos(q_out[k, r, j0])
        w0, w1, w2 = S[fk, lane], S[fk + 1, lane], S[fk + 2, lane]
        u0 = fma(co, w0, -(si * w1))
        u1 = fma(si, w0, co * w1)
        if turn_only[0]:
            ee_out[k, r, 0] = u0 + B[0, 0]
            ee_out[k, r, 1] = u1 + B[0, 1]
            ee_out[k, r, 2] = w2 + B[0, 2]
        else:
            ee_out[k, r, 0] = fma(G[0, 0, 0], u0, fma(G[0, 0, 1], u1, fma(G[0, 0, 2], w2, B[0, 0])))
            ee_out[k, r, 1] = fma(G[0, 1, 0], u0, fma(G[0, 1, 1], u1, fma(G[0, 1, 2], w2, B[0, 1])))
            ee_out[k, r, 2] = fma(G[0, 2, 0], u0, fma(G[0, 2, 1], u1, fma(G[0, 2, 2], w2, B[0, 2])))
        scored = t >= T and t - last_uncounted[lane] >= T
        err_out[k, r] = S[window, lane] / T if scored else np.inf


# --------------------------------------------------------------------------- blocks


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
            step = S[lane_t, lane] + 1.0
            S[lane_t, lane] = step
            dx = S[fk, lane] - tx
            dy = S[fk + 1, lane] - ty
            dz = S[fk + 2, lane] - tz
            d2 = (dx * dx + dy * dy) + dz * dz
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
                  xs_out, C_out, q_out, ee_out, err_out):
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
        _elbow(S, n, cos_row + 1, sin_row + 1, tmp, miss)
        _forward_kinematics(S, cos_row, sin_row, fk, arm_chain)
        if every > 0:  # θ2 has been read from the triangle once a step was not degenerate (under its rule)
            for lane in range(LANES):
                moving = (S[tmp + 3, lane] == 0.0 and S[tmp, lane] != 0.0 and S[tmp + 1, lane] != 0.0) if miss else (
                    math.sqrt(S[tmp, lane]) >= DEGENERATE_SPEED and math.sqrt(S[tmp + 1, lane]) >= DEGENERATE_SPEED)
                S[elbow_set, lane] = 1.0 if moving else S[elbow_set, lane]
        slot = (t - 1) % T
        for lane in range(LANES):
            w0, w1 = S[fk, lane], S[fk + 1, lane]
            e = math.sqrt(w0 * w0 + w1 * w1) - radius
            e = e * e
            S[window, lane] = max((S[window, lane] - ring[slot, lane]) + e, 0.0)
            ring[slot, lane] = e
            S[lane_t, lane] = S[lane_t, lane] + 1.0
            last_uncounted[lane] = S[lane_t, lane] if S[tmp + 3, lane] > 0.0 else last_uncounted[lane]
        if slot == T - 1:  # re-sum the window exactly, oldest first
            for lane in range(LANES):
                S[window, lane] = ring[0, lane]
            for r in range(1, T):
                for lane in range(LANES):
                    S[window, lane] = S[window, lane] + ring[r, lane]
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
                   err_out):
    L = X0.shape[0]
    for b in prange((L + LANES - 1) // LANES):
        _circle_block(shape_n, b * LANES, min((b + 1) * LANES, L), X0, C0s, libm_in, sigma_in, stream_in, ref_in,
                      seed, tau, kappa, rho, h, c_reset, steps, q_start, omega, chain, arm_chain, radius, T, sum_hit,
                      miss, band, every, cycle_window, stop_early, hit_out, best_out, best_step_out, div_out,
                      decided_out, ran_out, xs_out, C_out, q_out, ee_out, err_out)


# --------------------------------------------------------------------------- wrappers


@dataclass(frozen=True)
class Trajectories:
    """L replayed rollouts (index k), and their paths at steps 0, every, 2·every, … if recorded.

    Attributes:
        hit_step: (L,) int64 [steps], the task's first success, -1 for none.
        best: (L,) float64, the smallest task error up to the hit (or over all steps): reach
            distance [m]; circle mean squared radius error [m²], inf if no window was scored.
        best_step: (L,) int64 [steps], the first step with that error (0: none).
        divergence_step: (L,) int64 [steps], first step whose x_next left the band around the
            reference rollout's, -1 if it never did (or had no reference).
        decided_step: (L,) int64 [steps], where the outcome was sealed: the hit, the repeat of
            the DEP state (reach) or its finish step (circle), or ``steps``.
        steps_run: (L,) int64 [steps], the steps the rollout's block ran (≤ ``steps``).
        every: the recording's decimation [steps], 0 if no paths were kept.
        x: (L, m, n) x_next; C: (L, m, n, n); joint_angles: (L, m, n) [rad]; ee: (L, m, 3) [m];
        error: (L, m) the task error per step, as :class:`dep_arm.tasks.TaskOutcome.error`.
            Row r is step r·every; rows past ``steps_run // every`` were not reached (see :meth:`rows`).
    """

    hit_step: np.ndarray
    best: np.ndarray
    best_step: np.ndarray
    divergence_step: np.ndarray
    decided_step: np.ndarray
    steps_run: np.ndarray
    every: int
    x: np.ndarray
    C: np.ndarray
    joint_angles: np.ndarray
    ee: np.ndarray
    error: np.ndarray

    def rows(self, k: int) -> int:
        """How many recorded rows of rollout k are valid (steps 0 … steps_run[k], every ``every``-th)."""
        return int(self.steps_run[k]) // self.every + 1 if self.every else 0


def _per_rollout(value, L, dtype, name, default):
    if value is None:
        return np.full(L, default, dtype=dtype)
    a = np.asarray(value)
    if a.ndim == 0:
        a = np.full(L, a)
    if a.shape != (L,):
        raise ParameterError(name, a.shape, f"must be one value or one per rollout, shape ({L},)")
    return np.require(a.astype(dtype), requirements=["C", "W"])


def _inputs(X0, C0s, tau, kappa, rho, h, steps, libm_tanh, sigma, seed, stream, reference, band, every, until):
    X0 = _array(X0)
    C0s = _array(C0s)
    if X0.ndim != 2 or C0s.ndim != 3 or C0s.shape != (X0.shape[0], X0.shape[1], X0.shape[1]):
        raise ParameterError("C0s", C0s.shape, f"must have shape (L, n, n) for X0 of shape (L, n) = {X0.shape}")
    if not (np.all(np.isfinite(X0)) and np.all(np.isfinite(C0s))):
        raise ParameterError("X0, C0s", "non-finite values", "must be finite")
    L, n = X0.shape
    steps = int(steps)
    if steps < 0:
        raise ParameterError("steps", steps, "must be >= 0 [steps]")
    libm = _per_rollout(libm_tanh, L, np.bool_, "libm_tanh", False)
    sig = _per_rollout(sigma, L, np.float64, "sigma", 0.0)
    if not np.all(np.isfinite(sig) & (sig >= 0.0)):
        raise ParameterError("sigma", sig.tolist(), "must be finite and >= 0 (the sensor noise's standard deviation)")
    streams = _per_rollout(np.arange(L) if stream is None else stream, L, np.int64, "stream", 0)
    if np.any(streams < 0):
        raise ParameterError("stream", streams.tolist(), "must be >= 0 (the noise's counter key)")
    ref = _per_rollout(reference, L, np.int64, "reference", -1)
    own = np.arange(L)
    if np.any((ref >= 0) & ((ref >= L) | (ref // LANES != own // LANES))):
        raise ParameterError("reference", ref.tolist(), f"must be -1 or the index of a rollout in the same block of "
                             f"{LANES} (indices {LANES}·b … {LANES}·b + {LANES - 1})")
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or not 0 <= seed < 2**63:
        raise ParameterError("seed", seed, "must be a whole number in [0, 2^63)")
    band = float(band)
    if not (math.isfinite(band) and band > 0):
        raise ParameterError("band", band, "must be a finite distance > 0 in DEP space")
    if isinstance(every, bool) or not isinstance(every, (int, np.integer)) or every < 0:
        raise ParameterError("every", every, "must be a whole number of steps >= 0 (0: keep no paths)")
    every = int(every)
    if until not in UNTIL:
        raise ParameterError("until", until, f"must be one of {', '.join(UNTIL)}")
    m = steps // every + 1 if every else 0
    if L * m * (2 * n + n * n + 4) * 8 > MAX_RECORD_BYTES:
        raise ParameterError("every", every, f"keeps {m:,} rows of {L} rollouts, more than {MAX_RECORD_BYTES >> 20} "
                             f"MiB: choose every >= {-(-steps * L * (2 * n + n * n + 4) * 8 // MAX_RECORD_BYTES)}")
    out = (np.full(L, -1, dtype=np.int64), np.full(L, np.inf), np.zeros(L, dtype=np.int64),
           np.full(L, -1, dtype=np.int64), np.zeros(L, dtype=np.int64), np.zeros(L, dtype=np.int64))
    paths = (np.zeros((L, m, n)), np.zeros((L, m, n, n)), np.zeros((L, m, n)), np.zeros((L, m, 3)), np.zeros((L, m)))
    dep = (float(tau), float(kappa), float(rho), float(h))
    return X0, C0s, L, n, steps, libm, sig, streams, ref, int(seed), band, every, dep, out, paths


def _result(out, paths, every):
    return Trajectories(*out, every, *paths)


def reach_trajectories(X0, C0s, dep, steps, joints, chain, target, tol, *,
                       libm_tanh=None, sigma=None, seed=0, stream=None, reference=None, band=1e-3,
                       every=0, until="decided", cycles=True) -> Trajectories:
    """Replay L rollouts under the reach driver (eq 11) and the test |p_t − target| <= tol.

    Args:
        X0: (L, n) initial DEP inputs; C0s: (L, n, n) initial weights.
        dep, steps, joints, chain, target [m], tol [m]: as :func:`dep_arm.engine.simd.reach.reach_search`.
        libm_tanh: bool per rollout (or one for all): libm's tanh instead of the engine's.
        sigma: per rollout, the sensor noise σ (0: none); seed, stream: its generator's key
            (stream defaults to the rollout's index).
        reference: per rollout, the index of the rollout its divergence is measured from (same
            block of LANES), or -1; band: the divergence threshold, max-abs in DEP space.
        every: keep paths at every ``every``-th step (0: none); until: "decided" or "steps".
        cycles: finish deterministic lanes whose state repeats (results identical either way).
    """
    tau, kappa, rho, h, c_reset = dep_constants(dep)
    centre, half = joint_arrays(joints)
    X0, C0s, L, n, steps, libm, sig, streams, ref, seed, band, every, dep, out, paths = _inputs(
        X0, C0s, tau, kappa, rho, h, steps, libm_tanh, sigma, seed, stream, reference, band, every, until)
    chain = _chain_in_axis_frames(*chain_arrays(chain))
    if L:
        _reach_kernel((0,) * n, X0, C0s, libm, sig, streams, ref, seed, *dep, bool(c_reset), steps,
                      _array(centre).reshape(n), _array(half).reshape(n), chain, _array(target).reshape(3),
                      _largest_square_at_most(float(tol)), band, every, CYCLE_WINDOW if cycles else 0,
                      until == "decided", *out, *paths)
    return _result(out, paths, every)


def circle_trajectories(X0, C0s, dep, steps, q_start, omega, chain, axis_origin, axis_dir, radius, tol,
                        miss=True, *, libm_tanh=None, sigma=None, seed=0, stream=None, reference=None, band=1e-3,
                        every=0, until="decided", cycles=True) -> Trajectories:
    """Replay L rollouts under the circle driver (eq 12) and the windowed mse test (< tol [m²]).

    Arguments as :func:`reach_trajectories` and :func:`dep_arm.engine.simd.circle.circle_search`.
    """
    tau, kappa, rho, h, c_reset = dep_constants(dep)
    X0, C0s, L, n, steps, libm, sig, streams, ref, seed, band, every, dep, out, paths = _inputs(
        X0, C0s, tau, kappa, rho, h, steps, libm_tanh, sigma, seed, stream, reference, band, every, until)
    T, chain, arm_chain = _circle_inputs(n, omega, chain, axis_origin, axis_dir)
    omega = float(omega)
    if L:
        _circle_kernel((0,) * n, X0, C0s, libm, sig, streams, ref, seed, *dep, bool(c_reset), steps,
                       _array(q_start).reshape(n), omega, chain, arm_chain, float(radius), T,
                       _smallest_sum_reaching(float(tol), T), bool(miss), band, every,
                       CYCLE_WINDOW if cycles else 0, until == "decided", *out, *paths)
    return _result(out, paths, every)


def replay(arm, task, params, C0s, X0, *, q_start=None, steps: int, **options) -> Trajectories:
    """:func:`reach_trajectories` or :func:`circle_trajectories` for an :class:`~dep_arm.kinematics.Arm`,
    a :class:`~dep_arm.tasks.ReachTask` or :class:`~dep_arm.tasks.CircleTask` and
    :class:`~dep_arm.params.DepParams`, as :func:`dep_arm.search.engines.run_kernel` calls the search.

    C0s: (L, n, n) or (n, n) for all; X0: (L, n) or (n,) for all; q_start: (n,) [rad], the start
    pose (needed by the circle driver). ``options``: the keyword arguments of those functions.
    """
    from dep_arm.tasks import CircleTask

    C0s = np.asarray(C0s, dtype=np.float64)
    X0 = np.asarray(X0, dtype=np.float64)
    L = max(C0s.shape[0] if C0s.ndim == 3 else 1, X0.shape[0] if X0.ndim == 2 else 1)
    if C0s.ndim == 2:
        C0s = np.broadcast_to(C0s, (L,) + C0s.shape)
    if X0.ndim == 1:
        X0 = np.broadcast_to(X0, (L,) + X0.shape)
    if isinstance(task, CircleTask):
        if q_start is None:
            raise ParameterError("q_start", None, "the circle driver needs the start pose's joint angles [rad]")
        return circle_trajectories(X0, C0s, params, steps, q_start, task.omega, arm.chain, task.axis_origin,
                                   task.axis_dir, task.radius, task.tolerance, task.degenerate == "miss", **options)
    return reach_trajectories(X0, C0s, params, steps, JointRange.of(arm), arm.chain, task.target, task.tolerance,
                              **options)
