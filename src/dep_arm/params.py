"""The DEP rule's parameters (paper eqs 6-8), frozen and validated on construction."""

from __future__ import annotations

import math
import numbers
from dataclasses import asdict, dataclass

from dep_arm.errors import ParameterError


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

    Defaults: ``kappa = 2``, ``tau = 10``, ``rho = 1e-6``, ``h = 0`` -- the starting points of
    DESIGN.md §1 (kappa = 2 gave 25/25 random reach trials, 1.5 fewer); see README "Parameters".
    """

    tau: float = 10.0
    kappa: float = 2.0
    rho: float = 1e-6
    h: float = 0.0
    c_reset: bool = False

    def __post_init__(self) -> None:
        for name in ("tau", "kappa", "rho"):
            value = getattr(self, name)
            if not _is_real(value) or not math.isfinite(value) or value <= 0:
                raise ParameterError(name, value, "must be a finite number > 0")
        if not _is_real(self.h) or not math.isfinite(self.h):
            raise ParameterError("h", self.h, "must be a finite number")
        if not isinstance(self.c_reset, bool):
            raise ParameterError("c_reset", self.c_reset, "must be True or False")
        # Normalise to plain floats so JSON output and numba signatures are stable.
        for name in ("tau", "kappa", "rho", "h"):
            object.__setattr__(self, name, float(getattr(self, name)))

    def to_dict(self) -> dict:
        return asdict(self)


def _is_real(value: object) -> bool:
    return isinstance(value, numbers.Real) and not isinstance(value, bool)
