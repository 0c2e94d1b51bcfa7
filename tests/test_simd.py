"""The SIMD search engine against the reference, one candidate at a time.

The DEP oracle is ``dep.dep_step`` itself: it and the engine perform the same IEEE operations
in the same order with the same tanh (``fastmath.fast_tanh``), so their DEP states are compared
bit for bit. Forward kinematics is checked by Rodrigues' formula, and the reach and circle
success rules as the tasks define them.
"""

from __future__ import annotations

import math
import platform
import re

import numba
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from dep_arm.dep import dep_step, initial_state
from dep_arm.drivers import JointRange
from dep_arm.params import DepParams

from dep_arm.engine import simd
from dep_arm.engine.simd import circle, kinematics, lanes, reach, stages

GRID = np.linspace(-1.0, 1.0, 8)
PARAMS = dict(tau=10.0, kappa=2.0, rho=1e-6, h=0.0)
OMEGA = 2 * math.pi / 100  # T = 100 steps


# --------------------------------------------------------------------------- arms


def chain_arrays(origins, axes, rotations=None, ee_offset=(0.5, 0.0, 0.0)):
    m = len(origins)
    rot = np.array(rotations if rotations is not None else [np.eye(3)] * m, dtype=float)
    axes = np.array(axes, dtype=float)
    axes /= np.linalg.norm(axes, axis=1, keepdims=True)
    return (np.array(origins, dtype=float), rot, axes, np.arange(m, dtype=np.int64), np.array(ee_offset, dtype=float))


def rot_x(angle):
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


#: The paper's arm: two revolute joints about z, l1 = l2 = 0.5 m.
PLANAR_2 = chain_arrays([[0, 0, 0], [0.5, 0, 0]], [[0, 0, 1], [0, 0, 1]])
#: A 3-joint chain with tilted axes and a rotated placement: nothing planar to lean on.
TILTED_3 = chain_arrays(
    [[0, 0, 0.1], [0.4, 0.05, 0], [0.3, 0, 0.1]],
    [[0, 0, 1], [0.2, 1, 0.1], [1, 0.3, -0.2]],
    rotations=[np.eye(3), rot_x(0.3), rot_x(-0.5) @ rot_x(0.1)],
    ee_offset=(0.25, 0.05, -0.02),
)
ARMS = {2: PLANAR_2, 3: TILTED_3}


# --------------------------------------------------------------------------- the oracle


def dep_rollout(C0, x0, c_reset, steps, tau, kappa, rho, h):
    """(t, x_prev, x, x_next, C) after each step t = 1 … steps: the reference ``dep_step``."""
    params = DepParams(tau=tau, kappa=kappa, rho=rho, h=h, c_reset=c_reset)
    state = initial_state(x0, C0)
    for _ in range(steps):
        state = dep_step(state, params)
        yield state.t, list(state.x_prev), list(state.x), list(state.x_next), state.C.tolist()


def rodrigues(axis, angle):
    k = np.array([[0.0, -axis[2], axis[1]], [axis[2], 0.0, -axis[0]], [-axis[1], axis[0], 0.0]])
    return np.eye(3) + math.sin(angle) * k + (1.0 - math.cos(angle)) * (k @ k)


def forward_kinematics(theta, arm):
    origin, rot, axis, index, ee = arm
    p = ee.copy()
    for j in reversed(range(len(index))):
        p = origin[j] + rot[j] @ rodrigues(axis[j], theta[index[j]]) @ p
    return p


def reach_oracle(C0, x0, c_reset, steps, centre, half, arm, target, tol):
    best = math.inf
    for t, _, _, xn, _ in dep_rollout(C0, x0, c_reset, steps, **PARAMS):
        d = forward_kinematics(centre + half * np.array(xn), arm) - target
        dist = math.sqrt((d[0] * d[0] + d[1] * d[1]) + d[2] * d[2])
        best = min(best, dist)
        if dist <= tol:
            return t, best
    return -1, best


def circle_oracle(C0, x0, c_reset, steps, q_start, arm, axis_origin, axis_dir, radius, tol, miss=True):
    T = math.ceil(2 * math.pi / OMEGA)
    theta = np.array(q_start, dtype=float)
    errors, best = [], math.inf
    for t, xp, x, xn, _ in dep_rollout(C0, x0, c_reset, steps, **PARAMS):
        new, old, far = np.subtract(xn, x), np.subtract(x, xp), np.subtract(xn, xp)
        b2, c2, a2 = sum(v * v for v in new), sum(v * v for v in old), sum(v * v for v in far)
        b, c = math.sqrt(b2), math.sqrt(c2)
        with np.errstate(all="ignore"):
            cos = (b2 + c2 - a2) / (2.0 * b * c) if b * c > 0 else math.nan
        if miss:  # the paper's arithmetic: no angle at b = 0, c = 0 or a non-finite cosine; θ2 shows its last
            degenerate = b2 == 0.0 or c2 == 0.0 or not math.isfinite(cos)
        else:  # "hold": drivers.DEGENERATE_SPEED, and the step counts
            degenerate = False
        if (not degenerate) if miss else (b >= 1e-12 and c >= 1e-12):
            theta[1] = math.acos(min(1.0, max(-1.0, cos)))
        theta[0] = q_start[0] + OMEGA * t
        d = forward_kinematics(theta, arm) - axis_origin
        radial = d - (d @ axis_dir) * axis_dir
        errors.append(math.inf if degenerate else (float(np.linalg.norm(radial)) - radius) ** 2)
        if t >= T:
            mse = float(np.mean(errors[-T:]))
            best = min(best, mse)
            if mse < tol:
                return t, best, mse
    return -1, best, math.inf


def between_sorted(values, k):
    """A tolerance strictly between the k-th and (k+1)-th smallest values: about k hits."""
    v = np.sort(np.asarray(values))
    return 0.5 * (v[k - 1] + v[k])


# --------------------------------------------------------------------------- fixtures


def case(n, seed, K=10):
    rng = np.random.default_rng(seed)
    C0s = rng.choice(GRID, size=(K, n, n))
    x0 = rng.uniform(-1, 1, n)
    return C0s, x0


def run_reach(C0s, x0, c_reset, steps, arm, target, tol, centre=None, half=None, **options):
    n = x0.shape[0]
    centre = np.zeros(n) if centre is None else centre
    half = np.full(n, math.pi) if half is None else half
    return simd.reach_search(C0s, x0, DepParams(**PARAMS, c_reset=c_reset), steps, JointRange(centre, half), arm,
                             target, tol, **options)


def run_circle(C0s, x0, c_reset, steps, q_start, arm, axis_origin, axis_dir, radius, tol, **options):
    return simd.circle_search(C0s, x0, DepParams(**PARAMS, c_reset=c_reset), steps, q_start, OMEGA, arm,
                              axis_origin, axis_dir, radius, tol, **options)


# --------------------------------------------------------------------------- DEP


@pytest.mark.parametrize("n", [2, 3])
@pytest.mark.parametrize("c_reset", [False, True])
def test_dep_state_of_every_lane_is_bit_identical_to_the_oracle(n, c_reset):
    """Loaded and stepped as the kernels do it: a queue of 6 candidates, the C reset per lane."""
    C0s, x0 = case(n, seed=10 + n, K=6)
    layout, queue = lanes._layout(n), lanes._queue_layout(n, 0)
    xp, x, xn, c, lane_t = layout.x_prev, layout.x, layout.x_next, layout.c, queue.lane_t
    S = np.empty((queue.count, simd.LANES))
    lanes._start_queue(S, n, 0, C0s, 0, len(C0s), x0)
    oracles = [dep_rollout(C0, x0, c_reset, 300, **PARAMS) for C0 in C0s]
    for _ in range(300):
        if c_reset:
            lanes._reset_lanes_at_c_reset_step(S, n, 0)
        stages._dep_step(S, n, *PARAMS.values())
        S[lane_t] += 1.0
        for lane, oracle in enumerate(oracles):
            _, o_xp, o_x, o_xn, o_C = next(oracle)
            assert list(S[xn:xn + n, lane]) == o_xn and list(S[x:x + n, lane]) == o_x
            assert list(S[xp:xp + n, lane]) == o_xp
            assert list(S[c:c + n * n, lane]) == [v for row in o_C for v in row]
    # Lanes past the last candidate repeat it.
    state_rows = list(range(xp, xn + n)) + list(range(c, c + n * n))
    assert np.array_equal(S[state_rows, len(C0s) - 1], S[state_rows, -1])


# --------------------------------------------------------------------------- reach


@pytest.mark.parametrize("n", [2, 3])
@pytest.mark.parametrize("c_reset", [False, True])
def test_reach_hit_steps_and_best_distances_equal_the_oracle(n, c_reset):
    C0s, x0 = case(n, seed=30 + n + 2 * c_reset)
    arm = ARMS[n]
    rng = np.random.default_rng(40 + n)
    target = forward_kinematics(rng.uniform(-2, 2, n), arm)
    steps = 1000
    loose = [reach_oracle(C0, x0, c_reset, steps, np.zeros(n), np.full(n, math.pi), arm, target, -1.0)[1] for C0 in C0s]
    tol = between_sorted(loose, 5)  # about half the candidates reach it
    expected = [reach_oracle(C0, x0, c_reset, steps, np.zeros(n), np.full(n, math.pi), arm, target, tol) for C0 in C0s]
    hit, best = run_reach(C0s, x0, c_reset, steps, arm, target, tol)
    assert list(hit) == [e[0] for e in expected]
    assert 0 < np.sum(hit >= 0) < len(C0s)
    np.testing.assert_allclose(best, [e[1] for e in expected], rtol=1e-12, atol=1e-14)


@pytest.mark.parametrize("task", ["reach", "circle"])
def test_first_only_completes_every_candidate_up_to_the_first_hit_and_drops_later_ones(task):
    """The search's "first" objective: the kernel stops itself, in every queue, once the lowest
    hitting candidate is known; up to it the results are those of the full scan."""
    n, steps = 2, 3000
    C0s = np.random.default_rng(71).choice(GRID, size=(4096, n, n))  # two queues of 2048 on 2 threads
    x0 = np.array([-0.1183, 0.5319])
    if task == "reach":
        target = forward_kinematics(np.array([0.4, -1.3]), PLANAR_2)
        full_hit, full_best = run_reach(C0s, x0, False, steps, PLANAR_2, target, 0.02)
        out = np.zeros(len(C0s), dtype=np.int64)
        hit, best = run_reach(C0s, x0, False, steps, PLANAR_2, target, 0.02, first_only=True, steps_out=out)
    else:
        q_start = x0 * math.pi
        args = (q_start, PLANAR_2, np.zeros(3), np.array([0.0, 0.0, 1.0]), 0.5, 0.02)
        full_hit, full_best, _ = run_circle(C0s, x0, False, steps, *args)
        out = np.zeros(len(C0s), dtype=np.int64)
        hit, best, _ = run_circle(C0s, x0, False, steps, *args, first_only=True, steps_out=out)
    first = int(np.flatnonzero(full_hit >= 0)[0])
    assert 0 < first < 2048  # a hit in the first queue: the second queue's candidates are all later
    np.testing.assert_array_equal(hit[:first + 1], full_hit[:first + 1])
    np.testing.assert_array_equal(best[:first + 1], full_best[:first + 1])
    assert (out[:first + 1] > 0).all()  # every candidate up to the first hit was simulated
    # How far the other queue got depends on the threads' timing; with one queue it does not:
    # the candidates after those in the lanes at the hit are never started.
    threads = numba.get_num_threads()
    numba.set_num_threads(1)
    try:
        out[:] = 0
        if task == "reach":
            run_reach(C0s, x0, False, steps, PLANAR_2, target, 0.02, first_only=True, steps_out=out)
        else:
            run_circle(C0s, x0, False, steps, *args, first_only=True, steps_out=out)
    finally:
        numba.set_num_threads(threads)
    assert (out[:first + 1] > 0).all() and (out[first + simd.LANES + 1:] == 0).all()


def test_reach_uses_each_joints_range_centre_and_half_range():
    C0s, x0 = case(2, seed=50)
    centre, half = np.array([0.3, -0.2]), np.array([1.0, 2.5])
    target = np.array([0.4, 0.5, 0.0])
    expected = [reach_oracle(C0, x0, False, 800, centre, half, PLANAR_2, target, 0.05) for C0 in C0s]
    hit, best = run_reach(C0s, x0, False, 800, PLANAR_2, target, 0.05, centre=centre, half=half)
    assert list(hit) == [e[0] for e in expected]
    np.testing.assert_allclose(best, [e[1] for e in expected], rtol=1e-12)


def test_a_resting_arm_stays_at_its_start_pose():
    """C0 = 0 and x0 = 0: C stays 0, y = tanh(0) = 0, θ = 0; the start pose is hit at t = 1."""
    start = forward_kinematics(np.zeros(2), PLANAR_2)  # (1, 0, 0)
    hit, best = run_reach(np.zeros((3, 2, 2)), np.zeros(2), False, 500, PLANAR_2, start, 0.0)
    assert list(hit) == [1, 1, 1] and list(best) == [0.0, 0.0, 0.0]
    hit, best = run_reach(np.zeros((3, 2, 2)), np.zeros(2), False, 500, PLANAR_2, start + [0, 0.1, 0], 0.05)
    assert list(hit) == [-1, -1, -1]
    np.testing.assert_allclose(best, 0.1, rtol=1e-15)


def test_the_start_pose_is_hit_at_step_one_exactly_when_the_first_move_is_within_tol():
    C0s, x0 = case(2, seed=60, K=8)
    start = forward_kinematics(math.pi * x0, PLANAR_2)
    first_move = [reach_oracle(C0, x0, False, 1, np.zeros(2), np.full(2, math.pi), PLANAR_2, start, -1.0)[1]
                  for C0 in C0s]
    tol = between_sorted(first_move, 4)
    hit, _ = run_reach(C0s, x0, False, 300, PLANAR_2, start, tol)
    for h, move in zip(hit, first_move):
        assert (h == 1) == (move <= tol)


# --------------------------------------------------------------------------- circle


@pytest.mark.parametrize("n", [2, 3])
@pytest.mark.parametrize("c_reset", [False, True])
@pytest.mark.parametrize("miss", [True, False])
def test_circle_hit_steps_and_mean_square_errors_equal_the_oracle(n, c_reset, miss):
    C0s, x0 = case(n, seed=70 + n + 2 * c_reset)
    arm = ARMS[n]
    q_start = np.random.default_rng(80 + n).uniform(-1, 1, n)
    axis_origin, axis_dir = arm[0][0], arm[1][0] @ arm[2][0]
    radius, steps = 0.6, 1000
    loose = [circle_oracle(C0, x0, c_reset, steps, q_start, arm, axis_origin, axis_dir, radius, -1.0, miss)[1]
             for C0 in C0s]
    tol = between_sorted(loose, 5)
    expected = [circle_oracle(C0, x0, c_reset, steps, q_start, arm, axis_origin, axis_dir, radius, tol, miss)
                for C0 in C0s]
    hit, best, mse = run_circle(C0s, x0, c_reset, steps, q_start, arm, axis_origin, axis_dir, radius, tol, miss=miss)
    assert list(hit) == [e[0] for e in expected]
    assert 0 < np.sum(hit >= 0) < len(C0s)
    np.testing.assert_allclose(best, [e[1] for e in expected], rtol=1e-9, atol=1e-15)
    np.testing.assert_allclose(mse, [e[2] for e in expected], rtol=1e-9, atol=1e-15)
    assert np.all(np.isinf(mse[hit < 0]))


def test_a_resting_arm_traces_its_start_radius_with_the_elbow_held_only_under_the_hold_rule():
    """b = c = 0 at rest: under "hold" θ2 keeps its start value and the tip circles at a fixed radius;
    under "miss" (the default) no step of a DEP at rest counts, so it never succeeds."""
    q_start = np.array([0.2, 1.1])
    r0 = float(np.linalg.norm(forward_kinematics(q_start, PLANAR_2)[:2]))
    axis = (np.zeros(3), np.array([0.0, 0.0, 1.0]))
    hit, best, mse = run_circle(np.zeros((2, 2, 2)), np.zeros(2), False, 400, q_start, PLANAR_2, *axis, 0.5, 1.0,
                                miss=False)
    assert list(hit) == [100, 100]  # the first t >= T
    np.testing.assert_allclose(mse, (r0 - 0.5) ** 2, rtol=1e-12)
    _, best, mse = run_circle(np.zeros((2, 2, 2)), np.zeros(2), False, 400, q_start, PLANAR_2, *axis, 0.5,
                              (r0 - 0.5) ** 2 * 0.5, miss=False)
    np.testing.assert_allclose(best, (r0 - 0.5) ** 2, rtol=1e-12)
    assert np.all(np.isinf(mse))
    for cycles in (True, False):
        hit, best, mse = run_circle(np.zeros((2, 2, 2)), np.zeros(2), False, 400, q_start, PLANAR_2, *axis, 0.5,
                                    1e9, cycles=cycles)
        assert list(hit) == [-1, -1] and np.all(np.isinf(best)) and np.all(np.isinf(mse))


def test_circle_without_a_full_rotation_has_no_score():
    hit, best, mse = run_circle(*case(2, seed=90), False, 99, np.zeros(2), PLANAR_2,
                                np.zeros(3), np.array([0.0, 0.0, 1.0]), 0.5, 1e9)
    assert np.all(hit == -1) and np.all(np.isinf(best)) and np.all(np.isinf(mse))


# --------------------------------------------------------------------------- lane queues and repeating states


def paper_grid():
    """The paper's 8⁴ grid, C0[0, 0] slowest."""
    return np.array(np.meshgrid(GRID, GRID, GRID, GRID, indexing="ij")).reshape(4, -1).T.reshape(-1, 2, 2).copy()


@pytest.mark.parametrize("n, c_reset", [(2, False), (2, True), (3, False)])
def test_finishing_a_candidate_whose_state_repeats_changes_no_result(n, c_reset):
    """A lane whose DEP state equals an earlier one can only revisit tested poses: stopping it
    there gives the hit steps and best distances of simulating every step, to the bit."""
    if n == 2:
        C0s, x0 = paper_grid()[::7], np.array([-0.118, 0.532])  # 586: several blocks per queue
    else:
        C0s, x0 = case(3, seed=70, K=300)
    arm, steps = ARMS[n], 3000
    target = forward_kinematics(np.random.default_rng(71).uniform(-2, 2, n), arm)
    misses_everything = -1.0
    some_hit = between_sorted(run_reach(C0s, x0, c_reset, steps, arm, target, misses_everything)[1], 40)
    for tol in (misses_everything, some_hit):
        early, full = np.zeros(len(C0s), dtype=np.int64), np.zeros(len(C0s), dtype=np.int64)
        hit, best = run_reach(C0s, x0, c_reset, steps, arm, target, tol, steps_out=early)
        hit_full, best_full = run_reach(C0s, x0, c_reset, steps, arm, target, tol, cycles=False, steps_out=full)
        assert np.array_equal(hit, hit_full) and np.array_equal(best, best_full)
        missed = hit < 0
        assert np.all(full[missed] == steps) and np.all(early[~missed] == hit[~missed])
        assert np.mean(early[missed] < steps) > 0.3  # the test means something: many misses end early


@pytest.mark.parametrize("n, c_reset", [(2, False), (2, True), (3, False)])
def test_finishing_a_circle_whose_state_repeats_changes_no_result(n, c_reset):
    """The circle's window repeats a while after the DEP state does (lcm of the two periods):
    finishing there gives the results of simulating every step, to the bit."""
    if n == 2:
        C0s, x0 = paper_grid()[::9], np.array([-0.118, 0.532])
    else:
        C0s, x0 = case(3, seed=73, K=200)
    arm, steps = ARMS[n], 3000
    q_start = np.random.default_rng(74).uniform(-1, 1, n)
    axis_origin, axis_dir = arm[0][0], arm[1][0] @ arm[2][0]
    misses_everything = 0.0
    some_hit = between_sorted(run_circle(C0s, x0, c_reset, steps, q_start, arm, axis_origin, axis_dir, 0.6,
                                         misses_everything)[1], 30)
    for tol in (misses_everything, some_hit):
        early, full = np.zeros(len(C0s), dtype=np.int64), np.zeros(len(C0s), dtype=np.int64)
        got = run_circle(C0s, x0, c_reset, steps, q_start, arm, axis_origin, axis_dir, 0.6, tol, steps_out=early)
        want = run_circle(C0s, x0, c_reset, steps, q_start, arm, axis_origin, axis_dir, 0.6, tol, cycles=False,
                          steps_out=full)
        assert all(np.array_equal(g, w) for g, w in zip(got, want))
        missed = got[0] < 0
        assert np.all(full[missed] == steps) and np.all(early[~missed] == got[0][~missed])
        assert np.mean(early[missed] < steps) > 0.3


@pytest.mark.parametrize("n", [2, 3])
def test_a_circle_lane_repeats_only_if_its_held_elbow_is_the_same_too(n):
    """The held cos θ_1 and sin θ_1 carry over from step to step: part of the compared state."""
    C0s, x0 = case(n, seed=76, K=3)
    cos_row, sin_row = lanes._layout(n).cos_row, lanes._layout(n).sin_row
    queue = lanes._queue_layout(n, 2)
    lane_t, cycled = queue.lane_t, queue.cycled
    S = np.zeros((queue.count, simd.LANES))
    lanes._start_queue(S, n, 2, C0s, 0, len(C0s), x0)
    S[cos_row + 1], S[sin_row + 1] = 0.6, 0.8
    S[lane_t] = 10.0
    circle._note_circle_repeats(S, n, True)  # the snapshot
    assert np.all(S[cycled] == 0.0)
    S[sin_row + 1, 1] = -0.8  # lane 1: same DEP state and cos θ_1, the other elbow
    S[cos_row + 1, 2] = 0.59  # lane 2: another cos θ_1
    circle._note_circle_repeats(S, n, False)
    assert S[cycled, 0] == 10.0 and S[cycled, 1] == 0.0 and S[cycled, 2] == 0.0


def test_the_circle_is_traced_about_the_first_joint_axis_only():
    C0s, x0 = case(2, seed=75)
    with pytest.raises(ValueError, match="first joint's axis"):
        run_circle(C0s, x0, False, 200, np.zeros(2), PLANAR_2, np.array([0.1, 0.0, 0.0]), np.array([0.0, 0.0, 1.0]),
                   0.5, 0.1)
    with pytest.raises(ValueError, match="first joint's axis"):
        run_circle(C0s, x0, False, 200, np.zeros(2), PLANAR_2, np.zeros(3), np.array([0.0, 1.0, 0.0]), 0.5, 0.1)


def test_steps_out_must_be_one_int64_per_candidate():
    C0s, x0 = case(2, seed=72)
    with pytest.raises(ValueError, match="steps_out"):
        run_reach(C0s, x0, False, 10, PLANAR_2, np.ones(3), 0.1, steps_out=np.zeros(3, dtype=np.int64))


# --------------------------------------------------------------------------- blocks and chunks


def test_results_do_not_depend_on_how_the_grid_is_chunked():
    g = np.linspace(-1, 1, 4)
    C0s = np.array(np.meshgrid(g, g, g, g, indexing="ij")).reshape(4, -1).T.reshape(-1, 2, 2)[:150]
    x0 = np.array([0.3, -0.4])
    target = np.array([0.2, 0.6, 0.0])
    tol = between_sorted(run_reach(C0s, x0, False, 600, PLANAR_2, target, -1.0)[1], 60)
    whole = run_reach(C0s, x0, False, 600, PLANAR_2, target, tol)
    parts = [run_reach(C0s[i:i + 37], x0, False, 600, PLANAR_2, target, tol) for i in range(0, 150, 37)]
    assert np.array_equal(whole[0], np.concatenate([p[0] for p in parts]))
    assert np.array_equal(whole[1], np.concatenate([p[1] for p in parts]))
    assert 0 < np.sum(whole[0] >= 0) < 150


def test_empty_inputs_give_empty_or_untouched_results():
    hit, best = run_reach(np.zeros((0, 2, 2)), np.zeros(2), False, 100, PLANAR_2, np.ones(3), 0.1)
    assert hit.shape == best.shape == (0,)
    hit, best = run_reach(np.zeros((3, 2, 2)), np.zeros(2), False, 0, PLANAR_2, np.ones(3), 0.1)
    assert list(hit) == [-1] * 3 and np.all(np.isinf(best))


def test_wrong_shapes_are_refused_with_a_message():
    with pytest.raises(ValueError, match="C0s"):
        run_reach(np.zeros((3, 2, 3)), np.zeros(2), False, 10, PLANAR_2, np.ones(3), 0.1)
    with pytest.raises(ValueError, match="omega"):
        simd.circle_search(np.zeros((1, 2, 2)), np.zeros(2), DepParams(**PARAMS), 10, np.zeros(2), 0.0,
                           PLANAR_2, np.zeros(3), np.array([0.0, 0.0, 1.0]), 0.5, 0.1)


# --------------------------------------------------------------------------- exact thresholds


@settings(max_examples=300, deadline=None)
@given(st.floats(min_value=0.0, max_value=1e150, allow_subnormal=True))
def test_squared_distance_threshold_is_the_same_test_as_the_distance(tol):
    v = reach._largest_square_at_most(tol)
    assert math.sqrt(v) <= tol < math.sqrt(math.nextafter(v, math.inf))


@settings(max_examples=300, deadline=None)
@given(st.floats(min_value=1e-300, max_value=1e100), st.integers(min_value=1, max_value=10_000))
def test_window_sum_threshold_is_the_same_test_as_the_mean(tol, T):
    s = circle._smallest_sum_reaching(tol, T)
    assert s / T >= tol and math.nextafter(s, -math.inf) / T < tol


# --------------------------------------------------------------------------- vectorisation


@pytest.mark.skipif(platform.machine() not in ("x86_64", "AMD64"), reason="checks x86 vector instructions")
def test_the_stage_loops_compile_to_packed_vector_code():
    """A DEP step, the reach angles and the FK of a block, compiled as in the kernels."""

    @numba.njit(error_model="numpy")
    def one_step(S, chain, centre, half):
        layout = lanes._layout(2)
        xn, cos_row, sin_row, fk, scr = layout.x_next, layout.cos_row, layout.sin_row, layout.fk, layout.scr
        stages._dep_step(S, 2, 10.0, 2.0, 1e-6, 0.0)
        stages._reach_angles(S, 2, xn, cos_row, sin_row, centre, half, scr)
        kinematics._forward_kinematics(S, cos_row, sin_row, fk, chain)

    S = np.random.default_rng(0).uniform(-0.5, 0.5, (lanes._layout(2).count, simd.LANES))
    one_step(S, kinematics._chain_in_axis_frames(*PLANAR_2), np.zeros(2), np.full(2, math.pi))
    asm = one_step.inspect_asm(one_step.signatures[0])
    assert not re.search(r"call\w*\s+\S*(tanh|sin|cos|exp)", asm)
    for op in ("vdivpd", "vsqrtpd", "vfmadd"):
        assert re.search(op + r"\w*\s+[^\n]*%[yz]mm", asm), op
    assert len(re.findall(r"%[yz]mm", asm)) > 500


# --------------------------------------------------------------------------- turn-only joints

#: Three joints about z at different heights: planar, with offsets along the axis.
PLANAR_3_RAISED = chain_arrays([[0.1, -0.2, 0.3], [0.5, 0, 0.05], [0.3, 0.1, -0.02]], [[0, 0, 1]] * 3,
                               ee_offset=(0.2, 0.1, 0.04))


@numba.njit(error_model="numpy")
def _fk_of_rows(S, chain):
    layout = lanes._layout(3)
    kinematics._forward_kinematics(S, layout.cos_row, layout.sin_row, layout.fk, chain)


#: The xz-plane arm: joints about y, so the base frame is turned onto the axis frame.
PLANAR_XZ = chain_arrays([[0, 0, 0.1], [0.5, 0, 0]], [[0, 1, 0], [0, 1, 0]])


@pytest.mark.parametrize("arm, turn_only", [(PLANAR_2, [True, True]), (PLANAR_3_RAISED, [True] * 3),
                                             (PLANAR_XZ, [False, True]), (TILTED_3, [True, False, False])])
def test_joints_with_no_fixed_rotation_in_their_axis_frame_only_turn(arm, turn_only):
    assert kinematics._chain_in_axis_frames(*arm)[-1].tolist() == turn_only


@pytest.mark.parametrize("arm", [PLANAR_2, PLANAR_3_RAISED, PLANAR_XZ, TILTED_3])
def test_the_turn_only_forward_kinematics_rounds_exactly_as_the_general_one(arm):
    chain = kinematics._chain_in_axis_frames(*arm)
    layout = lanes._layout(3)
    theta = np.random.default_rng(3).uniform(-math.pi, math.pi, (3, simd.LANES))
    S = np.zeros((layout.count, simd.LANES))
    S[layout.cos_row:layout.cos_row + 3], S[layout.sin_row:layout.sin_row + 3] = np.cos(theta), np.sin(theta)
    fk = slice(layout.fk, layout.fk + 3)
    turned, general = S.copy(), S.copy()
    _fk_of_rows(turned, chain)
    _fk_of_rows(general, chain[:-1] + (np.zeros_like(chain[-1]),))
    assert np.array_equal(turned[fk], general[fk])
    expected = [forward_kinematics(theta[:, lane], arm) for lane in range(simd.LANES)]
    np.testing.assert_allclose(turned[fk].T, expected, rtol=0, atol=1e-15)
