"""The body experiment on a reduced protocol (rules dep and none, 2 seeds, 1 κ, 4 s runs): the table, the
JSON summary and the figure agree with each other and with the runs; each push is judged against its
unpushed twin; the contrast without the body, under the same classifier; bad input at the command line."""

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
from dep_arm.experiments.body import PLANES, run_body_experiment
from dep_arm.experiments.study import quiet

runner = CliRunner()
REDUCED = dict(rules=("dep", "none"), kappas=(2.0,), seeds=2, seconds=4.0, progress=quiet)
CELLS = [("dep", p, 2.0) for p in PLANES] + [("none", p, 0.0) for p in PLANES]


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
    assert len(rows) == study.total == len(CELLS) * 2 == study.successes
    assert [(r["rule"], r["plane"], float(r["kappa"]), int(r["seed"])) for r in rows] == [
        (*cell, s) for cell in CELLS for s in range(2)]
    for row in rows:
        assert {row["mode_emerged"], row["mode_before"], row["mode_after"], row["twin_mode"], row["mode_end"]} <= set(
            MODES)
        assert row["outcome"] in OUTCOMES  # always decided
        assert (row["rejoin_s"] != "") == (row["outcome"] == "rejoined")
        assert float(row["peak_q_divergence"]) >= float(row["end_q_divergence"]) >= 0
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
    assert [t["rule"] for t in saved["trials"]] == [r["rule"] for r in rows]  # the JSON names the rule
    for row in saved["contrast"]:  # the rule without the body: one run per seed from each start
        assert sum(row["short_circuit_body_start"].values()) == sum(row["short_circuit_identity"].values()) == 2
    assert set(saved["files"]) == {"body.csv", "body-modes.png", "body.json", *[r["recording"] for r in rows]}


def test_the_summary_counts_are_those_of_the_table(study_out):
    study, out = study_out
    rows = read_csv(out / "body.csv")
    summary = json.loads((out / "body.json").read_text())["summary"]
    assert [(s["rule"], s["plane"], s["kappa"]) for s in summary] == CELLS
    for s in summary:
        mine = [r for r in rows if (r["rule"], r["plane"]) == (s["rule"], s["plane"])]
        assert s["emerged"] == {m: sum(r["mode_emerged"] == m for r in mine) for m in MODES}
        assert s["end"] == {m: sum(r["mode_end"] == m for r in mine) for m in MODES}
        assert s["outcomes"] == {o: sum(r["outcome"] == o for r in mine) for o in OUTCOMES}
        assert s["recovered"] == sum(r["outcome"] in ("rejoined", "recovered") for r in mine)
        peaks = [float(r["peak_q_divergence"]) for r in mine]
        assert s["median_peak_q_divergence"] == pytest.approx(float(np.median(peaks)))


def test_the_servos_alone_rejoin_their_twin_after_the_push(study_out):
    """Rule none (κ = 0) is the control for "DEP recovered": the servo's own return to its set point."""
    study, _ = study_out
    for run, label in zip(study.runs, study.labels):
        if label["rule"] == "none":
            assert run.pushes[0].outcome == "rejoined" and run.pushes[0].twin_mode == "rest", label


def test_the_contrast_runs_the_same_rule_without_the_body_under_the_same_classifier(study_out, arm):
    from dep_arm.body import modes
    from dep_arm.body.rules import initial_c, short_circuit
    from dep_arm.experiments.body import _params, emerged_window

    study, _ = study_out
    (row,) = [r for r in study.contrast() if r["rule"] == "dep"]
    run = next(r for r, label in zip(study.runs, study.labels) if label["rule"] == "dep" and label["plane"] == "xz")
    alone = short_circuit("dep", run.trajectory.x[0], initial_c("zero", 2), _params(2.0), len(run.trajectory.time))
    angles = arm.joint_centre + arm.joint_half_range * alone["x"][emerged_window(run)]
    assert row["short_circuit_body_start"][modes.classify(angles, 0.02)] >= 1
    # From C0 = 0 and zero velocities no two velocities overlap without a body: the rule alone is still
    assert not alone["x"][1:].any()


def test_the_command_prints_one_json_object_and_writes_no_recording_with_no_record(tmp_path):
    result = runner.invoke(experiment_app, ["body", "--seeds", "1", "--kappas", "2", "--seconds", "2",
                                            "--no-record", "--out", str(tmp_path), "--json"])
    assert result.exit_code == 0, result.output
    out = json.loads(result.stdout)
    assert out["experiment"] == "body" and out["total"] == 4 and out["protocol"]["seeds"] == 1  # dep and none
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
    (row,) = [line for line in summary_markdown(suite).splitlines() if line.startswith("| a rule through a body")]
    for r in study.summary_rows():
        modes = ", ".join(f"{m} {n}" for m, n in r["emerged"].items() if n)
        assert (f"{r['rule']} {r['plane']} κ {r['kappa']:g}: {modes}, push back in the unpushed twin's mode "
                f"{r['recovered']}/{r['pushed']}") in row
    assert "the same rule without the body, from the body's start: dep κ 2: " in row
