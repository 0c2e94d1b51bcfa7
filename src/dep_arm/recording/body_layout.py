"""What a body recording shows on open: its headline (the mode, how each push ended), its
description (every number of the run) and its view layout (blueprint)."""

from __future__ import annotations

import json
from typing import TYPE_CHECKING

import numpy as np

from dep_arm.recording.style import STEP, TIME

if TYPE_CHECKING:
    import rerun.blueprint as rrb

    from dep_arm.body.result import BodyResult

#: Seconds of end-effector trail in the arm view.
TRAIL_S = 2.0


def _plane_text(result: BodyResult) -> str:
    o = result.options
    if o.plane == "xz":
        return "vertical x–z plane, gravity " + ("acting" if o.gravity else "off")
    return "horizontal x–y plane" + (" (gravity along the joint axes: no work)" if o.gravity else ", gravity off")


def _joint(result: BodyResult, joint: int) -> str:
    names = result.joint_names
    return names[joint] if 0 <= joint < len(names) else f"joint {joint}"


def push_text(result: BodyResult, k: int) -> str:
    """Push k and how it ended against its unpushed twin, in one line (the joint by its URDF name)."""
    o = result.pushes[k]
    p = o.push
    if o.outcome == "rejoined":
        end = f"back on its twin's trajectory after {o.rejoin_s:.2f} s (peak divergence {o.peak_q_divergence:.2f} rad)"
    elif o.outcome == "recovered":
        end = (f"back in its twin's mode, {o.twin_mode}, after {o.recovery_s:.2f} s, off its trajectory by "
               f"{o.end_q_divergence:.2f} rad at the end")
    else:
        end = f"new mode: {o.mode_after} where its unpushed twin is {o.twin_mode}"
    return f"push {k + 1} (t = {p.time:g} s, {p.torque:+g} N m on {_joint(result, p.joint)}, {p.duration:g} s): {end}"


def recovery_text(result: BodyResult, k: int) -> str:
    o = result.pushes[k]
    return f"push {k + 1}: back in its twin's mode, {o.twin_mode} ({o.recovery_s:.2f} s after the push ended)"


def body_headline(result: BodyResult) -> str:
    """The run in one Markdown paragraph: the mode, each push's outcome, the joints' motion."""
    p, o = result.params, result.options
    lines = [f"**{result.mode.upper()}**: rule {o.rule} through the body, κ = {p.kappa:g} (τ = {p.tau:g}), "
             f"{_plane_text(result)}, {result.sim_seconds:g} s, seed {o.seed}.", where_to_look(result)]
    for k, outcome in enumerate(result.pushes):
        mark = {"rejoined": "✔", "recovered": "✔"}.get(outcome.outcome, "⚠")
        lines.append(f"{mark} {push_text(result, k)}.")
    joints = "; ".join(f"{j.name} ±{j.amplitude:.2f} rad at {j.frequency:.2f} Hz" for j in result.joints)
    # The rates, the speed and every other number are in the description: the headline must fit its panel.
    lines.append((f"Last 10 s: {joints}. " if joints else "") + f"Energy at the end {result.energy_end:.3g} J.")
    return lines[0] + "\n\n" + "  \n".join(lines[1:])


def body_description(result: BodyResult):
    """The recording's Markdown page: the run's JSON as a table, the exact JSON, versions."""
    import rerun as rr

    from dep_arm.recording.blueprint import _cell, _versions

    summary = result.to_json()
    versions = _versions()
    params, options = summary.pop("params"), summary.pop("options")
    rows = [f"| {key} | {_cell(value)} |" for key, value in summary.items()]
    rows += [f"| params.{key} | {_cell(value)} |" for key, value in params.items()]
    rows += [f"| options.{key} | {_cell(value)} |" for key, value in options.items()]
    rows += [f"| version: {name} | {value} |" for name, value in versions.items()]
    full = json.dumps({**result.to_json(), "versions": versions}, indent=2, ensure_ascii=False)
    text = "\n".join([
        "# dep_arm: classic DEP through a simulated body", "", body_headline(result), "",
        f"Parameters: κ = {result.params.kappa:g}, τ = {result.params.tau:g}, ρ = {result.params.rho:g}, "
        f"h = {result.params.h:g}.", "",
        f"Timelines: `{TIME}` is simulated time [s] (play at 1× to see the arm move as it would); `{STEP}` "
        f"is the control tick ({result.options.control_hz:g} Hz), row i of the trajectory. A push shows as a red "
        "arrow on the link it turns (from its start, for at least half a second so the eye finds it), a red ring "
        "on the pushed joint, an event in the time panel (and one when the motion is back in its mode) and a "
        "point in the joint-angle plot.", "",
        "| quantity | value |", "|---|---|", *rows, "",
        "Units: angles [rad], torques [N m], energies [J], times [s], frequencies [Hz].", "",
        "## Exact values (JSON)", "", "```json", full, "```",
    ])
    return rr.TextDocument(text, media_type=rr.MediaType.MARKDOWN)


def _seconds_axis(end: float):
    import rerun.blueprint as rrb

    return rrb.TimeAxis(view_range=rrb.TimeRange(start=rrb.TimeRangeBoundary.absolute(seconds=0.0),
                                                 end=rrb.TimeRangeBoundary.absolute(seconds=max(end, 1e-3))))


def _eye(result: BodyResult):
    """Looking straight at the plane the arm moves in: from −y with z up (x–z), from above with y
    up (x–y); x to the right in both."""
    import rerun.blueprint as rrb

    ee = result.trajectory.ee
    points = np.vstack([ee, np.zeros((1, 3))])
    low, high = points.min(axis=0), points.max(axis=0)
    centre = (low + high) / 2
    extent = float(np.max(high - low)) * 1.2 + 0.2  # the viewer's ~55° field of view: `extent` fills it
    if result.options.plane == "xz":
        centre[1] = 0.0
        return rrb.EyeControls3D(position=(float(centre[0]), -extent, float(centre[2])),
                                 look_target=tuple(float(c) for c in centre), eye_up=(0.0, 0.0, 1.0))
    centre[2] = 0.0
    return rrb.EyeControls3D(position=(float(centre[0]), float(centre[1]), extent),
                             look_target=tuple(float(c) for c in centre), eye_up=(0.0, 1.0, 0.0))


def _grid(result: BodyResult):
    """The viewer's floor grid lies in x–y: seen edge on, in the x–z view, it is a bundle of lines
    through the base, so that view has none."""
    import rerun.blueprint as rrb

    return rrb.LineGrid3D(visible=result.options.plane != "xz")


#: The time selection a body recording opens looping over, around its first push [s]: from
#: SHOW_BEFORE_S before the push to SHOW_AFTER_S after it.
SHOW_BEFORE_S = 1.5
SHOW_AFTER_S = 6.0


def push_window(result: BodyResult) -> tuple[float, float] | None:
    """(start, end) [s] of the stretch around the first push the recording opens on, or None."""
    tr = result.trajectory
    if not result.pushes or not len(tr.time):
        return None
    push = result.pushes[0].push.time
    return max(0.0, push - SHOW_BEFORE_S), min(float(tr.time[-1]), push + SHOW_AFTER_S)


def where_to_look(result: BodyResult) -> str:
    """The headline's last line: the stretch the time panel loops over on open, and how to see the rest."""
    window = push_window(result)
    if window is None:
        return "Playing the whole run in a loop at 1× speed."
    return (f"▶ Push 1 at **t = {result.pushes[0].push.time:g} s** (red arrow): playing at 1×, the recording loops "
            f"over {window[0]:g}–{window[1]:g} s once it gets there; drag the time cursor to it to see it now.")


def body_time_panel(result: BodyResult):
    """Playing at 1× in a loop over :func:`push_window` (the whole run when there is no push)."""
    import rerun.blueprint as rrb

    window = push_window(result)
    if window is None:
        return rrb.TimePanel(timeline=TIME, state="collapsed", play_state="playing", loop_mode="all")
    from rerun.blueprint.components import AbsoluteTimeRange

    # A `time` timeline holds durations: its time ints are nanoseconds.
    selection = AbsoluteTimeRange(min=int(round(window[0] * 1e9)), max=int(round(window[1] * 1e9)))
    return rrb.TimePanel(timeline=TIME, state="collapsed", play_state="playing", loop_mode="selection",
                         time_selection=selection)


def body_blueprint(result: BodyResult, time_panel=None) -> rrb.Blueprint:
    """The default layout: the arm (seen square on to its plane, with a trail of TRAIL_S) and the
    whole path on the left; on the right the headline, then joint angles and targets beside the
    torques, the energy beside DEP's sensors and motors, C beside Ĉ (none in a hidden tab, each
    plot high enough for its ticks, no legend over the data: titles name the colours), and the
    events and description. ``time_panel`` replaces the default (:func:`body_time_panel`: looping
    around the first push)."""
    import rerun.blueprint as rrb

    from dep_arm.recording.blueprint import _hidden_legend, _matrix_views, _range
    from dep_arm.recording.readable import colour_key

    tr = result.trajectory
    end = float(tr.time[-1]) if len(tr.time) else 1.0
    whole = _seconds_axis(end)
    hidden = _hidden_legend()
    names = list(result.joint_names)
    plane = "x–z, gravity down" if result.options.plane == "xz" else "x–y, seen from above"
    arm = rrb.Spatial3DView(
        name=f"arm ({plane}); end-effector trail of {TRAIL_S:g} s; red: a push", origin="/world",
        contents=["+ /world/**", "- /world/ee/path"],
        overrides={"/world/ee/trail": rrb.VisibleTimeRanges([rrb.VisibleTimeRange(
            TIME, start=rrb.TimeRangeBoundary.cursor_relative(seconds=-TRAIL_S),
            end=rrb.TimeRangeBoundary.cursor_relative())])},
        eye_controls=_eye(result), line_grid=_grid(result))
    path = rrb.Spatial3DView(name="end-effector path, whole run (dark → bright over time)", origin="/world",
                             contents=["+ /world/ee/path", "+ /world/ee/point"], eye_controls=_eye(result),
                             line_grid=_grid(result))
    angles = np.concatenate([tr.q.ravel(), tr.target.ravel()])
    # The servo torques set the scale; a push far beyond them (twice the limit, say) runs off the top
    # rather than squashing them to a line (its arrow and event mark it).
    servo = float(np.max(np.abs(tr.torque))) if tr.torque.size else 1.0
    torques = np.concatenate([tr.torque.ravel(), np.clip(tr.external.ravel(), -1.1 * servo, 1.1 * servo)])
    energy = np.concatenate([tr.kinetic, tr.potential, tr.kinetic + tr.potential])
    key = colour_key(names)

    def plot(name, origin, values=None, *, contents=None, y=None):
        return rrb.TimeSeriesView(name=name, origin=origin, contents=contents or "$origin/**", plot_legend=hidden,
                                  axis_x=whole, axis_y=rrb.ScalarAxis(range=y or _range(values)))

    series = rrb.Vertical(
        rrb.TextDocumentView(name="result", origin="/headline"),
        rrb.Horizontal(plot(f"joints [rad]: {key}; pale: servo targets; red dot: push", "/joints", angles),
                       plot(f"torques [N m]: servo {key}; red: push", "/torque", torques)),
        rrb.Horizontal(plot("energy [J]: kinetic blue, potential orange, total white", "/energy", energy),
                       plot(f"DEP x: {key}; pale: motors y", "/dep",
                            contents=["+ /dep/x/**", "+ /dep/y/**"], y=(-1.1, 1.1))),
        rrb.Horizontal(_matrix_views("C", "C", tr.C, hidden, whole),
                       _matrix_views("Ĉ", "C_hat", tr.C_hat, hidden, whole)),
        rrb.Tabs(rrb.TextLogView(name="events (pushes)", origin="/events"),
                 rrb.TextDocumentView(name="description", origin="/description"), active_tab=0),
        row_shares=[1.4, 2.2, 2.2, 2.2, 1.0],
    )
    return rrb.Blueprint(
        rrb.Horizontal(rrb.Vertical(arm, path, row_shares=[3, 1.3]), series, column_shares=[1.1, 1]),
        time_panel or body_time_panel(result),
        rrb.BlueprintPanel(state="hidden"),
        rrb.SelectionPanel(state="hidden"),
    )
