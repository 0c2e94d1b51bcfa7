"""Rerun recordings of a search: the arm over the solution rollout, DEP space, C and Ĉ, the search.

One ``.rrd`` file per search, written by :func:`record_search`. Everything over time is sent as
columns (``send_columns``), never one ``log`` call per step: 20,000 steps take ~0.1 s that way and
~10 s step by step. The file is written under a temporary name in the target folder and renamed
into place only once the stream is flushed, closed and its footer reads back, so a failed run
never leaves a half-written file under the final name.

Entity tree (timelines: ``step`` = DEP step of the solution rollout, ``search_step`` = 1-based
grid position of a candidate)::

    world/<robot>/…            the URDF's geometry (rerun's URDF loader, named frames)
    world/tf/urdf_static       the URDF's joint origins (static)
    world/tf/root              bridge: implicit frame tf#/world → the URDF's root link (static)
    world/tf/<joint>           each actuated joint's transform over `step`
    world/ee/path              end-effector path of the solution (static line strip) [m]
    world/ee/point             end effector over `step` [m]
    world/ee/hit               end effector at the hit step (static), when there is one
    world/start                start position [m]
    world/target, …/tolerance  reach: the target and a ring of radius ε [m]
    world/circle, …/band       circle: the requested circle and the r ± √ε band [m]
    dep/x/path, dep/x/point    DEP-space path (x1, x2) (static) and the current point over `step`
    dep/x/start, dep/bounds    x0, and the square [-1, 1]² tanh lives in
    dep/C/<ij>, dep/C_hat/<ij> C^t and Ĉ^t entries over `step`
    task/error, task/tolerance the task error over `step` (non-finite values skipped)
    joints/<joint>             joint angles over `step`, wrapped to (-π, π] [rad]
    search/best_error          each tried candidate's best error over `search_step`
    search/found               the solution's best error at its `search_step`, when found
    search/tolerance           ε over `search_step`
    search/candidates/dep/<k>  with candidates: candidate k's DEP path (static)
    meta/complete              logged last (static): the file is complete
    search/candidates/ee/<k>   with candidates: candidate k's end-effector path (static)
    description                Markdown: every parameter of the search and the versions

Rerun's entity filters have no wildcard inside a path, so each candidate's two strips sit under
``dep/`` and ``ee/`` subtrees that the DEP and path views can include whole.
"""

from __future__ import annotations

import json
import math
import os
import uuid
from collections.abc import Sequence
from contextlib import contextmanager, suppress
from dataclasses import dataclass
from datetime import datetime, timezone
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from dep_arm._files import disk_nearly_full, nearest_existing, temporary_beside, writable_folder
from dep_arm.errors import ParameterError, RecordingError, RecordingWriteError, describe_os_error

if TYPE_CHECKING:
    import rerun.blueprint as rrb

    from dep_arm.search.search import SearchResult

APPLICATION_ID = "dep_arm"
STEP = "step"
SEARCH_STEP = "search_step"
SUFFIX = ".rrd"
#: Logged last into every recording (static); a file without it is truncated or still being written,
#: and :func:`read_summary` (so ``dep-arm view``) refuses it.
COMPLETE_ENTITY = "/meta/complete"
COMPLETE_TEXT = "This recording was written completely by dep_arm."
#: Longest wait for rerun to write out a recording [s] (its flush never returns after its writer died).
FLUSH_TIMEOUT_S = 120.0
FLUSH_SLICE_S = 0.5
#: How every line series is aggregated when zoomed out (see _scalar_series).
SERIES_AGGREGATION = "MinMax"

# Colours (sRGB). Rerun ignores alpha on lines, so "faint" is a darker colour on the dark background.
_PATH = (60, 190, 150)
_CURRENT = (255, 205, 40)
_START = (200, 200, 200)
_TARGET = (230, 60, 230)
_BAND = (100, 45, 100)
_HIT = (90, 230, 90)
_DEP_PATH = (100, 150, 255)
_BOUNDS = (90, 90, 90)
_CANDIDATE = (70, 70, 80)
_CANDIDATE_HIT = (60, 140, 60)
_SEARCH = (70, 170, 70)
_PALETTE = [(31, 119, 180), (255, 127, 14), (44, 160, 44), (214, 39, 40), (148, 103, 189),
            (140, 86, 75), (227, 119, 194), (127, 127, 127), (188, 189, 34), (23, 190, 207)]


@dataclass(frozen=True)
class CandidatePath:
    """One tried candidate's rollout, subsampled for the recording.

    Attributes:
        index: 1-based grid position of the candidate (the search's ``search_step``).
        x: DEP-space path x^{t+1} at the kept steps, shape (m, n).
        ee: end-effector positions at the kept steps, shape (m, 3) [m].
        hit: whether the candidate solved the task.
    """

    index: int
    x: np.ndarray
    ee: np.ndarray
    hit: bool = False

    def __post_init__(self) -> None:
        if isinstance(self.index, bool) or not isinstance(self.index, (int, np.integer)) or self.index < 1:
            raise ParameterError("CandidatePath.index", self.index, "must be a 1-based grid position ≥ 1")
        x = np.asarray(self.x, dtype=float)
        ee = np.asarray(self.ee, dtype=float)
        if x.ndim != 2 or x.shape[0] < 1:
            raise ParameterError("CandidatePath.x", x.shape, "must have shape (m, n) with m ≥ 1")
        if ee.shape != (x.shape[0], 3):
            raise ParameterError("CandidatePath.ee", ee.shape, f"must have shape ({x.shape[0]}, 3) to match x")
        object.__setattr__(self, "index", int(self.index))
        object.__setattr__(self, "x", x)
        object.__setattr__(self, "ee", ee)
        object.__setattr__(self, "hit", bool(self.hit))


# --- where the file goes --------------------------------------------------------------------


def prepare_path(path: Path | str) -> Path:
    """Check, before any work, that a recording can be written at ``path``; return it absolute.

    Creates nothing: the nearest existing folder on the way must be a folder that can be written
    (missing folders are created when the recording is written). An existing file at ``path`` will
    be replaced when the recording is complete.

    Raises:
        RecordingError: the name does not end in ``.rrd``, names a folder, or its folder cannot be
            created or written.
    """
    path = Path(path).expanduser()
    if path.suffix != SUFFIX:
        raise RecordingError(f"cannot record to {str(path)!r}: a recording's name must end in "
                             f"{SUFFIX} (rerun opens files by that suffix); e.g. {path.name}{SUFFIX}")
    if path.is_dir():
        raise RecordingError(f"cannot record to {str(path)!r}: it is a folder; give a file name "
                             f"such as {str(path / ('recording' + SUFFIX))!r}")
    path = path.absolute()
    existing = nearest_existing(path.parent)
    if not existing.is_dir():
        raise RecordingError(f"cannot record to {str(path)!r}: {str(_first_non_folder(path.parent))!r} is a "
                             "file, not a folder; choose another path")
    if not writable_folder(path.parent):
        raise RecordingError(f"cannot record to {str(path)!r}: the folder {str(existing)!r} is not "
                             "writable; choose a writable location")
    return path


def default_recording_path(task: str, folder: Path | str = "recordings", now: datetime | None = None) -> Path:
    """``<folder>/<task>-<UTC time, e.g. 20261213T224501Z>.rrd``, suffixed -1, -2, … if taken.

    The folder is checked (and created) as :func:`prepare_path` does.
    """
    stamp = (now or datetime.now(timezone.utc)).astimezone(timezone.utc).strftime("%Y%m%dT%H%M%SZ")
    folder = Path(folder)
    candidate = folder / f"{task}-{stamp}{SUFFIX}"
    count = 0
    while candidate.exists():
        count += 1
        candidate = folder / f"{task}-{stamp}-{count}{SUFFIX}"
    return prepare_path(candidate)


def _first_non_folder(folder: Path) -> Path:
    for parent in [*reversed(folder.parents), folder]:
        if parent.exists() and not parent.is_dir():
            return parent
    return folder


# --- writing --------------------------------------------------------------------------------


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


def write_recording(path: Path, blueprint, log) -> Path:
    """Stream ``log(rec)`` into a temporary file beside ``path``, end it with the completion marker,
    and rename it into place only once it is complete and reads back, so a failure (a full disk, a
    signal) never leaves a half-written file at ``path`` nor the temporary one.

    Raises:
        RecordingWriteError: the environment failed while writing (e.g. no space left on device).
        RecordingError: what ``log`` raises for bad input (e.g. a URDF rerun cannot read).
    """
    import rerun as rr

    path = prepare_path(path)
    tmp = temporary_beside(path)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise RecordingWriteError(f"cannot create the folder {str(path.parent)!r} for the recording "
                                  f"({describe_os_error(e)})") from None
    rec = rr.RecordingStream(application_id=APPLICATION_ID, recording_id=str(uuid.uuid4()))
    try:
        rec.save(tmp, default_blueprint=blueprint)
        log(rec)
        rec.log(COMPLETE_ENTITY, rr.TextDocument(COMPLETE_TEXT), static=True)  # last: a truncated file lacks it
        _flush(rec, path.parent)
        rec.disconnect()
        _check_readable(tmp)
        os.replace(tmp, path)
    except BaseException as e:
        with suppress(Exception):
            rec.disconnect()
        with suppress(OSError):
            tmp.unlink(missing_ok=True)
        if isinstance(e, (OSError, RuntimeError, _Unreadable)):
            raise RecordingWriteError(f"writing the recording {str(path)!r} failed "
                                      f"({describe_os_error(e, path.parent)}); nothing was written there") from None
        raise
    return path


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
    rec.log("description", _description(result, joint_names), static=True)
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


#: Steps of end-effector trail in the arm view of a reach (a circle shows one rotation).
TRAIL_STEPS = 25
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


# --- description and layout -----------------------------------------------------------------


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


def _description(result: SearchResult, joint_names: list[str]):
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
    trail = math.ceil(2 * math.pi / result.omega) if result.task == "circle" else TRAIL_STEPS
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


# --- reading back ---------------------------------------------------------------------------


def _flush(rec, folder: Path) -> None:
    """``rec.flush()``, in slices: rerun's flush never returns once its file writer has died (a full
    disk), so between slices a full disk ends the wait at once, and FLUSH_TIMEOUT_S ends it anyway."""
    import errno
    import time

    deadline = time.monotonic() + FLUSH_TIMEOUT_S
    while True:
        try:
            rec.flush(timeout_sec=FLUSH_SLICE_S)
            return
        except Exception as error:  # rerun raises on a timed-out wait
            if disk_nearly_full(folder, below=1 << 16):
                raise OSError(errno.ENOSPC, "no space left on device") from None
            if time.monotonic() > deadline:
                raise RuntimeError(f"rerun did not finish writing within {FLUSH_TIMEOUT_S:g} s ({error})") from None


class _Unreadable(RecordingError):
    """A file just written does not read back (the writer failed under it)."""


def _check_readable(path: Path) -> None:
    """Cheap integrity check of a freshly written file: its footer (manifest) must read back."""
    from rerun.chunk import RrdReader

    try:
        RrdReader(path).store()
    except Exception as e:
        raise _Unreadable(f"the recording written to {str(path)!r} does not read back: {e}") from e


def read_summary(path: Path | str) -> dict[str, int]:
    """Rows logged per entity path of the recording at ``path`` (every chunk read).

    Raises:
        RecordingError: the file is missing or is not a complete rerun recording of this version.
    """
    import rerun as rr
    from rerun.chunk import RrdReader

    path = Path(path)
    if not path.is_file():
        raise RecordingError(f"not a valid rerun recording: {str(path)!r} does not exist"
                             + (" (it is a folder)" if path.is_dir() else ""))
    counts: dict[str, int] = {}
    try:
        reader = RrdReader(path)
        if not reader.recordings():
            raise ValueError("the file holds no recording")
        for chunk in reader.stream():
            counts[chunk.entity_path] = counts.get(chunk.entity_path, 0) + chunk.num_rows
    except Exception as e:
        raise RecordingError(f"not a valid rerun recording: {str(path)!r} ({e}); it may be truncated, "
                             f"or written by a rerun version other than {rr.__version__}, the one "
                             "dep_arm pins") from None
    if COMPLETE_ENTITY not in counts:
        raise RecordingError(f"the recording {str(path)!r} is incomplete: it lacks the marker dep_arm logs "
                             "last, so it is truncated or still being written (or was made by an older "
                             "dep_arm); record it again")
    return counts


def check_recording(path: Path | str) -> dict[str, int]:
    """:func:`read_summary`, for ``dep-arm view``: raise RecordingError unless ``path`` is readable."""
    return read_summary(path)
