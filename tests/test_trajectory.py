"""The compiled trajectory replay against the reference rollout, and its perturbations against
small Python oracles written from ``dep.dep_step``'s arithmetic.

The standard is the SIMD engine's (tests/test_simd.py, tests/test_golden.py): the DEP path (x, C)
and the joint angles bit for bit, hit steps identical; positions and task errors come from the
engine's forward kinematics, a few ulps from Pinocchio's.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from dep_arm.dep import DepState, dep_step, initial_state, normalise
from dep_arm.engine.simd.lanes import LANES
from dep_arm.engine.simd.noise import sensor_noise
from dep_arm.engine.trajectory import replay
from dep_arm.errors import ParameterError
from dep_arm.kinematics import Arm, default_urdf_path
from dep_arm.params import DepParams
from dep_arm.rollout import simulate
from dep_arm.search.grid import Grid
from dep_arm.search.engines import run_kernel
from dep_arm.search.search import make_circle_task
from dep_arm.tasks import ReachTask

from test_arithmetic_contract import forbidden_operations

URDF_3DOF = Path(__file__).resolve().parents[1] / "urdf" / "planar_3dof" / "planar_3dof.urdf"
STEPS = 1200
OMEGA = 2 * math.pi / 100


@pytest.fixture(scope="module")
def arms():
    return {2: Arm.from_urdf(default_urdf_path()), 3: Arm.from_urdf(URDF_3DOF)}


def grid_C0s(n, seed, K=6):
    values = Grid(2).values
    return values[np.random.default_rng(seed).integers(0, 8, size=(K, n, n))]


def problem(arm, kind, seed, degenerate="miss"):
    """A start pose (no IK: x0 = θ/π exactly), and a task whose tolerance about half the candidates meet."""
    rng = np.random.default_rng(seed)
    n = arm.n_joints
    q_start = rng.uniform(-2.5, 2.5, n)
    x0 = (q_start - arm.joint_centre) / arm.joint_half_range
    if kind == "reach":
        make = lambda tol: ReachTask(target=arm.fk(rng_target), tolerance=tol)  # noqa: E731
        rng_target = rng.uniform(-2.5, 2.5, n)
    else:
        make = lambda tol: make_circle_task(arm, q_start, 0.6 if n == 2 else 0.9, OMEGA, tol, degenerate)  # noqa: E731
    return q_start, x0, make


def half_hitting(arm, make, params, C0s, x0, q_start):
    """The task with a tolerance between the candidates' best errors, so some hit and some do not, in a
    gap wider than the few ulps between the engine's FK and Pinocchio's (several candidates can share
    an attractor, a DEP at rest under "hold" tracing the same circle)."""
    nothing_hits = make(1e-300)
    best = np.sort(run_kernel("simd", nothing_hits, arm, params, C0s, x0, q_start, STEPS)[1])
    best = best[np.isfinite(best)]
    gaps = [k for k in range(1, len(best)) if best[k] > best[k - 1] * (1 + 1e-6)]
    k = min(gaps, key=lambda g: abs(g - len(best) / 2))
    return make(0.5 * (best[k - 1] + best[k]))


CASES = ([("reach", n, c_reset, "miss") for n in (2, 3) for c_reset in (False, True)]
         + [("circle", n, c_reset, rule) for n in (2, 3) for c_reset in (False, True) for rule in ("miss", "hold")])


@pytest.mark.parametrize("kind, n, c_reset, rule", CASES)
def test_replay_equals_the_reference_rollout_bit_for_bit(arms, kind, n, c_reset, rule):
    arm = arms[n]
    params = DepParams(c_reset=c_reset)
    seed = 100 * n + 10 * c_reset + (rule == "hold")
    q_start, x0, make = problem(arm, kind, seed, rule)
    C0s = grid_C0s(n, seed)
    task = half_hitting(arm, make, params, C0s, x0, q_start)
    tr = replay(arm, task, params, C0s, x0, q_start=q_start, steps=STEPS, every=1, until="steps")
    hits = []
    for k, C0 in enumerate(C0s):
        ref = simulate(arm, task, params, C0, x0, q_start, STEPS, stop_at_hit=False)
        assert tr.rows(k) == STEPS + 1
        assert np.array_equal(tr.x[k], ref.x) and np.array_equal(tr.C[k], ref.C)
        assert np.array_equal(tr.joint_angles[k], ref.joint_angles)
        np.testing.assert_allclose(tr.ee[k], ref.ee, rtol=0, atol=1e-14)
        assert np.array_equal(np.isinf(tr.error[k]), np.isinf(ref.error))
        finite = np.isfinite(ref.error)
        np.testing.assert_allclose(tr.error[k][finite], ref.error[finite], rtol=1e-9, atol=1e-15)
        assert tr.hit_step[k] == (-1 if ref.hit_step is None else ref.hit_step)
        assert tr.best[k] == pytest.approx(ref.best, rel=1e-9, abs=1e-15)
        if np.isfinite(ref.best):  # the best error's step: where the error first is the best
            assert tr.error[k][tr.best_step[k]] == tr.best[k]
            assert tr.best_step[k] <= (STEPS if ref.hit_step is None else ref.hit_step)
            assert ref.error[tr.best_step[k]] == pytest.approx(ref.best, rel=1e-9, abs=1e-15)
        hits.append(tr.hit_step[k])
    assert any(h >= 0 for h in hits) and any(h < 0 for h in hits)
    # The search kernel's own numbers, to the bit: the same arithmetic.
    hit, best, _ = run_kernel("simd", task, arm, params, C0s, x0, q_start, STEPS)
    assert np.array_equal(hit, tr.hit_step) and np.array_equal(best, tr.best)


@pytest.mark.parametrize("kind", ["reach", "circle"])
def test_stopping_when_decided_decimating_or_not_finishing_repeats_changes_no_result(arms, kind):
    arm, params = arms[2], DepParams()
    q_start, x0, make = problem(arm, kind, 7)
    C0s = grid_C0s(2, 7, K=12)
    task = half_hitting(arm, make, params, C0s, x0, q_start)
    full = replay(arm, task, params, C0s, x0, q_start=q_start, steps=STEPS, every=1, until="steps", cycles=False)
    decided = replay(arm, task, params, C0s, x0, q_start=q_start, steps=STEPS)
    sparse = replay(arm, task, params, C0s, x0, q_start=q_start, steps=STEPS, every=7, until="steps")
    for name in ("hit_step", "best", "best_step", "divergence_step"):
        assert np.array_equal(getattr(full, name), getattr(decided, name)), name
        assert np.array_equal(getattr(full, name), getattr(sparse, name)), name
    assert np.all(decided.steps_run <= STEPS) and np.all(decided.decided_step <= decided.steps_run)
    assert decided.x.shape == (len(C0s), 0, 2)  # nothing kept per step
    assert sparse.x.shape[1] == STEPS // 7 + 1 == sparse.rows(0)
    for field in ("x", "C", "joint_angles", "ee", "error"):
        assert np.array_equal(getattr(sparse, field), getattr(full, field)[:, ::7]), field


# --------------------------------------------------------------------------- perturbations


def dep_step_libm(state: DepState, params: DepParams) -> DepState:
    """dep.dep_step with libm's tanh in eq 7, every other operation as written there."""
    C = np.zeros_like(state.C) if (params.c_reset and state.t == 2) else state.C
    C_new = C + (np.outer(state.x_next - state.x, state.x - state.x_prev) - C) / params.tau
    C_hat = normalise(C_new, params)
    z = np.zeros(len(state.x))
    for j in range(len(state.x)):
        z = z + C_hat[:, j] * state.x_next[j]
    y = np.array([math.tanh(v + params.h) for v in z])  # the perturbation: libm's tanh
    return DepState(state.x, state.x_next, y, C_new, state.t + 1)


def oracle_path(C0, x0, params, steps, step=dep_step, sigma=0.0, seed=0, stream=0):
    state, xs = initial_state(x0, C0), [np.array(x0, dtype=float)]
    for _ in range(steps):
        state = step(state, params)
        if sigma:
            noisy = state.x_next + sigma * np.array([sensor_noise(seed, stream, state.t, i) for i in range(len(x0))])
            state = state._replace(x_next=noisy)
        xs.append(state.x_next)
    return np.array(xs)


@pytest.mark.parametrize("c_reset", [False, True])
def test_a_libm_tanh_lane_equals_dep_step_with_libm_tanh(arms, c_reset):
    arm, params = arms[2], DepParams(kappa=2.0, tau=10.0, c_reset=c_reset)
    q_start, x0, make = problem(arm, "reach", 3)
    C0s = grid_C0s(2, 3, K=4)
    task = make(0.01)
    tr = replay(arm, task, params, np.concatenate([C0s, C0s]), x0, q_start=q_start, steps=800, every=1,
                until="steps", libm_tanh=[True] * 4 + [False] * 4)
    moved = 0
    for k, C0 in enumerate(C0s):
        assert np.array_equal(tr.x[k], oracle_path(C0, x0, params, 800, dep_step_libm))
        assert np.array_equal(tr.x[4 + k], oracle_path(C0, x0, params, 800))
        moved += not np.array_equal(tr.x[k], tr.x[4 + k])
    assert moved  # the two tanh round differently somewhere, and DEP amplifies it


def test_sensor_noise_enters_after_the_tanh_and_is_the_same_in_any_lane_or_block(arms):
    arm, params = arms[2], DepParams()
    q_start, x0, make = problem(arm, "reach", 5)
    C0 = grid_C0s(2, 5, K=1)[0]
    sigma, seed = 1e-4, 42
    expected = oracle_path(C0, x0, params, 300, sigma=sigma, seed=seed, stream=9)
    # The noisy rollout alone, and as rollout 70 (the second block) among noiseless ones.
    alone = replay(arm, make(0.01), params, C0, x0[None], steps=300, every=1, until="steps", sigma=sigma,
                   seed=seed, stream=[9])
    L = LANES + 10
    crowd = replay(arm, make(0.01), params, C0, np.tile(x0, (L, 1)), steps=300, every=1, until="steps",
                   sigma=np.where(np.arange(L) == 70, sigma, 0.0), seed=seed, stream=np.full(L, 9))
    assert np.array_equal(alone.x[0], expected) and np.array_equal(crowd.x[70], expected)
    assert np.array_equal(crowd.x[0], oracle_path(C0, x0, params, 300))
    other = replay(arm, make(0.01), params, C0, x0[None], steps=300, every=1, until="steps", sigma=sigma,
                   seed=seed + 1, stream=[9])
    assert not np.array_equal(other.x[0], expected)


def test_sensor_noise_is_standard_normal():
    xi = np.array([sensor_noise(3, s, t, i) for s in range(4) for t in range(1, 2501) for i in range(2)])
    assert np.all(np.isfinite(xi))
    assert abs(xi.mean()) < 0.03 and abs(xi.std() - 1.0) < 0.03  # 20,000 draws: 4.2 and 6 standard errors
    assert abs(np.mean(np.abs(xi) < 1.0) - 0.6827) < 0.02


def test_divergence_step_is_the_first_step_outside_the_band_around_the_reference(arms):
    arm, params = arms[2], DepParams(kappa=2.0, tau=10.0)
    q_start, x0, make = problem(arm, "reach", 11)
    C0 = grid_C0s(2, 11, K=30)[4]  # a chaotic one: 1e-9 in x0 leaves the band after ~120 steps
    X0 = np.array([x0, x0, x0 * (1 + 1e-9), x0])
    tr = replay(arm, make(0.01), params, C0, X0, steps=3000, every=1, until="steps",
                libm_tanh=[False, False, False, True], reference=[-1, 0, 0, 0])
    assert tr.divergence_step[0] == -1  # no reference
    assert tr.divergence_step[1] == -1  # the unperturbed copy never leaves
    for k in (2, 3):
        far = np.max(np.abs(tr.x[k] - tr.x[0]), axis=1)
        outside = np.flatnonzero(far > 1e-3)
        assert tr.divergence_step[k] == (outside[0] if outside.size else -1)
    assert 0 < tr.divergence_step[2] < 3000  # the x0 lane (engine tanh: the same on every machine)
    band = replay(arm, make(0.01), params, C0, X0, steps=3000, until="steps", libm_tanh=[False, False, False, True],
                  reference=[-1, 0, 0, 0], band=0.5)
    assert np.all((band.divergence_step[2:] >= tr.divergence_step[2:]) | (band.divergence_step[2:] == -1))


@pytest.mark.parametrize("kind", ["reach", "circle"])
def test_a_divergence_that_repeating_states_rule_out_is_decided_early_and_the_same(arms, kind):
    """Lanes and their reference that both repeat and stay inside the band for a common period never
    leave it: the block stops there, with the divergence steps (and hits) of running every step."""
    arm, params = arms[2], DepParams(kappa=2.0, tau=10.0)
    q_start, x0, make = problem(arm, kind, 11)
    task = make(1e-300)
    C0s = grid_C0s(2, 11, K=30)[[0, 4]]  # one that settles, one chaotic
    X0 = np.vstack([x0, x0 * (1 + 1e-12), x0 * (1 - 1e-9), x0])
    for settles, C0 in zip((True, False), C0s):
        options = dict(q_start=q_start, steps=20_000, libm_tanh=[False, False, False, True], reference=[-1, 0, 0, 0])
        full = replay(arm, task, params, C0, X0, until="steps", **options)
        early = replay(arm, task, params, C0, X0, **options)
        for name in ("hit_step", "best", "best_step", "divergence_step"):
            assert np.array_equal(getattr(full, name), getattr(early, name)), name
        if settles:
            assert np.all(early.divergence_step == -1) and early.steps_run[0] < 2_000
        else:
            assert np.all(early.divergence_step[1:] > 0)


def test_bad_inputs_are_refused_with_what_is_valid(arms):
    arm, params = arms[2], DepParams()
    q_start, x0, make = problem(arm, "reach", 1)
    task, C0 = make(0.01), np.eye(2)
    X0 = np.tile(x0, (LANES + 1, 1))
    with pytest.raises(ParameterError, match="same block"):
        replay(arm, task, params, C0, X0, steps=10, reference=[LANES] + [-1] * LANES)
    for options, match in ((dict(sigma=-1.0), "sigma"), (dict(until="forever"), "decided, steps"),
                           (dict(every=-2), "every"), (dict(band=0.0), "band"), (dict(seed=-1), "seed"),
                           (dict(libm_tanh=[True, False]), "one per rollout")):
        with pytest.raises(ParameterError, match=match):
            replay(arm, task, params, C0, X0, steps=10, **options)
    with pytest.raises(ParameterError, match="q_start"):
        replay(arm, make_circle_task(arm, q_start, 0.6, OMEGA, 0.01), params, C0, x0, steps=10)
    with pytest.raises(ParameterError, match="every >="):
        replay(arm, task, params, C0, X0, steps=10**9, every=1)


def test_the_replay_keeps_the_arithmetic_contract_outside_its_marked_perturbations():
    src = Path(__file__).resolve().parents[1] / "src" / "dep_arm"
    stages = (src / "engine" / "simd" / "replay_stages.py").read_text()
    assert forbidden_operations(stages, "replay_stages.py", {"_libm_tanh_rows"}) == []
    for module in ("engine/trajectory.py", "engine/simd/replay.py", "robustness.py"):
        assert forbidden_operations((src / module).read_text(), module) == []
    # and the two marked places are what they say: libm's tanh, libm's log
    assert forbidden_operations(stages, "replay_stages.py") != []
    assert forbidden_operations((src / "engine" / "simd" / "noise.py").read_text(), "noise.py") != []
