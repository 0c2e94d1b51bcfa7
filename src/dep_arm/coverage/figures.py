"""Coverage map figures (matplotlib, imported here only)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from dep_arm.coverage.map import CoverageMap


def plot_coverage(cov: CoverageMap, path: Path) -> Path:
    """Three panels: covered / uncovered, earliest step to reach, and which C0 reaches it."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    N, res = cov.half_cells, cov.resolution
    extent = [-(N + 0.5) * res, (N + 0.5) * res, -(N + 0.5) * res, (N + 0.5) * res]
    status = np.full(cov.reachable.shape, np.nan)
    status[cov.reachable] = 0.0
    status[cov.covered] = 1.0
    step = np.where(cov.covered, cov.fastest_step, np.nan).astype(float)
    family = np.where(cov.covered, cov.first_candidate, np.nan).astype(float)
    fig, axes = plt.subplots(1, 3, figsize=(16, 5.4), constrained_layout=True)
    panels = [
        (status, "covered and uncovered reachable cells",
         matplotlib.colors.ListedColormap(["#d62728", "#2ca02c"]), None, None),
        (step, "fewest DEP steps to reach (any C0)", "viridis",
         matplotlib.colors.LogNorm(vmin=1, vmax=max(2, np.nanmax(step) if np.isfinite(step).any() else 2)),
         "fewest DEP steps to the cell [steps], log scale"),
        (family, "first C0 in grid order (search steps)", "turbo", None,
         "first C0 reaching the cell [search step = grid position]"),
    ]
    start_u, start_v = float(np.dot(cov.start - cov.origin, cov.e_u)), float(np.dot(cov.start - cov.origin, cov.e_v))
    for ax, (data, title, cmap, norm, bar_label) in zip(axes, panels):
        image = ax.imshow(data.T, origin="lower", extent=extent, cmap=cmap, norm=norm, interpolation="nearest")
        ax.plot(start_u, start_v, "o", color="white", markeredgecolor="black", markersize=8, label="start")
        ax.set_title(title)
        ax.set_xlabel("u [m]")
        ax.set_ylabel("v [m]")
        ax.set_aspect("equal")
        if bar_label:
            fig.colorbar(image, ax=ax, shrink=0.8, label=bar_label)
    from matplotlib.patches import Patch

    axes[0].legend(handles=[Patch(color="#2ca02c", label="covered: some C0 reaches it within ε"),
                            Patch(color="#d62728", label="uncovered: reachable, but no C0 within ε"),
                            Patch(facecolor="white", edgecolor="grey", label="outside the reach space")],
                   loc="lower left", fontsize=7, framealpha=0.9)
    start = tuple(round(float(v), 3) for v in cov.start)
    fig.suptitle(f"Reach-space coverage from start {start}: {100 * cov.fraction:.1f} % of "
                 f"{int(cov.reachable.sum())} reachable cells ({res} m cells, ε = {cov.tolerance} m, "
                 f"{cov.steps} steps, {len(cov.grid)} C0)")
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return Path(path)
