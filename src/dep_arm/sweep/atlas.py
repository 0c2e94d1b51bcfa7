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


def _extent(N: int, res: float) -> list:
    return [-(N + 0.5) * res, (N + 0.5) * res, -(N + 0.5) * res, (N + 0.5) * res]


def _start_map(summary: AtlasSummary, key: str) -> np.ndarray:
    side = 2 * summary.half_cells + 1
    out = np.full((side, side), np.nan)  # NaN only in the figure: cells outside the reach space
    for s in summary.starts:
        value = s[key]
        out[s["start_u"] + summary.half_cells, s["start_v"] + summary.half_cells] = np.nan if value is None else value
    return out


def plot_atlas(summary: AtlasSummary, path: Path) -> Path:
    """Per start cell: coverage fraction at each ε (heat maps over start positions) and median steps."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    tols = summary.tolerances
    fig, axes = plt.subplots(1, len(tols) + 1, figsize=(5.4 * (len(tols) + 1), 5), constrained_layout=True)
    extent = _extent(summary.half_cells, summary.resolution)
    for ax, tol in zip(axes, tols):
        data = 100 * _start_map(summary, f"fraction_{tol}")
        image = ax.imshow(data.T, origin="lower", extent=extent, cmap="magma", interpolation="nearest")
        ax.set_title(f"reach space covered from each start [%], ε = {tol} m\n(min {np.nanmin(data):.1f} %, "
                     f"mean {np.nanmean(data):.1f} %)", fontsize=10)
        fig.colorbar(image, ax=ax, shrink=0.8)
    data = _start_map(summary, f"median_steps_{tols[0]}")
    image = axes[-1].imshow(data.T, origin="lower", extent=extent, cmap="viridis", interpolation="nearest")
    axes[-1].set_title(f"median fewest DEP steps to a covered cell, ε = {tols[0]} m", fontsize=10)
    fig.colorbar(image, ax=axes[-1], shrink=0.8)
    for ax in axes:
        ax.set_xlabel("start u [m]")
        ax.set_ylabel("start v [m]")
        ax.set_aspect("equal")
    fig.suptitle(f"Reach-space atlas of the paper's arm: {summary.n_starts} start cells × the same target cells "
                 f"({summary.resolution} m)")
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return Path(path)


def plot_blind_spots(summary: AtlasSummary, path: Path) -> Path:
    """Per target cell and ε: the share of starts from which some C0 reaches it; blind spots (no start) red."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    tols = summary.tolerances
    fig, axes = plt.subplots(1, len(tols), figsize=(6 * len(tols), 5.2), constrained_layout=True)
    extent = _extent(summary.half_cells, summary.resolution)
    for ax, tol in zip(np.atleast_1d(axes), tols):
        counts = summary.coverage_counts[tol]
        share = np.where(counts >= 0, 100 * counts / max(1, summary.n_starts), np.nan)
        # The scale starts at the least-covered cell, so that differences between cells show.
        low = float(np.floor(np.nanmin(share))) if np.isfinite(share).any() else 0.0
        image = ax.imshow(share.T, origin="lower", extent=extent, cmap="Greens", vmin=min(low, 99.0), vmax=100,
                          interpolation="nearest")
        blind = np.argwhere(counts == 0) - summary.half_cells
        if len(blind):
            ax.plot(blind[:, 0] * summary.resolution, blind[:, 1] * summary.resolution, "s", color="#d62728",
                    markersize=4, label=f"blind spot: no start reaches it ({len(blind)})")
            ax.legend(loc="lower left", fontsize=8)
        ax.set_title(f"starts from which the target cell is covered [%], ε = {tol} m\n"
                     f"{len(blind) or 'no'} blind spot{'' if len(blind) == 1 else 's'}, least-covered cell "
                     f"{np.nanmin(share):.1f} % of starts", fontsize=10)
        ax.set_xlabel("target u [m]")
        ax.set_ylabel("target v [m]")
        ax.set_aspect("equal")
        fig.colorbar(image, ax=ax, shrink=0.8)
    fig.suptitle(f"Blind spots common to all {summary.n_starts} starts ({summary.resolution} m cells)")
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return Path(path)


def write_atlas_files(summary: AtlasSummary, out: Path, extra: dict) -> list[str]:
    """atlas.csv (one row per start cell), the two figures and atlas.json (the summary and ``extra``:
    wall time, workers), each written whole or not at all (OutputError otherwise)."""
    import csv
    import io

    from dep_arm._files import atomic_write
    from dep_arm.strict_json import strict_json

    text = io.StringIO()
    writer = csv.DictWriter(text, fieldnames=list(summary.starts[0]))
    writer.writeheader()
    writer.writerows({k: ("" if v is None else v) for k, v in row.items()} for row in summary.starts)
    files = [atomic_write(out / "atlas.csv", lambda tmp: tmp.write_text(text.getvalue())),
             atomic_write(out / "atlas-coverage.png", lambda tmp: plot_atlas(summary, tmp)),
             atomic_write(out / "atlas-blind-spots.png", lambda tmp: plot_blind_spots(summary, tmp))]
    # Names relative to the folder: the JSON names no machine (it is copied into docs/).
    body = strict_json({**summary.to_json(), **extra, "files": [f.name for f in files] + ["atlas.json"]}, indent=1)
    files.append(atomic_write(out / "atlas.json", lambda tmp: tmp.write_text(body + "\n")))
    return [str(f) for f in files]
