"""Several tolerances in one pass of rollouts, and the kept lists of fewest-step candidates per cell."""

import numpy as np
import pytest

from dep_arm.coverage import coverage_map, coverage_maps
from dep_arm.search.engines import run_kernel
from dep_arm.search.grid import Grid
from dep_arm.search.search import check_search
from dep_arm.tasks import ReachTask

START, GRID, STEPS = [0.6, 0.3], Grid(2, size=4), 800
ARRAYS = ("first_candidate", "first_step", "fastest_candidate", "fastest_step", "kept_candidate", "kept_step")


@pytest.fixture(scope="module", params=[(0.01, 0.02), (0.05, 0.01, 0.03, 0.075, 0.02)])  # R = 0; R = 1, 2 passes
def tolerances(request):
    return request.param


@pytest.fixture(scope="module")
def simd_maps(arm, tolerances):
    return coverage_maps(arm, START, resolution=0.05, tolerances=tolerances, steps=STEPS, grid=GRID, keep=5)


def test_one_pass_equals_the_scalar_reference_at_every_tolerance(arm, tolerances, simd_maps):
    scalar = coverage_maps(arm, START, resolution=0.05, tolerances=tolerances, steps=STEPS, grid=GRID, keep=5,
                           engine="scalar")
    for a, b in zip(simd_maps, scalar):
        assert a.tolerance == b.tolerance
        for name in ARRAYS:
            np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=f"{name} at {a.tolerance}")
    assert simd_maps[0].covered.sum() > 100


def test_one_pass_equals_one_map_per_tolerance(arm, tolerances, simd_maps):
    for cov in simd_maps:
        alone = coverage_map(arm, START, resolution=0.05, tolerance=cov.tolerance, steps=STEPS, grid=GRID, keep=5)
        for name in ARRAYS:
            np.testing.assert_array_equal(getattr(cov, name), getattr(alone, name), err_msg=name)


def test_the_kept_list_is_the_fewest_step_candidates_of_a_reach_search_for_the_cell(arm, simd_maps):
    cov = simd_maps[0]
    task0 = ReachTask(target=cov.centre(0, 0), tolerance=cov.tolerance)
    setup = check_search(arm, task0, START, steps=STEPS, grid=GRID)
    q_start, x0 = setup.q_start, setup.x0
    C0s = GRID.candidates(0, len(GRID))
    cells = np.argwhere(cov.covered)
    for i, j in cells[np.random.default_rng(3).choice(len(cells), size=12, replace=False)]:
        task = ReachTask(target=cov.centre(i, j), tolerance=cov.tolerance)
        hit, _, _ = run_kernel("scalar", task, arm, cov.params, C0s, x0, q_start, STEPS)
        reaching = np.flatnonzero(hit >= 0)
        ranked = reaching[np.lexsort((reaching, hit[reaching]))][:5]
        kept = cov.kept_candidate[i, j]
        np.testing.assert_array_equal(kept[kept > 0] - 1, ranked)
        np.testing.assert_array_equal(cov.kept_step[i, j][kept > 0], hit[ranked])
        assert kept[0] == cov.fastest_candidate[i, j] and cov.kept_step[i, j][0] == cov.fastest_step[i, j]


def test_keeping_candidates_changes_no_map_and_chunks_change_nothing(arm):
    plain = coverage_map(arm, START, resolution=0.05, tolerance=0.02, steps=STEPS, grid=GRID)
    kept = coverage_map(arm, START, resolution=0.05, tolerance=0.02, steps=STEPS, grid=GRID, keep=3, chunk_size=37)
    for name in ARRAYS[:4]:
        np.testing.assert_array_equal(getattr(plain, name), getattr(kept, name))
    assert plain.kept_candidate.shape[-1] == 0 and kept.kept_candidate.shape[-1] == 3
    whole = coverage_map(arm, START, resolution=0.05, tolerance=0.02, steps=STEPS, grid=GRID, keep=3)
    np.testing.assert_array_equal(kept.kept_candidate, whole.kept_candidate)
    np.testing.assert_array_equal(kept.kept_step, whole.kept_step)


@pytest.mark.parametrize("keep", [-1, 1.5, True])
def test_a_bad_keep_is_refused(arm, keep):
    from dep_arm.errors import ParameterError

    with pytest.raises(ParameterError, match="keep"):
        coverage_map(arm, START, resolution=0.1, steps=10, grid=GRID, keep=keep)


def test_the_reached_cells_are_the_incidence_behind_the_coverage_map(arm):
    from dep_arm.coverage.map import _plane_axes
    from dep_arm.drivers import JointRange
    from dep_arm.engine.scalar_coverage import reached_cells
    from dep_arm.experiments.basins import jaccard, neighbour_pairs

    cov = coverage_map(arm, START, resolution=0.1, tolerance=0.05, steps=300, grid=GRID)
    e_u, e_v = _plane_axes(arm.plane[1])
    reached = reached_cells(GRID.candidates(0, len(GRID)), cov.x0, cov.params, 300, JointRange.of(arm), arm.chain,
                            cov.origin, e_u, e_v, 0.1, cov.half_cells, 0.05, 2)
    first = np.where(reached.any(0), reached.argmax(0) + 1, 0)
    np.testing.assert_array_equal(first, cov.first_candidate)
    pairs = neighbour_pairs(4, 4)
    assert len(pairs) == 4 * 3 * 4 ** 3
    # One step in one entry: the positions' digits differ in one place by one.
    digits = lambda k: np.array([(k // 4 ** (3 - e)) % 4 for e in range(4)])  # noqa: E731
    assert all(np.abs(digits(a) - digits(b)).sum() == 1 for a, b in pairs[::17])
    same = jaccard(reached.reshape(len(GRID), -1), np.array([[5, 5], [7, 7]]))
    assert np.all(same[np.isfinite(same)] == 1.0)
