"""The coverage kernel: every candidate's whole reach rollout, cells marked as they are reached.

A cell counts as reached at step t when the end effector is within ``tol`` of its centre —
exactly the reach task of paper §2.4 with the cell centre as target. So the first candidate
(grid order) to reach a cell and its step are what ``dep-arm reach`` would report for that
target, and the earliest step over all candidates is what ``--objective fastest`` would.
"""

from __future__ import annotations

import math

import numpy as np

from dep_arm.dep import C_RESET_STEP
from dep_arm.engine.arguments import chain_arrays, dep_constants, joint_arrays
from dep_arm.numerics.jit import jit, parallel_jit, prange
from dep_arm.kinematics.chain import chain_position
from dep_arm.engine.scalar import _dep_step

NEVER = np.iinfo(np.int64).max


def coverage_kernel(C0s, x0, dep, steps, joints, chain, origin, e_u, e_v, resolution, half_cells, tol, workers):
    """Per cell of a (2N+1)² map (N = ``half_cells``), centres at origin + (i−N, j−N)·resolution:

    first_candidate, first_step: the lowest candidate index (0-based) reaching the cell and
    its first step; fastest_candidate, fastest_step: the fewest steps over all candidates,
    ties to the lower index. NEVER / -1 where nothing reaches the cell.
    """
    maps = coverage_kernel_multi(C0s, x0, dep, steps, joints, chain, origin, e_u, e_v, resolution, half_cells,
                                 [tol], workers)
    return tuple(m[0] for m in maps[:4])


def coverage_kernel_multi(C0s, x0, dep, steps, joints, chain, origin, e_u, e_v, resolution, half_cells, tols,
                          workers, *, keep=0):
    """:func:`coverage_kernel` for each tolerance of ``tols`` (maps with a leading axis, (T, side,
    side)), and kept_candidate, kept_step (T, side, side, keep): per cell the ``keep`` candidates
    with the fewest steps to it, each at its first step there, ties to the lower index; -1 /
    NEVER past the end of a shorter list. Each tolerance is tested on its own (the reference)."""
    tols = np.array([float(t) for t in np.atleast_1d(tols)])
    kc, ks, maps = [], [], []
    for tol in tols:
        out = _coverage_kernel(C0s, x0, *dep_constants(dep), steps, *joint_arrays(joints), *chain_arrays(chain),
                               origin, e_u, e_v, resolution, half_cells, tol, workers, int(keep))
        maps.append(out[:4])
        kc.append(out[4])
        ks.append(out[5])
    return (*(np.stack([m[i] for m in maps]) for i in range(4)), np.stack(kc), np.stack(ks))


@jit
def _keep(kept_c, kept_s, a, b, k, t):
    """(t, k) into the sorted list of cell (a, b) if it is among the smallest (k is new there)."""
    K = kept_c.shape[2]
    q = K
    while q > 0 and (kept_s[a, b, q - 1] > t or (kept_s[a, b, q - 1] == t and kept_c[a, b, q - 1] > k)):
        q -= 1
    if q == K:
        return
    for r in range(K - 1, q, -1):
        kept_s[a, b, r], kept_c[a, b, r] = kept_s[a, b, r - 1], kept_c[a, b, r - 1]
    kept_s[a, b, q], kept_c[a, b, q] = t, k


@jit
def _advance(t, C, C_hat, x_prev, x, x_next, y, theta, p, c_reset, tau, kappa, rho, h, centre, half,
             joint_origin, joint_rot, joint_axis, joint_index, ee_offset):
    """Step t of one candidate's reach rollout: the C reset, DEP, the reach driver (θ = centre + half·x),
    forward kinematics into p [m]."""
    if c_reset and t == C_RESET_STEP + 1:
        C[:, :] = 0.0
    _dep_step(x_prev, x, x_next, C, C_hat, y, tau, kappa, rho, h)
    for i in range(x_next.shape[0]):
        theta[i] = centre[i] + half[i] * x_next[i]
    chain_position(theta, joint_origin, joint_rot, joint_axis, joint_index, ee_offset, p)


@jit
def _cell_range(p, origin, e_u, e_v, resolution, half_cells, tol):
    """(i_lo, i_hi, j_lo, j_hi): the cells (−N … N) whose centre may lie within tol of p, by its
    in-plane coordinates [cells]; each is then tested exactly (:func:`_within`)."""
    d0, d1, d2 = p[0] - origin[0], p[1] - origin[1], p[2] - origin[2]
    u = (d0 * e_u[0] + d1 * e_u[1] + d2 * e_u[2]) / resolution
    v = (d0 * e_v[0] + d1 * e_v[1] + d2 * e_v[2]) / resolution
    r = tol / resolution
    return (max(-half_cells, math.ceil(u - r)), min(half_cells, math.floor(u + r)),
            max(-half_cells, math.ceil(v - r)), min(half_cells, math.floor(v + r)))


@jit
def _within(p, i, j, origin, e_u, e_v, resolution, tol):
    """The exact reach test in metres, as ReachTask: |p − centre(i, j)| <= tol."""
    cu = origin[0] + i * resolution * e_u[0] + j * resolution * e_v[0]
    cv = origin[1] + i * resolution * e_u[1] + j * resolution * e_v[1]
    cw = origin[2] + i * resolution * e_u[2] + j * resolution * e_v[2]
    return math.sqrt((p[0] - cu) ** 2 + (p[1] - cv) ** 2 + (p[2] - cw) ** 2) <= tol


@parallel_jit
def _coverage_kernel(C0s, x0, tau, kappa, rho, h, c_reset, steps, centre, half,
                     joint_origin, joint_rot, joint_axis, joint_index, ee_offset,
                     origin, e_u, e_v, resolution, half_cells, tol, workers, keep):
    K, n = C0s.shape[0], x0.shape[0]
    side = 2 * half_cells + 1
    first_step = np.full((workers, side, side), NEVER, dtype=np.int64)
    first_cand = np.full((workers, side, side), -1, dtype=np.int64)
    fast_step = np.full((workers, side, side), NEVER, dtype=np.int64)
    fast_cand = np.full((workers, side, side), -1, dtype=np.int64)
    kept_step = np.full((workers, side, side, keep), NEVER, dtype=np.int64)
    kept_cand = np.full((workers, side, side, keep), -1, dtype=np.int64)
    last_cand = np.full((workers, side, side), -1, dtype=np.int64)  # the last candidate kept, per cell
    per_worker = (K + workers - 1) // workers
    for w in prange(workers):
        C, C_hat = np.empty((n, n)), np.empty((n, n))
        x_prev, x, x_next = np.empty(n), np.empty(n), np.empty(n)
        y, theta, p = np.empty(n), np.empty(n), np.empty(3)
        for k in range(w * per_worker, min(K, (w + 1) * per_worker)):
            C[:, :] = C0s[k]
            x_prev[:], x[:], x_next[:] = x0, x0, x0
            for t in range(1, steps + 1):
                _advance(t, C, C_hat, x_prev, x, x_next, y, theta, p, c_reset, tau, kappa, rho, h, centre, half,
                         joint_origin, joint_rot, joint_axis, joint_index, ee_offset)
                i_lo, i_hi, j_lo, j_hi = _cell_range(p, origin, e_u, e_v, resolution, half_cells, tol)
                for i in range(i_lo, i_hi + 1):
                    for j in range(j_lo, j_hi + 1):
                        if not _within(p, i, j, origin, e_u, e_v, resolution, tol):
                            continue
                        a, b = i + half_cells, j + half_cells
                        if first_cand[w, a, b] < 0:
                            first_cand[w, a, b], first_step[w, a, b] = k, t
                        if t < fast_step[w, a, b]:
                            fast_cand[w, a, b], fast_step[w, a, b] = k, t
                        # Candidates run one after another: a cell's first visit by k is when k is new there.
                        if keep > 0 and last_cand[w, a, b] != k:
                            last_cand[w, a, b] = k
                            _keep(kept_cand[w], kept_step[w], a, b, k, t)
    # Merge workers: they hold increasing candidate ranges, so the first worker wins ties.
    out_first_step, out_first_cand = first_step[0].copy(), first_cand[0].copy()
    out_fast_step, out_fast_cand = fast_step[0].copy(), fast_cand[0].copy()
    out_kept_step, out_kept_cand = kept_step[0].copy(), kept_cand[0].copy()
    for w in range(1, workers):
        for a in range(side):
            for b in range(side):
                if out_first_cand[a, b] < 0 and first_cand[w, a, b] >= 0:
                    out_first_cand[a, b], out_first_step[a, b] = first_cand[w, a, b], first_step[w, a, b]
                if fast_step[w, a, b] < out_fast_step[a, b]:
                    out_fast_cand[a, b], out_fast_step[a, b] = fast_cand[w, a, b], fast_step[w, a, b]
                for q in range(keep):
                    if kept_cand[w, a, b, q] >= 0:
                        _keep(out_kept_cand, out_kept_step, a, b, kept_cand[w, a, b, q], kept_step[w, a, b, q])
    return out_first_cand, out_first_step, out_fast_cand, out_fast_step, out_kept_cand, out_kept_step


def reached_cells(C0s, x0, dep, steps, joints, chain, origin, e_u, e_v, resolution, half_cells, tol, workers):
    """Which cells each candidate reaches: (K, side, side) bool, the incidence behind a coverage map
    (its first candidate of a cell is the lowest k reaching it; tested). For the basin measures."""
    return _reached_cells(C0s, x0, *dep_constants(dep), steps, *joint_arrays(joints), *chain_arrays(chain),
                          origin, e_u, e_v, resolution, half_cells, tol, workers)


@parallel_jit
def _reached_cells(C0s, x0, tau, kappa, rho, h, c_reset, steps, centre, half,
                   joint_origin, joint_rot, joint_axis, joint_index, ee_offset,
                   origin, e_u, e_v, resolution, half_cells, tol, workers):
    K, n = C0s.shape[0], x0.shape[0]
    side = 2 * half_cells + 1
    reached = np.zeros((K, side, side), dtype=np.bool_)
    per_worker = (K + workers - 1) // workers
    for w in prange(workers):
        C, C_hat = np.empty((n, n)), np.empty((n, n))
        x_prev, x, x_next = np.empty(n), np.empty(n), np.empty(n)
        y, theta, p = np.empty(n), np.empty(n), np.empty(3)
        for k in range(w * per_worker, min(K, (w + 1) * per_worker)):
            C[:, :] = C0s[k]
            x_prev[:], x[:], x_next[:] = x0, x0, x0
            for t in range(1, steps + 1):
                _advance(t, C, C_hat, x_prev, x, x_next, y, theta, p, c_reset, tau, kappa, rho, h, centre, half,
                         joint_origin, joint_rot, joint_axis, joint_index, ee_offset)
                i_lo, i_hi, j_lo, j_hi = _cell_range(p, origin, e_u, e_v, resolution, half_cells, tol)
                for i in range(i_lo, i_hi + 1):
                    for j in range(j_lo, j_hi + 1):
                        if _within(p, i, j, origin, e_u, e_v, resolution, tol):
                            reached[k, i + half_cells, j + half_cells] = True
    return reached
