"""Is the target → C0 map learnable in a way that generalises? (paper §4.1), judged as inverse models are.

Held-out (start, target) pairs are drawn as the reach protocol draws them: S random starts × G
random targets, every start with every target (uniform joint angles, then FK; a seed the atlas
never saw: the atlas only holds cell centres). Each method proposes C0
in an order; each proposal is rolled out from the actual start by the search's kernel (its DEP
bit-identical to the reference stepper, its FK within a few ulps of Pinocchio's), so a method is
scored by re-execution, never by its fit to the atlas: the fraction of pairs solved within a
budget of verification rollouts, and the rollouts spent. (``dep-arm reach --atlas`` also re-runs
the first success by the reference stepper; here that Python rollout would cost more than all
the rest, and it rejects a kernel claim only when an ee lies within ulps of ε.) Methods:

- ``nearest-k``: the atlas' ranked candidates of the nearest cells (:meth:`AtlasIndex.query`);
  budget k = 1 is "the nearest cell's C0", k = 1 … 64 "the k nearest cells' C0s";
- ``vote``: a learned model, a Parzen vote over the atlas: every C0 listed for the start cells
  and target cells around the pair scores the Gaussian weight of its cells' distance to the pair
  (σ = one cell), candidates ranked by score. It rewards C0 that reach a neighbourhood, not one
  point — the basins the paper asks about;
- ``random``: the grid's C0 in a random order (the null model, the same budget);
- ``search``: the paper's grid search (its search steps are its rollouts).
Intervals: the pairs are crossed — the pairs of one start share its start pose, those of one
target its target — so the 95 % intervals are a two-way bootstrap (:func:`crossed_bootstrap`:
starts and targets resampled independently, every pair of the drawn starts × drawn targets
taken); beside them a bootstrap over the starts alone
(:func:`dep_arm.experiments.clustered.clustered_bootstrap`) and Wilson's interval over pairs as
if independent, for comparison.

Within a pair, a candidate's verdict does not depend on which method proposed it, so each C0 is
rolled out once per pair and its verdict reused by the methods after the first that proposed it
(exact: a rollout's hit step depends only on its C0 and the pair).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from dep_arm.experiments.clustered import clustered_bootstrap
from dep_arm.experiments.intervals import wilson

if TYPE_CHECKING:
    from dep_arm.atlas.index import AtlasIndex
    from dep_arm.kinematics import Arm

BUDGETS = (1, 2, 4, 8, 16, 32, 64)
#: Proposals a method may make per pair (one kernel call of 64 SIMD lanes).
MAX_PROPOSALS = 64
#: The held-out pairs' seed (the reach study's is 0).
DEFAULT_SEED = 2022
#: Held-out starts (each meets every one of pairs / starts targets).
DEFAULT_STARTS = 40
#: Bootstrap resamples of the starts.
RESAMPLES = 2000
#: The vote's neighbourhood: start cells and target cells nearest the pair.
VOTE_STARTS, VOTE_TARGETS = 9, 25


def crossed_bootstrap(values: np.ndarray, resamples: int = RESAMPLES, seed: int = 0) -> tuple[float, float]:
    """The 95 % interval of the mean of ``values`` (starts × targets, every start with every
    target) by resampling the starts and the targets independently, with replacement, and taking
    every pair of the drawn starts × drawn targets (the pigeonhole bootstrap of crossed designs)."""
    values = np.asarray(values, dtype=float)
    S, G = values.shape
    rng = np.random.default_rng(seed)
    means = np.empty(resamples)
    for lo in range(0, resamples, 250):  # in blocks: resamples × S × G values at once would be large
        hi = min(resamples, lo + 250)
        rows = rng.integers(0, S, (hi - lo, S))
        cols = rng.integers(0, G, (hi - lo, G))
        means[lo:hi] = values[rows[:, :, None], cols[:, None, :]].mean(axis=(1, 2))
    low, high = np.percentile(means, [2.5, 97.5])
    return float(low), float(high)


def _grid_of(rows: list[dict], value: np.ndarray) -> np.ndarray:
    """Per-pair values as a (starts, targets) array, in the pairs' start and target indices."""
    s = np.array([r["start_index"] for r in rows])
    g = np.array([r["target_index"] for r in rows])
    su, si = np.unique(s, return_inverse=True)
    gu, gi = np.unique(g, return_inverse=True)
    out = np.full((len(su), len(gu)), np.nan)
    out[si, gi] = value
    if np.isnan(out).any():
        raise ValueError("the pairs are not every start with every target")
    return out


@dataclass
class GeneraliseStudy:
    """One row per (pair, method, atlas): the 1-based position of the first verified proposal
    (None: none of them), the proposals made; ``search`` rows also exist for the pairs searched."""

    rows: list = field(default_factory=list)
    meta: dict = field(default_factory=dict)
    files: list = field(default_factory=list)
    elapsed_s: float = 0.0
    experiment: str = "generalise"

    def summary(self) -> list[dict]:
        out = []
        keys = sorted({(r["method"], r["atlas"]) for r in self.rows}, key=str)
        for method, atlas in keys:
            mine = [r for r in self.rows if r["method"] == method and r["atlas"] == atlas]
            position = np.array([r["position"] if r["position"] is not None else np.inf for r in mine])
            made = np.array([r["proposals"] for r in mine], dtype=float)
            starts = np.array([r["start_index"] for r in mine])
            budgets = BUDGETS if method != "search" else (1, 16, 64, 256, 1024, 4096)
            for budget in budgets:
                solved_at = position <= budget
                spent = np.where(np.isfinite(position), np.minimum(position, budget), np.minimum(made, budget))
                ci = crossed_bootstrap(_grid_of(mine, solved_at), seed=budget)
                by_start = clustered_bootstrap(np.zeros(len(mine)), starts, lambda rows: float(solved_at[rows].mean()),
                                               resamples=RESAMPLES, seed=budget)["ci95"]
                low, high = wilson(int(solved_at.sum()), len(mine))
                out.append({"method": method, "atlas": atlas, "budget": budget, "pairs": len(mine),
                            "starts": int(np.unique(starts).size),
                            "targets": int(np.unique([r["target_index"] for r in mine]).size),
                            "solved": int(solved_at.sum()), "fraction": float(solved_at.mean()), "ci_low": ci[0],
                            "ci_high": ci[1], "start_ci_low": by_start[0], "start_ci_high": by_start[1],
                            "wilson_low": low, "wilson_high": high, "mean_rollouts": float(spent.mean())})
        return out

    def contrasts(self, budgets=(1, 8, 64)) -> list[dict]:
        """Paired differences of the fraction solved on the same pairs, with the two-way bootstrap
        interval of their mean: each method at each atlas against the next coarser one (so a finer
        atlas' gain is read step by step, not only end to end) and at its finest against its coarsest,
        the vote against the nearest cells and both against random C0, per atlas."""
        def solved(method, atlas, budget):
            mine = [r for r in self.rows if r["method"] == method and r["atlas"] == atlas]
            position = np.array([r["position"] if r["position"] is not None else np.inf for r in mine])
            return _grid_of(mine, position <= budget)

        atlases = sorted({r["atlas"] for r in self.rows if r["atlas"]}, key=float)
        pairs = []
        steps = list(zip(atlases, atlases[1:]))  # (finer, the next coarser)
        if len(atlases) > 2:
            steps.append((atlases[0], atlases[-1]))
        pairs += [((m, fine), (m, coarse)) for fine, coarse in steps for m in ("nearest-k", "vote")]
        for a in atlases:
            pairs += [(("vote", a), ("nearest-k", a)), (("vote", a), ("random", "")),
                      (("nearest-k", a), ("random", ""))]
        out = []
        for (m1, a1), (m2, a2) in pairs:
            for budget in budgets:
                diff = solved(m1, a1, budget).astype(float) - solved(m2, a2, budget)
                low, high = crossed_bootstrap(diff, seed=budget)
                out.append({"first": f"{m1} {a1}".strip(), "second": f"{m2} {a2}".strip(), "budget": budget,
                            "difference": float(diff.mean()), "ci_low": low, "ci_high": high})
        return out

    @property
    def successes(self) -> int:
        return sum(1 for r in self.rows if r["method"] == "nearest-k" and r["position"] is not None)

    @property
    def total(self) -> int:
        return sum(1 for r in self.rows if r["method"] == "nearest-k")

    def to_json(self) -> dict:
        return {"experiment": self.experiment, **self.meta, "summary": self.summary(), "contrasts": self.contrasts(),
                "files": self.files, "elapsed_s": self.elapsed_s}



def vote_ranking(index: AtlasIndex, start, target, tolerance: float, count: int = MAX_PROPOSALS) -> list[int]:
    """The learned model: grid positions (0-based) ranked by their Parzen vote (see the module)."""
    from dep_arm.atlas.index import _nearest

    e = index.tolerances.index(float(tolerance))
    rows_s, ds = _nearest(index.start_cells, index.cell_of(start), VOTE_STARTS)
    rows_t, dt = _nearest(index.target_cells, index.cell_of(target), VOTE_TARGETS)
    cand = np.asarray(index.candidates[rows_s[:, None], e, rows_t[None, :]]).astype(np.int64)  # (S, T, L)
    weight = np.exp(-0.5 * (ds[:, None] ** 2 + dt[None, :] ** 2))  # distances in cells: σ = one cell
    w = np.broadcast_to(weight[:, :, None], cand.shape)
    listed = cand > 0
    scores = np.bincount(cand[listed], weights=w[listed], minlength=1)
    ranked = np.argsort(-scores, kind="stable")
    return [int(c) - 1 for c in ranked[:count] if scores[c] > 0]


class PairVerdicts:
    """The verdicts of one pair's rollouts, each C0 rolled out at most once (see the module)."""

    def __init__(self, verify_many):
        self.verify_many = verify_many  # grid positions → (hit, simulated) as run_kernel(first_only=True)
        self.hit: dict[int, bool] = {}
        self.rollouts = 0

    def first_success(self, ranked: list[int]) -> int | None:
        """The 1-based position of the first of ``ranked`` whose rollout reaches, None if none does."""
        known = [self.hit.get(i) for i in ranked]
        stop = next((q for q, h in enumerate(known) if h), len(ranked))  # the first known success
        todo = [i for i, h in zip(ranked[:stop], known[:stop]) if h is None]
        if todo:
            hit, simulated = self.verify_many(todo)
            self.rollouts += int(simulated.sum())
            for i, h, s in zip(todo, hit, simulated):
                if s:
                    self.hit[i] = bool(h >= 0)
        for q, i in enumerate(ranked[:stop]):
            if self.hit.get(i):
                return q + 1
        return stop + 1 if stop < len(ranked) else None


def run_generalise(arm: Arm, atlases: dict, *, pairs: int = 1000, starts: int = DEFAULT_STARTS,
                   seed: int = DEFAULT_SEED, tolerance: float = 0.01, search_pairs: int | None = None,
                   progress=None) -> GeneraliseStudy:
    """Every method on held-out pairs for each atlas of ``atlases`` ({label: AtlasIndex}, made
    with the same parameters): ``starts`` random starts × ⌈pairs / starts⌉ random targets, as the
    reach protocol crosses them; the grid search on ``search_pairs`` of them (default all): the first
    ⌈search_pairs / starts⌉ targets of every start, so that its interval also spans the starts."""
    from dep_arm.atlas.identity import check_identity
    from dep_arm.checks import check_count
    from dep_arm.experiments import protocols
    from dep_arm.search.engines import run_kernel
    from dep_arm.params import DepParams
    from dep_arm.search.search import check_search, search
    from dep_arm.tasks import ReachTask

    t0 = time.perf_counter()
    pairs, starts = check_count("pairs", pairs), check_count("starts", starts)
    first = next(iter(atlases.values()))
    recorded = first.identity
    params = DepParams(**recorded["params"])
    steps = recorded["steps"]
    grid = first.grid()
    for label, index in atlases.items():
        check_identity(index.identity, arm, params, steps, grid, tolerance, label)
    starts = min(starts, pairs)
    protocol = protocols.reach_protocol(arm, seed, starts, math.ceil(pairs / starts))
    crossed = [(s, g) for s in range(len(protocol.starts)) for g in range(len(protocol.targets))]
    n_targets = len(protocol.targets)
    search_targets = n_targets if search_pairs is None else min(n_targets, math.ceil(search_pairs / starts))
    search_pairs = search_targets * len(protocol.starts)
    null_rng = np.random.default_rng([seed, 99])
    study = GeneraliseStudy(meta={"pairs": len(crossed), "starts": len(protocol.starts),
                                  "targets": len(protocol.targets), "seed": seed, "tolerance": tolerance,
                                  "steps": steps, "params": params.to_dict(), "grid": grid.describe(),
                                  "search_pairs": search_pairs, "resamples": RESAMPLES,
                                  "atlases": {k: {"resolution": v.resolution, "keep": v.meta["keep"],
                                                  "start_cells": len(v.start_cells)} for k, v in atlases.items()}})
    setups = {}
    for p, (s, g) in enumerate(crossed):
        start, target = protocol.starts[s], protocol.targets[g]
        task = ReachTask(target=target, tolerance=tolerance)
        if s not in setups:  # the start's IK once per start
            setups[s] = check_search(arm, task, start, params, steps=steps, grid=grid)
        q_start, x0 = setups[s].q_start, setups[s].x0

        def verify_many(indices):
            C0s = np.stack([grid.candidate(i) for i in indices])
            hit, _, simulated = run_kernel("simd", task, arm, params, C0s, x0, q_start, steps, first_only=True)
            return hit, simulated

        verdicts = PairVerdicts(verify_many)
        base = {"pair": p, "start_index": s, "target_index": g, "start_x": float(start[0]),
                "start_y": float(start[1]), "target_x": float(target[0]), "target_y": float(target[1])}

        def score(method, label, ranked):
            tq = time.perf_counter()
            position = verdicts.first_success(ranked)
            study.rows.append({**base, "method": method, "atlas": label, "position": position,
                               "proposals": len(ranked), "seconds": time.perf_counter() - tq})

        for label, index in atlases.items():
            score("nearest-k", label, [c.index for c in index.query(start, target, tolerance, MAX_PROPOSALS)])
            score("vote", label, vote_ranking(index, start, target, tolerance))
        score("random", "", [int(i) for i in null_rng.choice(len(grid), MAX_PROPOSALS, replace=False)])
        if g < search_targets:
            result = search(arm, task, start, params, steps=steps, grid=grid)
            study.rows.append({**base, "method": "search", "atlas": "", "position": result.search_steps,
                               "proposals": result.candidates_tried, "seconds": result.elapsed_s})
        if progress is not None and (p + 1) % 50 == 0:
            progress(f"generalise: {p + 1}/{len(crossed)} pairs ({time.perf_counter() - t0:.0f} s)")
    study.elapsed_s = time.perf_counter() - t0
    return study


def plot_generalise(study: GeneraliseStudy, path: Path) -> Path:
    """Success vs verification rollouts: each method's fraction of held-out pairs solved within a
    budget of rollouts (log scale), one colour per atlas resolution, one line style per method,
    with 95 % bands from the two-way bootstrap over starts and targets."""
    from dep_arm.experiments.plotting import figure, save

    fig = figure(11.0, 5.0)
    ax = fig.add_subplot()
    styles = {"nearest-k": "-", "vote": "--", "random": ":", "search": "-."}
    atlases = sorted({r["atlas"] for r in study.rows if r["atlas"]}, key=float)
    colours = {a: f"C{k}" for k, a in enumerate(atlases)}
    colours[""] = "0.35"
    keys = sorted({(r["method"], r["atlas"]) for r in study.rows}, key=str)
    for method, atlas in keys:
        mine = [r for r in study.rows if r["method"] == method and r["atlas"] == atlas]
        positions = np.array([r["position"] if r["position"] is not None else np.inf for r in mine], dtype=float)
        top = 4096 if method == "search" else MAX_PROPOSALS
        budget = np.unique(np.round(np.logspace(0, math.log10(top), 24)).astype(int))
        frac = np.array([(positions <= b).mean() for b in budget])
        band = np.array([crossed_bootstrap(_grid_of(mine, positions <= b), resamples=500, seed=int(b))
                         for b in budget])
        label = {"nearest-k": "atlas: k nearest cells' C0", "vote": "learned: Parzen vote over the atlas",
                 "random": "null: random grid C0", "search": "paper's grid search"}[method]
        label += f" ({atlas} m atlas)" if atlas else ""
        ax.step(budget, 100 * frac, where="post", linestyle=styles[method], color=colours[atlas],
                label=f"{label}, n = {len(mine)}")
        ax.fill_between(budget, 100 * band[:, 0], 100 * band[:, 1], step="post", color=colours[atlas], alpha=0.12)
    ax.set_xscale("log")
    ax.set_xlabel("verification rollouts per pair (budget)")
    ax.set_ylabel("held-out pairs solved [%]")
    ax.set_title(f"Reach from an unseen start to an unseen target, ε = {study.meta['tolerance']} m: "
                 f"{study.meta['starts']} starts × {study.meta['targets']} targets (seed {study.meta['seed']}), "
                 "95 % bands: starts and targets resampled", fontsize=9)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0))  # beside the curves, never over them
    return save(fig, path)


def write_generalise(study: GeneraliseStudy, out: Path) -> list[str]:
    """generalise.csv (a row per pair and method), generalise-summary.csv, generalise.png, generalise.json."""
    import csv
    import io

    from dep_arm._files import atomic_write
    from dep_arm.strict_json import strict_json

    files = []
    for name, rows in (("generalise.csv", study.rows), ("generalise-summary.csv", study.summary())):
        text = io.StringIO()
        writer = csv.DictWriter(text, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows({k: ("" if v is None else v) for k, v in row.items()} for row in rows)
        files.append(atomic_write(out / name, lambda tmp, t=text.getvalue(): tmp.write_text(t)))
    files.append(atomic_write(out / "generalise.png", lambda tmp: plot_generalise(study, tmp)))
    study.files = [f.name for f in files] + ["generalise.json"]
    body = strict_json(study.to_json(), indent=1)
    files.append(atomic_write(out / "generalise.json", lambda tmp: tmp.write_text(body + "\n")))
    return [str(f) for f in files]
