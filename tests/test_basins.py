"""The basin measures on maps whose answer is known by construction."""

from __future__ import annotations

import math

import numpy as np
import pytest

from dep_arm.experiments.attractor_basins import (attractor_classes, basin_entropy, basin_report, neighbour_agreement,
                                        shuffled_baseline)


def checkerboard(side: int) -> np.ndarray:
    i, j = np.indices((side, side))
    return (i + j) % 2


def halves(side: int) -> np.ndarray:
    return (np.indices((side, side))[1] >= side // 2).astype(int)


def test_a_checkerboard_has_no_cell_agreeing_with_its_neighbours_and_ln2_in_every_even_box():
    board = checkerboard(10)
    assert neighbour_agreement(board) == 0.0
    s_b, s_bb = basin_entropy(board, box=2)
    assert s_b == pytest.approx(math.log(2)) and s_bb == pytest.approx(math.log(2))


def test_two_halves_disagree_only_along_their_boundary():
    map_ = halves(10)
    # Interior cells 8 × 8; those in columns 4 and 5 touch the other half: 16 of 64.
    assert neighbour_agreement(map_) == pytest.approx(48 / 64)
    assert basin_entropy(map_, box=5) == (0.0, None)  # every 5 × 5 box lies in one half
    s_b, s_bb = basin_entropy(map_, box=2)  # the boxes of columns 4-5 straddle it: 5 of 25, half and half
    assert s_b == pytest.approx(5 * math.log(2) / 25) and s_bb == pytest.approx(math.log(2))


def test_one_attractor_everywhere_is_one_basin():
    flat = np.zeros((12, 12), dtype=int)
    assert neighbour_agreement(flat) == 1.0 and basin_entropy(flat) == (0.0, None)


def test_shuffling_keeps_the_shares_and_destroys_the_order():
    map_ = halves(60)
    null = shuffled_baseline(map_, shuffles=10, seed=1)
    # A shuffled two-class map with equal shares: a cell agrees with 4 independent neighbours with
    # probability 2 · (1/2)^5 = 1/16; a 5 × 5 box's entropy is that of a 25-draw binomial, near ln 2.
    assert null["neighbour_agreement"]["mean"] == pytest.approx(1 / 16, abs=0.01)
    assert 0.6 < null["basin_entropy"]["mean"] < math.log(2)
    report = basin_report(map_, shuffles=10)
    assert report["neighbour_agreement"] > 0.9 and report["agreement_excess_in_null_sd"] > 50
    assert report["entropy_ratio_to_shuffled"] < 0.1
    board = basin_report(checkerboard(60), shuffles=10)
    assert board["agreement_excess"] < 0  # worse than shuffled: structure, but no basins


def test_rotations_are_classes_by_their_binned_angle():
    from dep_arm.experiments.attractors import PERIOD2, ROTATION, ZERO

    label = np.array([[ZERO, PERIOD2], [ROTATION, ROTATION]])
    angle = np.array([[np.nan, np.nan], [math.pi / 2, -math.pi / 2]])
    classes = attractor_classes(label, angle, 0.05)
    assert classes[0, 0] == 0 and classes[0, 1] == 1 and len({classes[1, 0], classes[1, 1], 0, 1}) == 4
