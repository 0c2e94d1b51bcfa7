"""Nothing hangs, nothing lies, nothing is left half-written: the CLI under bad input, faults and signals.

Each group of the failure contract (docs/cli.md "Failure behaviour") has its tests here: exit codes
0/1/2/70/74/130/143, one line on stderr and never a traceback, strict JSON, no partial files, a
recording that is complete or refused, and prompt exits on SIGINT and SIGTERM.
"""

from __future__ import annotations

import errno
import json
import math
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from typer.testing import CliRunner

from dep_arm_cli import app

runner = CliRunner()
REPO = Path(__file__).resolve().parents[1]
START = ["--start", "0.6,0.3"]
REACH = ["reach", *START, "--target", "-0.6,-0.3", "--tolerance", "0.02", "--grid-size", "3", "--steps", "400",
         "--kappa", "2", "--tau", "10"]
CIRCLE = ["circle", *START, "--radius", "0.5", "--grid-size", "3", "--steps", "400"]


def run(*args):
    return runner.invoke(app, [str(a) for a in args])


def strict(text: str):
    """json.loads that refuses NaN and Infinity, as strict parsers do."""
    def refuse(token):
        raise ValueError(f"non-standard JSON token {token}")
    return json.loads(text, parse_constant=refuse)


def one_line_error(result) -> str:
    lines = [line for line in result.stderr.splitlines() if line.strip()]
    assert "Traceback" not in result.output, result.output
    assert lines and lines[-1].startswith("error: "), result.stderr
    return lines[-1]


# --------------------------------------------------------------------------- 1. faults while writing


def _full_disk(*args, **kwargs):
    raise OSError(errno.ENOSPC, "No space left on device")


def test_a_recording_that_cannot_be_written_keeps_the_result_and_leaves_nothing(tmp_path, monkeypatch):
    from dep_arm.recording import search as recording_search

    monkeypatch.setattr(recording_search, "_log_search", _full_disk)
    result = run(*REACH, "--json", "--record", tmp_path / "r.rrd")
    assert result.exit_code == 74
    out = strict(result.stdout)
    assert out["found"] and out["search_steps"] == 36 and out["recording"] is None
    assert "no space left on device" in out["recording_error"]
    assert "no space left on device" in one_line_error(result)
    assert list(tmp_path.iterdir()) == []


def _no_partial(folder: Path) -> list[str]:
    return [p.name for p in folder.rglob("*") if ".partial" in p.name]


def test_coverage_on_a_real_full_disk_ends_with_exit_74_and_no_partial_file(full_disk):
    # rerun 0.41's own file sink deadlocks on ENOSPC (its writer dies, disconnect waits forever, SIGTERM
    # cannot stop it); the recording's bytes are written by dep_arm, so a full disk is an error at once.
    disk = full_disk(free=200_000)  # the figure fits, the recording does not
    done = subprocess.run([sys.executable, "-m", "dep_arm_cli", "coverage", *START, "--steps", "200", "--out",
                           str(disk / "c"), "--json"], capture_output=True, text=True, timeout=300)
    assert done.returncode == 74, done.stderr
    out = strict(done.stdout)
    assert out["recording"] is None and "no space left on device" in out["recording_error"]
    assert "no space left on device" in done.stderr.strip().splitlines()[-1]
    assert _no_partial(disk) == [] and not (disk / "c" / "coverage.rrd").exists()


def test_a_recording_on_a_real_full_disk_is_exit_74_with_the_result_and_no_file(full_disk):
    disk = full_disk(free=4096)
    done = subprocess.run([sys.executable, "-m", "dep_arm_cli", *REACH, "--record", str(disk / "r.rrd"), "--json"],
                          capture_output=True, text=True, timeout=300)
    assert done.returncode == 74, done.stderr
    out = strict(done.stdout)
    assert out["found"] and out["recording"] is None and "no space left on device" in out["recording_error"]
    assert _no_partial(disk) == [] and not (disk / "r.rrd").exists()


def test_coverage_prints_its_map_when_a_file_cannot_be_written(tmp_path, monkeypatch):
    from dep_arm.coverage import figures

    monkeypatch.setattr(figures, "plot_coverage", _full_disk)
    result = run("coverage", *START, "--resolution", "0.1", "--steps", "50", "--no-record", "--out", tmp_path / "o",
                 "--json")
    assert result.exit_code == 74
    out = strict(result.stdout)
    assert out["figure"] is None and "no space left on device" in out["figure_error"] and 0 < out["coverage"] <= 1
    assert sorted(p.name for p in (tmp_path / "o").iterdir()) == ["coverage.json"]  # no partial PNG


def test_a_urdf_that_cannot_be_written_is_an_output_error_with_nothing_left(tmp_path, monkeypatch):
    monkeypatch.setattr(os, "fsync", _full_disk)
    result = run("urdf", "planar", "--links", "0.5,0.5", "--out", tmp_path / "arm.urdf")
    assert result.exit_code == 74 and "no space left on device" in one_line_error(result)
    assert list(tmp_path.iterdir()) == []


@pytest.mark.skipif(not Path("/dev/full").exists(), reason="needs /dev/full")
def test_stdout_on_a_full_device_is_exit_74_with_one_line():
    with open("/dev/full", "w") as full:
        done = subprocess.run([sys.executable, "-m", "dep_arm_cli", "arm", "--json"], stdout=full,
                              stderr=subprocess.PIPE, text=True, timeout=120)
    assert done.returncode == 74, done.stderr
    assert done.stderr.strip() == "error: cannot write to standard output: no space left on device"


# --------------------------------------------------------------------------- 2. bounded memory


def test_coverage_of_a_3_joint_arm_uses_the_sobol_candidates_and_refuses_the_full_grid(tmp_path):
    urdf = REPO / "urdf" / "planar_3dof" / "planar_3dof.urdf"
    result = run("coverage", "--urdf", urdf, *START, "--resolution", "0.1", "--steps", "30", "--no-record",
                 "--out", tmp_path, "--json")
    assert result.exit_code == 0, result.output
    assert strict(result.stdout)["grid"]["sampler"] == "sobol"
    refused = run("coverage", "--urdf", urdf, *START, "--sampler", "grid", "--no-record", "--out", tmp_path / "g")
    assert refused.exit_code == 2 and "134,217,728" not in refused.stderr  # the count, shown as 8^9
    assert "more than a search can hold" in one_line_error(refused) and not (tmp_path / "g").exists()


@pytest.mark.parametrize("args, says", [
    (["coverage", *START, "--resolution", "1e-5"], "would need 4e+10 cells"),
    (["coverage", *START, "--resolution", "1e-300"], "cells"),
    (["reach", *START, "--target", "0,0.5", "--grid-size", "100000"], "100000^4 candidates"),
    (["reach", *START, "--target", "0,0.5", "--sampler", "random", "--candidates", "1000000000000"],
     "more than a search can hold"),
    (["experiment", "attractors", "--resolution", "100000"], "DEP rollouts"),
])
def test_absurd_costs_are_refused_up_front_with_the_estimate(tmp_path, args, says):
    result = run(*args, "--out" if args[0] != "reach" else "--no-record",
                 *([tmp_path / "o"] if args[0] != "reach" else []))
    assert result.exit_code == 2 and says in one_line_error(result)
    assert not (tmp_path / "o").exists()


# --------------------------------------------------------------------------- 3. signals


def _default_signals() -> None:
    """SIGINT as a terminal gives it: a test run started in the background (``pytest &``) has it ignored,
    and a command that inherits that ignores Ctrl-C as Python does."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def _start(*args, **kwargs):
    return subprocess.Popen([sys.executable, "-m", "dep_arm_cli", *map(str, args)], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, preexec_fn=_default_signals, **kwargs)


def _thread_names(pid: int) -> list[str]:
    names = []
    for tid in os.listdir(f"/proc/{pid}/task"):
        try:
            names.append(Path(f"/proc/{pid}/task/{tid}/comm").read_text().strip())
        except OSError:  # the thread ended meanwhile
            pass
    return names


def _wait_for_kernel_thread(proc, hang_guard_s: float = 300.0) -> None:
    """Wait until the command computes in its kernel worker thread (named, as the OS shows it, by
    dep_arm._interrupt): an observable event, whatever the load, instead of a guessed sleep."""
    from dep_arm._interrupt import WORKER_NAME

    deadline = time.monotonic() + hang_guard_s
    while proc.poll() is None and time.monotonic() < deadline:
        if WORKER_NAME in _thread_names(proc.pid):
            return
        time.sleep(0.02)
    raise AssertionError(f"no {WORKER_NAME} thread within {hang_guard_s} s (exit {proc.poll()})")


@pytest.mark.skipif(not Path("/proc/self/task").is_dir(), reason="finds the kernel thread in /proc (Linux)")
@pytest.mark.parametrize("sig, code, last", [(signal.SIGINT, 130, "interrupted"), (signal.SIGTERM, 143, "terminated")])
def test_a_signal_stops_a_long_search_at_once(sig, code, last):
    # A search that cannot end for hours: 1.6e7 candidates of 10^9 steps, a tolerance nothing meets.
    # (The paper's 4,096 no longer do: every DEP state repeats within those steps, and the not-found
    # path is the compiled replay, so that search ends in about a second.) The signal is sent once the
    # search computes in its worker (the start's IK first, its kernel compiled there on a cold cache,
    # then the search); the exit must not wait for it. How fast it is, is bench/bench_sweep_stop.py's
    # measure; here a hang-guard far below the search's hours and far above any load's delay.
    proc = _start("reach", *START, "--target", "-0.5,0.5", "--tolerance", "1e-12", "--steps", "1000000000",
                  "--sampler", "random", "--candidates", "16000000", "--no-record")
    try:
        _wait_for_kernel_thread(proc)
        proc.send_signal(sig)
        _, err = proc.communicate(timeout=30)
    finally:
        proc.kill()
    assert proc.returncode == code and "Traceback" not in err
    assert err.strip().splitlines()[-1] == last, err


def _port_free(port: int) -> bool:
    with socket.socket() as s:
        s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            s.bind(("127.0.0.1", port))
            return True
        except OSError:
            return False


def test_stopping_view_web_stops_its_server_too(tmp_path):
    path = tmp_path / "r.rrd"
    assert run(*REACH, "--record", path).exit_code == 0
    if not _port_free(9090):
        pytest.skip("port 9090 (rerun's web viewer) is taken on this machine")
    proc = _start("view", path, "--web")
    deadline = time.monotonic() + 120  # a hang-guard: the event waited for is the port taken
    while _port_free(9090) and time.monotonic() < deadline and proc.poll() is None:
        time.sleep(0.2)
    if _port_free(9090):
        proc.kill()
        pytest.skip(f"rerun's web viewer did not start here: {proc.communicate()[1][-300:]}")
    proc.send_signal(signal.SIGTERM)
    proc.communicate(timeout=60)
    assert proc.returncode == 143
    deadline = time.monotonic() + 60  # a hang-guard: the event waited for is the port free again
    while not _port_free(9090) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert _port_free(9090)  # the next `view --web` can start


def test_an_interrupted_recording_leaves_no_partial_file(tmp_path, monkeypatch):
    from dep_arm.recording import search as recording_search

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(recording_search, "_log_series", interrupted)
    result = run(*REACH, "--record", tmp_path / "r.rrd")
    assert result.exit_code == 130 and list(tmp_path.iterdir()) == []


# --------------------------------------------------------------------------- 4. strict JSON


def test_non_finite_values_become_null_with_a_reason():
    from dep_arm.strict_json import strict_json

    out = strict(strict_json({"best_error": math.inf, "trials": [{"x": math.nan}], "ok": 1.5}))
    assert out["best_error"] is None and out["trials"][0]["x"] is None and out["ok"] == 1.5
    assert set(out["undefined"]) == {"best_error", "trials[0].x"}


def test_arm_json_of_a_huge_arm_is_refused_before_it_could_hold_infinities(tmp_path):
    result = run("urdf", "planar", "--links", "1e308,1", "--out", tmp_path / "a.urdf")
    assert result.exit_code == 2 and "segment length" in one_line_error(result)


# --------------------------------------------------------------------------- 5, 8. bad input: exit 2, one line


@pytest.mark.parametrize("args, says", [
    (["reach", *START, "--target", "0,0.5", "--steps", "99999999999999999999"], "steps"),
    (["circle", *START, "--radius", "0.5", "--omega", "5e-324"], "omega"),
    (["circle", *START, "--radius", "0.5", "--omega", "1e308"], "omega"),
    (["circle", *START, "--radius", "0.5", "--omega", "3.2"], "fewer than 2 steps per circle"),
    (["circle", *START, "--radius", "0.5", "--steps", "10"], "shorter than one rotation"),
    (["reach", *START, "--target", "0,0.5", "--tau", "1e-300"], "tau"),
    (["reach", *START, "--target", "0,0.5", "--kappa", "1e308"], "kappa"),
    (["reach", *START, "--target", "0,0.5", "--grid-low", "-1e308", "--grid-high", "1e308"], "grid low"),
    (["reach", "--start", "1,0", "--target", "0,0.5"], "fixed point of DEP"),
    (["reach", *START, "--target", "0,0.5", "--engine", "gpu"], "engine"),
    (["coverage", *START, "--resolution", "1000"], "larger than the arm's reach"),
    (["experiment", "circle", "--steps", "1"], "shorter than one rotation"),
])
def test_meaningless_or_unsafe_requests_are_refused_in_one_line(tmp_path, args, says):
    out = ["--out", tmp_path / "o"] if args[0] in ("coverage", "experiment") else ["--no-record"]
    result = run(*args, *out)
    assert result.exit_code == 2, result.output
    assert says in one_line_error(result)
    assert "compiling" not in result.stderr  # refused before any kernel is compiled
    assert list(tmp_path.iterdir()) == []


def _edited_urdf(tmp_path, old, new):
    src = (REPO / "urdf" / "planar_2dof" / "planar_2dof.urdf").read_text()
    assert old in src
    path = tmp_path / "edited.urdf"
    path.write_text(src.replace(old, new, 1))
    return path


@pytest.mark.parametrize("edit, says", [
    (("<axis xyz=\"0 0 1\"", "<axis xyz=\"0 0 0\""), "non-zero vector"),
    (("upper=", "upper=\"-4\" old="), "lower < upper"),
])
def test_urdf_joints_that_cannot_be_driven_are_refused(tmp_path, edit, says):
    result = run("arm", "--urdf", _edited_urdf(tmp_path, *edit))
    assert result.exit_code == 2 and says in one_line_error(result)


def test_record_and_no_record_together_are_refused(tmp_path):
    result = run(*REACH, "--record", tmp_path / "a" / "r.rrd", "--no-record")
    assert result.exit_code == 2 and "--no-record" in one_line_error(result)
    assert not (tmp_path / "a").exists()


# --------------------------------------------------------------------------- 9, 10. messages and help


def test_option_errors_are_one_line_naming_the_option():
    for args, option in ((["reach", "--start", "x", "--target", "0,0.5"], "--start"),
                         (["reach", *START, "--target", "0;0.5"], "--target"),
                         (["reach", *START, "--target", "0,0.5", "--tau", "abc"], "--tau")):
        result = run(*args)
        assert result.exit_code == 2 and option in one_line_error(result)
        assert "╭" not in result.output and "PosixPath" not in result.output


def test_paths_in_messages_are_plain_paths(tmp_path):
    from dep_arm.errors import ParameterError

    assert "PosixPath" not in str(ParameterError("--record", tmp_path / "r.rrd", "x"))


def test_an_unexpected_error_is_one_line_exit_70_and_debug_shows_the_traceback(monkeypatch):
    from dep_arm.kinematics import arm as arm_module

    def bug(self):
        raise ZeroDivisionError("a bug")

    monkeypatch.setattr(arm_module.Arm, "describe", bug)
    result = run("arm")
    assert result.exit_code == 70 and "re-run with --debug" in one_line_error(result)
    debug = run("arm", "--debug")
    assert debug.exit_code == 70 and "Traceback" in debug.stderr


def test_library_warnings_do_not_reach_stderr(monkeypatch):
    import warnings

    from dep_arm.kinematics import arm as arm_module

    describe = arm_module.Arm.describe

    def noisy(self):
        warnings.warn("overflow encountered", RuntimeWarning)
        return describe(self)

    monkeypatch.setattr(arm_module.Arm, "describe", noisy)
    result = run("arm", "--json")
    assert result.exit_code == 0 and "Warning" not in result.stderr


def test_the_compiling_notice_knows_each_joint_count(tmp_path, monkeypatch):
    from dep_arm.search import engines as search_module

    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path))
    folder, _ = search_module._engine_cache_dir("scalar")
    folder.mkdir(parents=True)
    (folder / "scalar.reach_search-1.py311.nbi").write_bytes(b"")
    assert search_module.kernels_cached("scalar") and not search_module.kernels_cached("scalar", 3)
    search_module.note_compiled("scalar", 2)
    assert search_module.kernels_cached("scalar", 2) and not search_module.kernels_cached("scalar", 3)


def test_help_keeps_units_and_extras_in_brackets():
    reach, circle, top = run("reach", "--help"), run("circle", "--help"), run("--help")
    assert "[m]" in reach.stdout and "dep_arm[robots]" in reach.stdout
    assert "[rad/step]" in circle.stdout and "[m²]" in reach.stdout
    assert "74" in top.stdout and "130" in top.stdout  # the exit codes


# --------------------------------------------------------------------------- 7. complete recordings only


def test_a_truncated_recording_or_one_without_the_marker_is_refused(tmp_path):
    import rerun as rr

    from dep_arm.errors import RecordingError
    from dep_arm.recording import check_recording

    path = tmp_path / "r.rrd"
    assert run(*REACH, "--record", path).exit_code == 0
    check_recording(path)
    data = path.read_bytes()
    (tmp_path / "half.rrd").write_bytes(data[: len(data) // 2])
    with pytest.raises(RecordingError):
        check_recording(tmp_path / "half.rrd")
    rec = rr.RecordingStream(application_id="dep_arm", recording_id="x")
    rec.save(tmp_path / "unmarked.rrd")
    rec.log("world/start", rr.Points3D([[0, 0, 0]]), static=True)
    rec.flush()
    rec.disconnect()
    with pytest.raises(RecordingError, match="incomplete"):
        check_recording(tmp_path / "unmarked.rrd")
    assert run("view", tmp_path / "unmarked.rrd").exit_code == 2


# --------------------------------------------------------------------------- properties


def _number(low, high):
    return st.one_of(st.floats(low, high), st.sampled_from([0.0, -1.0, 1e308, -1e308, 5e-324, math.inf, -math.inf,
                                                            math.nan]))


OPTIONS = {
    "--tolerance": _number(1e-4, 0.5),
    "--tau": _number(1.0, 100.0),
    "--kappa": _number(0.5, 4.0),
    "--rho": _number(1e-9, 1.0),
    "--h": _number(-0.5, 0.5),
    "--grid-low": _number(-2.0, 0.0),
    "--grid-high": _number(0.0, 2.0),
}


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(command=st.sampled_from(["reach", "circle", "coverage"]),
       values=st.fixed_dictionaries({}, optional={k: v for k, v in OPTIONS.items()}),
       steps=st.one_of(st.integers(1, 300), st.sampled_from([0, -5, 10**20])),
       grid_size=st.one_of(st.integers(1, 3), st.sampled_from([0, 10**6])),
       omega=_number(0.05, 3.5))
def test_any_numbers_give_exit_0_1_or_2_no_traceback_and_strict_json(tmp_path, command, values, steps, grid_size,
                                                                      omega):
    args = {"reach": ["reach", *START, "--target", "-0.5,0.5", "--no-record"],
            "circle": ["circle", *START, "--radius", "0.5", "--omega", repr(omega), "--no-record"],
            "coverage": ["coverage", *START, "--resolution", "0.1", "--no-record", "--out", tmp_path / "o"]}[command]
    if command == "coverage":
        values = {k: v for k, v in values.items() if k != "--tolerance"} | {"--tolerance": 0.05}
    flat = [str(x) for k, v in values.items() for x in (k, repr(v))]
    result = run(*args, *flat, "--steps", steps, "--grid-size", grid_size, "--json")
    assert result.exit_code in (0, 1, 2), (args, flat, result.output)
    assert "Traceback" not in result.output
    if result.exit_code == 2:
        one_line_error(result)
    else:
        strict(result.stdout)
