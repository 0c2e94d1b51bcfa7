"""The null models' compiled path: every candidate's reach rollout under a rule of :mod:`dep_arm.rules`,
with the reach protocol's targets tested and the coverage cells marked in the same pass.

One candidate per worker loop (straightforward, like :mod:`dep_arm.engine.scalar`): the DEP-like
rules perform the reference steppers' operations in their order (:mod:`dep_arm.dep_kernel`'s eq 8,
or its replacement written out elementwise, then its eqs 6 and 7), so their
states are the reference's bit for bit; "random" draws :func:`dep_arm.rules.uniform`'s numbers with
the same integer arithmetic. Poses go through the kernels' forward kinematics
(:func:`dep_arm.kinematics.chain.chain_position`), within ~1e-16 m of Pinocchio's.

A deterministic candidate whose state (x_prev, x, x_next, C) repeats a snapshot exactly can only
revisit poses it has already tested, so it is finished there (``cycles``; the results are those of
running every step, tested).
"""

from __future__ import annotations

import math

import numpy as np

from dep_arm.dep_kernel import activate, dep_step, normalise, shift
from dep_arm.engine.arguments import chain_arrays, dep_constants, joint_arrays
from dep_arm.errors import ParameterError
from dep_arm.kinematics.chain import chain_position
from dep_arm.numerics.jit import jit, parallel_jit, prange
from dep_arm.rules import check_rule

#: Steps between the snapshots a candidate's state is compared with.
SNAPSHOT = 256


@jit
def _splitmix64(z):
    z = z + np.uint64(0x9E3779B97F4A7C15)
    z = (z ^ (z >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
    z = (z ^ (z >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
    return z ^ (z >> np.uint64(31))


@jit
def _uniform(seed, candidate, step, joint):
    """:func:`dep_arm.rules.uniform`, bit for bit."""
    z = _splitmix64(np.uint64(seed))
    z = _splitmix64(z ^ np.uint64(candidate))
    z = _splitmix64(z ^ np.uint64(step))
    z = _splitmix64(z ^ np.uint64(joint))
    return float(z >> np.uint64(11)) * (1.0 / 9007199254740992.0)


@jit(forceinline=True, cache=False)  # inlined: as a called function the kernel ran 2-6 % slower
def _rule_step(rule, x_prev, x, x_next, C, C_hat, y, tau, kappa, rho, h):
    """In place, one step of rule 0 (DEP, eq 8), 1 (C frozen) or 2 (Hebbian), then eqs 6 and 7."""
    if rule == 0:
        dep_step(x_prev, x, x_next, C, C_hat, y, tau, kappa, rho, h)
        return
    if rule == 2:
        n = x.shape[0]
        for i in range(n):
            for j in range(n):
                C[i, j] = C[i, j] + x_next[i] * x[j] / tau
    normalise(C, C_hat, kappa, rho)
    activate(C_hat, x_next, h, y)
    shift(x_prev, x, x_next, y)


@jit
def _same_state(x_prev, x, x_next, C, snap):
    n = x.shape[0]
    r = 0
    for v in (x_prev, x, x_next):
        for i in range(n):
            if v[i] != snap[r]:
                return False
            r += 1
    for i in range(n):
        for j in range(n):
            if C[i, j] != snap[r]:
                return False
            r += 1
    return True


@jit
def _take_snapshot(x_prev, x, x_next, C, snap):
    n = x.shape[0]
    r = 0
    for v in (x_prev, x, x_next):
        for i in range(n):
            snap[r] = v[i]
            r += 1
    for i in range(n):
        for j in range(n):
            snap[r] = C[i, j]
            r += 1


@parallel_jit
def _null_kernel(rule, C0s, x0, tau, kappa, rho, h, steps, centre, half, lower, upper, seed,
                 joint_origin, joint_rot, joint_axis, joint_index, ee_offset, targets, tol,
                 origin, e_u, e_v, resolution, half_cells, cover_tols, workers, cycles, first_index):
    K, n, M = C0s.shape[0], x0.shape[0], targets.shape[0]
    side = 2 * half_cells + 1
    L = cover_tols.shape[0]
    first_cand = np.full((workers, M), -1, dtype=np.int64)
    first_step = np.full((workers, M), -1, dtype=np.int64)
    covered = np.zeros((workers, L, side, side), dtype=np.bool_)
    steps_run = np.zeros(K, dtype=np.int64)
    per_worker = (K + workers - 1) // workers
    for w in prange(workers):
        C, C_hat = np.empty((n, n)), np.empty((n, n))
        x_prev, x, x_next = np.empty(n), np.empty(n), np.empty(n)
        y, theta, p = np.empty(n), np.empty(n), np.empty(3)
        snap = np.empty(3 * n + n * n)
        remaining = M
        for k in range(w * per_worker, min(K, (w + 1) * per_worker)):
            C[:, :] = C0s[k]
            x_prev[:], x[:], x_next[:] = x0, x0, x0
            snap[:] = np.nan
            t = 0
            while t < steps:
                t += 1
                if rule == 3:
                    for i in range(n):
                        theta[i] = lower[i] + (upper[i] - lower[i]) * _uniform(seed, first_index + k, t, i)
                else:
                    _rule_step(rule, x_prev, x, x_next, C, C_hat, y, tau, kappa, rho, h)
                    for i in range(n):
                        theta[i] = centre[i] + half[i] * x_next[i]
                chain_position(theta, joint_origin, joint_rot, joint_axis, joint_index, ee_offset, p)
                if remaining > 0:
                    for m in range(M):
                        if first_cand[w, m] < 0:
                            d = math.sqrt(((p[0] - targets[m, 0]) ** 2 + (p[1] - targets[m, 1]) ** 2)
                                          + (p[2] - targets[m, 2]) ** 2)
                            if d <= tol:
                                first_cand[w, m] = k
                                first_step[w, m] = t
                                remaining -= 1
                d0, d1, d2 = p[0] - origin[0], p[1] - origin[1], p[2] - origin[2]
                u = (d0 * e_u[0] + d1 * e_u[1] + d2 * e_u[2]) / resolution
                v = (d0 * e_v[0] + d1 * e_v[1] + d2 * e_v[2]) / resolution
                for q in range(L):
                    r = cover_tols[q] / resolution
                    for i in range(max(-half_cells, math.ceil(u - r)), min(half_cells, math.floor(u + r)) + 1):
                        for j in range(max(-half_cells, math.ceil(v - r)), min(half_cells, math.floor(v + r)) + 1):
                            a, b = i + half_cells, j + half_cells
                            if covered[w, q, a, b]:
                                continue
                            cu = origin[0] + i * resolution * e_u[0] + j * resolution * e_v[0]
                            cv = origin[1] + i * resolution * e_u[1] + j * resolution * e_v[1]
                            cw = origin[2] + i * resolution * e_u[2] + j * resolution * e_v[2]
                            if math.sqrt((p[0] - cu) ** 2 + (p[1] - cv) ** 2 + (p[2] - cw) ** 2) <= cover_tols[q]:
                                covered[w, q, a, b] = True
                if cycles and rule != 3:
                    if _same_state(x_prev, x, x_next, C, snap):
                        break  # every later pose is one this candidate has already tested
                    if t % SNAPSHOT == 0:
                        _take_snapshot(x_prev, x, x_next, C, snap)
            steps_run[k] = t
    out_cand, out_step = first_cand[0].copy(), first_step[0].copy()
    out_cover = covered[0].copy()
    for w in range(1, workers):
        for m in range(M):
            if out_cand[m] < 0 and first_cand[w, m] >= 0:  # workers hold increasing candidate ranges
                out_cand[m], out_step[m] = first_cand[w, m], first_step[w, m]
        out_cover |= covered[w]
    return out_cand, out_step, out_cover, steps_run


def null_rollouts(rule, C0s, x0, dep, steps, joints, lower, upper, chain, targets, tol, *, seed=0,
                  origin=None, e_u=None, e_v=None, resolution=0.02, half_cells=0, cover_tols=(), workers=1,
                  cycles=True, first_index=0):
    """Every candidate of ``C0s`` (K, n, n) from x0 (n,) under ``rule`` (:data:`dep_arm.rules.RULES`).

    Args:
        dep: DepParams (its c_reset must be False); steps [steps]; joints: JointRange (eq 11);
        lower, upper: (n,) joint limits [rad] of the random poses; chain: KinematicChain.
        targets: (M, 3) [m] reach targets, tol [m]: success at |p_t − target| ≤ tol, t ≥ 1.
        origin, e_u, e_v, resolution [m], half_cells: the coverage map's cells (see
            :mod:`dep_arm.coverage.map`); cover_tols: (L,) [m] the ε of each coverage map.
        seed: the random poses' seed; candidate k draws stream first_index + k (its index in the grid
            when C0s is a chunk of it starting at first_index).

    Returns:
        first_candidate (M,): the lowest candidate index (0-based) reaching each target, -1: none;
        first_step (M,): its first hit step; covered (L, 2N+1, 2N+1) bool; steps_run (K,).
    """
    code = check_rule(rule)
    tau, kappa, rho, h, c_reset = dep_constants(dep)
    if c_reset:
        raise ParameterError("c_reset", True, "the null models compare rules on the strict equations only")
    centre, half = joint_arrays(joints)
    targets = np.ascontiguousarray(np.asarray(targets, dtype=np.float64).reshape(-1, 3))
    zero = np.zeros(3)
    origin = zero if origin is None else np.asarray(origin, dtype=np.float64)
    e_u = np.array([1.0, 0, 0]) if e_u is None else np.asarray(e_u, dtype=np.float64)
    e_v = np.array([0, 1.0, 0]) if e_v is None else np.asarray(e_v, dtype=np.float64)
    return _null_kernel(code, np.ascontiguousarray(C0s, dtype=np.float64), np.asarray(x0, dtype=np.float64),
                        tau, kappa, rho, h, int(steps), np.asarray(centre, dtype=np.float64),
                        np.asarray(half, dtype=np.float64), np.asarray(lower, dtype=np.float64),
                        np.asarray(upper, dtype=np.float64), int(seed), *chain_arrays(chain), targets, float(tol),
                        origin, e_u, e_v, float(resolution), int(half_cells),
                        np.asarray(cover_tols, dtype=np.float64).reshape(-1), int(workers), bool(cycles),
                        int(first_index))
