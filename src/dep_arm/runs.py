"""One library call per job of the command line: compute, then write what the job writes.

Each CLI command parses its options and calls one function here; the function checks every input
before it creates anything on disk or compiles a kernel, runs the search (or the map), and writes
its recording and files. A file that cannot be written never costs the result: the run returns it
with the reason, and the caller reports both.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

from dep_arm._interrupt import interruptible
from dep_arm.errors import OutputError, ParameterError

if TYPE_CHECKING:
    from dep_arm.body.result import BodyOptions, BodyResult
    from dep_arm.coverage import CoverageMap
    from dep_arm.kinematics import Arm
    from dep_arm.params import DepParams
    from dep_arm.search.grid import Grid
    from dep_arm.search.options import SearchOptions
    from dep_arm.search.result import SearchResult

#: Where recordings go unless told otherwise (relative to the working directory).
DEFAULT_RECORDINGS = Path("recordings")
#: Where ``dep-arm coverage`` writes coverage.json, coverage.png and coverage.rrd by default.
DEFAULT_COVERAGE_OUT = DEFAULT_RECORDINGS / "coverage"


@dataclass(frozen=True)
class SearchRun:
    """A finished search job: the result (its ``recording`` set when one was written) and, when a
    recording was asked for but could not be written, why."""

    result: SearchResult
    recording_error: str | None = None
    #: With ``atlas``: the answer (dep_arm.atlas.AtlasAnswer: source, atlas_tries, elapsed_s) around ``result``.
    atlas: object | None = None


@dataclass(frozen=True)
class CoverageRun:
    """A finished coverage job: the map, the summary printed as JSON (with the files written, null
    where one could not be), and the reasons for the files that could not be written."""

    coverage: CoverageMap
    summary: dict
    errors: tuple[str, ...] = ()


@dataclass(frozen=True)
class BodyRun:
    """A finished body job: the result (its ``recording`` set when one was written) and, when a
    recording was asked for but could not be written, why."""

    result: BodyResult
    recording_error: str | None = None


def check_record_options(record, no_record: bool, record_candidates: int = 0) -> None:
    """ParameterError for recording options that contradict each other."""
    if record is not None and no_record:
        raise ParameterError("--record", record, "cannot be combined with --no-record; give one of them")
    if record_candidates and no_record:
        raise ParameterError("--record-candidates", record_candidates,
                             "adds to the recording, which --no-record turns off; give one of them")


def run_search(
    arm: Arm,
    task,
    start,
    params: DepParams | None = None,
    options: SearchOptions | None = None,
    *,
    record: Path | str | bool | None = True,
    record_candidates: int = 0,
    notice: Callable[[str], None] | None = None,
    progress=None,
    phase: Callable[[str], None] | None = None,
    atlas: Path | str | None = None,
    **search_options,
) -> SearchRun:
    """:func:`dep_arm.search.search.search`, then its recording; every input is checked once, before
    anything is created on disk or compiled.

    Args:
        options, search_options: how the search runs, as :func:`~dep_arm.search.search.search`
            (a :class:`~dep_arm.search.options.SearchOptions`, and/or its fields one by one: steps,
            grid, chunk_size, engine, objective, robust).
        record: a ``.rrd`` path, True for ``recordings/<task>-<UTC time>.rrd``, or False/None for none.
        record_candidates: also record every tried candidate's paths every this many steps (0: off).
        notice: told, before a long compile, what is happening (the CLI prints it).
        progress: as :func:`~dep_arm.search.search.search`.
        phase: told the name of each phase as it starts: those of :func:`~dep_arm.search.search.search`
            ("kernels", "search", "robustness"), "atlas" (with ``atlas``) and "recording".
        atlas: an atlas folder (``dep-arm atlas --out``): its candidates for this start and target are
            verified first and the search runs only when none succeeds (:func:`dep_arm.atlas.atlas_reach`).
    """
    from dep_arm.checks import check_integer
    from dep_arm.search.engines import kernels_cached, note_compiled
    from dep_arm.search.search import check_search, run_setup
    from dep_arm.tasks import for_arm

    task = for_arm(task, arm)  # CircleTask(radius=r): the arm's first joint axis, also for the recording

    check_integer("record_candidates", record_candidates, 0,
                  valid="must be a whole number of steps ≥ 0 (0: off)")
    if record_candidates and not record:
        raise ParameterError("record_candidates", record_candidates, "adds to a recording; ask for one")
    # In a worker too: the start's IK compiles its kernel on a cold cache (seconds in LLVM, where a signal waits).
    setup = interruptible(check_search, arm, task, start, params, options, **search_options)
    index = None if atlas is None else _open_atlas(atlas, task, setup.options)
    record_path = _recording_path(record, task.name)
    engine = setup.options.engine
    if notice is not None and not kernels_cached(engine, arm.n_joints):
        notice(f"compiling the {engine} search kernels for {arm.n_joints} joints "
               "(once per joint count, about 10-40 s)...")
    # The whole search in a worker (its kernels, sampler and replays alike), so Ctrl-C never waits on it.
    answer = None
    if index is not None:
        from dep_arm.atlas.reach import answer_setup

        # The atlas answers the plain search; the robustness of its answer, whichever source, follows.
        robust = setup.options.robust_options
        plain = dataclasses.replace(setup, options=setup.options.replace(robust=None))
        if phase is not None:
            phase("atlas")
        answer = interruptible(answer_setup, plain, index=index, where=str(atlas))
        result = answer.result
        if robust and result.found:
            result = _with_robustness(result, arm, robust, phase)
            answer = dataclasses.replace(answer, result=result)
    else:
        result = interruptible(run_setup, setup, progress, phase)
    note_compiled(engine, arm.n_joints)
    if record_path is None:
        return SearchRun(result, atlas=answer)
    from dep_arm.recording import record_search

    if phase is not None:
        phase("recording")
    try:
        candidates = None
        if record_candidates:
            from dep_arm.search.engines import candidate_paths

            candidates = candidate_paths(arm, task, result, every=record_candidates)
        fan = None
        if result.found and result.robustness is not None:
            from dep_arm.robustness import perturbed_paths

            # The same rollouts the result reports: their options are in its robustness object.
            r, p = result.robustness, result.robustness["perturbation"]
            options = dict(K=r["K"], perturb=tuple(p["names"]), sigma=p["sigma"] or 0.0, seed=p["seed"])
            if p["delta"] is not None:
                options["delta"] = p["delta"]
            fan = perturbed_paths(arm, task, result.params, result.C0, result.x0, q_start=result.q_start,
                                  steps=result.hit_step, **options)
        written = record_search(result, record_path, arm.joint_names, candidates, package_dirs=arm.package_dirs,
                                fan=fan)
    except OutputError as error:  # a fault never costs the result: report it, then say why
        return SearchRun(result, str(error), atlas=answer)
    if answer is not None:
        from dep_arm.atlas.reach import replace_recording

        answer = replace_recording(answer, str(written))
    return SearchRun(dataclasses.replace(result, recording=str(written)), atlas=answer)


def _with_robustness(result, arm, robust: dict, phase):
    """``result`` with the robustness of its answer (:func:`dep_arm.robustness.solution_robustness`)."""
    from dep_arm.robustness import solution_robustness

    if phase is not None:
        phase("robustness")
    robustness = interruptible(solution_robustness, arm, result.task, result.params, result.C0, result.x0,
                               q_start=result.q_start, steps=result.rollout_steps, **robust)
    return dataclasses.replace(result, robustness=robustness.to_json())


def _open_atlas(atlas, task, options):
    """The index of an atlas folder for a reach with the first objective (what an atlas answers)."""
    from dep_arm.atlas import open_atlas
    from dep_arm.tasks import ReachTask

    if not isinstance(task, ReachTask):
        raise ParameterError("--atlas", str(atlas), "answers reach tasks only")
    if options.objective != "first":
        raise ParameterError("--atlas", str(atlas), "answers the first objective; drop --atlas, or --objective")
    return open_atlas(atlas)


def _recording_path(record, task_name: str) -> Path | None:
    from dep_arm import recording

    if record is None or record is False:
        return None
    if record is True:
        return recording.default_recording_path(task_name, DEFAULT_RECORDINGS)
    return recording.prepare_path(record)


def run_coverage(
    arm: Arm,
    start,
    params: DepParams | None = None,
    *,
    out: Path | str = DEFAULT_COVERAGE_OUT,
    record: bool = True,
    resolution: float = 0.02,
    tolerance: float | None = None,
    grid: Grid | None = None,
    phase: Callable[[str], None] | None = None,
    **map_options,
) -> CoverageRun:
    """:func:`dep_arm.coverage.coverage_map`, then coverage.png, coverage.rrd (with ``record``) and
    coverage.json in folder ``out``, each written whole or not at all; ``phase`` is told "map", then
    "files", as each starts."""
    from dep_arm.coverage import coverage_map
    from dep_arm._files import prepare_out

    out = prepare_out(out)  # checked writable, created only when the first file is written
    if phase is not None:
        phase("map")
    cov = interruptible(coverage_map, arm, start, params, resolution=resolution, tolerance=tolerance, grid=grid,
                        **map_options)
    if phase is not None:
        phase("files")
    summary, errors = write_coverage_files(cov, out, arm, record=record)
    return CoverageRun(cov, summary, tuple(errors))


def write_coverage_files(cov: CoverageMap, out: Path, arm: Arm, record: bool) -> tuple[dict, list[str]]:
    """coverage.png, coverage.rrd (with ``record``) and coverage.json in ``out``.

    A fault while writing one (a full disk) costs neither the map nor the other files: each is
    written under a hidden temporary name beside its target and renamed into place only when
    complete. Returns the summary (``cov.to_json()`` plus the paths written, null where a file
    could not be written) and the reasons for the files that could not be.
    """
    from dep_arm._files import atomic_write
    from dep_arm.coverage.figures import plot_coverage
    from dep_arm.strict_json import strict_json

    summary = cov.to_json()
    errors: list[str] = []
    try:
        summary["figure"] = str(atomic_write(out / "coverage.png", lambda tmp: plot_coverage(cov, tmp)))
    except OutputError as error:
        summary["figure"], summary["figure_error"] = None, str(error)
        errors.append(str(error))
    summary["recording"] = None
    if record:
        from dep_arm.recording.coverage import record_coverage

        try:
            q_start = arm.joint_centre + arm.joint_half_range * cov.x0  # the reach driver, eq 11
            summary["recording"] = str(record_coverage(cov, str(arm.urdf_path), out / "coverage.rrd",
                                                       arm.joint_names, q_start))
        except OutputError as error:
            summary["recording_error"] = str(error)
            errors.append(str(error))
    try:
        text = strict_json(summary)
        atomic_write(out / "coverage.json", lambda tmp: tmp.write_text(text))
        summary["json"] = str(out / "coverage.json")
    except OutputError as error:
        summary["json"], summary["json_error"] = None, str(error)
        errors.append(str(error))
    return summary, errors


def run_body(
    arm: Arm,
    params: DepParams | None = None,
    options: BodyOptions | None = None,
    *,
    record: Path | str | bool | None = True,
    notice: Callable[[str], None] | None = None,
    phase: Callable[[str], None] | None = None,
) -> BodyRun:
    """:func:`dep_arm.body.simulate` (classic DEP through the simulated body), then its recording.

    Args:
        params: DEP's parameters; default the body's (:func:`dep_arm.body.controller.body_params`).
        options: how the body is simulated (default ``BodyOptions()``).
        record: a ``.rrd`` path, True for ``recordings/body-<UTC time>.rrd``, or False/None for none.
        notice: told, before the one-off compile, what is happening (the CLI prints it).
        phase: told "simulation" (the kernel's compile or load included), then "recording", as each starts.
    """
    from dep_arm.body import check_options, kernel_cached, simulate
    from dep_arm.body.controller import body_params
    from dep_arm.body.model import check_body, check_stability
    from dep_arm.body.result import BodyOptions

    params = body_params() if params is None else params
    options = BodyOptions() if options is None else options
    # Every input is checked before anything is created on disk or compiled.
    check_options(arm, params, options)
    check_body(arm)
    check_stability(arm, options)
    record_path = _recording_path(record, "body")
    if notice is not None and not kernel_cached():
        notice("compiling the body's simulation kernel (once, about 10-30 s)...")
    if phase is not None:
        phase("simulation")
    result = interruptible(simulate, arm, params, options)
    if record_path is None:
        return BodyRun(result)
    from dep_arm.recording.body import record_body

    if phase is not None:
        phase("recording")
    try:
        written = record_body(result, record_path, arm)
    except OutputError as error:  # a fault never costs the result: report it, then say why
        return BodyRun(result, str(error))
    return BodyRun(dataclasses.replace(result, recording=str(written)))
