"""Sweeps under faults and careless requests, without starting Ray: damaged parts and manifests, a held
lock, unreachable clusters, requests Ray could never place, absurd costs and spec values the commands
refuse; each refused in one line, exit 2, before anything is created."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
from pathlib import Path

import pytest
from typer.testing import CliRunner

from dep_arm_cli import app

pa = pytest.importorskip("pyarrow")
pytest.importorskip("ray")
pq = pytest.importorskip("pyarrow.parquet")

from dep_arm.sweep.expand import expand_tasks  # noqa: E402
from dep_arm.sweep.spec import parse_spec  # noqa: E402
from dep_arm.sweep.store import SweepFolderError, open_sweep  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
runner = CliRunner()
SPEC = {"kind": "coverage", "options": {"resolution": 0.2, "tolerances": [0.05], "steps": 300, "grid_size": 3},
        "axes": {"kappa": [2.0, 2.5]}, "starts": {"list": [[0.6, 0.3], [0.2, -0.5]]}}
TOML = """kind = "coverage"
[options]
resolution = 0.2
tolerances = [0.05]
steps = 300
grid_size = 3
[axes]
kappa = [2.0, 2.5]
[starts]
list = [[0.6, 0.3], [0.2, -0.5]]
"""


def one_line_error(result) -> str:
    assert "Traceback" not in result.output, result.output
    lines = [line for line in result.stderr.splitlines() if line.strip()]
    assert lines and lines[-1].startswith("error: "), result.output
    return lines[-1]


def sweep(tmp_path, text=TOML, *options):
    path = tmp_path / "spec.toml"
    path.write_text(text) if isinstance(text, str) else path.write_bytes(text)
    return runner.invoke(app, ["sweep", str(path), "--out", str(tmp_path / "out"), *map(str, options)])


def finished_folder(tmp_path):
    """A sweep folder as a finished run leaves it: a manifest and a part per task (each a small table with
    its task's record), written by the store itself."""
    spec = parse_spec(SPEC)
    tasks = expand_tasks(spec)
    store, manifest = open_sweep(tmp_path / "out", spec, tasks)
    store.parts.mkdir(parents=True)
    for k, task in enumerate(tasks):
        record = {"rows": 3, "elapsed_s": 0.1}
        store.write_part(task.key, pa.table({"task": [task.key] * 3, "value": [k, k + 1, k + 2]}), record)
        manifest["tasks"][task.key].update(record, status="done")
    store.write_manifest(manifest)
    return spec, tasks, store


# --------------------------------------------------------------------------- a part is done only when whole


def test_a_truncated_part_is_not_done_it_is_removed_and_said_in_one_line(tmp_path):
    spec, tasks, store = finished_folder(tmp_path)
    damaged = store.part_path(tasks[0].key)
    damaged.write_bytes(damaged.read_bytes()[:200])
    lines = []
    _, manifest = open_sweep(store.out, spec, tasks, lines.append)
    assert manifest["tasks"][tasks[0].key]["status"] == "pending" and not damaged.exists()
    assert [e["status"] for k, e in manifest["tasks"].items() if k != tasks[0].key] == ["done"] * 3
    assert len(lines) == 1 and f"part {damaged.name} is damaged" in lines[0] and "recomputed" in lines[0]


def test_a_part_whose_bytes_changed_fails_its_checksum_and_sweep_status_says_so(tmp_path):
    spec, tasks, store = finished_folder(tmp_path)
    part = store.part_path(tasks[1].key)
    data = bytearray(part.read_bytes())
    data[len(data) // 3] ^= 0xFF  # inside the data pages: the footer still reads
    part.write_bytes(bytes(data))
    assert "sha256" in store.check_part(tasks[1].key, json.loads(store.manifest_path.read_text())["tasks"][
        tasks[1].key])
    status = runner.invoke(app, ["sweep", "status", str(store.out), "--json"])
    assert status.exit_code == 0, status.output
    out = json.loads(status.stdout)
    assert (out["done"], out["pending"]) == (3, 1) and out["damaged_parts"][0]["task"] == tasks[1].key
    assert out["summary"]["tasks_done"] == 3  # the summary reads the whole parts only


@pytest.mark.parametrize("damage", ["deleted", "garbage", "hand-edited", "not utf-8"])
def test_a_missing_or_damaged_manifest_is_rebuilt_from_the_parts(tmp_path, damage):
    spec, tasks, store = finished_folder(tmp_path)
    if damage == "deleted":
        store.manifest_path.unlink()
    elif damage == "garbage":
        store.manifest_path.write_text('{"format": 1, "tasks": [')
    elif damage == "hand-edited":
        manifest = json.loads(store.manifest_path.read_text())
        manifest["tasks"] = ["oops"]
        store.manifest_path.write_text(json.dumps(manifest))
    else:
        store.manifest_path.write_bytes(b"\xff\xfe{")
    if damage != "deleted":  # sweep status: one line, exit 2 (it was 70), saying how to rebuild it
        status = runner.invoke(app, ["sweep", "status", str(store.out)])
        assert status.exit_code == 2 and "rebuilds it from the parts" in one_line_error(status)
    lines = []
    _, manifest = open_sweep(store.out, spec, tasks, lines.append)
    assert all(manifest["tasks"][t.key]["status"] == "done" for t in tasks)
    assert len(lines) == 1 and "rebuilt from the 4 part(s)" in lines[0]


def test_parts_of_another_spec_without_a_manifest_are_refused(tmp_path):
    _, _, store = finished_folder(tmp_path)
    store.manifest_path.unlink()
    other = parse_spec({**SPEC, "axes": {"kappa": [3.0]}})
    with pytest.raises(SweepFolderError, match="no task of this spec"):
        open_sweep(store.out, other, expand_tasks(other))


def test_a_stale_manifest_never_undoes_a_task_another_run_finished(tmp_path):
    spec, tasks, store = finished_folder(tmp_path)
    stale = json.loads(store.manifest_path.read_text())
    for entry in stale["tasks"].values():
        entry["status"] = "pending"
    stale["runs"] = [{"id": "stale", "started": "2026-01-01T00:00:00Z"}]
    fresh = json.loads(store.manifest_path.read_text())
    fresh["runs"] = [{"id": "finisher", "started": "2026-01-01T00:00:01Z"}]
    store.write_manifest(fresh)
    store.write_manifest(stale)  # the other run, ending later with its old copy
    merged = json.loads(store.manifest_path.read_text())
    assert all(e["status"] == "done" for e in merged["tasks"].values())
    assert [r["id"] for r in merged["runs"]] == ["stale", "finisher"]


def test_a_second_sweep_in_a_locked_folder_is_refused_at_once_naming_the_holder(tmp_path):
    from dep_arm.sweep.lock import SweepLock

    _, _, store = finished_folder(tmp_path)
    before = store.manifest_path.read_bytes()
    lock = SweepLock(store.out).acquire()
    try:
        result = sweep(tmp_path)
    finally:
        lock.release()
    assert result.exit_code == 2
    assert f"in use by another sweep (process {os.getpid()} on " in one_line_error(result)
    assert store.manifest_path.read_bytes() == before


# --------------------------------------------------------------------------- nothing waits silently


@pytest.mark.parametrize("address, says", [
    ("not a host", "--address = 'not a host' is invalid: must be auto"),
    ("ray://127.0.0.1:10001", "is a Ray client address"),
    ("127.0.0.1:1", "cannot be reached"),
    ("host:99999", "must be auto"),
])
def test_a_bad_or_unreachable_address_is_exit_2_in_one_line_with_no_folder(tmp_path, address, says):
    result = sweep(tmp_path, TOML, "--address", address)
    assert result.exit_code == 2 and says in one_line_error(result)
    assert not (tmp_path / "out").exists()


def test_a_head_that_does_not_answer_is_given_up_after_the_stated_time(tmp_path, monkeypatch):
    import socket

    from dep_arm.sweep import cluster

    def silent(address, timeout):
        assert timeout == 0.25  # the stated time reaches the connection
        raise socket.timeout("timed out")

    monkeypatch.setattr(socket, "create_connection", silent)
    monkeypatch.setattr(cluster, "CONNECT_TIMEOUT_S", 0.25)
    monkeypatch.setattr(cluster.start_ray, "__defaults__", (0.25,))
    result = sweep(tmp_path, TOML, "--address", "10.255.255.1:6379")
    assert result.exit_code == 2 and "did not answer within 0.25 s" in one_line_error(result)
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("options, says", [
    (["--threads", "64"], "--threads = 64 is invalid: asks 64 CPUs per task"),
    (["--workers", "100000"], "--workers = 100000 is invalid: is more than the"),
])
def test_requests_ray_could_never_place_are_refused_before_it_starts(tmp_path, options, says):
    result = sweep(tmp_path, TOML, *options)
    assert result.exit_code == 2 and says in one_line_error(result)
    assert not (tmp_path / "out").exists()


# --------------------------------------------------------------------------- cost and values, up front


@pytest.mark.parametrize("change, says", [
    ("kappa = [2.0, 2.5]", "spec = '2,000,000,000 tasks' is invalid: is more than a sweep runs"),
    ("list = [[0.6, 0.3], [0.2, -0.5]]", "tasks"),
])
def test_absurd_costs_are_refused_before_anything_expands(tmp_path, change, says):
    axes = "kappa = {0}\ntau = {1}\nrho = {2}".format(*[[1.0 + k / 1000 for k in range(1000)] for _ in range(3)])
    new = axes if change.startswith("kappa") else "random = 1000000000"
    result = sweep(tmp_path, TOML.replace(change, new))
    assert result.exit_code == 2 and says in one_line_error(result)
    assert "CPU time" in result.stderr and not (tmp_path / "out").exists()


def test_an_atlas_too_fine_to_run_is_refused_with_its_estimate(tmp_path):
    result = runner.invoke(app, ["atlas", "--resolution", "0.001", "--out", str(tmp_path / "atlas")])
    assert result.exit_code == 2 and "tasks" in one_line_error(result) and "every_cell" in result.stderr
    assert not (tmp_path / "atlas").exists()


@pytest.mark.parametrize("change, new, says", [
    ("steps = 300", "steps = 10000000000", "options.steps = 10000000000 is invalid"),
    ("resolution = 0.2", "resolution = 1e-5", "options.resolution = 1e-05 is invalid: would need"),
    ("grid_size = 3", "grid_size = 1000", "options.grid_size = 1000 is invalid"),
    ("grid_size = 3", "grid_size = 3\ngrid_low = 1.0\ngrid_high = -1.0", "options.grid_low"),
    ("grid_size = 3", 'sampler = "random"\ncandidates = 1000000000000', "options.candidates"),
    ("list = [[0.6, 0.3], [0.2, -0.5]]", "list = [[0.6, 0.3], [0.6, 0.3]]", "starts.list[1] = [0.6, 0.3] is "
                                                                           "invalid: repeats starts.list[0]"),
])
def test_spec_values_are_checked_as_the_commands_check_them_before_ray(tmp_path, change, new, says):
    import ray

    result = sweep(tmp_path, TOML.replace(change, new))
    assert result.exit_code == 2 and says in one_line_error(result)
    assert not (tmp_path / "out").exists() and not ray.is_initialized()


def test_a_circle_spec_with_an_omega_no_driver_takes_is_refused_naming_the_axis(tmp_path):
    text = 'kind = "circle-protocol"\n[options]\nradii = 2\nstarts = 2\nsteps = 500\n[axes]\nomega = 4.0\n'
    result = sweep(tmp_path, text)
    assert result.exit_code == 2 and "axes.omega = 4.0 is invalid: must be ≤ π" in one_line_error(result)
    assert not (tmp_path / "out").exists()


def _urdf(tmp_path, old, new):
    text = (REPO / "urdf" / "planar_2dof" / "planar_2dof.urdf").read_text()
    assert old in text
    path = tmp_path / "arm.urdf"
    path.write_text(text.replace(old, new, 1))
    return path


def test_a_body_spec_on_an_arm_the_body_cannot_simulate_is_refused_before_ray(tmp_path):
    urdf = _urdf(tmp_path, '<mass value="1.08"/>', '<mass value="-1.08"/>')
    text = f'kind = "body"\n[options]\nseconds = 2.0\n[axes]\narm = ["{urdf}"]\nseed = 0\n'
    result = sweep(tmp_path, text)
    assert result.exit_code == 2
    assert "link 'link1' (moved by joint 'joint1') has mass -1.08 kg" in one_line_error(result)
    assert not (tmp_path / "out").exists()


def test_a_spec_that_is_not_utf8_is_exit_2(tmp_path):
    result = sweep(tmp_path, b'kind = "coverage"\n# \xff\xfe\n')
    assert result.exit_code == 2 and "is not UTF-8 text" in one_line_error(result)


# --------------------------------------------------------------------------- the body's inputs


@pytest.mark.parametrize("old, new, says", [
    ('<mass value="1.08"/>', '<mass value="-1.08"/>', "link 'link1' (moved by joint 'joint1') has mass -1.08 kg"),
    ('<mass value="1.08"/>', '<mass value="nan"/>', "link 'link1'"),
    ('ixx="0.00018" ixy="0" ixz="0" iyy="0.022536"', 'ixx="0.00018" ixy="0" ixz="0" iyy="0.5"',
     "link 'link1' (moved by joint 'joint1') has an inertia whose principal moments"),
])
def test_a_urdf_link_without_a_physical_mass_or_inertia_is_refused_on_load_naming_it(tmp_path, old, new, says):
    result = runner.invoke(app, ["body", "--urdf", str(_urdf(tmp_path, old, new)), "--seconds", "1", "--no-record"])
    assert result.exit_code == 2 and says in one_line_error(result)
    assert "compiling" not in result.stderr and "blew up" not in result.stderr


@pytest.mark.parametrize("options, says", [
    (["--push", "0.5:0:1", "--push-duration", "1e300"], "--push-duration = 1e+300 is invalid"),
    (["--damping", "1e300"], "--damping = 1e+300 is invalid: makes joint"),
    (["--physics-hz", "1010"], "--physics-hz = 1010.0 is invalid"),
    (["--noise", "2"], "--noise = 2.0 is invalid"),
    (["--seconds", "3600", "--urdf", "ARM40"], "--seconds = 3600.0 is invalid: would keep a trajectory of 4.6"),
])
def test_body_options_are_refused_in_one_short_line_naming_the_option_typed(tmp_path, options, says):
    if "ARM40" in options:  # a 40-joint planar arm: 3,485 doubles a control tick
        arm40 = tmp_path / "arm40.urdf"
        made = runner.invoke(app, ["urdf", "planar", "--links", ",".join(["0.05"] * 40), "--out", str(arm40)])
        assert made.exit_code == 0, made.output
        options = [str(arm40) if o == "ARM40" else o for o in options]
    result = runner.invoke(app, ["body", "--seconds", "1", *options, "--no-record"])
    line = one_line_error(result)
    assert result.exit_code == 2 and says in line and len(line) < 300, line


def test_a_body_run_too_big_to_hold_is_refused_before_it_allocates():
    from dep_arm.body.model import check_memory
    from dep_arm.body.result import BodyOptions
    from dep_arm.errors import ParameterError

    class Arm200:  # the memory check reads only the joint count
        n_joints = 200

    with pytest.raises(ParameterError, match="would keep a trajectory of 109 GiB"):
        check_memory(Arm200(), BodyOptions(seconds=3600.0))


def test_experiment_body_with_absurd_seeds_is_refused_up_front(tmp_path):
    result = runner.invoke(app, ["experiment", "body", "--seeds", "100000000", "--out", str(tmp_path / "o")])
    assert result.exit_code == 2 and "runs" in one_line_error(result) and not (tmp_path / "o").exists()


def test_view_of_a_folder_says_it_is_a_folder(tmp_path):
    result = runner.invoke(app, ["view", str(tmp_path)])
    assert result.exit_code == 2 and "is a folder, not a recording" in one_line_error(result)


# --------------------------------------------------------------------------- interrupts

_JOIN = """
import signal, sys, time
from dep_arm import _interrupt
def native_wait():
    print("started", flush=True)  # from the worker: the wait for it has begun
    time.sleep(600)  # releases the GIL, as a nogil kernel does (a daemon thread: the exit does not wait for it)
try:
    _interrupt.interruptible(native_wait)
except KeyboardInterrupt:
    print("running" if _interrupt.workers_running() else "not running", flush=True)
"""


def test_a_kernel_still_computing_after_ctrl_c_is_known_to_be_running():
    # Python 3.11: a Thread.join interrupted by KeyboardInterrupt marks the thread stopped while it runs.
    proc = subprocess.Popen([sys.executable, "-c", _JOIN], stdout=subprocess.PIPE, text=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))  # as a terminal's
    try:
        assert proc.stdout.readline().strip() == "started"  # the observable event: then the wait begins
        proc.send_signal(2)
        assert proc.communicate(timeout=120)[0].strip() == "running"  # a hang-guard
    finally:
        proc.kill()


def test_the_robustness_replay_runs_interruptibly(arm, monkeypatch):
    import numpy as np

    from dep_arm import _interrupt
    from dep_arm.engine.trajectory import replay
    from dep_arm.params import DepParams
    from dep_arm.tasks import ReachTask

    calls = []
    real = _interrupt.interruptible
    monkeypatch.setattr(_interrupt, "interruptible", lambda fn, *a, **k: calls.append(fn.__name__) or real(fn, *a,
                                                                                                             **k))
    replay(arm, ReachTask(target=np.array([0.0, 0.5, 0.0]), tolerance=0.01), DepParams(), np.eye(2),
           np.array([0.1, 0.2]), steps=20)
    assert "reach_trajectories" in calls
