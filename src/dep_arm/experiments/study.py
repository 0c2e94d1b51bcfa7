"""What every search experiment shares: running trials, the result type, writing tables.

A *study* is a list of searches (:func:`dep_arm.search.search.search`), one per trial of a
protocol. :class:`SearchStudy` holds them with their protocol labels and writes one CSV row
and one JSON object per trial; the experiments add their own summary rows and figures.
"""

from __future__ import annotations

import dataclasses
import csv
import os
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from dep_arm._files import ensure_out, prepare_out  # noqa: F401 (the experiments' import of them)
from dep_arm.errors import DepArmError, OutputFolderError  # noqa: F401

if TYPE_CHECKING:
    from dep_arm.kinematics import Arm
    from dep_arm.params import DepParams
    from dep_arm.search.grid import Grid
    from dep_arm.search.result import SearchResult

Progress = Callable[[str], None]


class ExperimentError(DepArmError):
    """An experiment cannot run as asked (its inputs or where its results go)."""


def to_stderr(line: str) -> None:
    """The default progress: one line per trial on stderr (stdout stays for ``--json``)."""
    print(line, file=sys.stderr, flush=True)


def quiet(line: str) -> None:
    """Progress that prints nothing."""


class Outcome:
    """What ``dep-arm experiment`` reads of a study besides its JSON: ``successes`` of ``total``, and
    ``all_found`` (exit status 0) when every one succeeded."""

    @property
    def all_found(self) -> bool:
        return self.successes == self.total


class Measurement(Outcome):
    """A study that measures (a comparison, a setting swept) rather than passing or failing: its
    ``all_found`` is always True, so ``dep-arm experiment`` exits 0 whatever it measured. Its
    ``total`` counts its ``rows`` unless it says otherwise."""

    all_found = True

    @property
    def total(self) -> int:
        return len(self.rows)


@dataclass(frozen=True)
class TrialSpec:
    """One search to run: ``task`` from ``start`` [m], named ``name`` (its recording's file
    stem), with ``label`` (protocol indices and values, JSON-serialisable) for the tables, under
    ``params`` (None: the study's DEP parameters)."""

    name: str
    task: object
    start: np.ndarray
    label: dict
    params: DepParams | None = None


@dataclass
class SearchStudy(Outcome):
    """The trials of one search experiment.

    Attributes:
        experiment: "reach", "circle", "tolerance" or "sensitivity".
        seed: the protocol's seed.
        trials: one search per trial, in protocol order.
        labels: per trial, its protocol indices and values (the CSV's leading columns).
        elapsed_s: wall time of the whole study [s].
        files: what was written (tables, figures, recordings), absolute paths.
        info: protocol and settings (JSON-serialisable), added to the JSON object.
        analysis: per trial, derived facts about its solution (CSV columns after the search's,
            and ``analysis`` in each trial's JSON); empty when the experiment adds none.
        robustness: per trial, the found solution's :class:`~dep_arm.robustness.Robustness`
            (None where nothing was found); empty when it was not measured (``robust=False``).
    """

    experiment: str
    seed: int
    trials: list[SearchResult]
    labels: list[dict]
    elapsed_s: float
    files: list[str] = field(default_factory=list)
    info: dict = field(default_factory=dict)
    analysis: list[dict] = field(default_factory=list)
    robustness: list = field(default_factory=list)

    @property
    def total(self) -> int:
        return len(self.trials)

    @property
    def successes(self) -> int:
        return sum(1 for r in self.trials if r.found)

    def search_steps(self) -> np.ndarray:
        """Search steps of the trials that succeeded, in trial order."""
        return np.array([r.search_steps for r in self.trials if r.found], dtype=float)

    def rows(self) -> list[dict]:
        """One flat row per trial (the CSV)."""
        extra = self.analysis or [{} for _ in self.trials]
        robust = [robust_row(b) for b in self.robustness] or [{} for _ in self.trials]
        return [dict(label, **trial_row(r), **more, **rb)
                for label, r, more, rb in zip(self.labels, self.trials, extra, robust)]

    @property
    def robust_successes(self) -> int | None:
        """Trials whose solution succeeded in all K perturbed rollouts; None when not measured."""
        if not self.robustness:
            return None
        return sum(1 for b in self.robustness if b is not None and b.all_succeed)

    def robust_summary(self) -> dict:
        """``robust_successes`` and how robustness was measured (empty when it was not)."""
        if not self.robustness:
            return {}
        measured = [b for b in self.robustness if b is not None]
        return {"robust_successes": self.robust_successes,
                "robust_K": self.info.get("robustness", {}).get("K", measured[0].K if measured else None),
                "robust_perturbation": measured[0].perturbation if measured else None}

    def to_json(self) -> dict:
        robust = [{"robustness": robust_json(b)} for b in self.robustness] or [{}] * self.total
        out = {
            "experiment": self.experiment,
            "seed": self.seed,
            "total": self.total,
            "successes": self.successes,
            "trials": [dict(r.to_json(), protocol=label, **({"analysis": more} if more else {}), **rb)
                       for label, r, more, rb in zip(self.labels, self.trials, self.analysis or [{}] * self.total,
                                                     robust)],
            "elapsed_s": self.elapsed_s,
            "summary": {**summary(self.trials), **self.robust_summary()},
            "files": self.files,
        }
        out.update(self.info)
        return out


def summary(trials: Sequence[SearchResult]) -> dict:
    """Successes and the distribution of search steps and hit steps over the found trials."""
    found = [r for r in trials if r.found]
    steps = np.array([r.search_steps for r in found], dtype=float)
    hits = np.array([r.hit_step for r in found], dtype=float)
    return {
        "trials": len(trials),
        "successes": len(found),
        "median_search_steps": _stat(np.median, steps),
        "q1_search_steps": _stat(lambda v: np.percentile(v, 25), steps),
        "q3_search_steps": _stat(lambda v: np.percentile(v, 75), steps),
        "min_search_steps": _stat(np.min, steps),
        "max_search_steps": _stat(np.max, steps),
        "mean_search_steps": _stat(np.mean, steps),
        "median_hit_step": _stat(np.median, hits),
    }


def _stat(fn, values: np.ndarray) -> float | None:
    return float(fn(values)) if values.size else None


def trial_row(r: SearchResult) -> dict:
    """The CSV columns of one search: outcome, C0 entries, best error, time, recording."""
    row = {
        "found": r.found,
        "search_steps": r.search_steps if r.found else "",
        "hit_step": r.hit_step if r.found else "",
        "candidates_tried": r.candidates_tried,
        "error_at_hit": "" if r.error_at_hit is None else r.error_at_hit,
        "best_error": float(r.rollout.best),
    }
    n = r.C0.shape[0]
    for i in range(n):
        for j in range(n):
            row[f"C0_{i}{j}"] = float(r.C0[i, j])
    row["elapsed_s"] = round(r.elapsed_s, 4)
    row["recording"] = r.recording or ""
    return row


def robust_row(b) -> dict:
    """The CSV columns of one trial's robustness: robust (all K perturbed rollouts succeed),
    robust_k, robust_K and divergence_step [steps] (median over K; "never" when the median rollout
    never left the band, empty for a trial without a solution)."""
    if b is None:
        return {"robust": False, "robust_k": "", "robust_K": "", "divergence_step": ""}
    return {"robust": b.all_succeed, "robust_k": b.k, "robust_K": b.K,
            "divergence_step": "never" if b.divergence_step is None else b.divergence_step}


def robust_json(b) -> dict | None:
    """One trial's ``robustness`` object: the issue's {k, K, perturbation, hit_steps, divergence_step},
    with ``robust`` and the per-rollout divergence steps; None for a trial without a solution."""
    if b is None:
        return None
    return dict(b.to_json(), robust=b.all_succeed, divergence_steps=list(b.divergence_steps),
                nominal_hit_step=b.nominal_hit_step)


def measure_robustness(arm: Arm, specs: Sequence[TrialSpec], results: Sequence[SearchResult]) -> tuple[list, float]:
    """Per trial, :func:`dep_arm.robustness.solution_robustness` of its solution with the defaults
    (K = 16 rollouts, x0 moved by 1e-9 relative and libm's tanh), over the search's rollout length;
    None where nothing was found. Returns them and their wall time [s]."""
    from dep_arm.robustness import solution_robustness

    t0 = time.perf_counter()
    out = [solution_robustness(arm, spec.task, r.params, r.C0, r.x0, q_start=r.q_start, steps=r.rollout_steps)
           if r.found else None for spec, r in zip(specs, results)]
    return out, time.perf_counter() - t0


def add_robustness(study: SearchStudy, arm: Arm, specs: Sequence[TrialSpec], progress: Progress | None) -> None:
    """Measure every solution's robustness (:func:`measure_robustness`) into ``study``: its wall time
    is added to ``elapsed_s`` (the protocol's) and kept as ``info["robustness"]["elapsed_s"]``."""
    from dep_arm.robustness import DEFAULT_DELTA, DEFAULT_K, DEFAULT_PERTURB

    study.robustness, seconds = measure_robustness(arm, specs, study.trials)
    study.elapsed_s += seconds
    study.info["robustness"] = {"K": DEFAULT_K, "perturb": list(DEFAULT_PERTURB), "delta": DEFAULT_DELTA,
                                "robust": "the solution succeeds in all K perturbed rollouts",
                                "elapsed_s": round(seconds, 3)}
    (progress or quiet)(f"{study.experiment} robustness: {study.robust_successes}/{study.successes} solutions "
                        f"succeed in all {DEFAULT_K} perturbed rollouts (x0 by {DEFAULT_DELTA:g}, libm tanh), "
                        f"{seconds:.2f} s")


def point_columns(prefix: str, p: np.ndarray) -> dict:
    """{prefix_x, prefix_y, prefix_z} [m] of a (3,) point."""
    return {f"{prefix}_{axis}": float(v) for axis, v in zip("xyz", p)}


def run_trials(
    arm: Arm,
    specs: Sequence[TrialSpec],
    experiment: str,
    *,
    params: DepParams,
    steps: int,
    grid: Grid | None,
    engine: str,
    record_dir: Path | None,
    progress: Progress | None,
    reuse: Sequence[SearchResult] = (),
) -> tuple[list[SearchResult], float]:
    """Search every trial in order, each under its own ``params`` or the study's (recording each
    when ``record_dir`` is given); return the results and the wall time [s]. One progress line per trial.

    A result in ``reuse`` that is the same search (same start, task, parameters, rollout
    length and grid) stands in for running it again.
    """
    from dep_arm.search.grid import Grid
    from dep_arm.search.search import search

    progress = progress or quiet
    results = []
    t0 = time.perf_counter()
    for k, spec in enumerate(specs):
        spec_params = spec.params or params
        same = next((r for r in reuse if _same_search(r, spec, spec_params, steps, grid or Grid(arm.n_joints))), None)
        if same is not None:
            results.append(same)
            progress(f"{experiment} {k + 1:>{len(str(len(specs)))}}/{len(specs)} {spec.name}: {outcome(same)} "
                     "(the same search as an earlier trial, reused)")
            continue
        result = search(arm, spec.task, spec.start, spec_params, steps=steps, grid=grid, engine=engine)
        if record_dir is not None:
            from dep_arm.recording import record_search

            written = record_search(result, record_dir / f"{spec.name}.rrd", arm.joint_names)
            result = dataclasses.replace(result, recording=str(written))
        results.append(result)
        progress(f"{experiment} {k + 1:>{len(str(len(specs)))}}/{len(specs)} {spec.name}: {outcome(result)}")
    return results, time.perf_counter() - t0


def default_arm() -> Arm:
    """The paper's arm: the bundled 2-DOF planar URDF."""
    from dep_arm.kinematics import Arm, default_urdf_path

    return Arm.from_urdf(default_urdf_path())


#: A study's trials: plan(arm, seed, params) -> (the trials, what the study's JSON says of its protocol).
Plan = Callable[["Arm", int, "DepParams"], "tuple[list[TrialSpec], dict]"]


def run_study(experiment: str, arm: Arm | None, plan: Plan, *, seed: int, params: DepParams | None, steps: int,
              grid: Grid | None, engine: str, out: Path | str | None, record: bool, progress: Progress | None,
              study_type: type[SearchStudy] = SearchStudy, reuse: Sequence[SearchResult] = (),
              analyse: Callable[[SearchResult], dict] | None = None,
              extend: Callable[[SearchStudy, Arm, DepParams, Path | None], None] | None = None, robust: bool = False,
              outputs: Callable[[SearchStudy, Arm, Path], None] | None = None, **fields) -> SearchStudy:
    """What every search experiment does, in its order: the defaults (the paper's arm, DepParams()),
    the seed and the results folder checked before any work, the trials of ``plan``, each searched
    (:func:`run_trials`; recorded under ``out/recordings`` with ``record``), the study (a
    ``study_type`` with ``fields``), each trial's ``analyse``, ``extend(study, arm, params,
    record_dir)`` (further searches of the same trials), the solutions' robustness (with ``robust``,
    :func:`add_robustness`), then ``outputs(study, arm, out)`` (with ``out``)."""
    from dep_arm.experiments.protocols import check_seed
    from dep_arm.params import DepParams

    arm = arm or default_arm()
    params = params or DepParams()
    seed = check_seed(seed)
    out = prepare_out(out) if out is not None else None
    specs, info = plan(arm, seed, params)
    record_dir = out / "recordings" if (out is not None and record) else None
    results, elapsed = run_trials(arm, specs, experiment, params=params, steps=steps, grid=grid, engine=engine,
                                  record_dir=record_dir, progress=progress, reuse=reuse)
    study = study_type(experiment, seed, results, [s.label for s in specs], elapsed, info=info, **fields)
    if analyse is not None:
        study.analysis = [analyse(r) for r in results]
    if extend is not None:
        extend(study, arm, params, record_dir)
    if robust:
        add_robustness(study, arm, specs, progress)
    if out is not None and outputs is not None:
        outputs(study, arm, out)
    return study


def _same_search(r: SearchResult, spec: TrialSpec, params: DepParams, steps: int, grid: Grid) -> bool:
    from dep_arm.tasks import ReachTask

    task = spec.task
    return (isinstance(task, ReachTask) and r.kind == "reach" and np.array_equal(r.start, spec.start)
            and np.array_equal(r.target, task.target) and r.tolerance == task.tolerance and r.params == params
            and r.rollout_steps == steps and r.grid == grid)


def outcome(r: SearchResult) -> str:
    if r.found:
        return (f"found at search step {r.search_steps} (DEP step {r.hit_step}), "
                f"{r.elapsed_s:.2f} s")
    return f"not found in {r.candidates_tried} candidates (best error {r.rollout.best:.3g}), {r.elapsed_s:.2f} s"


def portable_paths(value, base: Path):
    """``value`` with every absolute path in it made portable, so that results name no machine:
    paths inside ``base`` (the results folder: recordings, figures) relative to it, and the bundled
    URDFs by their name in the repository (``urdf/planar_2dof/planar_2dof.urdf``). Other strings,
    and paths elsewhere (a user's own URDF), are left as they are."""
    if isinstance(value, dict):
        return {k: portable_paths(v, base) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [portable_paths(v, base) for v in value]
    if isinstance(value, Path):
        value = str(value)
    if not (isinstance(value, str) and os.path.isabs(value)):
        return value
    from dep_arm.kinematics.urdf import bundled_urdf_dir

    path = Path(value).resolve()
    for root, prefix in ((Path(base).resolve(), ""), (bundled_urdf_dir(), "urdf/")):
        if path.is_relative_to(root):
            return prefix + path.relative_to(root).as_posix()
    return value


def write_csv(path: Path, rows: Sequence[dict]) -> Path:
    """Rows of dicts with the same keys → CSV (header from the first row); paths as :func:`portable_paths`."""
    with open(path, "w", newline="") as f:
        if rows:
            writer = csv.DictWriter(f, fieldnames=list(rows[0]))
            writer.writeheader()
            writer.writerows(portable_paths(list(rows), path.parent))
    return path


def write_json(path: Path, obj: dict) -> Path:
    """``obj`` as JSON at ``path``, its paths as :func:`portable_paths` (relative to the folder)."""
    with open(path, "w") as f:
        from dep_arm.strict_json import strict_json

        f.write(strict_json(portable_paths(obj, path.parent), indent=1))  # strict: no NaN/Infinity tokens
        f.write("\n")
    return path


def write_outputs(study: SearchStudy, out: Path, figures: Sequence[Callable[[], Path]],
                  extra_tables: Sequence[tuple[str, Sequence[dict]]] = ()) -> None:
    """``<experiment>.csv`` (one row per trial), extra CSV tables, the figures, then
    ``<experiment>.json`` listing every file written (recordings included)."""
    ensure_out(out)
    files = [write_csv(out / f"{study.experiment}.csv", study.rows())]
    files += [write_csv(out / name, rows) for name, rows in extra_tables]
    files += [make() for make in figures]
    recordings = dict.fromkeys(r.recording for r in study.trials if r.recording)  # reused trials share one
    write_study_json(study, out, files, recordings)


def write_study_json(study, out: Path, files: Sequence, extra: Sequence[str] = ()) -> Path:
    """``<experiment>.json`` in ``out``, last: the study with its ``files`` set to ``files`` (written
    before it), the JSON itself, then ``extra`` (the recordings)."""
    path = out / f"{study.experiment}.json"
    study.files = [str(f) for f in [*files, path]] + list(extra)
    return write_json(path, study.to_json())
