"""The search commands: ``dep-arm reach``, ``dep-arm circle`` and ``dep-arm coverage``.

Each parses its options and calls one library function (:func:`dep_arm.runs.run_search`,
:func:`dep_arm.runs.run_coverage`), which checks every input before it creates a file or compiles
a kernel, and writes the recording and files; the command prints the result. The options that
reach and circle share are declared once, as the fields of :class:`SearchArgs`.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Optional

import typer

from dep_arm_cli.common import (
    Bias, Candidates, CmaesPopulation, CmaesSigma, CReset, Delta, EeFrame, Engine, GridHigh, GridLow, GridSize, Json,
    Kappa, NoRecord, NoRobust, Objective, Perturb, Record, RecordCandidates, Rho, Robot, Robust, Sampler, Seed, Sigma,
    Start, Steps, Tau, Tolerance, Urdf, command_line, dep_params, echo_json, echo_recording, finite, given, load_arm,
    parse_point, robust_options, shared_options,
)
from dep_arm_cli.guard import EXIT_NOT_FOUND, EXIT_OUTPUT, fail, strict_json
from dep_arm_cli.lines import coverage_lines, result_lines
from dep_arm_cli.progress import Phases


@dataclass(frozen=True)
class SearchArgs:
    """The options of ``dep-arm reach`` and ``dep-arm circle`` after the task's own, as given (None:
    the library's default, which the option's help names)."""

    tolerance: Tolerance = None
    steps: Steps = None
    urdf: Urdf = None
    ee_frame: EeFrame = None
    robot: Robot = None
    tau: Tau = None
    kappa: Kappa = None
    rho: Rho = None
    h: Bias = None
    c_reset: CReset = False
    record: Record = None
    no_record: NoRecord = False
    record_candidates: RecordCandidates = 0
    grid_size: GridSize = None
    grid_low: GridLow = None
    grid_high: GridHigh = None
    sampler: Sampler = None
    candidates: Candidates = None
    seed: Seed = None
    cmaes_sigma: CmaesSigma = None
    cmaes_population: CmaesPopulation = None
    objective: Objective = None
    robust: Robust = None
    no_robust: NoRobust = False
    perturb: Perturb = None
    delta: Delta = None
    sigma: Sigma = None
    engine: Engine = None
    as_json: Json = False


#: The robustness routine's argument names, as the options that set them.
_ROBUST_OPTIONS = {"K": "--robust", "perturb": "--perturb", "delta": "--delta", "sigma": "--sigma"}


def _run(args: SearchArgs, start: str, make_task, atlas: Path | None = None) -> None:
    """Search the task ``make_task(arm, start_point)`` with ``args`` (first trying the C0 of ``atlas``,
    a folder, when given), print the result, exit as it says."""
    with Phases() as phases:  # "setup" until the search's own phases begin
        run, grid_size = _search(args, start, make_task, atlas, phases)
    _report(run, args, phases, grid_size)
    if run.recording_error:
        raise fail(run.recording_error, EXIT_OUTPUT)
    if not run.result.found:
        raise typer.Exit(EXIT_NOT_FOUND)


def _search(args: SearchArgs, start: str, make_task, atlas, phases: Phases):
    from dep_arm.errors import ParameterError
    from dep_arm.runs import check_record_options, run_search
    from dep_arm.search.options import SearchOptions
    from dep_arm.search.samplers import make_sampler

    check_record_options(args.record, args.no_record, args.record_candidates)
    try:
        robust = robust_options(args.robust, args.perturb, args.delta, args.sigma, args.objective or "first",
                                args.no_robust)
        options = SearchOptions(**given(steps=args.steps, engine=args.engine, objective=args.objective),
                                robust=robust)
    except ParameterError as error:  # named as the option the user typed, with the value as typed
        if error.name not in _ROBUST_OPTIONS:
            raise
        typed = args.perturb if error.name == "perturb" else error.value
        raise ParameterError(_ROBUST_OPTIONS[error.name], typed, error.valid) from None
    params = dep_params(args.tau, args.kappa, args.rho, args.h, args.c_reset)
    start_point = parse_point(start)
    arm = load_arm(args.urdf, args.ee_frame, args.robot)
    grid = make_sampler(args.sampler, arm.n_joints, **given(candidates=args.candidates, seed=args.seed,
                                                             grid_size=args.grid_size, low=args.grid_low,
                                                             high=args.grid_high, cmaes_sigma=args.cmaes_sigma,
                                                             cmaes_population=args.cmaes_population))
    task = make_task(arm, start_point, given(tolerance=args.tolerance))
    K = options.robust_options.get("K")
    labels = {"search": None, "robustness": f"re-running the answer {K} times, perturbed (robustness)"}

    def phase(name: str) -> None:
        phases.phase(name, labels.get(name), total=len(grid) if name == "search" else None)

    run = run_search(arm, task, start_point, params, options.replace(grid=grid),
                     record=args.record if args.record is not None else not args.no_record,
                     record_candidates=args.record_candidates, notice=phases.notice, progress=phases.advance,
                     phase=phase, atlas=atlas)
    return run, getattr(grid, "size", None)


def _report(run, args: SearchArgs, phases: Phases, grid_size: int | None) -> None:
    result, atlas = run.result, run.atlas
    if args.as_json:
        from dep_arm.recording.focus import focus_of

        extra = {"transient": focus_of(result).transient} if result.found else {}
        if result.fragile:
            extra["robust_command"] = _robust_command()
        echo_json(_Extended(atlas or result, extra), run.recording_error, phases.timings)
        return
    for line in result_lines(result, atlas, phases.split(), grid_size, _robust_command):
        typer.echo(line)
    echo_recording(result.recording, run.recording_error)


class _Extended:
    """A result whose JSON object gains a few keys the command knows (transient, robust_command)."""

    def __init__(self, result, extra: dict) -> None:
        self.result, self.extra = result, extra

    def to_json(self) -> dict:
        return {**self.result.to_json(), **self.extra}


def _robust_command() -> str:
    """This command with ``--objective robust`` in place of any --objective it was given."""
    return command_line(drop=("objective", "as_json"), add=("--objective", "robust")) or "--objective robust"


@shared_options(SearchArgs)
def reach(
    start: Start,
    target: Annotated[str, typer.Option(help="End-effector target X,Y[,Z] [m].", show_default=False)],
    atlas: Annotated[Optional[Path], typer.Option("--atlas", help="An atlas folder (dep-arm atlas --out): try its "
                                                                  "C0 for this start and target first, each verified "
                                                                  "from the actual start; search only when none "
                                                                  "succeeds.", show_default=False)] = None,
    *,
    args: SearchArgs,
) -> None:
    """Search C0 so that the end effector reaches TARGET from START (paper §2.4, eq 11)."""
    target_point = parse_point(target, "--target")

    def make_task(arm, start_point, tolerance):
        from dep_arm.errors import OutOfReachError
        from dep_arm.tasks import ReachTask

        task = ReachTask(target=target_point, **tolerance)
        try:
            arm.check_reachable(task.target)
        except OutOfReachError as error:
            raise OutOfReachError(f"target {error}") from None
        return task

    _run(args, start, make_task, atlas)


@shared_options(SearchArgs)
def circle(
    start: Start,
    radius: Annotated[float, typer.Option(help="Circle radius about the first joint's axis [m].",
                                          callback=finite("radius"), show_default=False)],
    omega: Annotated[Optional[float], typer.Option(help="Joint 1 speed ω [rad/step] "
                                                        "(eq 12; default 2π/100, the paper's).",
                                                   callback=finite("omega"), show_default=False)] = None,
    degenerate: Annotated[str, typer.Option(help="Where eq 12's triangle is degenerate (DEP at rest): miss, the step "
                                                 "counts as an infinite error so no window holding it succeeds (the "
                                                 "paper's arithmetic, DESIGN.md §2); hold, θ2 keeps its last value and "
                                                 "the step counts (the earlier convention).")] = "miss",
    min_motion: Annotated[float, typer.Option(help="Motion floor F [DEP units/step] of the miss rule: a step where "
                                                   "DEP moved by less than F (|x^{t+1} − x^t| or |x^t − x^{t−1}|) "
                                                   "is degenerate, so the circle must be traced by a moving DEP; "
                                                   "0, the default, is the paper's exact arithmetic; 1e-6 is the "
                                                   "finest a 20-bit joint encoder resolves.",
                                              callback=finite("min-motion", positive=False))] = 0.0,
    *,
    args: SearchArgs,
) -> None:
    """Search C0 so that the end effector traces a circle of RADIUS about the first joint (eq 12)."""
    def make_task(arm, start_point, tolerance):
        from dep_arm.search.search import make_circle_task

        # The start pose, and the radii it can trace, are checked with the search's other inputs (one IK).
        return make_circle_task(arm, None, radius, omega, degenerate=degenerate, min_motion=min_motion, **tolerance)

    _run(args, start, make_task)


def coverage(
    start: Start,
    resolution: Annotated[float, typer.Option(help="Cell size of the map [m].", callback=finite("resolution"))] = 0.02,
    tolerance: Annotated[Optional[float], typer.Option(help="A cell counts as reached within this of its centre [m] "
                                                            "(default: resolution/2).",
                                                       callback=finite("tolerance"), show_default=False)] = None,
    steps: Steps = None,
    urdf: Urdf = None,
    ee_frame: EeFrame = None,
    tau: Tau = None,
    kappa: Kappa = None,
    rho: Rho = None,
    h: Bias = None,
    c_reset: CReset = False,
    grid_size: GridSize = None,
    grid_low: GridLow = None,
    grid_high: GridHigh = None,
    sampler: Sampler = None,
    candidates: Candidates = None,
    seed: Seed = None,
    out: Annotated[Path, typer.Option(help="Folder for coverage.json, coverage.png and "
                                           "coverage.rrd.")] = Path("recordings/coverage"),
    no_record: NoRecord = False,
    as_json: Json = False,
) -> None:
    """Map which targets of a planar arm's workspace some C0 reaches from START, and how fast."""
    from dep_arm.kinematics import Arm, default_urdf_path
    from dep_arm.runs import run_coverage
    from dep_arm.search.samplers import make_sampler

    if sampler == "cmaes":
        from dep_arm.errors import ParameterError

        raise ParameterError("--sampler", sampler, "adapts its candidates to one task's errors; a coverage map needs "
                             "a fixed candidate set: use grid, random or sobol")
    with Phases() as phases:
        params = dep_params(tau, kappa, rho, h, c_reset)
        start_point = parse_point(start)
        arm = Arm.from_urdf(urdf or default_urdf_path(), ee_frame=ee_frame)
        # The sampler's defaults (the paper's grid, seed 0) live in make_sampler alone, as for reach and circle.
        grid = make_sampler(sampler, arm.n_joints, **given(candidates=candidates, seed=seed, grid_size=grid_size,
                                                           low=grid_low, high=grid_high))
        run = run_coverage(arm, start_point, params, out=out, record=not no_record, resolution=resolution,
                           tolerance=tolerance, grid=grid, phase=phases.phase, **given(steps=steps))
    cov, summary = run.coverage, run.summary
    if as_json:
        typer.echo(strict_json({**summary, "timings": phases.timings}))
    else:
        for line in coverage_lines(cov, summary, phases.split()):
            typer.echo(line)
        for name in ("json", "figure", "recording"):
            if summary.get(name):
                typer.echo(f"  {name}: {summary[name]}" + ("  (open it: dep-arm view " + summary[name] + ")"
                                                           if name == "recording" else ""))
    if run.errors:
        raise fail("; ".join(run.errors), EXIT_OUTPUT)
