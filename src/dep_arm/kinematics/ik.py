"""Inverse kinematics: damped least squares from seeded starts, then a polish that makes the answer
the same bits on every machine (the start pose becomes x0, the initial DEP state, and DEP is chaotic)."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from dep_arm.errors import OutOfReachError, ParameterError
from dep_arm.kinematics.workspace import SAMPLE_SEED, as_position, check_reachable, reach_message

if TYPE_CHECKING:
    from dep_arm.kinematics.arm import Arm

#: The IK polish (:func:`polish`): at most this many Gauss-Newton steps, a central-difference step
#: of this size [rad] for the Jacobian, and this damping [m²] (it only matters near singularities).
POLISH_ITERATIONS = 12
POLISH_FD_STEP = 1e-6
POLISH_DAMPING = 1e-12


def solve_ik(arm: Arm, position, seeds=16, tol: float = 1e-6, max_iter: int = 200) -> np.ndarray:
    """Joint angles θ (n,) [rad] within the limits that put the ee at `position` (3,) [m].

    Damped least squares from each seed (an int k: the joint-range centre plus k − 1 seeded
    random poses, then up to 8k when none converges; or an array (k, n) [rad]); of the
    solutions within `tol` [m], the one nearest the joint-range centre in range-normalised
    distance |(θ − centre) / half_range|. Deterministic.

    Raises:
        OutOfReachError: outside the workspace, or no seed converged.
    """
    target = as_position(position)
    check_reachable(arm, target, tol)
    centre, half_range = arm.joint_centre, arm.joint_half_range
    starts = ik_seeds(arm, seeds)
    first = int(seeds) if isinstance(seeds, (int, np.integer)) else len(starts)
    best, best_score, closest = None, math.inf, math.inf
    for k, seed in enumerate(starts):
        if k == first and best is not None:
            break  # the extra seeds are only for targets the first ones miss
        theta, err = dls(arm, arm.clamp(seed), target, tol, max_iter)
        closest = min(closest, err)
        score = float(np.linalg.norm((theta - centre) / half_range))
        if err < tol and score < best_score:
            best, best_score = theta, score
    if best is None:
        raise OutOfReachError(
            reach_message(arm, target, f"inverse kinematics did not converge (closest {closest:.3g} m)")
        )
    return polish(arm, best, target)


def ik_seeds(arm: Arm, seeds) -> np.ndarray:
    """IK starts (k, n) [rad]: an array as given, or a count: the joint-range centre, then
    seeded uniform random poses (extended to 8× the count when none of the first converge)."""
    if isinstance(seeds, (int, np.integer)):
        if seeds < 1:
            raise ParameterError("seeds", seeds, "must be a count >= 1 or an array (k, n) of θ [rad]")
        rng = np.random.default_rng(SAMPLE_SEED)
        random = rng.uniform(arm.lower, arm.upper, size=(8 * int(seeds) - 1, arm.n_joints))
        return np.vstack([arm.joint_centre, random])
    return np.asarray(seeds, dtype=float).reshape(-1, arm.n_joints)


def dls(arm: Arm, theta: np.ndarray, target: np.ndarray, tol: float, max_iter: int):
    """Damped least squares from θ; returns (θ, final error [m]).

    Damping λ² = |e|² + 1e-6 m² (Sugihara 2011): large far away, where steps must be cautious,
    vanishing at the solution, where the step becomes Gauss-Newton and converges fast.
    A step that does not reduce the error is halved.
    """
    pos, jac = arm.position_jacobian(theta)
    err = target - pos
    norm = float(np.linalg.norm(err))
    for _ in range(max_iter):
        if norm < tol:
            break
        step = jac.T @ np.linalg.solve(jac @ jac.T + (norm**2 + 1e-6) * np.eye(3), err)
        for _ in range(20):
            cand = arm.clamp(theta + step)
            cpos, cjac = arm.position_jacobian(cand)
            cnorm = float(np.linalg.norm(target - cpos))
            if cnorm < norm:
                break
            step *= 0.5
        else:
            break  # stuck at a local minimum of the error, e.g. against a joint limit
        theta, pos, jac, norm = cand, cpos, cjac, cnorm
        err = target - pos
    return theta, norm


def polish(arm: Arm, theta: np.ndarray, target: np.ndarray) -> np.ndarray:
    """θ refined to full precision with arithmetic that is the same on every machine.

    Why: the start pose's θ becomes x0, the initial DEP state, and DEP is chaotic. The DLS above
    uses LAPACK, BLAS and Pinocchio (libm), whose last bits differ between CPUs (measured: an
    Intel Xeon and an AMD Zen 2 gave x0 several ulps apart for the same start), and stops within
    ``tol``. So its answer is first rounded to a grid of 2^-30 rad (~1e-9; two machines then
    disagree only if their DLS answers straddle a grid point, ~1e-6 of the time), then refined
    by damped Gauss-Newton steps on the kernels' forward kinematics (own sin and cos) with
    every sum in a fixed order (:mod:`dep_arm.numerics.fixed_order`), while the error shrinks.
    """
    from dep_arm.numerics.fixed_order import matmul, matvec, norm, solve3

    chain = arm.chain
    theta = arm.clamp(np.round(np.asarray(theta, dtype=float) * 2.0**30) / 2.0**30)
    residual = target - chain.position(theta)
    error = norm(residual)
    h = POLISH_FD_STEP
    for _ in range(POLISH_ITERATIONS):
        if error == 0.0:
            break
        probes = np.concatenate([theta + h * np.eye(arm.n_joints), theta - h * np.eye(arm.n_joints)])
        ee = chain.positions(probes)
        jac = ((ee[: arm.n_joints] - ee[arm.n_joints :]) / (2.0 * h)).T  # (3, n), central differences
        system = matmul(jac, jac.T) + POLISH_DAMPING * np.eye(3)
        candidate = arm.clamp(theta + matvec(jac.T, solve3(system, residual)))
        candidate_residual = target - chain.position(candidate)
        candidate_error = norm(candidate_residual)
        if not candidate_error < error:
            break
        theta, residual, error = candidate, candidate_residual, candidate_error
    return theta
