"""Coverage study: what fraction of the reach space baseline DEP covers, over starts and ε.

The paper's title question, answered directly instead of by 100 random targets: for each
random start and each tolerance, one coverage map (:func:`dep_arm.coverage.coverage_map`) gives
the fraction of reachable cell centres that some C0 candidate brings the end effector within ε
of. One row per (start, ε); one figure of fraction vs ε and the map of the first start.
"""

from __future__ import annotations

import csv
import json
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from dep_arm.coverage import coverage_map
from dep_arm.experiments import protocols
from dep_arm.experiments.study import Progress, ensure_out, prepare_out, to_stderr
from dep_arm.params import DEFAULT_STEPS, DepParams
from dep_arm.search.grid import Grid

#: Stream id of the coverage study's random starts (after protocols' own streams).
COVERAGE_STARTS = 4
TOLERANCES = (0.005, 0.01, 0.02)


@dataclass
class CoverageStudy:
    """Rows: one per (start, tolerance) with coverage fraction and cell counts."""

    seed: int
    resolution: float
    steps: int
    params: DepParams
    rows: list[dict] = field(default_factory=list)
    elapsed_s: float = 0.0

    def to_json(self) -> dict:
        return {"experiment": "coverage", "seed": self.seed, "resolution": self.resolution,
                "rollout_steps": self.steps, "params": self.params.to_dict(), "total": len(self.rows),
                "rows": self.rows, "elapsed_s": self.elapsed_s}


def run_coverage(arm, *, seed: int = 0, n_starts: int = 5, tolerances=TOLERANCES, resolution: float = 0.02,
                 steps: int = DEFAULT_STEPS, params: DepParams | None = None, grid: Grid | None = None,
                 out: Path | str | None = None, progress: Progress | None = to_stderr) -> CoverageStudy:
    """Coverage maps from ``n_starts`` random starts at each tolerance [m]."""
    params = params or DepParams()
    starts = protocols.random_positions(arm, n_starts, seed, COVERAGE_STARTS)
    study = CoverageStudy(seed=protocols.check_seed(seed), resolution=resolution, steps=steps, params=params)
    out = prepare_out(out) if out is not None else None
    t0 = time.perf_counter()
    first_maps = []
    for s, start in enumerate(starts):
        for tol in tolerances:
            cov = coverage_map(arm, start, params, resolution=resolution, tolerance=tol, steps=steps, grid=grid)
            row = {"start_index": s, "start": start.tolist(), "tolerance": tol, "coverage": cov.fraction,
                   "cells_reachable": int(np.count_nonzero(cov.reachable)),
                   "cells_covered": int(np.count_nonzero(cov.covered)),
                   "median_fastest_step": (float(np.median(cov.fastest_step[cov.covered]))
                                           if cov.covered.any() else None),
                   "elapsed_s": cov.elapsed_s}
            study.rows.append(row)
            if s == 0:
                first_maps.append(cov)
            if progress:
                progress(f"coverage start {s} ε = {tol} m: {100 * cov.fraction:.2f} % ({cov.elapsed_s:.1f} s)")
    study.elapsed_s = time.perf_counter() - t0
    if out is not None:
        write_coverage_outputs(study, first_maps, out)
    return study


def write_coverage_outputs(study: CoverageStudy, first_maps, out: Path) -> None:
    from dep_arm.coverage.figures import plot_coverage

    ensure_out(out)
    with open(out / "coverage.csv", "w", newline="") as f:
        columns = ["start_index", "start_x", "start_y", "start_z", "tolerance", "coverage", "cells_reachable",
                   "cells_covered", "median_fastest_step", "elapsed_s"]
        writer = csv.DictWriter(f, fieldnames=columns)
        writer.writeheader()
        for row in study.rows:
            x, y, z = row["start"]
            writer.writerow({**{k: row[k] for k in columns if k in row}, "start_x": x, "start_y": y, "start_z": z})
    (out / "coverage.json").write_text(json.dumps(study.to_json()))
    plot_fraction(study, out / "coverage-vs-tolerance.png")
    middle = first_maps[len(first_maps) // 2]
    plot_coverage(middle, out / "coverage-map.png")


def plot_fraction(study: CoverageStudy, path: Path) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 4), constrained_layout=True)
    tolerances = sorted({r["tolerance"] for r in study.rows})
    for s in sorted({r["start_index"] for r in study.rows}):
        rows = sorted((r for r in study.rows if r["start_index"] == s), key=lambda r: r["tolerance"])
        ax.plot([r["tolerance"] for r in rows], [100 * r["coverage"] for r in rows], "o-", alpha=0.6,
                label=f"start {s}: ({rows[0]['start'][0]:.2f}, {rows[0]['start'][1]:.2f})")
    ax.set_xticks(tolerances)
    ax.set_xlabel("tolerance ε [m]")
    ax.set_ylabel("reachable cells covered [%]")
    ax.set_title(f"Reach-space coverage ({study.resolution} m cells, {study.steps} steps)")
    ax.legend(fontsize=7)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
