"""What a search recording shows on open: its description (Markdown) and its view layout (blueprint)."""

from __future__ import annotations

import json
import math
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


#: Vertical field of view of the viewer's 3D camera [rad] (~55°), and the narrowest width / height
#: of the panels a top-down view sits in with the default layouts in a 1600 × 900 window.
_FOV_Y = math.radians(55.0)
_MIN_ASPECT = 1.2


def _top_down(centre: np.ndarray, extent: float, width: float | None = None):
    """A camera straight above ``centre`` that holds a ``width`` × ``extent`` rectangle (x × y) [m]
    with a 10 % margin in a panel at least _MIN_ASPECT times as wide as high."""
    import rerun.blueprint as rrb

    width = extent if width is None else width
    seen = max(extent, width / _MIN_ASPECT, 1e-3) * 1.1
    height = seen / (2 * math.tan(_FOV_Y / 2))
    return rrb.EyeControls3D(position=(float(centre[0]), float(centre[1]), float(centre[2] + height)),
                             look_target=tuple(float(c) for c in centre), eye_up=(0.0, 1.0, 0.0))


def _time_axis(first: int, last: int):
    import rerun.blueprint as rrb

    return rrb.TimeAxis(view_range=rrb.TimeRange(start=rrb.TimeRangeBoundary.absolute(seq=first),
                                                 end=rrb.TimeRangeBoundary.absolute(seq=max(last, first + 1))))


def _range(values: np.ndarray, pad: float = 0.05) -> tuple[float, float]:
    """A y range that holds every finite value with a margin and shows at least two labelled ticks."""
    from dep_arm.recording.readable import readable_range

    return readable_range(values, pad=pad)


def _hidden_legend():
    """No legend: it covers the first seconds of a plot; the view's title names the colours and
    hovering a line names it."""
    import rerun.blueprint as rrb

    return rrb.PlotLegend(visible=False)


def _matrix_views(name: str, entity: str, values: np.ndarray, legend, whole):
    """C or Ĉ entries in one plot, its title naming each entry's colour (no legend over the data)."""
    import rerun.blueprint as rrb

    from dep_arm.recording.readable import colour_key
    from dep_arm.recording.style import entry_name

    n = values.shape[1]
    key = colour_key([entry_name(i, j, n) for i in range(n) for j in range(n)])
    return rrb.TimeSeriesView(name=f"{name}: {key}", origin=f"/dep/{entity}", plot_legend=_hidden_legend(),
                              axis_x=whole, axis_y=rrb.ScalarAxis(range=_range(values)))


def fan_key_positions(result: SearchResult, ee: np.ndarray) -> np.ndarray:
    """Where the fan's key (two labelled dots) goes, (2, 3) [m]: right of everything the top-down
    view shows, at its top, clear of the target's label."""
    points = np.vstack([np.asarray(ee, dtype=float).reshape(-1, 3), result.rollout.ee, result.start[None],
                        result.target[None], np.zeros((1, 3))])
    points = points[np.all(np.isfinite(points), axis=1)]
    low, high = points.min(axis=0), points.max(axis=0)
    gap = 0.08 * max(float(np.max(high - low)), 0.2)
    return np.array([[high[0] + 2 * gap, high[1], low[2]], [high[0] + 2 * gap, high[1] - 1.6 * gap, low[2]]])


def label_offset(point: np.ndarray, length: float = 0.2, up: float = 0.08) -> np.ndarray:
    """Where a label of ``point`` goes, relative to it, (3,) [m]: ``length`` outwards from the base
    in the x-y plane (straight up +y for a point over the base), and ``up`` along +y and 1.5 ``up``
    along +z: rerun draws a label's text under its point, so the text clears the arm's last link
    from above (top-down) and from the oblique arm view."""
    xy = np.asarray(point, dtype=float)[:2]
    size = float(np.linalg.norm(xy))
    direction = xy / size if size > 1e-6 else np.array([0.0, 1.0])
    return np.array([direction[0] * length, direction[1] * length + up, 1.5 * up])


def shown_points(result: SearchResult, candidates: Sequence[CandidatePath] | None = None, fan=None) -> np.ndarray:
    """Every point the top-down view must hold, (k, 3) [m]: the shown path, start, target (and
    circle), the arm's base, candidates' paths and the perturbed rollouts' paths."""
    end = focus_end(result) + 1
    parts = [result.rollout.ee[:end], result.start[None], result.target[None], np.zeros((1, 3))]
    if result.kind != "circle":  # the target's label, outwards of it
        parts.append((result.target + label_offset(result.target))[None])
    if result.kind == "circle":
        ring = result.task.radius * np.eye(3)
        parts += [result.target + ring, result.target - ring]
    parts += [np.asarray(c.ee, dtype=float) for c in candidates or []]
    if fan is not None:
        parts += [np.asarray(fan[1], dtype=float).reshape(-1, 3), fan_key_positions(result, fan[1])]
    points = np.vstack(parts)
    return points[np.all(np.isfinite(points), axis=1)]


def plot_key(result: SearchResult, joint_names: Sequence[str]) -> str:
    """The headline's line naming the plots' colours (the plots have no legend over their data)."""
    from dep_arm.recording.readable import colour_key
    from dep_arm.recording.style import entry_name

    n = result.rollout.C.shape[1]
    entries = colour_key([entry_name(i, j, n) for i in range(n) for j in range(n)])
    return f"Colours: joints {colour_key(list(joint_names))}; C, Ĉ entries {entries}."


def focus_end(result: SearchResult) -> int:
    from dep_arm.recording.focus import focus_of

    return focus_of(result).end


def build_blueprint(result: SearchResult, joint_names: Sequence[str],
                    candidates: Sequence[CandidatePath] | None = None, fan=None) -> rrb.Blueprint:
    """The default layout: arm, top-down path and DEP space on the left; the result headline, the
    task error (whole and near ε), joints, C and Ĉ side by side and the search chart on the right.
    No plot has a legend (it covered the first fifth of the data): titles name the colours."""
    import rerun.blueprint as rrb

    from dep_arm.recording.chart import chart_bounds
    from dep_arm.recording.focus import focus_of
    from dep_arm.recording.readable import colour_key, scale_geometry

    focus = focus_of(result)
    end = focus.end + 1
    ee = result.rollout.ee[:end]
    points = shown_points(result, candidates, fan)
    low, high = points.min(axis=0), points.max(axis=0)
    centre = (low + high) / 2
    centre[2] = 0.0 if abs(centre[2]) < 1e-9 else centre[2]
    spans = high - low
    extent = float(np.max(spans[:2])) * 1.15 + 0.1
    oblique = centre + extent * np.array([-0.15, -0.55, 0.62])
    # The arm view shows the last steps before the cursor (for a circle: the rotation the task
    # judges); the top-down view the whole path, with a metre scale.
    trail = result.task.rotation_steps if result.kind == "circle" else TRAIL_STEPS
    world_contents = ["+ /world/**", "- /world/ee/trail", "+ /search/candidates/ee/**"]
    dep_contents = ["+ /dep/x/**", "+ /dep/bounds", "+ /dep/scale/**", "+ /search/candidates/dep/**"]
    unit = result.task.unit
    if result.kind == "circle":
        arm_name = (f"arm, trail of one rotation ({trail} steps); band r ± √ε: the task judges the mean "
                    "over a rotation, so the tip may leave it")
    else:
        arm_name = f"arm, end-effector trail of {trail} steps; target with its ε = {result.tolerance:g} m ring"
    arm = rrb.Spatial3DView(
        name=arm_name, origin="/world",
        contents=["+ /world/**", "- /world/ee/path", "- /world/scale/**"],
        overrides={"/world/ee/trail": rrb.VisibleTimeRanges([rrb.VisibleTimeRange(
            STEP, start=rrb.TimeRangeBoundary.cursor_relative(seq=-trail),
            end=rrb.TimeRangeBoundary.cursor_relative())])},
        eye_controls=rrb.EyeControls3D(position=tuple(float(c) for c in oblique),
                                       look_target=tuple(float(c) for c in centre), eye_up=(0.0, 0.0, 1.0)),
    )
    path_name = "path, top-down (x right, y up) [m]"
    if candidates:
        path_name = "path [m]; dots: candidates' closest points (yellow = close)"
    elif fan is not None:
        path_name = "path [m]; perturbed rollouts: cyan succeed, red fail"
    elif not result.found:
        path_name = f"path top-down [m], up to the best approach (step {focus.step})"
    # The metre scale's labels sit left of and below the data: the view holds both.
    labels = scale_geometry(low, high)["labels"]
    seen_low, seen_high = np.minimum(low[:2], labels.min(axis=0)), np.maximum(high[:2], labels.max(axis=0))
    seen_centre = np.array([*(seen_low + seen_high) / 2, centre[2]])
    top = rrb.Spatial3DView(name=path_name, origin="/world", contents=world_contents,
                            eye_controls=_top_down(seen_centre, float(seen_high[1] - seen_low[1]) * 1.08,
                                                   float(seen_high[0] - seen_low[0]) * 1.08),
                            line_grid=rrb.LineGrid3D(visible=False))
    dep = rrb.Spatial3DView(name="DEP space (x1 right, x2 up)", origin="/dep", contents=dep_contents,
                            eye_controls=_top_down(np.array([-0.08, -0.08, 0.0]), 2.45),
                            line_grid=rrb.LineGrid3D(visible=False))
    what = "MSE over a rotation" if result.kind == "circle" else "distance to target"
    hidden = _hidden_legend()
    # A margin past the last step: the hit (or best approach) marker at the right end stays in view.
    whole = _time_axis(0, len(ee) - 1 + max(1, (len(ee) - 1) // 30))
    # The whole error range hides ε (0.01 m of 1 m reads as 0): a second plot zoomed to ε shows the crossing.
    near = max(4 * result.tolerance, 3 * focus.error) if np.isfinite(focus.error) else 4 * result.tolerance
    marker = "dot: hit" if focus.kind == "hit" else "dot: best approach"
    error_views = rrb.Horizontal(
        rrb.TimeSeriesView(name=f"{what} [{unit}] green, ε magenta", origin="/task",
                           plot_legend=hidden, axis_x=whole,
                           axis_y=rrb.ScalarAxis(range=_range(np.append(result.rollout.error[:end], 0.0)))),
        rrb.TimeSeriesView(name=f"near ε: 0 … {near:.3g} {unit}; {marker}", origin="/task", plot_legend=hidden,
                           axis_x=whole, axis_y=rrb.ScalarAxis(range=(-0.04 * near, near), zoom_lock=True)),
    )
    lo, hi = chart_bounds()
    search_chart = rrb.Spatial2DView(
        name=f"search: best error of each of {result.candidates_tried} candidates (log scale)",
        origin="/search/chart", visual_bounds=rrb.VisualBounds2D(x_range=lo, y_range=hi))
    matrices = rrb.Horizontal(
        rrb.TimeSeriesView(name=f"joints [rad]: {colour_key(list(joint_names))}", origin="/joints",
                           plot_legend=hidden, axis_x=whole, axis_y=rrb.ScalarAxis(range=(-3.3, 3.3))),
        _matrix_views("C", "C", result.rollout.C[:end], hidden, whole),
        _matrix_views("Ĉ", "C_hat", result.rollout.C_hat[:end], hidden, whole))
    series = rrb.Vertical(
        rrb.TextDocumentView(name="result", origin="/headline"),
        error_views,
        # Joints, C and Ĉ side by side, none in a hidden tab; each plot keeps the height its ticks need.
        matrices,
        rrb.Tabs(search_chart, rrb.TextLogView(name="events", origin="/events"),
                 rrb.TextDocumentView(name="description", origin="/description"), active_tab=0),
        row_shares=[1.8, 2.1, 2.2, 1.9],
    )
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Vertical(arm, rrb.Horizontal(top, dep), row_shares=[3, 2.2]),
            series,
            column_shares=[1, 1],
        ),
        # Collapsed time panel, following the data: a file opens at its last step, the hit (or the
        # best approach, where a not-found recording ends).
        rrb.TimePanel(timeline=STEP, state="collapsed", play_state="following"),
        rrb.BlueprintPanel(state="hidden"),
        rrb.SelectionPanel(state="hidden"),
    )
