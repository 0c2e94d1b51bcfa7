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
    return SearchResult(
        task=task_obj, found=found, search_steps=tried if found else None, candidates_tried=tried,
        hit_step=outcome.hit_step, C0=C0, best_candidate=tried, x0=x0, q_start=q_start, start=ee[0],
        params=params, rollout_steps=steps, grid=Grid(2), urdf=str(urdf), ee_frame="ee_link", elapsed_s=0.5,
        rollout=rollout, candidate_best=candidate_best, candidate_hit=candidate_hit,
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


def document(path: Path, entity: str) -> str:
    (chunk,) = list(RrdReader(path).stream().filter(content=entity, components="TextDocument:text"))
    return str(chunk.to_record_batch().column("TextDocument:text")[0][0])


def description(path: Path) -> str:
    return document(path, "/description")


def positions(path: Path, entity: str) -> np.ndarray:
    (chunk,) = list(RrdReader(path).stream().filter(content=entity, components="Points3D:positions"))
    return np.array(chunk.to_record_batch().column("Points3D:positions").to_pylist()[0])


# --- contents -------------------------------------------------------------------------------


KINDS = ["reach", "circle", "not_found", "candidates"]


def record_kind(urdf: Path, tmp_path: Path, kind: str) -> tuple[SearchResult, Path]:
    """One recording of each kind a search writes: found reach and circle, not found, with candidates."""
    if kind == "not_found":
        result = make_result(urdf, tolerance=1e-9)
        assert not result.found
    else:
        result = make_result(urdf, "circle" if kind == "circle" else "reach")
    candidates = make_candidates(result, count=result.candidates_tried, every=1) if kind == "candidates" else None
    return result, record_search(result, tmp_path / f"{kind}.rrd", JOINTS, candidates=candidates)


def aggregation_policies(path: Path) -> dict[str, set[int]]:
    policies: dict[str, set[int]] = {}
    for chunk in RrdReader(path).stream().filter(components="SeriesLines:aggregation_policy"):
        column = chunk.to_record_batch().column("SeriesLines:aggregation_policy")
        policies.setdefault(chunk.entity_path, set()).update(int(v) for row in column.to_pylist() for v in row)
    return policies


@pytest.mark.parametrize("kind", KINDS)
def test_every_line_series_is_aggregated_min_max_so_zoomed_out_plots_do_not_flatten(urdf, tmp_path, kind):
    _, out = record_kind(urdf, tmp_path, kind)
    policies = aggregation_policies(out)
    series = {chunk.entity_path for chunk in RrdReader(out).stream().filter(components="SeriesLines:names")}
    assert len(series) >= 11 and set(policies) == series  # C, Ĉ, error, ε, joints: every one has a policy
    policy = rr.components.AggregationPolicy
    allowed = {int(policy.MinMax.value), int(policy.MinMaxAverage.value)}
    assert all(p and p <= allowed for p in policies.values()), policies


@pytest.mark.parametrize("kind", KINDS)
def test_every_recording_kind_animates_the_joints_over_the_steps_it_shows(urdf, tmp_path, kind):
    result, out = record_kind(urdf, tmp_path, kind)
    shown = rows(out, "/world/ee/point", "Points3D:positions", "step")
    assert shown >= 2
    for joint in JOINTS:
        assert rows(out, f"/world/tf/{joint}", "Transform3D:quaternion", "step") == shown


@pytest.mark.parametrize("kind", KINDS)
def test_every_recording_opens_with_a_headline_that_says_found_or_not(urdf, tmp_path, kind):
    result, out = record_kind(urdf, tmp_path, kind)
    text = document(out, "/headline")
    if result.found:
        assert text.startswith("**FOUND") and f"DEP step **{result.hit_step}**" in text
        assert f"Candidate **{result.search_steps}**" in text
    else:
        assert text.startswith("**NOT FOUND") and f"candidate **{result.best_candidate}**" in text
    blueprint = RrdReader(out).blueprints()
    assert len(blueprint) == 1


@pytest.mark.parametrize("task", ["reach", "circle"])
def test_recording_holds_the_arm_rollout_dep_space_and_search(urdf, tmp_path, task):
    result = make_result(urdf, task)
    T1 = len(result.rollout.x)
    out = record_search(result, tmp_path / f"{task}.rrd", JOINTS)

    assert out == (tmp_path / f"{task}.rrd").absolute() and out.is_file()
    summary = read_summary(out)
    for entity in ["/world/planar_2dof", "/world/tf/urdf_static", "/world/tf/root", "/world/ee/path",
                   "/world/start", "/dep/x/path", "/dep/bounds", "/search/chart/candidates", "/search/chart/tolerance",
                   "/search/chart/marked", "/headline", "/events", "/description"]:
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


def test_the_search_chart_puts_eps_and_the_solution_on_a_log_axis_that_holds_every_error():
    from dep_arm.recording import chart

    best = np.array([0.5, np.inf, 0.2, 0.004, 0.03])
    hit = np.array([-1, -1, -1, 12, -1])
    parts = chart.chart_geometry(best, hit, 0.01, "m", marked=4, marked_label="solution: candidate 4")
    assert chart.decades(best, 0.01) == (-3, 0)
    points, colours = parts["points"]
    assert len(points) == 4  # the non-finite error is left out
    y_eps = parts["tolerance"][0, 1]
    below = points[:, 1] > y_eps  # y grows downwards: below the ε line on screen = smaller error
    assert below.tolist() == [False, False, True, False]
    (at,), label = parts["marked"]
    assert label == "solution: candidate 4" and at[0] == pytest.approx(chart.WIDTH * 3 / 4)
    assert parts["tolerance_label"][1] == "ε = 0.01 m"
    assert (colours[2] == np.array(chart._CANDIDATE_HIT)).all()
    assert np.all((points >= 0) & (points <= [chart.WIDTH, chart.HEIGHT]))


def test_description_lists_parameters_and_versions(urdf, tmp_path):
    import dep_arm

    result = make_result(urdf, "circle")
    text = description(record_search(result, tmp_path / "c.rrd", JOINTS))
    kappa, tau = (f"{v:g}" for v in (result.params.kappa, result.params.tau))
    for needle in ["circle", f"| params.kappa | {kappa} |", f"| params.tau | {tau} |", "| tolerance |", "search_steps",
                   "hit_step", "C0", "| radius |", "| omega |", str(urdf), "joint1",
                   f"| version: dep_arm | {dep_arm.__version__} |",
                   f"| version: rerun-sdk | {rr.__version__} |", "0.4285714285714286"]:
        assert needle in text, needle


def test_candidates_are_their_closest_points_coloured_by_error_and_the_nearest_misses_as_paths(urdf, tmp_path):
    result = make_result(urdf)
    candidates = make_candidates(result, count=20)
    out = record_search(result, tmp_path / "r.rrd", JOINTS, candidates=candidates)
    summary = read_summary(out)
    closest = positions(out, "/search/candidates/ee/closest")
    # every candidate but the solution (the path drawn in full), one point each
    assert len(closest) == len([c for c in candidates if c.index != result.search_steps]) == len(candidates)
    errors = {c.index: result.candidate_best[c.index - 1] for c in candidates if not c.hit}
    nearest = sorted(errors, key=errors.get)[:recording_search.NEAREST_MISSES]
    for space in ("dep", "ee"):
        drawn = {int(k.rsplit("/", 1)[1]) for k in summary if k.startswith(f"/search/candidates/{space}/")
                 and k.rsplit("/", 1)[1].isdigit()}
        assert drawn == set(nearest)
        for index in drawn:
            assert rows(out, f"/search/candidates/{space}/{index}", "LineStrips3D:strips") == 1
            assert not list(RrdReader(out).stream().filter(content=f"/search/candidates/{space}/{index}",
                                                           is_static=False))


def test_recording_every_candidate_stays_within_twice_the_plain_recording(urdf, tmp_path):
    # Every candidate's whole path, as --record-candidates 1 would give: 300 paths of 400 steps. As
    # strips they were ~25x the plain recording; as closest points plus a few paths they add little.
    result = make_result(urdf)
    plain = record_search(result, tmp_path / "plain.rrd", JOINTS).stat().st_size
    candidates = make_candidates(result, count=result.candidates_tried, every=1)
    with_candidates = record_search(result, tmp_path / "cand.rrd", JOINTS, candidates=candidates).stat().st_size
    assert with_candidates < 2 * plain, (with_candidates, plain)


def test_a_not_found_recording_opens_at_the_best_approach_and_marks_it(urdf, tmp_path):
    result = make_result(urdf, tolerance=1e-9)
    best = int(np.argmin(np.where(np.isfinite(result.rollout.error), result.rollout.error, np.inf)))
    assert not result.found and 0 < best < len(result.rollout.x) - 1
    out = record_search(result, tmp_path / "nf.rrd", JOINTS)
    # rerun opens a file at the last step of its timeline: the shown rollout ends at the best approach
    assert rows(out, "/world/ee/point", "Points3D:positions", "step") == best + 1
    assert np.allclose(positions(out, "/world/best_approach"), result.rollout.ee[best])
    assert "/world/ee/hit" not in read_summary(out)
    (chunk,) = list(RrdReader(out).stream().filter(content="/events", components="TextLog:text"))
    batch = chunk.to_record_batch()
    assert batch.column("step").to_pylist() == [best]
    assert batch.column("TextLog:text").to_pylist()[0][0].startswith(f"best approach at step {best}")
    text = document(out, "/headline")
    assert "NOT FOUND" in text and f"DEP step **{best}**" in text and "after it the error stays between" in text


def test_a_found_recording_marks_the_hit_as_an_event_and_in_the_error_plot(urdf, tmp_path):
    result = make_result(urdf)
    out = record_search(result, tmp_path / "r.rrd", JOINTS)
    assert np.allclose(positions(out, "/world/ee/hit"), result.rollout.ee[result.hit_step])
    (chunk,) = list(RrdReader(out).stream().filter(content="/events", components="TextLog:text"))
    assert chunk.to_record_batch().column("step").to_pylist() == [result.hit_step]
    (chunk,) = list(RrdReader(out).stream().filter(content="/task/focus", components="Scalars:scalars"))
    assert chunk.to_record_batch().column("step").to_pylist() == [result.hit_step]
    (chunk,) = list(RrdReader(out).stream().filter(content="/task/tolerance", components="SeriesLines:names"))
    assert chunk.to_record_batch().column("SeriesLines:names").to_pylist() == [["tolerance ε = 0.01 m"]]


def test_markers_of_a_planar_arm_are_lifted_above_its_links_but_keep_their_position(urdf, tmp_path):
    result = make_result(urdf)
    out = record_search(result, tmp_path / "r.rrd", JOINTS)
    (chunk,) = list(RrdReader(out).stream().filter(content="/world/target", components="Transform3D:translation"))
    lift = np.array(chunk.to_record_batch().column("Transform3D:translation").to_pylist()[0][0])
    assert lift[:2].tolist() == [0.0, 0.0] and lift[2] == pytest.approx(recording_search.MARKER_LIFT)
    assert np.allclose(positions(out, "/world/target"), result.target)


def test_a_hit_while_the_joints_still_swing_is_called_transient():
    from types import SimpleNamespace

    from dep_arm.recording.focus import focus_of, headline

    error = np.array([1.0, 0.5, 0.2, 0.005])
    fast = SimpleNamespace(task=ReachTask(target=[0.5, 0.0], tolerance=0.01), kind="reach", hit_step=3, found=True,
                           search_steps=7, candidates_tried=7, robustness=None, tolerance=0.01,
                           rollout=SimpleNamespace(error=error, joint_angles=np.array(
                               [[0.0, 0.0], [1.0, -1.0], [-1.0, 1.0], [1.5, -1.5]])))
    focus = focus_of(fast)
    assert focus.transient and focus.joint_speed == pytest.approx(2.5)
    assert "Transient hit" in headline(fast, focus)
    slow = SimpleNamespace(**{**vars(fast), "rollout": SimpleNamespace(error=error, joint_angles=np.array(
        [[0.0, 0.0], [0.1, 0.0], [0.15, 0.0], [0.17, 0.0]]))})
    assert not focus_of(slow).transient and "Transient" not in headline(slow, focus_of(slow))


def test_the_coverage_recording_draws_the_arm_at_its_start_pose_top_down_with_a_colour_key(tmp_path):
    from dep_arm.coverage import coverage_map
    from dep_arm.kinematics import Arm, default_urdf_path
    from dep_arm.recording.coverage import record_coverage

    arm = Arm.from_urdf(default_urdf_path())
    cov = coverage_map(arm, [0.6, 0.3], resolution=0.2, tolerance=0.1, steps=40, grid=Grid(2, size=2))
    q_start = arm.joint_centre + arm.joint_half_range * cov.x0
    out = record_coverage(cov, str(arm.urdf_path), tmp_path / "coverage.rrd", arm.joint_names, q_start)
    for name in arm.joint_names:
        assert rows(out, f"/world/tf/{name}", "Transform3D:quaternion") == 1
    (chunk,) = list(RrdReader(out).stream().filter(content="/world/key/labels", components="Points3D:labels"))
    labels = chunk.to_record_batch().column("Points3D:labels").to_pylist()[0]
    assert labels[0] == "1 step" and labels[-1] == "not reached"
    assert document(out, "/description").startswith("**Reach-space coverage")
    assert not [c for c in RrdReader(out).stream() if not c.is_static]  # nothing on a timeline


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
    monkeypatch.setattr(recording_search, "_log_search",
                        lambda *a, **k: (_ for _ in ()).throw(OSError(28, "No space left")))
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
    third = recording.default_recording_path("reach", tmp_path / "recordings", now=now)
    assert third.name == "reach-20261213T224501Z-2.rrd"


# --- reading back ---------------------------------------------------------------------------


def test_check_recording_accepts_a_recording(urdf, tmp_path):
    out = record_search(make_result(urdf), tmp_path / "r.rrd", JOINTS)
    # + the static radius and colour
    assert check_recording(out)["/world/ee/point"] == len(make_result(urdf).rollout.x) + 1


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
