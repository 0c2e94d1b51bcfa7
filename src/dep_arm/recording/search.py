"""The recording of one search: the arm over the solution rollout, DEP space, C and Ĉ, the search."""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from dep_arm.errors import RecordingError
from dep_arm.recording.blueprint import build_blueprint, description
from dep_arm.recording.files import prepare_path, write_recording
from dep_arm.recording.style import (
    _BAND, _BOUNDS, _CANDIDATE, _CANDIDATE_HIT, _CURRENT, _DEP_PATH, _HIT, _PALETTE, _PATH, _SEARCH, _START,
    _TARGET, SEARCH_STEP, SERIES_AGGREGATION, STEP,
)

if TYPE_CHECKING:
    from dep_arm.search.result import CandidatePath, SearchResult

def record_search(
    result: SearchResult,
    path: Path | str,
    joint_names: Sequence[str],
    candidates: Sequence[CandidatePath] | None = None,
    package_dirs: Sequence[Path | str] | None = None,
) -> Path:
    """Write one ``.rrd`` recording of ``result`` to ``path`` and return the absolute path.

    Args:
        result: a finished search; its rollout is the one animated.
        path: where to write (``.rrd``); an existing file is replaced once the new one is complete.
        joint_names: the URDF's actuated joints in the order of ``result.rollout.joint_angles``'
            columns (``Arm.joint_names``).
        candidates: optional subsampled paths of tried candidates, drawn as thin strips.
        package_dirs: folders that hold the packages of ``package://`` mesh URIs in the URDF.

    Raises:
        RecordingError: the path cannot be written, the URDF cannot be read by rerun, or
            ``joint_names`` does not match the URDF and the rollout.
    """

    path = prepare_path(path)
    rollout = result.rollout
    joint_names = list(joint_names)
    n_joints = rollout.joint_angles.shape[1]
    if len(joint_names) != n_joints:
        raise RecordingError(f"joint_names has {len(joint_names)} names ({', '.join(joint_names)}) but the "
                             f"rollout drives {n_joints} joints; pass the arm's actuated joints in order")
    urdf = Path(result.urdf)
    if not urdf.is_file():
        raise RecordingError(f"cannot record the arm: URDF {str(urdf)!r} does not exist")

    return write_recording(path, build_blueprint(result, joint_names, candidates),
                           lambda rec: _log_recording(rec, result, joint_names, candidates or [], package_dirs))


@contextmanager
def _ros_package_path(package_dirs: Sequence[Path | str] | None):
    # rerun resolves package:// URIs through ROS_PACKAGE_PATH only; set it for the load, then restore.
    if not package_dirs:
        yield
        return
    old = os.environ.get("ROS_PACKAGE_PATH")
    dirs = [str(Path(d).absolute()) for d in package_dirs]
    os.environ["ROS_PACKAGE_PATH"] = os.pathsep.join(dirs + ([old] if old else []))
    try:
        yield
    finally:
        if old is None:
            os.environ.pop("ROS_PACKAGE_PATH", None)
        else:
            os.environ["ROS_PACKAGE_PATH"] = old


def _log_recording(rec, result: SearchResult, joint_names: list[str],
                   candidates: Sequence[CandidatePath], package_dirs) -> None:
    rec.log("description", description(result, joint_names), static=True)
    _log_arm(rec, result, joint_names, package_dirs)
    _log_world(rec, result)
    _log_dep(rec, result)
    _log_series(rec, result, joint_names)
    _log_search(rec, result)
    _log_candidates(rec, candidates)


def _steps(count: int, start: int = 0):
    import rerun as rr

    return [rr.TimeColumn(STEP, sequence=np.arange(start, start + count, dtype=np.int64))]


def _log_arm(rec, result: SearchResult, joint_names: list[str], package_dirs) -> None:
    import rerun as rr

    with _ros_package_path(package_dirs):
        try:
            tree = rr.urdf.UrdfTree.from_file_path(result.urdf, "world",
                                                   static_transform_entity_path="world/tf/urdf_static")
            tree.log_urdf_to_recording(rec)
        except Exception as e:  # rerun raises plain exceptions for unreadable URDFs
            raise RecordingError(f"rerun cannot load the URDF {result.urdf!r}: {e}") from e
    # The URDF lives in named frames (link names); our entities in implicit ones (tf#/<path>).
    rec.log("world/tf/root", rr.Transform3D(parent_frame="tf#/world", child_frame=tree.root_link().name),
            static=True)
    angles = result.rollout.joint_angles
    actuated = [j.name for j in tree.joints() if j.joint_type != "fixed"]
    for column, name in enumerate(joint_names):
        joint = tree.get_joint_by_name(name)
        if joint is None or joint.joint_type == "fixed":
            raise RecordingError(f"joint {name!r} is not an actuated joint of {result.urdf!r}; "
                                 f"its actuated joints are: {', '.join(actuated)}")
        rec.send_columns(f"world/tf/{name}", indexes=_steps(len(angles)),
                         columns=joint.compute_transform_columns(angles[:, column].tolist(), clamp=False))


def _ring(centre: np.ndarray, axis: np.ndarray, radius: float, segments: int = 128) -> np.ndarray:
    """Points of a closed circle of ``radius`` about ``axis`` through ``centre``, (segments + 1, 3)."""
    axis = np.asarray(axis, dtype=float) / np.linalg.norm(axis)
    helper = np.array([1.0, 0.0, 0.0]) if abs(axis[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    u = np.cross(axis, helper)
    u /= np.linalg.norm(u)
    v = np.cross(axis, u)
    phi = np.linspace(0.0, 2 * math.pi, segments + 1)
    return centre + radius * (np.outer(np.cos(phi), u) + np.outer(np.sin(phi), v))


def _ui(points: float):
    import rerun as rr

    return rr.components.Radius.ui_points(points)


def _log_world(rec, result: SearchResult) -> None:
    import rerun as rr

    ee = result.rollout.ee
    rec.log("world/ee/path", _gradient_strips(ee, _PATH), static=True)
    rec.log("world/ee/point", rr.Points3D.from_fields(radii=_ui(7.0), colors=[_CURRENT]), static=True)
    rec.send_columns("world/ee/point", indexes=_steps(len(ee)), columns=rr.Points3D.columns(positions=ee))
    if len(ee) > 1:
        # One segment per step; the arm view shows those of a window before the cursor, a trail.
        rec.log("world/ee/trail", rr.LineStrips3D.from_fields(radii=_ui(1.5), colors=[_PATH]), static=True)
        rec.send_columns("world/ee/trail", indexes=_steps(len(ee) - 1, start=1),
                         columns=rr.LineStrips3D.columns(strips=np.stack([ee[:-1], ee[1:]], axis=1)))
    rec.log("world/start", rr.Points3D([result.start], radii=_ui(6.0), colors=[_START], labels=["start"]),
            static=True)
    if result.hit_step is not None:
        rec.log("world/ee/hit", rr.Points3D([ee[result.hit_step]], radii=_ui(5.0), colors=[_HIT]), static=True)
    if result.task == "circle":
        axis = np.asarray(result.axis, dtype=float)
        axis = axis / np.linalg.norm(axis)
        centre = result.target + ((result.start - result.target) @ axis) * axis
        rec.log("world/circle", rr.LineStrips3D([_ring(centre, axis, result.radius)], radii=_ui(2.0),
                                                colors=[_TARGET], labels=[f"r = {result.radius:g} m"]),
                static=True)
        band = math.sqrt(result.tolerance)
        rings = [_ring(centre, axis, result.radius + band)]
        if result.radius > band:
            rings.append(_ring(centre, axis, result.radius - band))
        rec.log("world/circle/band", rr.LineStrips3D(rings, radii=_ui(1.0), colors=[_BAND]), static=True)
    else:
        rec.log("world/target", rr.Points3D([result.target], radii=_ui(6.0), colors=[_TARGET],
                                            labels=["target"]), static=True)
        rec.log("world/target/tolerance", rr.LineStrips3D([_ring(result.target, [0, 0, 1], result.tolerance)],
                                                          radii=_ui(1.5), colors=[_TARGET]), static=True)


def _gradient_strips(points: np.ndarray, color, radius: float = 1.0):
    """A path as one segment per step, dark at the start and ``color`` at the end: the direction
    of time stays readable where a rollout crosses itself many times."""
    import rerun as rr

    if len(points) < 2:
        return rr.LineStrips3D([points], radii=_ui(radius), colors=[color])
    segments = np.stack([points[:-1], points[1:]], axis=1)
    fade = np.linspace(0.25, 1.0, len(segments))[:, None]
    colors = np.round(fade * np.asarray(color, dtype=float)).astype(np.uint8)
    return rr.LineStrips3D(segments, radii=_ui(radius), colors=colors)


def _plane(x: np.ndarray) -> np.ndarray:
    """The first two DEP components as points (x1, x2, 0) of the DEP view, (m, 3)."""
    out = np.zeros((len(x), 3))
    out[:, : min(2, x.shape[1])] = x[:, :2]
    return out


def _log_dep(rec, result: SearchResult) -> None:
    import rerun as rr

    x = _plane(result.rollout.x)
    square = np.array([[-1, -1, 0], [1, -1, 0], [1, 1, 0], [-1, 1, 0], [-1, -1, 0]], dtype=float)
    rec.log("dep/bounds", rr.LineStrips3D([square], radii=_ui(1.0), colors=[_BOUNDS]), static=True)
    rec.log("dep/x/path", _gradient_strips(x, _DEP_PATH), static=True)
    rec.log("dep/x/start", rr.Points3D(_plane(result.x0[None, :]), radii=_ui(6.0), colors=[_START],
                                       labels=["x0"]), static=True)
    rec.log("dep/x/point", rr.Points3D.from_fields(radii=_ui(7.0), colors=[_CURRENT]), static=True)
    rec.send_columns("dep/x/point", indexes=_steps(len(x)), columns=rr.Points3D.columns(positions=x))


def _entry_name(i: int, j: int, n: int) -> str:
    return f"{i}{j}" if n <= 10 else f"{i}_{j}"


def _scalar_series(rec, entity: str, values: np.ndarray, steps: np.ndarray, *, name: str,
                   color, timeline: str = STEP, points: bool = False, size: float = 3.0) -> None:
    import rerun as rr

    keep = np.isfinite(values)
    # MinMax: when a plot shows more steps than pixels, rerun's default (Average) draws a rollout that
    # swings ±2.7 rad every step as a flat line near 0; MinMax draws the band it really covers.
    style = (rr.SeriesPoints(names=[name], colors=[color], marker_sizes=[size]) if points
             else rr.SeriesLines(names=[name], colors=[color], widths=[1.5], aggregation_policy=SERIES_AGGREGATION))
    rec.log(entity, style, static=True)
    if keep.any():
        rec.send_columns(entity, indexes=[rr.TimeColumn(timeline, sequence=steps[keep].astype(np.int64))],
                         columns=rr.Scalars.columns(scalars=values[keep]))


def _log_series(rec, result: SearchResult, joint_names: list[str]) -> None:
    rollout = result.rollout
    steps = np.arange(len(rollout.x))
    n = rollout.C.shape[1]
    for symbol, entity, matrices in (("C", "C", rollout.C), ("Ĉ", "C_hat", rollout.C_hat)):
        for i in range(n):
            for j in range(n):
                _scalar_series(rec, f"dep/{entity}/{_entry_name(i, j, n)}", matrices[:, i, j], steps,
                               name=f"{symbol}[{i},{j}]", color=_PALETTE[(i * n + j) % len(_PALETTE)])
    label = "MSE over last rotation [m²]" if result.task == "circle" else "distance to target [m]"
    _scalar_series(rec, "task/error", rollout.error, steps, name=label, color=_PATH)
    _scalar_series(rec, "task/tolerance", np.full(2, result.tolerance), np.array([0, steps[-1]]),
                   name="tolerance ε", color=_TARGET)
    # Wrapped for reading: the circle driver's joint 1 grows without bound (θ1 = θ1(0) + ω t).
    wrapped = np.angle(np.exp(1j * rollout.joint_angles))
    for column, name in enumerate(joint_names):
        _scalar_series(rec, f"joints/{name}", wrapped[:, column], steps, name=f"{name} [rad]",
                       color=_PALETTE[column % len(_PALETTE)])


def _log_search(rec, result: SearchResult) -> None:
    best = np.asarray(result.candidate_best, dtype=float)
    index = np.arange(1, len(best) + 1)
    _scalar_series(rec, "search/best_error", best, index, name="best error per candidate", color=_SEARCH,
                   timeline=SEARCH_STEP, points=True, size=2.0)
    _scalar_series(rec, "search/tolerance", np.full(2, result.tolerance), np.array([1, max(len(best), 1)]),
                   name="tolerance ε", color=_TARGET, timeline=SEARCH_STEP)
    found = result.found and result.search_steps is not None and result.search_steps <= len(best)
    if found:
        k = result.search_steps
        _scalar_series(rec, "search/found", best[k - 1: k], np.array([k]), name=f"solution (candidate {k})",
                       color=_CURRENT, timeline=SEARCH_STEP, points=True, size=8.0)
    # Time series views plot against the time panel's timeline only (rerun#6828), so the same data
    # also goes in a static bar chart, visible whatever the timeline.
    import rerun as rr

    centres, values, widths = _bars(best)
    if len(values):
        rec.log("search/bars/best_error", rr.BarChart(values, abscissa=centres, widths=widths, color=_SEARCH),
                static=True)


#: Most bars in the search bar chart; longer searches show the minimum over equal bins.
MAX_BARS = 10_000


def _bars(best: np.ndarray, limit: int = MAX_BARS) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(centre index (1-based), value, width) of the bars for ``best``; non-finite values dropped."""
    width = max(1, math.ceil(len(best) / limit))
    starts = np.arange(0, len(best), width)
    masked = np.where(np.isfinite(best), best, np.inf)
    values = np.minimum.reduceat(masked, starts) if len(best) else masked
    centres = starts + 1 + (np.minimum(starts + width, len(best)) - starts - 1) / 2
    keep = np.isfinite(values)
    return centres[keep].astype(float), values[keep], np.full(int(keep.sum()), float(width), dtype=np.float32)


def _log_candidates(rec, candidates: Sequence[CandidatePath]) -> None:
    import rerun as rr

    for c in candidates:
        color = _CANDIDATE_HIT if c.hit else _CANDIDATE
        label = f"candidate {c.index}" + (" (hit)" if c.hit else "")
        rec.log(f"search/candidates/dep/{c.index}", rr.LineStrips3D([_plane(c.x)], radii=_ui(0.75), colors=[color],
                                                                  labels=[label], show_labels=False), static=True)
        rec.log(f"search/candidates/ee/{c.index}", rr.LineStrips3D([c.ee], radii=_ui(0.75), colors=[color],
                                                                 labels=[label], show_labels=False), static=True)


