"""The ``dep-arm`` command: thin commands that parse, call one library function and print.

Heavy libraries (Pinocchio, numba, rerun) are imported inside the commands, so ``dep-arm
--help`` stays fast. What happens on bad input, faults and signals (one-line errors, exit codes,
strict JSON) is :mod:`dep_arm.cli.guard`'s.
"""

from __future__ import annotations

import contextlib
import dataclasses
import math
import os
import subprocess
import sys
from pathlib import Path
from typing import Annotated, Optional

import typer

from dep_arm.cli.guard import EXIT_NOT_FOUND, EXIT_OUTPUT, GuardedGroup, fail, strict_json
from dep_arm.errors import ParameterError
from dep_arm.params import DEFAULT_STEPS, DepParams  # light: the defaults the options show

app = typer.Typer(
    name="dep-arm",
    cls=GuardedGroup,
    help="Short-circuit DEP control of robot arms: search C0 for reach and circle tasks "
    "(Birrell, Abdulali & Iida 2022), record every search to rerun.\n\n"
    "Exit codes: 0 found, 1 searched and found nothing, 2 bad input, 70 internal error, "
    "74 an output could not be written (the result is still printed), 130/143 interrupted. "
    "--debug (anywhere) shows tracebacks and library warnings.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
    # Help texts carry units in brackets ([m], [rad/step]) and extras ('dep_arm[robots]'), which
    # rich markup would swallow.
    rich_markup_mode=None,
)

from dep_arm.cli.experiment import experiment_app  # noqa: E402  (imports only typer)

app.add_typer(experiment_app, name="experiment")


def _point(text: str, option: str = "--start") -> tuple[float, ...]:
    try:
        values = tuple(float(v) for v in text.split(","))
    except ValueError:
        values = ()
    if len(values) not in (2, 3) or not all(math.isfinite(v) for v in values):
        raise ParameterError(option, text, "is not a position: give X,Y or X,Y,Z in metres, e.g. 0.6,0.3")
    return values


def _finite(name: str, positive: bool = True):
    def check(value):
        if value is None:
            return value
        if not math.isfinite(value) or (positive and value <= 0):
            need = "a finite number > 0" if positive else "a finite number"
            raise typer.BadParameter(f"{name} = {value} is invalid: must be {need}")
        return value

    return check


Start = Annotated[str, typer.Option("--start", help="End-effector start position X,Y[,Z] [m].", show_default=False)]
Tolerance = Annotated[float, typer.Option(help="Success tolerance ε: [m] for reach, [m²] mean squared radius error for circle.", callback=_finite("tolerance"))]
Steps = Annotated[Optional[int], typer.Option(help=f"Rollout length per candidate [DEP steps] (default {DEFAULT_STEPS:,}).", min=1, show_default=False)]
Urdf = Annotated[Optional[Path], typer.Option(help="Arm URDF (default: the paper's 2-DOF planar arm).", show_default=False)]
EeFrame = Annotated[Optional[str], typer.Option("--ee-frame", help="End-effector frame (default: the tip of the chain).", show_default=False)]
Robot = Annotated[Optional[str], typer.Option("--robot", help="A real arm instead of --urdf: panda, ur3, ur5, ur10, so101, xarm7 or kinova (needs pip install 'dep_arm[robots]').", show_default=False)]
# DEP's defaults live in DepParams alone: the options default to None and say what applies.
_DEP = {f.name: f.default for f in dataclasses.fields(DepParams)}
Tau = Annotated[Optional[float], typer.Option(help=f"DEP time constant τ [steps] (eq 8; default {_DEP['tau']:g}).", callback=_finite("tau"), show_default=False)]
Kappa = Annotated[Optional[float], typer.Option(help=f"DEP normalisation gain κ (eq 6; default {_DEP['kappa']:g}).", callback=_finite("kappa"), show_default=False)]
Rho = Annotated[Optional[float], typer.Option(help=f"DEP normalisation regulariser ρ (eq 6; default {_DEP['rho']:g}).", callback=_finite("rho"), show_default=False)]
Bias = Annotated[Optional[float], typer.Option("--h", help=f"DEP activation bias h (eq 7; default {_DEP['h']:g}).", callback=_finite("h", positive=False), show_default=False)]
CReset = Annotated[bool, typer.Option("--c-reset", help="Zero C at t = 2, as the code of Pinneri & Martius (2018).")]
Record = Annotated[Optional[Path], typer.Option("--record", help="Recording path (default: recordings/<task>-<UTC time>.rrd).", show_default=False)]
NoRecord = Annotated[bool, typer.Option("--no-record", help="Do not write a recording.")]
RecordCandidates = Annotated[int, typer.Option("--record-candidates", help="Also record every tried candidate's paths, every K-th step (0: off).", min=0, metavar="K")]
Json = Annotated[bool, typer.Option("--json", help="Print one JSON object on stdout.")]
GridSize = Annotated[int, typer.Option("--grid-size", help="Values per C0 entry (paper: 8).", min=1)]
GridLow = Annotated[float, typer.Option("--grid-low", help="Lowest C0 entry value.", callback=_finite("grid-low", positive=False))]
GridHigh = Annotated[float, typer.Option("--grid-high", help="Highest C0 entry value.", callback=_finite("grid-high", positive=False))]
Objective = Annotated[str, typer.Option(help="first: the first success in grid order (the paper); fastest: the success in the fewest DEP steps.")]
Sampler = Annotated[Optional[str], typer.Option(help="C0 candidates: grid (the paper's), random or sobol (default: grid for ≤ 2 joints, sobol beyond).", show_default=False)]
Candidates = Annotated[Optional[int], typer.Option("--candidates", help="Candidate budget of the random and sobol samplers (default 4096).", min=1, show_default=False)]
Seed = Annotated[int, typer.Option("--seed", help="Seed of the random and sobol samplers.", min=0)]
Engine = Annotated[str, typer.Option(help="Search kernel: simd (fast, SIMD lanes) or scalar (one candidate per thread); both bit-identical to the reference.")]



def _progress_bar(json_mode: bool):
    """A rich progress bar on stderr, or nothing when stderr is not a terminal."""
    if not sys.stderr.isatty():
        return None
    from rich.console import Console
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

    return Progress(TextColumn("searching C0"), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn(),
                    console=Console(stderr=True), transient=json_mode)


def _load_arm(urdf, ee_frame, robot):
    """The arm of --urdf (default: the paper's) or of --robot."""
    from dep_arm.kinematics import Arm, default_urdf_path

    if robot is None:
        return Arm.from_urdf(urdf or default_urdf_path(), ee_frame=ee_frame)
    from dep_arm.errors import ParameterError
    from dep_arm.kinematics.robots import resolve_robot

    if urdf is not None:
        raise ParameterError("--robot", robot, f"cannot be combined with --urdf {urdf}: give one arm")
    description = resolve_robot(robot)
    # A gripper's joints do not move the ee frame, and dep_arm cannot drive their prismatic/mimic joints.
    return Arm.from_urdf(description.urdf_path, ee_frame=ee_frame or description.ee_frame,
                         package_dirs=list(description.package_dirs), lock_off_chain=True)


def _run(task_name: str, *, start, urdf, ee_frame, robot, steps, params, grid_args, record, no_record,
         record_candidates, as_json, engine, make_task, objective="first"):
    from dep_arm.runs import check_record_options, run_search
    from dep_arm.search.engines import check_engine
    from dep_arm.search.samplers import make_sampler

    check_record_options(record, no_record, record_candidates)
    check_engine(engine)
    start_point = _point(start)
    arm = _load_arm(urdf, ee_frame, robot)
    size, low, high, sampler, candidates, seed = grid_args
    grid = make_sampler(sampler, arm.n_joints, candidates=candidates, seed=seed, grid_size=size, low=low, high=high)
    task = make_task(arm, start_point)
    options = dict(grid=grid, engine=engine, objective=objective, **_given(steps=steps))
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


def _given(**options):
    """The options the user gave (not None): the others keep the library's defaults, which live there alone."""
    return {name: value for name, value in options.items() if value is not None}


def _report(result, as_json: bool, recording_error: str | None = None) -> None:
    if as_json:
        out = result.to_json()
        if recording_error:
            out["recording"], out["recording_error"] = None, recording_error
        typer.echo(strict_json(out))
        return
    if result.found:
        typer.echo(f"{result.task}: found C0 at search step {result.search_steps} of {len(result.grid)}, "
                   f"success at DEP step {result.hit_step} ({result.elapsed_s:.2f} s)")
        typer.echo(f"  C0 = {result.C0.tolist()}")
        typer.echo(f"  end effector at hit: {[round(float(v), 4) for v in result.rollout.ee[result.hit_step]]}")
    else:
        typer.echo(f"{result.task}: no C0 in {result.candidates_tried} candidates succeeded within "
                   f"{result.rollout_steps} steps; best was candidate {result.best_candidate} "
                   f"with error {result.rollout.best:.4g} ({result.elapsed_s:.2f} s)")
    if result.recording:
        typer.echo(f"  recording: {result.recording}  (open it: dep-arm view {result.recording})")
    elif recording_error:
        typer.echo("  recording: none written (see the error below)")



def _params(tau=None, kappa=None, rho=None, h=None, c_reset=False):
    """DepParams from the options given; the others keep DepParams' defaults (the one place they live)."""
    given = {k: v for k, v in dict(tau=tau, kappa=kappa, rho=rho, h=h).items() if v is not None}
    return DepParams(**given, c_reset=c_reset)


@app.command()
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
    engine: Engine = "simd",
    as_json: Json = False,
) -> None:
    """Search C0 so that the end effector reaches TARGET from START (paper §2.4, eq 11)."""
    from dep_arm.tasks import ReachTask

    target_point = _point(target, "--target")

    def make_task(arm, start_point):
        from dep_arm.errors import OutOfReachError

        task = ReachTask(target=target_point, tolerance=tolerance)
        try:
            arm.check_reachable(task.target)
        except OutOfReachError as error:
            raise OutOfReachError(f"target {error}") from None
        return task

    _run("reach", start=start, urdf=urdf, ee_frame=ee_frame, robot=robot, steps=steps,
         params=_params(tau, kappa, rho, h, c_reset), grid_args=(grid_size, grid_low, grid_high, sampler, candidates, seed),
         record=record, no_record=no_record, record_candidates=record_candidates, as_json=as_json,
         engine=engine, make_task=make_task, objective=objective)


@app.command()
def circle(
    start: Start,
    radius: Annotated[float, typer.Option(help="Circle radius about the first joint's axis [m].", callback=_finite("radius"), show_default=False)],
    omega: Annotated[Optional[float], typer.Option(help="Joint 1 speed ω [rad/step] (eq 12; default 2π/100, the paper's).", callback=_finite("omega"), show_default=False)] = None,
    degenerate: Annotated[str, typer.Option(help="Where eq 12's triangle is degenerate (DEP at rest): miss, the step counts as an infinite error so no window holding it succeeds (the paper's arithmetic, DESIGN.md §2); hold, θ2 keeps its last value and the step counts (the earlier convention).")] = "miss",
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
    engine: Engine = "simd",
    as_json: Json = False,
) -> None:
    """Search C0 so that the end effector traces a circle of RADIUS about the first joint (eq 12)."""
    from dep_arm.search.search import make_circle_task

    def make_task(arm, start_point):
        from dep_arm.search.search import start_pose
        from dep_arm.tasks import as_point

        q_start = start_pose(arm, as_point(start_point, "start"))
        return make_circle_task(arm, q_start, radius, omega, tolerance, degenerate)

    _run("circle", start=start, urdf=urdf, ee_frame=ee_frame, robot=robot, steps=steps,
         params=_params(tau, kappa, rho, h, c_reset), grid_args=(grid_size, grid_low, grid_high, sampler, candidates, seed),
         record=record, no_record=no_record, record_candidates=record_candidates, as_json=as_json,
         engine=engine, make_task=make_task)


@app.command()
def coverage(
    start: Start,
    resolution: Annotated[float, typer.Option(help="Cell size of the map [m].", callback=_finite("resolution"))] = 0.02,
    tolerance: Annotated[Optional[float], typer.Option(help="A cell counts as reached within this of its centre [m] (default: resolution/2).", callback=_finite("tolerance"), show_default=False)] = None,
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
    out: Annotated[Path, typer.Option(help="Folder for coverage.json, coverage.png and coverage.rrd.")] = Path("recordings/coverage"),
    no_record: NoRecord = False,
    as_json: Json = False,
) -> None:
    """Map which targets of a planar arm's workspace some C0 reaches from START, and how fast."""
    from dep_arm.kinematics import Arm, default_urdf_path
    from dep_arm.runs import run_coverage
    from dep_arm.search.samplers import make_sampler

    params = _params(tau, kappa, rho, h, c_reset)
    start_point = _point(start)
    arm = Arm.from_urdf(urdf or default_urdf_path(), ee_frame=ee_frame)
    grid = make_sampler(sampler, arm.n_joints, candidates=candidates, seed=seed, grid_size=grid_size,
                        low=grid_low, high=grid_high)
    run = run_coverage(arm, start_point, params, out=out, record=not no_record, resolution=resolution,
                       tolerance=tolerance, grid=grid, **_given(steps=steps))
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


@app.command()
def arm(
    urdf: Urdf = None,
    ee_frame: EeFrame = None,
    robot: Robot = None,
    as_json: Json = False,
) -> None:
    """Show an arm's joints, limits, frames and workspace extent."""
    info = _load_arm(urdf, ee_frame, robot).describe()
    if as_json:
        typer.echo(strict_json(info))
        return
    typer.echo(f"URDF: {info['urdf']}")
    typer.echo(f"end-effector frame: {info['ee_frame']}")
    typer.echo("actuated joints:")
    for joint in info["joints"]:
        typer.echo(f"  {joint['name']:<16} {joint['type']:<11} axis {joint['axis']}  "
                   f"limits [{joint['lower']:+.4f}, {joint['upper']:+.4f}] rad")
    low, high = info["reach_range"]
    typer.echo(f"reach: {low:.3f} to {high:.3f} m from the first joint")
    lo, hi = info["bounds"]["min"], info["bounds"]["max"]
    typer.echo(f"workspace box: x [{lo[0]:.3f}, {hi[0]:.3f}]  y [{lo[1]:.3f}, {hi[1]:.3f}]  z [{lo[2]:.3f}, {hi[2]:.3f}] m")
    if info.get("plane"):
        typer.echo(f"planar: normal {info['plane']['normal']} through {info['plane']['point']}")
    typer.echo(f"frames: {', '.join(info['frames'])}")


urdf_app = typer.Typer(help="Write arm URDF files.", no_args_is_help=True, cls=GuardedGroup)
app.add_typer(urdf_app, name="urdf")


def _floats(option: str, text: str, count: int | None = None) -> tuple[float, ...]:
    try:
        values = tuple(float(v) for v in text.split(","))
    except ValueError:
        values = ()
    if not values or (count is not None and len(values) != count):
        shape = "L1,L2,...,Ln in metres, e.g. 0.4,0.35,0.25" if count is None else "X,Y,Z in metres, e.g. 0,0,0.5"
        raise typer.BadParameter(f"{text!r} is not a list of numbers: give {shape}", param_hint=option)
    return values


@urdf_app.command("planar")
def urdf_planar(
    links: Annotated[str, typer.Option("--links", help="Segment lengths L1,L2,...,Ln [m], each > 0.", show_default=False)],
    out: Annotated[Path, typer.Option("--out", help="URDF file to write (folders are created; an existing file is replaced).", show_default=False)],
    plane: Annotated[str, typer.Option(help="Plane of motion: xy (joints about +z) or xz (joints about -y).")] = "xy",
    base_offset: Annotated[str, typer.Option("--base-offset", help="World position X,Y,Z of the first joint [m].")] = "0,0,0",
    name: Annotated[Optional[str], typer.Option(help="Robot name (default: planar_<n>dof, planar_<n>dof_xz).", show_default=False)] = None,
) -> None:
    """Write an n-link planar arm (revolute joints, limits ±π, ee frame ee_link at the tip) and check it loads."""
    from dep_arm.kinematics.generate import write_planar_arm

    lengths = _floats("--links", links)
    offset = _floats("--base-offset", base_offset, count=3)
    path = write_planar_arm(list(lengths), out, plane=plane, name=name, base_offset=offset)
    axis = "+z" if plane == "xy" else "-y"
    typer.echo(f"wrote {path}: {len(lengths)} revolute joints about {axis} (limits ±π rad), segments "
               f"{', '.join(f'{v:g}' for v in lengths)} m (reach {sum(lengths):g} m), first joint at "
               f"({', '.join(f'{v:g}' for v in offset)}) m, end-effector frame ee_link; loads in Pinocchio and rerun")
    typer.echo(f"  use it: dep-arm arm --urdf {path}")


@app.command()
def view(
    file: Annotated[Path, typer.Argument(help="A .rrd recording.", show_default=False)],
    web: Annotated[bool, typer.Option("--web", help="Serve the browser viewer on 127.0.0.1 instead of opening a window.")] = False,
) -> None:
    """Open a recording in the rerun viewer."""
    from dep_arm.recording import check_recording

    check_recording(file)
    command = [sys.executable, "-m", "rerun"]
    if web:
        command += ["--web-viewer", "--bind", "127.0.0.1", str(file)]
    else:
        if not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")) and sys.platform.startswith("linux"):
            raise fail(f"no display to open a viewer window on. Serve it to a browser with "
                        f"`dep-arm view {file} --web`, or copy the file to a machine with a display and "
                        f"run `rerun {file}` (rerun-sdk {_rerun_version()}).")
        command.append(str(file))
    # Its own process group, so that stopping dep-arm stops the viewer and its web server with it.
    viewer = subprocess.Popen(command, start_new_session=True)
    try:
        code = viewer.wait()
    except BaseException:  # Ctrl-C, SIGTERM: take the viewer down too, then report the signal
        _stop_process_group(viewer)
        raise
    raise typer.Exit(code)


def _stop_process_group(process: subprocess.Popen, grace_s: float = 3.0) -> None:
    import signal

    for sig in (signal.SIGTERM, signal.SIGKILL):
        try:
            os.killpg(process.pid, sig)
        except (ProcessLookupError, PermissionError):
            return
        try:
            process.wait(grace_s)
            return
        except subprocess.TimeoutExpired:
            continue


def _rerun_version() -> str:
    from importlib.metadata import version

    return version("rerun-sdk")


def main() -> None:
    app()


if __name__ == "__main__":
    main()
