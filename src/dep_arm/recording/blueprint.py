"""What a search recording shows on open: its description (Markdown) and its view layout (blueprint)."""

from __future__ import annotations

import json
from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np

from dep_arm.recording.style import MARKER_LIFT, SEARCH_STEP, STEP, TRAIL_STEPS

if TYPE_CHECKING:
    import rerun.blueprint as rrb

    from dep_arm.search.result import CandidatePath, SearchResult

def _versions() -> dict[str, str]:
    import rerun as rr

    try:
        import dep_arm

        dep_arm_version = dep_arm.__version__
    except AttributeError:
        from importlib.metadata import PackageNotFoundError, version

        try:
            dep_arm_version = version("dep_arm")
        except PackageNotFoundError:
            dep_arm_version = "unknown"
    return {"dep_arm": dep_arm_version, "rerun-sdk": rr.__version__}


def _cell(value) -> str:
    if isinstance(value, float):
        return f"{value:.6g}"
    if isinstance(value, (list, dict)):
        return "`" + json.dumps(value, ensure_ascii=False) + "`"
    return "—" if value is None else str(value).replace("|", "\\|")


def description(result: SearchResult, joint_names: list[str]):
    """The recording's Markdown page: the search's JSON as a table, the exact JSON, versions."""
    import rerun as rr

    summary = result.to_json()
    versions = _versions()
    if result.found:
        headline = (f"**{result.kind}: solved** by candidate {result.search_steps} of "
                    f"{result.candidates_tried} tried, at DEP step {result.hit_step}.")
    else:
        headline = (f"**{result.kind}: not solved** in {result.candidates_tried} candidates; best was "
                    f"candidate {result.best_candidate} (error {result.rollout.best:.4g}), shown here.")
    params = summary.pop("params")
    rows = [f"| {key} | {_cell(value)} |" for key, value in summary.items()]
    rows += [f"| params.{key} | {_cell(value)} |" for key, value in params.items()]
    rows.append(f"| joint_names | {_cell(joint_names)} |")
    rows += [f"| version: {name} | {value} |" for name, value in versions.items()]
    full = json.dumps({**result.to_json(), "joint_names": joint_names, "versions": versions}, indent=2,
                      ensure_ascii=False)
    text = "\n".join([
        f"# dep_arm {result.kind} search",
        "",
        headline,
        "",
        f"Timelines: `{STEP}` is the DEP step of the shown rollout (arm, paths, C, Ĉ, error, joint "
        f"angles; a not-found search is shown up to its best approach); `{SEARCH_STEP}` is the 1-based "
        f"candidate index in grid order (the search chart shows it whatever the timeline; select that "
        f"timeline to plot `search/best_error` over it). The target, ε ring and hit of an x-y planar arm "
        f"are drawn {MARKER_LIFT:g} m above it so the links do not hide them.",
        "",
        "| quantity | value |",
        "|---|---|",
        *rows,
        "",
        "Units: positions [m], joint angles [rad], reach tolerance [m], circle tolerance [m²], "
        "tau [steps], omega [rad/step].",
        "",
        "## Exact values (JSON)",
        "",
        "```json",
        full,
        "```",
    ])
    return rr.TextDocument(text, media_type=rr.MediaType.MARKDOWN)


def _top_down(centre: np.ndarray, extent: float):
    import rerun.blueprint as rrb

    height = max(extent, 1e-3)  # the viewer's vertical field of view is ~55°: `extent` fills the view
    return rrb.EyeControls3D(position=(float(centre[0]), float(centre[1]), float(centre[2] + height)),
                             look_target=tuple(float(c) for c in centre), eye_up=(0.0, 1.0, 0.0))


def _time_axis(first: int, last: int):
    import rerun.blueprint as rrb

    return rrb.TimeAxis(view_range=rrb.TimeRange(start=rrb.TimeRangeBoundary.absolute(seq=first),
                                                 end=rrb.TimeRangeBoundary.absolute(seq=max(last, first + 1))))


def _range(values: np.ndarray, pad: float = 0.08) -> tuple[float, float]:
    """A y range that holds every finite value with a margin, never of zero height."""
    finite = values[np.isfinite(values)]
    if not len(finite):
        return (-1.0, 1.0)
    low, high = float(finite.min()), float(finite.max())
    margin = max((high - low) * pad, 1e-3 * max(abs(low), abs(high), 1e-9))
    return (low - margin, high + margin)


def _matrix_views(name: str, entity: str, values: np.ndarray, legend, whole):
    """C or Ĉ entries: one plot for a 2×2 matrix, one plot per row beside each other for larger ones
    (a 3×3 matrix's nine names overflow one legend)."""
    import rerun.blueprint as rrb

    n = values.shape[1]
    axis = rrb.ScalarAxis(range=_range(values))
    if n <= 2:
        return rrb.TimeSeriesView(name=f"{name} entries", origin=f"/dep/{entity}", plot_legend=legend,
                                  axis_x=whole, axis_y=axis)
    from dep_arm.recording.style import entry_name

    rows = [rrb.TimeSeriesView(name=f"{name} row {i}", origin=f"/dep/{entity}",
                               contents=[f"+ /dep/{entity}/{entry_name(i, j, n)}" for j in range(n)],
                               plot_legend=legend, axis_x=whole, axis_y=axis) for i in range(n)]
    return rrb.Horizontal(*rows, name=f"{name} entries")


def build_blueprint(result: SearchResult, joint_names: Sequence[str],
                    candidates: Sequence[CandidatePath] | None = None) -> rrb.Blueprint:
    """The default layout: arm, top-down path and DEP space on the left; the result headline, the
    task error (whole and near ε), C, joints and the search chart on the right."""
    import rerun.blueprint as rrb

    from dep_arm.recording.chart import chart_bounds
    from dep_arm.recording.focus import focus_of

    focus = focus_of(result)
    end = focus.end + 1
    ee = result.rollout.ee[:end]
    points = np.vstack([ee, result.start[None], result.target[None], np.zeros((1, 3))])
    if result.kind == "circle":
        ring = result.task.radius * np.eye(3)
        points = np.vstack([points, result.target + ring, result.target - ring])
    low, high = points.min(axis=0), points.max(axis=0)
    centre = (low + high) / 2
    centre[2] = 0.0 if abs(centre[2]) < 1e-9 else centre[2]
    extent = float(np.max((high - low)[:2])) * 1.15 + 0.1
    oblique = centre + extent * np.array([-0.15, -0.55, 0.62])
    world_contents = ["+ /world/**", "- /world/ee/trail", "+ /search/candidates/ee/**"]
    # The arm view shows the last steps before the cursor (for a circle: the rotation the task
    # judges); the top-down view the whole path.
    trail = result.task.rotation_steps if result.kind == "circle" else TRAIL_STEPS
    dep_contents = ["+ /dep/x/**", "+ /dep/bounds", "+ /search/candidates/dep/**"]
    unit = result.task.unit
    if result.kind == "circle":
        arm_name = (f"arm, trail of one rotation ({trail} steps); band r ± √ε: the task judges the mean "
                    "over a rotation, so the tip may leave it")
    else:
        arm_name = f"arm, end-effector trail of {trail} steps; target with its ε = {result.tolerance:g} m ring"
    arm = rrb.Spatial3DView(
        name=arm_name, origin="/world",
        contents=["+ /world/**", "- /world/ee/path"],
        overrides={"/world/ee/trail": rrb.VisibleTimeRanges([rrb.VisibleTimeRange(
            STEP, start=rrb.TimeRangeBoundary.cursor_relative(seq=-trail),
            end=rrb.TimeRangeBoundary.cursor_relative())])},
        eye_controls=rrb.EyeControls3D(position=tuple(float(c) for c in oblique),
                                       look_target=tuple(float(c) for c in centre), eye_up=(0.0, 0.0, 1.0)),
    )
    path_name = "path, top-down (x right, y up)"
    if candidates:
        path_name = "path; dots: candidates' closest points (yellow = close)"
    elif not result.found:
        path_name = f"path top-down, up to the best approach (step {focus.step})"
    top = rrb.Spatial3DView(name=path_name, origin="/world", contents=world_contents,
                            eye_controls=_top_down(centre, extent))
    dep = rrb.Spatial3DView(name="DEP space (x1 right, x2 up)", origin="/dep", contents=dep_contents,
                            eye_controls=_top_down(np.zeros(3), 2.3))
    what = "MSE over a rotation" if result.kind == "circle" else "distance to target"
    # Legends at the left: the right end of every plot is the hit (or best approach) the user looks at.
    legend = rrb.PlotLegend(rrb.Corner2D.LeftTop)
    # A margin past the last step: the hit (or best approach) marker at the right end stays in view.
    whole = _time_axis(0, len(ee) - 1 + max(1, (len(ee) - 1) // 30))
    # The whole error range hides ε (0.01 m of 1 m reads as 0): a second plot zoomed to ε shows the crossing.
    near = max(4 * result.tolerance, 3 * focus.error) if np.isfinite(focus.error) else 4 * result.tolerance
    error_views = rrb.Horizontal(
        rrb.TimeSeriesView(name=f"error: {what} [{unit}]", origin="/task",
                           plot_legend=rrb.PlotLegend(visible=False), axis_x=whole,
                           axis_y=rrb.ScalarAxis(range=_range(np.append(result.rollout.error[:end], 0.0)))),
        rrb.TimeSeriesView(name=f"near ε: 0 … {near:.3g} {unit}", origin="/task", plot_legend=legend, axis_x=whole,
                           axis_y=rrb.ScalarAxis(range=(0.0, near), zoom_lock=True)),
    )
    lo, hi = chart_bounds()
    search_chart = rrb.Spatial2DView(
        name=f"search: best error of each of {result.candidates_tried} candidates (log scale)",
        origin="/search/chart", visual_bounds=rrb.VisualBounds2D(x_range=lo, y_range=hi))
    series = rrb.Vertical(
        rrb.TextDocumentView(name="result", origin="/headline"),
        error_views,
        # One slot for joints, C and Ĉ: three short plots side by side show no y ticks but 0.
        rrb.Tabs(rrb.TimeSeriesView(name="joint angles, wrapped to (-π, π] [rad]", origin="/joints",
                                    plot_legend=legend, axis_x=whole, axis_y=rrb.ScalarAxis(range=(-3.3, 3.3))),
                 _matrix_views("C", "C", result.rollout.C[:end], legend, whole),
                 _matrix_views("Ĉ", "C_hat", result.rollout.C_hat[:end], legend, whole), active_tab=0),
        rrb.Tabs(search_chart, rrb.TextLogView(name="events", origin="/events"),
                 rrb.TextDocumentView(name="description", origin="/description"), active_tab=0),
        row_shares=[1.6, 2.2, 2.6, 2.6],
    )
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Vertical(arm, rrb.Horizontal(top, dep), row_shares=[3, 2]),
            series,
            column_shares=[3, 2],
        ),
        # Collapsed time panel, following the data: a file opens at its last step, the hit (or the
        # best approach, where a not-found recording ends).
        rrb.TimePanel(timeline=STEP, state="collapsed", play_state="following"),
        rrb.BlueprintPanel(state="hidden"),
        rrb.SelectionPanel(state="hidden"),
    )
