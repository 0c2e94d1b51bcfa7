"""An atlas folder read back (``atlas.csv`` and, when there, ``atlas-targets.csv``) into the
:class:`~dep_arm.sweep.atlas.AtlasSummary` its figures are drawn from, without the sweep's parts."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

from dep_arm.sweep.atlas import AtlasSummary
from dep_arm.sweep.atlas_figures import TARGETS_CSV


def summary_from_files(folder: Path, resolution: float, tolerances) -> AtlasSummary:
    """The :class:`AtlasSummary` of an atlas folder's atlas.csv and (when present) atlas-targets.csv;
    without the latter the per-target counts are empty and only ``coverage_figure`` can be drawn."""
    folder = Path(folder)
    with open(folder / "atlas.csv", newline="") as handle:
        starts = []
        for row in csv.DictReader(handle):
            entry = {key: (None if value == "" else float(value)) for key, value in row.items()}
            for key in ("start_u", "start_v"):
                entry[key] = int(entry[key])
            starts.append(entry)
    N = int(max(max(abs(s["start_u"]), abs(s["start_v"])) for s in starts))
    counts = {}
    targets = folder / TARGETS_CSV
    if targets.is_file():
        with open(targets, newline="") as handle:
            rows = list(csv.DictReader(handle))
        N = max(N, *(max(abs(int(r["cell_u"])), abs(int(r["cell_v"]))) for r in rows))
        for tol in tolerances:
            grid = np.full((2 * N + 1, 2 * N + 1), -1, dtype=np.int64)
            for r in rows:
                grid[int(r["cell_u"]) + N, int(r["cell_v"]) + N] = int(r[f"starts_{tol}"])
            counts[tol] = grid
    return AtlasSummary(resolution, tuple(tolerances), starts, N, counts, len(starts))
