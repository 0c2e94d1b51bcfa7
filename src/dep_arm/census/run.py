"""A census batch: draw the runs, roll them out in the compiled kernel, classify each, one row per run.

This is what a ``census`` sweep task runs (:mod:`dep_arm.sweep.census_task`) and what the tests
call directly. A row holds the run's identity (n, seed, sampler, perturbation, run index: with
:func:`dep_arm.census.draws.draw` they give back its x0 and C0), its class and period, its Lyapunov
estimate, its settling step and the reported spectrum (:mod:`dep_arm.census.classify`).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from dep_arm.census.classify import (Thresholds, dynamics_class, eq12_radius, moving_joints, periodicity,
                                     rotation_angles, spectrum)
from dep_arm.census.draws import PERTURBATIONS, SAMPLERS, draw
from dep_arm.checks import check_count, check_whole
from dep_arm.errors import ParameterError
from dep_arm.params import DepParams

#: Largest n the census accepts (its cost grows as n² per step; the question asked is up to 10).
MAX_DIMENSION = 16
#: Largest period looked for (rule 3 of the classifier).
MAX_PERIOD_LIMIT = 64


@dataclass(frozen=True)
class CensusSettings:
    """How each run of a census batch is rolled out and read.

    Attributes:
        steps: DEP steps per run [steps]; the Lyapunov exponent is measured over the second half.
        window: the tail the classifier reads [steps], ≥ 2 · max_period, ≤ steps // 4.
        max_period: the longest period looked for [steps], 2 … 64.
        thresholds: the classifier's (:class:`~dep_arm.census.classify.Thresholds`).
    """

    steps: int = 8000
    window: int = 500
    max_period: int = 16
    thresholds: Thresholds = field(default_factory=Thresholds)

    def __post_init__(self):
        check_count("steps", self.steps)
        check_count("window", self.window)
        check_count("max_period", self.max_period)
        if not 2 <= self.max_period <= MAX_PERIOD_LIMIT:
            raise ParameterError("max_period", self.max_period, f"must be within 2 … {MAX_PERIOD_LIMIT} [steps]")
        if self.window < 2 * self.max_period:
            raise ParameterError("window", self.window, f"must be ≥ 2 · max_period = {2 * self.max_period} [steps], "
                                 "so that a period is seen at least twice")
        if self.window > self.steps // 4:
            raise ParameterError("window", self.window, f"must be ≤ steps // 4 = {self.steps // 4} [steps]: the "
                                 "tail is read after the transient, and the Lyapunov halves need the second half")

    @property
    def lyap_from(self) -> int:
        """The Lyapunov exponent counts steps lyap_from + 1 … steps (the second half)."""
        return self.steps // 2


def check_dimension(name: str, value) -> int:
    n = check_whole(name, value)
    if not 1 <= n <= MAX_DIMENSION:
        raise ParameterError(name, value, f"must be a dimension 1 … {MAX_DIMENSION} (the number of DEP neurons)")
    return n


def simulate(x0s, C0s, v0s, params: DepParams, settings: CensusSettings):
    """The kernel's outputs for the runs x0s (N, n), C0s (N, n, n), v0s (N, 3n + n²)
    (:func:`dep_arm.census.kernel.census_kernel`)."""
    from dep_arm._interrupt import interruptible
    from dep_arm.census.kernel import census_kernel

    th = settings.thresholds
    return interruptible(census_kernel, np.ascontiguousarray(x0s, dtype=np.float64),
                         np.ascontiguousarray(C0s, dtype=np.float64), np.ascontiguousarray(v0s, dtype=np.float64),
                         params.tau, params.kappa, params.rho, params.h, params.c_reset, settings.steps,
                         settings.window, settings.window, settings.max_period, th.same, th.zero, settings.lyap_from)


def classify_runs(outputs, params: DepParams, settings: CensusSettings) -> list[dict]:
    """One dict per run: its class and everything the classifier reports (module docstring)."""
    xs, C, mean_now, mean_before, last_moved, residual, last_nonzero, lyap, collapsed = outputs
    th = settings.thresholds
    rows = []
    for k in range(xs.shape[0]):
        label, period, settling = periodicity(last_moved[k], int(last_nonzero[k]), settings.steps, settings.window)
        label_dyn, est = dynamics_class(float(lyap[k, 0]), float(lyap[k, 1]), bool(collapsed[k]), settings.steps,
                                        settings.lyap_from, th)
        label = label or label_dyn
        C_hat = params.kappa * C[k] / (np.sqrt((C[k] * C[k]).sum()) + params.rho)
        moduli, angles = spectrum(C_hat)
        radius, radius_std = eq12_radius(xs[k])
        near = int(np.argmin(residual[k, 1:])) + 1  # the best period candidate, for runs rule 3 missed
        rows.append({
            "attractor": label, "period": period, "settling_step": settling,
            "lyapunov": None if est.collapsed else est.exponent,
            "lyapunov_first": None if est.collapsed else est.first,
            "lyapunov_second": None if est.collapsed else est.second,
            "near_period": near, "period_residual": float(residual[k, near]),
            "amplitude": float(np.abs(xs[k]).max()), "moving_joints": moving_joints(xs[k]),
            "eig_abs": moduli, "eig_angle": angles, "rotation_angles": rotation_angles(mean_now[k]),
            "c_hat_drift": float(np.abs(mean_now[k] - mean_before[k]).max() / params.kappa),
            "eq12_radius": radius, "eq12_radius_std": radius_std})
    return rows


def census_runs(n: int, params: DepParams, *, runs: int, seed: int = 0, sampler: str = "uniform",
                perturb: str = "none", settings: CensusSettings | None = None) -> list[dict]:
    """The rows of one census batch: ``runs`` runs of n-neuron DEP drawn by (n, seed, sampler)."""
    n = check_dimension("n", n)
    runs = check_count("runs", runs)
    seed = check_whole("seed", seed)
    if sampler not in SAMPLERS:
        raise ParameterError("sampler", sampler, f"must be one of {', '.join(SAMPLERS)}")
    if perturb not in PERTURBATIONS:
        raise ParameterError("perturb", perturb, f"must be one of {', '.join(PERTURBATIONS)}")
    settings = settings or CensusSettings()
    draws = draw(n, seed, runs, sampler, perturb)
    rows = classify_runs(simulate(draws.x0s, draws.C0s, draws.v0s, params, settings), params, settings)
    return [{"run": k, **row} for k, row in enumerate(rows)]
