"""The atlas' two figures, each returned as a matplotlib Figure (tests inspect its artists), and the
files they are redrawn from without re-running the sweep.

- :func:`coverage_figure`: per start cell, the share of the reach space covered at each ε (one
  colour scale shared by the ε panels, so 99.9 % never looks like a hole beside 100 %) and the
  median fewest DEP steps (whole numbers: a discrete colour scale).
- :func:`targets_figure`: per target cell, the share of start cells from which some C0 covers it,
  one colour scale for every ε; blind spots (no start covers the cell) marked only where there are.

Axes are the cells' centres x, y [m] in the arm's plane (cell index × resolution).
"""

from __future__ import annotations

import csv
import math
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from dep_arm.sweep.atlas import AtlasSummary

#: The per-target counts beside atlas.csv: one row per target cell, the starts covering it per ε.
TARGETS_CSV = "atlas-targets.csv"


def _figure(width: float, height: float):
    from matplotlib.figure import Figure

    return Figure(figsize=(width, height), dpi=90, layout="compressed")  # fixed-aspect maps: no gaps, nothing cut


def _extent(N: int, res: float) -> list:
    return [-(N + 0.5) * res, (N + 0.5) * res, -(N + 0.5) * res, (N + 0.5) * res]


def _start_map(summary: AtlasSummary, key: str) -> np.ndarray:
    side = 2 * summary.half_cells + 1
    out = np.full((side, side), np.nan)  # NaN only in the figure: cells outside the reach space
    for s in summary.starts:
        value = s[key]
        out[s["start_u"] + summary.half_cells, s["start_v"] + summary.half_cells] = np.nan if value is None else value
    return out


def _floor(values, step: float) -> float:
    finite = np.asarray(values)[np.isfinite(values)]
    return float(math.floor(finite.min() / step) * step) if len(finite) else 0.0


def _cmap(name: str):
    from matplotlib import colormaps

    return colormaps[name].with_extremes(bad="white")  # outside the reach space


def coverage_figure(summary: AtlasSummary):
    """Coverage per start cell at each ε (heat maps over start positions) and the median fewest steps."""
    from matplotlib.colors import BoundaryNorm, Normalize

    tols = summary.tolerances
    fig = _figure(5.0 * (len(tols) + 1) + 1.0, 5.6)
    axes = fig.subplots(1, len(tols) + 1)
    extent = _extent(summary.half_cells, summary.resolution)
    shares = [100 * _start_map(summary, f"fraction_{tol}") for tol in tols]
    norm = Normalize(min(_floor(np.concatenate([s.ravel() for s in shares]), 0.5), 99.5), 100.0)
    image = None
    for ax, tol, share in zip(axes, tols, shares):
        image = ax.imshow(share.T, origin="lower", extent=extent, cmap=_cmap("viridis"), norm=norm,
                          interpolation="nearest")
        ax.set_title(f"ε = {tol} m: covered from each start\nmin {np.nanmin(share):.2f} %, "
                     f"mean {np.nanmean(share):.2f} %, max {np.nanmax(share):.2f} %", fontsize=10)
    bar = fig.colorbar(image, ax=list(axes[:-1]), shrink=0.85, pad=0.02)
    bar.set_label("reach space covered from the start [% of reachable cells]")
    steps = _start_map(summary, f"median_steps_{tols[0]}")
    finite = steps[np.isfinite(steps)]
    low, high = (int(math.floor(finite.min())), int(math.ceil(finite.max()))) if len(finite) else (0, 1)
    # Medians of whole numbers are whole or halves: one colour per half step, ticks on whole ones.
    bounds = np.arange(low - 0.25, high + 0.5, 0.5)
    image = axes[-1].imshow(steps.T, origin="lower", extent=extent, cmap=_cmap("cividis"),
                            norm=BoundaryNorm(bounds, 256), interpolation="nearest")
    axes[-1].set_title(f"ε = {tols[0]} m: median over the covered cells\nof the fewest DEP steps to reach one",
                       fontsize=10)
    bar = fig.colorbar(image, ax=axes[-1], shrink=0.85, pad=0.02, ticks=range(low, high + 1))
    bar.set_label("median fewest DEP steps [steps]")
    for ax in axes:
        ax.set_xlabel("start x [m]")
        ax.set_ylabel("start y [m]")
        ax.set_aspect("equal")
    fig.suptitle(f"Reach-space atlas of the paper's arm: coverage from each of {summary.n_starts} start cells "
                 f"({summary.resolution} m cells; white: outside the reach space)", fontsize=11)
    return fig


def targets_figure(summary: AtlasSummary):
    """Per target cell and ε: the share of start cells from which some C0 reaches it (one scale for
    every ε); blind spots (no start reaches the cell) marked red where there are any."""
    from matplotlib.colors import Normalize

    tols = summary.tolerances
    fig = _figure(5.4 * len(tols) + 1.0, 6.6)  # height ≥ a panel's width: the layout then keeps the x labels in
    axes = np.atleast_1d(fig.subplots(1, len(tols)))
    extent = _extent(summary.half_cells, summary.resolution)
    shares = {tol: np.where(summary.coverage_counts[tol] >= 0,
                            100 * summary.coverage_counts[tol] / max(1, summary.n_starts), np.nan) for tol in tols}
    norm = Normalize(min(_floor(np.concatenate([s.ravel() for s in shares.values()]), 5.0), 95.0), 100.0)
    image = None
    total_blind = 0
    for ax, tol in zip(axes, tols):
        counts, share = summary.coverage_counts[tol], shares[tol]
        image = ax.imshow(share.T, origin="lower", extent=extent, cmap=_cmap("viridis"), norm=norm,
                          interpolation="nearest")
        blind = np.argwhere(counts == 0) - summary.half_cells
        total_blind += len(blind)
        if len(blind):
            ax.plot(blind[:, 0] * summary.resolution, blind[:, 1] * summary.resolution, "s", color="#d62728",
                    markersize=4, label=f"blind spot: no start reaches it ({len(blind)})")
            ax.legend(loc="lower left", fontsize=8)
        found = f"{len(blind)} blind spot{'' if len(blind) == 1 else 's'}" if len(blind) else "no blind spot"
        ax.set_title(f"ε = {tol} m: {found}\nleast-covered cell reached from {np.nanmin(share):.1f} % of the starts",
                     fontsize=10)
        ax.set_xlabel("target x [m]")
        ax.set_ylabel("target y [m]")
        ax.set_aspect("equal")
    bar = fig.colorbar(image, ax=list(axes), shrink=0.85, pad=0.02)
    bar.set_label("start cells from which some C0 reaches the target cell [%]")
    what = "blind spots (red)" if total_blind else "no blind spots at either ε"
    fig.suptitle(f"Target cells: from how many of the {summary.n_starts} start cells each is reached "
                 f"({summary.resolution} m cells); {what}", fontsize=11)
    return fig


def write_targets_csv(summary: AtlasSummary, path: Path) -> Path:
    """One row per target cell in the reach space: u, v, x, y [m] and, per ε, the starts covering it."""
    N = summary.half_cells
    inside = np.argwhere(summary.coverage_counts[summary.tolerances[0]] >= 0)
    with open(path, "w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(["cell_u", "cell_v", "x", "y", *[f"starts_{tol}" for tol in summary.tolerances]])
        for i, j in inside:
            writer.writerow([i - N, j - N, (i - N) * summary.resolution, (j - N) * summary.resolution,
                             *[int(summary.coverage_counts[tol][i, j]) for tol in summary.tolerances]])
    return Path(path)
