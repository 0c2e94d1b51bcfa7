"""The circle protocol over motion floors F and tolerances ε, order-free (``dep-arm experiment circle-floors``).

Eq 12 reads the elbow angle from the triangle of DEP's last three outputs and is scale-free: a
rotation decaying towards 0 draws the same circle at 1e-100 as at 1, so under the paper's arithmetic
(F = 0) a DEP at rest can "trace" a circle. Here every trial of the circle protocol (5 starts × 5
radii per seed) is run over the whole grid at each floor F (a step with |x^{t+1} − x^t| or
|x^t − x^{t−1}| below F is degenerate and no window holding it succeeds), and read at each ε:

* ``solved``: some C0 of the grid succeeds (what the paper's 25/25 counts);
* ``successes``: how many of the 4,096 do (order-free);
* ``search_steps``: the first success in grid order (the search's answer; DESIGN.md §4);
* ``expected_search_steps``: (N + 1)/(n + 1), the first success's mean position over random orders.

ε = 0.01 m² is the paper's (an RMS radius error of 0.1 m on radii of 0.1–0.9 m); 1e-4 m² is an
RMS of 0.01 m, the reach task's tolerance.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from dep_arm.experiments import protocols
from dep_arm.experiments.grid_profile import candidate_bests
from dep_arm.experiments.study import Measurement
from dep_arm.params import DEFAULT_STEPS, DepParams

if TYPE_CHECKING:
    from dep_arm.kinematics import Arm

DEFAULT_FLOORS = (0.0, 1e-12, 1e-9, 1e-6, 1e-3)
DEFAULT_TOLERANCES = (0.01, 1e-4)
DEFAULT_SEEDS = (0, 3)


@dataclass
class CircleFloorStudy(Measurement):
    seeds: tuple
    floors: tuple
    tolerances: tuple
    rows: list
    elapsed_s: float
    info: dict = field(default_factory=dict)
    files: list = field(default_factory=list)
    experiment: str = "circle-floors"

    @property
    def total(self) -> int:
        return len({(r["seed"], r["trial"]) for r in self.rows})

    @property
    def successes(self) -> int:
        """Trials solved with DEP moving at the reported floor and the paper's ε."""
        floor = self.info.get("reported_floor")
        return sum(1 for r in self.rows if r["min_motion"] == floor and r["tolerance"] == self.tolerances[0]
                   and r["solved"])

    def summary_rows(self) -> list[dict]:
        """Per seed × F × ε: trials solved, and the median over the solved of search steps, successes
        (of the grid) and the random-order expectation."""
        out = []
        for seed in self.seeds:
            for floor in self.floors:
                for tol in self.tolerances:
                    rows = [r for r in self.rows if r["seed"] == seed and r["min_motion"] == floor
                            and r["tolerance"] == tol]
                    solved = [r for r in rows if r["solved"]]
                    def med(key):
                        return float(np.median([r[key] for r in solved])) if solved else None
                    out.append({"seed": seed, "min_motion": floor, "tolerance": tol, "trials": len(rows),
                                "solved": len(solved), "median_search_steps": med("search_steps"),
                                "median_successes": float(np.median([r["successes"] for r in rows])) if rows else None,
                                "median_expected_search_steps": med("expected_search_steps")})
        return out

    def summary_lines(self) -> list[str]:
        return [f"seed {r['seed']}, F = {r['min_motion']:g}, ε = {r['tolerance']:g} m²: {r['solved']}/{r['trials']} "
                f"solved, median search steps {r['median_search_steps']}" for r in self.summary_rows()]

    def to_json(self) -> dict:
        return {"experiment": self.experiment, "seeds": list(self.seeds), "floors": list(self.floors),
                "tolerances": list(self.tolerances), "summary": self.summary_rows(), "rows": self.rows,
                "elapsed_s": self.elapsed_s, "files": self.files, **self.info}


def run_circle_floors(arm: Arm | None = None, *, seeds=DEFAULT_SEEDS, floors=DEFAULT_FLOORS,
                      tolerances=DEFAULT_TOLERANCES, reported_floor: float | None = None,
                      params: DepParams | None = None, steps: int = DEFAULT_STEPS, n_starts: int = 5,
                      n_radii: int = 5, engine: str = "simd", out: Path | str | None = None,
                      progress=None) -> CircleFloorStudy:
    """Every circle trial of ``seeds`` × every floor F [DEP units/step] × every ε [m²] (module docstring).

    Writes ``circle-floors.csv`` (one row per seed, trial, F and ε), ``circle-floors.json`` (with the
    summary per seed × F × ε) and ``circle-floors.png`` into ``out``.
    """
    from dep_arm.drivers import MOTION_FLOOR
    from dep_arm.experiments.reach import default_arm
    from dep_arm.experiments.study import ensure_out, prepare_out, quiet, write_csv, write_study_json
    from dep_arm.search.search import make_circle_task

    arm = arm or default_arm()
    params = params or DepParams()
    progress = progress or quiet
    seeds = tuple(protocols.check_seed(s) for s in seeds)
    floors = tuple(sorted({float(f) for f in floors}))
    tolerances = tuple(float(t) for t in tolerances)
    reported = MOTION_FLOOR if reported_floor is None else float(reported_floor)
    out = prepare_out(out) if out is not None else None
    t0 = time.perf_counter()
    rows = []
    for seed in seeds:
        protocol = protocols.circle_protocol(arm, seed, n_starts, n_radii)
        for trial, (i, j, start, radius) in enumerate(protocol.pairs()):
            for floor in floors:
                task = make_circle_task(arm, protocol.q_starts[i], radius, None, tolerances[0], "miss", floor)
                profile = candidate_bests(arm, task, start, params, steps=steps, engine=engine)
                for tol in tolerances:
                    n = profile.successes(tol)
                    rows.append({"seed": seed, "trial": trial, "start_index": i, "radius_index": j, "radius": radius,
                                 "min_motion": floor, "tolerance": tol, "solved": n > 0, "successes": n,
                                 "candidates": profile.candidates, "search_steps": profile.first(tol),
                                 "expected_search_steps": profile.expected_first(tol),
                                 "best_mse": float(profile.best.min())})
            latest = rows[-len(floors) * len(tolerances):]
            progress(f"circle-floors seed {seed} trial {trial + 1}/{len(protocol)}: " + ", ".join(
                f"F={r['min_motion']:g} ε={r['tolerance']:g}: {r['successes']}" for r in latest))
    study = CircleFloorStudy(seeds, floors, tolerances, rows, time.perf_counter() - t0, info={
        "reported_floor": reported, "params": params.to_dict(), "steps": steps, "engine": engine,
        "protocol": "dep_arm.experiments.protocols.circle_protocol(arm, seed, 5, 5) per seed; ω = 2π/100",
        "estimands": {"solved": "some C0 of the 8^4 grid succeeds (the paper's count)",
                      "successes": "how many C0 of the grid succeed (order-free)",
                      "search_steps": "1-based position of the first success in grid order (the search's answer)",
                      "expected_search_steps": "(N + 1)/(n + 1): mean first-success position over random grid orders"}})
    if out is not None:
        ensure_out(out)
        files = [write_csv(out / "circle-floors.csv", rows), floors_figure(study, out / "circle-floors.png")]
        write_study_json(study, out, files)
    return study


def floors_figure(study: CircleFloorStudy, path: Path) -> Path:
    """Trials solved (and median successes among the 4,096 C0) against the motion floor F."""
    from dep_arm.experiments.plotting import figure, save

    fig = figure(11, 4.4)
    a, b = fig.subplots(1, 2)
    xs = np.arange(len(study.floors))
    labels = ["0 (paper)" if f == 0 else f"{f:g}" for f in study.floors]
    for seed, marker in zip(study.seeds, "os^v"):
        for tol, style in zip(study.tolerances, ("-", "--", ":")):
            rows = {r["min_motion"]: r for r in study.summary_rows() if r["seed"] == seed and r["tolerance"] == tol}
            a.plot(xs, [rows[f]["solved"] for f in study.floors], style, marker=marker,
                   label=f"seed {seed}, ε = {tol:g} m²")
            b.plot(xs, [max(rows[f]["median_successes"] or 0, 0.5) for f in study.floors], style, marker=marker)
    a.axvline(list(study.floors).index(study.info["reported_floor"]) if study.info["reported_floor"] in study.floors
              else 0, color="#999999", linewidth=0.8)
    for ax in (a, b):
        ax.set_xticks(xs, labels)
        ax.set_xlabel("motion floor F [DEP units/step]")
    a.set_ylabel("trials solved (of 25)")
    a.set_title("circle trials some C0 solves", fontsize=10)
    a.legend(fontsize=8)
    b.set_yscale("log")
    b.set_ylabel("median over trials of C0 that succeed (of 4,096)")
    b.set_title("how many of the grid succeed (order-free; 0 drawn at 0.5)", fontsize=10)
    fig.suptitle("Circle traced by a moving DEP: the protocol against the motion floor (grey: the reported floor)",
                 fontsize=11)
    return save(fig, path)
