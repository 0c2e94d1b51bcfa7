"""The reference rollout of one candidate: DEP stepper → driver → Pinocchio FK → task.

This is slow (Python per step) and obviously correct; the search kernels are tested equal to
it, and every solution the search reports is re-run through it before it is reported.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from dep_arm.dep import dep_step, initial_state, normalise
from dep_arm.drivers import CircleDriver, JointRange
from dep_arm.params import DepParams

if TYPE_CHECKING:
    from dep_arm.kinematics import Arm
    from dep_arm.tasks import CircleTask, ReachTask


@dataclass(frozen=True)
class Rollout:
    """One candidate's rollout over steps 0 … T (T + 1 rows each).

    Attributes:
        C0: the initial weight matrix, shape (n, n).
        x0: the initial DEP input, shape (n,).
        x: the newest DEP output x^{t+1} at each step (DEP-space path), shape (T + 1, n).
        C, C_hat: C^t and Ĉ^t = kappa C^t / (‖C^t‖ + rho), shape (T + 1, n, n).
        joint_angles: driver output θ_t, shape (T + 1, n) [rad].
        ee: end-effector positions from Pinocchio, shape (T + 1, 3) [m].
        error: the task error per step (see :class:`dep_arm.tasks.TaskOutcome`), shape (T + 1,).
        hit_step: first successful step, or None.
        best: smallest task error up to the hit (or over the whole rollout).
    """

    C0: np.ndarray
    x0: np.ndarray
    x: np.ndarray
    C: np.ndarray
    C_hat: np.ndarray
    joint_angles: np.ndarray
    ee: np.ndarray
    error: np.ndarray
    hit_step: int | None
    best: float

    @property
    def steps(self) -> int:
        return len(self.x) - 1


def normalise_each(C: np.ndarray, params: DepParams) -> np.ndarray:
    """Ĉ^t = κ C^t / (‖C^t‖_F + ρ) (eq 6) of every step's C (T, n, n): :func:`dep_arm.dep.normalise`
    bit for bit, its squares summed in the same row-major order, for all steps at once."""
    C = np.asarray(C, dtype=float)
    flat = C.reshape(len(C), -1)
    total = np.zeros(len(C))
    for e in range(flat.shape[1]):
        total = total + flat[:, e] * flat[:, e]
    return params.kappa * C / (np.sqrt(total) + params.rho)[:, None, None]


def simulate(
    arm: Arm,
    task: ReachTask | CircleTask,
    params: DepParams,
    C0: np.ndarray,
    x0: np.ndarray,
    q_start: np.ndarray,
    steps: int,
    stop_at_hit: bool = True,
) -> Rollout:
    """Roll out one candidate with the reference stepper and Pinocchio FK.

    With ``stop_at_hit`` the returned rollout ends at the hit step (when there is one).
    """
    states = [initial_state(x0, C0)]
    for _ in range(steps):
        states.append(dep_step(states[-1], params))
    if isinstance(task.driver, CircleDriver):  # eq 12's degenerate steps may not count
        joints, uncounted = task.driver.readout(states, q_start)
        ee = arm.fk_many(joints)
        outcome = task.evaluate(ee, uncounted)
    else:
        joints = task.driver.joint_trajectory(states, q_start, JointRange.of(arm))
        ee = arm.fk_many(joints)
        outcome = task.evaluate(ee)
    end = outcome.hit_step + 1 if (stop_at_hit and outcome.hit_step is not None) else len(states)
    C = np.array([s.C for s in states[:end]])
    return Rollout(
        C0=np.asarray(C0, dtype=float),
        x0=np.asarray(x0, dtype=float),
        x=np.array([s.x_next for s in states[:end]]),
        C=C,
        C_hat=np.array([normalise(c, params) for c in C]),
        joint_angles=joints[:end],
        ee=ee[:end],
        error=outcome.error[:end],
        hit_step=outcome.hit_step,
        best=outcome.best,
    )
