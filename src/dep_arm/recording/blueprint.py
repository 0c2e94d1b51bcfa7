"""What a search recording shows on open: its description (Markdown) and its view layout (blueprint)."""

from __future__ import annotations

import json
from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np

from dep_arm.drivers import rotation_steps
from dep_arm.recording.style import SEARCH_STEP, STEP, TRAIL_STEPS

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
        headline = (f"**{result.task}: solved** by candidate {result.search_steps} of "
                    f"{result.candidates_tried} tried, at DEP step {result.hit_step}.")
    else:
        headline = (f"**{result.task}: not solved** in {result.candidates_tried} candidates; best was "
                    f"candidate {result.best_candidate} (error {result.rollout.best:.4g}), shown here.")
    params = summary.pop("params")
    rows = [f"| {key} | {_cell(value)} |" for key, value in summary.items()]
    rows += [f"| params.{key} | {_cell(value)} |" for key, value in params.items()]
    rows.append(f"| joint_names | {_cell(joint_names)} |")
    rows += [f"| version: {name} | {value} |" for name, value in versions.items()]
    full = json.dumps({**result.to_json(), "joint_names": joint_names, "versions": versions}, indent=2,
                      ensure_ascii=False)
    text = "\n".join([
        f"# dep_arm {result.task} search",
        "",
        headline,
        "",
        f"Timelines: `{STEP}` is the DEP step of the shown rollout (arm, paths, C, Ĉ, error, joint "
        f"angles); `{SEARCH_STEP}` is the 1-based candidate index in grid order (search progress: "
        f"select that timeline to see it plotted).",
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


def build_blueprint(result: SearchResult, joint_names: Sequence[str],
                    candidates: Sequence[CandidatePath] | None = None) -> rrb.Blueprint:
    """The default layout: arm, top-down path and DEP space on the left; time series on the right."""
    import rerun.blueprint as rrb

    ee = result.rollout.ee
    points = np.vstack([ee, result.start[None], result.target[None], np.zeros((1, 3))])
    if result.task == "circle":
        points = np.vstack([points, result.target + result.radius * np.eye(3), result.target - result.radius * np.eye(3)])
    low, high = points.min(axis=0), points.max(axis=0)
    centre = (low + high) / 2
    centre[2] = 0.0 if abs(centre[2]) < 1e-9 else centre[2]
    extent = float(np.max((high - low)[:2])) * 1.15 + 0.1
    oblique = centre + extent * np.array([-0.15, -0.55, 0.62])
    world_contents = ["+ /world/**", "- /world/ee/trail", "+ /search/candidates/ee/**"]
    # The arm view shows the last steps before the cursor (for a circle: the rotation the task
    # judges); the top-down view the whole path.
    trail = rotation_steps(result.omega) if result.task == "circle" else TRAIL_STEPS
    dep_contents = ["+ /dep/x/**", "+ /dep/bounds", "+ /search/candidates/dep/**"]

    arm = rrb.Spatial3DView(
        name=f"arm, end-effector trail of {trail} steps", origin="/world",
        contents=["+ /world/**", "- /world/ee/path"],
        overrides={"/world/ee/trail": rrb.VisibleTimeRanges([rrb.VisibleTimeRange(
            STEP, start=rrb.TimeRangeBoundary.cursor_relative(seq=-trail),
            end=rrb.TimeRangeBoundary.cursor_relative())])},
        eye_controls=rrb.EyeControls3D(position=tuple(float(c) for c in oblique),
                                       look_target=tuple(float(c) for c in centre), eye_up=(0.0, 0.0, 1.0)),
    )
    top = rrb.Spatial3DView(name="path, top-down (x right, y up)", origin="/world", contents=world_contents,
                            eye_controls=_top_down(centre, extent))
    dep = rrb.Spatial3DView(name="DEP space (x1 right, x2 up)", origin="/dep", contents=dep_contents,
                            eye_controls=_top_down(np.zeros(3), 2.3))
    error_name = "task error: MSE over last rotation [m²]" if result.task == "circle" else "task error: distance to target [m]"
    legend = rrb.PlotLegend(rrb.Corner2D.RightTop)
    # Whole rollout on the x axis: a following time panel would otherwise show only its tail.
    whole = _time_axis(0, len(ee) - 1)
    series = rrb.Vertical(
        rrb.Tabs(rrb.TimeSeriesView(name="C entries", origin="/dep/C", plot_legend=legend, axis_x=whole),
                 rrb.TimeSeriesView(name="Ĉ entries", origin="/dep/C_hat", plot_legend=legend, axis_x=whole)),
        rrb.TimeSeriesView(name=error_name, origin="/task", plot_legend=rrb.PlotLegend(visible=False), axis_x=whole),
        rrb.TimeSeriesView(name="joint angles, wrapped to (-π, π] [rad]", origin="/joints", plot_legend=legend,
                           axis_x=whole),
        rrb.Tabs(rrb.BarChartView(name="search progress", origin="/search/bars",
                                  plot_legend=rrb.PlotLegend(visible=False)),
                 rrb.TimeSeriesView(name="search (search_step)",
                                    contents=["+ /search/best_error", "+ /search/found", "+ /search/tolerance"],
                                    axis_x=_time_axis(1, max(result.candidates_tried, 1))),
                 rrb.TextDocumentView(name="description", origin="/description"),
                 active_tab=0),
    )
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Vertical(arm, rrb.Horizontal(top, dep), row_shares=[3, 2]),
            series,
            column_shares=[3, 2],
        ),
        # Collapsed time panel, following the data: a file opens at its last step (the hit).
        rrb.TimePanel(timeline=STEP, state="collapsed", play_state="following"),
        rrb.BlueprintPanel(state="hidden"),
        rrb.SelectionPanel(state="hidden"),
    )


