"""Coverage maps against brute-force reach searches for the same cells."""

import json

import numpy as np
import pytest

from dep_arm.coverage import coverage_map
from dep_arm.search.grid import Grid
from dep_arm.search.search import search
from dep_arm.tasks import ReachTask

GRID, STEPS = Grid(2, size=3), 150


@pytest.fixture(scope="module")
def coarse(arm):
    return coverage_map(arm, [0.6, 0.3], resolution=0.1, tolerance=0.05, steps=STEPS, grid=GRID)


def test_each_cell_agrees_with_a_reach_search_for_its_centre(arm, coarse):
    rng = np.random.default_rng(7)
    cells = np.argwhere(coarse.reachable)
    for i, j in cells[rng.choice(len(cells), size=40, replace=False)]:
        target = coarse.centre(i, j)
        first = search(arm, ReachTask(target=target, tolerance=0.05), [0.6, 0.3], steps=STEPS, grid=GRID, engine="scalar")
        assert (first.search_steps or 0) == coarse.first_candidate[i, j]
        assert (first.hit_step or -1) == coarse.first_step[i, j]
        if first.found:
            fastest = search(arm, ReachTask(target=target, tolerance=0.05), [0.6, 0.3], steps=STEPS, grid=GRID,
                             engine="scalar", objective="fastest")
            assert (fastest.search_steps, fastest.hit_step) == (coarse.fastest_candidate[i, j], coarse.fastest_step[i, j])


def test_the_map_reports_a_fraction_of_reachable_cells_and_serialises(coarse):
    out = json.loads(json.dumps(coarse.to_json()))
    assert 0 < out["coverage"] < 1
    assert out["cells_covered"] == len(out["cells"]) == int(coarse.covered.sum())
    assert out["coverage"] == pytest.approx(out["cells_covered"] / out["cells_reachable"])
    # Reachable cells lie in the annulus the 2-link arm spans: at most 1 m from the base.
    assert all(np.hypot(*c["center"][:2]) <= 1.0 + 1e-12 for c in out["cells"])


def test_coverage_cli_writes_json_and_maps(tmp_path):
    from typer.testing import CliRunner

    from dep_arm.cli import app

    result = CliRunner().invoke(app, ["coverage", "--start", "0.6,0.3", "--resolution", "0.1", "--steps", "100",
                                      "--grid-size", "3", "--out", str(tmp_path), "--json", "--no-record"])
    assert result.exit_code == 0, result.output
    out = json.loads(result.stdout)
    assert out["cells_reachable"] > 0 and (tmp_path / "coverage.png").stat().st_size > 10_000
    assert json.loads((tmp_path / "coverage.json").read_text())["cells_covered"] == out["cells_covered"]
