"""Recordings: what goes into a .rrd file, read back with rerun's own reader; safe writing."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

rr = pytest.importorskip("rerun")
from rerun.chunk import RrdReader  # noqa: E402

from dep_arm import recording  # noqa: E402
from dep_arm.recording import files as recording_files, search as recording_search  # noqa: E402
from dep_arm.dep import dep_step, initial_state, normalise  # noqa: E402
from dep_arm.drivers import CircleDriver, JointRange  # noqa: E402
from dep_arm.errors import RecordingError  # noqa: E402
from dep_arm.params import DepParams  # noqa: E402
from dep_arm.errors import RecordingWriteError  # noqa: E402
from dep_arm.recording import check_recording, read_summary, record_search  # noqa: E402
from dep_arm.search.result import CandidatePath  # noqa: E402
from dep_arm.rollout import Rollout  # noqa: E402
from dep_arm.search.grid import Grid  # noqa: E402
from dep_arm.search.result import SearchResult  # noqa: E402
from dep_arm.tasks import CircleTask, ReachTask  # noqa: E402

REPO_URDF = Path(__file__).resolve().parents[1] / "urdf" / "planar_2dof" / "planar_2dof.urdf"
JOINTS = ["joint1", "joint2"]
L1 = L2 = 0.5
PI_RANGE = JointRange(centre=np.zeros(2), half_range=np.full(2, math.pi))

PLANAR_URDF = """<?xml version="1.0"?>
<robot name="planar_2dof">
  <link name="base_link"/>
  <link name="link1"><visual><origin xyz="0.25 0 0"/><geometry><box size="0.5 0.04 0.02"/></geometry></visual></link>
  <link name="link2"><visual><origin xyz="0.25 0 0"/><geometry><box size="0.5 0.04 0.02"/></geometry></visual></link>
  <link name="ee_link"/>
  <joint name="joint1" type="revolute"><parent link="base_link"/><child link="link1"/>
    <origin xyz="0 0 0"/><axis xyz="0 0 1"/><limit lower="-3.1416" upper="3.1416" effort="1" velocity="1"/></joint>
  <joint name="joint2" type="revolute"><parent link="link1"/><child link="link2"/>
    <origin xyz="0.5 0 0"/><axis xyz="0 0 1"/><limit lower="-3.1416" upper="3.1416" effort="1" velocity="1"/></joint>
  <joint name="ee_joint" type="fixed"><parent link="link2"/><child link="ee_link"/><origin xyz="0.5 0 0"/></joint>
</robot>
"""


def planar_fk(q: np.ndarray) -> np.ndarray:
    """End effector of the 2-link planar arm (l1 = l2 = 0.5 m), (T, 3) [m]."""
    a, b = q[:, 0], q[:, 0] + q[:, 1]
    return np.stack([L1 * np.cos(a) + L2 * np.cos(b), L1 * np.sin(a) + L2 * np.sin(b), np.zeros(len(q))], axis=1)


@pytest.fixture
def urdf(tmp_path) -> Path:
    """The repository's arm, or an equivalent written here while it does not exist."""
    if REPO_URDF.is_file():
        return REPO_URDF
    path = tmp_path / "planar_2dof.urdf"
    path.write_text(PLANAR_URDF)
    return path


def make_result(urdf: Path, task: str = "reach", steps: int = 400, tried: int = 300,
                tolerance: float = 0.01) -> SearchResult:
    """A realistic SearchResult from the reference DEP stepper and the planar arm's geometry."""
    params = DepParams()
    C0 = np.array([[0.4285714285714286, -1.0], [1.0, 0.1428571428571428]])
    q_start = np.array([0.3, 1.2])
    x0 = q_start / math.pi
    states = [initial_state(x0, C0)]
    for _ in range(steps):
        states.append(dep_step(states[-1], params))
    if task == "reach":
        q = np.array([math.pi * s.x_next for s in states])
        ee = planar_fk(q)
        task_obj = ReachTask(target=ee[steps * 3 // 4] + [0.003, 0.0, 0.0], tolerance=tolerance)
    else:
        driver = CircleDriver(omega=2 * math.pi / 100)
        q = driver.joint_trajectory(states, q_start, PI_RANGE)
        ee = planar_fk(q)
        radius = float(np.mean(np.linalg.norm(ee[:, :2], axis=1)))
        task_obj = CircleTask(radius=radius, axis_origin=[0, 0, 0], axis_dir=[0, 0, 1], tolerance=tolerance,
                              driver=driver)
    outcome = task_obj.evaluate(ee)
    end = outcome.hit_step + 1 if outcome.hit_step is not None else len(states)
    C = np.array([s.C for s in states[:end]])
    rollout = Rollout(C0=C0, x0=x0, x=np.array([s.x_next for s in states[:end]]), C=C,
                      C_hat=np.array([normalise(c, params) for c in C]), joint_angles=q[:end], ee=ee[:end],
                      error=outcome.error[:end], hit_step=outcome.hit_step, best=outcome.best)
    found = outcome.hit_step is not None
    rng = np.random.default_rng(0)
    candidate_best = rng.uniform(0.05, 0.8, tried)
    candidate_best[-1] = outcome.best
    candidate_hit = np.full(tried, -1)
    if found:
        candidate_hit[-1] = outcome.hit_step
    circle = task == "circle"
    return SearchResult(
        task=task, found=found, search_steps=tried if found else None, candidates_tried=tried,
        hit_step=outcome.hit_step, C0=C0, best_candidate=tried, x0=x0, q_start=q_start,
        start=ee[0], target=np.zeros(3) if circle else task_obj.target, tolerance=task_obj.tolerance,
        params=params, rollout_steps=steps, grid=Grid(2), urdf=str(urdf), ee_frame="ee_link", elapsed_s=0.5,
        rollout=rollout, candidate_best=candidate_best, candidate_hit=candidate_hit,
        radius=task_obj.radius if circle else None, omega=task_obj.omega if circle else None,
        axis=task_obj.axis_dir if circle else None,
    )


def make_candidates(result: SearchResult, count: int = 5, every: int = 10) -> list[CandidatePath]:
    """Fake subsampled candidate paths: the solution's, rotated a little per candidate."""
    out = []
    for k in range(count):
        angle = 0.2 * (k + 1)
        rot = np.array([[math.cos(angle), -math.sin(angle), 0], [math.sin(angle), math.cos(angle), 0], [0, 0, 1]])
        out.append(CandidatePath(index=k + 1, x=result.rollout.x[::every] * 0.9, ee=result.rollout.ee[::every] @ rot.T,
                                 hit=k == count - 1))
    return out


def rows(path: Path, entity: str, component: str, timeline: str | None = None) -> int:
    stream = RrdReader(path).stream().filter(content=entity, components=component, has_timeline=timeline)
    return sum(chunk.num_rows for chunk in stream)


def description(path: Path) -> str:
    (chunk,) = list(RrdReader(path).stream().filter(content="/description", components="TextDocument:text"))
    return str(chunk.to_record_batch().column("TextDocument:text")[0][0])


# --- contents -------------------------------------------------------------------------------


def test_every_line_series_is_aggregated_min_max_so_zoomed_out_plots_do_not_flatten(urdf, tmp_path):
    out = record_search(make_result(urdf), tmp_path / "r.rrd", JOINTS)
    policies = {}
    for chunk in RrdReader(out).stream().filter(components="SeriesLines:aggregation_policy"):
        column = chunk.to_record_batch().column("SeriesLines:aggregation_policy")
        policies[chunk.entity_path] = {int(v) for row in column.to_pylist() for v in row}
    series = {chunk.entity_path for chunk in RrdReader(out).stream().filter(components="SeriesLines:names")}
    assert series and set(policies) == series
    min_max = int(rr.components.AggregationPolicy.MinMax.value)
    assert all(p == {min_max} for p in policies.values()), policies


@pytest.mark.parametrize("task", ["reach", "circle"])
def test_recording_holds_the_arm_rollout_dep_space_and_search(urdf, tmp_path, task):
    result = make_result(urdf, task)
    T1 = len(result.rollout.x)
    out = record_search(result, tmp_path / f"{task}.rrd", JOINTS)

    assert out == (tmp_path / f"{task}.rrd").absolute() and out.is_file()
    summary = read_summary(out)
    for entity in ["/world/planar_2dof", "/world/tf/urdf_static", "/world/tf/root", "/world/ee/path",
                   "/world/start", "/dep/x/path", "/dep/bounds", "/search/bars/best_error", "/description"]:
        assert entity in summary, entity
    assert rows(out, "/world/ee/point", "Points3D:positions", "step") == T1
    assert rows(out, "/world/ee/trail", "LineStrips3D:strips", "step") == T1 - 1  # one segment per step
    assert rows(out, "/dep/x/point", "Points3D:positions", "step") == T1
    for joint in JOINTS:
        assert rows(out, f"/world/tf/{joint}", "Transform3D:quaternion", "step") == T1
        assert rows(out, f"/joints/{joint}", "Scalars:scalars", "step") == T1
    for entry in ["00", "01", "10", "11"]:
        assert rows(out, f"/dep/C/{entry}", "Scalars:scalars", "step") == T1
        assert rows(out, f"/dep/C_hat/{entry}", "Scalars:scalars", "step") == T1
    assert rows(out, "/search/best_error", "Scalars:scalars", "search_step") == result.candidates_tried
    assert rows(out, "/search/found", "Scalars:scalars", "search_step") == (1 if result.found else 0)
    finite = int(np.isfinite(result.rollout.error).sum())
    assert rows(out, "/task/error", "Scalars:scalars", "step") == finite
    if task == "circle":
        assert finite < T1  # the MSE is +inf before a full rotation: those steps are skipped
        assert "/world/circle" in summary and "/world/target" not in summary
    else:
        assert "/world/target" in summary and "/world/target/tolerance" in summary
    assert not any(key.startswith("/search/candidates") for key in summary)
    reader = RrdReader(out)
    assert [r.application_id for r in reader.recordings()] == ["dep_arm"]
    assert len(reader.blueprints()) == 1


def test_the_arm_is_bridged_from_the_implicit_world_frame_to_the_urdf_root(urdf, tmp_path):
    out = record_search(make_result(urdf), tmp_path / "r.rrd", JOINTS)
    (chunk,) = list(RrdReader(out).stream().filter(content="/world/tf/root", is_static=True))
    batch = chunk.to_record_batch()
    assert batch.column("Transform3D:parent_frame").to_pylist() == [["tf#/world"]]
    assert batch.column("Transform3D:child_frame").to_pylist() == [["base_link"]]


def test_joint_transforms_follow_the_joint_angles(urdf, tmp_path):
    result = make_result(urdf)
    out = record_search(result, tmp_path / "r.rrd", JOINTS)
    (chunk,) = list(RrdReader(out).stream().filter(content="/world/tf/joint2", components="Transform3D:quaternion"))
    quats = np.array(chunk.to_record_batch().column("Transform3D:quaternion").to_pylist())[:, 0, :]
    angles = 2 * np.arctan2(quats[:, 2], quats[:, 3])  # rotation about z
    wrapped = np.angle(np.exp(1j * (angles - result.rollout.joint_angles[:, 1])))
    assert np.max(np.abs(wrapped)) < 1e-5


def test_joint_angle_series_are_wrapped_but_transforms_are_not(urdf, tmp_path):
    result = make_result(urdf, "circle", steps=300, tolerance=1e-9)  # joint 1 turns 3 times
    out = record_search(result, tmp_path / "c.rrd", JOINTS)
    (chunk,) = list(RrdReader(out).stream().filter(content="/joints/joint1", components="Scalars:scalars"))
    series = np.array(chunk.to_record_batch().column("Scalars:scalars").to_pylist())[:, 0]
    assert result.rollout.joint_angles[:, 0].max() > 3 * math.pi
    assert np.all(np.abs(series) <= math.pi + 1e-12)
    assert np.allclose(np.cos(series), np.cos(result.rollout.joint_angles[:, 0]))


def test_search_bars_bin_long_searches_by_their_minimum():
    best = np.arange(25, 0, -1, dtype=float)
    best[3] = np.inf
    centres, values, widths = recording_search._bars(best, limit=10)
    assert np.all(widths == 3)
    assert centres[0] == 2.0 and values[0] == 23.0  # candidates 1-3
    assert values[1] == 20.0  # candidates 4-6, the inf one ignored
    assert centres[-1] == 25.0 and values[-1] == 1.0  # the last bin holds candidate 25 alone
    centres, values, widths = recording_search._bars(np.array([0.5, np.inf, 0.2]))
    assert centres.tolist() == [1.0, 3.0] and values.tolist() == [0.5, 0.2] and widths.tolist() == [1.0, 1.0]


def test_description_lists_parameters_and_versions(urdf, tmp_path):
    import dep_arm

    result = make_result(urdf, "circle")
    text = description(record_search(result, tmp_path / "c.rrd", JOINTS))
    kappa, tau = (f"{v:g}" for v in (result.params.kappa, result.params.tau))
    for needle in ["circle", f"| params.kappa | {kappa} |", f"| params.tau | {tau} |", "| tolerance |", "search_steps",
                   "hit_step", "C0", "| radius |", "| omega |", str(urdf), "joint1", f"| version: dep_arm | {dep_arm.__version__} |",
                   f"| version: rerun-sdk | {rr.__version__} |", "0.4285714285714286"]:
        assert needle in text, needle


def test_candidates_are_static_strips_in_dep_and_world(urdf, tmp_path):
    result = make_result(urdf)
    candidates = make_candidates(result)
    out = record_search(result, tmp_path / "r.rrd", JOINTS, candidates=candidates)
    summary = read_summary(out)
    for c in candidates:
        for space in ("dep", "ee"):
            entity = f"/search/candidates/{space}/{c.index}"
            assert rows(out, entity, "LineStrips3D:strips") == 1
            assert len(list(RrdReader(out).stream().filter(content=entity, is_static=False))) == 0
    assert len([k for k in summary if k.startswith("/search/candidates/")]) == 2 * len(candidates)


def test_candidate_path_rejects_mismatched_shapes():
    with pytest.raises(ValueError, match="ee"):
        CandidatePath(index=1, x=np.zeros((5, 2)), ee=np.zeros((4, 3)))
    with pytest.raises(ValueError, match="index"):
        CandidatePath(index=0, x=np.zeros((5, 2)), ee=np.zeros((5, 3)))


def test_unknown_joint_name_is_a_recording_error_that_lists_the_urdf_joints(urdf, tmp_path):
    with pytest.raises(RecordingError, match="joint1, joint2"):
        record_search(make_result(urdf), tmp_path / "r.rrd", ["joint1", "elbow"])
    with pytest.raises(RecordingError, match="2 joints"):
        record_search(make_result(urdf), tmp_path / "r.rrd", ["joint1"])
    assert list(tmp_path.iterdir()) == ([] if urdf == REPO_URDF else [urdf])


def test_mesh_uris_resolve_through_package_dirs(tmp_path):
    pkg = tmp_path / "share" / "toy_arm" / "meshes"
    pkg.mkdir(parents=True)
    (pkg / "bar.stl").write_text(
        "solid bar\n facet normal 0 0 1\n  outer loop\n   vertex 0 0 0\n   vertex 0.5 0 0\n   vertex 0 0.04 0\n"
        "  endloop\n endfacet\nendsolid bar\n")
    urdf = tmp_path / "mesh_arm.urdf"
    urdf.write_text(PLANAR_URDF.replace('<box size="0.5 0.04 0.02"/>', '<mesh filename="package://toy_arm/meshes/bar.stl"/>'))
    out = record_search(make_result(urdf), tmp_path / "m.rrd", JOINTS, package_dirs=[tmp_path / "share"])
    meshes = RrdReader(out).stream().filter(content="/world/**", components=["Asset3D:blob", "Mesh3D:vertex_positions"])
    assert sum(chunk.num_rows for chunk in meshes) == 2


# --- writing safely -------------------------------------------------------------------------


def test_a_failure_mid_write_leaves_neither_the_file_nor_a_temporary(urdf, tmp_path, monkeypatch):
    target = tmp_path / "out" / "r.rrd"

    def boom(*args, **kwargs):
        raise RuntimeError("disk on fire")

    monkeypatch.setattr(recording_search, "_log_series", boom)
    with pytest.raises(RecordingWriteError, match="disk on fire"):  # rerun reports a dead writer so
        record_search(make_result(urdf), target, JOINTS)
    assert list(target.parent.iterdir()) == []


def test_a_file_that_does_not_read_back_is_not_renamed_into_place(urdf, tmp_path, monkeypatch):
    def unreadable(path):
        assert path.is_file() and path.name.startswith(".r.")  # the temporary, complete on disk
        raise RecordingError("does not read back")

    monkeypatch.setattr(recording_files, "check_readable", unreadable)
    with pytest.raises(RecordingError, match="does not read back"):
        record_search(make_result(urdf), tmp_path / "r.rrd", JOINTS)
    assert [p for p in tmp_path.iterdir() if p.suffix == ".rrd"] == []


def test_a_failed_rewrite_keeps_the_previous_recording(urdf, tmp_path, monkeypatch):
    target = tmp_path / "r.rrd"
    record_search(make_result(urdf), target, JOINTS)
    before = target.read_bytes()
    monkeypatch.setattr(recording_search, "_log_search", lambda *a, **k: (_ for _ in ()).throw(OSError(28, "No space left")))
    with pytest.raises(RecordingWriteError, match="no space left on device"):
        record_search(make_result(urdf, "circle"), target, JOINTS)
    assert target.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir() if p.suffix == ".rrd" or p.name.startswith(".")) == ["r.rrd"]


def test_a_path_under_a_regular_file_is_refused_up_front(urdf, tmp_path):
    blocker = tmp_path / "not_a_folder"
    blocker.write_text("x")
    with pytest.raises(RecordingError, match="is a file, not a folder"):
        recording.prepare_path(blocker / "sub" / "r.rrd")
    with pytest.raises(RecordingError, match="not_a_folder"):
        record_search(make_result(urdf), blocker / "r.rrd", JOINTS)
    assert blocker.read_text() == "x"


def test_prepare_path_refuses_other_suffixes_and_folders(tmp_path):
    with pytest.raises(RecordingError, match=r"must end in \.rrd"):
        recording.prepare_path(tmp_path / "r.txt")
    (tmp_path / "d.rrd").mkdir()
    with pytest.raises(RecordingError, match="is a folder"):
        recording.prepare_path(tmp_path / "d.rrd")


def test_prepare_path_creates_nothing_and_the_recording_creates_its_folders(urdf, tmp_path):
    path = recording.prepare_path(tmp_path / "a" / "b" / "r.rrd")
    assert list(tmp_path.iterdir()) == []  # a request refused after the check leaves no folder
    record_search(make_result(urdf), path, JOINTS)
    assert [p.name for p in path.parent.iterdir()] == ["r.rrd"]


def test_default_path_is_task_and_utc_time_and_never_collides(tmp_path):
    from datetime import datetime, timezone

    now = datetime(2026, 12, 13, 22, 45, 1, tzinfo=timezone.utc)
    first = recording.default_recording_path("reach", tmp_path / "recordings", now=now)
    assert first.name == "reach-20261213T224501Z.rrd" and not first.parent.exists()
    first.parent.mkdir()
    first.write_bytes(b"")
    second = recording.default_recording_path("reach", tmp_path / "recordings", now=now)
    assert second.name == "reach-20261213T224501Z-1.rrd"
    second.write_bytes(b"")
    assert recording.default_recording_path("reach", tmp_path / "recordings", now=now).name == "reach-20261213T224501Z-2.rrd"


# --- reading back ---------------------------------------------------------------------------


def test_check_recording_accepts_a_recording(urdf, tmp_path):
    out = record_search(make_result(urdf), tmp_path / "r.rrd", JOINTS)
    assert check_recording(out)["/world/ee/point"] == len(make_result(urdf).rollout.x) + 1  # + the static radius and colour


def test_check_recording_refuses_missing_garbage_and_truncated_files(urdf, tmp_path):
    with pytest.raises(RecordingError, match="does not exist"):
        check_recording(tmp_path / "missing.rrd")
    garbage = tmp_path / "garbage.rrd"
    garbage.write_bytes(b"this is not a rerun file" * 100)
    with pytest.raises(RecordingError, match="not a valid rerun recording"):
        check_recording(garbage)
    good = record_search(make_result(urdf), tmp_path / "good.rrd", JOINTS).read_bytes()
    truncated = tmp_path / "truncated.rrd"
    truncated.write_bytes(good[: len(good) // 2])
    with pytest.raises(RecordingError, match="not a valid rerun recording"):
        check_recording(truncated)
