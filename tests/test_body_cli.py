"""``dep-arm body``: its JSON, its exit codes, and bad input as one clear line."""

import json
import sys
import types

import pytest
from typer.testing import CliRunner

from dep_arm.body.result import OUTCOMES
from dep_arm_cli import app
from dep_arm.errors import RecordingWriteError

runner = CliRunner()
QUICK = ["body", "--seconds", "3", "--plane", "xz", "--effort", "30", "--kappa", "2"]


def run(*args):
    return runner.invoke(app, [str(a) for a in args])


def test_body_json_has_the_summary_pushes_and_parameters():
    result = run(*QUICK, "--push", "1.5:joint2:-2", "--push", "1:0:3", "--obstacle", "joint1:0.5", "--json",
                 "--no-record")
    assert result.exit_code == 0, result.output
    out = json.loads(result.stdout)
    for key in ("sim_seconds", "wall_s", "realtime_factor", "joints", "mode", "energy_end", "pushes", "params",
                "options", "recording"):
        assert key in out
    assert out["sim_seconds"] == 3.0 and out["recording"] is None and out["mode"] in ("rest", "oscillation",
                                                                                     "rotation", "irregular")
    assert [j["name"] for j in out["joints"]] == ["joint1", "joint2"]
    assert all(j["amplitude"] >= 0 and j["frequency"] >= 0 for j in out["joints"])
    # pushes in time order, joints by name or index
    assert [(p["push"]["time"], p["push"]["joint"]) for p in out["pushes"]] == [(1.0, 0), (1.5, 1)]
    assert all(p["outcome"] in OUTCOMES for p in out["pushes"])
    assert out["params"]["tau"] == 10.0 and out["params"]["rho"] == 1e-12 and out["params"]["kappa"] == 2.0
    assert out["options"]["obstacles"] == [{"joint": 0, "angle": 0.5, "side": "above"}]


def test_body_prints_a_readable_summary():
    result = run(*QUICK, "--no-record", "--push", "1:joint1:2")
    assert result.exit_code == 0, result.output
    for text in ("real time", "joint1: amplitude", "push at 1 s on joint1"):
        assert text in result.stdout
    # the push is judged against the same run unpushed, whatever the time before it
    assert "divergence from the twin: peak" in result.stdout and "undecided" not in result.stdout
    assert result.stdout.startswith("body (dep): ")


@pytest.mark.parametrize("args, message", [
    (["--push", "1:joint3:2"], "names no joint 'joint3'"),
    (["--push", "1:5:2"], "give an index 0-1 or one of joint1, joint2"),
    (["--push", "abc"], "must be T:JOINT:NM"),
    (["--push", "1:0:nan"], "finite number"),
    (["--push", "9:0:2"], "--push = 9.0 is invalid"),
    (["--obstacle", "joint1:9"], "--obstacle = 9.0 is invalid"),
    (["--obstacle", "joint1:0.5:left"], "above|below"),
    (["--physics-hz", "1010"], "whole multiple of control_hz"),
    (["--physics-hz", "100"], "--physics-hz ≥"),
    (["--plane", "yz"], "plane = 'yz' is invalid"),
    (["--seconds", "-1"], "seconds = -1.0 is invalid"),
    (["--noise", "2"], "--noise = 2.0 is invalid"),
    (["--record", "x.rrd", "--no-record"], "cannot be combined"),
])
def test_bad_body_input_is_one_line_and_exit_2(args, message):
    result = run(*QUICK[:3], *args, "--no-record" if "--no-record" not in args else "--json")
    assert result.exit_code == 2, result.output
    assert message in result.stderr and "Traceback" not in result.output
    assert len(result.stderr.strip().splitlines()) == 1


def test_an_unwritable_recording_keeps_the_result_and_exits_74(monkeypatch, tmp_path):
    def record_body(result, path, arm):
        raise RecordingWriteError(f"cannot write {path}: no space left on device")

    monkeypatch.setitem(sys.modules, "dep_arm.recording.body", types.SimpleNamespace(record_body=record_body))
    result = run(*QUICK, "--json", "--record", tmp_path / "b.rrd")
    assert result.exit_code == 74
    out = json.loads(result.stdout)
    assert out["recording"] is None and "no space left" in out["recording_error"] and out["sim_seconds"] == 3.0


def test_a_written_recording_is_reported(monkeypatch, tmp_path):
    def record_body(result, path, arm):  # as recording.body's writer: missing folders are created on writing
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_bytes(b"rrd")
        return path

    monkeypatch.setitem(sys.modules, "dep_arm.recording.body", types.SimpleNamespace(record_body=record_body))
    monkeypatch.chdir(tmp_path)
    result = run(*QUICK, "--json")
    assert result.exit_code == 0, result.output
    recording = json.loads(result.stdout)["recording"]
    assert "recordings/body-" in recording and recording.endswith(".rrd")


@pytest.mark.parametrize("parse", ["push", "obstacle"])
def test_any_push_or_obstacle_text_parses_or_says_why(parse):
    from hypothesis import given, settings
    from hypothesis import strategies as st

    from dep_arm_cli.body import parse_obstacle, parse_push
    from dep_arm.errors import ParameterError

    names = ["joint1", "joint2"]
    parts = st.one_of(st.text(max_size=6), st.sampled_from(names + ["0", "1", "2", "-1", "nan", "inf", "1e400", "2.5",
                                                                    "above", "below"]))

    @settings(max_examples=200, deadline=None)
    @given(st.lists(parts, min_size=0, max_size=4))
    def check(pieces):
        text = ":".join(pieces)
        try:
            value = parse_push(text, names, 0.05) if parse == "push" else parse_obstacle(text, names)
        except ParameterError as error:
            assert f"--{parse}" in str(error)
        else:
            assert 0 <= value.joint < 2

    check()


def test_body_summary_gives_a_frequency_only_when_resolved_and_energy_relative_to_the_start():
    import re

    out = json.loads(run(*QUICK, "--no-record", "--json").stdout)
    assert {"setup", "simulation", "total"} <= set(out["timings"])
    text = run(*QUICK, "--no-record").stdout
    window = 3.0  # the run is shorter than the 10 s summary window: W is the whole run
    assert f"mode over the last {window:g} s" in text
    for joint in out["joints"]:
        line = next(line for line in text.splitlines() if line.strip().startswith(joint["name"] + ":"))
        if joint["amplitude"] < 0.02:
            assert "at rest" in line
        elif joint["frequency"] * window >= 2:
            assert f"dominant frequency {joint['frequency']:.3f} Hz (bins of 1/W = 0.333 Hz, W = 3 s)" in line
        else:
            assert "not resolved: slower than 1/W = 0.333 Hz (W = 3 s" in line and "Hz, W" not in line
    energy = re.search(r"energy at the end, relative to the start \(the arm at rest in its initial pose, (\S+) J "
                       r"on the model's scale\): (\S+) J = kinetic (\S+) J \+ potential (\S+) J", text)
    assert energy, text
    start, change, kinetic, potential = (float(v) for v in energy.groups())
    assert change == pytest.approx(kinetic + potential, rel=1e-3, abs=1e-3)
    assert start + change == pytest.approx(out["energy_end"], rel=1e-3, abs=1e-3)
