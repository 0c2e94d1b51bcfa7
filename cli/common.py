"""What every command parses the same way: options, positions, number lists, DEP parameters, the arm.

The options default to None where the library has a default, and say what applies; :func:`given`
passes on only what the user gave, so each default lives in the library alone.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path
from typing import Annotated, Optional

import typer

from dep_arm.errors import ParameterError
from dep_arm import paper
from dep_arm.params import DEFAULT_STEPS, DepParams  # light: the defaults the options show
from dep_arm.strict_json import strict_json


def parse_point(text: str, option: str = "--start") -> tuple[float, ...]:
    try:
        values = tuple(float(v) for v in text.split(","))
    except ValueError:
        values = ()
    if len(values) not in (2, 3) or not all(math.isfinite(v) for v in values):
        raise ParameterError(option, text, "is not a position: give X,Y or X,Y,Z in metres, e.g. 0.6,0.3")
    return values


def finite(name: str, positive: bool = True):
    def check(value):
        if value is None:
            return value
        if not math.isfinite(value) or (positive and value <= 0):
            need = "a finite number > 0" if positive else "a finite number"
            raise typer.BadParameter(f"{name} = {value} is invalid: must be {need}")
        return value

    return check


def parse_floats(option: str, text: str, count: int | None = None, example: str = "0.01,0.02") -> tuple[float, ...]:
    """Comma-separated finite numbers (exactly ``count`` of them when given); BadParameter naming the option."""
    try:
        values = tuple(float(v) for v in text.split(","))
    except ValueError:
        values = ()
    if not values or (count is not None and len(values) != count) or not all(math.isfinite(v) for v in values):
        many = "numbers" if count is None else f"{count} numbers"
        raise typer.BadParameter(f"{text!r} is not a list of numbers: give {many} separated by commas, e.g. {example}",
                                 param_hint=option)
    return values


def robust_options(robust, perturb, delta, sigma, objective="first", no_robust: bool = False) -> dict | None:
    """The options of the perturbed rollouts (dep_arm.robustness): by default K = 16 with x0 and tanh
    (the routine's defaults), None with ``--no-robust``; ParameterError for an option that
    ``--no-robust`` contradicts."""
    if no_robust:
        for option, value in (("--robust", robust), ("--perturb", perturb), ("--delta", delta), ("--sigma", sigma)):
            if value is not None:
                raise ParameterError(option, value, "sets the perturbed rollouts, which --no-robust turns off; "
                                     "give one of them")
        if objective == "robust":
            raise ParameterError("--no-robust", True, "contradicts --objective robust, which needs the perturbed "
                                 "rollouts; give one of them")
        return None
    from dep_arm.robustness import DEFAULT_K

    names = None if perturb is None else tuple(name.strip() for name in perturb.split(","))
    return given(K=DEFAULT_K if robust is None else robust, perturb=names, delta=delta, sigma=sigma)


def given(**options):
    """The options the user gave (not None): the others keep the library's defaults, which live there alone."""
    return {name: value for name, value in options.items() if value is not None}


def dep_params(tau=None, kappa=None, rho=None, h=None, c_reset=False):
    """DepParams from the options given; the others keep DepParams' defaults (the one place they live)."""
    given = {k: v for k, v in dict(tau=tau, kappa=kappa, rho=rho, h=h).items() if v is not None}
    return DepParams(**given, c_reset=c_reset)


def load_arm(urdf, ee_frame, robot):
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


Start = Annotated[str, typer.Option("--start", help="End-effector start position X,Y[,Z] [m].", show_default=False)]
Tolerance = Annotated[Optional[float], typer.Option(help="Success tolerance ε: [m] for reach, [m²] mean squared "
                                                         f"radius error for circle (default {paper.TOLERANCE:g}, the "
                                                         "paper's).",
                                                    callback=finite("tolerance"), show_default=False)]
Steps = Annotated[Optional[int], typer.Option(help=f"Rollout length per candidate [DEP steps] "
                                                   f"(default {DEFAULT_STEPS:,}).",
                                              min=1, show_default=False)]
Urdf = Annotated[Optional[Path], typer.Option(help="Arm URDF (default: the paper's 2-DOF planar arm).",
                                              show_default=False)]
EeFrame = Annotated[Optional[str], typer.Option("--ee-frame",
                                                help="End-effector frame (default: the tip of the chain).",
                                                show_default=False)]
Robot = Annotated[Optional[str], typer.Option("--robot",
                                              help="A real arm instead of --urdf: panda, ur3, ur5, ur10, so101, "
                                                   "xarm7 or kinova (needs pip install 'dep_arm[robots]').",
                                              show_default=False)]
# DEP's defaults live in DepParams alone: the options default to None and say what applies.
_DEP = {f.name: f.default for f in dataclasses.fields(DepParams)}
Tau = Annotated[Optional[float], typer.Option(help=f"DEP time constant τ [steps] (eq 8; default {_DEP['tau']:g}).",
                                              callback=finite("tau"), show_default=False)]
Kappa = Annotated[Optional[float], typer.Option(help=f"DEP normalisation gain κ (eq 6; default {_DEP['kappa']:g}).",
                                                callback=finite("kappa"), show_default=False)]
Rho = Annotated[Optional[float], typer.Option(help=f"DEP normalisation regulariser ρ "
                                                   f"(eq 6; default {_DEP['rho']:g}).",
                                              callback=finite("rho"), show_default=False)]
Bias = Annotated[Optional[float], typer.Option("--h", help=f"DEP activation bias h (eq 7; default {_DEP['h']:g}).",
                                               callback=finite("h", positive=False), show_default=False)]
CReset = Annotated[bool, typer.Option("--c-reset", help="Zero C at t = 2, as the code of Pinneri & Martius (2018).")]
Record = Annotated[Optional[Path], typer.Option("--record",
                                                help="Recording path (default: recordings/<task>-<UTC time>.rrd).",
                                                show_default=False)]
NoRecord = Annotated[bool, typer.Option("--no-record", help="Do not write a recording.")]
RecordCandidates = Annotated[int, typer.Option("--record-candidates",
                                               help="Also record every tried candidate's paths, "
                                                    "every K-th step (0: off).",
                                               min=0, metavar="K")]
Json = Annotated[bool, typer.Option("--json", help="Print one JSON object on stdout.")]
GridSize = Annotated[Optional[int], typer.Option("--grid-size", help=f"Values per C0 entry (default "
                                                                     f"{paper.GRID_SIZE}, the paper's).",
                                                 min=1, show_default=False)]
GridLow = Annotated[Optional[float], typer.Option("--grid-low", help=f"Lowest C0 entry value (default "
                                                                    f"{paper.GRID_LOW:g}).",
                                                  callback=finite("grid-low", positive=False), show_default=False)]
GridHigh = Annotated[Optional[float], typer.Option("--grid-high", help=f"Highest C0 entry value (default "
                                                                      f"{paper.GRID_HIGH:g}).",
                                                   callback=finite("grid-high", positive=False), show_default=False)]
Objective = Annotated[Optional[str], typer.Option(help="first (the default): the first success in grid order (the "
                                                       "paper's); fastest: the success in the fewest DEP steps; "
                                                       "robust: the first success in grid order that also succeeds "
                                                       "in all K perturbed rollouts (K = --robust, default 16; "
                                                       "--perturb, default x0,tanh).", show_default=False)]
Robust = Annotated[Optional[int], typer.Option("--robust", metavar="K",
                                               help="Perturbed re-runs of the answer (default 16): every answer "
                                                    "reports how many of K rollouts, perturbed (--perturb), still "
                                                    "succeed and when DEP diverges (JSON: robustness); fewer than "
                                                    "all K is a fragile answer.",
                                               min=1, show_default=False)]
NoRobust = Annotated[bool, typer.Option("--no-robust", help="Do not re-run the answer perturbed (no robustness, "
                                                            "no fragile label).")]
Perturb = Annotated[Optional[str], typer.Option("--perturb",
                                                help="Perturbations of the robustness re-runs, comma-separated: "
                                                     "x0 (x0 moved by a relative --delta), tanh (libm's tanh: "
                                                     "another valid rounding), noise (sensor noise of σ = --sigma "
                                                     "at every step). Default x0,tanh.",
                                                show_default=False)]
Delta = Annotated[Optional[float], typer.Option("--delta", help="Relative size of the x0 perturbation "
                                                                "(default 1e-9).",
                                                callback=finite("delta"), show_default=False)]
Sigma = Annotated[Optional[float], typer.Option("--sigma", help="σ of the noise perturbation [DEP units].",
                                                callback=finite("sigma"), show_default=False)]
Sampler = Annotated[Optional[str], typer.Option(help="C0 candidates: grid (the paper's), random, sobol, or cmaes "
                                                     "(a continuous CMA-ES search of [grid-low, grid-high]^(n×n) on "
                                                     "the task error; pip install 'dep_arm[cmaes]') (default: grid "
                                                     "for ≤ 2 joints, sobol beyond).",
                                                show_default=False)]
CmaesSigma = Annotated[Optional[float], typer.Option("--cmaes-sigma", help="Initial step size σ0 of --sampler cmaes "
                                                                           "[C0 units] (default 0.5).",
                                                     callback=finite("cmaes-sigma"), show_default=False)]
CmaesPopulation = Annotated[Optional[int], typer.Option("--cmaes-population",
                                                        help="Candidates per generation of --sampler cmaes (default "
                                                             "4 + ⌊3 ln n²⌋, doubled at each restart).",
                                                        min=2, show_default=False)]
Candidates = Annotated[Optional[int], typer.Option("--candidates",
                                                   help="Candidate budget (rollouts) of the random, sobol and cmaes "
                                                        "samplers "
                                                        "(default 4096).",
                                                   min=1, show_default=False)]
Seed = Annotated[Optional[int], typer.Option("--seed", help="Seed of the random, sobol and cmaes samplers (default 0).",
                                             min=0, show_default=False)]
Engine = Annotated[Optional[str], typer.Option(help="Search kernel: simd (the default: fast, SIMD lanes) or scalar "
                                                    "(one candidate per thread); both bit-identical to the "
                                                    "reference.", show_default=False)]


def echo_json(result, recording_error: str | None, timings: dict | None = None) -> None:
    """The command's one JSON object (``result.to_json()``); a recording that could not be written is
    null there, with the reason beside it; ``timings``: seconds per phase of the command, and total."""
    out = result.to_json()
    if recording_error:
        out["recording"], out["recording_error"] = None, recording_error
    if timings is not None:
        out["timings"] = timings
    typer.echo(strict_json(out))


def echo_recording(recording: str | None, recording_error: str | None) -> None:
    """The human summary's last line: where the recording is and how to open it, or that none was written."""
    if recording:
        typer.echo(f"  recording: {recording}  (open it: dep-arm view {recording})")
    elif recording_error:
        typer.echo("  recording: none written (see the error below)")


def shared_options(options_class):
    """A decorator: ``command(..., args)`` becomes a typer command taking its own options, then every
    field of the dataclass ``options_class`` as an option (each field's annotation is its typer
    option, its default the option's), and is called with them gathered as ``args=options_class(...)``.
    The commands that share options declare them once, as the fields of one dataclass."""
    import functools
    import inspect
    import typing

    shared = typing.get_type_hints(options_class, include_extras=True)
    fields = dataclasses.fields(options_class)

    def decorate(command):
        own_hints = typing.get_type_hints(command, include_extras=True)
        own = [p.replace(annotation=own_hints.get(p.name, p.annotation))
               for p in inspect.signature(command).parameters.values() if p.name != "args"]
        added = [inspect.Parameter(f.name, inspect.Parameter.KEYWORD_ONLY, default=f.default, annotation=shared[f.name])
                 for f in fields]

        @functools.wraps(command)
        def run(**options):
            args = options_class(**{f.name: options.pop(f.name) for f in fields})
            return command(**options, args=args)

        run.__signature__ = inspect.Signature(own + added)
        run.__annotations__ = {p.name: p.annotation for p in own + added}
        return run

    return decorate


def _click():
    try:  # typer >= 0.2x carries its own copy of click (as dep_arm_cli.guard)
        from typer._click import core, globals as click_globals
    except ImportError:  # pragma: no cover - depends on the installed typer
        from click import core, globals as click_globals
    return core, click_globals


def command_line(drop: tuple[str, ...] = (), add: tuple[str, ...] = ()) -> str | None:
    """The running command as the user typed its options (those given on the command line, in the
    command's order), without the options ``drop`` (as parameter names) and with ``add`` appended:
    a command to copy, e.g. the same search with ``--objective robust``. None outside a command."""
    import shlex

    core, click_globals = _click()
    ctx = click_globals.get_current_context(silent=True)
    if ctx is None:
        return None
    words = ["dep-arm", *ctx.command_path.split()[1:]]
    for param in ctx.command.params:
        if param.name in drop or getattr(param, "param_type_name", "") != "option" or not param.opts:
            continue
        if ctx.get_parameter_source(param.name) != core.ParameterSource.COMMANDLINE:
            continue
        value, flag = ctx.params.get(param.name), param.opts[0]
        if getattr(param, "is_flag", False):
            words += [flag] if value else []
            continue
        for item in value if isinstance(value, (list, tuple)) else [value]:
            text = str(item)
            words += [f"{flag}={text}"] if text.startswith("-") else [flag, text]
    return shlex.join([*words, *add])
