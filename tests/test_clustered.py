"""The clustered bootstrap on synthetic data whose sampling spread is known."""

from __future__ import annotations

import numpy as np
import pytest

from dep_arm.experiments.clustered import clustered_bootstrap


def test_perfectly_correlated_clusters_spread_as_their_means_do_not_as_their_rows():
    # 4 strata × 5 clusters × 5 rows; every row of a cluster carries the cluster's value, so the
    # 100 rows hold only 20 independent numbers. The mean's bootstrap variance under resampling
    # clusters within strata (with replacement, C = 5 per stratum) is Σ_s (1/4)² σ_s² / 5 with
    # σ_s² the plug-in variance of stratum s's cluster values.
    rng = np.random.default_rng(7)
    values = rng.normal(0, 1, (4, 5))
    rows = np.repeat(values.ravel(), 5)
    strata = np.repeat(np.arange(4), 25)
    clusters = np.repeat(np.arange(20), 5)
    out = clustered_bootstrap(strata, clusters, lambda idx: rows[idx].mean(), resamples=5000, seed=1)
    expected_sd = np.sqrt(sum((1 / 4) ** 2 * values[s].var() / 5 for s in range(4)))
    assert out["sd"] == pytest.approx(expected_sd, rel=0.05)
    assert out["estimate"] == pytest.approx(rows.mean())
    # Treating the 100 rows as independent would claim a spread √5 times smaller.
    naive = clustered_bootstrap(strata, np.arange(100), lambda idx: rows[idx].mean(), resamples=5000, seed=1)
    assert naive["sd"] == pytest.approx(expected_sd / np.sqrt(5), rel=0.06)


def test_identical_clusters_leave_no_spread_and_undefined_resamples_are_counted():
    rows = np.tile([1.0, 2.0, 3.0], 6)
    out = clustered_bootstrap(np.zeros(18), np.repeat(np.arange(6), 3), lambda idx: rows[idx].mean(), resamples=500)
    assert out["ci95"] == [2.0, 2.0] and out["sd"] == 0.0
    flag = np.array([0.0] * 15 + [1.0] * 3)  # one cluster of six carries the only signal
    out = clustered_bootstrap(np.zeros(18), np.repeat(np.arange(6), 3),
                              lambda idx: np.nan if flag[idx].sum() == 0 else flag[idx].mean(), resamples=2000, seed=3)
    # P(a resample misses that cluster) = (5/6)^6 = 0.335.
    assert out["undefined"] / 2000 == pytest.approx((5 / 6) ** 6, abs=0.04)
