"""How long a solution stays true of DEP and not of one rounding (DESIGN.md §6, issue 13).

Two views, written by ``dep-arm experiment all``:

* the **chaos horizon** (:func:`chaos_horizon`): per solution of the reach and circle protocols,
  the fraction k/K of its perturbed rollouts that still succeed (:mod:`dep_arm.robustness`,
  K = 16, x0 moved by 1e-9 and libm's tanh) against its hit step, in log-spaced bins of hit step;
* the **divergence map** (:func:`divergence_map`): for one start, every C0 of the grid replayed
  twice, nominal and perturbed once (x0 by a relative 1e-9 in one seeded direction, or libm's tanh),
  and the first step at which the perturbed DEP state leaves the 1e-3 band around the nominal one.
  The grid's C0 k (grid order, the last entry the fastest digit) is drawn at row k // cols,
  column k % cols: for 2 joints, 64 × 64 with row 8·i(C0[0,0]) + i(C0[0,1]) and column
  8·i(C0[1,0]) + i(C0[1,1]), i(·) the entry's index among the grid's 8 values.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from dep_arm.experiments.plotting import figure, save
from dep_arm.experiments.study import write_csv, write_study_json

if TYPE_CHECKING:
    from dep_arm.experiments.study import SearchStudy
    from dep_arm.kinematics import Arm

#: Hit-step bin edges of the chaos horizon [steps]: two per decade, from 1 to 10^5.
HORIZON_EDGES = tuple(int(round(10 ** (k / 2))) for k in range(11))
#: What the map's single perturbed lane changes.
MAP_PERTURBATIONS = ("x0", "tanh")
NEVER_COLOUR = "#222222"


def lower_median(steps: np.ndarray) -> int | None:
    """The ⌈M/2⌉-th smallest of ``steps`` (M,) [steps], -1 (never left the band) counting as later than
    every step; None when that one is a -1 (as :mod:`dep_arm.robustness` takes the median over K)."""
    ordered = np.sort(np.where(steps < 0, np.iinfo(np.int64).max, steps))
    if not ordered.size:
        return None
    m = ordered[(len(ordered) - 1) // 2]
    return None if m == np.iinfo(np.int64).max else int(m)


# --------------------------------------------------------------------------- chaos horizon


def horizon_rows(studies: list[SearchStudy]) -> list[dict]:
    """One row per solution with a measured robustness: experiment, trial, hit step [steps], k, K,
    k/K, robust, divergence_step [steps] ("never": the median rollout never left the band)."""
    rows = []
    for s in studies:
        for k, (r, b) in enumerate(zip(s.trials, s.robustness)):
            if b is None:
                continue
            rows.append({"experiment": s.experiment, "trial": k, "hit_step": int(r.hit_step), "k": b.k, "K": b.K,
                         "fraction": b.k / b.K, "robust": b.all_succeed,
                         "divergence_step": "never" if b.divergence_step is None else b.divergence_step})
    return rows


def horizon_bins(rows: list[dict], edges=HORIZON_EDGES) -> list[dict]:
    """Per hit-step bin [lo, hi): solutions, robust ones, and the fraction of all their perturbed rollouts
    that succeeded (Σk / ΣK); hit steps below the first edge count in the first bin, at or above the last
    in the last."""
    hits = np.array([row["hit_step"] for row in rows], dtype=float)
    index = np.clip(np.searchsorted(edges, hits, side="right") - 1, 0, len(edges) - 2)
    out = []
    for b in range(len(edges) - 1):
        mine = [row for row, i in zip(rows, index) if i == b]
        k, K = sum(row["k"] for row in mine), sum(row["K"] for row in mine)
        out.append({"lo": edges[b], "hi": edges[b + 1], "solutions": len(mine),
                    "robust": sum(row["robust"] for row in mine), "rollouts": K, "rollouts_succeeded": k,
                    "fraction": k / K if K else None})
    return out


def horizon_figure(rows: list[dict], bins: list[dict], path: Path) -> Path:
    fig = figure(10, 5)
    ax = fig.subplots()
    jitter = np.random.default_rng(0)  # only spreads the markers; the numbers are in chaos.json
    for name, colour, marker in (("reach", "#1f77b4", "o"), ("circle", "#ff7f0e", "s")):
        mine = [row for row in rows if row["experiment"] == name]
        if not mine:
            continue
        hits = np.array([max(row["hit_step"], 1) for row in mine], dtype=float)
        frac = np.array([row["fraction"] for row in mine])
        ax.scatter(hits * np.exp(jitter.uniform(-0.06, 0.06, len(hits))), frac + jitter.uniform(-0.012, 0.012,
                   len(hits)), s=16, alpha=0.55, color=colour, marker=marker, label=f"{name} solution ({len(mine)})")
    filled = [b for b in bins if b["solutions"]]
    centres = [math.sqrt(b["lo"] * b["hi"]) for b in filled]
    ax.plot(centres, [b["fraction"] for b in filled], "-", color="black", linewidth=1.6,
            label="per bin: perturbed rollouts that succeed (Σk / ΣK)")
    ax.plot(centres, [b["robust"] / b["solutions"] for b in filled], "--", color="#2ca02c", linewidth=1.4,
            label="per bin: solutions with all K succeeding (robust)")
    for c, b in zip(centres, filled):
        ax.annotate(f"{b['robust']}/{b['solutions']}", (c, 1.04), ha="center", fontsize=7, color="#2ca02c")
    for edge in HORIZON_EDGES:
        ax.axvline(edge, color="#dddddd", linewidth=0.6, zorder=0)
    ax.set_xscale("log")
    ax.set_xlim(HORIZON_EDGES[0] * 0.8, HORIZON_EDGES[-1])
    ax.set_ylim(-0.05, 1.1)
    ax.set_xlabel("hit step of the solution [DEP steps] (bins: two per decade)")
    ax.set_ylabel("k / K: perturbed rollouts still succeeding")
    K = rows[0]["K"] if rows else 16
    ax.set_title(f"Chaos horizon: reach and circle solutions, K = {K} rollouts each with x0 moved by 1e-9 "
                 "and libm's tanh\n(green numbers: robust / solutions per bin)", fontsize=10)
    ax.legend(loc="lower left", fontsize=8)
    return save(fig, path)


# --------------------------------------------------------------------------- divergence map


@dataclass
class DivergenceMap:
    """The divergence step of every C0 of a grid, for one start.

    Attributes:
        divergence: (M,) int64 [steps], first step the perturbed lane left the band, -1 never.
        nominal_hit: (M,) int64 [steps], the nominal lane's hit step, -1 none.
        shape: (rows, cols) of the image (rows · cols = M, grid order row-major).
        info: the start, task, perturbation and grid (JSON-serialisable).
        elapsed_s: wall time of the replay [s].
    """

    divergence: np.ndarray
    nominal_hit: np.ndarray
    shape: tuple[int, int]
    info: dict
    elapsed_s: float

    @property
    def median(self) -> int | None:
        return lower_median(self.divergence)

    def summary(self) -> dict:
        d = self.divergence
        left = d[d >= 0]
        return {"candidates": int(d.size), "median_divergence_step": self.median,
                "never": int((d < 0).sum()),
                "median_divergence_step_of_those_that_left": float(np.median(left)) if left.size else None,
                "q1_divergence_step": float(np.percentile(left, 25)) if left.size else None,
                "q3_divergence_step": float(np.percentile(left, 75)) if left.size else None,
                "min_divergence_step": int(left.min()) if left.size else None,
                "max_divergence_step": int(left.max()) if left.size else None,
                "nominal_successes": int((self.nominal_hit >= 0).sum()),
                "median": "lower median over all candidates, 'never' later than every step (as robustness)",
                "elapsed_s": round(self.elapsed_s, 3), **self.info}


def image_shape(grid, M: int) -> tuple[int, int]:
    """(size^⌊e/2⌋, size^⌈e/2⌉) for a Grid of e = n² entries (the leading entries pick the row), else (1, M)."""
    size, n = getattr(grid, "size", None), getattr(grid, "n", None)
    if size is None or n is None or size ** (n * n) != M:
        return (1, M)
    return (size ** ((n * n) // 2), size ** (n * n - (n * n) // 2))


def divergence_map(arm: Arm, trial, *, perturb: str = "x0", delta: float = 1e-9, seed: int = 0) -> DivergenceMap:
    """Replay every C0 of ``trial``'s grid from its start (a reach :class:`~dep_arm.search.result.SearchResult`:
    its x0, task, parameters and rollout length), nominal and once perturbed, over all steps."""
    from dep_arm.engine.trajectory import replay
    from dep_arm.errors import ParameterError
    from dep_arm.robustness import DIVERGENCE_BAND, perturbed_starts
    from dep_arm.tasks import ReachTask

    if perturb not in MAP_PERTURBATIONS:
        raise ParameterError("perturb", perturb, f"must be one of {', '.join(MAP_PERTURBATIONS)}")
    t0 = time.perf_counter()
    C0s = trial.grid.candidates(0, len(trial.grid))
    M, n = C0s.shape[0], trial.x0.shape[0]
    x0p = perturbed_starts(trial.x0, 1, delta, seed)[0] if perturb == "x0" else trial.x0
    X0 = np.empty((2 * M, n))
    X0[0::2], X0[1::2] = trial.x0, x0p
    libm = np.zeros(2 * M, dtype=bool)
    libm[1::2] = perturb == "tanh"
    reference = np.full(2 * M, -1, dtype=np.int64)
    reference[1::2] = np.arange(0, 2 * M, 2)  # lane 2m + 1 against lane 2m: the same block of LANES (even)
    task = ReachTask(target=trial.target, tolerance=trial.tolerance)
    tr = replay(arm, task, trial.params, np.repeat(C0s, 2, axis=0), X0, q_start=trial.q_start,
                steps=trial.rollout_steps, libm_tanh=libm, reference=reference, band=DIVERGENCE_BAND,
                until="steps")
    info = {"start": trial.start.tolist(), "target": trial.target.tolist(), "tolerance": trial.tolerance,
            "x0": trial.x0.tolist(), "steps": trial.rollout_steps, "band": DIVERGENCE_BAND,
            "perturbation": {"name": perturb, "delta": delta if perturb == "x0" else None, "seed": seed},
            "grid_order": "candidate k at row k // cols, column k % cols (grid order, last C0 entry fastest)",
            "shape": list(image_shape(trial.grid, M))}
    return DivergenceMap(tr.divergence_step[1::2].copy(), tr.hit_step[0::2].copy(), image_shape(trial.grid, M),
                         info, time.perf_counter() - t0)


def map_rows(m: DivergenceMap, trial) -> list[dict]:
    C0s = trial.grid.candidates(0, len(trial.grid))
    n = C0s.shape[1]
    rows = []
    for k in range(len(m.divergence)):
        row = {"candidate": k + 1, "row": k // m.shape[1], "col": k % m.shape[1]}
        row.update({f"C0_{i}{j}": float(C0s[k, i, j]) for i in range(n) for j in range(n)})
        d, h = int(m.divergence[k]), int(m.nominal_hit[k])
        row.update({"divergence_step": "never" if d < 0 else d, "nominal_hit_step": "" if h < 0 else h})
        rows.append(row)
    return rows


def map_figure(m: DivergenceMap, path: Path) -> Path:
    from matplotlib import colormaps
    from matplotlib.colors import LogNorm
    from matplotlib.patches import Patch

    d = m.divergence
    image = np.ma.masked_less(d.astype(float), 1).reshape(m.shape)  # never (-1); a step-0 exit cannot happen
    cmap = colormaps["viridis"].with_extremes(bad=NEVER_COLOUR)
    left = d[d >= 1]
    vmax = max(int(left.max()) if left.size else 10, 10)
    fig = figure(13, 5.6)
    a, b = fig.subplots(1, 2, width_ratios=[1.15, 1])
    shown = a.imshow(image, cmap=cmap, norm=LogNorm(1, vmax), origin="upper", interpolation="nearest")
    fig.colorbar(shown, ax=a, shrink=0.85, label="divergence step [DEP steps, log]")
    a.legend(handles=[Patch(color=NEVER_COLOUR, label=f"never left the band ({int((d < 0).sum())})")],
             loc="upper center", bbox_to_anchor=(0.5, -0.12), fontsize=8)
    rows, cols = m.shape
    if rows == cols == 64:
        ticks = np.arange(0, 64, 8)
        a.set_xticks(ticks)
        a.set_yticks(ticks)
        a.set_xlabel("column: 8·i(C0[1,0]) + i(C0[1,1])")
        a.set_ylabel("row: 8·i(C0[0,0]) + i(C0[0,1])")
    else:
        a.set_xlabel("candidate % cols")
        a.set_ylabel("candidate // cols")
    p = m.info["perturbation"]
    how = f"x0 moved by {p['delta']:g}" if p["name"] == "x0" else "libm's tanh"
    a.set_title(f"divergence step of each C0 ({len(d)} in grid order), perturbed lane: {how}", fontsize=9)
    if left.size:
        bins = np.logspace(0, math.log10(vmax + 1), 40)
        b.hist(left, bins=bins, color="#4292c6")
        b.set_xscale("log")
    median = m.median
    if median is not None:
        b.axvline(median, color="#08306b", linestyle="--", label=f"median over the grid: {median} steps")
        b.legend(fontsize=8)
    b.set_xlabel("divergence step [DEP steps]")
    b.set_ylabel("C0 candidates")
    b.set_title(f"distribution ({int((d < 0).sum())} never)", fontsize=9)
    start = np.round(m.info["start"][:2], 3).tolist()
    fig.suptitle(f"Where DEP's chaos sets in: first step the perturbed DEP state leaves the {m.info['band']:g} band "
                 f"around the nominal, start {start} m, {m.info['steps']:,} steps", fontsize=10)
    return save(fig, path)


# --------------------------------------------------------------------------- both, for the suite


@dataclass
class ChaosStudy:
    """The chaos horizon over the reach and circle solutions and the divergence map of one start."""

    horizon: list[dict]
    bins: list[dict]
    divergence: DivergenceMap
    elapsed_s: float
    files: list[str] = field(default_factory=list)
    experiment: str = "chaos"

    def summary(self) -> dict:
        return {"solutions": len(self.horizon), "robust": sum(row["robust"] for row in self.horizon),
                "bins": self.bins, "divergence_map": self.divergence.summary(),
                "elapsed_s": round(self.elapsed_s, 2)}

    def to_json(self) -> dict:
        return {"experiment": self.experiment, "summary": self.summary(), "solutions": self.horizon,
                "files": self.files}


def run_chaos(arm: Arm, studies: list[SearchStudy], out: Path, *, map_trial=None, perturb: str = "x0") -> ChaosStudy:
    """The chaos horizon over ``studies`` (with robustness measured) and the divergence map from
    ``map_trial`` (default: the first trial of the first study, the reach protocol's start 0 and
    target 0), into ``out``: chaos-horizon.png/.csv, divergence-map.png/.csv, chaos.json."""
    t0 = time.perf_counter()
    rows = horizon_rows(studies)
    bins = horizon_bins(rows)
    trial = map_trial if map_trial is not None else studies[0].trials[0]
    m = divergence_map(arm, trial, perturb=perturb)
    study = ChaosStudy(rows, bins, m, 0.0)
    files = [horizon_figure(rows, bins, out / "chaos-horizon.png"), write_csv(out / "chaos-horizon.csv", rows),
             map_figure(m, out / "divergence-map.png"), write_csv(out / "divergence-map.csv", map_rows(m, trial))]
    study.elapsed_s = time.perf_counter() - t0
    write_study_json(study, out, files)
    return study
