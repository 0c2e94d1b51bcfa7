"""Coverage maps against brute-force reach searches for the same cells."""

import json

import numpy as np
import pytest

from dep_arm.coverage import coverage_map
from dep_arm.engine import scalar_coverage as scalar_kernel
from dep_arm.engine.simd import coverage as simd_kernel
from dep_arm.drivers import JointRange
from dep_arm.errors import ParameterError
from dep_arm.params import DepParams
from dep_arm.search.grid import Grid
from dep_arm.search.search import search
from dep_arm.tasks import ReachTask

GRID, STEPS = Grid(2, size=3), 150


@pytest.fixture(scope="module", params=["simd", "scalar"])
def coarse(arm, request):
    return coverage_map(arm, [0.6, 0.3], resolution=0.1, tolerance=0.05, steps=STEPS, grid=GRID, engine=request.param)


def test_each_cell_agrees_with_a_reach_search_for_its_centre(arm, coarse):
    rng = np.random.default_rng(7)
    cells = np.argwhere(coarse.reachable)
    for i, j in cells[rng.choice(len(cells), size=40, replace=False)]:
        target = coarse.centre(i, j)
        first = search(arm, ReachTask(target=target, tolerance=0.05), [0.6, 0.3], steps=STEPS, grid=GRID,
                       engine="scalar")
        assert (first.search_steps or 0) == coarse.first_candidate[i, j]
        assert (first.hit_step or -1) == coarse.first_step[i, j]
        if first.found:
            fastest = search(arm, ReachTask(target=target, tolerance=0.05), [0.6, 0.3], steps=STEPS, grid=GRID,
                             engine="scalar", objective="fastest")
            assert (fastest.search_steps, fastest.hit_step) == (coarse.fastest_candidate[i, j],
                                                                coarse.fastest_step[i, j])


def test_the_map_reports_a_fraction_of_reachable_cells_and_serialises(coarse):
    out = json.loads(json.dumps(coarse.to_json()))
    assert 0 < out["coverage"] < 1
    assert out["cells_covered"] == len(out["cells"]) == int(coarse.covered.sum())
    assert out["coverage"] == pytest.approx(out["cells_covered"] / out["cells_reachable"])
    # Reachable cells lie in the annulus the 2-link arm spans: at most 1 m from the base.
    assert all(np.hypot(*c["center"][:2]) <= 1.0 + 1e-12 for c in out["cells"])


def test_coverage_cli_writes_json_and_maps(tmp_path):
    from typer.testing import CliRunner

    from dep_arm_cli import app

    result = CliRunner().invoke(app, ["coverage", "--start", "0.6,0.3", "--resolution", "0.1", "--steps", "100",
                                      "--grid-size", "3", "--out", str(tmp_path), "--json", "--no-record"])
    assert result.exit_code == 0, result.output
    out = json.loads(result.stdout)
    assert out["cells_reachable"] > 0 and (tmp_path / "coverage.png").stat().st_size > 10_000
    assert json.loads((tmp_path / "coverage.json").read_text())["cells_covered"] == out["cells_covered"]


MAP_ARRAYS = ("first_candidate", "first_step", "fastest_candidate", "fastest_step")


@pytest.mark.parametrize("tolerance", [None, 0.01, 0.05, 0.075])  # res/2; < res/2; res; 1.5 res
def test_simd_and_scalar_maps_are_identical(arm, tolerance):
    maps = [coverage_map(arm, [0.6, 0.3], resolution=0.05, tolerance=tolerance, steps=1000, grid=Grid(2, size=4),
                         engine=engine) for engine in ("simd", "scalar")]
    assert maps[0].covered.sum() > 100
    for name in MAP_ARRAYS:
        np.testing.assert_array_equal(getattr(maps[0], name), getattr(maps[1], name), err_msg=name)


def fixed_ee_chain(x):
    """Two joints about z turning nothing: the end effector stays at (x, 0, 0) [m]."""
    return (np.array([[x, 0.0, 0.0], [0.0, 0.0, 0.0]]), np.array([np.eye(3), np.eye(3)]),
            np.array([[0.0, 0.0, 1.0], [0.0, 0.0, 1.0]]), np.array([0, 1], dtype=np.int64), np.zeros(3))


@pytest.mark.parametrize("x, reached", [
    (0.025, [(0, 0), (1, 0)]),  # on the border of two cells, exactly tol from both centres
    (0.03, [(1, 0)]),
    (0.25, []),  # outside the map
    (-0.1, [(-2, 0)]),  # the map's last cell
])
def test_kernels_agree_on_cell_borders_and_outside_the_map(x, reached):
    N, res = 2, 0.05
    C0s = Grid(2, size=2).candidates(0, 16)
    args = (C0s, np.zeros(2), DepParams(tau=10.0, kappa=2.0, rho=1e-6, h=0.0), 5,
            JointRange(centre=np.zeros(2), half_range=np.ones(2)), fixed_ee_chain(x),
            np.zeros(3), np.array([1.0, 0.0, 0.0]), np.array([0.0, 1.0, 0.0]), res, N, res / 2, 2)
    simd = simd_kernel.coverage_kernel(*args)
    scalar = scalar_kernel.coverage_kernel(*args)
    for a, b in zip(simd, scalar):
        np.testing.assert_array_equal(a, b)
    first_cand, first_step, fast_cand, fast_step = simd
    expected = np.full((2 * N + 1, 2 * N + 1), -1)
    for i, j in reached:
        expected[i + N, j + N] = 0
    np.testing.assert_array_equal(first_cand, expected)
    np.testing.assert_array_equal(fast_cand, expected)
    assert (first_step[expected == 0] == 1).all() and (fast_step[expected == 0] == 1).all()


def test_an_unknown_engine_is_refused(arm):
    with pytest.raises(ParameterError, match="engine"):
        coverage_map(arm, [0.6, 0.3], resolution=0.1, steps=10, grid=GRID, engine="gpu")


@pytest.mark.parametrize("tolerance, c_reset", [(0.01, False), (0.01, True), (0.05, False)])  # R = 0, R = 1
def test_finishing_candidates_whose_state_repeats_leaves_the_map_as_it_is(arm, tolerance, c_reset):
    """A lane whose DEP state repeats can only revisit cells it has recorded."""
    from dep_arm.drivers import JointRange, ReachDriver
    from dep_arm.search.search import start_pose

    jr = JointRange.of(arm)
    x0 = ReachDriver().initial_input(start_pose(arm, [0.6, 0.3]), jr)
    C0s = Grid(2).candidates(0, 4096)[::5]
    args = (C0s, x0, DepParams(tau=10.0, kappa=2.0, rho=1e-6, h=0.0, c_reset=c_reset), 2500, jr, arm.chain,
            arm.base_axis[0], np.array([1.0, 0.0, 0.0]), np.array([0.0, 1.0, 0.0]), 0.05, 21, tolerance, 2)
    early = simd_kernel.coverage_kernel(*args)
    full = simd_kernel.coverage_kernel(*args, cycles=False)
    for a, b in zip(early, full):
        np.testing.assert_array_equal(a, b)
    assert (early[0] >= 0).sum() > 100


def test_the_coverage_recording_draws_the_arm_at_its_start_pose(arm, tmp_path):
    import math

    from rerun.chunk import RrdReader
    from typer.testing import CliRunner

    from dep_arm_cli import app
    from dep_arm.search.search import start_pose

    result = CliRunner().invoke(app, ["coverage", "--start", "0.6,0.3", "--resolution", "0.1", "--steps", "30",
                                      "--out", str(tmp_path)])
    assert result.exit_code == 0, result.output
    q_start = start_pose(arm, [0.6, 0.3])
    for name, angle in zip(arm.joint_names, q_start):
        chunks = list(RrdReader(tmp_path / "coverage.rrd").stream().filter(
            content=f"/world/tf/{name}", components="Transform3D:quaternion"))
        (quaternion,) = [row for chunk in chunks
                         for row in chunk.to_record_batch().column("Transform3D:quaternion").to_pylist()]
        x, y, z, w = quaternion[0]
        # A revolute joint about z at θ: (0, 0, sin θ/2, cos θ/2), up to sign.
        assert math.isclose(abs(2 * math.atan2(z, w)), abs(angle), abs_tol=1e-6)
    assert "coverage.rrd" in result.stdout  # the command says where the recording is
