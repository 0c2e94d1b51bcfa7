"""Null models beside DEP (eq 8): what a reach search finds without DEP's plasticity rule.

"DEP reaches 99/100" only says something about DEP if a controller without DEP's structure, given
the same budget (4,096 candidates × 20,000 steps, ~8·10⁷ poses), does worse. Three nulls (paper
Table 1 and DESIGN.md §8), each with its readable reference stepper here and a compiled path
(:mod:`dep_arm.engine.null_models`) tested equal to it:

* ``"random"``: i.i.d. uniform random poses within the joint limits, no DEP at all: candidate k's
  pose at step t ≥ 1 is θ_i = lower_i + (upper_i − lower_i) u, u = :func:`uniform` (seed, k, t, i).
  The start pose is step 0. Space filling with the same number of poses.
* ``"frozen"``: DEP without plasticity: C stays at C0 (eq 8 skipped), x^{t+2} = tanh(Ĉ0 x^{t+1} + h)
  with Ĉ0 = κ C0 / (‖C0‖ + ρ) (eqs 6, 7 unchanged).
* ``"hebbian"``: the Hebbian rule of Table 1, τ Ċ_ij = x_i y_j, in place of eq 8, under the same
  normalisation and activation: the Euler step C^{t+1} = C^t + (x^{t+1} ⊗ x^t) / τ — the output
  y^t = x^{t+1} (post-synaptic) on the row index and the input x^t (pre-synaptic) on the column,
  the placement eq 8 gives its velocities. Table 1's rule has no decay term, so none is added.

``"dep"`` is eq 8 itself (:func:`dep_arm.dep.dep_step`), so one kernel runs all four.
"""

from __future__ import annotations

import numpy as np

from dep_arm.dep import DepState, activate, normalise
from dep_arm.errors import ParameterError
from dep_arm.params import DepParams

#: The rules the null-model kernel knows, in its code order (the index is the kernel's rule code).
RULES = ("dep", "frozen", "hebbian", "random")

_MASK = (1 << 64) - 1


def _splitmix64(z: int) -> int:
    z = (z + 0x9E3779B97F4A7C15) & _MASK
    z = ((z ^ (z >> 30)) * 0xBF58476D1CE4E5B9) & _MASK
    z = ((z ^ (z >> 27)) * 0x94D049BB133111EB) & _MASK
    return z ^ (z >> 31)


def uniform(seed: int, candidate: int, step: int, joint: int) -> float:
    """A uniform number in [0, 1) for (seed, candidate, step, joint): splitmix64 of the four chained,
    its top 53 bits over 2^53. Integer arithmetic only, so the compiled path draws the same numbers."""
    z = _splitmix64(seed & _MASK)
    for value in (candidate, step, joint):
        z = _splitmix64(z ^ (value & _MASK))
    return (z >> 11) * (1.0 / (1 << 53))


def random_pose(seed: int, candidate: int, step: int, lower: np.ndarray, upper: np.ndarray) -> np.ndarray:
    """Candidate ``candidate``'s pose at ``step`` [rad] under the "random" null: uniform within the limits."""
    return np.array([lower[i] + (upper[i] - lower[i]) * uniform(seed, candidate, step, i) for i in range(len(lower))])


def frozen_step(state: DepState, params: DepParams) -> DepState:
    """One step with C frozen: eqs 6 and 7 on C^t, no eq 8 (C^{t+1} = C^t)."""
    y = activate(normalise(state.C, params), state.x_next, params.h)
    return DepState(state.x, state.x_next, y, state.C.copy(), state.t + 1)


def hebbian_step(state: DepState, params: DepParams) -> DepState:
    """One step of Table 1's Hebbian rule: C^{t+1} = C^t + (x^{t+1} ⊗ x^t)/τ, then eqs 6 and 7."""
    C_new = state.C + np.outer(state.x_next, state.x) / params.tau
    y = activate(normalise(C_new, params), state.x_next, params.h)
    return DepState(state.x, state.x_next, y, C_new, state.t + 1)


def stepper(rule: str):
    """The reference stepper of a DEP-like ``rule`` ("dep", "frozen", "hebbian")."""
    from dep_arm.dep import dep_step

    steppers = {"dep": dep_step, "frozen": frozen_step, "hebbian": hebbian_step}
    if rule not in steppers:
        raise ParameterError("rule", rule, f"must be one of {', '.join(steppers)} (random poses have no DEP state)")
    return steppers[rule]


def check_rule(rule: str) -> int:
    """The kernel's code of ``rule``; ParameterError naming the valid ones."""
    if rule not in RULES:
        raise ParameterError("rule", rule, f"must be one of {', '.join(RULES)}")
    return RULES.index(rule)


def reference_poses(rule: str, x0: np.ndarray, C0: np.ndarray, params: DepParams, steps: int, *,
                    centre: np.ndarray, half: np.ndarray, lower: np.ndarray, upper: np.ndarray, seed: int = 0,
                    candidate: int = 0) -> np.ndarray:
    """Joint angles (steps + 1, n) [rad] of one candidate under ``rule``: the reach driver (eq 11) on the
    rule's DEP states, or the random poses (row 0: the start pose, x0 read out by eq 11)."""
    from dep_arm.dep import initial_state

    check_rule(rule)
    poses = np.empty((steps + 1, len(x0)))
    poses[0] = centre + half * np.asarray(x0, dtype=float)
    if rule == "random":
        for t in range(1, steps + 1):
            poses[t] = random_pose(seed, candidate, t, lower, upper)
        return poses
    step = stepper(rule)
    state = initial_state(x0, C0)
    for t in range(1, steps + 1):
        state = step(state, params)
        poses[t] = centre + half * state.x_next
    return poses
