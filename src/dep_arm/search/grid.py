"""The C0 grid of paper §2.4, in a fixed, documented order.

Each of the n² entries of C0 takes one of ``values`` (default ``numpy.linspace(-1, 1, 8)``);
candidates come in the order of ``itertools.product(values, repeat=n*n)``, each reshaped
row-major to n×n, so C0[0, 0] varies slowest and C0[n-1, n-1] fastest. Candidate k (0-based)
is computed from k directly (mixed radix), so the grid never has to exist in memory: n = 3
has 8⁹ ≈ 1.3 × 10⁸ candidates.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from dep_arm import paper
from dep_arm.errors import ParameterError


#: Most C0 entries' magnitude: Ĉ depends only on C's direction (eq 6), and beyond this ‖C‖² and the
#: entries' spacing risk overflow, which would put inf/NaN into the DEP state.
MAX_ENTRY = 1e6
#: Most candidates one search may take: each keeps its best error and hit step (16 bytes), and the
#: random and Sobol samplers hold all of them (n² doubles each), so this bounds memory (~0.3-1 GB).
MAX_CANDIDATES = 2**24


def check_entry_range(low, high) -> None:
    """ParameterError unless low ≤ high, both finite and within ±MAX_ENTRY."""
    for name, value in (("grid low", low), ("grid high", high)):
        if not math.isfinite(value) or abs(value) > MAX_ENTRY:
            raise ParameterError(name, value, f"must be a finite number within ±{MAX_ENTRY:g} (Ĉ = κC/‖C‖ "
                                 "depends only on C's direction, so larger entries only risk overflow)")
    if low > high:
        raise ParameterError("grid range", (low, high), "needs low ≤ high")


def check_candidate_count(count: int, what: str, instead: str) -> None:
    """ParameterError when ``count`` candidates exceed :data:`MAX_CANDIDATES`."""
    if count > MAX_CANDIDATES:
        shown = count if count < 10**12 else float(count)  # 8^144 has 131 digits
        raise ParameterError("candidates", shown, f"{what} is more than a search can hold (at most "
                             f"{MAX_CANDIDATES:,}); {instead}")


def check_searchable(candidates) -> None:
    """ParameterError unless a search or map can take every candidate of ``candidates``."""
    if isinstance(candidates, Grid):
        check_candidate_count(candidates.count, f"a grid of {candidates.size} values per entry for {candidates.n} "
                              f"joints ({candidates.size}^{candidates.n * candidates.n} candidates)",
                              "use fewer values per entry (--grid-size), or --sampler sobol --candidates K")


@dataclass(frozen=True)
class Grid:
    """The C0 grid for an n-neuron network.

    Attributes:
        n: neurons (= actuated joints); C0 is n×n.
        size: values per entry, ≥ 1 (paper: 8).
        low, high: range of each entry, both ends included (paper: -1, 1).
    """

    n: int
    size: int = paper.GRID_SIZE
    low: float = paper.GRID_LOW
    high: float = paper.GRID_HIGH

    def __post_init__(self) -> None:
        if not isinstance(self.n, int) or self.n < 1:
            raise ParameterError("n", self.n, "must be a positive number of neurons")
        if not isinstance(self.size, int) or self.size < 1:
            raise ParameterError("grid size", self.size, "must be an integer ≥ 1")
        check_entry_range(self.low, self.high)

    @property
    def values(self) -> np.ndarray:
        return np.linspace(self.low, self.high, self.size)

    @property
    def count(self) -> int:
        """Candidates in the grid, size^(n²) (``len`` cannot report more than sys.maxsize)."""
        return self.size ** (self.n * self.n)

    def __len__(self) -> int:
        return self.count

    def candidates(self, start: int, stop: int) -> np.ndarray:
        """Candidates start … stop−1 (0-based), shape (stop − start, n, n)."""
        stop = min(stop, len(self))
        k = np.arange(start, stop, dtype=np.int64)
        entries = self.n * self.n
        digits = np.empty((k.size, entries), dtype=np.int64)
        for position in range(entries - 1, -1, -1):  # last entry is the fastest digit
            k, digits[:, position] = np.divmod(k, self.size)
        return self.values[digits].reshape(-1, self.n, self.n)

    def candidate(self, index: int) -> np.ndarray:
        """Candidate ``index`` (0-based), shape (n, n)."""
        return self.candidates(index, index + 1)[0]

    def describe(self) -> dict:
        return {"sampler": "grid", "values_per_entry": self.size, "low": self.low, "high": self.high,
                "order": "itertools.product(values, repeat=n*n), row-major n×n"}
