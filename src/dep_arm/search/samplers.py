"""Candidate samplers beyond the paper's grid, for arms where 8^(n²) candidates is too many.

Every sampler has the grid's interface: ``n``, ``len()``, ``candidates(start, stop)`` in a fixed
order (deterministic for a given seed), so ``search_steps`` keeps its meaning — the 1-based
position of the solution in the sampler's order — and ``describe()`` for the JSON record.
The continuous search (``cmaes``, :mod:`dep_arm.search.cmaes`) is adaptive: its order depends on
the errors the search tells it, and it needs the optional ``cmaes`` package.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

from dep_arm import paper
from dep_arm.checks import is_whole
from dep_arm.errors import ParameterError
from dep_arm.search.grid import Grid, check_candidate_count

SAMPLERS = ("grid", "random", "sobol", "cmaes")
#: Default candidate budget of the random and Sobol samplers [candidates].
DEFAULT_BUDGET = 4096


@dataclass(frozen=True)
class _Sampled:
    """C0 entries drawn on [low, high]^(n²): ``count`` candidates from ``seed``."""

    n: int
    count: int = DEFAULT_BUDGET
    seed: int = 0
    low: float = paper.GRID_LOW
    high: float = paper.GRID_HIGH
    kind = "random"

    def __post_init__(self) -> None:
        Grid(self.n, 1, self.low, self.high)  # the same checks of n and the range
        if not is_whole(self.count) or self.count < 1:
            raise ParameterError("candidates", self.count, "must be a whole number ≥ 1")
        check_candidate_count(int(self.count), f"--candidates {self.count}", "give a smaller budget")
        if not is_whole(self.seed) or self.seed < 0:
            raise ParameterError("seed", self.seed, "must be a whole number ≥ 0")

    def __len__(self) -> int:
        return int(self.count)

    @functools.cached_property
    def _unit(self) -> np.ndarray:
        """All candidates as points of the unit cube, (count, n²)."""
        return np.random.default_rng(self.seed).random((self.count, self.n * self.n))

    def candidates(self, start: int, stop: int) -> np.ndarray:
        unit = self._unit[start:min(stop, self.count)]
        return (self.low + (self.high - self.low) * unit).reshape(-1, self.n, self.n)

    def candidate(self, index: int) -> np.ndarray:
        return self.candidates(index, index + 1)[0]

    def describe(self) -> dict:
        return {"sampler": self.kind, "candidates": self.count, "seed": self.seed, "low": self.low, "high": self.high}


class RandomSampler(_Sampled):
    """Uniform random C0 entries (numpy ``default_rng(seed).random``)."""


class SobolSampler(_Sampled):
    """A scrambled Sobol sequence over the C0 entries (``scipy.stats.qmc.Sobol``): even cover of
    the n²-dimensional box with few candidates. Counts that are powers of 2 keep its balance."""

    kind = "sobol"

    @functools.cached_property
    def _unit(self) -> np.ndarray:
        try:
            from scipy.stats import qmc
        except ImportError:
            raise ParameterError("sampler", "sobol", "needs scipy: pip install scipy (or use random)") from None
        return qmc.Sobol(d=self.n * self.n, scramble=True, seed=self.seed).random(self.count)


def make_sampler(kind: str | None, n: int, *, candidates: int | None = None, seed: int = 0,
                 grid_size: int | None = None, low: float = paper.GRID_LOW, high: float = paper.GRID_HIGH,
                 cmaes_sigma: float | None = None, cmaes_population: int | None = None):
    """The sampler ``kind`` for n neurons; ``None`` picks the default for n: the paper's grid for
    n ≤ 2 (4,096 candidates), Sobol beyond (8^(n²) is 1.3 × 10⁸ for n = 3). ``grid_size`` (None:
    8) is the grid's; ``cmaes_sigma`` and ``cmaes_population`` are the continuous search's."""
    if kind is None:
        kind = "grid" if n <= 2 else "sobol"
    if kind != "cmaes":
        for name, value in (("cmaes sigma", cmaes_sigma), ("cmaes population", cmaes_population)):
            if value is not None:
                raise ParameterError(name, value, f"applies to the cmaes sampler only (the sampler is {kind})")
    if kind == "grid":
        if candidates is not None:
            raise ParameterError("candidates", candidates, "applies to the random and sobol samplers; "
                                 "the grid's size is --grid-size ** (n*n)")
        return Grid(n, paper.GRID_SIZE if grid_size is None else grid_size, low, high)
    if kind in ("random", "sobol"):
        cls = RandomSampler if kind == "random" else SobolSampler
        return cls(n, DEFAULT_BUDGET if candidates is None else candidates, seed, low, high)
    if kind == "cmaes":
        if grid_size is not None:
            raise ParameterError("grid size", grid_size, "applies to the grid sampler; cmaes searches the continuous "
                                 "box [grid-low, grid-high]^(n×n) (its budget is --candidates)")
        from dep_arm.search.cmaes import CmaesSampler

        options = {name: value for name, value in (("sigma", cmaes_sigma), ("population", cmaes_population))
                   if value is not None}
        return CmaesSampler(n, DEFAULT_BUDGET if candidates is None else candidates, seed, low=low, high=high,
                            **options)
    raise ParameterError("sampler", kind, f"must be one of {', '.join(SAMPLERS)}")
