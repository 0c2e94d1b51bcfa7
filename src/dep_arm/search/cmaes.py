"""A continuous C0 search: CMA-ES over C0 ∈ [low, high]^(n×n), minimising the task error.

The grid (paper §2.4) fixes its candidates in advance; this sampler chooses each generation from
the errors of the last one, so it has the grid's interface (``n``, ``len()`` = the evaluation
budget, ``candidates(start, stop)``, ``candidate(i)``, ``describe()``) plus :meth:`tell`, which
the search loop calls with the task errors of the candidates it simulated: reach, the rollout's
minimum distance [m]; circle, the best window's mean squared radius error [m²] (the kernels'
``best``). ``search_steps`` keeps its meaning: the 1-based position of the solution in the order
the candidates were tried.

The optimiser is the ``cmaes`` package (numpy only, ask/tell, box bounds, its own termination
tests), with restarts from a new random mean and a doubled population (IPOP) once it stops.
Why ``cmaes`` and not ``cma`` (pycma): it is one small module whose state is what the paper of
the method describes, its seed is an ordinary ``RandomState`` seed (pycma treats seed 0 as "from
the clock"), and it writes no log files.

Reproducible. Everything comes from ``seed``: the first mean, the restarts' means and the
optimiser's own generator. The optimiser's linear algebra goes through BLAS/LAPACK, whose last
bits depend on the CPU; each candidate is therefore rounded to a multiple of 2^-32 (and clipped
to the box) before it is simulated or told, so that such last-bit differences change a candidate
only when they straddle a rounding boundary (about 1 in 10^7 per entry) instead of always — DEP is
chaotic and would amplify them. The same seed and errors give the same candidates, and the
candidates are a pure function of the errors told so far: telling different errors for an
earlier position (a new search with the same sampler) rewinds the optimiser to there.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from dep_arm.errors import ParameterError
from dep_arm.search.grid import Grid, check_candidate_count

#: Default evaluation budget [candidates], the size of the paper's grid.
DEFAULT_BUDGET = 4096
#: Default initial step size σ0 [C0 units]: a quarter of the default box's width, so the first
#: generation spreads over most of [-1, 1] without piling up on its faces.
DEFAULT_SIGMA = 0.5
#: Candidates are multiples of this [C0 units] (see the module docstring).
ROUNDING = 2.0**-32
#: IPOP doubles the population at each restart up to this many candidates per generation.
MAX_POPULATION = 4096
#: A finite stand-in for an infinite error (a circle with no window scored): the optimiser ranks
#: candidates by their errors, and an infinite one would make its termination test NaN.
WORST_ERROR = float(np.finfo(np.float64).max)


def default_population(n: int) -> int:
    """The textbook population for n² parameters, 4 + ⌊3 ln n²⌋ [candidates per generation]."""
    return 4 + int(3 * math.log(n * n))


def _whole(name: str, value, least: int) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < least:
        raise ParameterError(name, value, f"must be a whole number ≥ {least}")
    return int(value)


def _import_cma():
    try:
        from cmaes import CMA
    except ImportError:
        raise ParameterError("sampler", "cmaes", "needs the cmaes package: pip install 'dep_arm[cmaes]' "
                             "(or use --sampler grid, random or sobol)") from None
    return CMA


class _Run:
    """The optimiser's state for one sequence of told errors (rebuilt lazily after a rewind)."""

    def __init__(self, sampler: CmaesSampler):
        self.sampler = sampler
        self.xs: list[np.ndarray] = []  # every candidate generated, flattened (n²,), in order
        self.generations: list[tuple[int, int]] = []  # (first index, size) of each generation
        self.errors: list[float] = []  # the errors told, for candidates 0 … len − 1
        self.optimizer = None
        self.population = sampler.population or default_population(sampler.n)
        self.restarts = 0

    def _new_optimizer(self):
        s = self.sampler
        CMA = _import_cma()
        d = s.n * s.n
        # Each restart draws its mean and its optimiser seed from its own stream of ``seed``.
        rng = np.random.default_rng([s.seed, self.restarts])
        mean = rng.uniform(s.low, s.high, size=d)
        bounds = np.tile([s.low, s.high], (d, 1))
        return CMA(mean=mean, sigma=s.sigma, bounds=bounds, seed=int(rng.integers(2**31 - 1)),
                   population_size=self.population)

    def _advance(self) -> None:
        """Generate the next generation; the last one's errors must all have been told."""
        s = self.sampler
        if self.generations:
            first, size = self.generations[-1]
            if len(self.errors) < first + size:
                raise RuntimeError(f"tell the errors of candidates {first + 1}…{first + size} before asking for more")
            if size == self.optimizer.population_size:  # a generation cut short by the budget is never told
                self.optimizer.tell([(self.xs[k], self.errors[k]) for k in range(first, first + size)])
                if self.optimizer.should_stop():
                    self.restarts += 1
                    self.population = min(2 * self.population, MAX_POPULATION)
                    self.optimizer = None
        if self.optimizer is None:
            self.optimizer = self._new_optimizer()
        first = len(self.xs)
        size = min(self.optimizer.population_size, s.count - first)
        for _ in range(size):
            x = np.clip(np.round(self.optimizer.ask() / ROUNDING) * ROUNDING, s.low, s.high)
            self.xs.append(x)
        self.generations.append((first, size))

    def candidates(self, start: int, stop: int) -> np.ndarray:
        """Candidates start … (at most) stop − 1, never past the end of the generation holding
        ``start``: the next generation depends on this one's errors."""
        s = self.sampler
        stop = min(stop, s.count)
        if start >= stop:
            return np.empty((0, s.n, s.n))
        while len(self.xs) <= start:
            self._advance()
        end = next(first + size for first, size in self.generations if first <= start < first + size)
        return np.array(self.xs[start:min(stop, end)]).reshape(-1, s.n, s.n)


@dataclass(frozen=True)
class CmaesSampler:
    """CMA-ES over the n² entries of C0 within [low, high] (an adaptive sampler).

    Attributes:
        n: neurons (= actuated joints); C0 is n×n.
        count: the evaluation budget [candidates (rollouts)], ≥ 1.
        seed: seeds every random choice, ≥ 0.
        sigma: initial step size σ0 [C0 units], > 0 and at most high − low.
        population: candidates per generation (None: 4 + ⌊3 ln n²⌋; doubled at each restart).
        low, high: the box of every entry, low < high.
    """

    n: int
    count: int = DEFAULT_BUDGET
    seed: int = 0
    sigma: float = DEFAULT_SIGMA
    population: int | None = None
    low: float = -1.0
    high: float = 1.0
    _run: _Run = field(init=False, repr=False, compare=False)
    kind = "cmaes"
    #: The search loop tells an adaptive sampler the errors of what it simulated.
    adaptive = True

    def __post_init__(self) -> None:
        Grid(self.n, 1, self.low, self.high)  # the grid's checks of n and the range
        if not self.low < self.high:
            raise ParameterError("grid range", (self.low, self.high), "needs low < high for a continuous search")
        _whole("candidates", self.count, 1)
        check_candidate_count(int(self.count), f"--candidates {self.count}", "give a smaller budget")
        _whole("seed", self.seed, 0)
        width = self.high - self.low
        if isinstance(self.sigma, bool) or not isinstance(self.sigma, (int, float, np.floating)) or \
                not math.isfinite(self.sigma) or not 0 < self.sigma <= width:
            raise ParameterError("cmaes sigma", self.sigma, f"must be a step size > 0 and ≤ {width:g} (high − low) "
                                 f"[C0 units]; default {DEFAULT_SIGMA:g}")
        if self.population is not None:
            _whole("cmaes population", self.population, 2)
            if self.population > MAX_POPULATION:
                raise ParameterError("cmaes population", self.population, f"must be at most {MAX_POPULATION}")
        _import_cma()  # the install hint now, not at the first candidate
        object.__setattr__(self, "_run", _Run(self))

    def __len__(self) -> int:
        return int(self.count)

    def candidates(self, start: int, stop: int) -> np.ndarray:
        """Candidates start … stop − 1 (0-based), shape (k, n, n), k ≤ stop − start: a chunk ends
        with its generation, whose errors (:meth:`tell`) choose the next."""
        return self._run.candidates(int(start), int(stop))

    def candidate(self, index: int) -> np.ndarray:
        return self.candidates(index, index + 1)[0]

    def tell(self, start: int, errors) -> None:
        """The task errors of candidates start … start + len(errors) − 1, as the search simulated
        them (reach [m], circle [m²]; inf or NaN: no score). Errors that differ from ones told
        before for the same positions rewind the optimiser there."""
        errors = np.asarray(errors, dtype=np.float64).ravel()
        errors = np.where(np.isfinite(errors), errors, WORST_ERROR).tolist()
        run = self._run
        start = int(start)
        if start > len(run.errors):
            raise RuntimeError(f"errors told from candidate {start + 1}, but only {len(run.errors)} are known")
        if run.errors[start:start + len(errors)] != errors[:len(run.errors) - start]:
            run = _Run(self)  # the candidates are a pure function of the errors told so far: rewind
            run.errors = self._run.errors[:start]
            object.__setattr__(self, "_run", run)
            run.candidates(start, start + 1)  # regenerate up to the generation holding ``start``
        if start + len(errors) > len(run.xs):
            raise RuntimeError(f"errors told for candidates up to {start + len(errors)}, "
                               f"but only {len(run.xs)} were generated")
        run.errors[start:start + len(errors)] = errors

    def describe(self) -> dict:
        run = self._run
        return {"sampler": self.kind, "candidates": self.count, "seed": self.seed, "sigma": self.sigma,
                "population": self.population or default_population(self.n), "restarts": run.restarts,
                "low": self.low, "high": self.high, "rounding": ROUNDING,
                "optimizer": "CMA-ES (cmaes package) with IPOP restarts, minimising the task error"}
