"""``dep-arm body``: classic DEP driving the arm through its simulated body (DESIGN.md §7).

Parses its options, calls :func:`dep_arm.runs.run_body` (which checks every input before it compiles
or creates a file, simulates, and records) and prints the result.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Annotated, Optional

import typer

from dep_arm_cli.common import (
    Bias, EeFrame, Json, Kappa, NoRecord, Robot, Urdf, dep_params, echo_json, echo_recording, finite, load_arm,
)
from dep_arm_cli.guard import EXIT_OUTPUT, fail
from dep_arm_cli.progress import Phases
from dep_arm.errors import ParameterError

_PUSH_FORMAT = "T:JOINT:NM: time [s], a joint index (0-based) or name, torque [N m], e.g. 5:joint1:3"
_OBSTACLE_FORMAT = "JOINT:ANGLE[:above|below]: a joint index or name, the stop's angle [rad], which side it blocks"


#: The library's names (BodyOptions' fields, the simulator's checks) → this command's options.
_OPTION = {"seconds": "--seconds", "physics_hz": "--physics-hz", "control_hz": "--control-hz",
           "servo_hz": "--servo-hz", "sensor_noise": "--noise", "damping": "--damping", "friction": "--friction",
           "effort": "--effort", "plane": "--plane", "push joint": "--push", "push time": "--push",
           "push torque": "--push", "push duration": "--push-duration", "obstacle joint": "--obstacle",
           "obstacle angle": "--obstacle", "obstacle side": "--obstacle", "tau": "--tau", "kappa": "--kappa",
           "rho": "--rho", "h": "--h"}


def _joint(text: str, names, option: str, what: str) -> int:
    text = text.strip()
    if text in names:
        return names.index(text)
    try:
        index = int(text)
    except ValueError:
        index = -1
    if not 0 <= index < len(names):
        raise ParameterError(option, what, f"names no joint {text!r}: give an index 0-{len(names) - 1} or one of "
                             f"{', '.join(names)}")
    return index


def _number(text: str, option: str, what: str, expected: str) -> float:
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not math.isfinite(value):
        raise ParameterError(option, what, f"has {text!r} where a finite number is needed; expected {expected}")
    return value


def parse_push(text: str, names, duration: float):
    """A :class:`~dep_arm.body.result.Push` from ``T:JOINT:NM``; ParameterError naming --push."""
    from dep_arm.body.result import Push

    parts = text.split(":")
    if len(parts) != 3:
        raise ParameterError("--push", text, f"must be {_PUSH_FORMAT}")
    return Push(time=_number(parts[0], "--push", text, _PUSH_FORMAT), joint=_joint(parts[1], names, "--push", text),
                torque=_number(parts[2], "--push", text, _PUSH_FORMAT), duration=duration)


def parse_obstacle(text: str, names):
    """An :class:`~dep_arm.body.result.Obstacle` from ``JOINT:ANGLE[:above|below]``."""
    from dep_arm.body.result import Obstacle

    parts = text.split(":")
    if len(parts) not in (2, 3) or (len(parts) == 3 and parts[2] not in ("above", "below")):
        raise ParameterError("--obstacle", text, f"must be {_OBSTACLE_FORMAT}")
    return Obstacle(joint=_joint(parts[0], names, "--obstacle", text),
                    angle=_number(parts[1], "--obstacle", text, _OBSTACLE_FORMAT),
                    side=parts[2] if len(parts) == 3 else "above")


#: A dominant frequency is reported when the summary window W holds at least this many of its periods:
#: the spectrum's bins are 1/W apart, so below two periods the peak sits in the lowest bin or the
#: next and says only "slower than about 1/W" (0.1 Hz over 10 s).
RESOLVED_PERIODS = 2.0


def _frequency_words(joint, window_s: float) -> str:
    from dep_arm.body.modes import REST_AMPLITUDE

    if joint.amplitude < REST_AMPLITUDE:
        return f"at rest (amplitude below {REST_AMPLITUDE:g} rad)"
    if joint.frequency * window_s >= RESOLVED_PERIODS:
        return (f"dominant frequency {joint.frequency:.3f} Hz (bins of 1/W = {1 / window_s:.3g} Hz, "
                f"W = {window_s:g} s)")
    return (f"dominant frequency not resolved: slower than 1/W = {1 / window_s:.3g} Hz (W = {window_s:g} s, the "
            f"summary window, holds fewer than {RESOLVED_PERIODS:g} periods)")


def _report(result, as_json: bool, recording_error: str | None, phases: Phases) -> None:
    if as_json:
        echo_json(result, recording_error, phases.timings)
        return
    from dep_arm.body.modes import SUMMARY_SECONDS

    window_s = min(SUMMARY_SECONDS, result.sim_seconds)
    typer.echo(f"body ({result.options.rule}): {result.sim_seconds:g} s simulated in {result.wall_s:.3f} s "
               f"({result.realtime_factor:.0f}x real time); mode over the last {window_s:g} s: {result.mode} "
               f"({phases.split()})")
    for joint in result.joints:
        typer.echo(f"  {joint.name}: amplitude {joint.amplitude:.3f} rad, {_frequency_words(joint, window_s)}")
    trajectory = result.trajectory
    start = float(trajectory.kinetic[0] + trajectory.potential[0])
    kinetic = float(trajectory.kinetic[-1])
    potential = float(trajectory.potential[-1]) - float(trajectory.potential[0]) + 0.0  # + 0.0: no "-0"
    typer.echo(f"  energy at the end, relative to the start (the arm at rest in its initial pose, "
               f"{start:.4g} J on the model's scale): {result.energy_end - start:+.4g} J = kinetic {kinetic:.4g} J "
               f"+ potential {potential:+.4g} J")
    for outcome in result.pushes:
        push = outcome.push
        if outcome.outcome == "rejoined":
            after = f"back on the unpushed twin's trajectory after {outcome.rejoin_s:.2f} s"
        elif outcome.outcome == "recovered":
            after = f"back in the twin's mode after {outcome.recovery_s:.2f} s, off its trajectory"
        else:
            after = f"{outcome.mode_after} where the unpushed twin is {outcome.twin_mode}"
        typer.echo(f"  push at {push.time:g} s on {result.joint_names[push.joint]} ({push.torque:g} N m for "
                   f"{push.duration:g} s): {outcome.outcome}, {after}; divergence from the twin: peak "
                   f"{outcome.peak_q_divergence:.3f} rad, end {outcome.end_q_divergence:.3f} rad")
    echo_recording(result.recording, recording_error)


def body(
    urdf: Urdf = None,
    robot: Robot = None,
    ee_frame: EeFrame = None,
    seconds: Annotated[float, typer.Option(help="Simulated time [s].", callback=finite("seconds"))] = 30.0,
    kappa: Kappa = None,
    tau: Annotated[Optional[float], typer.Option(help="DEP time constant τ [control ticks] (eq 8; default 10, "
                                                      "lpzrobots dep.cpp's).",
                                                 callback=finite("tau"), show_default=False)] = None,
    rho: Annotated[Optional[float], typer.Option(help="DEP normalisation regulariser ρ (eq 6; default 1e-12, "
                                                      "dep.cpp's).",
                                                 callback=finite("rho"), show_default=False)] = None,
    h: Bias = None,
    control_hz: Annotated[float, typer.Option("--control-hz", help="DEP and servo-target rate [Hz].",
                                              callback=finite("control-hz"))] = 50.0,
    physics_hz: Annotated[float, typer.Option("--physics-hz", help="Physics step rate [Hz], a multiple of "
                                                                   "--control-hz.",
                                              callback=finite("physics-hz"))] = 1000.0,
    push: Annotated[Optional[list[str]], typer.Option("--push", metavar="T:JOINT:NM",
                                                      help="An external torque of NM [N m] on JOINT (0-based index "
                                                           "or name) from time T [s], for --push-duration; repeat "
                                                           "for more.", show_default=False)] = None,
    push_duration: Annotated[float, typer.Option("--push-duration", help="How long each push lasts [s].",
                                                 callback=finite("push-duration"))] = 0.05,
    obstacle: Annotated[Optional[list[str]], typer.Option("--obstacle", metavar="JOINT:ANGLE[:above|below]",
                                                          help="A fixed stop in JOINT's range at ANGLE [rad] that "
                                                               "blocks larger (above, default) or smaller angles.",
                                                          show_default=False)] = None,
    plane: Annotated[str, typer.Option(help="xy: the URDF as built (gravity along the base's -z); xz: the base "
                                            "turned +90° about x, so a planar arm moves in the vertical "
                                            "plane.")] = "xy",
    no_gravity: Annotated[bool, typer.Option("--no-gravity", help="Turn gravity off.")] = False,
    effort: Annotated[Optional[float], typer.Option(help="Servo torque limit of every joint [N m] "
                                                         "(default: the URDF's <limit effort>).",
                                                    callback=finite("effort"), show_default=False)] = None,
    damping: Annotated[Optional[float], typer.Option(help="Joint viscous damping [N m s/rad] (default: the URDF's "
                                                          "<dynamics damping>, else 0).",
                                                     callback=finite("damping", positive=False),
                                                     show_default=False)] = None,
    friction: Annotated[Optional[float], typer.Option(help="Joint Coulomb friction [N m] (default: the URDF's "
                                                           "<dynamics friction>, else 0).",
                                                      callback=finite("friction", positive=False),
                                                      show_default=False)] = None,
    servo_hz: Annotated[float, typer.Option("--servo-hz", help="Servo natural frequency [Hz] (critically damped).",
                                            callback=finite("servo-hz"))] = 5.0,
    noise: Annotated[float, typer.Option(help="Sensor noise σ [sensor units: 1 = half a joint's range].",
                                         callback=finite("noise", positive=False))] = 0.0,
    rule: Annotated[str, typer.Option("--rule", help="Plasticity rule: dep (eqs 6-8, global norm; default), "
                                                     "depcpp (dep.cpp: per-motor norm, learnt bias), frozen (C "
                                                     "fixed at I), hebbian (Table 1: C ← x yᵀ), none (κ = 0: "
                                                     "the servos alone).")] = "dep",
    seed: Annotated[int, typer.Option("--seed", help="Seeds the initial joint offsets and the sensor noise.",
                                      min=0)] = 0,
    record: Annotated[Optional[Path], typer.Option("--record", help="Recording path (default: "
                                                                    "recordings/body-<UTC time>.rrd).",
                                                   show_default=False)] = None,
    no_record: NoRecord = False,
    as_json: Json = False,
) -> None:
    """Run a plasticity rule (classic DEP by default) closed through the arm's simulated body: Pinocchio
    dynamics, servo motors, gravity, pushes; report the motion's mode and each push against its unpushed twin."""
    from dep_arm.body.controller import BODY_RHO, BODY_TAU
    from dep_arm.body.result import BodyOptions
    from dep_arm.runs import check_record_options, run_body

    with Phases() as phases:  # "setup" (the arm, the options) until the simulation starts
        check_record_options(record, no_record)
        params = dep_params(BODY_TAU if tau is None else tau, kappa, BODY_RHO if rho is None else rho, h)
        arm = load_arm(urdf, ee_frame, robot)
        names = list(arm.joint_names)
        pushes = tuple(sorted((parse_push(text, names, push_duration) for text in push or ()), key=lambda p: p.time))
        obstacles = tuple(parse_obstacle(t, names) for t in obstacle or ())
        options = BodyOptions(seconds=seconds, physics_hz=physics_hz, control_hz=control_hz, gravity=not no_gravity,
                              plane=plane, pushes=pushes, obstacles=obstacles, seed=seed, damping=damping,
                              friction=friction, effort=effort, servo_hz=servo_hz, sensor_noise=noise, rule=rule)
        try:
            run = run_body(arm, params, options, record=record if record is not None else not no_record,
                           notice=phases.notice, phase=phases.phase)
        except ParameterError as error:  # named as the option the user typed, not the library's field
            raise ParameterError(_OPTION.get(error.name, error.name), error.value, error.valid) from None
    _report(run.result, as_json, run.recording_error, phases)
    if run.recording_error:
        raise fail(run.recording_error, EXIT_OUTPUT)
