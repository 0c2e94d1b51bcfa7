"""The robustness of a solution: K perturbed rollouts, what they report, and the chaos horizon.

The measured claims (DESIGN.md §6) are asserted with margins that held for every seed, δ and
perturbation tried (seeds 0-2; δ = 1e-12, 1e-9, 1e-6; x0, tanh, x0 + tanh, noise), so that they
are true of DEP rather than of one rounding (libm's tanh differs between machines).
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from dep_arm.engine.trajectory import replay
from dep_arm.errors import ParameterError
from dep_arm.params import DepParams
from dep_arm.robustness import Robustness, perturbed_starts, robust_first, solution_robustness
from dep_arm.search.grid import Grid
from dep_arm.search.engines import run_kernel
from dep_arm.search.search import make_circle_task
from dep_arm.tasks import ReachTask

STEPS = 20_000
#: A reach problem of the paper's arm, by joint angles (no IK): 30 solutions hit before step 50, 9 after 500.
Q_START, Q_TARGET = np.array([-1.26, 2.35]), np.array([-3.11, 2.02])


@pytest.fixture(scope="module")
def reach(arm):
    task = ReachTask(target=arm.fk(Q_TARGET), tolerance=0.01)
    x0 = Q_START / math.pi
    C0s = Grid(2).candidates(0, 4096)
    hits = run_kernel("simd", task, arm, DepParams(), C0s, x0, Q_START, STEPS)[0]
    return task, x0, C0s, hits


def test_one_unperturbed_rollout_is_the_nominal_one_exactly(arm, reach):
    task, x0, C0s, hits = reach
    for index in np.flatnonzero(hits >= 0)[[0, 5, -1]]:
        r = solution_robustness(arm, task, DepParams(), C0s[index], x0, K=1, perturb="x0", delta=0.0)
        assert r.hit_steps == [hits[index]] == [r.nominal_hit_step] and r.k == r.K == 1
        assert r.divergence_step is None and r.divergence_steps == [None]
    miss = np.flatnonzero(hits < 0)[0]
    r = solution_robustness(arm, task, DepParams(), C0s[miss], x0, K=1, perturb="x0", delta=0.0)
    assert r.k == 0 and r.hit_steps == [None] and r.nominal_hit_step is None


def test_the_json_object_is_the_issues(arm, reach):
    task, x0, C0s, hits = reach
    r = solution_robustness(arm, task, DepParams(), C0s[np.argmax(hits >= 0)], x0, K=4, seed=3)
    out = json.loads(json.dumps(r.to_json(), allow_nan=False))
    assert set(out) == {"k", "K", "perturbation", "hit_steps", "divergence_step"}
    assert out["K"] == 4 and len(out["hit_steps"]) == 4 and out["k"] == sum(h is not None for h in out["hit_steps"])
    assert out["perturbation"] == {"names": ["x0", "tanh"], "delta": 1e-9, "sigma": None, "seed": 3}


def test_every_solution_hitting_before_step_50_survives_x0_and_tanh(arm, reach):
    task, x0, C0s, hits = reach
    early = np.flatnonzero((hits >= 1) & (hits < 50))
    assert len(early) >= 20
    for index in early:
        r = solution_robustness(arm, task, DepParams(), C0s[index], x0)
        assert r.k == r.K == 16, (index, r.hit_steps)


@pytest.mark.parametrize("seed", [0, 1])
def test_solutions_hitting_after_step_500_rarely_survive(arm, reach, seed):
    """Measured: every one of the 9 keeps at most 3 of 16 rollouts, 0-6 of 144 in all, for every
    seed, δ and perturbation tried; asserted: none keeps half, and all keep under an eighth."""
    task, x0, C0s, hits = reach
    late = np.flatnonzero(hits > 500)
    assert len(late) >= 5
    ks = [solution_robustness(arm, task, DepParams(), C0s[i], x0, seed=seed).k for i in late]
    assert max(ks) < 8 and sum(ks) < 16 * len(late) / 8, ks


def test_the_median_divergence_step_is_the_lower_median_of_the_rollouts(arm, reach):
    task, x0, C0s, hits = reach
    r = solution_robustness(arm, task, DepParams(), C0s[np.flatnonzero(hits > 500)[0]], x0, K=5)
    steps = sorted(math.inf if d is None else d for d in r.divergence_steps)
    assert r.divergence_step == (None if steps[2] == math.inf else steps[2])
    assert r.divergence_step is not None  # a late hit: its perturbed paths leave the band


def test_tanh_alone_is_one_rollout_and_noise_is_seeded(arm, reach):
    task, x0, C0s, hits = reach
    C0 = C0s[np.flatnonzero(hits > 500)[0]]
    r = solution_robustness(arm, task, DepParams(), C0, x0, K=3, perturb="tanh")
    assert len(set(r.hit_steps)) == 1 and len(set(r.divergence_steps)) == 1
    noisy = [solution_robustness(arm, task, DepParams(), C0, x0, K=4, perturb="noise", sigma=1e-6, seed=s)
             for s in (5, 5, 6)]
    assert noisy[0] == noisy[1] and noisy[0].divergence_steps != noisy[2].divergence_steps
    assert noisy[0].perturbation == {"names": ["noise"], "delta": None, "sigma": 1e-6, "seed": 5}


def test_perturbed_starts_move_x0_by_delta_relative_in_unit_directions():
    x0 = np.array([0.3, -0.7])
    X = perturbed_starts(x0, 64, 1e-6, seed=1)
    u = (X / x0 - 1.0) / 1e-6
    np.testing.assert_allclose(np.sqrt((u * u).sum(axis=1)), 1.0, rtol=1e-6)
    assert np.all(u.min(axis=0) < -0.5) and np.all(u.max(axis=0) > 0.5)  # every direction, both signs
    assert np.array_equal(X, perturbed_starts(x0, 64, 1e-6, seed=1))
    assert np.array_equal(perturbed_starts(x0, 3, 0.0, seed=1), np.tile(x0, (3, 1)))


def test_robust_first_returns_the_first_nominal_success_whose_rollouts_all_survive(arm, reach):
    task, x0, C0s, hits = reach
    # From the late solutions on: the first candidates checked are the fragile ones.
    late = np.flatnonzero(hits > 500)
    C0s_tail = C0s[late[0]:]
    found = robust_first(arm, task, DepParams(), C0s_tail, x0, nominal_hits=hits[late[0]:])
    assert found.index is not None and found.robustness.k == found.robustness.K == 16
    before = np.flatnonzero(hits[late[0]:late[0] + found.index] >= 0)
    assert found.checked == len(before) + 1 >= 2
    for b in before:
        assert solution_robustness(arm, task, DepParams(), C0s_tail[b], x0).k < 16
    again = robust_first(arm, task, DepParams(), C0s_tail[:found.index + 1], x0)  # computes the nominal hits
    assert again.index == found.index and again.robustness == found.robustness
    none = robust_first(arm, task, DepParams(), C0s[:8], x0, nominal_hits=np.full(8, -1))
    assert none.index is None and none.robustness is None and none.checked == 0


def test_a_circle_solution_replays_as_its_nominal_rollout(arm):
    q_start = np.array([0.4, 1.2])
    task = make_circle_task(arm, q_start, 0.7, 2 * math.pi / 100, 0.01)
    x0 = q_start / math.pi
    C0s = Grid(2).candidates(1700, 1750)
    hits = run_kernel("simd", task, arm, DepParams(), C0s, x0, q_start, 3000)[0]
    index = np.flatnonzero(hits >= 0)[0]
    r = solution_robustness(arm, task, DepParams(), C0s[index], x0, q_start=q_start, K=1, perturb="x0", delta=0.0,
                            steps=3000)
    assert r.hit_steps == [hits[index]] and r.divergence_step is None
    r = solution_robustness(arm, task, DepParams(), C0s[index], x0, q_start=q_start, K=8, steps=3000)
    assert r.K == 8 and all(h is None or h >= task.rotation_steps for h in r.hit_steps)


def test_more_rollouts_than_a_block_measure_each_against_the_nominal(arm, reach):
    task, x0, C0s, hits = reach
    C0 = C0s[np.flatnonzero(hits > 500)[0]]
    big = solution_robustness(arm, task, DepParams(), C0, x0, K=70, seed=2)
    small = solution_robustness(arm, task, DepParams(), C0, x0, K=16, seed=2)
    assert big.hit_steps[:16] == small.hit_steps and big.divergence_steps[:16] == small.divergence_steps
    assert len(big.hit_steps) == 70


@pytest.mark.parametrize("options, match", [
    (dict(K=0), "K"), (dict(K=2.5), "K"), (dict(perturb="wind"), "x0, tanh, noise"), (dict(perturb=()), "perturb"),
    (dict(perturb=("x0", "x0")), "distinct"), (dict(delta=-1e-9), "delta"), (dict(delta=math.nan), "delta"),
    (dict(perturb="noise"), "sigma"), (dict(sigma=1e-3), "add 'noise'"), (dict(seed=-1), "seed"),
    (dict(steps=0), "steps"), (dict(C0=np.eye(3)), "shape"), (dict(x0=[math.nan, 0.0]), "x0"),
])
def test_bad_inputs_are_refused_with_what_is_valid(arm, options, match):
    task = ReachTask(target=[0.3, 0.4], tolerance=0.01)
    args = dict(C0=np.eye(2), x0=[0.1, 0.2])
    args.update({k: options.pop(k) for k in ("C0", "x0") if k in options})
    with pytest.raises(ParameterError, match=match):
        solution_robustness(arm, task, DepParams(), args["C0"], args["x0"], **options)


def test_a_circle_task_needs_its_start_pose(arm):
    task = make_circle_task(arm, np.array([0.4, 1.2]), 0.7, 2 * math.pi / 100, 0.01)
    with pytest.raises(ParameterError, match="q_start"):
        solution_robustness(arm, task, DepParams(), np.eye(2), [0.1, 0.2])


def test_results_hold_no_nan(arm, reach):
    task, x0, C0s, hits = reach
    r = solution_robustness(arm, task, DepParams(), C0s[np.flatnonzero(hits > 500)[0]], x0, K=8,
                            perturb=("x0", "tanh", "noise"), sigma=1e-7)
    tr = replay(arm, task, DepParams(), C0s[:3], x0, steps=500, every=5, until="steps", sigma=1e-3)
    assert all(np.all(np.isfinite(a)) for a in (tr.x, tr.C, tr.joint_angles, tr.ee, tr.error, tr.best))
    assert "NaN" not in json.dumps(r.to_json()) and isinstance(r, Robustness)


# --------------------------------------------------------------------------- the search and the command line


def test_the_robust_objective_returns_the_first_success_that_survives_every_perturbed_rollout(arm):
    from dep_arm.search.search import search

    task = ReachTask(target=arm.fk(Q_TARGET), tolerance=0.01)
    start = arm.fk(Q_START)
    # Sensor noise of σ = 2e-3: here the first two successes in grid order (search steps 38 and 39)
    # do not survive it and the third does. The noise is seeded but drawn through libm's log, so
    # another machine may pass over other candidates: the assertions hold for any outcome.
    options = {"K": 8, "perturb": ("noise",), "sigma": 2e-3}
    first = search(arm, task, start)
    robust = search(arm, task, start, objective="robust", robust=options)
    assert first.found and robust.found and robust.search_steps >= first.search_steps
    assert robust.robustness["k"] == robust.robustness["K"] == 8
    # Every success the robust search passed over fails some perturbed rollout.
    passed_over = np.flatnonzero(robust.candidate_hit[:robust.search_steps - 1] >= 0)
    assert robust.search_steps == first.search_steps or first.search_steps - 1 in passed_over
    for index in passed_over:
        check = solution_robustness(arm, task, DepParams(), robust.grid.candidate(int(index)), robust.x0,
                                    q_start=robust.q_start, **options)
        assert not check.all_succeed
    assert json.loads(json.dumps(robust.to_json()))["robustness"] == robust.robustness


def test_robust_reports_the_solutions_robustness_and_no_robust_refuses_perturbation_options():
    from typer.testing import CliRunner

    from dep_arm_cli import app

    runner = CliRunner()
    base = ["reach", "--start", "0.6,0.3", "--target", "-0.5,0.5", "--no-record", "--json"]
    out = runner.invoke(app, [*base, "--robust", "4", "--perturb", "x0", "--delta", "1e-6"])
    assert out.exit_code == 0, out.output
    robustness = json.loads(out.stdout)["robustness"]
    assert set(robustness) == {"k", "K", "perturbation", "hit_steps", "divergence_step"}
    assert robustness["K"] == 4 == len(robustness["hit_steps"])
    assert robustness["perturbation"]["names"] == ["x0"] and robustness["perturbation"]["delta"] == 1e-6
    # --perturb alone sets the default K = 16 rollouts' perturbation; --no-robust turns them off
    alone = json.loads(runner.invoke(app, [*base, "--perturb", "x0"]).stdout)["robustness"]
    assert alone["K"] == 16 and alone["perturbation"]["names"] == ["x0"]
    refused = runner.invoke(app, [*base, "--no-robust", "--perturb", "x0"])
    assert refused.exit_code == 2 and "--perturb" in refused.output and "--no-robust" in refused.output
    assert "robustness" not in json.loads(runner.invoke(app, [*base, "--no-robust"]).stdout)  # only when not refused


@pytest.mark.parametrize("args, says", [
    (["--robust", "10000000"], "--robust = 10000000 is invalid: must be a whole number from 1 to 4,096"),
    (["--robust", "4", "--perturb", "x0,x0"], "--perturb = 'x0,x0' is invalid: must be one or more distinct"),
    (["--robust", "4", "--delta", "5"], "--delta = 5.0 is invalid"),
])
def test_bad_robustness_options_are_refused_naming_the_option_as_typed(args, says):
    from typer.testing import CliRunner

    from dep_arm_cli import app

    refused = CliRunner().invoke(app, ["reach", "--start", "0.6,0.3", "--target", "-0.5,0.5", "--no-record", *args])
    assert refused.exit_code == 2
    line = refused.output.replace("\n", " ")
    assert says in line and "K = " not in line and "perturb = (" not in line


def test_a_robust_recording_draws_the_perturbed_rollouts_on_the_solutions_timeline(tmp_path):
    pytest.importorskip("rerun")
    from typer.testing import CliRunner

    from dep_arm_cli import app
    from dep_arm.recording import read_summary

    out = tmp_path / "r.rrd"
    done = CliRunner().invoke(app, ["reach", "--start", "0.6,0.3", "--target", "-0.5,0.5", "--robust", "4",
                                    "--record", str(out), "--json"])
    assert done.exit_code == 0, done.output
    result = json.loads(done.stdout)
    summary = read_summary(out)
    for j in range(4):
        assert f"/world/robust/{j}" in summary and f"/dep/x/robust/{j}" in summary
    # The four tips at every step of the solution's rollout (steps 0 … hit), plus the static style row.
    assert summary["/world/robust/tips"] == result["hit_step"] + 2
    assert "perturbed rollouts" in (tmp_path / "r.rrd").read_bytes().decode("latin-1")  # the headline says so


def test_robust_solutions_of_the_reach_protocol_are_reproduced_by_the_libm_tanh_reference(arm, monkeypatch):
    """Every robust solution of the paper's reach protocol (a reduced one: 3 starts × 3 targets) also
    succeeds when the readable reference stepper uses libm's tanh (math.tanh) instead of the
    project's: a different, equally valid implementation of eq 7 reproduces it."""
    import dep_arm.dep
    from dep_arm.experiments import protocols
    from dep_arm.rollout import simulate
    from dep_arm.search.search import search

    protocol = protocols.reach_protocol(arm, seed=0, n_starts=3, n_targets=3)
    found = []
    for _, _, start, target in protocol.pairs():
        result = search(arm, ReachTask(target=target, tolerance=0.01), start, objective="robust")
        if result.found:
            found.append(result)
    assert len(found) >= 7
    monkeypatch.setattr(dep_arm.dep, "tanh", math.tanh)
    for result in found:
        task = ReachTask(target=result.target, tolerance=result.tolerance)
        libm = simulate(arm, task, result.params, result.C0, result.x0, result.q_start, result.rollout_steps)
        assert libm.hit_step is not None, (result.start.tolist(), result.target.tolist(), result.search_steps)


def test_the_robustness_radius_is_the_largest_delta_up_to_which_the_share_succeeds(arm):
    """Each δ of the ladder counts what solution_robustness counts with x0 alone; the radius is the last
    δ before the first one below the share: an early hit holds at 1e-12, x0 moved by 30 % loses it."""
    from dep_arm.robustness import robustness_radius
    from dep_arm.search.search import start_pose

    params = DepParams()
    q = start_pose(arm, np.array([0.6, 0.3, 0.0]))
    x0 = q / np.pi
    task = ReachTask(target=np.array([-0.5, 0.5, 0.0]), tolerance=0.05)
    C0s = Grid(2).candidates(0, 4096)
    hit, _, _ = run_kernel("simd", task, arm, params, C0s, x0, q, 400)
    C0 = C0s[int(np.flatnonzero((hit >= 1) & (hit < 60))[0])]
    ladder = (1e-12, 1e-6, 0.3)
    out = robustness_radius(arm, task, params, C0, x0, q_start=q, deltas=ladder, steps=400)
    ks = [solution_robustness(arm, task, params, C0, x0, q_start=q, perturb=("x0",), delta=d, steps=400).k
          for d in ladder]
    assert [s["k"] for s in out["ladder"]] == ks
    assert ks[0] == 16 and ks[-1] < 15
    assert out["radius"] == (1e-6 if ks[1] >= 15 else 1e-12)
