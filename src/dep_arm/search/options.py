"""How a search runs: :class:`SearchOptions`, validated on construction, and its checks."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

from dep_arm.checks import is_whole
from dep_arm.engine.select import check_engine
from dep_arm.errors import ParameterError
from dep_arm.params import DEFAULT_STEPS, MAX_STEPS

#: "first": the paper's first success in grid order; "fastest": the fewest DEP steps; "robust":
#: the first success in grid order that also succeeds in all K perturbed rollouts (dep_arm.robustness).
OBJECTIVES = ("first", "fastest", "robust")
#: The perturbed rollouts of the "robust" objective unless told otherwise (x0 and tanh, K = 16).
DEFAULT_ROBUST = {"K": 16, "perturb": ("x0", "tanh")}


def check_steps(steps) -> int:
    """ParameterError unless ``steps`` is a whole number of DEP steps from 1 to MAX_STEPS."""
    if not is_whole(steps) or not 1 <= steps <= MAX_STEPS:
        raise ParameterError("steps", steps, f"must be a whole number of DEP steps from 1 to {MAX_STEPS:,}")
    return int(steps)


def check_chunk_size(chunk_size) -> int:
    """ParameterError unless ``chunk_size`` (candidates per kernel call) is a whole number ≥ 1."""
    if not is_whole(chunk_size) or chunk_size < 1:
        raise ParameterError("chunk_size", chunk_size, "must be a whole number ≥ 1")
    return int(chunk_size)


@dataclass(frozen=True)
class SearchOptions:
    """How a search runs; each value is checked when the options are made (ParameterError naming it).

    Attributes:
        steps: rollout length per candidate [steps], 1 to :data:`~dep_arm.params.MAX_STEPS`
            (default :data:`~dep_arm.params.DEFAULT_STEPS`, the paper's 20,000).
        grid: the candidates, a :class:`~dep_arm.search.grid.Grid` or a sampler of
            :mod:`dep_arm.search.samplers`; None (default): the paper's grid (8 values on [-1, 1]
            per entry) up to 2 joints, Sobol beyond, chosen for the arm when the search starts.
        chunk_size: candidates per kernel call, ≥ 1; None (default): DEFAULT_CHUNK, or
            FASTEST_CHUNK for "fastest" and for the scalar engine (:mod:`dep_arm.search.search`).
        engine: "simd" (default: fast, SIMD lanes) or "scalar" (one candidate per thread); both
            bit-identical to the reference.
        objective: "first" (default, the paper's): the first success in grid order; "fastest": the
            success in the fewest DEP steps; "robust": the first success in grid order that also
            succeeds in all K perturbed rollouts.
        robust: the perturbed rollouts' options (K, perturb, delta, sigma, seed: those of
            :func:`dep_arm.robustness.check_options`); with them the solution's robustness is
            reported. The "robust" objective fills in :data:`DEFAULT_ROBUST` for those not given.
            None (default): no perturbed rollouts unless the objective is "robust".
    """

    steps: int = DEFAULT_STEPS
    grid: object = None
    chunk_size: int | None = None
    engine: str = "simd"
    objective: str = "first"
    robust: dict | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "steps", check_steps(self.steps))
        if self.chunk_size is not None:
            object.__setattr__(self, "chunk_size", check_chunk_size(self.chunk_size))
        check_engine(self.engine)
        if self.objective not in OBJECTIVES:
            raise ParameterError("objective", self.objective, f"must be one of {', '.join(OBJECTIVES)}")
        if self.grid is not None and not all(hasattr(self.grid, name) for name in ("n", "candidates", "describe")):
            raise ParameterError("grid", type(self.grid).__name__, "must be a Grid or a sampler "
                                 "(dep_arm.search.grid, dep_arm.search.samplers)")
        if self.robust is not None and not isinstance(self.robust, dict):
            raise ParameterError("robust", self.robust, "must be a dict of the perturbed rollouts' options "
                                 "(K, perturb, delta, sigma, seed)")
        if self.robust_options:
            from dep_arm.robustness import check_options

            try:
                check_options(**self.robust_options)
            except TypeError:
                unknown = sorted(set(self.robust_options) - {"K", "perturb", "delta", "sigma", "seed"})
                raise ParameterError("robust", unknown, "are not options of the perturbed rollouts: "
                                     "give K, perturb, delta, sigma or seed") from None

    @property
    def robust_options(self) -> dict:
        """The perturbed rollouts' options in effect: with the "robust" objective :data:`DEFAULT_ROBUST`
        for those not given; {} when there are none."""
        if self.objective == "robust":
            return {**DEFAULT_ROBUST, **(self.robust or {})}
        return dict(self.robust or {})

    def replace(self, **changes) -> SearchOptions:
        """These options with ``changes`` (checked again)."""
        return dataclasses.replace(self, **changes)


def search_options(options: SearchOptions | None = None, **keywords) -> SearchOptions:
    """``options`` (default ``SearchOptions()``) with the keyword options given; TypeError for a
    keyword that is not an option."""
    options = SearchOptions() if options is None else options
    if not isinstance(options, SearchOptions):
        raise ParameterError("options", type(options).__name__, "must be a SearchOptions")
    return options.replace(**keywords) if keywords else options
