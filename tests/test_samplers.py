"""Candidate samplers: deterministic orders with the grid's interface; search_steps keeps its meaning."""

import json

import numpy as np
import pytest

from dep_arm.errors import ParameterError
from dep_arm.search.grid import Grid
from dep_arm.search.samplers import RandomSampler, SobolSampler, make_sampler
from dep_arm.search.search import search
from dep_arm.tasks import ReachTask


@pytest.mark.parametrize("cls", [RandomSampler, SobolSampler])
def test_a_sampler_is_deterministic_for_its_seed_and_stays_in_range(cls):
    a, b, c = cls(3, 64, seed=5), cls(3, 64, seed=5), cls(3, 64, seed=6)
    np.testing.assert_array_equal(a.candidates(0, 64), b.candidates(0, 64))
    assert not np.array_equal(a.candidates(0, 64), c.candidates(0, 64))
    C = cls(2, 128, seed=1, low=-0.5, high=0.25).candidates(0, 128)
    assert C.shape == (128, 2, 2) and C.min() >= -0.5 and C.max() <= 0.25
    np.testing.assert_array_equal(a.candidates(10, 13)[2], a.candidate(12))  # chunks are slices of one order
    assert len(a.candidates(60, 100)) == 4


def test_sobol_covers_the_box_more_evenly_than_random():
    def worst_gap(points):  # fewest and most points in the 16 half-width cells of the 4-D box
        cells = np.floor(points.reshape(len(points), -1) * 2).clip(0, 1).astype(int)
        counts = np.zeros((2,) * 4, int)
        np.add.at(counts, tuple(cells.T), 1)
        return counts.min(), counts.max()

    sobol = (SobolSampler(2, 256, seed=0).candidates(0, 256) + 1) / 2
    rand = (RandomSampler(2, 256, seed=0).candidates(0, 256) + 1) / 2
    assert worst_gap(sobol) == (16, 16)  # a Sobol net: exactly 256/16 points in each cell
    assert worst_gap(rand) != (16, 16)


def test_the_default_sampler_is_the_grid_for_two_joints_and_sobol_beyond():
    assert isinstance(make_sampler(None, 2), Grid) and len(make_sampler(None, 2)) == 4096
    assert isinstance(make_sampler(None, 3), SobolSampler) and len(make_sampler(None, 3, candidates=512)) == 512
    with pytest.raises(ParameterError, match="sampler"):
        make_sampler("halton", 2)
    with pytest.raises(ParameterError, match="candidates"):
        make_sampler("grid", 2, candidates=10)
    with pytest.raises(ParameterError, match="candidates"):
        make_sampler("random", 2, candidates=0)


def test_search_steps_is_the_position_in_the_samplers_order(arm):
    sampler = RandomSampler(2, 300, seed=3)
    task = ReachTask(target=[-0.6, -0.3], tolerance=0.05)
    result = search(arm, task, [0.6, 0.3], steps=300, grid=sampler, engine="scalar")
    assert result.found
    np.testing.assert_array_equal(result.C0, sampler.candidate(result.search_steps - 1))
    assert np.all(result.candidate_hit[:-1] == -1)
    out = json.loads(json.dumps(result.to_json()))
    assert out["grid"] == {"sampler": "random", "candidates": 300, "seed": 3, "low": -1.0, "high": 1.0}


def test_cli_reach_on_the_three_joint_arm_uses_a_sobol_budget(tmp_path):
    from pathlib import Path

    from typer.testing import CliRunner

    from dep_arm_cli import app

    urdf = Path(__file__).parents[1] / "urdf" / "planar_3dof" / "planar_3dof.urdf"
    result = CliRunner().invoke(app, ["reach", "--urdf", str(urdf), "--start", "0.5,0.3", "--target", "-0.3,0.4",
                                      "--tolerance", "0.05", "--candidates", "256", "--steps", "500",
                                      "--no-record", "--json", "--engine", "scalar"])
    assert result.exit_code in (0, 1), result.output
    out = json.loads(result.stdout)
    assert out["grid"]["sampler"] == "sobol" and out["candidates_tried"] <= 256 and len(out["C0"]) == 3
