"""Search steps against the reach tolerance ε (paper §3.2, Fig. 7).

Paper: a stricter ε needs more search steps, with more variance; 0.01 → 0.025 m cuts the
search steps by about 75 %. Here the same start/target pairs (the first ``n_starts`` ×
``n_targets`` of the reach protocol, so they are also reach trials) are searched at every ε.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING


import numpy as np

from dep_arm.experiments import protocols
from dep_arm.experiments.plotting import figure, save
from dep_arm.experiments.reach import reach_specs
from dep_arm.experiments.study import Progress, SearchStudy, run_study, summary, to_stderr, write_outputs
from dep_arm.paper import TOLERANCE
from dep_arm.params import DEFAULT_STEPS, DepParams

if TYPE_CHECKING:
    from dep_arm.kinematics import Arm
    from dep_arm.search.grid import Grid

DEFAULT_TOLERANCES = (0.005, 0.01, 0.015, 0.02, 0.025, 0.05)
#: The paper's comparison: from this ε …
BASELINE = TOLERANCE
#: … to this one.
RELAXED = 0.025


@dataclass
class ToleranceStudy(SearchStudy):
    """A :class:`SearchStudy` over (ε, pair), ε-major, with one summary row per ε.

    Attributes:
        tolerances: the ε values [m], ascending.
    """

    tolerances: tuple[float, ...] = ()

    def summary_rows(self) -> list[dict]:
        """Per ε: trials, successes, median and quartiles of the search steps of the successes,
        and the median's change relative to ε = BASELINE (when it was measured)."""
        rows = []
        for tol in self.tolerances:
            trials = [r for r, label in zip(self.trials, self.labels) if label["tolerance"] == tol]
            s = summary(trials)
            rows.append({"tolerance": tol, "trials": s["trials"], "successes": s["successes"],
                         "median_search_steps": s["median_search_steps"],
                         "q1_search_steps": s["q1_search_steps"], "q3_search_steps": s["q3_search_steps"],
                         "min_search_steps": s["min_search_steps"], "max_search_steps": s["max_search_steps"],
                         "mean_search_steps": s["mean_search_steps"], "median_hit_step": s["median_hit_step"]})
        base = next((r["median_search_steps"] for r in rows if r["tolerance"] == BASELINE), None)
        for row in rows:
            m = row["median_search_steps"]
            row["median_change_vs_0.01"] = None if (base is None or m is None) else m / base - 1.0
        return rows

    def reduction(self, low: float = BASELINE, high: float = RELAXED) -> float | None:
        """1 − median(high)/median(low): the paper's "cut by ~75 %" (0.75) from 0.01 to 0.025 m."""
        medians = {r["tolerance"]: r["median_search_steps"] for r in self.summary_rows()}
        if medians.get(low) is None or medians.get(high) is None:
            return None
        return 1.0 - medians[high] / medians[low]

    def to_json(self) -> dict:
        out = super().to_json()
        rows = self.summary_rows()
        out["rows"] = rows
        out["reduction_0.01_to_0.025"] = self.reduction()
        return out


def check_tolerances(tolerances) -> tuple[float, ...]:
    return protocols.distinct_positive("tolerances", tolerances)


def run_tolerance(
    arm: Arm | None = None,
    *,
    seed: int = 0,
    n_starts: int = 5,
    n_targets: int = 5,
    tolerances=DEFAULT_TOLERANCES,
    params: DepParams | None = None,
    steps: int = DEFAULT_STEPS,
    grid: Grid | None = None,
    engine: str = "simd",
    out: Path | str | None = None,
    record: bool = True,
    progress: Progress | None = to_stderr,
    reuse=(),
) -> ToleranceStudy:
    """Search the same ``n_starts`` × ``n_targets`` reach pairs at every ε of ``tolerances``.

    Args:
        tolerances: ε values [m] (at least the paper's range 0.005 … 0.05).
        reuse: earlier searches (e.g. the reach study's) to take instead of repeating them.
        out: folder for ``tolerance.csv`` (one row per search), ``tolerance-summary.csv`` (one
            row per ε), ``tolerance.json`` and the figure; None writes nothing.
    """
    tolerances = check_tolerances(tolerances)

    def plan(arm, seed, params):
        protocol = protocols.reach_protocol(arm, seed, n_starts, n_targets)
        specs = []
        for tol in tolerances:
            for spec in reach_specs(arm, protocol, tol, prefix=f"tolerance-{tol:g}"):
                spec.label["trial"] = len(specs)
                specs.append(spec)
        return specs, {
            "protocol": {"starts": protocol.starts.tolist(), "targets": protocol.targets.tolist(),
                         "tolerances": list(tolerances), "steps": steps, "engine": engine,
                         "pairs": "the first n_starts × n_targets of the reach protocol, the same for every ε"},
            "params": params.to_dict(),
            "paper": {"reduction_0.01_to_0.025": 0.75},
        }

    def outputs(study, arm, out):
        write_outputs(study, out, [lambda: tolerance_figure(study, out / "fig7-tolerance.png")],
                      extra_tables=[("tolerance-summary.csv", study.summary_rows())])

    return run_study("tolerance", arm, plan, seed=seed, params=params, steps=steps, grid=grid, engine=engine,
                     out=out, record=record, progress=progress, study_type=ToleranceStudy, reuse=reuse,
                     outputs=outputs, tolerances=tolerances)


def paired_change(studies, low: float = BASELINE, high: float = RELAXED, resamples: int = 10_000,
                  seed: int = 0) -> dict:
    """The change of search steps from ε = ``low`` to ``high`` on the pairs that succeed at both.

    Comparing medians over the successes of each ε (:meth:`ToleranceStudy.reduction`) mixes
    different pairs when the successes differ between the two ε. Here each start/target pair that
    succeeds at both gives its own change, steps(high)/steps(low) − 1, pooled over ``studies``
    (e.g. seeds 0-3); reported as the median and the mean of the per-pair changes, each with a
    percentile bootstrap 95 % interval (pairs resampled with replacement, ``resamples`` times).
    """
    import numpy as np

    changes = []
    for study in studies:
        by_pair: dict = {}
        for result, label in zip(study.trials, study.labels):
            by_pair.setdefault((label["start_index"], label["target_index"]), {})[label["tolerance"]] = result
        for results in by_pair.values():
            a, b = results.get(low), results.get(high)
            if a is not None and b is not None and a.found and b.found:
                changes.append(b.search_steps / a.search_steps - 1.0)
    changes = np.array(changes, dtype=float)
    out = {"low": low, "high": high, "studies": len(studies), "pairs": int(changes.size),
           "median_change": None, "median_ci95": None, "mean_change": None, "mean_ci95": None}
    if changes.size:
        boot = changes[np.random.default_rng(seed).integers(0, changes.size, (resamples, changes.size))]
        out.update(median_change=float(np.median(changes)), mean_change=float(changes.mean()),
                   median_ci95=[float(v) for v in np.percentile(np.median(boot, axis=1), [2.5, 97.5])],
                   mean_ci95=[float(v) for v in np.percentile(boot.mean(axis=1), [2.5, 97.5])])
    return out


# --------------------------------------------------------------------------- figures


def tolerance_figure(study: ToleranceStudy, path: Path) -> Path:
    """Fig. 7: search steps against ε — box plots of the successes, medians joined, and the
    number of successes per ε."""
    rows = study.summary_rows()
    fig = figure(11, 4.6)
    a, b = fig.subplots(1, 2, width_ratios=[2.2, 1])
    data, positions = [], []
    for tol in study.tolerances:
        steps = [r.search_steps for r, label in zip(study.trials, study.labels)
                 if label["tolerance"] == tol and r.found]
        data.append(steps if steps else [np.nan])
        positions.append(tol)
    width = 0.35 * min(np.diff(positions)) if len(positions) > 1 else 0.005
    a.boxplot(data, positions=positions, widths=width, showfliers=True, manage_ticks=False,
              medianprops={"color": "#08306b"}, flierprops={"markersize": 3})
    medians = [row["median_search_steps"] for row in rows]
    a.plot(positions, [np.nan if m is None else m for m in medians], "-o", color="#2171b5", markersize=4,
           label="median")
    reduction = study.reduction()
    if reduction is not None:
        a.text(0.98, 0.95, f"median 0.01 → 0.025 m: {-100 * reduction:+.0f} % (paper: −75 %)",
               transform=a.transAxes, ha="right", va="top", fontsize=9)
    a.set_xticks(positions, [f"{t:g}" for t in positions])
    a.set_xlim(0, max(positions) * 1.06)
    a.set_xlabel("tolerance ε [m]")
    a.set_ylabel("search steps")
    a.legend(loc="center right", fontsize=8)
    pairs = rows[0]["trials"]
    a.set_title(f"search steps vs ε over the same {pairs} start/target pairs", fontsize=10)
    b.bar(range(len(rows)), [row["successes"] for row in rows], color="#6baed6")
    b.set_xticks(range(len(rows)), [f"{row['tolerance']:g}" for row in rows])
    b.axhline(pairs, color="#555555", linestyle=":", linewidth=1)
    b.set_ylim(0, pairs * 1.12)
    b.set_xlabel("tolerance ε [m]")
    b.set_ylabel("trials that found a C0")
    b.set_title("successes", fontsize=10)
    fig.suptitle("Search steps vs reach tolerance (cf. paper Fig. 7)", fontsize=11)
    return save(fig, path)
