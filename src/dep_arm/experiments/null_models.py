"""Null models for the reach results (``dep-arm experiment null-models``): is "DEP reaches 99/100" DEP?

The reach protocol (10 random starts × 10 random targets, ε = 0.01 m) and the coverage map of the
paper's arm (0.02 m cells, ε = 0.01 and 0.02 m) are run with the same budget, 4,096 candidates ×
20,000 steps, under DEP (eq 8) and the nulls of :mod:`dep_arm.rules`: i.i.d. uniform random poses
within the joint limits, DEP with C frozen at C0, and Table 1's Hebbian rule. Per rule: successes,
the median DEP step of the hit and the median search steps (first success in grid order; for the
random poses, candidate k is the k-th block of 20,000 poses), and the share of the reachable cells
covered. One kernel (:func:`dep_arm.engine.null_models.null_rollouts`) computes every rule's
numbers, DEP's included, so the comparison shares its code; its DEP rule is tested equal to the
search engine.

Cost cut: the reach trials stop a start's candidates once all its targets have a first success
(later candidates cannot change a first success); the coverage maps, which need every candidate's
whole rollout, are made from the first ``coverage_starts`` starts (the random poses' map does not
depend on the start: it is made once).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from dep_arm.experiments import protocols
from dep_arm.experiments.study import Measurement
from dep_arm.params import DEFAULT_STEPS, DepParams

if TYPE_CHECKING:
    from dep_arm.kinematics import Arm

DEFAULT_RULES = ("dep", "random", "frozen", "hebbian")
COVER_TOLERANCES = (0.01, 0.02)
REACH_CHUNK = 256
#: What each rule is, for the tables.
DESCRIPTIONS = {"dep": "DEP, eq 8 (the paper's rule)",
                "random": "i.i.d. uniform random poses within the joint limits",
                "frozen": "DEP without plasticity: C frozen at C0",
                "hebbian": "Hebbian rule of Table 1, ΔC = x^{t+1} ⊗ x^t / τ, same normalisation"}


@dataclass
class NullModelStudy(Measurement):
    seed: int
    rules: tuple
    rows: list  # one per rule × trial
    coverage: list  # one per rule × coverage start × ε
    elapsed_s: float
    info: dict = field(default_factory=dict)
    files: list = field(default_factory=list)
    experiment: str = "null-models"

    @property
    def successes(self) -> int:
        return sum(1 for r in self.rows if r["found"])

    def summary_rows(self) -> list[dict]:
        out = []
        for rule in self.rules:
            rows = [r for r in self.rows if r["rule"] == rule]
            found = [r for r in rows if r["found"]]
            entry = {"rule": rule, "description": DESCRIPTIONS[rule], "trials": len(rows), "successes": len(found),
                     "median_hit_step": float(np.median([r["hit_step"] for r in found])) if found else None,
                     "median_search_steps": float(np.median([r["search_steps"] for r in found])) if found else None}
            for tol in COVER_TOLERANCES:
                cov = [c["coverage"] for c in self.coverage if c["rule"] == rule and c["tolerance"] == tol]
                entry[f"coverage_{tol:g}"] = {"mean": float(np.mean(cov)), "min": float(min(cov)),
                                              "max": float(max(cov)), "starts": len(cov)} if cov else None
            out.append(entry)
        return out

    def summary_lines(self) -> list[str]:
        lines = []
        for r in self.summary_rows():
            cov = ", ".join(f"coverage at {t:g} m {100 * r[f'coverage_{t:g}']['mean']:.1f} %" for t in COVER_TOLERANCES
                            if r[f"coverage_{t:g}"])
            lines.append(f"{r['rule']}: {r['successes']}/{r['trials']}, median hit step {r['median_hit_step']}, "
                         f"median search steps {r['median_search_steps']}; {cov}")
        return lines

    def to_json(self) -> dict:
        return {"experiment": self.experiment, "seed": self.seed, "rules": list(self.rules),
                "summary": self.summary_rows(), "trials": self.rows, "coverage": self.coverage,
                "elapsed_s": self.elapsed_s, "files": self.files, **self.info}


def _cells(arm, resolution: float):
    """The coverage map's geometry as :func:`dep_arm.coverage.map.coverage_map` lays it out."""
    from dep_arm.coverage.map import _plane_axes

    r_min, r_max = arm.reach_range
    N = int(np.ceil(r_max / resolution))
    offsets = (np.arange(2 * N + 1) - N) * resolution
    radius = np.sqrt(offsets[:, None] ** 2 + offsets[None, :] ** 2)
    e_u, e_v = _plane_axes(arm.plane[1])
    return arm.base_axis[0], e_u, e_v, N, (radius >= r_min) & (radius <= r_max)


def run_null_models(arm: Arm | None = None, *, seed: int = 0, rules=DEFAULT_RULES, n_starts: int = 10,
                    n_targets: int = 10, tolerance: float = 0.01, coverage_starts: int = 2, resolution: float = 0.02,
                    params: DepParams | None = None, steps: int = DEFAULT_STEPS, out: Path | str | None = None,
                    progress=None) -> NullModelStudy:
    """The reach protocol and coverage maps under each rule (module docstring); writes ``null-models.csv``
    (one row per rule and trial), ``null-models-coverage.csv``, ``null-models.json`` and ``null-models.md``."""
    import numba

    from dep_arm.drivers import JointRange
    from dep_arm.engine.null_models import null_rollouts
    from dep_arm.experiments.reach import default_arm
    from dep_arm.experiments.study import ensure_out, prepare_out, quiet, write_csv, write_study_json
    from dep_arm.search.grid import Grid
    from dep_arm.search.search import start_pose

    arm = arm or default_arm()
    params = params or DepParams()
    progress = progress or quiet
    seed = protocols.check_seed(seed)
    out = prepare_out(out) if out is not None else None
    protocol = protocols.reach_protocol(arm, seed, n_starts, n_targets)
    grid = Grid(arm.n_joints)
    C0s = np.ascontiguousarray(grid.candidates(0, len(grid)))
    jr = JointRange.of(arm)
    origin, e_u, e_v, N, reachable = _cells(arm, resolution)
    workers = numba.get_num_threads()
    common = dict(origin=origin, e_u=e_u, e_v=e_v, resolution=resolution, half_cells=N, workers=workers, seed=seed)
    x0s = [(start_pose(arm, s) - jr.centre) / jr.half_range for s in protocol.starts]  # the reach driver's x0
    t0 = time.perf_counter()
    rows, coverage = [], []
    for rule in rules:
        for i, x0 in enumerate(x0s):
            cand = np.full(n_targets, -1)
            step = np.full(n_targets, -1)
            simulated = 0
            for lo in range(0, len(C0s), REACH_CHUNK):  # grid order; stop once every target has its first success
                c, s, _, _ = null_rollouts(rule, C0s[lo:lo + REACH_CHUNK], x0, params, steps, jr, arm.lower, arm.upper,
                                           arm.chain, protocol.targets, tolerance, cover_tols=(), first_index=lo,
                                           **common)
                new = (cand < 0) & (c >= 0)
                cand[new], step[new] = c[new] + lo, s[new]
                simulated = lo + len(C0s[lo:lo + REACH_CHUNK])
                if np.all(cand >= 0):
                    break
            for j in range(n_targets):
                rows.append({"rule": rule, "trial": i * n_targets + j, "start_index": i, "target_index": j,
                             "found": bool(cand[j] >= 0), "search_steps": int(cand[j]) + 1 if cand[j] >= 0 else None,
                             "hit_step": int(step[j]) if cand[j] >= 0 else None, "candidates_simulated": simulated})
            progress(f"null-models {rule} start {i}: {int(np.sum(cand >= 0))}/{n_targets} targets, "
                     f"{simulated} candidates ({time.perf_counter() - t0:.0f} s)")
        for i, x0 in enumerate(x0s[:1 if rule == "random" else coverage_starts]):
            _, _, cover, run = null_rollouts(rule, C0s, x0, params, steps, jr, arm.lower, arm.upper, arm.chain,
                                             np.zeros((0, 3)), tolerance, cover_tols=COVER_TOLERANCES, **common)
            for q, tol in enumerate(COVER_TOLERANCES):
                frac = float(np.count_nonzero(cover[q] & reachable) / np.count_nonzero(reachable))
                starts = range(coverage_starts) if rule == "random" else [i]  # the random map is every start's
                coverage += [{"rule": rule, "start_index": k, "tolerance": tol, "coverage": frac,
                              "cells_reachable": int(np.count_nonzero(reachable)),
                              "steps_simulated_fraction": float(run.sum() / (len(C0s) * steps))} for k in starts]
            progress(f"null-models {rule} coverage start {i}: "
                     + ", ".join(f"{c['tolerance']:g} m {100 * c['coverage']:.1f} %" for c in coverage[-2:])
                     + f" ({time.perf_counter() - t0:.0f} s)")
    study = NullModelStudy(seed, tuple(rules), rows, coverage, time.perf_counter() - t0, info={
        "params": params.to_dict(), "steps": steps, "candidates": len(C0s), "tolerance": tolerance,
        "resolution": resolution, "coverage_starts": coverage_starts, "descriptions": DESCRIPTIONS,
        "protocol": "dep_arm.experiments.protocols.reach_protocol(arm, seed, 10, 10); coverage from the first "
                    f"{coverage_starts} of its starts (the random poses: one map, start-independent)",
        "random_poses": "candidate k's pose at step t: dep_arm.rules.random_pose(seed, k, t, limits)"})
    if out is not None:
        ensure_out(out)
        files = [write_csv(out / "null-models.csv", rows), write_csv(out / "null-models-coverage.csv", coverage)]
        md = out / "null-models.md"
        md.write_text(null_table(study))
        write_study_json(study, out, [*files, md])
    return study


def null_table(study: NullModelStudy) -> str:
    """The one table: per rule, reach successes, median hit step, coverage at 0.01 and 0.02 m, median search steps."""
    lines = [f"| rule | reach, 10 × 10, ε = 0.01 m (seed {study.seed}) | median DEP step of the hit "
             "| coverage, ε = 0.01 m | coverage, ε = 0.02 m | median search steps |", "|---|---|---|---|---|---|"]
    for r in study.summary_rows():
        def cov(t):
            c = r[f"coverage_{t:g}"]
            return "–" if c is None else (f"{100 * c['mean']:.1f} %" if c["min"] == c["max"] else
                                          f"{100 * c['mean']:.1f} % ({100 * c['min']:.1f}–{100 * c['max']:.1f})")
        def fmt(v):
            return "–" if v is None else f"{v:g}"
        lines.append(f"| {r['description']} | {r['successes']}/{r['trials']} | {fmt(r['median_hit_step'])} | "
                     f"{cov(0.01)} | {cov(0.02)} | {fmt(r['median_search_steps'])} |")
    return "\n".join(lines) + "\n"
