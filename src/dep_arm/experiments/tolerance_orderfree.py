"""Tolerance without grid order (``dep-arm experiment tolerance-orderfree``; paper Fig. 7: −75 %).

Search steps are the position of the first success in one fixed grid order, so "0.01 → 0.025 m cuts
the search steps by x %" mixes DEP with the order. Here every pair of the tolerance protocol (the
first 5 starts × 5 targets of the reach protocol, per seed) has every C0 of the grid run once
(:func:`dep_arm.experiments.grid_profile.candidate_bests`), which gives at every ε at once:

* n(ε): how many of the 4,096 C0 succeed (order-free);
* the search steps in grid order (the search's answer);
* E(ε) = (N + 1)/(n(ε) + 1): the expected search steps over uniformly random grid orders.

The change 0.01 → 0.025 m is reported under named estimands, each with a 95 % interval from the
clustered bootstrap (:mod:`.clustered`: starts resampled within seeds, each start with its 5 pairs):

* ``median_pair_change_expected``: the median over pairs of E(0.025)/E(0.01) − 1 (order-free);
* ``ratio_of_totals_expected``: ΣE(0.025)/ΣE(0.01) − 1 (order-free);
* ``median_pair_change_grid``: the median over pairs of steps(0.025)/steps(0.01) − 1 (grid order);
* ``ratio_of_totals_grid``: Σ steps(0.025)/Σ steps(0.01) − 1 (grid order);
* ``change_of_medians_grid``: median steps(0.025)/median steps(0.01) − 1 (what the paper's −75 % reads as).

Pairs that fail at either ε have no search steps; the grid-order estimands use the pairs that succeed
at both (the order-free E is defined whenever n > 0).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from dep_arm.experiments import protocols
from dep_arm.experiments.clustered import clustered_bootstrap
from dep_arm.experiments.grid_profile import candidate_bests
from dep_arm.experiments.study import Measurement
from dep_arm.experiments.tolerance import BASELINE, DEFAULT_TOLERANCES, RELAXED
from dep_arm.params import DEFAULT_STEPS, DepParams

if TYPE_CHECKING:
    from dep_arm.kinematics import Arm

DEFAULT_SEEDS = (0, 1, 2, 3)
#: The paper's change from 0.01 to 0.025 m.
PAPER_CHANGE = -0.75


@dataclass
class OrderFreeToleranceStudy(Measurement):
    rows: list
    estimands: dict
    elapsed_s: float
    info: dict = field(default_factory=dict)
    files: list = field(default_factory=list)
    experiment: str = "tolerance-orderfree"

    @property
    def total(self) -> int:
        return len({(r["seed"], r["start_index"], r["target_index"]) for r in self.rows})

    @property
    def successes(self) -> int:
        return sum(1 for r in self.rows if r["tolerance"] == BASELINE and r["successes"] > 0)

    def summary_lines(self) -> list[str]:
        return [f"{name}: {e['estimate']:+.3f} (95 % CI {e['ci95'][0]:+.3f} … {e['ci95'][1]:+.3f}); paper −0.75 "
                f"{'inside' if e['ci95'][0] <= PAPER_CHANGE <= e['ci95'][1] else 'outside'}"
                for name, e in self.estimands.items() if e["ci95"]]

    def to_json(self) -> dict:
        return {"experiment": self.experiment, "estimands": self.estimands, "rows": self.rows,
                "elapsed_s": self.elapsed_s, "files": self.files, **self.info}


def _pairs(rows, tol):
    return {(r["seed"], r["start_index"], r["target_index"]): r for r in rows if r["tolerance"] == tol}


def estimands(rows, low: float = BASELINE, high: float = RELAXED, *, resamples: int = 10_000, seed: int = 0) -> dict:
    """The named estimands of the module docstring, each with its clustered-bootstrap 95 % interval."""
    a, b = _pairs(rows, low), _pairs(rows, high)
    keys = sorted(set(a) & set(b))
    seeds = np.array([k[0] for k in keys])
    starts = np.array([f"{k[0]}-{k[1]}" for k in keys])
    E_low = np.array([np.nan if a[k]["expected_search_steps"] is None else a[k]["expected_search_steps"] for k in keys])
    E_high = np.array([np.nan if b[k]["expected_search_steps"] is None else b[k]["expected_search_steps"]
                       for k in keys])
    S_low = np.array([np.nan if a[k]["search_steps"] is None else a[k]["search_steps"] for k in keys], dtype=float)
    S_high = np.array([np.nan if b[k]["search_steps"] is None else b[k]["search_steps"] for k in keys], dtype=float)

    def both(x, y, idx):
        ok = idx[np.isfinite(x[idx]) & np.isfinite(y[idx])]
        return x[ok], y[ok]

    def median_change(x, y):
        return lambda idx: (lambda p, q: float(np.median(q / p - 1.0)) if p.size else np.nan)(*both(x, y, idx))

    def totals(x, y):
        return lambda idx: (lambda p, q: float(q.sum() / p.sum() - 1.0) if p.size else np.nan)(*both(x, y, idx))

    def medians(x, y):
        return lambda idx: (lambda p, q: float(np.median(q) / np.median(p) - 1.0) if p.size else np.nan)(
            *both(x, y, idx))

    stats = {"median_pair_change_expected": median_change(E_low, E_high),
             "ratio_of_totals_expected": totals(E_low, E_high),
             "median_pair_change_grid": median_change(S_low, S_high),
             "ratio_of_totals_grid": totals(S_low, S_high),
             "change_of_medians_grid": medians(S_low, S_high)}
    out = {}
    for name, statistic in stats.items():
        out[name] = clustered_bootstrap(seeds, starts, statistic, resamples=resamples, seed=seed)
        x, y = (E_low, E_high) if name.endswith("expected") else (S_low, S_high)
        out[name]["pairs"] = int(np.sum(np.isfinite(x) & np.isfinite(y)))
        ci = out[name]["ci95"]
        out[name]["paper_inside_ci95"] = bool(ci and ci[0] <= PAPER_CHANGE <= ci[1])
    return out


def run_tolerance_orderfree(arm: Arm | None = None, *, seeds=DEFAULT_SEEDS, n_starts: int = 5, n_targets: int = 5,
                            tolerances=DEFAULT_TOLERANCES, params: DepParams | None = None,
                            steps: int = DEFAULT_STEPS, engine: str = "simd", resamples: int = 10_000,
                            out: Path | str | None = None, progress=None) -> OrderFreeToleranceStudy:
    """Every pair × every ε, order-free and in grid order; the paired 0.01 → 0.025 m change (module docstring).
    Writes ``tolerance-orderfree.csv`` (one row per seed, pair and ε), ``tolerance-orderfree.json`` and
    ``tolerance-orderfree.png``."""
    from dep_arm.experiments.reach import default_arm
    from dep_arm.experiments.study import ensure_out, prepare_out, quiet, write_csv, write_study_json
    from dep_arm.tasks import ReachTask

    arm = arm or default_arm()
    params = params or DepParams()
    progress = progress or quiet
    out = prepare_out(out) if out is not None else None
    t0 = time.perf_counter()
    rows = []
    for seed in seeds:
        protocol = protocols.reach_protocol(arm, protocols.check_seed(seed), n_starts, n_targets)
        for i, j, start, target in protocol.pairs():
            profile = candidate_bests(arm, ReachTask(target=target, tolerance=BASELINE), start, params, steps=steps,
                                      engine=engine)
            for tol in tolerances:
                rows.append({"seed": seed, "start_index": i, "target_index": j, "tolerance": tol,
                             "successes": profile.successes(tol), "candidates": profile.candidates,
                             "search_steps": profile.first(tol), "expected_search_steps": profile.expected_first(tol),
                             "best_distance": float(profile.best.min())})
            progress(f"tolerance-orderfree seed {seed} pair {i}-{j}: " + ", ".join(
                f"{r['tolerance']:g}: {r['successes']}" for r in rows[-len(tolerances):]))
    study = OrderFreeToleranceStudy(rows, estimands(rows, resamples=resamples), time.perf_counter() - t0, info={
        "seeds": list(seeds), "tolerances": list(tolerances), "params": params.to_dict(), "steps": steps,
        "pairs": "the first n_starts × n_targets of dep_arm.experiments.protocols.reach_protocol per seed",
        "bootstrap": f"{resamples} resamples; starts resampled with replacement within each seed, each with its "
                     "targets' pairs (dep_arm.experiments.clustered)", "paper_change": PAPER_CHANGE})
    if out is not None:
        ensure_out(out)
        files = [write_csv(out / "tolerance-orderfree.csv", rows),
                 orderfree_figure(study, out / "tolerance-orderfree.png")]
        write_study_json(study, out, files)
    return study


def orderfree_figure(study: OrderFreeToleranceStudy, path: Path) -> Path:
    """(A) per pair, the C0 that succeed against ε (order-free); (B) the estimands with their intervals."""
    from dep_arm.experiments.plotting import figure, save

    fig = figure(13, 4.8)
    a, b = fig.subplots(1, 2, width_ratios=[1.3, 1])
    tols = study.info["tolerances"]
    keys = sorted({(r["seed"], r["start_index"], r["target_index"]) for r in study.rows})
    for k in keys:
        counts = [next(r["successes"] for r in study.rows if (r["seed"], r["start_index"], r["target_index"]) == k
                       and r["tolerance"] == t) for t in tols]
        a.plot(tols, np.maximum(counts, 0.5), "-", color="#6baed6", alpha=0.35, linewidth=0.8)
    med = [np.median([r["successes"] for r in study.rows if r["tolerance"] == t]) for t in tols]
    a.plot(tols, med, "-o", color="#08306b", label="median over pairs")
    a.set_xscale("log")
    a.set_yscale("log")
    a.set_xticks(tols, [f"{t:g}" for t in tols])
    a.minorticks_off()  # the log axis' own minor labels would overlap the ε ticks
    a.set_xlabel("tolerance ε [m]")
    a.set_ylabel("C0 of the 4,096 that reach the target (0 drawn at 0.5)")
    a.set_title(f"(A) order-free: successes per pair, {len(keys)} pairs, seeds {study.info['seeds']}", fontsize=10)
    a.legend(fontsize=8)
    names = list(study.estimands)
    for y, name in enumerate(names):
        e = study.estimands[name]
        if e["ci95"]:
            b.plot(e["ci95"], [y, y], "-", color="#2171b5", linewidth=3)
        b.plot([e["estimate"]], [y], "o", color="#08306b")
    b.axvline(PAPER_CHANGE, color="#d62728", linestyle="--", label="paper: −75 %")
    b.set_yticks(range(len(names)), [n.replace("_", " ") for n in names], fontsize=8)
    b.set_xlabel("change 0.01 → 0.025 m (clustered bootstrap 95 % interval)")
    b.set_title("(B) the change, by estimand", fontsize=10)
    b.legend(fontsize=8)
    fig.suptitle("Tolerance without grid order (cf. paper Fig. 7)", fontsize=11)
    return save(fig, path)
