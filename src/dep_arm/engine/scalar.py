"""Straightforward compiled search kernels: one candidate per thread, every step simulated.

These are the batched search rollouts written as close to the reference (``dep.dep_step``,
``drivers``, ``tasks``) as compiled code allows — the same operations in the same order and the
same tanh and arccos (sin and cos of the forward kinematics: :mod:`dep_arm.numerics.fastmath`),
so the DEP trajectories are bit-identical to the reference's. The DEP step is
:func:`dep_arm.dep_kernel.dep_step`, the one the null models and the body share. The SIMD engine
(the ``simd`` package) is the fast one, with its own lane-wise step; written the straightforward
way, this engine is the independent compiled cross-check of it (both take the same arguments and
are tested equal to the reference and to each other).
"""

from __future__ import annotations

import math

import numpy as np

from dep_arm.numerics.jit import jit, parallel_jit, prange
from dep_arm.dep import C_RESET_STEP
from dep_arm.dep_kernel import dep_step as _dep_step  # also engine.scalar_coverage's
from dep_arm.drivers import DEGENERATE_SPEED, rotation_steps
from dep_arm.engine.arguments import chain_arrays, dep_constants, joint_arrays
from dep_arm.kinematics.chain import chain_position
from dep_arm.numerics.fastmath import fixed_acos


@jit
def _elbow_angle(x_prev, x, x_next, previous, miss, floor):
    """Eq 12's θ2 = arccos((b² + c² − a²)/(2bc)) and whether the triangle is degenerate, as
    ``drivers.CircleDriver.elbow_angle`` under the "miss" (``miss``, with the motion floor ``floor``
    [DEP units/step], 0 for none) or "hold" rule; a degenerate triangle gives ``previous``."""
    b2, c2, a2 = 0.0, 0.0, 0.0
    for i in range(x.shape[0]):
        b2 += (x_next[i] - x[i]) ** 2
        c2 += (x[i] - x_prev[i]) ** 2
        a2 += (x_next[i] - x_prev[i]) ** 2
    b, c = math.sqrt(b2), math.sqrt(c2)
    if not miss and (b < DEGENERATE_SPEED or c < DEGENERATE_SPEED):
        return previous, True
    if b2 == 0.0 or c2 == 0.0 or b < floor or c < floor:
        return previous, True
    cos_angle = (b2 + c2 - a2) / (2.0 * b * c)
    if not math.isfinite(cos_angle):
        return previous, True
    return fixed_acos(min(1.0, max(-1.0, cos_angle))), False


def reach_search(C0s, x0, dep, steps, joints, chain, target, tol):
    """As :func:`dep_arm.engine.simd.reach.reach_search` (same arguments, same results)."""
    return _reach_kernel(C0s, x0, *dep_constants(dep), steps, *joint_arrays(joints), *chain_arrays(chain), target, tol)


def circle_search(C0s, x0, dep, steps, q_start, omega, chain, axis_origin, axis_dir, radius, tol, miss=True, *,
                  min_motion=0.0):
    """As :func:`dep_arm.engine.simd.circle.circle_search` (same arguments, same results)."""
    return _circle_kernel(C0s, x0, *dep_constants(dep), steps, q_start, omega, rotation_steps(omega),
                          *chain_arrays(chain), axis_origin, axis_dir, radius, tol, miss, float(min_motion))


def trace_candidates(circle, C0s, x0, dep, steps, every, joints, q_start, omega, chain, miss=True, *,
                     min_motion=0.0):
    """DEP-space and end-effector paths of every candidate at steps 0, every, 2·every, …

    Returns x (K, m, n) and ee (K, m, 3) with m = steps // every + 1. ``circle`` selects the
    circle driver (eq 12) instead of the reach driver (eq 11).
    """
    return _trace_kernel(circle, C0s, x0, *dep_constants(dep), steps, every, *joint_arrays(joints), q_start, omega,
                         *chain_arrays(chain), miss, float(min_motion))


@parallel_jit
def _reach_kernel(C0s, x0, tau, kappa, rho, h, c_reset, steps, centre, half,
                  joint_origin, joint_rot, joint_axis, joint_index, ee_offset, target, tol):
    K, n = C0s.shape[0], x0.shape[0]
    hit_step = np.full(K, -1, dtype=np.int64)
    best = np.full(K, np.inf)
    for k in prange(K):
        C = C0s[k].copy()
        C_hat = np.empty((n, n))
        x_prev, x, x_next = x0.copy(), x0.copy(), x0.copy()
        y, theta, p = np.empty(n), np.empty(n), np.empty(3)
        for t in range(1, steps + 1):
            if c_reset and t == C_RESET_STEP + 1:  # the state after C_RESET_STEP steps has C zeroed
                C[:, :] = 0.0
            _dep_step(x_prev, x, x_next, C, C_hat, y, tau, kappa, rho, h)
            for i in range(n):
                theta[i] = centre[i] + half[i] * x_next[i]
            chain_position(theta, joint_origin, joint_rot, joint_axis, joint_index, ee_offset, p)
            d = math.sqrt((p[0] - target[0]) ** 2 + (p[1] - target[1]) ** 2 + (p[2] - target[2]) ** 2)
            if d < best[k]:
                best[k] = d
            if d <= tol:
                hit_step[k] = t
                break
    return hit_step, best


@parallel_jit
def _circle_kernel(C0s, x0, tau, kappa, rho, h, c_reset, steps, q_start, omega, T,
                   joint_origin, joint_rot, joint_axis, joint_index, ee_offset,
                   axis_origin, axis_dir, radius, tol, miss, floor):
    K, n = C0s.shape[0], x0.shape[0]
    hit_step = np.full(K, -1, dtype=np.int64)
    best = np.full(K, np.inf)
    mse_at_hit = np.full(K, np.inf)
    for k in prange(K):
        C = C0s[k].copy()
        C_hat = np.empty((n, n))
        x_prev, x, x_next = x0.copy(), x0.copy(), x0.copy()
        y, p = np.empty(n), np.empty(3)
        theta = q_start.copy()
        window = np.zeros(T)  # squared radius errors of the last T steps, a ring buffer
        for t in range(1, steps + 1):
            if c_reset and t == C_RESET_STEP + 1:
                C[:, :] = 0.0
            _dep_step(x_prev, x, x_next, C, C_hat, y, tau, kappa, rho, h)
            theta[0] = q_start[0] + omega * t
            theta[1], degenerate = _elbow_angle(x_prev, x, x_next, theta[1], miss, floor)
            chain_position(theta, joint_origin, joint_rot, joint_axis, joint_index, ee_offset, p)
            d0, d1, d2 = p[0] - axis_origin[0], p[1] - axis_origin[1], p[2] - axis_origin[2]
            along = d0 * axis_dir[0] + d1 * axis_dir[1] + d2 * axis_dir[2]
            r0, r1, r2 = d0 - along * axis_dir[0], d1 - along * axis_dir[1], d2 - along * axis_dir[2]
            window[t % T] = (math.sqrt(r0 * r0 + r1 * r1 + r2 * r2) - radius) ** 2
            if miss and degenerate:  # "miss": a degenerate step's error is infinite (tasks.CircleTask)
                window[t % T] = math.inf
            if t >= T:
                # A fresh sum every step, oldest first as tasks.CircleTask: no drift, no numpy order.
                total = 0.0
                for i in range(1, T + 1):
                    total += window[(t + i) % T]
                mse = total / T
                if mse < best[k]:
                    best[k] = mse
                if mse < tol:
                    hit_step[k] = t
                    mse_at_hit[k] = mse
                    break
    return hit_step, best, mse_at_hit


@parallel_jit
def _trace_kernel(circle, C0s, x0, tau, kappa, rho, h, c_reset, steps, every, centre, half,
                  q_start, omega, joint_origin, joint_rot, joint_axis, joint_index, ee_offset, miss, floor):
    K, n = C0s.shape[0], x0.shape[0]
    m = steps // every + 1
    xs = np.empty((K, m, n))
    ees = np.empty((K, m, 3))
    for k in prange(K):
        C = C0s[k].copy()
        C_hat = np.empty((n, n))
        x_prev, x, x_next = x0.copy(), x0.copy(), x0.copy()
        y, p = np.empty(n), np.empty(3)
        theta = q_start.copy()
        for t in range(steps + 1):
            if t > 0:
                if c_reset and t == C_RESET_STEP + 1:
                    C[:, :] = 0.0
                _dep_step(x_prev, x, x_next, C, C_hat, y, tau, kappa, rho, h)
            if circle:  # every step: a degenerate triangle holds the previous θ2 (for display)
                theta[0] = q_start[0] + omega * t
                theta[1] = _elbow_angle(x_prev, x, x_next, theta[1], miss, floor)[0]
            if t % every:
                continue
            if not circle:
                for i in range(n):
                    theta[i] = centre[i] + half[i] * x_next[i]
            chain_position(theta, joint_origin, joint_rot, joint_axis, joint_index, ee_offset, p)
            xs[k, t // every] = x_next
            ees[k, t // every] = p
    return xs, ees
