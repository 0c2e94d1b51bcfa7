"""The lane stages of the compiled replay (:mod:`dep_arm.engine.simd.replay`): the replay lanes'
bookkeeping rows, the perturbations (libm's tanh, sensor noise), the divergence band, when every
lane is decided, and writing out what is kept."""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from dep_arm.engine.simd.lanes import (
    LANES,
    _layout,
    _load_lane,
    _queue_layout,
)
from dep_arm.numerics.fastmath import fixed_acos, fma, sin_cos
from dep_arm.engine.simd.noise import _gaussian
from dep_arm.numerics.jit import jit


#: A lane's divergence row once it is known never to leave the band (reported as -1).
NEVER = -2.0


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
def _load_block(S, n, held, lo, hi, rollouts, stream, ref_lane):
    """Lane l replays rollout lo + l (of ``replay.Rollouts``); lanes past hi repeat the last one, and
    nothing reads them."""
    X0, C0s, libm_in, sigma_in, stream_in, ref_in = rollouts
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
def _write_out(S, n, held, lo, hi, T, steps, t_end, out):
    """Each rollout's outcome into ``out`` (``replay.Outputs``); t_end: the steps the block ran."""
    hit_out, best_out, best_step_out = out.hit_step, out.best, out.best_step
    div_out, decided_out, ran_out = out.divergence_step, out.decided_step, out.steps_run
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
    """Row r of the rollouts' x_next and C."""
    xn, c = _layout(n).x_next, _layout(n).c
    for lane in range(hi - lo):
        k = lo + lane
        for i in range(n):
            xs_out[k, r, i] = S[xn + i, lane]
            for j in range(n):
                C_out[k, r, i, j] = S[c + i * n + j, lane]


@jit(forceinline=True, cache=False)
def _record_reach(S, n, lo, hi, r, test, out):
    """Row r of the rollouts' paths: x, C, θ = centre + half · x_next (eq 11, as ReachDriver), p, |p − target|
    (``test``: a ``replay.ReachTest``; ``out``: ``replay.Outputs``)."""
    centre, half, target = test.centre, test.half, test.target
    q_out, ee_out, err_out = out.joint_angles, out.ee, out.error
    xn, fk = _layout(n).x_next, _layout(n).fk
    _record_common(S, n, lo, hi, r, out.x, out.C)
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
def _record_circle(S, n, lo, hi, r, t, test, chain, last_uncounted, out):
    """Row r at step t: x, C, θ as CircleDriver.readout (θ1 = q1(0) + ω t, θ2 = arccos of the last
    non-degenerate triangle, else its start value), p in the world frame, the window's mse (inf
    before a full rotation or with an uncounted step in the window, as CircleTask.evaluate)
    (``test``: a ``replay.CircleTest``; ``out``: ``replay.Outputs``)."""
    q_start, omega, T = test.q_start, test.omega, test.T
    q_out, ee_out, err_out = out.joint_angles, out.ee, out.error
    cos_row, fk, window = _layout(n).cos_row, _layout(n).fk, _layout(n).window
    elbow_set = _replay_layout(n, 2).elbow_set
    _record_common(S, n, lo, hi, r, out.x, out.C)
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
