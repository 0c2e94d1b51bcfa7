"""The census's attractor classifier, for DEP of any dimension n.

Each run is read at its end, over its last ``window`` steps (the tail), in this order; the first rule
that holds names the class. y^t = x^{t+1} is the newest output after t steps.

1. ``zero``: every |y^t_i| < ``zero`` over the tail (DEP decayed to its fixed point x = 0).
2. ``fixed``: a non-zero fixed point, |y^t_i − y^{t−1}_i| < ``same`` for every i over the tail. (x
   frozen while C decays towards ρ: Ĉ keeps its norm κ until ‖C‖ ≈ ρ, after about
   τ ln(‖C‖/ρ) steps, so in DEP this is a long transient on the way to zero, reported as seen.)
3. ``periodic`` with period p: the smallest p in 2 … ``max_period`` with |y^t_i − y^{t−p}_i| < ``same``
   over the tail. The test is exact up to ``same`` and made in the kernel at every step, so the
   settling step (the first step from which the rule holds to the end) is exact too.
4. Otherwise the largest Lyapunov exponent decides (:mod:`dep_arm.census.lyapunov`; the tangent
   dynamics over the second half of the run, split into two quarters that must agree):
   ``chaotic`` when both quarters are ≥ ``band``; ``quasi-periodic`` when both are within ±``band``
   of 0 (the motion is on a torus: not periodic up to max_period, no contraction, no expansion
   — which includes an orbit of period > max_period whose contraction is weaker than the band);
   ``undecided`` when the quarters disagree or agree on a contraction the tail does not show
   as periodic (still on its way; a longer run may settle it).

Reported with every class (not used to decide it): Ĉ's eigenvalues at the last step (moduli and
angles), the rotation angles (in (0, π]) of the eigenvalues of Ĉ averaged over the tail whose
modulus exceeds 1 (the modes tanh holds at a finite amplitude; for a 2-D rotation Ĉ ≈ s R(φ) this
is φ), the drift of that average from the window before, the eq 12 angle's radius on the paper's
arm, and how many joints move (the participation ratio of the tail's variance). The eigenvalues
come from LAPACK (numpy.linalg.eigvals), outside the arithmetic contract: a report, which decides
nothing.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from dep_arm.census.lyapunov import NEUTRAL, POSITIVE, estimate, judge
from dep_arm.errors import ParameterError

CLASSES = ("zero", "fixed", "periodic", "quasi-periodic", "chaotic", "undecided")
#: The paper's arm's links [m], for the eq 12 radius a run would trace on it.
PAPER_LINKS = (0.5, 0.5)


@dataclass(frozen=True)
class Thresholds:
    """Where the classifier draws its lines.

    Attributes:
        same: y^t ≈ y^{t−p} when every component differs by less than this (DEP units, |y| ≤ 1).
        zero: y ≈ 0 when every component is below this.
        band: the Lyapunov neutral band [1/step]: chaos needs both quarters ≥ band, a torus both within ±band.
            A neutral direction shows ≲ ln 2 / L in a quarter of L steps (3.5e-4 for L = 2000, the default
            run's quarter); the chaotic runs of the census have λ of a few 1e-3 to 1e-2 at κ = 2.5,
            τ = 100 (docs/census.md), so the band sits between.
    """

    same: float = 1e-8
    zero: float = 1e-8
    band: float = 1.5e-3

    def __post_init__(self):
        for name in ("same", "zero", "band"):
            value = getattr(self, name)
            if not isinstance(value, (int, float)) or not math.isfinite(value) or value <= 0:
                raise ParameterError(name, value, "must be a finite number > 0")


def periodicity(last_moved: np.ndarray, last_nonzero: int, steps: int, window: int) -> tuple[str | None, int | None,
                                                                                             int | None]:
    """(class, period, settling step) from the kernel's trackers, or (None, None, None) when no rule
    1-3 holds over the last ``window`` steps."""
    tail_start = steps - window + 1
    if last_nonzero < tail_start:
        return "zero", 1, last_nonzero + 1
    for p in range(1, len(last_moved)):
        if last_moved[p] < tail_start:
            return ("fixed" if p == 1 else "periodic"), p, last_moved[p] + 1
    return None, None, None


def dynamics_class(first_sum: float, second_sum: float, collapsed: bool, steps: int, lyap_from: int,
                   thresholds: Thresholds) -> tuple[str, object]:
    """Rule 4: (class, Lyapunov estimate) of a run that is neither zero, fixed nor periodic."""
    est = estimate(first_sum, second_sum, steps, lyap_from, collapsed)
    verdict = judge(est, thresholds.band)
    return {POSITIVE: "chaotic", NEUTRAL: "quasi-periodic"}.get(verdict, "undecided"), est


def spectrum(C_hat: np.ndarray) -> tuple[list[float], list[float]]:
    """Ĉ's eigenvalues as (moduli, angles [rad] in (−π, π]), largest modulus first, then by angle."""
    values = np.linalg.eigvals(C_hat)
    order = np.lexsort((np.angle(values), -np.abs(values)))
    values = values[order]
    return [float(v) for v in np.abs(values)], [float(v) for v in np.angle(values)]


def rotation_angles(C_hat_mean: np.ndarray) -> list[float]:
    """Angles in (0, π] of the eigenvalues of modulus > 1 (one per complex pair), largest modulus first."""
    values = np.linalg.eigvals(C_hat_mean)
    values = values[np.argsort(-np.abs(values), kind="stable")]
    return [float(np.angle(v)) for v in values if abs(v) > 1.0 and (v.imag > 0 or (v.imag == 0 and v.real < 0))]


def eq12_radius(xs: np.ndarray, links=PAPER_LINKS) -> tuple[float | None, float | None]:
    """Mean and standard deviation [m] of the radius the paper's arm traces under eq 12 over a tail xs
    (T, n): θ2 is the angle at x^t of the triangle x^{t+1}, x^t, x^{t−1} (law of cosines), the radius
    |l1 + l2 e^{iθ2}|. Steps where the triangle is degenerate (a side of length 0 in floating point) are
    left out; None when all are.

    With u = x^{t+1} − x^t and w = x^t − x^{t−1}, the law of cosines' (b² + c² − a²) / (2bc) is
    −u·w / (|u| |w|), computed from the unit vectors so that tiny sides neither underflow nor divide by 0.
    """
    u, w = xs[2:] - xs[1:-1], xs[1:-1] - xs[:-2]
    b, c = np.sqrt((u * u).sum(axis=1)), np.sqrt((w * w).sum(axis=1))
    ok = (b > 0) & (c > 0)
    if not ok.any():
        return None, None
    cos = np.clip(-((u[ok] / b[ok, None]) * (w[ok] / c[ok, None])).sum(axis=1), -1.0, 1.0)
    l1, l2 = links
    r = np.sqrt(np.maximum(l1 * l1 + l2 * l2 + 2 * l1 * l2 * cos, 0.0))
    return float(r.mean()), float(r.std())


def moving_joints(xs: np.ndarray) -> float:
    """The participation ratio (Σ v_i)² / Σ v_i² of the tail's per-component variances v (1 … n);
    0 when nothing moves. (v is scaled by its largest entry first, so tiny motions do not underflow.)"""
    v = xs.var(axis=0)
    top = float(v.max())
    if not top > 0.0:
        return 0.0
    v = v / top
    return float(v.sum()) ** 2 / float((v * v).sum())
