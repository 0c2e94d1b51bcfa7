"""Parameter sensitivity: reach success and search steps over a grid of kappa × tau.

The paper gives neither kappa nor tau (DESIGN.md §1); this study measures how the reach
results depend on them, on a reduced reach protocol (the first ``n_starts`` × ``n_targets``
pairs of the reach study), every other parameter at its default.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from dep_arm.experiments import protocols
from dep_arm.experiments.plotting import figure, save, text_colour
from dep_arm.experiments.reach import DEFAULT_TOLERANCE, reach_specs
from dep_arm.experiments.study import Progress, SearchStudy, run_study, summary, to_stderr, write_outputs
from dep_arm.params import DEFAULT_STEPS, DepParams

if TYPE_CHECKING:
    from dep_arm.kinematics import Arm
    from dep_arm.search.grid import Grid

DEFAULT_KAPPAS = (1.5, 2.0, 3.0)
DEFAULT_TAUS = (1.0, 10.0, 50.0, 100.0)


@dataclass
class SensitivityStudy(SearchStudy):
    """A :class:`SearchStudy` over (kappa, tau, pair), kappa-major, one summary row per setting."""

    kappas: tuple[float, ...] = ()
    taus: tuple[float, ...] = ()

    def summary_rows(self) -> list[dict]:
        rows = []
        for kappa in self.kappas:
            for tau in self.taus:
                trials = [r for r, label in zip(self.trials, self.labels)
                          if label["kappa"] == kappa and label["tau"] == tau]
                s = summary(trials)
                rows.append({"kappa": kappa, "tau": tau, "trials": s["trials"], "successes": s["successes"],
                             "success_rate": s["successes"] / s["trials"] if s["trials"] else None,
                             "median_search_steps": s["median_search_steps"],
                             "q1_search_steps": s["q1_search_steps"], "q3_search_steps": s["q3_search_steps"],
                             "median_hit_step": s["median_hit_step"],
                             "mean_elapsed_s": float(np.mean([r.elapsed_s for r in trials])) if trials else None})
        return rows

    def to_json(self) -> dict:
        out = super().to_json()
        out["rows"] = self.summary_rows()
        return out


def run_sensitivity(
    arm: Arm | None = None,
    *,
    seed: int = 0,
    n_starts: int = 5,
    n_targets: int = 5,
    kappas=DEFAULT_KAPPAS,
    taus=DEFAULT_TAUS,
    tolerance: float = DEFAULT_TOLERANCE,
    params: DepParams | None = None,
    steps: int = DEFAULT_STEPS,
    grid: Grid | None = None,
    engine: str = "simd",
    out: Path | str | None = None,
    record: bool = True,
    progress: Progress | None = to_stderr,
) -> SensitivityStudy:
    """Reach trials at every (kappa, tau); ``params`` gives the other parameters (rho, h, c_reset).

    Args:
        out: folder for ``sensitivity.csv`` (one row per search), ``sensitivity-summary.csv``
            (one row per setting), ``sensitivity.json`` and the figure; None writes nothing.
    """
    kappas, taus = protocols.distinct_positive("kappas", kappas), protocols.distinct_positive("taus", taus)

    def plan(arm, seed, base):
        protocol = protocols.reach_protocol(arm, seed, n_starts, n_targets)
        specs = []
        for kappa in kappas:
            for tau in taus:
                setting = replace(base, kappa=kappa, tau=tau)
                for spec in reach_specs(arm, protocol, tolerance, prefix=f"sensitivity-k{kappa:g}-tau{tau:g}"):
                    specs.append(replace(spec, label=dict(spec.label, trial=len(specs), kappa=kappa, tau=tau),
                                         params=setting))
        return specs, {
            "protocol": {"starts": protocol.starts.tolist(), "targets": protocol.targets.tolist(),
                         "tolerance": tolerance, "steps": steps, "engine": engine, "kappas": list(kappas),
                         "taus": list(taus), "pairs": "the first n_starts × n_targets of the reach protocol"},
            "params": base.to_dict(),
        }

    def outputs(study, arm, out):
        write_outputs(study, out, [lambda: sensitivity_figure(study, out / "sensitivity.png")],
                      extra_tables=[("sensitivity-summary.csv", study.summary_rows())])

    return run_study("sensitivity", arm, plan, seed=seed, params=params, steps=steps, grid=grid, engine=engine,
                     out=out, record=record, progress=progress, study_type=SensitivityStudy, outputs=outputs,
                     kappas=kappas, taus=taus)


# --------------------------------------------------------------------------- figures


def sensitivity_figure(study: SensitivityStudy, path: Path) -> Path:
    """Success rate and median search steps over (kappa, tau)."""
    rows = study.summary_rows()
    kappas, taus = study.kappas, study.taus
    rate = np.array([[next(r["success_rate"] for r in rows if r["kappa"] == k and r["tau"] == t) for t in taus]
                     for k in kappas])
    median = np.array([[next((r["median_search_steps"] or np.nan) for r in rows if r["kappa"] == k and r["tau"] == t)
                        for t in taus] for k in kappas], dtype=float)
    fig = figure(11, 1.4 + 1.1 * len(kappas))
    a, b = fig.subplots(1, 2)
    for ax, values, title, cmap, fmt, unit in ((a, rate, "success rate", "Greens", "{:.0%}", "[share of trials]"),
                                               (b, median, "median search steps", "viridis", "{:.0f}", "[steps]")):
        image = ax.imshow(values, cmap=cmap, aspect="auto")
        for (i, j), v in np.ndenumerate(values):
            ax.text(j, i, "–" if np.isnan(v) else fmt.format(v), ha="center", va="center", fontsize=9,
                    color="black" if np.isnan(v) else text_colour(image, v))
        ax.set_xticks(range(len(taus)), [f"{t:g}" for t in taus])
        ax.set_yticks(range(len(kappas)), [f"{k:g}" for k in kappas])
        ax.set_xlabel("τ [steps]")
        ax.set_ylabel("κ")
        ax.set_title(title, fontsize=10)
        fig.colorbar(image, ax=ax, shrink=0.9, label=f"{title} {unit}")
    trials = rows[0]["trials"] if rows else 0
    fig.suptitle(f"Reach sensitivity to κ and τ: {trials} trials per setting, "
                 f"ε = {study.info['protocol']['tolerance']:g} m", fontsize=11)
    return save(fig, path)
