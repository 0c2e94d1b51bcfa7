"""The DEP rule's parameters (paper eqs 6-8), frozen and validated on construction."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

from dep_arm.checks import is_real
from dep_arm.errors import ParameterError


#: Rollout length per candidate [DEP steps] of every search, map and experiment unless told otherwise.
DEFAULT_STEPS = 20_000
#: Longest rollout a search or a robustness check accepts [steps]: step counts stay exact in the
#: kernels' float64 lane rows far beyond this, and a search this long already takes hours.
MAX_STEPS = 10**9
#: Largest gain κ and bias |h| accepted (see DepParams.__post_init__).
MAX_KAPPA = 1e6
MAX_BIAS = 1e6


@dataclass(frozen=True)
class DepParams:
    """Parameters of short-circuit DEP.

    Attributes:
        tau: time constant of the C update (eq 8) [steps]; C relaxes by 1/tau per step. > 0.
        kappa: gain of the normalisation Ĉ = kappa C / (‖C‖_F + rho) (eq 6) [-]. > 0; a
            rotation only persists for kappa > √2 (a normalised 2×2 rotation has scale kappa/√2).
        rho: regulariser of the normalisation (eq 6) [-]; keeps Ĉ finite when C → 0. > 0.
        h: bias of the activation y = tanh(Ĉ x + h) (eq 7) [-], the same for every neuron.
        c_reset: reproduce the earlier code base of Pinneri & Martius (2018), which set C to
            the zero matrix at t = 2 (paper Fig. 2B bottom). Never the default.

    Defaults: ``kappa = 2.5``, ``tau = 100``, ``rho = 1e-6``, ``h = 0``, chosen on evidence
    (``bench/defaults_study.py``, docs/design.md "Parameters"): of κ ∈ {1.5, 2, 2.5, 3, 4} × τ ∈ {5, 10, 20,
    50, 100} on the paper's reach and circle protocols at seeds 0-2, κ = 2.5 / τ = 100 solved the
    most (366 of 375 trials; the earlier κ = 2 / τ = 10 of DESIGN.md §1: 342), and on seed 3, which
    played no part in the choice, 121/125 (κ = 2 / τ = 10: 118/125).
    """

    tau: float = 100.0
    kappa: float = 2.5
    rho: float = 1e-6
    h: float = 0.0
    c_reset: bool = False

    def __post_init__(self) -> None:
        for name in ("tau", "kappa", "rho"):
            value = getattr(self, name)
            if not is_real(value) or not math.isfinite(value) or value <= 0:
                raise ParameterError(name, value, "must be a finite number > 0")
        if self.tau < 1:
            # C ← C + (ẋẋᵀ − C)/τ overshoots its target for τ < 1 and diverges for τ < 1/2 (inf, then NaN).
            raise ParameterError("tau", self.tau, "must be ≥ 1 [steps]: eq 8's Euler step overshoots below one "
                                 "step and diverges below 1/2")
        if self.kappa > MAX_KAPPA:
            raise ParameterError("kappa", self.kappa, f"must be ≤ {MAX_KAPPA:g}: ‖Ĉ‖ = κ, and beyond that tanh(Ĉx) is "
                                 "a sign function for any x the arm can tell apart (κC would also overflow)")
        if abs(self.h) > MAX_BIAS:
            raise ParameterError("h", self.h,
                                 f"must be within ±{MAX_BIAS:g}: tanh(z + h) is ±1 for every reachable z beyond")
        if not is_real(self.h) or not math.isfinite(self.h):
            raise ParameterError("h", self.h, "must be a finite number")
        if not isinstance(self.c_reset, bool):
            raise ParameterError("c_reset", self.c_reset, "must be True or False")
        # Normalise to plain floats so JSON output and numba signatures are stable.
        for name in ("tau", "kappa", "rho", "h"):
            object.__setattr__(self, name, float(getattr(self, name)))

    def to_dict(self) -> dict:
        return asdict(self)
