"""The recording of one search: the arm over the solution rollout, DEP space, C and Ĉ, the search."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from dep_arm.errors import RecordingError
from dep_arm.recording.blueprint import build_blueprint, description, fan_key_positions, label_offset, plot_key
from dep_arm.recording.chart import chart_geometry, decades, log_chart
from dep_arm.recording.files import prepare_path, write_recording
from dep_arm.recording.focus import Focus, focus_of, headline
from dep_arm.recording.style import (
    _BAND, _BEST, _BOUNDS, _CURRENT, _DEP_PATH, _FAN_FAIL, _FAN_OK, _HIT, _PALETTE, _PATH, _SCALE, _SCALE_TEXT, _SEARCH,
    _START, _TARGET, MARKER_LIFT, SEARCH_STEP, SERIES_AGGREGATION, STEP, entry_name,
)
from dep_arm.recording.urdf import log_posed_urdf

if TYPE_CHECKING:
    from dep_arm.search.result import CandidatePath, SearchResult

def record_search(
    result: SearchResult,
    path: Path | str,
    joint_names: Sequence[str],
    candidates: Sequence[CandidatePath] | None = None,
    package_dirs: Sequence[Path | str] | None = None,
    fan=None,
) -> Path:
    """Write one ``.rrd`` recording of ``result`` to ``path`` and return the absolute path.

    Args:
        result: a finished search; its rollout is the one animated.
        path: where to write (``.rrd``); an existing file is replaced once the new one is complete.
        joint_names: the URDF's actuated joints in the order of ``result.rollout.joint_angles``'
            columns (``Arm.joint_names``).
        candidates: optional subsampled paths of tried candidates: each one's closest sample is drawn
            as a point coloured by its best error, the NEAREST_MISSES closest misses as paths.
        package_dirs: folders that hold the packages of ``package://`` mesh URIs in the URDF.
        fan: with ``--robust``, the perturbed rollouts' paths (x (K, m, n), ee (K, m, 3) [m], the
            steps of the rows (m,)), drawn around the solution's (cyan where they succeed, red where they fail) and
            moving on its timeline.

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

    return write_recording(path, build_blueprint(result, joint_names, candidates, fan=fan),
                           lambda rec: _log_recording(rec, result, joint_names, candidates or [], package_dirs, fan))


def _log_recording(rec, result: SearchResult, joint_names: list[str],
                   candidates: Sequence[CandidatePath], package_dirs, fan=None) -> None:
    focus = focus_of(result)
    shown = _Shown.of(result, focus)
    rec.log("description", description(result, joint_names), static=True)
    note = fan_note(result, *fan) if fan is not None else None
    extra = "".join(f"  \n{line}" for line in (note, plot_key(result, joint_names)) if line)
    rec.log("headline", rr_markdown(headline(result, focus) + extra), static=True)
    _log_arm(rec, result, shown, joint_names, package_dirs)
    _log_world(rec, result, shown, focus)
    _log_scales(rec, result, candidates, fan)
    _log_dep(rec, result, shown)
    _log_series(rec, result, shown, focus, joint_names)
    _log_events(rec, result, focus, note)
    _log_search(rec, result)
    _log_candidates(rec, result, candidates)
    if fan is not None:
        _log_fan(rec, result, *fan)


#: Farthest a perturbed rollout's end effector strays from the solution's, below which the fan
#: is drawn under the solution's path and cannot be seen [m].
FAN_HIDDEN_M = 1e-3


def fan_succeeds(result: SearchResult, K: int) -> np.ndarray:
    """Which of the K perturbed rollouts succeed too, (K,) bool: the robustness' hit steps (None: a
    miss); all False when the result carries none."""
    hits = (result.robustness or {}).get("hit_steps") or []
    return np.array([j < len(hits) and hits[j] is not None for j in range(K)], dtype=bool)


def fan_spread(result: SearchResult, ee: np.ndarray, steps: np.ndarray) -> float:
    """The farthest any perturbed end effector is from the solution's at the same step [m]."""
    ref = result.rollout.ee
    keep = steps < len(ref)
    if not keep.any():
        return 0.0
    return float(np.max(np.linalg.norm(ee[:, keep] - ref[steps[keep]][None], axis=2)))


def fan_note(result: SearchResult, x: np.ndarray, ee: np.ndarray, steps: np.ndarray) -> str:
    """One line on the drawn fan: how many succeed (cyan) and fail (red), and whether it is hidden
    under the solution's path (the default perturbation moves x0 by ~1e-6: the rollouts part only
    where DEP is chaotic enough)."""
    K = len(x)
    ok = int(fan_succeeds(result, K).sum())
    spread = fan_spread(result, ee, steps)
    last = int(steps[-1]) if len(steps) else 0
    line = f"Perturbed rollouts drawn: {ok} of {K} succeed (cyan), {K - ok} fail (red)."
    if spread < FAN_HIDDEN_M:
        line += (f" Up to step {last} they stay within {spread:.2g} m of the solution's path, so they lie "
                 f"under it and cannot be seen; try a larger perturbation (--perturb x0,noise --sigma 1e-3).")
    else:
        line += f" Farthest from the solution's path: {spread:.3g} m by step {last}."
    return line


def _log_fan(rec, result: SearchResult, x: np.ndarray, ee: np.ndarray, steps: np.ndarray) -> None:
    """The perturbed rollouts of ``--robust``: each one's end-effector and DEP path as a thin strip,
    cyan where that rollout succeeds too and red where it fails, and all K tips moving on the step
    timeline; how far they spread is how far the solution is true of DEP rather than of one
    rounding. A key (two labelled points) says which colour is which."""
    import rerun as rr

    K = len(x)
    ok = fan_succeeds(result, K)
    colours = np.where(ok[:, None], np.asarray(_FAN_OK), np.asarray(_FAN_FAIL)).astype(np.uint8)
    for j in range(K):
        verdict = "succeeds" if ok[j] else "fails"
        rec.log(f"world/robust/{j}", rr.LineStrips3D([ee[j]], radii=_ui(0.8), colors=[colours[j]],
                                                     labels=[f"perturbed rollout {j}: {verdict}"], show_labels=False),
                static=True)
        rec.log(f"dep/x/robust/{j}", rr.LineStrips3D([_plane(x[j])], radii=_ui(0.8), colors=[colours[j]]),
                static=True)
    rec.log("world/robust/tips", rr.Points3D.from_fields(radii=_ui(3.0)), static=True)
    rec.send_columns("world/robust/tips", indexes=[rr.TimeColumn(STEP, sequence=steps)],
                     columns=rr.Points3D.columns(positions=ee.transpose(1, 0, 2).reshape(-1, 3),
                                                 colors=np.tile(colours, (len(steps), 1))).partition(
                         lengths=np.full(len(steps), K)))
    at = fan_key_positions(result, ee)
    rec.log("world/robust/key", rr.Points3D(at, colors=[_FAN_OK, _FAN_FAIL], radii=_ui(5.0), show_labels=True,
                                            labels=[f"perturbed: succeeds ({int(ok.sum())})",
                                                    f"perturbed: fails ({int(K - ok.sum())})"]), static=True)


def rr_markdown(text: str):
    import rerun as rr

    return rr.TextDocument(text, media_type=rr.MediaType.MARKDOWN)


@dataclass(frozen=True)
class _Shown:
    """The part of the reference rollout the recording animates: steps 0 … focus.end."""

    x: np.ndarray
    C: np.ndarray
    C_hat: np.ndarray
    joint_angles: np.ndarray
    ee: np.ndarray
    error: np.ndarray

    @classmethod
    def of(cls, result: SearchResult, focus: Focus) -> _Shown:
        r, end = result.rollout, focus.end + 1
        return cls(x=r.x[:end], C=r.C[:end], C_hat=r.C_hat[:end], joint_angles=r.joint_angles[:end],
                   ee=r.ee[:end], error=np.asarray(r.error[:end], dtype=float))


def _steps(count: int, start: int = 0):
    import rerun as rr

    return [rr.TimeColumn(STEP, sequence=np.arange(start, start + count, dtype=np.int64))]


def _log_arm(rec, result: SearchResult, shown: _Shown, joint_names: list[str], package_dirs) -> None:
    log_posed_urdf(rec, result.urdf, joint_names, shown.joint_angles, _steps(len(shown.joint_angles)), package_dirs)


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


def marker_lift(result: SearchResult) -> np.ndarray:
    """How far the task's markers are drawn above the arm, (3,) [m]: for an arm in the x-y plane,
    MARKER_LIFT along +z so its links never hide the target, ε ring and hit (which sit under the
    tip); their x, y stay exact. Zero for any other arm."""
    points = np.vstack([result.rollout.ee, result.start[None], result.target[None]])
    planar = float(np.ptp(points[:, 2])) < 1e-6
    return np.array([0.0, 0.0, MARKER_LIFT if planar else 0.0])


def _lifted(rec, entity: str, lift: np.ndarray) -> None:
    import rerun as rr

    if np.any(lift):
        rec.log(entity, rr.Transform3D(translation=lift), static=True)


def _log_world(rec, result: SearchResult, shown: _Shown, focus: Focus) -> None:
    import rerun as rr

    ee = shown.ee
    lift = marker_lift(result)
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
    unit = result.task.unit
    transient = ", transient" if focus.transient else ""
    # One label, on the target (or circle): the hit and best approach sit on it and their own labels
    # would overlap; the hit is drawn a little higher and smaller, so it shows on top of the target.
    above = np.array([1.0, 1.0, 1.3]) * lift
    at = f"{focus.kind}, step {focus.step}{transient}"
    if result.hit_step is not None:
        _lifted(rec, "world/ee/hit", above)
        rec.log("world/ee/hit", rr.Points3D([ee[result.hit_step]], radii=_ui(4.0), colors=[_HIT]), static=True)
    else:
        _lifted(rec, "world/best_approach", above)
        rec.log("world/best_approach", rr.Points3D([ee[focus.step]], radii=_ui(4.0), colors=[_BEST]), static=True)
        at = f"best {focus.error:.3g} {unit}, step {focus.step}{transient}"
    if result.kind == "circle":
        axis = np.asarray(result.task.axis_dir, dtype=float)
        axis = axis / np.linalg.norm(axis)
        centre = result.target + ((result.start - result.target) @ axis) * axis
        ring = _ring(centre, axis, result.task.radius)
        _lifted(rec, "world/circle", lift)
        rec.log("world/circle", rr.LineStrips3D([ring], radii=_ui(2.0), colors=[_TARGET]), static=True)
        # A strip's label sits at its centre, on the arm's base: label a point of the ring instead.
        band = math.sqrt(result.tolerance)
        # On the ring, as far as can be from the start and the focus point, whose labels it would cover.
        away = np.min([np.linalg.norm(ring - p, axis=1) for p in (result.start, ee[focus.step])], axis=0)
        rec.log("world/circle/label", rr.Points3D([ring[int(np.argmax(away))]], radii=_ui(3.0), colors=[_TARGET],
                                                  labels=[f"r = {result.task.radius:g} m ± √ε = {band:.3g} m; {at}"]),
                static=True)
        rings = [_ring(centre, axis, result.task.radius + band)]
        if result.task.radius > band:
            rings.append(_ring(centre, axis, result.task.radius - band))
        rec.log("world/circle/band", rr.LineStrips3D(rings, radii=_ui(1.0), colors=[_BAND]), static=True)
    else:
        _lifted(rec, "world/target", lift)
        rec.log("world/target", rr.Points3D([result.target], radii=_ui(5.0), colors=[_TARGET]), static=True)
        # The label away from the arm: the links run from the base to the tip at the target, so
        # outwards from the base, with a thin line back to the target.
        away = label_offset(result.target)
        rec.log("world/target/label", rr.Points3D([result.target + away], radii=_ui(2.0), colors=[_TARGET],
                                                  labels=[f"target; {at}"], show_labels=True), static=True)
        rec.log("world/target/leader", rr.LineStrips3D([[result.target, result.target + away]], radii=_ui(0.5),
                                                       colors=[_BAND]), static=True)
        rec.log("world/target/tolerance", rr.LineStrips3D([_ring(result.target, [0, 0, 1], result.tolerance)],
                                                          radii=_ui(1.5), colors=[_TARGET]), static=True)


def _log_scales(rec, result: SearchResult, candidates, fan) -> None:
    """A light grid with labelled metre ticks under the top-down view's data, and one of DEP units
    (−1 … 1) in the DEP view: rerun's 3D views draw no axis ticks."""
    import rerun as rr

    from dep_arm.recording.blueprint import shown_points
    from dep_arm.recording.readable import scale_geometry

    points = shown_points(result, candidates, fan)
    low, high = points.min(axis=0), points.max(axis=0)
    for entity, (lo, hi), unit, z in (("world/scale", (low, high), "m", float(low[2]) - 0.005),
                                      ("dep/scale", ((-1.0, -1.0), (1.0, 1.0)), "", -0.005)):
        scale = scale_geometry(lo, hi, step=0.5 if unit == "" else None, unit=unit)
        lines = [np.column_stack([segment, np.full(2, z)]) for segment in scale["lines"]]
        rec.log(f"{entity}/grid", rr.LineStrips3D(lines, radii=_ui(0.5), colors=[_SCALE]), static=True)
        at = np.column_stack([scale["labels"], np.full(len(scale["labels"]), z)])
        rec.log(f"{entity}/ticks", rr.Points3D(at, radii=_ui(0.5), colors=[_SCALE_TEXT], labels=scale["texts"],
                                               show_labels=True), static=True)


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


def _log_dep(rec, result: SearchResult, shown: _Shown) -> None:
    import rerun as rr

    x = _plane(shown.x)
    square = np.array([[-1, -1, 0], [1, -1, 0], [1, 1, 0], [-1, 1, 0], [-1, -1, 0]], dtype=float)
    rec.log("dep/bounds", rr.LineStrips3D([square], radii=_ui(1.0), colors=[_BOUNDS]), static=True)
    rec.log("dep/x/path", _gradient_strips(x, _DEP_PATH), static=True)
    rec.log("dep/x/start", rr.Points3D(_plane(result.x0[None, :]), radii=_ui(6.0), colors=[_START],
                                       labels=["x0"]), static=True)
    rec.log("dep/x/point", rr.Points3D.from_fields(radii=_ui(7.0), colors=[_CURRENT]), static=True)
    rec.send_columns("dep/x/point", indexes=_steps(len(x)), columns=rr.Points3D.columns(positions=x))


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


def _log_series(rec, result: SearchResult, shown: _Shown, focus: Focus, joint_names: list[str]) -> None:
    steps = np.arange(len(shown.x))
    n = shown.C.shape[1]
    for symbol, entity, matrices in (("C", "C", shown.C), ("Ĉ", "C_hat", shown.C_hat)):
        for i in range(n):
            for j in range(n):
                _scalar_series(rec, f"dep/{entity}/{entry_name(i, j, n)}", matrices[:, i, j], steps,
                               name=f"{symbol}[{i},{j}]", color=_PALETTE[(i * n + j) % len(_PALETTE)])
    unit = result.task.unit
    label = "MSE over last rotation [m²]" if result.kind == "circle" else "distance to target [m]"
    _scalar_series(rec, "task/error", shown.error, steps, name=label, color=_PATH)
    _scalar_series(rec, "task/tolerance", np.full(2, result.tolerance), np.array([0, steps[-1]]),
                   name=f"tolerance ε = {result.tolerance:g} {unit}", color=_TARGET)
    _scalar_series(rec, "task/focus", np.array([focus.error]), np.array([focus.step]),
                   name=f"{focus.kind}, step {focus.step}", color=_HIT if focus.kind == "hit" else _BEST,
                   points=True, size=6.0)
    # Wrapped for reading: the circle driver's joint 1 grows without bound (θ1 = θ1(0) + ω t).
    wrapped = np.angle(np.exp(1j * shown.joint_angles))
    for column, name in enumerate(joint_names):
        _scalar_series(rec, f"joints/{name}", wrapped[:, column], steps, name=f"{name} [rad]",
                       color=_PALETTE[column % len(_PALETTE)])


def _log_events(rec, result: SearchResult, focus: Focus, note: str | None = None) -> None:
    """The hit (or best approach) as an event on the `step` timeline: a mark in the time panel; and
    ``note`` (what the perturbed rollouts' fan shows) beside it."""
    import rerun as rr

    unit = result.task.unit
    text = (f"{focus.kind} at step {focus.step}: error {focus.error:.4g} {unit} "
            f"({'<' if focus.kind == 'hit' else '≥'} ε = {result.tolerance:g} {unit})"
            + (", transient (a fly-by)" if focus.transient else ""))
    texts, levels = [text], ["INFO" if focus.kind == "hit" else "WARN"]
    if note:
        texts.append(note)
        levels.append("INFO")
    rec.send_columns("events", indexes=[rr.TimeColumn(STEP, sequence=np.full(len(texts), focus.step, dtype=np.int64))],
                     columns=rr.TextLog.columns(text=texts, level=levels))


def _log_search(rec, result: SearchResult) -> None:
    best = np.asarray(result.candidate_best, dtype=float)
    hit = np.asarray(result.candidate_hit)
    index = np.arange(1, len(best) + 1)
    # Kept on its own timeline for scripts and for a user who switches to it; the layout shows the
    # chart below, which does not depend on the timeline.
    _scalar_series(rec, "search/best_error", best, index, name="best error per candidate", color=_SEARCH,
                   timeline=SEARCH_STEP, points=True, size=2.0)
    found = result.found and result.search_steps is not None and result.search_steps <= len(best)
    if found:
        k = result.search_steps
        _scalar_series(rec, "search/found", best[k - 1: k], np.array([k]), name=f"solution (candidate {k})",
                       color=_CURRENT, timeline=SEARCH_STEP, points=True, size=8.0)
    unit = result.task.unit
    marked = result.search_steps if found else result.best_candidate
    label = (f"solution: candidate {marked}" if found
             else f"best: candidate {marked}, {result.rollout.best:.3g} {unit}")
    log_chart(rec, "search/chart", chart_geometry(best, hit, result.tolerance, unit, marked, label))


#: Nearest misses drawn as whole paths with ``--record-candidates`` (the rest as one point each).
NEAREST_MISSES = 8


def _log_candidates(rec, result: SearchResult, candidates: Sequence[CandidatePath]) -> None:
    """Each candidate's closest sampled approach as one point coloured by its exact best error, and
    the NEAREST_MISSES candidates that came closest without a hit as paths: comparable at a glance,
    and a few hundred kB where every path as a strip was tens of MB."""
    import matplotlib
    import rerun as rr

    if not candidates:
        return
    best = np.asarray(result.candidate_best, dtype=float)
    unit = result.task.unit
    solution = result.search_steps if result.found else None
    rows = [c for c in candidates if c.index != solution and 1 <= c.index <= len(best)]
    if not rows:
        return
    errors = np.array([best[c.index - 1] for c in rows])
    target = np.asarray(result.target, dtype=float)
    closest = []
    for c in rows:
        if result.kind == "circle":  # the radius error: how far the sample is from the circle
            axis = np.asarray(result.task.axis_dir, dtype=float) / np.linalg.norm(result.task.axis_dir)
            rel = c.ee - target
            radial = np.linalg.norm(rel - np.outer(rel @ axis, axis), axis=1)
            closest.append(c.ee[int(np.argmin(np.abs(radial - result.task.radius)))])
        else:
            closest.append(c.ee[int(np.argmin(np.linalg.norm(c.ee - target, axis=1)))])
    low, high = decades(errors, result.tolerance)
    shade = np.clip((np.log10(np.where(errors > 0, errors, 10.0 ** low)) - low) / max(high - low, 1), 0, 1)
    colours = (matplotlib.colormaps["viridis_r"](np.where(np.isfinite(shade), shade, 1.0))[:, :3] * 255)
    labels = [f"candidate {c.index}: best error {e:.3g} {unit}" + (" (hit)" if c.hit else "")
              for c, e in zip(rows, errors)]
    rec.log("search/candidates/ee/closest", rr.Points3D(np.array(closest), colors=colours.astype(np.uint8),
                                                        radii=_ui(3.0), labels=labels, show_labels=False),
            static=True)
    misses = sorted((e, c.index, c) for c, e in zip(rows, errors) if not c.hit and np.isfinite(e))[:NEAREST_MISSES]
    for rank, (error, _, c) in enumerate(misses, start=1):
        label = f"near miss #{rank}: candidate {c.index}, best error {error:.3g} {unit}"
        colour = _PALETTE[(rank - 1) % len(_PALETTE)]
        rec.log(f"search/candidates/dep/{c.index}", rr.LineStrips3D([_plane(c.x)], radii=_ui(0.75), colors=[colour],
                                                                  labels=[label], show_labels=False), static=True)
        rec.log(f"search/candidates/ee/{c.index}", rr.LineStrips3D([c.ee], radii=_ui(0.75), colors=[colour],
                                                                 labels=[label], show_labels=False), static=True)
