"""Drivers: read the DEP state out as joint angles, θ = D(s) (paper §2.3, eqs 10-12).

Drivers know joint ranges, nothing about the arm's geometry. Each is the readable reference
for the matching code path in the search kernels.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from dep_arm.checks import is_real
from dep_arm.dep import DepState
from dep_arm.errors import ParameterError
from dep_arm.numerics.fixed_order import dot

#: Eq 12's arccos, shared by every engine: fdlibm's method, the same last bit on every machine.
from dep_arm.numerics.scalar_math import acos
from dep_arm.paper import OMEGA

#: The "hold" rule (CircleDriver.degenerate): below this speed [DEP units/step] a velocity has no
#: usable direction, eq 12's triangle counts as degenerate and θ2 holds its previous value.
DEGENERATE_SPEED = 1e-12
#: Longest rotation [steps] the circle driver accepts: the search's longest rollout (search.MAX_STEPS).
MAX_ROTATION_STEPS = 10**9
#: The paper's joint-1 speed (§2.4: 100 steps per rotation) [rad/step].
DEFAULT_OMEGA = OMEGA
#: The motion floor the experiments report the moving-DEP reading at [DEP units/step]: below
#: it, a step of DEP is finer than any joint encoder can resolve. DEP's x is a joint angle over
#: π (eq 11: θ = π x); a 20-bit absolute encoder, about the finest sold, resolves 2π/2^20 rad,
#: that is 2/2^20 = 1.9e-6 DEP units. A triangle whose sides are below 1e-6 DEP units is
#: therefore not a triangle any sensor reading this arm could draw. (The attractor classifier's
#: "at rest" threshold is the same 1e-6.) The search's own default is 0, the paper's arithmetic.
MOTION_FLOOR = 1e-6


def rotation_steps(omega: float) -> int:
    """Steps of one full rotation of joint 1 at ω [rad/step], T = ceil(2π/ω) [steps]: the circle
    task's window and the longest its error is averaged over."""
    return math.ceil(2 * math.pi / omega)


@dataclass(frozen=True)
class JointRange:
    """Where each actuated joint's value goes: centre ± half_range [rad].

    Continuous joints use centre 0 and half range π.
    """

    centre: np.ndarray
    half_range: np.ndarray

    @classmethod
    def of(cls, arm) -> JointRange:
        """The range of ``arm``'s actuated joints: anything with ``joint_centre`` and
        ``joint_half_range`` [rad] (a :class:`dep_arm.kinematics.Arm`; the rules never import it)."""
        return cls(centre=arm.joint_centre, half_range=arm.joint_half_range)


@dataclass(frozen=True)
class ReachDriver:
    """Eq 11 generalised: θ_i = centre_i + half_range_i · y_i (θ = π y for limits ±π)."""

    name = "reach"

    def joint_angles(self, state: DepState, joints: JointRange) -> np.ndarray:
        return joints.centre + joints.half_range * state.x_next

    def initial_input(self, q_start: np.ndarray, joints: JointRange) -> np.ndarray:
        """x0 = D⁻¹(q_start): the DEP input whose readout is the start pose."""
        return (np.asarray(q_start, dtype=float) - joints.centre) / joints.half_range

    def joint_trajectory(
        self, states: list[DepState], q_start: np.ndarray, joints: JointRange
    ) -> np.ndarray:
        """Joint angles for s^0 ... s^T, shape (T + 1, n) [rad]."""
        return np.array([self.joint_angles(s, joints) for s in states])


#: What the circle driver does where eq 12's triangle is degenerate (DESIGN.md §2).
DEGENERATE_RULES = ("miss", "hold")


@dataclass(frozen=True)
class CircleDriver:
    """Eq 12: θ1 = θ1(0) + ω t; θ2 = arccos((b² + c² − a²) / (2bc)) on the triangle
    x^{t+1}, x^t, x^{t-1}; joints after the second hold their start values.

    b = |x^{t+1} − x^t|, c = |x^t − x^{t-1}|, a = |x^{t+1} − x^{t-1}|. Where the triangle is
    degenerate eq 12 has no angle; ``degenerate`` says what then happens:

    * ``"miss"`` (default, DESIGN.md §2, the paper's arithmetic): degenerate where b = 0 or c = 0
      exactly or the cosine is not finite (numpy's arccos gives NaN there, and a NaN error never
      passes ``< ε``). The step has an infinite squared radius error, so no window containing it
      succeeds: the circle must be traced by a moving DEP. θ2 holds its previous value for display.
    * ``"hold"`` (the earlier convention, kept to reproduce it): degenerate where b or c is below
      :data:`DEGENERATE_SPEED`; θ2 holds its previous value and the step counts like any other, so
      a DEP at rest plus θ1 = ω t traces a circle with a frozen elbow.

    ``min_motion`` F (the "miss" rule only): a step is also degenerate where b < F or c < F, so that
    a window counts only when DEP moves by at least F per step throughout (eq 12 is scale-free: a
    rotation decaying towards 0 draws the same angle at 1e-100 as at 1). F = 0 is the exact rule
    above, bit for bit.

    In both, θ2 starts from the start pose's θ2 (t = 0 has zero velocities).

    Attributes:
        omega: angular speed of joint 1 [rad/step], > 0.
        degenerate: "miss" or "hold".
        min_motion: the motion floor F [DEP units/step], ≥ 0 (0: the paper's arithmetic).
    """

    omega: float = DEFAULT_OMEGA
    degenerate: str = "miss"
    min_motion: float = 0.0
    name = "circle"

    def __post_init__(self) -> None:
        if (not is_real(self.omega) or not math.isfinite(self.omega)
                or self.omega <= 0):
            raise ParameterError("omega", self.omega, "must be a finite angular speed > 0 [rad/step]")
        object.__setattr__(self, "omega", float(self.omega))
        if 2 * math.pi / self.omega > MAX_ROTATION_STEPS:  # a float: 2π/ω may be inf
            raise ParameterError("omega", self.omega, f"must be ≥ 2π/{MAX_ROTATION_STEPS:g} = "
                                 f"{2 * math.pi / MAX_ROTATION_STEPS:.3g} rad/step: one rotation would take more "
                                 f"than {MAX_ROTATION_STEPS:,} steps, the longest rollout a search runs")
        if self.omega > math.pi:
            raise ParameterError("omega", self.omega, f"must be ≤ π = {math.pi:.6f} rad/step: a faster joint 1 turns "
                                 "more than half a rotation per step, fewer than 2 steps per circle")
        if self.degenerate not in DEGENERATE_RULES:
            raise ParameterError("degenerate", self.degenerate, f"must be one of {', '.join(DEGENERATE_RULES)} "
                                 "(what eq 12 does where its triangle is degenerate)")
        floor = self.min_motion
        if not is_real(floor) or not math.isfinite(floor) or floor < 0:
            raise ParameterError("min_motion", floor, "must be a finite step size ≥ 0 [DEP units/step] (0: the "
                                 f"paper's exact rule; {MOTION_FLOOR:g}: the finest a joint encoder resolves)")
        if floor > 0 and self.degenerate != "miss":
            raise ParameterError("min_motion", floor, "applies to the miss rule only (hold has its own fixed floor, "
                                 f"{DEGENERATE_SPEED:g}, and counts the step): use degenerate miss, or min_motion 0")
        object.__setattr__(self, "min_motion", float(floor))

    @property
    def rotation_steps(self) -> int:
        """Steps of one full rotation of joint 1, T = ceil(2π/ω) [steps]."""
        return rotation_steps(self.omega)

    def elbow_angle(self, state: DepState) -> float | None:
        """θ2 from the law of cosines, or None when the triangle is degenerate (under this rule)."""
        new = state.x_next - state.x
        old = state.x - state.x_prev
        far = state.x_next - state.x_prev
        # Squares summed left to right and the project's own arccos: the kernels' order, and the
        # same last bit on every CPU (a BLAS ``new @ new`` is not; see dep_arm.numerics.fixed_order).
        b2, c2, a2 = dot(new, new), dot(old, old), dot(far, far)
        b, c = math.sqrt(b2), math.sqrt(c2)
        if self.degenerate == "hold" and (b < DEGENERATE_SPEED or c < DEGENERATE_SPEED):
            return None
        if b2 == 0.0 or c2 == 0.0 or b < self.min_motion or c < self.min_motion:  # F = 0: never below
            return None
        cos_angle = (b2 + c2 - a2) / (2.0 * b * c)
        if not math.isfinite(cos_angle):  # b² or c² underflowed to a subnormal: 0/0 or x/0
            return None
        # Rounding can push |cos| a hair past 1 on straight-line motion.
        return acos(min(1.0, max(-1.0, cos_angle)))

    def initial_input(self, q_start: np.ndarray, joints: JointRange) -> np.ndarray:
        """The reach driver's inverse: the start pose read as DEP input."""
        return ReachDriver().initial_input(q_start, joints)

    def readout(self, states: list[DepState], q_start: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Joint angles for s^0 … s^T, shape (T + 1, n) [rad], and per state whether the task must not
        count its step (bool, (T + 1,): under "miss" the degenerate ones, under "hold" none), in one
        pass. A degenerate step shows the previous θ2 (for display)."""
        q_start = np.asarray(q_start, dtype=float)
        q = np.tile(q_start, (len(states), 1))
        uncounted = np.zeros(len(states), dtype=bool)
        elbow = q_start[1]
        for k, (row, state) in enumerate(zip(q, states)):
            angle = self.elbow_angle(state)
            if angle is not None:
                elbow = angle
            else:
                uncounted[k] = self.degenerate == "miss"
            row[0] = q_start[0] + self.omega * state.t
            row[1] = elbow
        return q, uncounted

    def degenerate_steps(self, states: list[DepState]) -> np.ndarray:
        """Per state s^0 … s^T: whether the task must not count its step (see :meth:`readout`)."""
        return np.array([self.degenerate == "miss" and self.elbow_angle(s) is None for s in states], dtype=bool)

    def joint_trajectory(
        self, states: list[DepState], q_start: np.ndarray, joints: JointRange
    ) -> np.ndarray:
        """Joint angles for s^0 ... s^T, shape (T + 1, n) [rad]; ``joints`` is unused (see :meth:`readout`)."""
        return self.readout(states, q_start)[0]
