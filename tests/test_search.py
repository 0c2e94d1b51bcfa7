"""The search: compiled kernels equal to the reference rollout, grid order, search_steps."""

import hashlib
import json
import math
from pathlib import Path

import numpy as np
import pytest

from dep_arm.dep import normalise
from dep_arm.drivers import JointRange
from dep_arm.params import DepParams
from dep_arm.rollout import simulate
from dep_arm.search.grid import Grid
from dep_arm.search.search import make_circle_task, search, start_pose
from dep_arm.search.engines import run_kernel
from dep_arm.tasks import ReachTask

ENGINES = ["scalar", "simd"]


def random_reach_problem(arm, rng):
    q = rng.uniform(-math.pi, math.pi, size=(2, 2))
    start, target = arm.fk(q[0]), arm.fk(q[1])
    return start, ReachTask(target=target, tolerance=0.02)


@pytest.mark.parametrize("engine", ENGINES)
@pytest.mark.parametrize("c_reset", [False, True])
def test_reach_kernel_agrees_with_the_reference_rollout(arm, rng, engine, c_reset):
    params = DepParams(c_reset=c_reset)
    values = Grid(2).values
    for _ in range(3):
        start, task = random_reach_problem(arm, rng)
        q_start = start_pose(arm, start)
        x0 = task.driver.initial_input(q_start, JointRange.of(arm))
        C0s = values[rng.integers(0, 8, size=(12, 2, 2))]
        hit, best, _ = run_kernel(engine, task, arm, params, C0s, x0, q_start, 1500)
        for k in range(len(C0s)):
            ref = simulate(arm, task, params, C0s[k], x0, q_start, 1500)
            assert hit[k] == (-1 if ref.hit_step is None else ref.hit_step)
            assert best[k] == pytest.approx(ref.best, abs=1e-9)


@pytest.mark.parametrize("engine", ENGINES)
def test_circle_kernel_agrees_with_the_reference_rollout(arm, rng, engine):
    params = DepParams()
    values = Grid(2).values
    for radius in (0.4, 0.8):
        start = arm.fk(rng.uniform(-math.pi, math.pi, size=2))
        q_start = start_pose(arm, start)
        task = make_circle_task(arm, q_start, radius, 2 * math.pi / 100, 0.01)
        x0 = task.driver.initial_input(q_start, JointRange.of(arm))
        C0s = values[rng.integers(0, 8, size=(12, 2, 2))]
        hit, best, _ = run_kernel(engine, task, arm, params, C0s, x0, q_start, 1500)
        for k in range(len(C0s)):
            ref = simulate(arm, task, params, C0s[k], x0, q_start, 1500)
            assert hit[k] == (-1 if ref.hit_step is None else ref.hit_step)
            assert best[k] == pytest.approx(ref.best, abs=1e-9)


def brute_force_first(arm, task, start, params, grid, steps):
    """The definition of search_steps: first candidate in grid order that succeeds."""
    q_start = start_pose(arm, start)
    x0 = task.driver.initial_input(q_start, JointRange.of(arm))
    for k in range(len(grid)):
        ref = simulate(arm, task, params, grid.candidate(k), x0, q_start, steps)
        if ref.hit_step is not None:
            return k + 1, ref.hit_step
    return None, None


@pytest.mark.parametrize("engine", ENGINES)
@pytest.mark.parametrize("chunk_size", [1, 7, 256])
def test_search_steps_is_the_one_based_grid_position_of_the_first_success(arm, engine, chunk_size):
    grid = Grid(2, size=3)
    start, task = np.array([0.6, 0.3, 0.0]), ReachTask(target=[-0.6, -0.3], tolerance=0.02)
    params = DepParams()
    expected = brute_force_first(arm, task, start, params, grid, 400)
    result = search(arm, task, start, params, steps=400, grid=grid, chunk_size=chunk_size, engine=engine)
    assert result.found and (result.search_steps, result.hit_step) == expected
    assert result.search_steps > 1  # the case exercises candidates that fail first
    assert result.candidates_tried == result.search_steps
    np.testing.assert_array_equal(result.C0, grid.candidate(result.search_steps - 1))
    assert np.linalg.norm(result.rollout.ee[result.hit_step] - task.target) <= task.tolerance
    assert len(result.candidate_best) == result.candidates_tried
    assert np.all(result.candidate_hit[:-1] == -1) and result.candidate_hit[-1] == result.hit_step


def test_a_search_that_finds_nothing_reports_the_best_candidate(arm):
    grid = Grid(2, size=2)
    task = ReachTask(target=[0.3, 0.3], tolerance=1e-9)
    result = search(arm, task, [0.6, 0.3], steps=200, grid=grid, engine="scalar")
    assert not result.found and result.search_steps is None and result.hit_step is None
    assert result.candidates_tried == 16
    best = int(np.argmin(result.candidate_best))
    assert result.best_candidate == best + 1
    np.testing.assert_array_equal(result.C0, grid.candidate(best))
    assert result.rollout.steps == 200
    assert result.rollout.best == pytest.approx(result.candidate_best[best], abs=1e-9)


JSON_KEYS = {"task", "found", "search_steps", "candidates_tried", "hit_step", "C0", "initial_state",
             "params", "rollout_steps", "tolerance", "start", "target", "ee_at_hit",
             "joint_angles_at_hit", "urdf", "ee_frame", "recording", "elapsed_s"}


def test_the_json_object_carries_everything_needed_to_resimulate_the_claim(arm):
    from dep_arm.dep import dep_step, initial_state

    result = search(arm, ReachTask(target=[-0.6, -0.3], tolerance=0.02), [0.6, 0.3], steps=400,
                    grid=Grid(2, size=3), engine="scalar")
    out = json.loads(json.dumps(result.to_json()))
    assert JSON_KEYS <= out.keys()
    # Re-simulate from the JSON alone: eqs 6-8, theta = pi * y, the paper's 2-link geometry.
    params = DepParams(**out["params"])
    s = initial_state(out["initial_state"]["x_next"], out["C0"])
    for _ in range(out["hit_step"]):
        s = dep_step(s, params)
    theta = math.pi * s.x_next
    ee = [0.5 * math.cos(theta[0]) + 0.5 * math.cos(theta.sum()),
          0.5 * math.sin(theta[0]) + 0.5 * math.sin(theta.sum())]
    np.testing.assert_allclose(ee, out["ee_at_hit"][:2], atol=1e-12)
    assert math.dist(ee, out["target"][:2]) <= out["tolerance"]
    np.testing.assert_allclose(theta, out["joint_angles_at_hit"], atol=1e-12)
    assert out["search_steps"] == result.search_steps and out["task"] == "reach"


def test_circle_search_finds_a_verified_circle(arm):
    q_start = start_pose(arm, [0.6, 0.3])
    task = make_circle_task(arm, q_start, 0.6, 2 * math.pi / 100, 0.01)
    result = search(arm, task, [0.6, 0.3], steps=3000, grid=Grid(2, size=4), engine="scalar")
    assert result.found
    T = task.rotation_steps
    radial = task.radial_distance(result.rollout.ee[result.hit_step - T + 1: result.hit_step + 1])
    assert np.mean((radial - 0.6) ** 2) < 0.01
    out = result.to_json()
    assert out["radius"] == 0.6 and out["mse_at_hit"] < 0.01 and out["omega"] == pytest.approx(2 * math.pi / 100)


@pytest.mark.parametrize("chunk_size", [5, 256])
def test_fastest_objective_returns_the_fewest_step_candidate_of_an_exhaustive_scan(arm, chunk_size):
    grid = Grid(2, size=3)
    start, task = np.array([0.6, 0.3, 0.0]), ReachTask(target=[0.1, 0.4], tolerance=0.05)
    params = DepParams()
    q_start = start_pose(arm, start)
    x0 = task.driver.initial_input(q_start, JointRange.of(arm))
    hits = [simulate(arm, task, params, grid.candidate(k), x0, q_start, 400).hit_step for k in range(len(grid))]
    steps_needed = [h if h is not None else math.inf for h in hits]
    fastest = int(np.argmin(steps_needed))  # argmin keeps the first of equals: ties go to grid order
    assert steps_needed.count(steps_needed[fastest]) >= 1 and fastest > 0
    first = search(arm, task, start, params, steps=400, grid=grid, engine="scalar")
    result = search(arm, task, start, params, steps=400, grid=grid, engine="scalar", objective="fastest",
                    chunk_size=chunk_size)
    assert result.found and result.search_steps == fastest + 1 and result.hit_step == steps_needed[fastest]
    assert result.hit_step <= first.hit_step and result.to_json()["objective"] == "fastest"


def test_an_unknown_objective_is_refused(arm):
    from dep_arm.errors import ParameterError

    with pytest.raises(ParameterError, match="objective"):
        search(arm, ReachTask(target=[0.1, 0.4]), [0.6, 0.3], objective="best")


@pytest.mark.parametrize("circle", [False, True])
def test_compiled_dep_trajectories_are_bit_identical_to_the_reference_stepper(arm, rng, circle):
    from dep_arm.engine.scalar import trace_candidates

    params = DepParams(c_reset=circle)
    q_start = start_pose(arm, [0.6, 0.3])
    jr = JointRange.of(arm)
    x0 = (q_start - jr.centre) / jr.half_range
    C0s = Grid(2).values[rng.integers(0, 8, size=(6, 2, 2))]
    xs, ees = trace_candidates(circle, C0s, x0, params, 600, 1, jr, q_start, 2 * math.pi / 100, arm.chain)
    task = make_circle_task(arm, q_start, 0.5, 2 * math.pi / 100, 0.01) if circle else ReachTask(target=[0, 0.5])
    for k, C0 in enumerate(C0s):
        ref = simulate(arm, task, params, C0, x0, q_start, 600, stop_at_hit=False)
        np.testing.assert_array_equal(xs[k], ref.x)  # exact: chaos would amplify any difference
        np.testing.assert_allclose(ees[k], ref.ee, rtol=0, atol=1e-14)


def test_the_compiling_notice_knows_when_the_engines_kernels_are_cached(tmp_path, monkeypatch):
    from dep_arm.engine import simd  # noqa: F401  (compiles or loads nothing by itself)
    from dep_arm.search.engines import kernels_cached

    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path))
    assert not kernels_cached("simd") and not kernels_cached("scalar")
    package = Path(simd.__file__).resolve().parent
    where = tmp_path / f"simd_{hashlib.sha1(str(package).encode()).hexdigest()}"
    where.mkdir()
    (where / "reach._reach_kernel-1.py311.nbi").write_bytes(b"")
    assert kernels_cached("simd") and not kernels_cached("scalar")
    assert not kernels_cached("no_such_engine")


# --------------------------------------------------------------------------- eq 12's degenerate steps

NILPOTENT = np.array([[-1.0, 1.0], [-1.0, 1.0]])  # C0² = 0: DEP is at x = 0 after two steps
NILPOTENT_START, NILPOTENT_RADIUS = [-0.37810392680406546, -0.19319240572503538], 0.16465923133854998


def test_the_nilpotent_c0_traces_a_circle_only_with_a_frozen_elbow(arm):
    """It solved 6 of the 25 seed-0 circle trials under the "hold" rule, with DEP at rest; under the
    default "miss" rule (the paper's arithmetic) a DEP at rest traces nothing."""
    q_start = start_pose(arm, NILPOTENT_START)
    x0 = (q_start - arm.joint_centre) / arm.joint_half_range
    for rule, solves in (("hold", True), ("miss", False)):
        task = make_circle_task(arm, q_start, NILPOTENT_RADIUS, 2 * math.pi / 100, 0.01, degenerate=rule)
        rollout = simulate(arm, task, DepParams(), NILPOTENT, x0, q_start, 400, stop_at_hit=False)
        assert (rollout.hit_step is not None) == solves
        assert np.all(rollout.x[3:] == 0.0)  # at rest from step 3 on
        for engine in ("simd", "scalar"):
            hit, _, _ = run_kernel(engine, task, arm, DepParams(), NILPOTENT[None], x0, q_start, 400)
            assert (hit[0] >= 0) == solves, (rule, engine)


@pytest.mark.parametrize("engine", ["simd", "scalar"])
def test_the_default_circle_search_never_reports_a_window_with_a_degenerate_step(arm, engine):
    q_start = start_pose(arm, NILPOTENT_START)
    task = make_circle_task(arm, q_start, NILPOTENT_RADIUS, 2 * math.pi / 100, 0.01)
    assert task.degenerate == "miss"
    result = search(arm, task, NILPOTENT_START, steps=2000, engine=engine)
    assert result.found and not np.array_equal(result.C0, NILPOTENT)
    states = rollout_states(result)
    window = task.driver.degenerate_steps(states)[result.hit_step - task.rotation_steps + 1: result.hit_step + 1]
    assert not window.any()
    hold = search(arm, make_circle_task(arm, q_start, NILPOTENT_RADIUS, 2 * math.pi / 100, 0.01, "hold"),
                  NILPOTENT_START, steps=2000, engine=engine)
    assert hold.found and np.array_equal(hold.C0, NILPOTENT) and hold.to_json()["degenerate"] == "hold"
    assert result.to_json()["degenerate"] == "miss"


def rollout_states(result):
    from dep_arm.dep import dep_step, initial_state

    states = [initial_state(result.x0, result.C0)]
    for _ in range(result.hit_step):
        states.append(dep_step(states[-1], result.params))
    return states


@pytest.mark.parametrize("circle", [False, True])
def test_the_not_found_rollout_is_the_reference_rollout_computed_by_the_replay(arm, circle):
    """best_candidate_rollout (compiled) against the reference stepper: DEP states, C, Ĉ and joint
    angles bit for bit; positions and errors within the kernels' FK rounding."""
    from dep_arm.rollout import normalise_each
    from dep_arm.search.search import best_candidate_rollout

    params = DepParams(c_reset=circle)
    q_start = start_pose(arm, [0.6, 0.3])
    jr = JointRange.of(arm)
    x0 = (q_start - jr.centre) / jr.half_range
    task = make_circle_task(arm, q_start, 0.5, 2 * math.pi / 100, 1e-12) if circle else ReachTask([0, 0.5], 1e-12)
    C0 = Grid(2).candidate(2505)
    fast = best_candidate_rollout(arm, task, params, C0, x0, q_start, 700)
    ref = simulate(arm, task, params, C0, x0, q_start, 700, stop_at_hit=False)
    for name in ("x", "C", "C_hat", "joint_angles"):
        np.testing.assert_array_equal(getattr(fast, name), getattr(ref, name), err_msg=name)
    np.testing.assert_allclose(fast.ee, ref.ee, rtol=0, atol=1e-14)
    finite = np.isfinite(ref.error)
    np.testing.assert_array_equal(np.isfinite(fast.error), finite)
    np.testing.assert_allclose(fast.error[finite], ref.error[finite], rtol=1e-9, atol=1e-15)
    assert fast.hit_step is None and ref.hit_step is None
    assert fast.best == pytest.approx(ref.best, rel=1e-9)
    np.testing.assert_array_equal(normalise_each(ref.C, params)[1:], [normalise(c, params) for c in ref.C[1:]])
