"""A bootstrap that respects how the trials were drawn: clusters resampled within strata.

The tolerance study's pairs are not independent: per seed (stratum) 5 random starts (clusters)
each meet the same 5 random targets, and the pairs of one start share its start pose. Resampling
the 100 pairs as if independent understates the spread. :func:`clustered_bootstrap` keeps every
stratum (each seed's protocol is a fixed part of the design), draws that stratum's clusters with
replacement, as many as it has, and takes each drawn cluster with all its rows; the statistic is
recomputed on every such resample and the 2.5 and 97.5 percentiles are the 95 % interval.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np


def clustered_bootstrap(strata: Sequence, clusters: Sequence, statistic: Callable[[np.ndarray], float], *,
                        resamples: int = 10_000, seed: int = 0) -> dict:
    """Resample clusters within strata; ``statistic(indices)`` maps an array of row indices (with
    repeats) to a number. ``strata``, ``clusters``: one label per row.

    Returns {"estimate": the statistic on all rows, "ci95": [2.5 %, 97.5 %], "sd": the bootstrap SD,
    "resamples", "strata", "clusters"}; resamples whose statistic is undefined (NaN) are left out
    and counted in "undefined".
    """
    strata = np.asarray(strata)
    clusters = np.asarray(clusters)
    if strata.shape != clusters.shape or strata.ndim != 1:
        raise ValueError("strata and clusters must be one label per row")
    members = {}  # stratum -> list of row-index arrays, one per cluster
    for s in np.unique(strata):
        rows = np.flatnonzero(strata == s)
        members[s] = [rows[clusters[rows] == c] for c in np.unique(clusters[rows])]
    rng = np.random.default_rng(seed)
    values = np.empty(resamples)
    for b in range(resamples):
        picked = []
        for groups in members.values():
            for g in rng.integers(0, len(groups), len(groups)):
                picked.append(groups[g])
        values[b] = statistic(np.concatenate(picked))
    ok = values[np.isfinite(values)]
    return {"estimate": float(statistic(np.arange(len(strata)))),
            "ci95": [float(v) for v in np.percentile(ok, [2.5, 97.5])] if ok.size else None,
            "sd": float(ok.std(ddof=1)) if ok.size > 1 else None, "resamples": resamples,
            "undefined": int(resamples - ok.size), "strata": len(members),
            "clusters": int(sum(len(g) for g in members.values()))}
