"""Order-free readings of a search: what every candidate of the grid achieves, not only the first.

The paper's "search steps" is the position of the first success in one fixed grid order, so it
depends on that order as much as on DEP. :func:`candidate_bests` runs every candidate of the grid
to its end with a tolerance nothing meets, so each candidate's ``best`` is its smallest task error
over the whole rollout (reach: distance [m] over steps 1 … steps; circle: the windowed mean squared
radius error [m²] over every complete rotation). A candidate succeeds at ε exactly when its best
meets ε (reach: best ≤ ε, circle: best < ε: the kernels' own tests, see :mod:`dep_arm.engine.simd`),
so one run answers every ε at once:

* :meth:`GridProfile.successes`: how many of the grid's candidates succeed at ε (order-free);
* :meth:`GridProfile.first`: the search's answer in grid order (1-based; the search itself also
  re-runs its claim through the reference, which refuses only a claim within ~1e-16 of ε);
* :meth:`GridProfile.expected_first`: the expected position of the first success when the grid
  is searched in a uniformly random order, (N + 1)/(n + 1) for n successes among N candidates —
  the order-free counterpart of search steps.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from dep_arm.params import DEFAULT_STEPS, DepParams

if TYPE_CHECKING:
    from dep_arm.kinematics import Arm
    from dep_arm.search.grid import Grid

#: A tolerance no rollout meets (the smallest double above 0): every candidate runs to its end.
NOTHING_MEETS = 5e-324
#: Candidates per kernel call.
CHUNK = 1 << 16


@dataclass(frozen=True)
class GridProfile:
    """Every candidate's smallest task error from one start.

    Attributes:
        task: "reach" or "circle".
        best: (N,) the smallest error of each candidate in grid order: distance [m] or mse [m²].
        steps: rollout length [steps].
    """

    task: str
    best: np.ndarray
    steps: int

    @property
    def candidates(self) -> int:
        return len(self.best)

    def succeeds(self, tolerance: float) -> np.ndarray:
        """(N,) bool: which candidates succeed at ε = ``tolerance`` (reach ≤, circle <, as the tasks)."""
        return self.best <= tolerance if self.task == "reach" else self.best < tolerance

    def successes(self, tolerance: float) -> int:
        return int(self.succeeds(tolerance).sum())

    def first(self, tolerance: float) -> int | None:
        """1-based position in grid order of the first success at ε, or None."""
        hit = np.flatnonzero(self.succeeds(tolerance))
        return int(hit[0]) + 1 if hit.size else None

    def expected_first(self, tolerance: float) -> float | None:
        """(N + 1)/(n + 1): the mean position of the first success over random grid orders; None if n = 0."""
        n = self.successes(tolerance)
        return (self.candidates + 1) / (n + 1) if n else None


def candidate_bests(arm: Arm, task, start, params: DepParams | None = None, *, steps: int = DEFAULT_STEPS,
                    grid: Grid | None = None, engine: str = "simd") -> GridProfile:
    """Run every candidate of ``grid`` from ``start`` [m] for ``steps`` steps under ``task``'s rule
    (its driver, floor and radius or target; its tolerance is replaced by one nothing meets)."""
    from dep_arm.search.engines import run_kernel
    from dep_arm.search.search import check_search

    setup = check_search(arm, task, start, params, steps=steps, grid=grid, engine=engine)
    params, grid, q_start, x0 = setup.params, setup.options.grid, setup.q_start, setup.x0
    unmeetable = dataclasses.replace(task, tolerance=NOTHING_MEETS)
    bests = []
    for lo in range(0, len(grid), CHUNK):
        _, best, _ = run_kernel(engine, unmeetable, arm, params, grid.candidates(lo, min(lo + CHUNK, len(grid))), x0,
                                q_start, steps)
        bests.append(best)
    best = np.concatenate(bests)
    if not np.all(np.isfinite(best) | (best == math.inf)):
        raise ValueError("a candidate's best error is NaN")  # a kernel bug, never a user's
    return GridProfile(task.name, best, int(steps))
