"""Sweeps on a local Ray: the table equals the one-process run row for row, resumes after SIGINT, and a
failing task is recorded without stopping the others."""

import json
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pyarrow as pa
import pyarrow.dataset as ds
import pyarrow.parquet as pq
import pytest
from typer.testing import CliRunner

from dep_arm_cli import app
from dep_arm.errors import ParameterError
from dep_arm.sweep.expand import expand_tasks
from dep_arm.sweep.runner import execute, run_sweep
from dep_arm.sweep.spec import load_spec, parse_spec
from dep_arm.sweep.store import SweepFolderError, SweepStore
from dep_arm.sweep.kinds import run_tasks_here

ray = pytest.importorskip("ray")
REPO = Path(__file__).resolve().parents[1]

COVERAGE = """kind = "coverage"
[options]
resolution = 0.2
tolerances = [0.05, 0.1]
steps = 300
grid_size = 3
[axes]
kappa = [2.0, 2.5]
[starts]
list = [[0.6, 0.3], [0.2, -0.5]]
"""
REACH = """kind = "reach-protocol"
[options]
targets = 2
starts = 2
steps = 300
grid_size = 3
tolerance = 0.05
"""


@pytest.fixture(scope="module", autouse=True)
def local_ray():
    """One local Ray for the module: the sweeps reuse it (and leave it running) instead of starting their own."""
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    yield
    ray.shutdown()


def write(tmp_path, text, name="spec.toml"):
    path = tmp_path / name
    path.write_text(text)
    return path


def table_by_key(folder, keys):
    """The parts in key order, as one table without the parts' metadata."""
    store = SweepStore(folder)
    return pa.concat_tables([pq.read_table(store.part_path(k)) for k in keys]).replace_schema_metadata(None)


CIRCLE = """kind = "circle-protocol"
[options]
radii = 2
starts = 2
steps = 500
grid_size = 3
[axes]
degenerate = ["miss", "hold"]
"""

# 2 seeds × 2 κ in the vertical plane, 4 s runs pushed at 2 s: 4 tasks, each a pushed run and its control.
BODY = """kind = "body"
[options]
seconds = 4.0
push = {time = 2.0, torque = 40.0}
[axes]
kappa = [1.0, 2.0]
plane = "xz"
seed = [0, 1]
"""


@pytest.mark.parametrize("text", [COVERAGE, REACH, CIRCLE, BODY],
                         ids=["coverage", "reach-protocol", "circle-protocol", "body"])
def test_a_sweep_table_equals_the_same_tasks_run_in_one_process_row_for_row(tmp_path, text):
    spec = load_spec(write(tmp_path, text))
    tasks = expand_tasks(spec)
    outcome = run_sweep(spec, tmp_path / "out", workers=2)
    assert (outcome.done, outcome.failed, outcome.total) == (len(tasks), 0, len(tasks))
    keys = sorted(t.key for t in tasks)
    reference = run_tasks_here(sorted(tasks, key=lambda t: t.key))
    assert table_by_key(tmp_path / "out", keys).equals(reference)
    # The folder opens as one table, as polars or duckdb open it.
    assert ds.dataset(tmp_path / "out" / "parts").to_table().num_rows == reference.num_rows
    check_summary(tmp_path / "out", spec, tasks, reference)  # and its summary counts what it holds


def test_resuming_a_finished_sweep_runs_nothing_and_a_changed_spec_is_refused_with_what_changed(tmp_path):
    path = write(tmp_path, COVERAGE)
    first = run_sweep(load_spec(path), tmp_path / "out")
    again = run_sweep(load_spec(path), tmp_path / "out")
    assert first.ran == 4 and again.ran == 0 and again.done == 4
    changed = write(tmp_path, COVERAGE.replace("kappa = [2.0, 2.5]", "kappa = [2.0, 3.0]"))
    with pytest.raises(SweepFolderError, match=r"another spec.*axes\.kappa: \[2\.0, 2\.5\] → \[2\.0, 3\.0\]"):
        run_sweep(load_spec(changed), tmp_path / "out")


def test_a_failing_task_is_recorded_with_its_message_and_the_others_finish(tmp_path):
    path = write(tmp_path, COVERAGE.replace("[0.2, -0.5]]", "[0.2, -0.5], [2.0, 0.0]]"))
    result = CliRunner().invoke(app, ["sweep", str(path), "--out", str(tmp_path / "out")])
    assert result.exit_code == 1
    assert "4/6 tasks done, 2 failed" in result.stdout and "2 of 6 tasks failed" in result.output
    manifest = json.loads((tmp_path / "out" / "manifest.json").read_text())
    failed = [e for e in manifest["tasks"].values() if e["status"] == "failed"]
    assert len(failed) == 2 and all("out of reach" in e["error"] and e["attempts"] == 1 for e in failed)
    assert all(e["threads"] == 1 for e in manifest["tasks"].values() if e["status"] == "done")
    status = CliRunner().invoke(app, ["sweep", "status", str(tmp_path / "out")])
    assert status.exit_code == 0 and "6 tasks: 4 done, 2 failed, 0 pending" in status.stdout
    assert "start position (2, 0, 0) m is out of reach" in status.stdout


@pytest.mark.parametrize("change, message", [
    ('kind = "coverage"', 'kind = "reach"'),
    ("resolution = 0.2", "resolution = -1"),
    ("kappa = [2.0, 2.5]", "kappa = []"),
    ("kappa = [2.0, 2.5]", "kapa = [2.0]"),
    ("kappa = [2.0, 2.5]", "tau = [0.5]"),
    ("list = [[0.6, 0.3], [0.2, -0.5]]", "list = [[0.6]]"),
    ("list = [[0.6, 0.3], [0.2, -0.5]]", "random = 3\nevery_cell = 0.1"),
])
def test_a_bad_spec_is_refused_naming_the_key_the_value_and_what_is_valid(tmp_path, change, message):
    expected = {'kind = "reach"': "kind = 'reach' is invalid: must be one of coverage, reach-protocol, "
                                  "circle-protocol, body",
                "resolution = -1": "options.resolution = -1 is invalid: must be a finite length > 0 [m]",
                "kappa = []": "axes.kappa = [] is invalid: must list at least one value",
                "kapa = [2.0]": "axes.kapa = [2.0] is invalid: is not a key of axes; valid: arm, kappa",
                "tau = [0.5]": "axes.tau = 0.5 is invalid",
                "list = [[0.6]]": "starts.list[0] = [0.6] is invalid: must be a position [x, y] or [x, y, z] [m]",
                "random = 3\nevery_cell = 0.1": "gives every_cell and random: give one of every_cell, list, random"}
    spec_path = write(tmp_path, COVERAGE.replace(change, message))
    result = CliRunner().invoke(app, ["sweep", str(spec_path), "--out", str(tmp_path / "out")])
    assert result.exit_code == 2 and expected[message] in result.output, result.output
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("change, message", [
    ("seconds = 4.0", "seconds = -4.0"),
    ("seconds = 4.0", "seconds = 4.0\nphysics_hz = 1010.0"),
    ('plane = "xz"', 'plane = "xz"\neffort = "max"'),
    ('plane = "xz"', 'plane = "xz"\nrule = ["dep", "oja"]'),
    ("torque = 40.0}", "torque = 40.0, joint = 2}"),
    ("torque = 40.0}", "torque = 40.0, where = 1}"),
    ("time = 2.0", "time = 5.0"),
    ('plane = "xz"', 'plane = ["xz", "yz"]'),
    ('plane = "xz"', 'plane = "xz"\nc_reset = [true]'),
    ('seed = [0, 1]', 'seed = [0, 1]\n[starts]\nlist = [[0.6, 0.3]]'),
])
def test_a_bad_body_spec_is_refused_naming_the_key_the_value_and_what_is_valid(tmp_path, change, message):
    expected = {"seconds = -4.0": "options.seconds = -4.0 is invalid: must be a finite number > 0",
                "physics_hz = 1010.0": "options.physics_hz = 1010.0 is invalid: must be a whole multiple of "
                                       "control_hz = 50 Hz",
                'effort = "max"': "axes.effort = 'max' is invalid: must be a servo torque limit > 0 [N m], \"auto\"",
                '"oja"]': "axes.rule = 'oja' is invalid: must be one of dep, depcpp, frozen, hebbian, none",
                "joint = 2}": "options.push.joint = 2 is invalid: must be a joint index 0-1 or a name (joint1, joint2)",
                "where = 1}": "options.push.where = 1 is invalid: is not a key of options.push; valid: time, joint, "
                              "torque, duration",
                "time = 5.0": "options.push.time = 5.0 is invalid: must be within [0, 4) s, the run",
                '"yz"]': "axes.plane = 'yz' is invalid: must be one of xy, xz",
                "c_reset = [true]": "axes.c_reset = [True] is invalid: is not a key of axes; valid: arm, kappa, tau, "
                                    "rho, h, plane, rule, servo_hz, effort, mass_scale, gravity, seed",
                "list = [[0.6, 0.3]]": "body tasks have no starts (each run starts at its joints' range centre plus "
                                       "the seed's small offset): leave out [starts]"}
    spec_path = write(tmp_path, BODY.replace(change, message))
    result = CliRunner().invoke(app, ["sweep", str(spec_path), "--out", str(tmp_path / "out")])
    key = next(k for k in expected if k in message)
    assert result.exit_code == 2 and expected[key] in result.output, result.output
    assert not (tmp_path / "out").exists()


def test_a_body_row_is_what_the_simulator_reports_for_the_same_run_and_null_where_there_is_no_push():
    import dataclasses
    import math

    from dep_arm.body import simulate
    from dep_arm.body.controller import body_params
    from dep_arm.body.result import BodyOptions, Push
    from dep_arm.experiments.body import SERVO_EFFORT, emerged_mode
    from dep_arm.sweep.tasks import load_arm

    def body_row(push, **axes):
        spec = parse_spec({"kind": "body", "options": {"seconds": 4.0, "push": push},
                           "axes": {"kappa": 2.0, "plane": "xz", "seed": 1, **axes}})
        return run_tasks_here(expand_tasks(spec)).to_pylist()[0]

    row = body_row({"time": 2.0}, rule="depcpp", servo_hz=10.0, mass_scale=2.0, gravity=False)
    push = Push(time=2.0, joint=0, torque=60.0, duration=0.1)  # the experiment's push, given its time
    options = BodyOptions(seconds=4.0, plane="xz", seed=1, effort=SERVO_EFFORT, pushes=(push,), rule="depcpp",
                          servo_hz=10.0, mass_scale=2.0, gravity=False)
    arm = load_arm("paper")
    pushed = simulate(arm, body_params(kappa=2.0), options)
    assert (row["mode_end"], row["mode_emerged"]) == (pushed.mode, emerged_mode(pushed))
    assert row["amplitude"] == [j.amplitude for j in pushed.joints]
    assert row["frequency"] == [j.frequency for j in pushed.joints]
    o = pushed.pushes[0]
    assert (row["outcome"], row["twin_mode"], row["peak_q_divergence"]) == (o.outcome, o.twin_mode,
                                                                           o.peak_q_divergence)
    assert (row["effort"], row["energy_end"], row["push_torque"]) == (SERVO_EFFORT, pushed.energy_end, 60.0)
    assert (row["rule"], row["servo_hz"], row["mass_scale"], row["gravity"], row["c0"]) == (
        "depcpp", 10.0, 2.0, False, "zero")
    assert (row["tau"], row["rho"], row["joint_names"]) == (10.0, 1e-12, ["joint1", "joint2"])

    still = body_row("none")
    assert still["mode_end"] == simulate(arm, body_params(kappa=2.0), dataclasses.replace(
        options, pushes=(), rule="dep", servo_hz=5.0, mass_scale=1.0, gravity=True)).mode
    for name in ("outcome", "recovery_s", "rejoin_s", "twin_mode", "push_time", "push_joint"):
        assert still[name] is None, name
    assert all(not isinstance(v, float) or math.isfinite(v) for r in (row, still) for v in r.values())


def test_a_task_runs_with_the_numba_threads_it_is_given():
    task = expand_tasks(parse_spec({"kind": "coverage", "options": {"resolution": 0.3, "steps": 50, "grid_size": 2},
                                    "starts": {"list": [[0.6, 0.3]]}}))[0]
    assert execute(task, 1)["threads"] == 1


def test_without_ray_the_sweep_says_how_to_install_it(tmp_path, monkeypatch):
    monkeypatch.setitem(sys.modules, "ray", None)
    result = CliRunner().invoke(app, ["sweep", str(write(tmp_path, COVERAGE)), "--out", str(tmp_path / "out")])
    assert result.exit_code == 2 and "pip install 'dep_arm[distributed]'" in result.output


# 40 tasks of ~0.1 s: a signal sent as soon as the first part exists finds most still to run.
INTERRUPTIBLE = ('kind = "coverage"\n[options]\nresolution = 0.1\ntolerances = [0.05]\nsteps = 3000\ngrid_size = 4\n'
                 "[axes]\nkappa = [2.0, 2.5]\n[starts]\nrandom = 20\nseed = 1\n")


def _alive(pid: int) -> bool:
    """Whether process ``pid`` runs (a zombie does not)."""
    try:
        return Path(f"/proc/{pid}/stat").read_bytes().rsplit(b")", 1)[1].split()[0] != b"Z"
    except (OSError, IndexError):
        return False


def _processes_below(root: int) -> list[int]:
    from dep_arm.sweep.cluster import _descendants

    return [pid for _, pid in _descendants(root)]


def interrupt(path, out, signum, code, *where):
    """Start dep-arm sweep, send ``signum`` once a part exists; check the exit and that only whole parts remain."""
    command = [sys.executable, "-m", "dep_arm_cli", "sweep", str(path), "--out", str(out), *where]
    # SIGINT as a terminal gives it, also when the tests run in the background (which ignores it).
    proc = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    deadline = time.monotonic() + 600  # a hang-guard: the event waited for is the first whole part
    while not SweepStore(out).done_keys() and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.02)
    if not SweepStore(out).done_keys():
        proc.kill()
        raise AssertionError(f"no part before the interrupt (exit {proc.poll()}): {proc.communicate()[1][-2000:]}")
    below = _processes_below(proc.pid)  # its local Ray's GCS, raylet, agents and workers; none when joined
    proc.send_signal(signum)
    _, stderr = proc.communicate(timeout=120)
    assert proc.returncode == code, stderr
    deadline = time.monotonic() + 60  # a hang-guard: the event waited for is every one of them gone
    while [p for p in below if _alive(p)] and time.monotonic() < deadline:
        time.sleep(0.05)
    assert not [p for p in below if _alive(p)], "processes of the sweep outlived it"
    assert "re-running the same command resumes" in stderr
    assert stderr.strip().splitlines()[-1] == ("interrupted" if signum == signal.SIGINT else "terminated"), stderr
    done = SweepStore(out).done_keys()
    assert 0 < len(done) < len(expand_tasks(load_spec(path)))
    assert not [p for p in (out / "parts").iterdir() if p.name.startswith(".")]  # no partial part left
    manifest = json.loads((out / "manifest.json").read_text())
    assert {k for k, e in manifest["tasks"].items() if e["status"] == "done"} <= done
    assert manifest["runs"][-1]["outcome"] == "interrupted"
    return command, done


def test_a_terminated_sweep_exits_143_leaving_only_whole_parts(tmp_path):
    # The command's own local Ray.
    interrupt(write(tmp_path, INTERRUPTIBLE), tmp_path / "out", signal.SIGTERM, 143, "--workers", "2")


def test_an_interrupted_sweep_resumes_to_the_one_shot_table_without_duplicates(tmp_path):
    path, out = write(tmp_path, INTERRUPTIBLE), tmp_path / "out"
    # Joining a running Ray (the module's) by its address, as on a cluster: both runs share its workers.
    address = ray.get_runtime_context().gcs_address
    command, done = interrupt(path, out, signal.SIGINT, 130, "--address", address)
    tasks = expand_tasks(load_spec(path))
    resumed = subprocess.run(command, capture_output=True, text=True, timeout=600)
    assert resumed.returncode == 0, resumed.stderr
    assert f"{len(done)} already done, {len(tasks) - len(done)} to run" in resumed.stderr
    keys = sorted(t.key for t in tasks)
    assert sorted(SweepStore(out).done_keys()) == keys
    reference = run_tasks_here(sorted(tasks, key=lambda t: t.key))
    assert table_by_key(out, keys).equals(reference)
    assert ds.dataset(out / "parts").to_table().num_rows == reference.num_rows  # no duplicate rows


def test_the_atlas_summarises_each_start_as_its_coverage_map(tmp_path):
    from dep_arm.coverage import coverage_map
    from dep_arm.kinematics import Arm, default_urdf_path
    from dep_arm.search.grid import Grid

    result = CliRunner().invoke(app, ["atlas", "--resolution", "0.25", "--steps", "200", "--grid-size", "3",
                                      "--out", str(tmp_path / "atlas"), "--json"])
    assert result.exit_code == 0, result.output
    out = json.loads(result.stdout)
    assert out["failed"] == 0 and (tmp_path / "atlas" / "atlas-blind-spots.png").stat().st_size > 10_000
    rows = (tmp_path / "atlas" / "atlas.csv").read_text().splitlines()
    header, first = rows[0].split(","), dict(zip(rows[0].split(","), rows[1].split(",")))
    assert header[:4] == ["start_u", "start_v", "start_x", "start_y"] and len(rows) - 1 == out["tasks"]
    cov = coverage_map(Arm.from_urdf(default_urdf_path()), [float(first["start_x"]), float(first["start_y"])],
                       resolution=0.25, tolerance=0.01, steps=200, grid=Grid(2, size=3))
    assert float(first["fraction_0.01"]) == pytest.approx(cov.fraction, abs=1e-12)
    with pytest.raises(ParameterError, match="starts.every_cell"):
        parse_spec({"kind": "coverage", "starts": {"every_cell": 0}})


def test_a_full_disk_stops_the_sweep_with_exit_74_and_leaves_no_part(tmp_path, monkeypatch):
    import errno

    def half_then_full(table, where, **options):
        open(where, "wb").write(b"PAR1 half a part")
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(pq, "write_table", half_then_full)
    result = CliRunner().invoke(app, ["sweep", str(write(tmp_path, COVERAGE)), "--out", str(tmp_path / "out")])
    assert result.exit_code == 74 and "no space left on device" in result.output
    assert not (tmp_path / "out").exists()  # nothing done: the folder it made is gone, not left empty
    assert "re-running the same command resumes" in result.output


def test_a_sweep_on_a_real_full_disk_is_exit_74_and_leaves_no_folder(tmp_path, full_disk):
    disk = full_disk(free=6000)  # the manifest fits, a part does not
    result = CliRunner().invoke(app, ["sweep", str(write(tmp_path, COVERAGE)), "--out", str(disk / "out")])
    assert result.exit_code == 74 and "no space left on device" in result.output, result.output
    assert not (disk / "out").exists()


def test_a_truncated_part_is_recomputed_and_the_folder_then_reads_as_one_table(tmp_path):
    path, out = write(tmp_path, COVERAGE), tmp_path / "out"
    tasks = expand_tasks(load_spec(path))
    assert run_sweep(load_spec(path), out).done == len(tasks)
    store = SweepStore(out)
    victim = store.part_path(sorted(t.key for t in tasks)[0])
    victim.write_bytes(victim.read_bytes()[:-100])  # a copy cut short: the name exists, the footer does not
    result = CliRunner().invoke(app, ["sweep", str(path), "--out", str(out)])
    assert result.exit_code == 0, result.output
    assert f"part {victim.name} is damaged" in result.stderr and "3 already done, 1 to run" in result.stderr
    reference = run_tasks_here(sorted(tasks, key=lambda t: t.key))
    assert table_by_key(out, sorted(t.key for t in tasks)).equals(reference)
    assert ds.dataset(out / "parts").to_table().num_rows == reference.num_rows


def test_every_cell_leaves_out_only_the_start_where_dep_cannot_move():
    from dep_arm.sweep.expand import every_cell
    from dep_arm.sweep.tasks import load_arm

    arm = load_arm("paper")
    still, moving = every_cell(arm, 0.25), every_cell(arm, 0.25, h=0.1)
    # Outstretched along x (1, 0): the pose at the centre of both joints' ranges, x0 = 0, DEP's fixed point.
    assert [c for _, c in moving if c not in [c for _, c in still]] == [[4, 0]]
    assert len(moving) == len(still) + 1 and all(u * u + v * v <= 16 for _, (u, v) in moving)


# --------------------------------------------------------------------------- summaries


def _expected_summary(table, kind):
    """The summary's numbers computed another way (pyarrow's group_by) from the one-process table."""
    import pyarrow.compute as pc

    if kind == "coverage":
        t = table.append_column("hit", pc.cast(pc.is_valid(table["first_candidate"]), "int64"))
        g = t.group_by("tolerance").aggregate([("hit", "sum"), ("hit", "count")]).sort_by("tolerance")
        return [(r["tolerance"], r["hit_count"], r["hit_sum"]) for r in g.to_pylist()]
    if kind in ("reach-protocol", "circle-protocol"):
        return pc.sum(pc.cast(table["found"], "int64")).as_py()
    return {name: {("none" if r[name] is None else r[name]): r["count_all"]
                   for r in table.group_by(name).aggregate([([], "count_all")]).to_pylist()}
            for name in ("mode_end", "outcome")}


def check_summary(folder, spec, tasks, table):
    """The folder's summary holds the counts of the one-process ``table``, computed another way."""
    from dep_arm.sweep.summary import summarise

    summary = summarise(folder, SweepStore(folder).read_manifest())
    assert (summary["kind"], summary["tasks_done"], summary["rows"]) == (spec.kind, len(tasks), table.num_rows)
    expected = _expected_summary(table, spec.kind)
    if spec.kind == "coverage":
        assert [(t["tolerance"], t["cells"], t["covered"]) for t in summary["tolerances"]] == expected
    elif spec.kind == "body":
        assert summary["counts"] == expected
    else:
        assert (summary["trials"], summary["found"]) == (table.num_rows, expected)
    assert summary["failures"] == [] and summary["parts_without_columns"] == 0


SUMMARY_LINE = re.compile(r"^summary \(coverage\): (\d+) tasks done, ([\d,]+) rows; (.*)$", re.M)
EPS_PART = re.compile(r"ε = ([\d.]+) m: ([\d.]+) % of ([\d,]+) target cells covered")


def _parsed_summary(text):
    (done, rows, per), = SUMMARY_LINE.findall(text)
    return int(done), int(rows.replace(",", "")), [(float(t), float(p), int(n.replace(",", "")))
                                                   for t, p, n in EPS_PART.findall(per)]


def test_a_run_and_sweep_status_end_with_the_same_summary_failures_by_their_first_line(tmp_path):
    path = write(tmp_path, COVERAGE.replace("[0.2, -0.5]]", "[0.2, -0.5], [2.0, 0.0]]"))
    out = tmp_path / "out"
    result = CliRunner().invoke(app, ["sweep", str(path), "--out", str(out)])
    assert result.exit_code == 1, result.output
    tasks = [t for t in expand_tasks(load_spec(path)) if t.fields["start"][0] != 2.0]
    table = run_tasks_here(sorted(tasks, key=lambda t: t.key))
    expected = _expected_summary(table, "coverage")
    done, rows, per = _parsed_summary(result.stdout)
    assert (done, rows) == (4, table.num_rows)
    assert [(t, n) for t, _, n in per] == [(t, n) for t, n, _ in expected]
    assert [p for _, p, _ in per] == [round(100 * hit / n, 2) for _, n, hit in expected]
    failed = [line for line in result.stdout.splitlines() if line.startswith("  failed ")]
    assert len(failed) == 2 and all(line.endswith("is out of reach") or "out of reach" in line for line in failed)
    status = CliRunner().invoke(app, ["sweep", "status", str(out)])
    assert status.exit_code == 0 and _parsed_summary(status.stdout) == (done, rows, per)
    as_json = json.loads(CliRunner().invoke(app, ["sweep", "status", str(out), "--json"]).stdout)["summary"]
    again = json.loads(CliRunner().invoke(app, ["sweep", str(path), "--out", str(out), "--json"]).stdout)["summary"]
    assert as_json["failures"] == again["failures"] and len(as_json["failures"]) == 2
    assert all("\n" not in f["error"] and "out of reach" in f["error"] for f in as_json["failures"])
    assert [(t["tolerance"], t["cells"], t["covered"]) for t in as_json["tolerances"]] == expected
    assert as_json["tolerances"] == again["tolerances"] and as_json["rows"] == table.num_rows


def _python_blocks(page):
    return re.findall(r"```python\n(.*?)```", page.read_text(), re.S)


def test_the_read_back_example_runs_with_pyarrow_alone_and_agrees_with_the_summary(tmp_path, monkeypatch):
    import ast

    from dep_arm.sweep.summary import summarise

    (example,) = [b for b in _python_blocks(REPO / "docs" / "sweeps.md") if "results/atlas/parts" in b]
    imported = {alias.name.split(".")[0] for node in ast.walk(ast.parse(example))
                if isinstance(node, (ast.Import, ast.ImportFrom))
                for alias in (node.names if isinstance(node, ast.Import) else [ast.alias(node.module)])}
    assert imported <= {"pyarrow"} | set(sys.stdlib_module_names), imported  # what the extra installs
    monkeypatch.chdir(tmp_path)
    spec = load_spec(write(tmp_path, COVERAGE.replace("[0.05, 0.1]", "[0.01, 0.05]")))
    run_sweep(spec, tmp_path / "results" / "atlas", workers=2)
    namespace: dict = {}
    exec(compile(example, "docs/sweeps.md", "exec"), namespace)
    summary = summarise(tmp_path / "results" / "atlas", SweepStore(tmp_path / "results" / "atlas").read_manifest())
    assert [(r["tolerance"], r["covered_mean"]) for r in namespace["per_tolerance"].to_pylist()] == [
        (t["tolerance"], pytest.approx(t["fraction"], abs=1e-12)) for t in summary["tolerances"]]
    per_start = namespace["per_start"]  # list starts have no cell: one group
    assert per_start.column_names == ["start_u", "start_v", "covered_mean", "fastest_step_approximate_median"]
    assert per_start.to_pylist()[0]["covered_mean"] == pytest.approx(summary["tolerances"][0]["fraction"], abs=1e-12)


# --------------------------------------------------------------------------- the circle's motion floor


def test_circle_protocol_passes_min_motion_through_as_dep_arm_circle_does(tmp_path):
    from dep_arm.params import DepParams
    from dep_arm.search.search import make_circle_task, search, start_pose
    from dep_arm.sweep.tasks import _grid, load_arm

    # A floor of 10 DEP units a step is above any step DEP takes: no window can count, nothing is found.
    spec = load_spec(write(tmp_path, CIRCLE.replace('degenerate = ["miss", "hold"]', "min_motion = [0.0, 10.0]")))
    tasks = expand_tasks(spec)
    assert sorted({t.fields["min_motion"] for t in tasks}) == [0.0, 10.0]
    table = run_tasks_here(tasks)
    rows = iter(table.to_pylist())
    arm = load_arm("paper")
    for task in tasks:
        f = task.fields
        for _ in range(f["options"]["radii"]):  # each radius searched as `dep-arm circle --min-motion F` does
            row = next(rows)
            circle = make_circle_task(arm, start_pose(arm, f["start"]), row["radius"], f["omega"],
                                      f["options"]["tolerance"], "miss", f["min_motion"])
            direct = search(arm, circle, f["start"], DepParams(**f["params"]), steps=f["options"]["steps"],
                            grid=_grid(arm, f))
            assert row["min_motion"] == circle.driver.min_motion == f["min_motion"]
            assert (row["found"], row["search_steps"]) == (direct.found, direct.search_steps if direct.found else None)
            assert not (f["min_motion"] == 10.0 and row["found"])
    floors = {m: [r["best_error"] for r in table.to_pylist() if r["min_motion"] == m] for m in (0.0, 10.0)}
    assert floors[0.0] != floors[10.0]  # the floor reached the search


@pytest.mark.parametrize("axes, says", [
    ("min_motion = -1.0", "axes.min_motion = -1.0 is invalid: must be a finite step size ≥ 0"),
    ('degenerate = "hold"\nmin_motion = 0.01', "axes.min_motion = 0.01 is invalid: applies to the miss rule only"),
])
def test_a_bad_min_motion_is_refused_naming_the_spec_key(tmp_path, axes, says):
    spec_path = write(tmp_path, CIRCLE.replace('degenerate = ["miss", "hold"]', axes))
    result = CliRunner().invoke(app, ["sweep", str(spec_path), "--out", str(tmp_path / "out")])
    assert result.exit_code == 2 and says in result.output, result.output
    assert not (tmp_path / "out").exists()


# A teardown that fails after the signal (as Ray's core worker once did: "Tried to complete task that was
# not pending"): the manifest write after a stop raises something no handler expects.
_FAILING_TEARDOWN = """
import sys
from dep_arm.sweep import store

write = store.SweepStore.write_manifest

def write_then_crash(self, manifest):
    write(self, manifest)
    if manifest["runs"][-1].get("outcome") == "interrupted":
        raise RuntimeError("Tried to complete task that was not pending")

store.SweepStore.write_manifest = write_then_crash
sys.argv = ["dep-arm", *sys.argv[1:]]
from dep_arm_cli import main
main()
"""


def test_a_crash_in_the_teardown_after_sigterm_does_not_change_the_exit_code(tmp_path):
    path, out = write(tmp_path, INTERRUPTIBLE), tmp_path / "out"
    command = [sys.executable, "-c", _FAILING_TEARDOWN, "sweep", str(path), "--out", str(out), "--address",
               ray.get_runtime_context().gcs_address]
    proc = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 600  # a hang-guard: the event waited for is the first whole part
    while not SweepStore(out).done_keys() and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.02)
    assert SweepStore(out).done_keys(), proc.communicate()[1] if proc.poll() is not None else "no part"
    proc.send_signal(signal.SIGTERM)
    _, stderr = proc.communicate(timeout=120)
    assert proc.returncode == 143, stderr
    assert "re-running the same command resumes" in stderr and stderr.strip().splitlines()[-1] == "terminated"
