"""The Python front door (dep_arm.reach, circle, find_c0, reach_map, paper_arm): the names never clash
with subpackages, the checks are the command line's, and a recording is the CLI's recording."""

import json
import subprocess
import sys

import numpy as np
import pytest
from typer.testing import CliRunner

import dep_arm
from dep_arm.errors import OutOfReachError, OutputNotWritten, ParameterError
from dep_arm.params import DepParams
from dep_arm.search.grid import Grid
from dep_arm_cli import app

FRONT_DOOR = ("reach", "circle", "find_c0", "reach_map", "paper_arm", "load_arm", "reach_task")
# A small, quick problem that succeeds (as tests/test_cli.py's FAST): the CLI and the API must agree on it.
CLI_FAST = ["--grid-size", "3", "--steps", "400", "--kappa", "2", "--tau", "10"]
FAST = dict(grid=Grid(2, 3), steps=400, params=DepParams(kappa=2.0, tau=10.0))
START, TARGET = (0.6, 0.3), (-0.6, -0.3)


def cli(*args):
    return CliRunner().invoke(app, [str(a) for a in args])


def test_no_public_name_of_dep_arm_is_also_a_subpackage_or_module():
    import pkgutil

    modules = {info.name for info in pkgutil.iter_modules(dep_arm.__path__)}
    assert {"search", "coverage", "body", "api"} <= modules  # the listing sees the subpackages
    assert set(dep_arm.__all__) & modules == set()


def test_the_front_door_names_are_callables_every_time_also_after_importing_every_module():
    # In a fresh interpreter: before anything else, then after importing every module of dep_arm,
    # `from dep_arm import NAME` must give the function (a subpackage import sets the package's
    # attribute of its name, which is how `from dep_arm import search` used to return a module).
    code = f"""
import importlib, pkgutil, types
names = {FRONT_DOOR!r}
def check(when):
    import dep_arm
    for name in names:
        value = getattr(__import__("dep_arm", fromlist=[name]), name)
        assert callable(value) and not isinstance(value, types.ModuleType), (when, name, value)
check("before")
import dep_arm
for info in pkgutil.walk_packages(dep_arm.__path__, "dep_arm."):
    importlib.import_module(info.name)
check("after")
from dep_arm import reach, circle, find_c0, reach_map, paper_arm
from dep_arm.search.search import search
import dep_arm.search
assert callable(reach) and reach is dep_arm.reach and dep_arm.search.search.search is search
print("ok")
"""
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert run.returncode == 0, run.stderr
    assert run.stdout.strip() == "ok"


def test_importing_the_front_door_loads_no_heavy_library():
    code = ("import sys, dep_arm; from dep_arm import reach, circle, find_c0, reach_map, paper_arm, CircleTask; "
            "print(sorted({'numba', 'pinocchio', 'rerun', 'ray', 'pyarrow', 'matplotlib'} & set(sys.modules)))")
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert run.returncode == 0, run.stderr
    assert run.stdout.strip() == "[]"


def test_paper_arm_is_the_two_link_planar_arm():
    arm = dep_arm.paper_arm()
    assert arm.joint_names == ["joint1", "joint2"]
    assert arm.reach_range[1] == pytest.approx(1.0)
    np.testing.assert_allclose(arm.fk([0.0, 0.0]), [1.0, 0.0, 0.0], atol=1e-12)


def test_a_circle_task_without_an_axis_takes_the_arm_s_first_joint_the_same_bits_as_the_cli_s(arm):
    from dep_arm.search.search import make_circle_task, start_pose
    from dep_arm.tasks import CircleTask, for_arm

    task = CircleTask(radius=0.6)
    assert not task.has_axis
    bound = for_arm(task, arm)
    cli_task = make_circle_task(arm, start_pose(arm, START), 0.6)
    for name in ("radius", "tolerance", "driver"):
        assert getattr(bound, name) == getattr(cli_task, name), name
    assert bound.axis_origin.tobytes() == cli_task.axis_origin.tobytes()
    assert bound.axis_dir.tobytes() == cli_task.axis_dir.tobytes()
    assert for_arm(bound, arm) is bound  # a task with its axis keeps it


def test_a_circle_task_with_half_an_axis_or_scored_before_it_has_one_is_refused_by_name():
    from dep_arm.tasks import CircleTask

    with pytest.raises(ParameterError, match="axis_dir = None is invalid: must be given with axis_origin"):
        CircleTask(radius=0.6, axis_origin=(0, 0, 0))
    with pytest.raises(ParameterError, match="axis_dir = \\[0.0, 0.0, 0.0\\] is invalid: must be a non-zero"):
        CircleTask(radius=0.6, axis_origin=(0, 0, 0), axis_dir=(0, 0, 0))
    with pytest.raises(ParameterError, match="axis_origin = None is invalid: is not set yet"):
        CircleTask(radius=0.6).radial_distance(np.zeros((2, 3)))


def test_an_unreachable_target_is_refused_with_the_cli_s_message_before_any_search(monkeypatch):
    import dep_arm.runs

    def no_search(*args, **kwargs):
        raise AssertionError("the search ran")

    monkeypatch.setattr(dep_arm.runs, "run_search", no_search)
    with pytest.raises(OutOfReachError) as refused:
        dep_arm.reach(START, (2.0, 2.0))
    command = cli("reach", "--start", "0.6,0.3", "--target", "2,2", "--no-record")
    assert command.exit_code == 2
    assert str(refused.value).startswith("target position (2, 2, 0) m is out of reach")
    assert str(refused.value) in command.output.replace("\n", " ")
    from dep_arm.tasks import ReachTask

    with pytest.raises(OutOfReachError, match="^target position"):
        dep_arm.find_c0(ReachTask(target=(2.0, 2.0)), START)


def test_a_radius_the_arm_cannot_trace_is_refused_with_the_cli_s_message(monkeypatch):
    import dep_arm.search.search
    from dep_arm.tasks import CircleTask

    # The refusal comes from the checks, before any search (run_setup is the search that was checked).
    monkeypatch.setattr(dep_arm.search.search, "run_setup", lambda *a, **k: pytest.fail("the search ran"))
    with pytest.raises(OutOfReachError) as refused:
        dep_arm.circle(START, 5.0)
    command = cli("circle", "--start", "0.6,0.3", "--radius", "5", "--no-record")
    assert command.exit_code == 2 and str(refused.value) in command.output.replace("\n", " ")
    with pytest.raises(OutOfReachError, match="radius 5 m is outside"):
        dep_arm.find_c0(CircleTask(radius=5.0), START)


@pytest.mark.parametrize("call, match", [
    (lambda: dep_arm.reach(START, TARGET, steps=0), "steps = 0 is invalid"),
    (lambda: dep_arm.reach(START, TARGET, engine="gpu"), "engine = 'gpu' is invalid"),
    (lambda: dep_arm.reach(START, TARGET, objective="best"), "objective = 'best' is invalid"),
    (lambda: dep_arm.reach(START, TARGET, robust=True), "robust = True is invalid"),
    (lambda: dep_arm.reach(START, TARGET, record=3), "record = 3 is invalid"),
    (lambda: dep_arm.reach(START, TARGET, record_candidates=5), "record_candidates = 5 is invalid"),
    (lambda: dep_arm.reach(START, TARGET, arm=3.0), "arm = 3.0 is invalid"),
    (lambda: dep_arm.reach((0.0, 0.0, 5.0), TARGET), "start position"),
    (lambda: dep_arm.find_c0("reach", START), "task = 'reach' is invalid"),
    (lambda: dep_arm.load_arm("a.urdf", robot="panda"), "robot = 'panda' is invalid"),
])
def test_bad_input_is_refused_in_one_line_naming_it(call, match):
    with pytest.raises((ParameterError, OutOfReachError), match=match) as refused:
        call()
    assert "\n" not in str(refused.value)


def test_reach_gives_the_cli_s_answer_and_records_it_where_asked(tmp_path):
    from dep_arm.recording import read_summary

    result = dep_arm.reach(START, TARGET, tolerance=0.02, record=tmp_path / "r.rrd", robust=4, **FAST)
    command = cli("reach", "--start", "0.6,0.3", "--target=-0.6,-0.3", "--tolerance", "0.02", *CLI_FAST,
                  "--robust", "4", "--json", "--no-record")
    assert command.exit_code == 0, command.output
    expected = json.loads(command.stdout)
    got = result.to_json()
    for key in ("found", "search_steps", "hit_step", "C0", "initial_state", "best_candidate", "robustness"):
        assert got[key] == expected[key], key
    assert result.found and result.recording == str(tmp_path / "r.rrd")
    assert "/meta/complete" in read_summary(result.recording)


def test_record_true_writes_into_recordings_of_the_working_directory(tmp_path, monkeypatch):
    from dep_arm.tasks import CircleTask

    monkeypatch.chdir(tmp_path)
    result = dep_arm.find_c0(CircleTask(radius=0.6), START, grid=Grid(2, 4), steps=3000, record=True)
    files = list((tmp_path / "recordings").glob("circle-*.rrd"))
    assert result.found and len(files) == 1 and result.recording == str(files[0].resolve())
    command = cli("circle", "--start", "0.6,0.3", "--radius", "0.6", "--grid-size", "4", "--steps", "3000",
                  "--json", "--no-record")
    assert json.loads(command.stdout)["search_steps"] == result.search_steps


def test_a_recording_that_cannot_be_written_raises_with_the_result_attached(tmp_path, monkeypatch):
    import dep_arm.recording
    from dep_arm.errors import RecordingWriteError

    def full_disk(*args, **kwargs):
        raise RecordingWriteError("could not write the recording: no space left on device")

    monkeypatch.setattr(dep_arm.recording, "record_search", full_disk)
    with pytest.raises(OutputNotWritten, match="no space left on device") as failed:
        dep_arm.reach(START, TARGET, tolerance=0.02, record=tmp_path / "r.rrd", **FAST)
    assert failed.value.result.found and failed.value.result.recording is None
    assert not (tmp_path / "r.rrd").exists()


def test_reach_map_is_dep_arm_coverage_and_writes_files_only_when_given_a_folder(tmp_path):
    small = dict(resolution=0.1, grid=Grid(2, 3), steps=400)
    cov = dep_arm.reach_map(START, **small)
    assert 0 < cov.fraction <= 1 and list(tmp_path.iterdir()) == []
    written = dep_arm.reach_map(START, out=tmp_path / "map", record=False, **small)
    summary = json.loads((tmp_path / "map" / "coverage.json").read_text())
    assert written.fraction == cov.fraction == summary["coverage"]
    assert sorted(p.name for p in (tmp_path / "map").iterdir()) == ["coverage.json", "coverage.png"]
    command = cli("coverage", "--start", "0.6,0.3", "--resolution", "0.1", "--grid-size", "3", "--steps", "400",
                  "--out", tmp_path / "cli", "--no-record", "--json")
    assert command.exit_code == 0, command.output
    assert json.loads(command.stdout)["coverage"] == cov.fraction
