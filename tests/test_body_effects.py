"""The factorial's effect table on constructed rows whose answer is known: the mode set by the rule alone,
the amplitude by the body alone, the interval from a bootstrap over seeds."""

import itertools

import pytest

from dep_arm.experiments.body_effects import (
    check_balanced, effect_table, information_shares, shuffled_baseline, variance_shares,
)

LEVELS = {"rule": ["dep", "frozen"], "kappa": [1.5, 2.5], "servo_hz": [2.5, 10.0], "effort": [15.0, 30.0],
          "mass_scale": [0.5, 2.0], "gravity": [True, False]}


def _rows(mode, amplitude, seeds=4):
    return [dict(zip(LEVELS, cell), seed=seed, mode_emerged=mode(dict(zip(LEVELS, cell)), seed),
                 amplitude_emerged=amplitude(dict(zip(LEVELS, cell)), seed))
            for cell in itertools.product(*LEVELS.values()) for seed in range(seeds)]


def test_a_mode_set_by_the_rule_and_an_amplitude_set_by_the_body_are_attributed_to_them():
    rows = _rows(lambda c, s: "rest" if c["rule"] == "frozen" else "oscillation",
                 lambda c, s: c["mass_scale"] + (0.5 if c["gravity"] else 0.0))
    check_balanced(rows)
    info = information_shares(rows)
    assert info["rule"] == pytest.approx(1.0) and info["body (4 factors jointly)"] == pytest.approx(0.0, abs=1e-12)
    assert info["within cells (seeds)"] == pytest.approx(0.0, abs=1e-12)
    eta = variance_shares(rows)
    assert eta["body (4 factors jointly)"] == pytest.approx(1.0) and eta["rule"] == pytest.approx(0.0, abs=1e-12)
    # masses 0.5 vs 2 (a spread of 1.5) against gravity's 0.5: η² 0.9 and 0.1, no interaction
    assert eta["mass_scale"] == pytest.approx(0.9) and eta["gravity"] == pytest.approx(0.1)
    assert eta["rule × body interaction"] == pytest.approx(0.0, abs=1e-12)


def test_an_interaction_is_what_neither_factor_explains_alone_and_seeds_give_the_interval():
    # the mode depends on rule and gravity together (exclusive or): each alone explains nothing
    rows = _rows(lambda c, s: "rest" if (c["rule"] == "dep") == c["gravity"] else "irregular",
                 lambda c, s: float(s) + (1.0 if c["gravity"] else 0.0))
    info = information_shares(rows)
    assert info["rule"] == pytest.approx(0.0, abs=1e-12) and info["gravity"] == pytest.approx(0.0, abs=1e-12)
    assert info["rule × body interaction"] == pytest.approx(1.0)
    # seeds 0-3 (variance 1.25) against gravity's ±0.5 (0.25): 5/6 within cells, 1/6 gravity
    assert variance_shares(rows)["within cells (seeds)"] == pytest.approx(1.25 / 1.5)
    table = {row["factors"]: row for row in effect_table(rows, draws=50)}
    assert table["rule × body interaction"]["mode_low"] == pytest.approx(1.0)  # every seed agrees
    within = table["within cells (seeds)"]
    assert within["amplitude_low"] < within["amplitude_eta2"] < within["amplitude_high"]  # resampled seeds vary


def test_shuffled_modes_explain_little_and_an_unbalanced_table_is_refused():
    rows = _rows(lambda c, s: "rest" if c["rule"] == "frozen" else "oscillation", lambda c, s: 0.0)
    null = shuffled_baseline(rows, draws=20)
    assert null["rule"] < 0.05 and null["all six factors (cells)"] > null["rule"]  # the plug-in bias grows with cells
    with pytest.raises(ValueError, match="not a balanced factorial"):
        check_balanced(rows[:-1])
