"""Robustness radius and Lyapunov exponent of every solution (``dep-arm experiment robustness-radius``).

"Robust" at one δ = 1e-9 says little about how robust. For each reach and circle solution of a
results folder (``reach.json``, ``circle.json``: the paper's protocols as ``experiment all`` wrote
them), this measures

* the **robustness radius** (:func:`dep_arm.robustness.robustness_radius`): the largest δ of the
  ladder 1e-12 … 1e-2 up to which ≥ 90 % of K = 16 rollouts with x0 moved by a relative δ still
  succeed;
* the **finite-time largest Lyapunov exponent** λ of the DEP map along the solution's own rollout up
  to its hit (:func:`dep_arm.lyapunov.dep_exponent`, the first 50 steps letting the tangent vector
  align), and λ·hit, the log of how much a small difference of x0 has grown by the hit: a
  perturbation δ stays below the divergence band b = 1e-3 up to the hit while δ e^{λ·hit} < b,
  so ln(b) − λ·hit is what the measured radius can be compared with.
"""

from __future__ import annotations

import json
import math
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from dep_arm.experiments.study import Measurement

if TYPE_CHECKING:
    from dep_arm.kinematics import Arm

TRANSIENT = 50


@dataclass
class RadiusStudy(Measurement):
    rows: list
    elapsed_s: float
    info: dict = field(default_factory=dict)
    files: list = field(default_factory=list)
    experiment: str = "robustness-radius"

    @property
    def successes(self) -> int:
        return sum(1 for r in self.rows if r["radius"] is not None)

    def summary(self) -> dict:
        out = {}
        for task in ("reach", "circle"):
            rows = [r for r in self.rows if r["task"] == task]
            radii = [r["radius"] for r in rows]
            lam = [r["lyapunov"] for r in rows if r["lyapunov"] is not None and math.isfinite(r["lyapunov"])]
            out[task] = {"solutions": len(rows),
                         "radius_counts": {f"{d:g}": sum(1 for x in radii if x == d)
                                           for d in sorted({x for x in radii if x is not None})},
                         "no_radius": sum(1 for x in radii if x is None),
                         "median_radius": _median_radius(radii),
                         "median_lyapunov": float(np.median(lam)) if lam else None,
                         "positive_lyapunov": sum(1 for v in lam if v > 0)}
        return out

    def summary_lines(self) -> list[str]:
        return [f"{task}: {s['solutions']} solutions, radius counts {s['radius_counts']}, none {s['no_radius']}, "
                f"median λ {s['median_lyapunov']}" for task, s in self.summary().items()]

    def to_json(self) -> dict:
        return {"experiment": self.experiment, "summary": self.summary(), "rows": self.rows,
                "elapsed_s": self.elapsed_s, "files": self.files, **self.info}


def _median_radius(radii) -> float | None:
    """Lower median over the solutions, None (no radius) counting as smaller than every δ."""
    if not radii:
        return None
    ordered = sorted(radii, key=lambda v: -math.inf if v is None else v)
    return ordered[(len(ordered) - 1) // 2]


def _task(arm, trial: dict):
    from dep_arm.search.search import make_circle_task
    from dep_arm.tasks import ReachTask

    if trial["task"] == "reach":
        return ReachTask(target=trial["target"], tolerance=trial["tolerance"])
    return make_circle_task(arm, np.array(trial["joint_angles_start"]), trial["radius"], trial["omega"],
                            trial["tolerance"], trial["degenerate"], trial.get("min_motion") or 0.0)


def run_robustness_radius(arm: Arm | None = None, *, results: Path | str = "docs/results", K: int = 16,
                          out: Path | str | None = None, progress=None) -> RadiusStudy:
    """Every found trial of ``results``/reach.json and circle.json (module docstring); writes
    ``robustness-radius.csv`` and ``robustness-radius.json``."""
    from dep_arm.experiments.reach import default_arm
    from dep_arm.experiments.study import ensure_out, prepare_out, quiet, write_csv, write_study_json
    from dep_arm.lyapunov import dep_exponent
    from dep_arm.params import DepParams
    from dep_arm.robustness import DELTA_LADDER, DIVERGENCE_BAND, RADIUS_SHARE, robustness_radius

    arm = arm or default_arm()
    progress = progress or quiet
    out = prepare_out(out) if out is not None else None
    t0 = time.perf_counter()
    rows = []
    for name in ("reach", "circle"):
        study = json.loads((Path(results) / f"{name}.json").read_text())
        for k, trial in enumerate(study["trials"]):
            if not trial["found"]:
                continue
            params = DepParams(**trial["params"])
            C0, x0 = np.array(trial["C0"]), np.array(trial["initial_state"]["x"])
            task = _task(arm, trial)
            r = robustness_radius(arm, task, params, C0, x0, q_start=np.array(trial["joint_angles_start"]), K=K,
                                  steps=trial["rollout_steps"])
            hit = trial["hit_step"]
            lam = dep_exponent(x0, C0, params, hit, transient=min(TRANSIENT, hit // 2)) if hit >= 2 else None
            rows.append({"task": name, "trial": k, "search_steps": trial["search_steps"], "hit_step": hit,
                         "radius": r["radius"], "ladder_k": " ".join(str(s["k"]) for s in r["ladder"]),
                         "lyapunov": lam, "log_growth_to_hit": None if lam is None else lam * hit,
                         "predicted_log10_radius": None if lam is None else
                         (math.log(DIVERGENCE_BAND) - lam * hit) / math.log(10)})
            progress(f"robustness-radius {name} trial {k}: hit {hit}, radius {r['radius']}, "
                     f"k per δ {rows[-1]['ladder_k']}, λ {lam if lam is None else round(lam, 4)}")
    study = RadiusStudy(rows, time.perf_counter() - t0, info={
        "results": str(results), "K": K, "share": RADIUS_SHARE, "deltas": list(DELTA_LADDER),
        "perturbation": "x0 moved by a relative δ in K seeded directions (dep_arm.robustness, 'x0')",
        "lyapunov": f"dep_arm.lyapunov.dep_exponent along the rollout to the hit, first {TRANSIENT} steps "
                    "(at most half the rollout) aligning the tangent vector; nats per DEP step",
        "ladder_k": "successes of K at each δ of the ladder, ascending"})
    if out is not None:
        ensure_out(out)
        write_study_json(study, out, [write_csv(out / "robustness-radius.csv", rows)])
    return study
