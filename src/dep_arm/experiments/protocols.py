"""Reproducible trial protocols: random start positions, targets and radii (paper §2.4).

Every random quantity comes from its own stream, ``numpy.random.default_rng([seed, stream])``,
and is drawn row by row, so a reduced protocol (2 starts instead of 10) is a prefix of the full
one and the tolerance study's pairs are the first pairs of the reach study.

Positions are "inside the arm's workspace" by construction: joint angles uniform within the
limits, then forward kinematics (so every position is attainable; IK then picks the pose the
search starts from, see :func:`dep_arm.search.search.start_pose`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from dep_arm.checks import is_whole
from dep_arm.errors import ParameterError

if TYPE_CHECKING:
    from dep_arm.kinematics import Arm

#: Stream ids of :func:`rng`: one per kind of random quantity.
STARTS, TARGETS, RADII, CIRCLE_STARTS = 0, 1, 2, 3
#: The random x0 of the body experiment's short-circuit contrast (:mod:`.body`).
SHORT_CIRCUIT_STARTS = 4
#: Radii are drawn from the traceable range shrunk by this fraction of its span at each end:
#: [0.1, 0.9] m for the paper's arm (0 … 1 m). A circle at the very edge is degenerate (r = 0
#: is a point, r = l1 + l2 needs θ2 = 0 exactly).
RADIUS_MARGIN = 0.1


def check_seed(seed) -> int:
    """A seed is a whole number ≥ 0 (what ``numpy.random.default_rng`` accepts)."""
    if not is_whole(seed) or seed < 0:
        raise ParameterError("seed", seed, "must be a whole number ≥ 0, e.g. --seed 0")
    return int(seed)


def check_count(name: str, value) -> int:
    if not is_whole(value) or value < 1:
        raise ParameterError(name, value, "must be a whole number ≥ 1")
    return int(value)


def distinct_positive(name: str, values) -> tuple[float, ...]:
    """Distinct finite numbers > 0, in ascending order (tolerances, kappas, taus)."""
    try:
        out = tuple(sorted(float(v) for v in values))
    except (TypeError, ValueError):
        out = ()
    if not out or any(not np.isfinite(v) or v <= 0 for v in out) or len(set(out)) != len(out):
        raise ParameterError(name, values, "must be distinct finite numbers > 0")
    return out


def rng(seed: int, stream: int) -> np.random.Generator:
    """The generator of one kind of quantity (``stream``) for ``seed``."""
    return np.random.default_rng([check_seed(seed), stream])


def random_poses(arm: Arm, count: int, seed: int, stream: int) -> np.ndarray:
    """``count`` joint configurations uniform within the limits, shape (count, n) [rad]."""
    count = check_count("count", count)
    return rng(seed, stream).uniform(arm.lower, arm.upper, size=(count, arm.n_joints))


def random_positions(arm: Arm, count: int, seed: int, stream: int) -> np.ndarray:
    """End-effector positions of :func:`random_poses`, shape (count, 3) [m]."""
    return arm.fk_many(random_poses(arm, count, seed, stream))


@dataclass(frozen=True)
class ReachProtocol:
    """Every start × every target (paper: 10 × 10 = 100 trials).

    Attributes:
        starts: start positions ee0, shape (S, 3) [m].
        targets: targets ee*, shape (G, 3) [m].
    """

    starts: np.ndarray
    targets: np.ndarray

    def pairs(self) -> list[tuple[int, int, np.ndarray, np.ndarray]]:
        """(start index, target index, start, target), start-major."""
        return [(i, j, s, g) for i, s in enumerate(self.starts) for j, g in enumerate(self.targets)]

    def __len__(self) -> int:
        return len(self.starts) * len(self.targets)


def reach_protocol(arm: Arm, seed: int, n_starts: int = 10, n_targets: int = 10) -> ReachProtocol:
    """The reach study's random starts and targets (paper §2.4)."""
    return ReachProtocol(random_positions(arm, n_starts, seed, STARTS),
                         random_positions(arm, n_targets, seed, TARGETS))


@dataclass(frozen=True)
class CircleProtocol:
    """Every start × every radius (paper: 5 × 5 = 25 trials).

    Attributes:
        starts: start positions ee0, shape (S, 3) [m].
        q_starts: their IK poses (the search's start poses), shape (S, n) [rad].
        radii: circle radii about the first joint's axis, shape (R,) [m].
        radius_range: (low, high) the radii were drawn from [m].
    """

    starts: np.ndarray
    q_starts: np.ndarray
    radii: np.ndarray
    radius_range: tuple[float, float]

    def pairs(self) -> list[tuple[int, int, np.ndarray, float]]:
        """(start index, radius index, start, radius), start-major."""
        return [(i, j, s, float(r)) for i, s in enumerate(self.starts) for j, r in enumerate(self.radii)]

    def __len__(self) -> int:
        return len(self.starts) * len(self.radii)


def traceable_radii(arm: Arm, q_starts: np.ndarray, margin: float = RADIUS_MARGIN) -> tuple[float, float]:
    """Radii every start can trace with the circle driver, shrunk by ``margin`` of the span [m].

    The driver's θ2 = arccos(·) spans [0, π] with θ1 and the other joints at the start pose,
    so the traceable radii are those of that sweep (:func:`circle_radius_range`), intersected
    over the starts. For the paper's arm: 0 … 1 m, so [0.1, 0.9] m.
    """
    from dep_arm.search.search import circle_radius_range

    origin, direction = arm.base_axis
    ranges = np.array([circle_radius_range(arm, q, origin, direction) for q in q_starts])
    low, high = float(ranges[:, 0].max()), float(ranges[:, 1].min())
    if high <= low:
        raise ParameterError("circle", arm.urdf_path.name,
                             "the start poses share no radius the circle driver can trace")
    span = high - low
    return low + margin * span, high - margin * span


def circle_protocol(arm: Arm, seed: int, n_starts: int = 5, n_radii: int = 5) -> CircleProtocol:
    """The circle study's random starts and radii (paper §2.4); radii uniform in
    :func:`traceable_radii` of the starts."""
    from dep_arm.search.search import start_pose

    starts = random_positions(arm, n_starts, seed, CIRCLE_STARTS)
    q_starts = np.array([start_pose(arm, s) for s in starts])
    low, high = traceable_radii(arm, q_starts)
    radii = rng(seed, RADII).uniform(low, high, size=check_count("n_radii", n_radii))
    return CircleProtocol(starts, q_starts, radii, (low, high))
