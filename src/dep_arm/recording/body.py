"""The recording of one run of classic DEP through a simulated body: the arm moving in real time.

Two timelines: ``time`` [s] (simulated time: play it at 1× and the arm moves as it would) and
``step`` (the control tick, row i of the trajectory). The arm is posed per tick; the plane "xz"
turns its base as the simulator did (PLANE_ROTATIONS), so it is seen in the vertical plane with
gravity down. Each push shows as an arrow on the pushed link and a ring on its joint, an event in
the time panel, and a point in the joint-angle plot; the headline says the mode and how each push
ended.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from dep_arm.body.result import PLANE_ROTATIONS
from dep_arm.errors import RecordingError
from dep_arm.recording.body_layout import body_blueprint, body_description, body_headline, push_text, recovery_text
from dep_arm.recording.files import prepare_path, write_recording
from dep_arm.recording.style import _CURRENT, _PALETTE, _PATH, SERIES_AGGREGATION, STEP, TIME
from dep_arm.recording.urdf import log_posed_urdf

if TYPE_CHECKING:
    from dep_arm.body.result import BodyResult
    from dep_arm.kinematics import Arm

#: How long a push's arrow stays drawn from the push's start [s]: a 0.05 s push is two or three
#: frames at 50 Hz, gone before the eye finds it.
PUSH_SHOWN_S = 0.5
#: Colour of the push arrows, rings and markers.
_PUSH = (255, 70, 70)
#: Energy series: kinetic, potential, total.
_ENERGY = ((80, 170, 255), (250, 160, 40), (235, 235, 235))


def record_body(result: BodyResult, path: Path | str, arm: Arm, time_panel=None) -> Path:
    """Write one ``.rrd`` recording of ``result`` to ``path`` and return the absolute path.

    Args:
        result: a finished body run (:func:`dep_arm.body.simulate`).
        path: where to write (``.rrd``); an existing file is replaced once the new one is complete.
        arm: the arm that was simulated (its URDF, joint names in trajectory column order, meshes).
        time_panel: a ``rerun.blueprint.TimePanel`` in place of the default one (playing at 1× from
            t = 0, looping around the first push once there: body_layout.body_time_panel), e.g. to
            show a later moment in a picture.

    Raises:
        RecordingError: the path cannot be written, the URDF cannot be read by rerun, or the arm's
            joints do not match the result's.
        RecordingWriteError: the environment failed while writing; nothing was left at ``path``.
    """
    path = prepare_path(path)
    names = list(arm.joint_names)
    if tuple(names) != tuple(result.joint_names):
        raise RecordingError(f"the arm's joints ({', '.join(names)}) are not the result's "
                             f"({', '.join(result.joint_names)}); pass the arm that was simulated")
    tr = result.trajectory
    if tr.q.ndim != 2 or tr.q.shape != (len(tr.time), len(names)) or len(tr.time) < 1:
        raise RecordingError(f"the trajectory's joint angles have shape {tr.q.shape}, not "
                             f"({len(tr.time)}, {len(names)}): one row per tick, one column per joint")
    if result.options.plane not in PLANE_ROTATIONS:
        raise RecordingError(f"plane {result.options.plane!r} is not one of {', '.join(PLANE_ROTATIONS)}")
    if not Path(result.urdf).is_file():
        raise RecordingError(f"cannot record the arm: URDF {result.urdf!r} does not exist")
    return write_recording(path, body_blueprint(result, time_panel), lambda rec: _log_recording(rec, result, arm))


def _log_recording(rec, result: BodyResult, arm: Arm) -> None:
    import rerun as rr

    rec.log("description", body_description(result), static=True)
    rec.log("headline", rr.TextDocument(body_headline(result), media_type=rr.MediaType.MARKDOWN), static=True)
    tr = result.trajectory
    rotation = np.asarray(PLANE_ROTATIONS[result.options.plane], dtype=float)
    log_posed_urdf(rec, result.urdf, list(result.joint_names), tr.q, ticks(tr.time), arm.package_dirs,
                   base_rotation=None if result.options.plane == "xy" else rotation)
    _log_world(rec, result, rotation)
    _log_pushes(rec, result, arm, rotation)
    _log_series(rec, result)


def ticks(time: np.ndarray, rows: np.ndarray | None = None):
    """The time columns of trajectory rows ``rows`` (default: all): ``step`` = row index, ``time`` [s]."""
    import rerun as rr

    rows = np.arange(len(time)) if rows is None else np.asarray(rows)
    return [rr.TimeColumn(STEP, sequence=rows.astype(np.int64)),
            rr.TimeColumn(TIME, duration=np.asarray(time, dtype=float)[rows])]


def _ui(points: float):
    import rerun as rr

    return rr.components.Radius.ui_points(points)


def _log_world(rec, result: BodyResult, rotation: np.ndarray) -> None:
    import rerun as rr

    from dep_arm.recording.search import _gradient_strips

    ee = result.trajectory.ee
    time = result.trajectory.time
    rec.log("world/ee/path", _gradient_strips(ee, _PATH, radius=0.6), static=True)
    rec.log("world/ee/point", rr.Points3D.from_fields(radii=_ui(6.0), colors=[_CURRENT]), static=True)
    rec.send_columns("world/ee/point", indexes=ticks(time), columns=rr.Points3D.columns(positions=ee))
    if len(ee) > 1:
        # One segment per tick; the arm view shows those of the last seconds before the cursor, a trail.
        rec.log("world/ee/trail", rr.LineStrips3D.from_fields(radii=_ui(1.5), colors=[_PATH]), static=True)
        rec.send_columns("world/ee/trail", indexes=ticks(time, np.arange(1, len(ee))),
                         columns=rr.LineStrips3D.columns(strips=np.stack([ee[:-1], ee[1:]], axis=1)))
    if result.options.gravity and result.options.plane == "xz":
        reach = float(np.max(np.linalg.norm(ee, axis=1))) if len(ee) else 1.0
        start = np.array([-0.85 * reach, 0.0, 0.85 * reach])
        rec.log("world/gravity", rr.Arrows3D(origins=[start], vectors=[[0.0, 0.0, -0.25 * reach]], radii=_ui(2.0),
                                             colors=[(160, 160, 160)], labels=["g"]), static=True)


def joint_frames(arm: Arm, q: np.ndarray, rotation: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """World positions of every joint's origin and of the end effector, (T, n + 1, 3) [m], and the
    joints' world axes (T, n, 3), at joint angles ``q`` (T, n) [rad]; ``rotation`` turns the base."""
    import pinocchio as pin

    model = arm.model
    data = model.createData()
    origins = np.empty((len(q), arm.n_joints + 1, 3))
    axes = np.empty((len(q), arm.n_joints, 3))
    for t, theta in enumerate(q):
        pin.forwardKinematics(model, data, arm.theta_to_q(theta))
        for j in range(arm.n_joints):
            placement = data.oMi[j + 1]  # Arm's joint j is Pinocchio's joint j + 1 (0 is the universe)
            origins[t, j] = placement.translation
            axes[t, j] = np.asarray(placement.rotation) @ arm.axes[j]
        origins[t, -1] = arm.fk(theta)
    return origins @ rotation.T, axes @ rotation.T


def push_arrow(origins: np.ndarray, axes: np.ndarray, joint: int, torque: float) -> tuple[np.ndarray, np.ndarray]:
    """The arrow drawn for a torque on ``joint``: from the middle of the link it turns, along the way
    that torque turns it (axis × lever), half the link long. (origin (3,), vector (3,)) [m]."""
    middle = (origins[joint] + origins[joint + 1]) / 2
    lever = middle - origins[joint]
    tangent = np.cross(axes[joint], lever)
    size = float(np.linalg.norm(tangent))
    if size < 1e-9:  # a link along its own axis: no lever to draw, point along the axis instead
        return middle, 0.1 * np.sign(torque) * axes[joint]
    return middle, np.sign(torque) * tangent / size * max(float(np.linalg.norm(lever)), 0.05)


def _log_pushes(rec, result: BodyResult, arm: Arm, rotation: np.ndarray) -> None:
    """Each push: an arrow on the pushed link and a ring on its joint for PUSH_SHOWN_S, an event at
    its start (and one when the motion is back in its mode), a point in the joint-angle plot."""
    import rerun as rr

    tr = result.trajectory
    n = len(tr.time)
    outcomes = result.pushes
    if not outcomes:
        return
    starts = [min(int(np.searchsorted(tr.time, o.push.time - 1e-9)), n - 1) for o in outcomes]
    shown = [(tr.time >= o.push.time - 1e-9) & (tr.time < o.push.time + max(o.push.duration, PUSH_SHOWN_S))
             for o in outcomes]
    rows = np.flatnonzero(np.any(shown, axis=0))
    origins, axes = joint_frames(arm, tr.q[rows], rotation)
    arrow_origins, vectors, rings, labels, lengths = [], [], [], [], []
    for r, row in enumerate(rows):
        active = [k for k, mask in enumerate(shown) if mask[row]]
        for k in active:
            push = outcomes[k].push
            origin, vector = push_arrow(origins[r], axes[r], push.joint, push.torque)
            arrow_origins.append(origin)
            vectors.append(vector)
            rings.append(origins[r, push.joint])
            labels.append(f"push {k + 1}: {push.torque:+g} N m on {result.joint_names[push.joint]}")
        lengths.append(len(active))
    # Rows with no arrow just after each window clear it (rerun keeps the latest value otherwise),
    # and one at tick 0: the viewer (0.41) never drew an entity whose first row came after the
    # cursor had started playing (seen under Xvfb: no arrow at the push).
    ends = np.setdiff1d(np.union1d(np.clip(rows + 1, 0, n - 1), [0]), rows)
    every = np.concatenate([rows, ends])
    order = np.argsort(every, kind="stable")
    lengths = np.concatenate([lengths, np.zeros(len(ends), dtype=int)])[order]
    rec.log("world/push/arrow", rr.Arrows3D.from_fields(radii=_ui(3.0), colors=[_PUSH], show_labels=True), static=True)
    rec.send_columns("world/push/arrow", indexes=ticks(tr.time, every[order]),
                     columns=rr.Arrows3D.columns(origins=np.reshape(arrow_origins, (-1, 3)),
                                                 vectors=np.reshape(vectors, (-1, 3)),
                                                 labels=labels).partition(lengths=lengths))
    rec.log("world/push/joint", rr.Points3D.from_fields(radii=_ui(9.0), colors=[_PUSH]), static=True)
    rec.send_columns("world/push/joint", indexes=ticks(tr.time, every[order]),
                     columns=rr.Points3D.columns(positions=np.reshape(rings, (-1, 3))).partition(lengths=lengths))
    texts = [push_text(result, k) for k in range(len(outcomes))]
    levels = ["INFO" if o.outcome in ("rejoined", "recovered") else "WARN" for o in outcomes]
    event_rows = list(starts)
    for k, o in enumerate(outcomes):
        if o.recovery_s is not None:
            back = o.push.time + o.push.duration + o.recovery_s
            event_rows.append(min(int(np.searchsorted(tr.time, back - 1e-9)), n - 1))
            texts.append(recovery_text(result, k))
            levels.append("INFO")
    order = np.argsort(event_rows, kind="stable")
    rec.send_columns("events", indexes=ticks(tr.time, np.asarray(event_rows)[order]),
                     columns=rr.TextLog.columns(text=[texts[i] for i in order], level=[levels[i] for i in order]))
    pushed = np.array([tr.q[s, o.push.joint] for s, o in zip(starts, outcomes)])
    rec.log("joints/pushes", rr.SeriesPoints(names=["push"], colors=[_PUSH], marker_sizes=[6.0]), static=True)
    rec.send_columns("joints/pushes", indexes=ticks(tr.time, np.asarray(starts)),
                     columns=rr.Scalars.columns(scalars=pushed))


def series(rec, entity: str, values: np.ndarray, time: np.ndarray, *, name: str, color) -> None:
    """One line over both timelines (non-finite values left out), aggregated MinMax when zoomed out
    so an oscillation never averages to a flat line."""
    import rerun as rr

    rec.log(entity, rr.SeriesLines(names=[name], colors=[color], widths=[1.5], aggregation_policy=SERIES_AGGREGATION),
            static=True)
    keep = np.flatnonzero(np.isfinite(values))
    if len(keep):
        rec.send_columns(entity, indexes=ticks(time, keep), columns=rr.Scalars.columns(scalars=values[keep]))


def _faint(color) -> tuple[int, int, int]:
    return tuple(int(0.55 * c + 0.45 * 255) for c in color)


def _log_series(rec, result: BodyResult) -> None:
    from dep_arm.recording.style import entry_name

    tr = result.trajectory
    t = tr.time
    for j, name in enumerate(result.joint_names):
        colour = _PALETTE[j % len(_PALETTE)]
        series(rec, f"joints/q/{name}", tr.q[:, j], t, name=f"{name} angle [rad]", color=colour)
        series(rec, f"joints/target/{name}", tr.target[:, j], t, name=f"{name} servo target [rad]",
               color=_faint(colour))
        series(rec, f"torque/servo/{name}", tr.torque[:, j], t, name=f"{name} servo [N m]", color=colour)
        series(rec, f"torque/external/{name}", tr.external[:, j], t, name=f"{name} push [N m]", color=_PUSH)
        # DEP's own view of the joint: its sensor x (the angle scaled to [-1, 1]) and motor y.
        series(rec, f"dep/x/{name}", tr.x[:, j], t, name=f"x {name} (sensor)", color=colour)
        series(rec, f"dep/y/{name}", tr.y[:, j], t, name=f"y {name} (motor)", color=_faint(colour))
    n = tr.C.shape[1]
    for symbol, entity, matrices in (("C", "C", tr.C), ("Ĉ", "C_hat", tr.C_hat)):
        for i in range(n):
            for j in range(n):
                series(rec, f"dep/{entity}/{entry_name(i, j, n)}", matrices[:, i, j], t, name=f"{symbol}[{i},{j}]",
                       color=_PALETTE[(i * n + j) % len(_PALETTE)])
    kinetic, potential = tr.kinetic, tr.potential
    for key, values, colour in (("kinetic", kinetic, _ENERGY[0]), ("potential", potential, _ENERGY[1]),
                                ("total", kinetic + potential, _ENERGY[2])):
        series(rec, f"energy/{key}", values, t, name=f"{key} [J]", color=colour)
