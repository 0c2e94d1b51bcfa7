"""The paper's experiments on reduced protocols: tables, JSON, figures and recordings checked
for content; the attractor kernel against the reference stepper; the classifier on hand-built
cases; reproducible protocols; bad input at the command line."""

import csv
import json
import math
import struct

import numpy as np
import pytest
from typer.testing import CliRunner

from dep_arm.dep import initial_state, normalise, rollout
from dep_arm.errors import DepArmError, ParameterError
from dep_arm.experiments import protocols
from dep_arm.experiments.attractors import (PERIOD2, ROTATION, ZERO, Tails, attractor_map, classify, dep_tails,
                                            run_attractors)
from dep_arm_cli.experiment import experiment_app
from dep_arm.experiments.limit_cycles import run_limit_cycles
from dep_arm.experiments.study import OutputFolderError, quiet
from dep_arm.params import DepParams
from dep_arm.search.grid import Grid

runner = CliRunner()
SMALL = dict(steps=400, grid=Grid(2, size=3), progress=quiet)
SMALL_CLI = ["--starts", "2", "--targets", "2", "--grid-size", "3", "--steps", "400"]


def png_size(path) -> tuple[int, int]:
    data = path.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n", f"{path} is not a PNG"
    return struct.unpack(">II", data[16:24])


def assert_figure(path, min_width=600, min_height=300, min_bytes=20_000):
    width, height = png_size(path)
    assert width >= min_width and height >= min_height, (path, width, height)
    assert path.stat().st_size >= min_bytes, (path, path.stat().st_size)


def read_csv(path) -> list[dict]:
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


# --------------------------------------------------------------------------- protocols


def test_the_same_seed_gives_the_same_protocol_and_another_seed_another(arm):
    a, b = protocols.reach_protocol(arm, 7, 3, 4), protocols.reach_protocol(arm, 7, 3, 4)
    np.testing.assert_array_equal(a.starts, b.starts)
    np.testing.assert_array_equal(a.targets, b.targets)
    assert not np.allclose(protocols.reach_protocol(arm, 8, 3, 4).starts, a.starts)
    c1, c2 = protocols.circle_protocol(arm, 7, 2, 3), protocols.circle_protocol(arm, 7, 2, 3)
    np.testing.assert_array_equal(c1.radii, c2.radii)
    np.testing.assert_array_equal(c1.starts, c2.starts)


def test_a_reduced_protocol_is_a_prefix_of_the_full_one(arm):
    full, small = protocols.reach_protocol(arm, 0, 10, 10), protocols.reach_protocol(arm, 0, 2, 3)
    np.testing.assert_array_equal(full.starts[:2], small.starts)
    np.testing.assert_array_equal(full.targets[:3], small.targets)
    assert len(full) == 100 and len(full.pairs()) == 100


def test_random_positions_lie_in_the_workspace_and_radii_in_the_traceable_range(arm):
    p = protocols.reach_protocol(arm, 3, 10, 10)
    r_min, r_max = arm.reach_range
    for point in np.vstack([p.starts, p.targets]):
        arm.check_reachable(point)
        assert r_min - 1e-9 <= np.linalg.norm(point) <= r_max + 1e-9
    c = protocols.circle_protocol(arm, 3, 5, 5)
    assert c.radius_range == pytest.approx((0.1, 0.9), abs=1e-6)
    assert np.all((c.radii >= 0.1) & (c.radii <= 0.9))


@pytest.mark.parametrize("seed", [-1, 1.5, True, "0"])
def test_a_bad_seed_is_a_parameter_error(arm, seed):
    with pytest.raises(ParameterError, match="seed"):
        protocols.reach_protocol(arm, seed, 2, 2)


# --------------------------------------------------------------------------- attractor kernel


@pytest.mark.parametrize("c_reset", [False, True])
def test_the_attractor_kernel_equals_the_reference_stepper_bit_for_bit(c_reset):
    params = DepParams(c_reset=c_reset)
    rng = np.random.default_rng(4)
    x0s, C0s = rng.uniform(-1, 1, (11, 2)), rng.uniform(-1, 1, (11, 2, 2))  # 11: a partly filled block
    steps = 300
    tails = dep_tails(x0s, C0s, params, steps, keep=steps + 1, window=40)
    for k in range(len(x0s)):
        states = rollout(initial_state(x0s[k], C0s[k]), params, steps)
        np.testing.assert_array_equal(tails.x[k], np.array([s.x_next for s in states]))
        np.testing.assert_array_equal(tails.C[k], states[-1].C)
        np.testing.assert_array_equal(tails.C_hat[k], normalise(states[-1].C, params))
        C_hat = np.array([normalise(s.C, params) for s in states])
        np.testing.assert_allclose(tails.C_hat_mean[k], C_hat[-40:].mean(axis=0), rtol=0, atol=1e-13)
        np.testing.assert_allclose(tails.C_hat_mean_before[k], C_hat[-80:-40].mean(axis=0), rtol=0, atol=1e-13)


def test_the_kernel_keeps_the_last_steps_of_the_full_path():
    params = DepParams()
    x0s = np.array([[0.3, -0.2], [0.9, 0.1]])
    full = dep_tails(x0s, np.eye(2), params, 50, keep=51, window=5)
    tail = dep_tails(x0s, np.eye(2), params, 50, keep=4, window=5)
    np.testing.assert_array_equal(tail.x, full.x[:, -4:])


def test_the_kernel_refuses_shapes_it_cannot_run():
    with pytest.raises(ParameterError, match="x0s"):
        dep_tails(np.zeros((3, 3)), np.eye(3), DepParams(), 10)
    with pytest.raises(ParameterError, match="window"):
        dep_tails(np.zeros((3, 2)), np.eye(2), DepParams(), 10, window=6)


# --------------------------------------------------------------------------- classifier


def hand_built(x_tail, C_hat):
    x = np.asarray(x_tail, dtype=float)[None]
    C_hat = np.asarray(C_hat, dtype=float)[None]
    return Tails(x, C_hat, C_hat, C_hat, C_hat)


def test_the_classifier_labels_a_decay_as_zero():
    c = classify(hand_built(np.zeros((8, 2)), np.zeros((2, 2))), DepParams())
    assert c.label[0] == ZERO and math.isnan(c.angle[0])


def test_the_classifier_labels_an_alternation_as_period_2():
    x = np.array([[0.9, 0.9], [-0.9, -0.9]] * 4)
    c = classify(hand_built(x, -np.ones((2, 2))), DepParams())
    assert c.label[0] == PERIOD2


@pytest.mark.parametrize("phi", [0.444, math.pi / 2, -math.pi / 2, -1.0])
def test_the_classifier_labels_a_rotation_with_its_angle(phi):
    R = np.array([[math.cos(phi), -math.sin(phi)], [math.sin(phi), math.cos(phi)]])
    x = np.array([0.8 * np.array([math.cos(phi * t), math.sin(phi * t)]) for t in range(8)])
    c = classify(hand_built(x, 1.4 * R), DepParams())
    assert c.label[0] == ROTATION and c.angle[0] == pytest.approx(phi)
    assert c.settled[0]


def test_a_run_creeping_to_a_fixed_point_is_not_a_settled_rotation():
    x = np.array([[-0.9562, -0.9562], [-0.956, -0.956], [-0.9558, -0.9558], [-0.9557, -0.9557]] * 2)
    c = classify(hand_built(x, 0.99 * np.ones((2, 2))), DepParams())
    assert c.label[0] == ROTATION and not c.settled[0]


def test_the_classifier_agrees_with_real_runs_of_each_kind():
    params = DepParams(kappa=2.0, tau=10.0)  # the parameters these runs were classified by hand with
    x0s = np.array([[1.0, -1.0], [-1.0, -1.0]])
    C0s = np.array([-np.ones((2, 2)), np.eye(2)])
    c = classify(dep_tails(x0s, C0s, params, 500), params)
    assert c.label.tolist() == [ZERO, PERIOD2]


# --------------------------------------------------------------------------- DEP-space experiments


def test_the_attractor_study_writes_maps_tables_and_figures(tmp_path):
    study = run_attractors(resolution=20, steps=400, window=50, out=tmp_path)
    assert study.total == 4 and study.successes == 4 and [m.variant for m in study.maps] == ["strict", "c-reset"] * 2
    strict, reset = study.maps[:2]
    assert strict.label.shape == (20, 20) and strict.x1[0] == -1 and strict.x1[-1] == 1
    assert sum(strict.counts().values()) == 400
    assert np.isnan(strict.angle[strict.label != ROTATION]).all()
    assert not np.array_equal(strict.label, reset.label)  # the reset changes the map
    rows = read_csv(tmp_path / "attractors.csv")
    assert len(rows) == sum(len(m.attractors()) for m in study.maps)
    assert set(rows[0]) == {"variant", "C0", "steps", "label", "angle", "cells", "fraction"}
    for variant in ("strict", "c-reset"):
        assert sum(int(r["cells"]) for r in rows if r["variant"] == variant) == 2 * 400
    out = json.loads((tmp_path / "attractors.json").read_text())
    assert out["experiment"] == "attractors" and out["total"] == 4 and len(out["trials"]) == 4
    assert out["trials"][0]["steps"] == 400 and out["trials"][0]["C0"] == [[1.0, 0.0], [0.0, 1.0]]
    with np.load(tmp_path / "attractors.npz") as saved:
        np.testing.assert_array_equal(saved["strict_0_label"], strict.label)
    assert_figure(tmp_path / "fig2b-attractor-map.png", 1000, 500)
    assert_figure(tmp_path / "attractor-map-contrast.png", 1000, 500)


def test_the_map_of_a_single_point_is_the_classification_of_its_run():
    params = DepParams(c_reset=True)
    m = attractor_map(np.eye(2), params, resolution=3, steps=300, window=50)
    direct = classify(dep_tails(np.array([[m.x1[2], m.x2[0]]]), np.eye(2), params, 300, window=50), params)
    assert m.label[0, 2] == direct.label[0]


def test_the_limit_cycle_gallery_finds_each_kind_and_draws_it(tmp_path):
    study = run_limit_cycles(steps=300, probe=6, out=tmp_path)
    assert study.all_found and [e.kind for e in study.examples] == ["rotation", "rotation", "period-2", "zero"]
    params = DepParams()
    for e in study.examples:
        c = classify(dep_tails(e.x0[None], e.C0, params, 300, window=100), params)
        assert [ZERO, PERIOD2, ROTATION][["zero", "period-2", "rotation"].index(e.kind)] == c.label[0]
        assert e.x.shape == (301, 2)
    assert abs(abs(study.examples[0].angle) - abs(study.examples[1].angle)) >= 0.3
    rows = read_csv(tmp_path / "limit-cycles.csv")
    assert [r["kind"] for r in rows] == ["rotation", "rotation", "period-2", "zero"]
    out = json.loads((tmp_path / "limit-cycles.json").read_text())
    assert (out["total"], out["successes"]) == (4, 4) and out["trials"][2]["kind"] == "period-2"
    assert_figure(tmp_path / "fig2a-limit-cycles.png", 1200, 500)


# --------------------------------------------------------------------------- search experiments


def check_search_outputs(tmp_path, out: dict, experiment: str, trials: int, recordings: bool = True):
    assert out["experiment"] == experiment and out["seed"] == 0 and out["total"] == trials
    assert len(out["trials"]) == trials
    assert out["successes"] == sum(t["found"] for t in out["trials"])
    rows = read_csv(tmp_path / f"{experiment}.csv")
    assert len(rows) == trials
    assert [r["found"] == "True" for r in rows] == [t["found"] for t in out["trials"]]
    assert [r["search_steps"] for r in rows] == [str(t["search_steps"] or "") for t in out["trials"]]
    for column in ("trial", "start_index", "start_x", "search_steps", "hit_step", "C0_00", "C0_11", "best_error"):
        assert column in rows[0]
    recorded = sorted((tmp_path / "recordings").glob(f"{experiment}*.rrd")) if recordings else []
    assert len(recorded) == (trials if recordings else 0)
    assert all(f.stat().st_size > 10_000 for f in recorded)
    return rows


def test_reach_on_a_reduced_protocol_writes_consistent_tables_figures_and_recordings(tmp_path):
    result = runner.invoke(experiment_app, ["reach", *SMALL_CLI, "--tolerance", "0.05", "--out", str(tmp_path),
                                            "--json"])
    out = json.loads(result.stdout)
    assert result.exit_code == (0 if out["successes"] == out["total"] else 1)
    assert "reach 1/4" in result.stderr and "reach 4/4" in result.stderr
    rows = check_search_outputs(tmp_path, out, "reach", 4)
    assert {r["target_index"] for r in rows} == {"0", "1"}
    trial = out["trials"][0]
    assert trial["task"] == "reach" and trial["tolerance"] == 0.05 and trial["grid"]["values_per_entry"] == 3
    assert trial["protocol"]["start_index"] == 0 and trial["recording"].endswith("reach-s0-t0.rrd")
    if trial["found"]:
        assert np.linalg.norm(np.subtract(trial["ee_at_hit"], trial["target"])) <= 0.05
    written = json.loads((tmp_path / "reach.json").read_text())
    assert written["successes"] == out["successes"]
    # Results name no machine: recordings and files relative to the results folder, the URDF by its name.
    assert written["trials"][0]["recording"] == "recordings/reach-s0-t0.rrd"
    assert written["trials"][0]["urdf"] == "urdf/planar_2dof/planar_2dof.urdf"
    assert str(tmp_path) not in (tmp_path / "reach.json").read_text()
    assert str(tmp_path) not in (tmp_path / "reach.csv").read_text()
    assert all((tmp_path / f).is_file() for f in written["files"])
    assert_figure(tmp_path / "fig5-reach-examples.png", 1200, 800)
    assert_figure(tmp_path / "reach-overview.png", 1200, 300)
    # Robust success: the solution's 16 perturbed rollouts (x0 by 1e-9, libm tanh), per trial.
    for row, trial in zip(rows, written["trials"]):
        b = trial["robustness"]
        assert (b is not None) == trial["found"]
        if b is not None:
            assert b["K"] == 16 and b["perturbation"]["names"] == ["x0", "tanh"] and len(b["hit_steps"]) == 16
            assert b["robust"] == (b["k"] == 16) and row["robust"] == str(b["robust"])
            assert b["nominal_hit_step"] == trial["hit_step"]  # the replay's nominal lane is the search's rollout
            assert row["robust_k"] == str(b["k"]) and row["divergence_step"] == str(b["divergence_step"] or "never")
    assert written["summary"]["robust_successes"] == sum(t["robustness"]["robust"] for t in written["trials"]
                                                         if t["found"])


def test_circle_on_a_reduced_protocol(tmp_path):
    from dep_arm.experiments.circle import run_circle

    study = run_circle(n_starts=2, n_radii=2, steps=3000, grid=Grid(2, size=4), out=tmp_path, progress=quiet,
                       params=DepParams(kappa=2.0, tau=10.0))
    out = json.loads((tmp_path / "circle.json").read_text())
    rows = check_search_outputs(tmp_path, out, "circle", 4)
    assert study.successes == out["successes"] and 1 <= out["successes"] <= 4
    assert out["protocol"]["degenerate"] == "miss" and all(t["degenerate"] == "miss" for t in out["trials"])
    radii = sorted({float(r["radius"]) for r in rows})
    assert len(radii) == 2 and all(0.1 <= r <= 0.9 for r in radii)
    assert all(t["mse_at_hit"] < 0.01 for t in out["trials"] if t["found"])
    for row, trial in zip(rows, out["trials"]):
        held = float(row["elbow_held_fraction"])
        assert 0.0 <= held <= 1.0 and trial["analysis"]["elbow_held_fraction"] == held
        if float(row["dep_amplitude_at_hit"]) == 0.0:  # DEP decayed: the driver held the elbow
            assert held > 0.5
    for row, trial in zip(rows, out["trials"]):
        assert (trial["robustness"] is not None) == trial["found"]
        assert row["robust_K"] == ("16" if trial["found"] else "")
        if trial["found"]:
            assert trial["robustness"]["nominal_hit_step"] == trial["hit_step"]
    assert out["summary"]["robust_successes"] == study.robust_successes <= study.successes
    # The moving-DEP reading: the paper's solution qualifies only if its scored turn moves by ≥ F throughout,
    # and the search with the floor answers with such a turn (its recordings under recordings/moving/).
    floor = out["moving"]["min_motion"]
    assert floor == 1e-6 and len(out["moving"]["trials"]) == 4
    for row, trial, moved in zip(rows, out["trials"], out["moving"]["trials"]):
        a = trial["analysis"]
        assert a["found_moving"] == (trial["found"] and a["window_min_step"] >= floor)
        assert row["moving_found"] == str(moved["found"]) and moved["min_motion"] == floor
        if moved["found"]:
            assert a["moving_window_min_step"] >= floor and moved["mse_at_hit"] < 0.01
    assert out["moving"]["found"] == sum(m["found"] for m in out["moving"]["trials"])
    assert len(list((tmp_path / "recordings" / "moving").glob("circle-moving*.rrd"))) == 4
    assert_figure(tmp_path / "fig6-circle-examples.png", 1000, 800)
    assert_figure(tmp_path / "circle-overview.png", 900, 300)


def test_tolerance_rows_summarise_the_same_pairs_at_every_tolerance(tmp_path):
    from dep_arm.experiments.reach import run_reach
    from dep_arm.experiments.tolerance import run_tolerance

    reach = run_reach(n_starts=2, n_targets=2, tolerance=0.02, record=False, **SMALL)
    tols = (0.01, 0.02, 0.05)
    study = run_tolerance(n_starts=2, n_targets=2, tolerances=tols, out=tmp_path, record=False, reuse=reach.trials,
                          **SMALL)
    out = json.loads((tmp_path / "tolerance.json").read_text())
    check_search_outputs(tmp_path, out, "tolerance", 12, recordings=False)
    at_002 = [r for r, label in zip(study.trials, study.labels) if label["tolerance"] == 0.02]
    assert all(any(r is t for t in reach.trials) for r in at_002)  # reused, not searched again
    assert [row["tolerance"] for row in out["rows"]] == list(tols)
    for row in out["rows"]:
        mine = [t for t in out["trials"] if t["tolerance"] == row["tolerance"]]
        assert row["trials"] == 4 and row["successes"] == sum(t["found"] for t in mine)
        steps = [t["search_steps"] for t in mine if t["found"]]
        assert row["median_search_steps"] == (float(np.median(steps)) if steps else None)
    summary = read_csv(tmp_path / "tolerance-summary.csv")
    assert [float(r["tolerance"]) for r in summary] == list(tols)
    assert {"median_search_steps", "q1_search_steps", "q3_search_steps", "successes"} <= set(summary[0])
    # A looser tolerance never needs more search steps for the same pair.
    for pair in range(4):
        found = [study.trials[k * 4 + pair].search_steps for k in range(3)]
        assert all(a is None or b <= a for a, b in zip(found, found[1:]))
    assert_figure(tmp_path / "fig7-tolerance.png", 900, 300)


def test_sensitivity_reports_one_row_per_setting(tmp_path):
    from dep_arm.experiments.sensitivity import run_sensitivity

    study = run_sensitivity(n_starts=1, n_targets=2, kappas=(2.0,), taus=(1.0, 10.0), out=tmp_path, record=False,
                            **SMALL)
    rows = read_csv(tmp_path / "sensitivity-summary.csv")
    assert [(float(r["kappa"]), float(r["tau"])) for r in rows] == [(2.0, 1.0), (2.0, 10.0)]
    assert rows[0]["successes"] == "0"  # tau = 1 forgets C0 in one step (DESIGN.md §1)
    assert sum(int(r["successes"]) for r in rows) == study.successes
    assert all(r.params.kappa == 2.0 for r in study.trials)
    assert [r.params.tau for r in study.trials] == [1.0, 1.0, 10.0, 10.0]
    assert_figure(tmp_path / "sensitivity.png", 700, 250)


def test_all_writes_every_experiment_and_a_summary(tmp_path):
    from dep_arm.experiments.suite import run_all

    suite = run_all(out=tmp_path, record=False, progress=quiet,
                    sizes=dict(reach=(2, 1), circle=(1, 1), tolerance=(1, 1), steps=2000, grid=Grid(2, size=3),
                               resolution=10, map_steps=200, cycle_steps=300))
    assert [s.experiment for s in suite.studies] == ["reach", "circle", "tolerance", "attractors", "limit-cycles"]
    assert suite.total == 2 + 1 + 6 + 4 + 4
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["summary"]["reach"]["trials"] == 2 and summary["successes"] == suite.successes
    md = (tmp_path / "summary.md").read_text()
    assert "| reach, ε = 0.01 m | 100/100" in md and "0.01 → 0.025 m" in md
    for name in ("reach.csv", "circle.csv", "tolerance-summary.csv", "attractors.csv", "limit-cycles.csv",
                 "traceable-radii.png",
                 "fig2a-limit-cycles.png", "fig2b-attractor-map.png", "fig5-reach-examples.png",
                 "fig6-circle-examples.png", "fig7-tolerance.png"):
        assert (tmp_path / name).is_file(), name
    # Robust success per trial, counted in the summary and the table.
    for name, study in (("reach", suite.studies[0]), ("circle", suite.studies[1])):
        rows = read_csv(tmp_path / f"{name}.csv")
        assert summary["summary"][name]["robust_successes"] == sum(r["robust"] == "True" for r in rows)
        assert summary["summary"][name]["robust_successes"] <= summary["summary"][name]["successes"]
        for row, trial in zip(rows, study.trials):
            assert (row["robust_K"] == "16") == trial.found
    assert "robust (all 16 perturbed rollouts succeed)" in md and "median divergence step" in md


def test_all_draws_the_chaos_horizon_and_a_divergence_map_whose_numbers_agree(tmp_path):
    from dep_arm.experiments.chaos import lower_median
    from dep_arm.experiments.suite import run_all

    suite = run_all(out=tmp_path, record=False, progress=quiet,
                    sizes=dict(reach=(2, 2), circle=(1, 1), tolerance=(1, 1), steps=3000, grid=Grid(2, size=4),
                               resolution=10, map_steps=200, cycle_steps=300))
    chaos = json.loads((tmp_path / "chaos.json").read_text())
    summary = json.loads((tmp_path / "summary.json").read_text())["summary"]
    assert summary["chaos"]["divergence_map"] == chaos["summary"]["divergence_map"]
    assert_figure(tmp_path / "chaos-horizon.png", 800, 350)
    assert_figure(tmp_path / "divergence-map.png", 1000, 400)
    assert {"chaos-horizon.png", "divergence-map.png", "chaos.json"} <= {p.split("/")[-1] for p in suite.files}
    # The horizon: one row per solution, its k/K the trial's robustness; the bins add up to them.
    horizon = read_csv(tmp_path / "chaos-horizon.csv")
    found = [(s.experiment, k, b) for s in suite.studies[:2] for k, b in enumerate(s.robustness) if b is not None]
    assert [(r["experiment"], int(r["trial"]), int(r["k"])) for r in horizon] == [(e, k, b.k) for e, k, b in found]
    bins = chaos["summary"]["bins"]
    assert sum(b["solutions"] for b in bins) == len(horizon)
    assert sum(b["rollouts_succeeded"] for b in bins) == sum(int(r["k"]) for r in horizon)
    # The map: the grid's 4^4 = 256 C0 as a 16 × 16 image in grid order; its median is the JSON's.
    m = chaos["summary"]["divergence_map"]
    rows = read_csv(tmp_path / "divergence-map.csv")
    assert m["candidates"] == len(rows) == 256 and m["shape"] == [16, 16]
    steps = np.array([-1 if r["divergence_step"] == "never" else int(r["divergence_step"]) for r in rows])
    assert lower_median(steps) == m["median_divergence_step"] == suite.chaos.divergence.median
    assert m["never"] == int((steps < 0).sum())
    assert [(int(r["row"]), int(r["col"])) for r in rows[:2]] == [(0, 0), (0, 1)] and rows[16]["row"] == "1"
    C0 = Grid(2, size=4).candidates(17, 18)[0]
    assert [float(rows[17][f"C0_{i}{j}"]) for i in range(2) for j in range(2)] == C0.ravel().tolist()
    # The map's nominal lane is the search's own rollout: the first trial's solution hits where it was found.
    first = suite.studies[0].trials[0]
    if first.found:
        assert int(rows[first.search_steps - 1]["nominal_hit_step"]) == first.hit_step


def test_lower_median_counts_never_as_later_than_every_step():
    from dep_arm.experiments.chaos import lower_median

    assert lower_median(np.array([5, -1, 3])) == 5
    assert lower_median(np.array([5, -1, -1])) is None
    assert lower_median(np.array([7, 1, 4, 9])) == 4


def test_robustness_can_be_turned_off_and_costs_no_columns_then(tmp_path):
    from dep_arm.experiments.reach import run_reach

    study = run_reach(n_starts=1, n_targets=2, tolerance=0.05, record=False, robust=False, out=tmp_path, **SMALL)
    assert study.robustness == [] and study.robust_successes is None
    assert "robust" not in read_csv(tmp_path / "reach.csv")[0]
    assert "robustness" not in json.loads((tmp_path / "reach.json").read_text())["trials"][0]


# --------------------------------------------------------------------------- command line


def test_no_robust_at_the_command_line_leaves_the_robustness_out(tmp_path):
    result = runner.invoke(experiment_app, ["circle", "--starts", "1", "--radii", "1", "--grid-size", "2", "--steps",
                                            "300", "--no-robust", "--no-record", "--json", "--out", str(tmp_path)])
    out = json.loads(result.stdout)
    assert "robustness" not in out["trials"][0] and "robust_successes" not in out["summary"]


def test_a_search_that_fails_makes_the_experiment_exit_1(tmp_path):
    result = runner.invoke(experiment_app, ["reach", "--starts", "1", "--targets", "1", "--grid-size", "2",
                                            "--steps", "30", "--tolerance", "1e-9", "--out", str(tmp_path),
                                            "--no-record", "--json"])
    assert result.exit_code == 1
    out = json.loads(result.stdout)
    assert out["successes"] == 0 and out["total"] == 1 and not (tmp_path / "recordings").exists()


def test_an_unwritable_out_is_a_one_line_error_with_exit_2(tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("")
    result = runner.invoke(experiment_app, ["reach", *SMALL_CLI, "--out", str(blocker)])
    assert result.exit_code == 2
    assert "is a file" in result.stderr and "Traceback" not in result.output
    with pytest.raises(OutputFolderError):
        from dep_arm.experiments.study import prepare_out

        prepare_out(blocker / "below")


@pytest.mark.parametrize("command", ["reach", "attractors", "all"])
def test_a_negative_seed_is_refused_with_exit_2(tmp_path, command):
    result = runner.invoke(experiment_app, [command, "--seed", "-3", "--out", str(tmp_path)])
    assert result.exit_code == 2
    assert "seed" in result.stderr and "Traceback" not in result.output


def test_bad_kappa_and_tolerance_lists_are_refused_with_exit_2(tmp_path):
    result = runner.invoke(experiment_app, ["tolerance", "--tolerances", "0.01,x", "--out", str(tmp_path)])
    assert result.exit_code == 2 and "tolerances" in result.stderr
    result = runner.invoke(experiment_app, ["reach", *SMALL_CLI, "--kappa", "-1", "--out", str(tmp_path)])
    assert result.exit_code == 2 and "kappa" in result.stderr


def test_experiment_errors_are_dep_arm_errors():
    assert issubclass(OutputFolderError, DepArmError)


def test_coverage_study_tabulates_fraction_per_start_and_tolerance(tmp_path):
    import csv as _csv
    import json as _json

    from dep_arm.experiments.coverage import run_coverage
    from dep_arm.kinematics import Arm, default_urdf_path
    from dep_arm.search.grid import Grid

    arm = Arm.from_urdf(default_urdf_path())
    study = run_coverage(arm, seed=0, n_starts=2, tolerances=(0.02, 0.05), resolution=0.1, steps=100,
                         grid=Grid(2, size=3), out=tmp_path, progress=None)
    assert len(study.rows) == 4
    for s in (0, 1):
        small, large = (r["coverage"] for r in study.rows if r["start_index"] == s)
        assert 0 <= small <= large <= 1  # a larger ε can only cover more cell centres
    with open(tmp_path / "coverage.csv") as f:
        rows = list(_csv.DictReader(f))
    assert len(rows) == 4 and float(rows[0]["coverage"]) == pytest.approx(study.rows[0]["coverage"])
    assert _json.loads((tmp_path / "coverage.json").read_text())["total"] == 4
    for png in ("coverage-vs-tolerance.png", "coverage-map.png"):
        assert (tmp_path / png).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and (tmp_path / png).stat().st_size > 10_000


def test_portable_paths_keep_strings_and_foreign_paths_and_relativise_the_rest(tmp_path):
    from dep_arm.experiments.study import portable_paths
    from dep_arm.kinematics.urdf import default_urdf_path

    value = {"files": [str(tmp_path / "a.csv"), tmp_path / "recordings" / "r.rrd"], "note": "/ is a slash",
             "urdf": str(default_urdf_path()), "other": "/elsewhere/arm.urdf", "n": 3}
    assert portable_paths(value, tmp_path) == {
        "files": ["a.csv", "recordings/r.rrd"], "note": "/ is a slash",
        "urdf": "urdf/planar_2dof/planar_2dof.urdf", "other": "/elsewhere/arm.urdf", "n": 3}


@pytest.mark.parametrize("command", ["circle-floors", "tolerance-orderfree"])
@pytest.mark.parametrize("seeds", ["0,1.5", "0,-1", "0,x"])
def test_seed_lists_of_the_seeded_studies_are_whole_numbers_or_refused_with_exit_2(tmp_path, command, seeds):
    result = runner.invoke(experiment_app, [command, "--seeds", seeds, "--out", str(tmp_path)])
    assert result.exit_code == 2
    assert "--seeds" in result.stderr and seeds in result.stderr and "Traceback" not in result.output
    assert not any(tmp_path.iterdir())  # refused before any work
