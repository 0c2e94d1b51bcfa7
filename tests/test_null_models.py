"""The null models (dep_arm.rules) against their reference steppers, and the compiled path against both.

Reference: the rule's stepper (or the random poses), the reach driver, Pinocchio FK and the reach
test |p − target| ≤ ε, written out here in Python; the kernel must give the same first candidate
and step per target and the same covered cells, with and without finishing repeating candidates.
"""

from __future__ import annotations

import numpy as np
import pytest

from dep_arm.dep import dep_step, initial_state
from dep_arm.drivers import JointRange
from dep_arm.engine.null_models import _uniform, null_rollouts
from dep_arm.errors import ParameterError
from dep_arm.params import DepParams
from dep_arm.rules import RULES, frozen_step, hebbian_step, reference_poses, uniform
from dep_arm.search.grid import Grid

STEPS = 300
PARAMS = DepParams()


def test_the_compiled_uniform_draws_the_reference_numbers():
    keys = [(0, 0, 1, 0), (7, 4095, 20000, 1), (2**40 + 3, 12, 5, 2)]
    assert [_uniform(*k) for k in keys] == [uniform(*k) for k in keys]
    draws = np.array([uniform(1, k, t, 0) for k in range(20) for t in range(200)])
    assert draws.min() >= 0.0 and draws.max() < 1.0 and abs(draws.mean() - 0.5) < 0.02


def test_a_frozen_c_stays_c0_and_the_hebbian_rule_adds_output_times_input_over_tau():
    s = initial_state(np.array([0.3, -0.2]), np.array([[0.5, -1.0], [1.0, 0.25]]))
    s = dep_step(s, PARAMS)  # velocities from here on
    frozen = frozen_step(s, PARAMS)
    assert np.array_equal(frozen.C, s.C)
    hebb = hebbian_step(s, PARAMS)
    assert np.allclose(hebb.C - s.C, np.outer(s.x_next, s.x) / PARAMS.tau, rtol=0, atol=1e-15)
    # Both act as eqs 6-7 on their C: y = tanh(κ C x / (‖C‖ + ρ)).
    C = hebb.C
    assert np.allclose(hebb.x_next, np.tanh(PARAMS.kappa * C @ s.x_next / (np.linalg.norm(C) + PARAMS.rho)))


def _reference(arm, rule, C0s, x0, targets, tol, cells, cover_tol):
    jr = JointRange.of(arm)
    first = [(-1, -1)] * len(targets)
    covered = set()
    for k, C0 in enumerate(C0s):
        poses = reference_poses(rule, x0, C0, PARAMS, STEPS, centre=jr.centre, half=jr.half_range,
                                lower=arm.lower, upper=arm.upper, seed=3, candidate=k)[1:]
        ee = arm.fk_many(poses)
        for m, target in enumerate(targets):
            d = np.sqrt(((ee - target) ** 2).sum(axis=1))
            hit = np.flatnonzero(d <= tol)
            if first[m][0] < 0 and hit.size:
                first[m] = (k, int(hit[0]) + 1)
        for c, centre in enumerate(cells):
            if np.any(np.sqrt(((ee - centre) ** 2).sum(axis=1)) <= cover_tol):
                covered.add(c)
    return first, covered


@pytest.mark.parametrize("rule", RULES)
def test_the_kernel_gives_the_reference_first_hits_and_covered_cells(arm, rule):
    rng = np.random.default_rng(RULES.index(rule))
    values = Grid(2).values
    C0s = values[rng.integers(0, 8, size=(5, 2, 2))]
    x0 = np.array([0.41, -0.63])
    jr = JointRange.of(arm)
    # Targets the candidates pass through (some hit, some not) and a 0.1 m map of the reach space.
    poses = reference_poses("random" if rule == "random" else rule, x0, C0s[2], PARAMS, STEPS, centre=jr.centre,
                            half=jr.half_range, lower=arm.lower, upper=arm.upper, seed=3, candidate=2)
    outside = [1.5, 0.2, 0.0]  # out of reach: never hit
    targets = np.vstack([arm.fk_many(poses[[5, 40, 250]]), [[0.3, 0.3, 0.0], outside]])
    tol, resolution, N = 0.03, 0.1, 10
    e_u, e_v = np.array([1.0, 0, 0]), np.array([0, 1.0, 0])
    cells = [np.array([(i - N) * resolution, (j - N) * resolution, 0.0]) for i in range(2 * N + 1)
             for j in range(2 * N + 1)]
    expected_first, expected_cover = _reference(arm, rule, C0s, x0, targets, tol, cells, 0.05)
    for cycles in (True, False):
        for workers in (1, 2):
            cand, step, cover, _ = null_rollouts(rule, C0s, x0, PARAMS, STEPS, jr, arm.lower, arm.upper, arm.chain,
                                                 targets, tol, seed=3, origin=np.zeros(3), e_u=e_u, e_v=e_v,
                                                 resolution=resolution, half_cells=N, cover_tols=[0.05],
                                                 workers=workers, cycles=cycles)
            assert list(zip(cand.tolist(), step.tolist())) == expected_first
            assert set(np.flatnonzero(cover[0].ravel()).tolist()) == expected_cover
    assert any(c >= 0 for c, _ in expected_first) and any(c < 0 for c, _ in expected_first)


def test_the_dep_rule_finds_what_the_search_engine_finds(arm):
    from dep_arm.search.engines import run_kernel
    from dep_arm.tasks import ReachTask

    C0s = Grid(2).candidates(0, 4096)[::37]
    x0 = np.array([0.41, -0.63])
    target = np.array([-0.35, 0.52, 0.0])
    hit, _, _ = run_kernel("simd", ReachTask(target=target, tolerance=0.02), arm, PARAMS, C0s, x0, None, 6000)
    cand, step, _, steps_run = null_rollouts("dep", C0s, x0, PARAMS, 6000, JointRange.of(arm), arm.lower, arm.upper,
                                             arm.chain, target[None], 0.02)
    first = int(np.flatnonzero(hit >= 0)[0])
    assert (cand[0], step[0]) == (first, hit[first])
    assert np.mean(steps_run < 6000) > 0.3  # repeats finish candidates early: the check means something


def test_a_rule_that_is_not_one_is_refused_naming_the_valid_ones(arm):
    with pytest.raises(ParameterError, match="dep, frozen, hebbian, random"):
        null_rollouts("oja", np.zeros((1, 2, 2)), np.zeros(2), PARAMS, 10, JointRange.of(arm), arm.lower, arm.upper,
                      arm.chain, np.zeros((1, 3)), 0.01)
