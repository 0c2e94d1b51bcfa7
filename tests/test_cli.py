"""The dep-arm command: JSON contract, exit codes, and every bad input as a clear message."""

import json
import os
import subprocess
import sys

import pytest
from typer.testing import CliRunner

from dep_arm_cli import app

runner = CliRunner()
# small, quick, succeeds (its own DEP params)
FAST = ["--grid-size", "3", "--steps", "400", "--kappa", "2", "--tau", "10"]
REACH = ["reach", "--start", "0.6,0.3", "--target", "-0.6,-0.3", "--tolerance", "0.02", *FAST]


def run(*args):
    return runner.invoke(app, [str(a) for a in args])


def test_reach_json_is_exactly_one_object_on_stdout(tmp_path):
    result = run(*REACH, "--json", "--record", tmp_path / "r.rrd")
    assert result.exit_code == 0, result.output
    out = json.loads(result.stdout)
    assert out["task"] == "reach" and out["found"] and out["search_steps"] == 36
    assert out["recording"] == str(tmp_path / "r.rrd") and (tmp_path / "r.rrd").stat().st_size > 0


def test_a_search_that_finds_nothing_exits_1_with_found_false_and_still_records(tmp_path):
    result = run(*REACH[:-4], "--grid-size", "2", "--steps", "50", "--tolerance", "1e-9", "--json",
                 "--record", tmp_path / "none.rrd")
    assert result.exit_code == 1
    out = json.loads(result.stdout)
    assert out["found"] is False and out["search_steps"] is None and out["candidates_tried"] == 16
    assert (tmp_path / "none.rrd").exists()


def test_circle_json_adds_radius_omega_and_mse(tmp_path):
    result = run("circle", "--start", "0.6,0.3", "--radius", "0.6", "--grid-size", "4", "--steps", "3000",
                 "--json", "--no-record")
    assert result.exit_code == 0, result.output
    out = json.loads(result.stdout)
    assert out["found"] and out["radius"] == 0.6 and out["mse_at_hit"] < 0.01 and out["recording"] is None


def test_the_default_recording_goes_to_recordings_with_a_timestamp(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    result = run(*REACH)
    assert result.exit_code == 0, result.output
    files = list((tmp_path / "recordings").glob("reach-*.rrd"))
    assert len(files) == 1 and str(files[0].name) in result.stdout


def test_arm_describes_joints_limits_and_reach():
    result = run("arm", "--json")
    assert result.exit_code == 0
    info = json.loads(result.stdout)
    assert [j["name"] for j in info["joints"]] == ["joint1", "joint2"]
    assert info["ee_frame"] == "ee_link" and info["reach_range"][1] == pytest.approx(1.0)
    assert "reach: 0.000 to 1.000 m" in run("arm").stdout


def write(tmp_path, name, text):
    path = tmp_path / name
    path.write_text(text)
    return path


FIXED_ONLY = """<robot name="r"><link name="a"/><link name="b"/>
<joint name="j" type="fixed"><parent link="a"/><child link="b"/></joint></robot>"""


@pytest.mark.parametrize(
    "args, message",
    [
        (["reach", "--start", "1.5,0", "--target", "0.5,0.5"], "start position (1.5, 0, 0) m is out of reach"),
        (["reach", "--start", "0.6,0.3", "--target", "0,1.2"], "target position (0, 1.2, 0) m is out of reach"),
        (["reach", "--start", "0.6,0.3", "--target", "0.5,0,0.2"], "off the arm's plane"),
        (["reach", "--start", "0.6,x", "--target", "0.5,0.5"], "is not a position"),
        (["reach", "--start", "0.6,0.3", "--target", "0.5,0.5", "--tolerance", "0"], "tolerance = 0.0 is invalid"),
        (["reach", "--start", "0.6,0.3", "--target", "0.5,0.5", "--tolerance", "nan"], "tolerance = nan is invalid"),
        (["reach", "--start", "0.6,0.3", "--target", "0.5,0.5", "--steps", "0"], "steps"),
        (["reach", "--start", "0.6,0.3", "--target", "0.5,0.5", "--tau", "-1"], "tau = -1.0 is invalid"),
        (["reach", "--start", "0.6,0.3", "--target", "0.5,0.5", "--urdf", "/no/such.urdf"], "URDF file not found"),
        (["reach", "--start", "0.6,0.3", "--target", "0.5,0.5", "--ee-frame", "hand"],
         "unknown end-effector frame 'hand'"),
        (["circle", "--start", "0.6,0.3", "--radius", "1.5"], "radius 1.5 m is outside what the arm can trace"),
        (["circle", "--start", "0.6,0.3", "--radius", "-0.2"], "radius = -0.2 is invalid"),
        (["circle", "--start", "0.6,0.3", "--radius", "inf"], "radius = inf is invalid"),
        (["circle", "--start", "0.6,0.3", "--radius", "0.5", "--omega", "0"], "omega = 0.0 is invalid"),
    ],
)
def test_bad_input_gets_a_clear_message_and_a_nonzero_exit_without_traceback(args, message, tmp_path):
    result = run(*args, "--no-record")
    assert result.exit_code == 2, result.output
    assert message in " ".join(result.output.split()) or message in result.output
    assert "Traceback" not in result.output
    assert result.exception is None or isinstance(result.exception, SystemExit)


def test_a_malformed_urdf_says_why(tmp_path):
    bad = write(tmp_path, "bad.urdf", "<robot name='r'><link name='a'/><joint name='j' type='revolute'>")
    result = run("reach", "--start", "0.6,0.3", "--target", "0.5,0.5", "--urdf", bad, "--no-record")
    assert result.exit_code == 2 and "error:" in result.output and "Traceback" not in result.output


def test_an_arm_without_actuated_joints_is_refused(tmp_path):
    result = run("arm", "--urdf", write(tmp_path, "fixed.urdf", FIXED_ONLY))
    assert result.exit_code == 2 and "actuated" in result.output


def test_an_unwritable_recording_path_fails_before_searching(tmp_path):
    blocker = write(tmp_path, "file", "not a folder")
    result = run(*REACH, "--record", blocker / "r.rrd")
    assert result.exit_code == 2 and "error:" in result.output and str(blocker) in result.output
    assert not (blocker.parent / "r.rrd").exists()


def test_view_refuses_a_missing_or_corrupt_recording(tmp_path):
    assert run("view", tmp_path / "missing.rrd").exit_code == 2
    garbage = write(tmp_path, "garbage.rrd", "this is not a recording")
    result = run("view", garbage)
    assert result.exit_code == 2 and "not a valid rerun recording" in result.output


def test_view_without_a_display_says_how_to_view_instead(tmp_path, monkeypatch):
    path = tmp_path / "r.rrd"
    assert run(*REACH, "--record", path).exit_code == 0
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    result = run("view", path)
    assert result.exit_code == 2 and "--web" in result.output


def test_help_and_import_stay_light():
    code = ("import sys, dep_arm, dep_arm_cli; heavy = {'pinocchio', 'rerun', 'yourdfpy', 'numba', 'ray', "
            "'pyarrow'} & set(sys.modules);"
            "print(sorted(heavy))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"
    env = dict(os.environ)
    help_run = subprocess.run([sys.executable, "-m", "dep_arm_cli", "--help"], capture_output=True, text=True, env=env)
    assert help_run.returncode == 0 and "reach" in help_run.stdout and "sweep" in help_run.stdout
