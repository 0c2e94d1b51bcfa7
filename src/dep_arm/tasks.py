"""Tasks: when a rollout succeeds (paper §2.4), stated once for the reference path.

The search kernels implement the same rules; tests hold them equal to :meth:`evaluate`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from dep_arm.checks import is_real
from dep_arm.drivers import CircleDriver, ReachDriver
from dep_arm.errors import ParameterError
from dep_arm.numerics.fixed_order import norm, row_dots, row_norms, window_means
from dep_arm.paper import TOLERANCE


class TaskOutcome(NamedTuple):
    """How one rollout did.

    Attributes:
        hit_step: first step at which the task succeeded [steps], or None.
        error: the task's error per step, shape (T + 1,): distance to target [m] (reach), or
            the mean squared radius error over the last rotation [m²] (circle; +inf before a
            full rotation exists).
        best: smallest error over the steps the task looks at, up to the hit if any.
    """

    hit_step: int | None
    error: np.ndarray
    best: float


def _positive(name: str, value: float, unit: str) -> float:
    if not is_real(value):
        raise ParameterError(name, value, f"must be a number > 0 [{unit}]")
    value = float(value)
    if not math.isfinite(value) or value <= 0:
        raise ParameterError(name, value, f"must be a finite number > 0 [{unit}]")
    return value


def as_point(value, name: str) -> np.ndarray:
    """A position as a 3-vector [m]; two coordinates mean z = 0."""
    p = np.asarray(value, dtype=float).ravel()
    if p.shape == (2,):
        p = np.append(p, 0.0)
    if p.shape != (3,) or not np.all(np.isfinite(p)):
        raise ParameterError(name, value, "must be 2 or 3 finite coordinates [m], e.g. 0.6,0.3")
    return p


@dataclass(frozen=True)
class ReachTask:
    """Reach (paper §2.4): success at the first t ≥ 1 with |ee_t − target| ≤ tolerance.

    Attributes:
        target: end-effector target, shape (3,) [m].
        tolerance: ε [m], > 0 (paper: 0.01).
    """

    target: np.ndarray
    tolerance: float = TOLERANCE
    driver: ReachDriver = field(default_factory=ReachDriver)
    name = "reach"
    #: The unit of the error and of ε.
    unit = "m"

    def __post_init__(self) -> None:
        object.__setattr__(self, "target", as_point(self.target, "target"))
        object.__setattr__(self, "tolerance", _positive("tolerance", self.tolerance, "m"))

    def evaluate(self, ee: np.ndarray) -> TaskOutcome:
        """``ee``: end-effector positions for steps 0 … T, shape (T + 1, 3) [m]."""
        distance = row_norms(ee - self.target)  # (dx² + dy²) + dz², as the kernels
        hits = np.flatnonzero(distance[1:] <= self.tolerance)
        hit = int(hits[0]) + 1 if hits.size else None
        window = distance[1 : (hit + 1 if hit else None)]
        return TaskOutcome(hit, distance, float(window.min()) if window.size else math.inf)


@dataclass(frozen=True)
class CircleTask:
    """Circle (paper §2.4): success at the first t ≥ T, T = ceil(2π/ω) steps, where the mean of
    (radial distance − r)² over steps t − T + 1 … t is below the tolerance. Under the driver's
    default "miss" rule a degenerate step of eq 12 has an infinite error, so no window holding one
    succeeds (DESIGN.md §2).

    Radial distance is measured from the first joint's axis (``axis_origin``, ``axis_dir``). Left out
    (``CircleTask(radius=0.6)``), the axis is the arm's first joint's, taken when a search gets the
    arm (:func:`for_arm`).

    Attributes:
        radius: r [m], > 0.
        axis_origin, axis_dir: the first joint's axis in the world frame, shape (3,); both None (the
            default) for the arm's first joint, set by :func:`for_arm`.
        tolerance: ε [m²] on the mean squared radius error, > 0 (paper: 0.01).
        driver: carries ω [rad/step].
    """

    radius: float
    axis_origin: np.ndarray | None = None
    axis_dir: np.ndarray | None = None
    tolerance: float = TOLERANCE
    driver: CircleDriver = field(default_factory=CircleDriver)
    name = "circle"
    #: The unit of the error (a mean squared radius error) and of ε.
    unit = "m²"

    def __post_init__(self) -> None:
        object.__setattr__(self, "radius", _positive("radius", self.radius, "m"))
        object.__setattr__(self, "tolerance", _positive("tolerance", self.tolerance, "m²"))
        if self.axis_origin is None and self.axis_dir is None:
            return  # the arm's first joint: for_arm sets it
        for name, other in (("axis_origin", "axis_dir"), ("axis_dir", "axis_origin")):
            if getattr(self, name) is None:
                raise ParameterError(name, None, f"must be given with {other} (or leave both out for the arm's "
                                     "first joint axis)")
        object.__setattr__(self, "axis_origin", as_point(self.axis_origin, "axis_origin"))
        axis = as_point(self.axis_dir, "axis_dir")
        length = norm(axis)
        if length == 0:
            raise ParameterError("axis_dir", axis.tolist(), "must be a non-zero direction")
        object.__setattr__(self, "axis_dir", axis / length)

    @property
    def has_axis(self) -> bool:
        """Whether the axis is set (False: the arm's first joint's, once :func:`for_arm` has it)."""
        return self.axis_origin is not None

    @property
    def omega(self) -> float:
        return self.driver.omega

    @property
    def rotation_steps(self) -> int:
        return self.driver.rotation_steps

    @property
    def degenerate(self) -> str:
        return self.driver.degenerate

    @property
    def min_motion(self) -> float:
        """The driver's motion floor F [DEP units/step] (0: the paper's exact rule)."""
        return self.driver.min_motion

    def radial_distance(self, ee: np.ndarray) -> np.ndarray:
        """Distance of each position (N, 3) from the first joint's axis [m]."""
        if not self.has_axis:
            raise ParameterError("axis_origin", None, "is not set yet: pass the task through dep_arm.tasks.for_arm"
                                 "(task, arm) (every search does) for the arm's first joint axis, or give "
                                 "axis_origin and axis_dir")
        d = np.asarray(ee, dtype=float) - self.axis_origin
        return row_norms(d - np.outer(row_dots(d, self.axis_dir), self.axis_dir))

    def evaluate(self, ee: np.ndarray, uncounted: np.ndarray | None = None) -> TaskOutcome:
        """``ee``: positions for steps 0 … T (T + 1, 3) [m]; ``uncounted``: steps whose squared radius
        error is infinite (the driver's degenerate steps under the "miss" rule), bool (T + 1,)."""
        squared = (self.radial_distance(ee) - self.radius) ** 2
        if uncounted is not None:
            squared = np.where(uncounted, math.inf, squared)
        T = self.rotation_steps
        mse = np.full(len(ee), math.inf)
        # mse_t for t >= T: the window t − T + 1 … t summed oldest first (not np.mean's pairwise
        # order, which depends on the numpy build), then divided by T.
        mse[T:] = window_means(squared[1:], T)
        hits = np.flatnonzero(mse < self.tolerance)
        hit = int(hits[0]) if hits.size else None
        window = mse[T : (hit + 1 if hit else None)]
        return TaskOutcome(hit, mse, float(window.min()) if window.size else math.inf)


def for_arm(task, arm):
    """``task`` with what it takes from ``arm``: a :class:`CircleTask` without an axis gets the arm's
    first joint axis (``arm.base_axis``); any other task is returned as it is."""
    if isinstance(task, CircleTask) and not task.has_axis:
        import dataclasses

        origin, direction = arm.base_axis
        return dataclasses.replace(task, axis_origin=origin, axis_dir=direction)
    return task
