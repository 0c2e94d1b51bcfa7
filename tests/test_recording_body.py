"""The body recording: what goes into the .rrd of a run of classic DEP through a simulated body,
read back with rerun's own reader; the same safe writing as the search recordings.

The results here are built by hand (a recording's test needs the data it writes, not a
simulator): a joint motion, its kinematics through the arm's own model, two pushes.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

rr = pytest.importorskip("rerun")
from rerun.chunk import RrdReader  # noqa: E402

from dep_arm.body.result import (  # noqa: E402
    MODES, PLANE_ROTATIONS, BodyOptions, BodyResult, BodyTrajectory, JointSummary, Push, PushOutcome,
)
from dep_arm.errors import RecordingError, RecordingWriteError  # noqa: E402
from dep_arm.params import DepParams  # noqa: E402
from dep_arm.recording import body as recording_body, read_summary  # noqa: E402
from dep_arm.recording.body import PUSH_SHOWN_S, joint_frames, record_body  # noqa: E402

CONTROL_HZ = 50.0
PUSHES = (Push(time=2.0, joint=0, torque=3.0), Push(time=4.5, joint=1, torque=-2.0, duration=0.1))
#: A push after which the mode kept its name but not its amplitude or frequency.
SAME_NAME = Push(time=1.0, joint=0, torque=1.0)


def make_body_result(arm, plane: str = "xz", seconds: float = 6.0, pushes=PUSHES) -> BodyResult:
    """A body run of ``seconds`` at 50 Hz: an oscillation of both joints, its ee and energies from
    the arm's model turned into ``plane``, the pushes' torques in ``external``."""
    n = int(round(seconds * CONTROL_HZ)) + 1
    time = np.arange(n) / CONTROL_HZ
    phase = 2 * math.pi * 0.7 * time
    q = np.stack([0.9 * np.sin(phase), 0.6 * np.sin(phase + 1.0) + 0.3], axis=1)
    qd = np.gradient(q, time, axis=0)
    external = np.zeros_like(q)
    for p in pushes:
        external[(time >= p.time) & (time < p.time + p.duration), p.joint] = p.torque
    rotation = np.asarray(PLANE_ROTATIONS[plane])
    ee = arm.fk_many(q) @ rotation.T
    C = np.stack([np.stack([np.cos(phase), -np.sin(phase)], -1), np.stack([np.sin(phase), np.cos(phase)], -1)], -2)
    trajectory = BodyTrajectory(
        time=time, q=q, qd=qd, target=q * 1.1, torque=np.cos(phase)[:, None] * [1.5, -0.7], external=external,
        x=q / math.pi, y=np.tanh(q), C=0.3 * C, C_hat=2.0 * C / math.sqrt(2), kinetic=0.5 * (qd ** 2).sum(axis=1),
        potential=9.81 * (ee[:, 2] + 1.0) if plane == "xz" else np.zeros(n), ee=ee, h=np.zeros_like(q))
    # (twin's mode, mode after, outcome, recovery_s, rejoin_s)
    endings = (("oscillation", "oscillation", "recovered", 1.25, None), ("oscillation", "rotation", "new mode", None,
                                                                        None))
    outcomes = tuple(PushOutcome(p, "oscillation", *ending, peak_q_divergence=0.5, end_q_divergence=0.25,
                                 peak_c_divergence=0.1, end_c_divergence=0.05, window_s=5.0)
                     for p, ending in zip(pushes, endings))
    return BodyResult(
        urdf=str(arm.urdf_path), joint_names=tuple(arm.joint_names), params=DepParams(kappa=2.0),
        options=BodyOptions(seconds=seconds, plane=plane, pushes=tuple(pushes), seed=3), trajectory=trajectory,
        joints=(JointSummary("joint1", 0.9, 0.7), JointSummary("joint2", 0.6, 0.7)), mode="oscillation",
        energy_end=float(trajectory.kinetic[-1] + trajectory.potential[-1]), pushes=outcomes,
        sim_seconds=seconds, wall_s=0.4, realtime_factor=seconds / 0.4)


def chunks(path, entity: str, component: str | None = None, timeline: str | None = None):
    return list(RrdReader(path).stream().filter(content=entity, components=component, has_timeline=timeline))


def rows(path, entity: str, component: str, timeline: str | None = "time") -> int:
    return sum(chunk.num_rows for chunk in chunks(path, entity, component, timeline))


def column(path, entity: str, name: str) -> list:
    """One column of an entity's temporal chunks, rows in time order."""
    batches = [c.to_record_batch() for c in chunks(path, entity, name, "step")]
    out = [(step, value) for b in batches
           for step, value in zip(b.column("step").to_pylist(), b.column(name).to_pylist())]
    return [value for _, value in sorted(out, key=lambda sv: sv[0])]


def seconds(path, entity: str, component: str) -> np.ndarray:
    """The ``time`` timeline [s] of an entity's rows, in step order."""
    out = []
    for c in chunks(path, entity, component, "step"):
        batch = c.to_record_batch()
        out += zip(batch.column("step").to_pylist(), batch.column("time").cast("int64").to_pylist())
    return np.array([t for _, t in sorted(out)], dtype=float) / 1e9


def scalars(path, entity: str) -> np.ndarray:
    return np.array([v[0] for v in column(path, entity, "Scalars:scalars")])


def document(path, entity: str) -> str:
    (chunk,) = chunks(path, entity, "TextDocument:text")
    return str(chunk.to_record_batch().column("TextDocument:text")[0][0])


@pytest.fixture(scope="module")
def recorded(arm, tmp_path_factory):
    result = make_body_result(arm)
    return result, record_body(result, tmp_path_factory.mktemp("body") / "body.rrd", arm)


def test_the_recording_holds_the_arm_its_trail_the_series_and_the_layout(recorded):
    result, out = recorded
    summary = read_summary(out)
    for entity in ["/world/planar_2dof", "/world/tf/urdf_static", "/world/tf/root", "/world/ee/path",
                   "/world/ee/point", "/world/ee/trail", "/world/gravity", "/world/push/arrow", "/world/push/joint",
                   "/headline", "/description", "/events", "/joints/pushes", "/energy/kinetic", "/energy/potential",
                   "/energy/total"]:
        assert entity in summary, entity
    reader = RrdReader(out)
    assert [r.application_id for r in reader.recordings()] == ["dep_arm"] and len(reader.blueprints()) == 1


def test_every_tick_is_on_the_time_timeline_at_its_simulated_time(recorded):
    result, out = recorded
    n = len(result.trajectory.time)
    assert rows(out, "/world/ee/point", "Points3D:positions") == n
    assert rows(out, "/world/ee/trail", "LineStrips3D:strips") == n - 1  # one segment per tick
    for name in result.joint_names:
        assert rows(out, f"/world/tf/{name}", "Transform3D:quaternion") == n
        for group in ("joints/q", "joints/target", "torque/servo", "torque/external"):
            assert rows(out, f"/{group}/{name}", "Scalars:scalars") == n
    for entry in ("00", "01", "10", "11"):
        assert rows(out, f"/dep/C/{entry}", "Scalars:scalars") == n
        assert rows(out, f"/dep/C_hat/{entry}", "Scalars:scalars") == n
    np.testing.assert_allclose(seconds(out, "/joints/q/joint1", "Scalars:scalars"), result.trajectory.time, atol=1e-9)


def test_the_series_are_the_trajectory(recorded):
    result, out = recorded
    tr = result.trajectory
    for j, name in enumerate(result.joint_names):
        np.testing.assert_array_equal(scalars(out, f"/joints/q/{name}"), tr.q[:, j])
        np.testing.assert_array_equal(scalars(out, f"/joints/target/{name}"), tr.target[:, j])
        np.testing.assert_array_equal(scalars(out, f"/torque/servo/{name}"), tr.torque[:, j])
        np.testing.assert_array_equal(scalars(out, f"/torque/external/{name}"), tr.external[:, j])
    np.testing.assert_array_equal(scalars(out, "/dep/C_hat/10"), tr.C_hat[:, 1, 0])
    np.testing.assert_array_equal(scalars(out, "/dep/x/joint2"), tr.x[:, 1])
    np.testing.assert_array_equal(scalars(out, "/dep/y/joint1"), tr.y[:, 0])
    np.testing.assert_array_equal(scalars(out, "/energy/kinetic"), tr.kinetic)
    np.testing.assert_allclose(scalars(out, "/energy/total"), tr.kinetic + tr.potential, rtol=1e-15)
    ee = np.array([p[0] for p in column(out, "/world/ee/point", "Points3D:positions")])
    np.testing.assert_allclose(ee, tr.ee, atol=1e-6)  # stored as float32


def test_the_arm_is_turned_into_the_vertical_plane_and_posed_by_the_joint_angles(recorded):
    result, out = recorded
    (chunk,) = chunks(out, "/world/tf/root", "Transform3D:mat3x3")
    matrix = np.array(chunk.to_record_batch().column("Transform3D:mat3x3").to_pylist()[0][0]).reshape(3, 3)
    # rerun stores 3×3 matrices column-major
    np.testing.assert_allclose(matrix.T, PLANE_ROTATIONS["xz"], atol=1e-7)
    quats = np.array([v[0] for v in column(out, "/world/tf/joint2", "Transform3D:quaternion")])
    angles = 2 * np.arctan2(quats[:, 2], quats[:, 3])  # about the joint's own z axis
    assert np.max(np.abs(np.angle(np.exp(1j * (angles - result.trajectory.q[:, 1]))))) < 1e-5


def test_the_horizontal_plane_leaves_the_urdf_as_built(arm, tmp_path):
    out = record_body(make_body_result(arm, plane="xy", pushes=()), tmp_path / "xy.rrd", arm)
    assert not chunks(out, "/world/tf/root", "Transform3D:mat3x3")
    summary = read_summary(out)
    assert "/world/gravity" not in summary and "/world/push/arrow" not in summary and "/events" not in summary


def test_each_push_is_an_event_a_plot_marker_and_an_arrow_on_the_pushed_link_while_it_acts(recorded, arm):
    result, out = recorded
    tr = result.trajectory
    events = column(out, "/events", "TextLog:text")
    times = seconds(out, "/events", "TextLog:text")
    # the two pushes, and the first push's recovery 1.25 s after it ended
    np.testing.assert_allclose(times, [2.0, 2.0 + 0.05 + 1.25, 4.5], atol=0.5 / CONTROL_HZ)
    assert "push 1 (t = 2 s" in events[0][0] and "back in its twin's mode, oscillation, after 1.25 s" in events[0][0]
    assert "back in its twin's mode, oscillation" in events[1][0]
    assert "new mode: rotation where its unpushed twin is oscillation" in events[2][0]
    np.testing.assert_allclose(seconds(out, "/joints/pushes", "Scalars:scalars"), [2.0, 4.5], atol=1e-9)
    np.testing.assert_allclose(scalars(out, "/joints/pushes"), [tr.q[100, 0], tr.q[225, 1]])

    arrows = column(out, "/world/push/arrow", "Arrows3D:vectors")
    origins = column(out, "/world/push/arrow", "Arrows3D:origins")
    at = seconds(out, "/world/push/arrow", "Arrows3D:vectors")
    drawn = np.array([len(a) for a in arrows])
    assert at[0] == 0.0 and drawn[0] == 0  # present, empty, from the first tick: the viewer draws it then
    for push in result.options.pushes:
        inside = (at >= push.time - 1e-9) & (at < push.time + PUSH_SHOWN_S)
        assert inside.sum() == round(PUSH_SHOWN_S * CONTROL_HZ) and np.all(drawn[inside] == 1)
        after = np.flatnonzero(at >= push.time + PUSH_SHOWN_S)[0]
        assert drawn[after] == 0  # cleared after its window
        row = int(np.flatnonzero(inside)[0])
        tick = int(round(at[row] * CONTROL_HZ))
        frames, axes = joint_frames(arm, tr.q[tick:tick + 1], np.asarray(PLANE_ROTATIONS["xz"]))
        joint, link = frames[0, push.joint], frames[0, push.joint + 1] - frames[0, push.joint]
        origin, vector = np.array(origins[row][0]), np.array(arrows[row][0])
        np.testing.assert_allclose(origin, joint + link / 2, atol=1e-6)  # on the pushed link's middle
        assert abs(vector @ link) < 1e-6 and abs(vector[1]) < 1e-6  # across the link, in the x–z plane
        # turning the way the torque turns it: (lever × arrow) along the axis has the torque's sign
        assert np.sign(np.cross(link, vector) @ axes[0, push.joint]) == np.sign(push.torque)


def test_the_headline_says_the_mode_and_how_each_push_ended(recorded):
    result, out = recorded
    text = document(out, "/headline")
    assert text.startswith("**OSCILLATION**") and result.mode in MODES
    assert "κ = 2" in text and "vertical x–z plane, gravity acting" in text
    assert ("✔ push 1 (t = 2 s, +3 N m on joint1, 0.05 s): back in its twin's mode, oscillation, after 1.25 s, off "
            "its trajectory by 0.25 rad at the end") in text
    assert "⚠ push 2 (t = 4.5 s, -2 N m on joint2, 0.1 s): new mode: rotation where its unpushed twin is " \
           "oscillation" in text
    description = document(out, "/description")
    assert "| options.plane | xz |" in description and "rerun-sdk" in description


def test_a_push_back_on_its_twins_trajectory_is_said_as_such(arm, tmp_path):
    import dataclasses

    result = make_body_result(arm, seconds=2.0, pushes=(SAME_NAME,))
    (outcome,) = result.pushes
    result = dataclasses.replace(result, pushes=(dataclasses.replace(outcome, outcome="rejoined", rejoin_s=0.6),))
    text = document(record_body(result, tmp_path / "b.rrd", arm), "/headline")
    assert "✔ push 1" in text and "back on its twin's trajectory after 0.60 s (peak divergence 0.50 rad)" in text


def test_an_arm_other_than_the_simulated_one_is_refused_before_anything_is_written(arm, tmp_path):
    result = make_body_result(arm, seconds=1.0)
    import dataclasses

    with pytest.raises(RecordingError, match="joint1, joint2"):
        record_body(dataclasses.replace(result, joint_names=("shoulder", "elbow")), tmp_path / "b.rrd", arm)
    with pytest.raises(RecordingError, match="does not exist"):
        record_body(dataclasses.replace(result, urdf=str(tmp_path / "gone.urdf")), tmp_path / "b.rrd", arm)
    assert list(tmp_path.iterdir()) == []


def test_a_failure_mid_write_leaves_neither_the_file_nor_a_temporary_and_keeps_an_older_one(arm, tmp_path,
                                                                                           monkeypatch):
    target = tmp_path / "out" / "b.rrd"
    result = make_body_result(arm, seconds=1.0)
    record_body(result, target, arm)
    before = target.read_bytes()
    monkeypatch.setattr(recording_body, "_log_series",
                        lambda *a, **k: (_ for _ in ()).throw(OSError(28, "No space left")))
    with pytest.raises(RecordingWriteError, match="no space left on device"):
        record_body(result, target, arm)
    assert target.read_bytes() == before
    assert [p.name for p in target.parent.iterdir()] == ["b.rrd"]


def test_a_simulated_run_is_recorded_tick_for_tick(arm, tmp_path):
    from dep_arm.body import simulate

    options = BodyOptions(seconds=2.0, plane="xz", pushes=(Push(time=1.0, joint=1, torque=20.0, duration=0.1),))
    result = simulate(arm, DepParams(kappa=2.0, tau=10.0, rho=1e-12), options)
    out = record_body(result, tmp_path / "sim.rrd", arm)
    tr = result.trajectory
    assert rows(out, "/world/ee/point", "Points3D:positions") == len(tr.time) == 100
    np.testing.assert_array_equal(scalars(out, "/joints/q/joint2"), tr.q[:, 1])
    np.testing.assert_allclose(seconds(out, "/joints/pushes", "Scalars:scalars"), [1.0], atol=1e-9)
    # the simulator's own end effector lies on the tip of the links the recording draws
    frames, _ = joint_frames(arm, tr.q, np.asarray(PLANE_ROTATIONS["xz"]))
    np.testing.assert_allclose(frames[:, -1], tr.ee, atol=1e-9)
