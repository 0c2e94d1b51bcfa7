"""One reach rollout's whole path, compiled: the reference stepper's states without its Python loop.

:func:`dep_arm.rollout.simulate` steps DEP in Python (~15 µs a step) to re-run a solution before it is
reported. :func:`reach_path` returns the same DEP path as arrays — x^{t+1}, C^t and the reach
driver's joint angles θ_t = centre + half_range · x^{t+1} (eq 11) for t = 0 … steps — from the
scalar engine's DEP step (:func:`dep_arm.engine.scalar._dep_step`: the reference's operations in
the reference's order, so the same numbers bit for bit; tested through
:func:`dep_arm.atlas.reach.reference_rollout`). What a rollout does with the angles (Pinocchio's
FK, the task's test) is left to the caller, exactly as the reference does it.
"""

from __future__ import annotations

import numpy as np

from dep_arm.dep import C_RESET_STEP
from dep_arm.engine.arguments import dep_constants, joint_arrays
from dep_arm.engine.scalar import _dep_step
from dep_arm.errors import ParameterError
from dep_arm.numerics.jit import jit


def reach_path(C0, x0, dep, steps: int, joints) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(x, C, theta): x^{t+1} (steps + 1, n), C^t (steps + 1, n, n) and θ_t (steps + 1, n) [rad] of one
    reach rollout from x^{-1} = x^0 = x^1 = x0 with C^0 = C0 (row 0: the initial state)."""
    C0 = np.ascontiguousarray(C0, dtype=np.float64)
    x0 = np.ascontiguousarray(x0, dtype=np.float64)
    n = x0.shape[0]
    if x0.ndim != 1 or C0.shape != (n, n):
        raise ParameterError("C0", C0.shape, f"must have shape (n, n) with n = len(x0) = {n}")
    if isinstance(steps, bool) or int(steps) != steps or steps < 0:
        raise ParameterError("steps", steps, "must be a whole number of steps ≥ 0")
    tau, kappa, rho, h, c_reset = dep_constants(dep)
    centre, half = joint_arrays(joints)
    x = np.empty((int(steps) + 1, n))
    C = np.empty((int(steps) + 1, n, n))
    theta = np.empty((int(steps) + 1, n))
    _reach_path(C0, x0, tau, kappa, rho, h, c_reset, int(steps), np.ascontiguousarray(centre, dtype=np.float64),
                np.ascontiguousarray(half, dtype=np.float64), x, C, theta)
    return x, C, theta


@jit
def _reach_path(C0, x0, tau, kappa, rho, h, c_reset, steps, centre, half, x_out, C_out, theta_out):
    n = x0.shape[0]
    C, C_hat = C0.copy(), np.empty((n, n))
    x_prev, x, x_next, y = x0.copy(), x0.copy(), x0.copy(), np.empty(n)
    x_out[0] = x0
    C_out[0] = C0
    for i in range(n):
        theta_out[0, i] = centre[i] + half[i] * x0[i]
    for t in range(1, steps + 1):
        if c_reset and t == C_RESET_STEP + 1:  # the state after C_RESET_STEP steps has C zeroed
            C[:, :] = 0.0
        _dep_step(x_prev, x, x_next, C, C_hat, y, tau, kappa, rho, h)
        x_out[t] = x_next
        C_out[t] = C
        for i in range(n):
            theta_out[t, i] = centre[i] + half[i] * x_next[i]
