"""The ``census`` task kind of a sweep: a batch of n-neuron short-circuit DEP runs per task, each
classified by its attractor (:mod:`dep_arm.census`; docs/census.md). No arm and no starts: a task is
(n, κ, τ, ρ, h, C reset, seed), its runs' x0 and C0 drawn from (n, seed) by ``options.sampler``.

::

    kind = "census"
    [options]
    runs = 200                 # runs per task (sobol: a power of two)
    steps = 8000               # DEP steps per run [steps]
    window = 500               # the tail the classifier reads [steps]
    max_period = 16            # the longest period looked for [steps]
    sampler = "uniform"        # uniform | sobol: x0 on [−1, 1]^n, C0 on [−1, 1]^{n×n}
    perturb = "none"           # none | ulp: x0's first component one ulp up (the rounding rerun)
    [axes]                     # n (default 2 … 10), kappa, tau, rho, h, c_reset, seed
    n = [2, 3, 4]
    seed = [0, 1]
"""

from __future__ import annotations

from dep_arm.census.classify import Thresholds
from dep_arm.census.draws import PERTURBATIONS, SAMPLERS
from dep_arm.census.run import CensusSettings, census_runs, check_dimension
from dep_arm.checks import check_count, choice
from dep_arm.errors import ParameterError
from dep_arm.params import DepParams
from dep_arm.sweep.tasks import COMMON_AXES, Kind, typed_columns

_SETTINGS = CensusSettings()
#: Runs per task when the spec does not say: the default census (9 dimensions × 200 runs).
DEFAULT_RUNS = 200


def settings_of(options: dict) -> CensusSettings:
    """The :class:`~dep_arm.census.run.CensusSettings` of a task's options, errors named as spec keys."""
    try:
        return CensusSettings(steps=options["steps"], window=options["window"], max_period=options["max_period"],
                              thresholds=Thresholds())
    except ParameterError as error:
        raise ParameterError(f"options.{error.name}", error.value, error.valid) from None


def check_census_task(arm, fields: dict) -> None:
    """Refuse, before anything runs, options that no task can use (a window too long for the steps, a
    Sobol batch that is not a power of two)."""
    settings_of(fields["options"])
    runs = fields["options"]["runs"]
    if fields["options"]["sampler"] == "sobol" and runs & (runs - 1):
        raise ParameterError("options.runs", runs, "must be a power of two with sampler = \"sobol\" (its points are "
                             "balanced in blocks of 2^k): e.g. 256, 512, 1024")


def run_census(fields: dict) -> dict:
    """One census batch: a row per run with its class, period, Lyapunov exponent, settling step, spectrum."""
    o, p = fields["options"], fields["params"]
    rows = census_runs(fields["n"], DepParams(**p), runs=o["runs"], seed=fields["seed"], sampler=o["sampler"],
                       perturb=o["perturb"], settings=settings_of(o))
    base = {"task": fields["key"], "n": fields["n"], **{k: p[k] for k in ("kappa", "tau", "rho", "h", "c_reset")},
            "seed": fields["seed"], "sampler": o["sampler"], "perturb": o["perturb"], "steps": o["steps"]}
    return typed_columns([{**base, **row} for row in rows], CENSUS)


CENSUS = Kind(
    "census", run_census,
    options={"runs": (DEFAULT_RUNS, check_count), "steps": (_SETTINGS.steps, check_count),
             "window": (_SETTINGS.window, check_count), "max_period": (_SETTINGS.max_period, check_count),
             "sampler": ("uniform", choice(*SAMPLERS)), "perturb": ("none", choice(*PERTURBATIONS))},
    axes={"n": (tuple(range(2, 11)), check_dimension),
          **{k: COMMON_AXES[k] for k in ("kappa", "tau", "rho", "h", "c_reset", "seed")}},
    columns={"run": "int64", "attractor": "string", "period": "int64", "settling_step": "int64",
             "lyapunov": "float64", "lyapunov_first": "float64", "lyapunov_second": "float64",
             "near_period": "int64", "period_residual": "float64", "amplitude": "float64",
             "moving_joints": "float64", "eig_abs": "list<float64>", "eig_angle": "list<float64>",
             "rotation_angles": "list<float64>", "c_hat_drift": "float64", "eq12_radius": "float64",
             "eq12_radius_std": "float64"},
    takes_starts=False,
    no_starts="each run's x0 and C0 are drawn from (n, seed) by options.sampler",
    task_columns={"task": "string", "n": "int64", "kappa": "float64", "tau": "float64", "rho": "float64",
                  "h": "float64", "c_reset": "bool", "seed": "int64", "sampler": "string", "perturb": "string",
                  "steps": "int64"},
    check_task=check_census_task)
