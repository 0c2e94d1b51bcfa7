"""The search commands: ``dep-arm reach``, ``dep-arm circle`` and ``dep-arm coverage``.

Each parses its options and calls one library function (:func:`dep_arm.runs.run_search`,
:func:`dep_arm.runs.run_coverage`), which checks every input before it creates a file or compiles
a kernel, and writes the recording and files; the command prints the result.
"""

from __future__ import annotations

import contextlib
import sys
from pathlib import Path
from typing import Annotated, Optional

import typer

from dep_arm_cli.common import (
    Bias, Candidates, CReset, Delta, EeFrame, Engine, GridHigh, GridLow, GridSize, Json, Kappa, NoRecord, Objective,
    Perturb, Record, RecordCandidates, Rho, Robot, Robust, Sampler, Seed, Sigma, Start, Steps, Tau, Tolerance, Urdf,
    dep_params, echo_json, echo_recording, finite, given, load_arm, parse_point, robust_options,
)
from dep_arm_cli.guard import EXIT_NOT_FOUND, EXIT_OUTPUT, fail, strict_json


def _progress_bar(json_mode: bool):
    """A rich progress bar on stderr, or nothing when stderr is not a terminal."""
    if not sys.stderr.isatty():
        return None
    from rich.console import Console
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

    return Progress(TextColumn("searching C0"), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn(),
                    console=Console(stderr=True), transient=json_mode)


def _run(task_name: str, *, start, urdf, ee_frame, robot, steps, params, grid_args, record, no_record,
         record_candidates, as_json, engine, make_task, objective="first", robust=None):
    from dep_arm.runs import check_record_options, run_search
    from dep_arm.search.engines import check_engine
    from dep_arm.search.samplers import make_sampler

    check_record_options(record, no_record, record_candidates)
    check_engine(engine)
    start_point = parse_point(start)
    arm = load_arm(urdf, ee_frame, robot)
    size, low, high, sampler, candidates, seed = grid_args
    grid = make_sampler(sampler, arm.n_joints, candidates=candidates, seed=seed, grid_size=size, low=low, high=high)
    task = make_task(arm, start_point)
    options = dict(grid=grid, engine=engine, objective=objective, robust=robust, **given(steps=steps))
    bar = _progress_bar(as_json)
    job = None if bar is None else bar.add_task("search", total=len(grid))
    with bar or contextlib.nullcontext():
        run = run_search(arm, task, start_point, params, record=record if record is not None else not no_record,
                         record_candidates=record_candidates, notice=lambda text: typer.echo(text, err=True),
                         progress=None if bar is None else lambda done, total: bar.update(job, completed=done),
                         **options)
    _report(run.result, as_json, run.recording_error)
    if run.recording_error:
        raise fail(run.recording_error, EXIT_OUTPUT)
    if not run.result.found:
        raise typer.Exit(EXIT_NOT_FOUND)


def _report(result, as_json: bool, recording_error: str | None = None) -> None:
    if as_json:
        echo_json(result, recording_error)
        return
    if result.found:
        typer.echo(f"{result.task}: found C0 at search step {result.search_steps} of {len(result.grid)}, "
                   f"success at DEP step {result.hit_step} ({result.elapsed_s:.2f} s)")
        typer.echo(f"  C0 = {result.C0.tolist()}")
        typer.echo(f"  end effector at hit: {[round(float(v), 4) for v in result.rollout.ee[result.hit_step]]}")
        if result.robustness is not None:
            r = result.robustness
            names = "+".join(r["perturbation"]["names"])
            diverges = ("never leaves" if r["divergence_step"] is None
                        else f"leaves the 1e-3 band at step {r['divergence_step']} (median)")
            typer.echo(f"  robustness: {r['k']}/{r['K']} perturbed rollouts ({names}) succeed; DEP {diverges}")
    else:
        robustly = " in every perturbed rollout" if result.objective == "robust" else ""
        typer.echo(f"{result.task}: no C0 in {result.candidates_tried} candidates succeeded{robustly} within "
                   f"{result.rollout_steps} steps; best was candidate {result.best_candidate} "
                   f"with error {result.rollout.best:.4g} ({result.elapsed_s:.2f} s)")
    echo_recording(result.recording, recording_error)


def reach(
    start: Start,
    target: Annotated[str, typer.Option(help="End-effector target X,Y[,Z] [m].", show_default=False)],
    tolerance: Tolerance = 0.01,
    steps: Steps = None,
    urdf: Urdf = None,
    ee_frame: EeFrame = None,
    robot: Robot = None,
    tau: Tau = None,
    kappa: Kappa = None,
    rho: Rho = None,
    h: Bias = None,
    c_reset: CReset = False,
    record: Record = None,
    no_record: NoRecord = False,
    record_candidates: RecordCandidates = 0,
    grid_size: GridSize = 8,
    grid_low: GridLow = -1.0,
    grid_high: GridHigh = 1.0,
    sampler: Sampler = None,
    candidates: Candidates = None,
    seed: Seed = 0,
    objective: Objective = "first",
    robust: Robust = None,
    perturb: Perturb = None,
    delta: Delta = None,
    sigma: Sigma = None,
    engine: Engine = "simd",
    as_json: Json = False,
) -> None:
    """Search C0 so that the end effector reaches TARGET from START (paper §2.4, eq 11)."""
    from dep_arm.tasks import ReachTask

    target_point = parse_point(target, "--target")

    def make_task(arm, start_point):
        from dep_arm.errors import OutOfReachError

        task = ReachTask(target=target_point, tolerance=tolerance)
        try:
            arm.check_reachable(task.target)
        except OutOfReachError as error:
            raise OutOfReachError(f"target {error}") from None
        return task

    _run("reach", start=start, urdf=urdf, ee_frame=ee_frame, robot=robot, steps=steps,
         params=dep_params(tau, kappa, rho, h, c_reset),
         grid_args=(grid_size, grid_low, grid_high, sampler, candidates, seed),
         record=record, no_record=no_record, record_candidates=record_candidates, as_json=as_json,
         engine=engine, make_task=make_task, objective=objective,
         robust=robust_options(robust, perturb, delta, sigma, objective))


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
    tolerance: Tolerance = 0.01,
    steps: Steps = None,
    urdf: Urdf = None,
    ee_frame: EeFrame = None,
    robot: Robot = None,
    tau: Tau = None,
    kappa: Kappa = None,
    rho: Rho = None,
    h: Bias = None,
    c_reset: CReset = False,
    record: Record = None,
    no_record: NoRecord = False,
    record_candidates: RecordCandidates = 0,
    grid_size: GridSize = 8,
    grid_low: GridLow = -1.0,
    grid_high: GridHigh = 1.0,
    sampler: Sampler = None,
    candidates: Candidates = None,
    seed: Seed = 0,
    objective: Objective = "first",
    robust: Robust = None,
    perturb: Perturb = None,
    delta: Delta = None,
    sigma: Sigma = None,
    engine: Engine = "simd",
    as_json: Json = False,
) -> None:
    """Search C0 so that the end effector traces a circle of RADIUS about the first joint (eq 12)."""
    from dep_arm.search.search import make_circle_task

    def make_task(arm, start_point):
        from dep_arm.search.search import start_pose
        from dep_arm.tasks import as_point

        q_start = start_pose(arm, as_point(start_point, "start"))
        return make_circle_task(arm, q_start, radius, omega, tolerance, degenerate, min_motion)

    _run("circle", start=start, urdf=urdf, ee_frame=ee_frame, robot=robot, steps=steps,
         params=dep_params(tau, kappa, rho, h, c_reset),
         grid_args=(grid_size, grid_low, grid_high, sampler, candidates, seed),
         record=record, no_record=no_record, record_candidates=record_candidates, as_json=as_json,
         engine=engine, make_task=make_task, objective=objective,
         robust=robust_options(robust, perturb, delta, sigma, objective))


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
    grid_size: GridSize = 8,
    grid_low: GridLow = -1.0,
    grid_high: GridHigh = 1.0,
    sampler: Sampler = None,
    candidates: Candidates = None,
    seed: Seed = 0,
    out: Annotated[Path, typer.Option(help="Folder for coverage.json, coverage.png and "
                                           "coverage.rrd.")] = Path("recordings/coverage"),
    no_record: NoRecord = False,
    as_json: Json = False,
) -> None:
    """Map which targets of a planar arm's workspace some C0 reaches from START, and how fast."""
    from dep_arm.kinematics import Arm, default_urdf_path
    from dep_arm.runs import run_coverage
    from dep_arm.search.samplers import make_sampler

    params = dep_params(tau, kappa, rho, h, c_reset)
    start_point = parse_point(start)
    arm = Arm.from_urdf(urdf or default_urdf_path(), ee_frame=ee_frame)
    grid = make_sampler(sampler, arm.n_joints, candidates=candidates, seed=seed, grid_size=grid_size,
                        low=grid_low, high=grid_high)
    run = run_coverage(arm, start_point, params, out=out, record=not no_record, resolution=resolution,
                       tolerance=tolerance, grid=grid, **given(steps=steps))
    cov, summary = run.coverage, run.summary
    if as_json:
        typer.echo(strict_json(summary))
    else:
        typer.echo(f"coverage from {cov.start.tolist()}: {100 * cov.fraction:.2f} % of {summary['cells_reachable']} "
                   f"reachable cells ({cov.elapsed_s:.2f} s)")
        for name in ("json", "figure", "recording"):
            if summary.get(name):
                typer.echo(f"  {name}: {summary[name]}" + ("  (open it: dep-arm view " + summary[name] + ")"
                                                           if name == "recording" else ""))
    if run.errors:
        raise fail("; ".join(run.errors), EXIT_OUTPUT)
