"""The reach-space atlas: a coverage map from every start cell of the paper's arm.

The ready spec (:func:`atlas_spec`) is a coverage sweep whose starts are the centres of every
reachable cell at the atlas' resolution and whose targets are the same cells, at ε = 0.01 and
0.02 m. The summary (:func:`summarise_atlas`) reads the parts: per start cell, the fraction of the
reachable cells covered at each ε and the median of the fewest DEP steps to them; per target cell,
from how many starts some C0 reaches it (the blind spots: from none). Figures via matplotlib.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from dep_arm import paper
from dep_arm.params import DEFAULT_STEPS

TOLERANCES = (paper.TOLERANCE, 0.02)
DEFAULT_RESOLUTION = 0.05
#: Candidates kept per (start cell, target cell, ε) beside the first: the fewest-step ones, which
#: ``dep-arm reach --atlas`` tries (dep_arm.atlas; 4: the 0.05 m atlas' index stays ~60 MB).
DEFAULT_KEEP = 4


def atlas_spec(resolution: float = DEFAULT_RESOLUTION, steps: int = DEFAULT_STEPS, grid_size: int = 8,
               keep: int = DEFAULT_KEEP):
    """The atlas' spec: coverage from every cell, targets at the same cells, ε = 0.01 and 0.02 m."""
    from dep_arm.sweep.spec import parse_spec

    return parse_spec({"kind": "coverage", "starts": {"every_cell": resolution},
                       "options": {"resolution": resolution, "tolerances": list(TOLERANCES), "steps": steps,
                                   "grid_size": grid_size, "sampler": "grid", "keep": keep}})


def atlas_spec_toml(resolution: float, steps: int, grid_size: int, keep: int = DEFAULT_KEEP) -> str:
    """The same spec as a TOML file, for ``dep-arm sweep`` (the atlas folder keeps it)."""
    return (f'# dep-arm atlas --resolution {resolution}: resume with dep-arm sweep THIS_FILE --out THIS_FOLDER\n'
            f'kind = "coverage"\n\n[options]\nresolution = {resolution!r}\ntolerances = {list(TOLERANCES)!r}\n'
            f'steps = {steps}\ngrid_size = {grid_size}\nsampler = "grid"\nkeep = {keep}\n\n'
            f'[starts]\nevery_cell = {resolution!r}\n')


@dataclass
class AtlasSummary:
    """Per start cell (rows of :attr:`starts`: start_u, start_v, start_x, start_y, then per ε the fraction
    covered and the median fewest steps) and per target cell the number of starts covering it.

    Attributes:
        half_cells: N, cells run from −N to N on each axis; coverage_counts: per ε, (2N+1, 2N+1) int, −1
            outside the reach space; n_starts: start cells summarised.
    """

    resolution: float
    tolerances: tuple
    starts: list
    half_cells: int
    coverage_counts: dict
    n_starts: int

    def blind_spots(self, tolerance: float) -> int:
        return int(np.count_nonzero(self.coverage_counts[tolerance] == 0))

    def to_json(self) -> dict:
        out = {"resolution": self.resolution, "tolerances": list(self.tolerances), "start_cells": self.n_starts}
        for tol in self.tolerances:
            fractions = np.array([s[f"fraction_{tol}"] for s in self.starts])
            steps = np.array([s[f"median_steps_{tol}"] for s in self.starts if s[f"median_steps_{tol}"] is not None])
            out[f"eps_{tol}"] = {
                "fraction_mean": float(fractions.mean()), "fraction_min": float(fractions.min()),
                "fraction_max": float(fractions.max()),
                "median_of_median_steps": float(np.median(steps)) if steps.size else None,
                "blind_spots": self.blind_spots(tol),
                "target_cells": int(np.count_nonzero(self.coverage_counts[tol] >= 0))}
        return out


def summarise_atlas(parts: Path, resolution: float, tolerances=TOLERANCES) -> AtlasSummary:
    """Read every part under ``parts`` (one per start) into an :class:`AtlasSummary`."""
    import pyarrow.dataset as ds

    columns = ["start_u", "start_v", "start_x", "start_y", "tolerance", "cell_u", "cell_v", "first_candidate",
               "fastest_step"]
    table = ds.dataset(parts, format="parquet").to_table(columns=columns)
    col = {name: table.column(name).to_numpy(zero_copy_only=False) for name in columns}
    covered = ~table.column("first_candidate").is_null().to_numpy(zero_copy_only=False)
    N = int(max(np.abs(col["cell_u"]).max(), np.abs(col["cell_v"]).max()))
    side = 2 * N + 1
    counts = {}
    for tol in tolerances:
        sel = col["tolerance"] == tol
        grid = np.full((side, side), -1, dtype=np.int64)
        grid[col["cell_u"][sel] + N, col["cell_v"][sel] + N] = 0
        np.add.at(grid, (col["cell_u"][sel & covered] + N, col["cell_v"][sel & covered] + N), 1)
        counts[tol] = grid
    # One start per (start_u, start_v): sort once, then split.
    key = (col["start_u"] + N) * side + (col["start_v"] + N)
    order = np.argsort(key, kind="stable")
    bounds = np.flatnonzero(np.diff(key[order])) + 1
    starts = []
    for rows in np.split(order, bounds):
        r0 = rows[0]
        entry = {"start_u": int(col["start_u"][r0]), "start_v": int(col["start_v"][r0]),
                 "start_x": float(col["start_x"][r0]), "start_y": float(col["start_y"][r0])}
        for tol in tolerances:
            mine = rows[col["tolerance"][rows] == tol]
            hit = mine[covered[mine]]
            entry[f"fraction_{tol}"] = float(len(hit) / max(1, len(mine)))
            entry[f"median_steps_{tol}"] = float(np.median(col["fastest_step"][hit])) if len(hit) else None
        starts.append(entry)
    return AtlasSummary(resolution, tuple(tolerances), starts, N, counts, len(starts))


def plot_atlas(summary: AtlasSummary, path: Path) -> Path:
    """Per start cell: coverage fraction at each ε and the median fewest steps (atlas_figures)."""
    from dep_arm.sweep.atlas_figures import coverage_figure

    coverage_figure(summary).savefig(path, dpi=90)
    return Path(path)


def plot_blind_spots(summary: AtlasSummary, path: Path) -> Path:
    """Per target cell and ε: the share of starts from which some C0 reaches it (atlas_figures)."""
    from dep_arm.sweep.atlas_figures import targets_figure

    targets_figure(summary).savefig(path, dpi=90)
    return Path(path)


def write_atlas_files(summary: AtlasSummary, out: Path, extra: dict) -> list[str]:
    """atlas.csv (one row per start cell), the two figures and atlas.json (the summary and ``extra``:
    wall time, workers), each written whole or not at all (OutputError otherwise)."""
    import csv
    import io

    from dep_arm._files import atomic_write
    from dep_arm.strict_json import strict_json
    from dep_arm.sweep.atlas_figures import TARGETS_CSV, write_targets_csv

    text = io.StringIO()
    writer = csv.DictWriter(text, fieldnames=list(summary.starts[0]))
    writer.writeheader()
    writer.writerows({k: ("" if v is None else v) for k, v in row.items()} for row in summary.starts)
    files = [atomic_write(out / "atlas.csv", lambda tmp: tmp.write_text(text.getvalue())),
             atomic_write(out / "atlas-coverage.png", lambda tmp: plot_atlas(summary, tmp)),
             atomic_write(out / "atlas-blind-spots.png", lambda tmp: plot_blind_spots(summary, tmp)),
             # The per-target counts the second figure draws: it can be redrawn from the folder alone.
             atomic_write(out / TARGETS_CSV, lambda tmp: write_targets_csv(summary, tmp))]
    # Names relative to the folder: the JSON names no machine (it is copied into docs/).
    body = strict_json({**summary.to_json(), **extra, "files": [f.name for f in files] + ["atlas.json"]}, indent=1)
    files.append(atomic_write(out / "atlas.json", lambda tmp: tmp.write_text(body + "\n")))
    return [str(f) for f in files]
