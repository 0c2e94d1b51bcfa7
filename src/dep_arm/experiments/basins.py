"""Are there basins of attraction for C0? (paper §4.1) A continuity measure of the map C0 → reached region.

For a fixed start, each grid C0 reaches a set of cells (its rollout within ε of their centres at
some step, :func:`dep_arm.engine.scalar_coverage.reached_cells`). If the map C0 → reached region
has basins, C0 one grid step apart in one entry (grid neighbours) reach much the same cells more
often than two C0 drawn at random. Estimand: the mean Jaccard similarity of the reached sets of
neighbour pairs minus that of as many random pairs, per start, averaged over starts; the interval
is a bootstrap over starts (all pairs of a start share it, so the start is the unit).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from dep_arm.kinematics import Arm

DEFAULT_SEED = 2022
#: The regions: 0.1 m cells reached within half a cell of their centre (the cells tile the plane).
RESOLUTION, TOLERANCE = 0.1, 0.05


def neighbour_pairs(size: int, entries: int) -> np.ndarray:
    """Grid positions (a, b), a < b, one step apart in exactly one entry: (pairs, 2). Positions are
    mixed-radix numbers of the entries' value indices, the last entry fastest (dep_arm.search.grid)."""
    count = size ** entries
    k = np.arange(count)
    out = []
    for e in range(entries):
        stride = size ** (entries - 1 - e)
        digit = (k // stride) % size
        a = k[digit < size - 1]
        out.append(np.stack([a, a + stride], 1))
    return np.concatenate(out)


def jaccard(reached: np.ndarray, pairs: np.ndarray) -> np.ndarray:
    """|R_a ∩ R_b| / |R_a ∪ R_b| per pair (reached: (K, cells) bool); NaN where both reach nothing."""
    inter = np.count_nonzero(reached[pairs[:, 0]] & reached[pairs[:, 1]], axis=1)
    union = np.count_nonzero(reached[pairs[:, 0]] | reached[pairs[:, 1]], axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(union > 0, inter / np.maximum(union, 1), np.nan)


@dataclass
class BasinStudy:
    rows: list = field(default_factory=list)  # one per start
    meta: dict = field(default_factory=dict)
    reached: list = field(default_factory=list)  # per start, (K, side, side) bool (not serialised)
    files: list = field(default_factory=list)
    elapsed_s: float = 0.0

    def estimate(self, draws: int = 10_000, seed: int = 0) -> dict:
        """The mean over starts of (neighbour − random) mean Jaccard and of their ratio, with 95 %
        bootstrap intervals over starts."""
        diff = np.array([r["jaccard_neighbours"] - r["jaccard_random"] for r in self.rows])
        ratio = np.array([r["jaccard_neighbours"] / r["jaccard_random"] for r in self.rows])
        rng = np.random.default_rng(seed)
        picks = rng.integers(0, len(diff), size=(draws, len(diff)))
        out = {}
        for name, values in (("difference", diff), ("ratio", ratio)):
            boot = values[picks].mean(axis=1)
            out[name] = {"mean": float(values.mean()), "ci_low": float(np.quantile(boot, 0.025)),
                         "ci_high": float(np.quantile(boot, 0.975))}
        out["starts_with_higher_neighbour_agreement"] = int(np.count_nonzero(diff > 0))
        return out

    def to_json(self) -> dict:
        return {"experiment": "basins", **self.meta, "estimate": self.estimate(), "starts": self.rows,
                "files": self.files, "elapsed_s": self.elapsed_s}


def run_basins(arm: Arm, *, starts: int = 8, seed: int = DEFAULT_SEED, steps: int | None = None,
               grid_size: int = 8, progress=None) -> BasinStudy:
    """Reached sets of every grid C0 from ``starts`` random starts (the reach protocol's draw),
    and the neighbour and random pairs' Jaccard similarity per start."""
    import numba

    from dep_arm.coverage.map import _plane_axes, check_cells
    from dep_arm.drivers import JointRange, ReachDriver
    from dep_arm.engine.scalar_coverage import reached_cells
    from dep_arm.experiments import protocols
    from dep_arm.params import DEFAULT_STEPS, DepParams
    from dep_arm.search.grid import Grid
    from dep_arm.search.search import start_pose

    t0 = time.perf_counter()
    steps = steps or DEFAULT_STEPS
    params = DepParams()
    grid = Grid(arm.n_joints, grid_size)
    C0s = grid.candidates(0, len(grid))
    jr = JointRange.of(arm)
    N = check_cells(*arm.reach_range, RESOLUTION, numba.get_num_threads())
    e_u, e_v = _plane_axes(arm.plane[1])
    neighbours = neighbour_pairs(grid_size, arm.n_joints ** 2)
    rng = np.random.default_rng([seed, 7])
    study = BasinStudy(meta={"starts_drawn": starts, "seed": seed, "steps": steps, "resolution": RESOLUTION,
                             "tolerance": TOLERANCE, "grid": grid.describe(), "params": params.to_dict(),
                             "neighbour_pairs": len(neighbours)})
    for s, start in enumerate(protocols.random_positions(arm, starts, seed, protocols.STARTS)):
        x0 = ReachDriver().initial_input(start_pose(arm, start), jr)
        reached = reached_cells(C0s, x0, params, steps, jr, arm.chain, arm.base_axis[0], e_u, e_v, RESOLUTION, N,
                                TOLERANCE, numba.get_num_threads())
        flat = reached.reshape(len(C0s), -1)
        a = rng.integers(0, len(C0s), size=len(neighbours))
        b = (a + rng.integers(1, len(C0s), size=len(neighbours))) % len(C0s)  # another C0, uniformly
        jn, jr_ = jaccard(flat, neighbours), jaccard(flat, np.stack([a, b], 1))
        study.rows.append({"start": s, "start_x": float(start[0]), "start_y": float(start[1]),
                           "cells_reached_median": float(np.median(flat.sum(1))),
                           "jaccard_neighbours": float(np.nanmean(jn)), "jaccard_random": float(np.nanmean(jr_)),
                           "identical_neighbours": float(np.nanmean(jn == 1.0)),
                           "identical_random": float(np.nanmean(jr_ == 1.0))})
        study.reached.append(reached)
        if progress is not None:
            r = study.rows[-1]
            progress(f"basins: start {s + 1}/{starts}: Jaccard neighbours {r['jaccard_neighbours']:.3f}, "
                     f"random {r['jaccard_random']:.3f}")
    study.elapsed_s = time.perf_counter() - t0
    return study


def plot_basins(study: BasinStudy, path: Path, start: int = 0) -> Path:
    """The map C0 → reached region from one start, all 4096 C0 at once: an 8 × 8 mosaic over
    (C0[1,0], C0[1,1]) of 8 × 8 tiles over (C0[0,0], C0[0,1]); colour: the direction of the reached
    cells' centroid from the base (hue), size of the region (brightness)."""
    from matplotlib.colors import hsv_to_rgb

    from dep_arm.experiments.plotting import figure, save

    reached = study.reached[start]
    K, side, _ = reached.shape
    size = round(K ** 0.25)
    N = (side - 1) // 2
    offsets = (np.arange(side) - N) * study.meta["resolution"]
    U, V = np.meshgrid(offsets, offsets, indexing="ij")
    count = reached.reshape(K, -1).sum(1)
    cu = (reached * U).reshape(K, -1).sum(1) / np.maximum(count, 1)
    cv = (reached * V).reshape(K, -1).sum(1) / np.maximum(count, 1)
    hue = (np.arctan2(cv, cu) / (2 * np.pi)) % 1.0
    value = np.where(count > 0, 0.35 + 0.65 * np.log1p(count) / np.log1p(max(1, count.max())), 0.0)
    hsv = np.stack([hue, np.full(K, 0.85), value], 1).reshape(size, size, size, size, 3)  # c00, c01, c10, c11
    mosaic = hsv.transpose(2, 0, 3, 1, 4).reshape(size * size, size * size, 3)  # rows: c10, c00; cols: c11, c01
    fig = figure(6.4, 6.0)
    ax = fig.add_subplot()
    ax.imshow(hsv_to_rgb(mosaic), origin="lower", interpolation="nearest")
    for k in range(1, size):
        ax.axhline(k * size - 0.5, color="white", linewidth=0.6)
        ax.axvline(k * size - 0.5, color="white", linewidth=0.6)
    ticks = np.arange(size) * size + (size - 1) / 2
    labels = [f"{v:.2f}" for v in np.linspace(-1, 1, size)]
    ax.set_xticks(ticks, labels, fontsize=7)
    ax.set_yticks(ticks, labels, fontsize=7)
    ax.set_xlabel("tile column: C0[1,1]; within a tile, left → right: C0[0,1]")
    ax.set_ylabel("tile row: C0[1,0]; within a tile, bottom → top: C0[0,0]")
    r = study.rows[start]
    ax.set_title(f"C0 → reached region from start ({r['start_x']:.2f}, {r['start_y']:.2f}) m: hue = direction of "
                 f"the region's centroid,\nbrightness = cells reached ({study.meta['resolution']} m cells). Jaccard of "
                 f"grid neighbours {r['jaccard_neighbours']:.2f}, random pairs {r['jaccard_random']:.2f}",
                 fontsize=8)
    return save(fig, path)


def write_basins(study: BasinStudy, out: Path) -> list[str]:
    """basins.csv (a row per start), basins.png, basins.json."""
    import csv
    import io

    from dep_arm._files import atomic_write
    from dep_arm.strict_json import strict_json

    text = io.StringIO()
    writer = csv.DictWriter(text, fieldnames=list(study.rows[0]))
    writer.writeheader()
    writer.writerows(study.rows)
    files = [atomic_write(out / "basins.csv", lambda tmp: tmp.write_text(text.getvalue())),
             atomic_write(out / "basins.png", lambda tmp: plot_basins(study, tmp))]
    study.files = [f.name for f in files] + ["basins.json"]
    body = strict_json(study.to_json(), indent=1)
    files.append(atomic_write(out / "basins.json", lambda tmp: tmp.write_text(body + "\n")))
    return [str(f) for f in files]
