"""What every environment shares: the arm, DEP's parameters, reachable starts and targets, and the
reward of a distance.

A start given as an end-effector position ee0 [m] is posed where the search poses it
(:func:`dep_arm.search.search.start_pose`: IK of ee0, then x0 = driver⁻¹(θ0)), so a C0 that
``dep-arm reach --start … --target …`` finds solves the environment's episode with that start and
target, and the other way round. Random starts and targets are drawn as the experiments' protocols
draw them (:mod:`dep_arm.experiments.protocols`): joint angles uniform within the limits, then
forward kinematics, so every position is one the arm attains; a random start keeps its drawn pose
(x0 is in the observation).
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass

import numpy as np

from dep_arm.drivers import JointRange, ReachDriver
from dep_arm.errors import ParameterError
from dep_arm.params import DEFAULT_STEPS, DepParams

#: A reward's kind: "dense" is −(the task error); "sparse" is 0 on success and −1 otherwise
#: (Gymnasium-Robotics' convention).
REWARDS = ("dense", "sparse")
#: Most redraws of a random start before giving up: a start at the centre of every joint's range
#: is DEP's fixed point with h = 0 (nothing moves), probability zero but refused all the same.
MAX_REDRAWS = 100


def load_arm(arm, ee_frame: str | None = None):
    """``arm``: None (the paper's 2-joint arm), a URDF path, or an :class:`~dep_arm.kinematics.Arm`."""
    from dep_arm.kinematics import Arm, default_urdf_path

    if isinstance(arm, Arm):
        return arm
    if arm is None:
        return Arm.from_urdf(default_urdf_path(), ee_frame=ee_frame)
    if isinstance(arm, (str, os.PathLike)):
        return Arm.from_urdf(arm, ee_frame=ee_frame)
    raise ParameterError("arm", arm, "must be None (the paper's arm), a URDF path or a dep_arm.kinematics.Arm")


def check_steps(name: str, steps) -> int:
    if isinstance(steps, bool) or not isinstance(steps, (int, np.integer)) or not 1 <= steps <= 10**7:
        raise ParameterError(name, steps, "must be a whole number of DEP steps from 1 to 10,000,000")
    return int(steps)


def check_reward(reward) -> str:
    if reward not in REWARDS:
        raise ParameterError("reward", reward, f"must be one of {', '.join(REWARDS)}")
    return reward


def distance(a, b) -> np.ndarray:
    """|a − b| over the last axis (…, 3) [m], summed as the kernels sum it: √((dx² + dy²) + dz²),
    so an achieved goal's distance is the rollout's to the bit (and the same on every CPU)."""
    d = np.asarray(a, dtype=np.float64) - np.asarray(b, dtype=np.float64)
    return np.sqrt((d[..., 0] * d[..., 0] + d[..., 1] * d[..., 1]) + d[..., 2] * d[..., 2])


@dataclass(frozen=True)
class ReachProblem:
    """An arm under the reach driver (eq 11) with DEP parameters: what an episode needs.

    Attributes:
        arm: the :class:`~dep_arm.kinematics.Arm`.
        params: :class:`~dep_arm.params.DepParams`.
        tolerance: ε [m], > 0.
    """

    arm: object
    params: DepParams
    tolerance: float

    @classmethod
    def build(cls, arm=None, ee_frame=None, tolerance=0.01, tau=None, kappa=None, rho=None, h=None,
              c_reset=False) -> ReachProblem:
        given = {k: v for k, v in dict(tau=tau, kappa=kappa, rho=rho, h=h).items() if v is not None}
        if isinstance(tolerance, bool) or not isinstance(tolerance, (int, float)) or \
                not math.isfinite(tolerance) or tolerance <= 0:
            raise ParameterError("tolerance", tolerance, "must be a finite distance > 0 [m]")
        return cls(load_arm(arm, ee_frame), DepParams(**given, c_reset=c_reset), float(tolerance))

    @property
    def n(self) -> int:
        return self.arm.n_joints

    @property
    def joints(self) -> JointRange:
        return JointRange.of(self.arm)

    def position_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """A finite box [m] holding every end-effector position: the base ± the arm's reach."""
        r = self.arm.reach_range[1] * 1.01 + 1e-6
        base = self.arm.base_axis[0]
        return base - r, base + r

    def random_position(self, rng: np.random.Generator) -> np.ndarray:
        """An attainable end-effector position (3,) [m]: FK of joint angles uniform within the limits."""
        return self.arm.fk(rng.uniform(self.arm.lower, self.arm.upper))

    def start(self, position) -> tuple[np.ndarray, np.ndarray]:
        """(q_start [rad], x0) of a start position, as the search computes them; ParameterError
        (or OutOfReachError) when DEP cannot move from it."""
        from dep_arm.search.search import check_moving_start, start_pose

        q_start = start_pose(self.arm, position)
        x0 = ReachDriver().initial_input(q_start, self.joints)
        check_moving_start(x0, self.params, position)
        return q_start, x0

    def fixed_start(self, position):
        """(position, q_start, x0) of a fixed start [m], or None for none; checked now."""
        if position is None:
            return None
        from dep_arm.tasks import as_point

        position = as_point(position, "start")
        return (position, *self.start(position))

    def random_start(self, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(position, q_start, x0) of a random start pose from which DEP moves: joint angles uniform
        within the limits (no IK: ~10 ms a call, which would dominate a batch's reset; so where
        two poses reach ee0, the observation's x0 says which one this is)."""
        for _ in range(MAX_REDRAWS):
            q_start = rng.uniform(self.arm.lower, self.arm.upper)
            x0 = ReachDriver().initial_input(q_start, self.joints)
            if self.params.h != 0.0 or np.any(x0):
                return self.arm.fk(q_start), q_start, x0
        raise ParameterError("start", "random", f"no start in {MAX_REDRAWS} draws lets DEP move")

    def context_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Bounds of a context observation, (ee0 [m], x0): x0 = driver⁻¹(θ0) lies in [-1, 1]."""
        low, high = self.position_bounds()
        return np.concatenate([low, -np.ones(self.n)]), np.concatenate([high, np.ones(self.n)])

    def check_action(self, action) -> np.ndarray:
        """The action as C0, a float64 (n, n) copy; ParameterError unless finite with that shape."""
        C0 = np.array(action, dtype=np.float64)
        if C0.shape != (self.n, self.n) or not np.all(np.isfinite(C0)):
            raise ParameterError("action", C0.shape if C0.shape != (self.n, self.n) else "non-finite",
                                 f"must be a finite C0 of shape ({self.n}, {self.n})")
        return C0

    def segments(self, x_prev, x, x_next, C, t0, targets, steps, cycles):
        """Batched reach segments (:func:`dep_arm.envs._kernel.reach_segments`) of this problem."""
        from dep_arm.envs._kernel import reach_segments

        return reach_segments(x_prev, x, x_next, C, t0, targets, self.params, steps, self.joints, self.arm.chain,
                              self.tolerance, cycles=cycles)


def default_steps() -> int:
    """One episode's rollout [steps]: the search's (paper: 20,000)."""
    return DEFAULT_STEPS
