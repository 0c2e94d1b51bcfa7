"""The body experiment on a reduced protocol (2 seeds, 1 κ, 4 s runs): the table, the JSON summary
and the figure agree with each other and with the runs; each run's control is the same run
unpushed; the short-circuit contrast; bad input at the command line."""

from __future__ import annotations

import csv
import json
import math

import numpy as np
import pytest
from typer.testing import CliRunner

from dep_arm.body.result import MODES, OUTCOMES
from dep_arm_cli.experiment import experiment_app
from dep_arm.errors import ParameterError
from dep_arm.experiments.body import PLANES, run_body_experiment, short_circuit_contrast
from dep_arm.experiments.study import quiet

runner = CliRunner()
REDUCED = dict(kappas=(2.0,), seeds=2, seconds=4.0, progress=quiet)


def read_csv(path) -> list[dict]:
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


@pytest.fixture(scope="module")
def study_out(arm, tmp_path_factory):
    out = tmp_path_factory.mktemp("body")
    return run_body_experiment(arm, out=out, record=True, **REDUCED), out


def test_the_experiment_writes_one_row_per_run_a_summary_a_figure_and_a_recording_per_run(study_out):
    from dep_arm.recording import read_summary

    study, out = study_out
    rows = read_csv(out / "body.csv")
    assert len(rows) == study.total == len(PLANES) * 1 * 2 == study.successes
    assert [(r["plane"], float(r["kappa"]), int(r["seed"])) for r in rows] == [
        (p, 2.0, s) for p in PLANES for s in range(2)]
    for row in rows:
        assert {row["mode_emerged"], row["mode_before"], row["mode_after"], row["mode_end"]} <= set(MODES)
        assert row["outcome"] in OUTCOMES and row["control_outcome"] in OUTCOMES
        assert (row["recovery_s"] != "") == (row["outcome"] == "recovered")
        assert (row["control_recovery_s"] != "") == (row["control_outcome"] == "recovered")
        # 2 s before the push: no window of two periods (≥ 5 s) fits, and the outcome says so
        assert float(row["window_s"]) < float(row["needed_s"]) and row["outcome"] == "undecided"
        assert float(row["control_window_s"]) == float(row["window_s"])
        assert float(row["push_time"]) == 2.0 and int(row["push_joint"]) == 0 and float(row["push_torque"]) == 60.0
        assert math.isfinite(float(row["energy_end"])) and math.isfinite(float(row["joint1_amplitude"]))
        assert "/recordings/" not in row["recording"] and row["recording"].startswith("recordings/")  # portable
        assert (out / row["recording"]).is_file() and "/world/push/arrow" in read_summary(out / row["recording"])
    png = (out / "body-modes.png").read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 20_000
    text = (out / "body.json").read_text()
    assert "NaN" not in text and "Infinity" not in text
    saved = json.loads(text)
    assert saved["total"] == len(rows) and len(saved["trials"]) == len(rows)
    for row in saved["contrast"]:  # the rule alone: one run per seed from each start
        assert sum(row["short_circuit_body_start"].values()) == sum(row["short_circuit_identity"].values()) == 2
    assert set(saved["files"]) == {"body.csv", "body-modes.png", "body.json", *[r["recording"] for r in rows]}


def test_the_summary_counts_are_those_of_the_table(study_out):
    study, out = study_out
    rows = read_csv(out / "body.csv")
    summary = json.loads((out / "body.json").read_text())["summary"]
    assert [(s["plane"], s["kappa"]) for s in summary] == [(p, 2.0) for p in PLANES]
    for s in summary:
        mine = [r for r in rows if r["plane"] == s["plane"]]
        assert list(s["emerged"]) == list(MODES)
        assert s["emerged"] == {m: sum(r["mode_emerged"] == m for r in mine) for m in MODES}
        assert s["end"] == {m: sum(r["mode_end"] == m for r in mine) for m in MODES}
        recovered = [float(r["recovery_s"]) for r in mine if r["outcome"] == "recovered"]
        assert s["recovered"] == len(recovered) and s["new_mode"] == sum(r["outcome"] == "new mode" for r in mine)
        assert s["undecided"] == sum(r["outcome"] == "undecided" for r in mine)
        assert s["control"] == {o: sum(r["control_outcome"] == o for r in mine) for o in OUTCOMES}
        assert sum(s["paired"].values()) == sum("undecided" not in (r["outcome"], r["control_outcome"])
                                                for r in mine)
        assert s["new_mode_same_name"] == sum(r["outcome"] == "new mode" and r["mode_after"] == r["mode_before"]
                                              for r in mine)
        assert s["fraction_recovered"] == len(recovered) / len(mine)
        assert s["median_recovery_s"] == (float(np.median(recovered)) if recovered else None)


def test_each_control_is_its_run_unpushed_bit_for_bit_and_judged_at_the_push(study_out, arm):
    import dataclasses

    from dep_arm.body import modes, simulate
    from dep_arm.experiments.body import _params

    study, _ = study_out
    for run, control, label in zip(study.runs, study.controls, study.labels):
        assert control.options == dataclasses.replace(run.options, pushes=(dataclasses.replace(study.push,
                                                                                               torque=0.0),))
        assert not np.array_equal(run.trajectory.q, control.trajectory.q)  # the push does move the arm
    run, control = study.runs[0], study.controls[0]
    unpushed = simulate(arm, _params(study.labels[0]["kappa"]), dataclasses.replace(run.options, pushes=()))
    for name in ("q", "qd", "torque", "C", "y", "kinetic", "ee"):  # a push of 0 N m changes nothing
        assert np.array_equal(getattr(unpushed.trajectory, name), getattr(control.trajectory, name)), name
    assert not control.trajectory.external.any()
    dt = 1.0 / run.options.control_hz
    judged = modes.recovery(unpushed.trajectory.q, dt, study.push, None)  # the criterion on the unpushed q
    assert dataclasses.replace(control.pushes[0], push=study.push) == judged


def test_short_circuit_dep_from_the_bodys_start_rests_and_below_root_two_cannot_rotate():
    starts = np.array([[0.03, -0.01], [-0.02, 0.02]])
    low = short_circuit_contrast(1.0, starts, seeds=6, steps=400)
    # C0 = 0 with zero velocities: Ĉ stays 0, so y = tanh(h) = 0 — the rule alone never moves
    assert low["short_circuit_body_start"] == {"rest": 2, "oscillation": 0, "rotation": 0, "irregular": 0}
    # κ = 1 < √2: a normalised rotation decays (DESIGN.md §1)
    assert sum(low["short_circuit_identity"].values()) == 6 and low["short_circuit_identity"]["rotation"] == 0
    high = short_circuit_contrast(3.0, starts, seeds=6, steps=400)
    assert high["short_circuit_identity"]["rest"] < 6  # κ = 3 sustains motion from C0 = I


def test_the_command_prints_one_json_object_and_writes_no_recording_with_no_record(tmp_path):
    result = runner.invoke(experiment_app, ["body", "--seeds", "1", "--kappas", "2", "--seconds", "2",
                                            "--no-record", "--out", str(tmp_path), "--json"])
    assert result.exit_code == 0, result.output
    out = json.loads(result.stdout)
    assert out["experiment"] == "body" and out["total"] == 2 and out["protocol"]["seeds"] == 1
    assert not (tmp_path / "recordings").exists() and (tmp_path / "body.csv").is_file()


@pytest.mark.parametrize("args, name", [(["--seeds", "0"], "seeds"), (["--kappas", "1,x"], "kappas"),
                                        (["--kappas", "2,2"], "kappas"), (["--seconds", "-1"], "seconds"),
                                        (["--push-torque", "nan"], "push_torque")])
def test_bad_protocol_numbers_are_one_line_errors_with_exit_2(tmp_path, args, name):
    result = runner.invoke(experiment_app, ["body", *args, "--out", str(tmp_path / "out")])
    assert result.exit_code == 2, result.output
    assert name in result.stderr and "Traceback" not in result.output
    assert len(result.stderr.strip().splitlines()) == 1 and not (tmp_path / "out").exists()


def test_bad_protocol_numbers_are_parameter_errors_before_anything_runs(tmp_path):
    with pytest.raises(ParameterError, match="seconds"):
        run_body_experiment(seconds=math.inf, out=tmp_path / "out")
    assert not (tmp_path / "out").exists()


def test_the_emerged_mode_is_judged_on_the_ten_seconds_before_the_push(study_out):
    import dataclasses

    from dep_arm.experiments.body import emerged_mode

    run = study_out[0].runs[0]
    tr = run.trajectory
    push = run.pushes[0].push.time
    swing = np.where(tr.time[:, None] < push, 0.5 * np.sin(2 * math.pi * 1.0 * tr.time)[:, None], 0.0)
    swinging = dataclasses.replace(run, trajectory=dataclasses.replace(tr, q=np.repeat(swing, 2, axis=1)),
                                   mode="rest")
    assert emerged_mode(swinging) == "oscillation"  # the run's end (rest) does not count
    wave = 0.5 * np.sin(2 * math.pi * 1.0 * tr.time)[:, None]
    moving_after = np.where(tr.time[:, None] < push, 0.2, 0.2 + wave).repeat(2, axis=1)
    resting = dataclasses.replace(run, trajectory=dataclasses.replace(tr, q=moving_after), mode="oscillation")
    assert emerged_mode(resting) == "rest"  # the motion after the push does not count either


def test_all_with_the_body_puts_its_modes_and_the_rule_alone_in_the_summary_table(study_out):
    from dep_arm.experiments.suite import Suite, summary_markdown

    study, _ = study_out
    suite = Suite(0, [study], 1.0)
    entry = suite.summary()["body"]
    assert entry["total"] == study.total and entry["rows"] == study.summary_rows()
    (row,) = [line for line in summary_markdown(suite).splitlines() if line.startswith("| classic DEP through a body")]
    for r in study.summary_rows():
        modes = ", ".join(f"{m} {n}" for m, n in r["emerged"].items() if n)
        assert (f"{r['plane']} κ 2: {modes}, push recovered {r['recovered']}/{r['pushed']} "
                f"(unpushed {r['control']['recovered']}, undecided {r['undecided']})") in row
    assert "short-circuit DEP alone (C0 = I): κ 2: " in row
