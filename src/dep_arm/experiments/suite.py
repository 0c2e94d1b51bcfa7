"""Every experiment of the paper into one folder (``dep-arm experiment all``), and a summary
table of the paper's numbers next to ours (``summary.md``, ``summary.json``)."""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from dep_arm.experiments.plotting import ARM, START, TARGET, figure, save
from dep_arm.experiments.study import Progress, prepare_out, quiet, to_stderr, write_json

if TYPE_CHECKING:
    from dep_arm.experiments.study import SearchStudy
    from dep_arm.kinematics import Arm
    from dep_arm.params import DepParams


@dataclass
class Suite:
    """The studies of one ``all`` run, in the order they ran; ``total`` and ``successes``
    add up theirs. Each study's JSON object is one of ``trials``."""

    seed: int
    studies: list
    elapsed_s: float
    files: list[str] = field(default_factory=list)
    experiment: str = "all"
    #: The chaos horizon and divergence map (:mod:`chaos`), None with ``robust=False``.
    chaos: object = None

    @property
    def total(self) -> int:
        return sum(s.total for s in self.studies)

    @property
    def successes(self) -> int:
        return sum(s.successes for s in self.studies)

    @property
    def all_found(self) -> bool:
        return all(s.all_found for s in self.studies)

    def summary(self) -> dict:
        """Per experiment: totals, and the numbers the paper reports."""
        out = {}
        for s in self.studies:
            entry = {"total": s.total, "successes": s.successes, "elapsed_s": round(s.elapsed_s, 2)}
            if hasattr(s, "trials") and s.experiment in ("reach", "circle", "sensitivity"):
                from dep_arm.experiments.study import summary

                entry.update(summary(s.trials))
                entry.update(s.robust_summary())
                if s.info.get("moving"):
                    entry["moving"] = {k: s.info["moving"][k] for k in ("min_motion", "found", "found_moving")}
            if s.experiment == "tolerance":
                entry["rows"] = s.summary_rows()
                entry["reduction_0.01_to_0.025"] = s.reduction()
            if s.experiment == "sensitivity":
                entry["rows"] = s.summary_rows()
            if s.experiment == "body":
                entry["rows"] = s.summary_rows()
                entry["contrast"] = s.contrast()
            if s.experiment == "attractors":
                entry["maps"] = [{"variant": m.variant, "C0": m.C0.tolist(), "counts": m.counts(),
                                  "attractors": m.attractors()} for m in s.maps]
            out[s.experiment] = entry
        if self.chaos is not None:
            out["chaos"] = self.chaos.summary()
        return out

    def to_json(self) -> dict:
        return {"experiment": self.experiment, "seed": self.seed, "total": self.total,
                "successes": self.successes, "trials": [s.to_json() for s in self.studies],
                "elapsed_s": self.elapsed_s, "summary": self.summary(), "files": self.files}


def run_all(
    arm: Arm | None = None,
    *,
    seed: int = 0,
    out: Path | str = "results",
    record: bool = True,
    engine: str = "simd",
    params: DepParams | None = None,
    sensitivity: bool = False,
    body: bool = False,
    robust: bool = True,
    min_motion: float | None = None,
    progress: Progress | None = to_stderr,
    sizes: dict | None = None,
) -> Suite:
    """Reach, circle, tolerance, attractors and limit cycles (and, with ``sensitivity``, the
    kappa × tau study; with ``body``, classic DEP through the body, :mod:`.body`) on their
    paper-sized protocols, all written into ``out``. ``params`` (default DepParams()) is every
    experiment's DEP; ``min_motion`` the circle's moving-DEP floor (default drivers.MOTION_FLOOR).

    The tolerance study's pairs at ε = 0.01 m are reach trials already run: they are reused.
    ``sizes`` overrides protocol sizes for a quick run (keys: reach, circle, tolerance,
    sensitivity: (starts, targets or radii); body: (seeds, seconds); steps [DEP steps]; grid (a Grid); resolution;
    map_steps; cycle_steps).
    """
    from dep_arm.experiments.attractors import DEFAULT_MAP_STEPS, DEFAULT_RESOLUTION, DEFAULT_WINDOW, run_attractors
    from dep_arm.experiments.circle import run_circle
    from dep_arm.experiments.limit_cycles import run_limit_cycles
    from dep_arm.experiments.protocols import check_seed
    from dep_arm.experiments.reach import default_arm, run_reach
    from dep_arm.experiments.sensitivity import run_sensitivity
    from dep_arm.experiments.tolerance import run_tolerance

    seed = check_seed(seed)
    out = prepare_out(out)
    arm = arm or default_arm()
    t0 = time.perf_counter()
    z = dict(sizes or {})
    common = dict(seed=seed, out=out, record=record, engine=engine, params=params, progress=progress)
    if "steps" in z:
        common["steps"] = z["steps"]
    if "grid" in z:
        common["grid"] = z["grid"]
    n, m = z.get("reach", (10, 10))
    studies = [run_reach(arm, n_starts=n, n_targets=m, robust=robust, **common)]
    n, m = z.get("circle", (5, 5))
    floor = {} if min_motion is None else {"min_motion": min_motion or None}
    studies.append(run_circle(arm, n_starts=n, n_radii=m, robust=robust, **floor, **common))
    n, m = z.get("tolerance", (5, 5))
    studies.append(run_tolerance(arm, n_starts=n, n_targets=m, reuse=studies[0].trials, **common))
    map_steps = z.get("map_steps", DEFAULT_MAP_STEPS)
    studies.append(run_attractors(seed=seed, out=out, params=params, progress=progress,
                                  resolution=z.get("resolution", DEFAULT_RESOLUTION), steps=map_steps,
                                  window=min(DEFAULT_WINDOW, map_steps // 2)))
    studies.append(run_limit_cycles(seed=seed, out=out, params=params, progress=progress,
                                    steps=z.get("cycle_steps", 2000)))
    if sensitivity:
        n, m = z.get("sensitivity", (5, 5))
        studies.append(run_sensitivity(arm, n_starts=n, n_targets=m, **common))
    if body:
        from dep_arm.experiments.body import DEFAULT_SECONDS, DEFAULT_SEEDS, run_body_experiment

        seeds, seconds = z.get("body", (DEFAULT_SEEDS, DEFAULT_SECONDS))
        studies.append(run_body_experiment(arm, seeds=seeds, seconds=seconds, out=out, record=record,
                                           progress=progress))
    by_name = {s.experiment: s for s in studies}
    chaos = None
    if robust:
        from dep_arm.experiments.chaos import run_chaos

        chaos = run_chaos(arm, [by_name["reach"], by_name["circle"]], out)
        (progress or quiet)(f"chaos: horizon over {len(chaos.horizon)} solutions, divergence map of "
                            f"{chaos.divergence.summary()['candidates']} C0 (median divergence step "
                            f"{chaos.divergence.median}), {chaos.elapsed_s:.1f} s")
    radii_figure = traceable_radii_figure(by_name["attractors"], by_name["circle"], arm,
                                                  out / "traceable-radii.png")
    by_name["attractors"].files.append(str(radii_figure))
    suite = Suite(seed, studies, time.perf_counter() - t0, chaos=chaos)
    summary_md = out / "summary.md"
    summary_md.write_text(summary_markdown(suite))
    written = [f for s in studies for f in s.files] + (chaos.files if chaos else [])
    written += [str(summary_md), str(out / "summary.json")]
    suite.files = list(dict.fromkeys(written))
    write_json(out / "summary.json", {k: v for k, v in suite.to_json().items() if k != "trials"})
    return suite


def _fmt(value, digits: int = 0) -> str:
    if value is None:
        return "–"
    return f"{value:.{digits}f}"


def _robust_cell(entry: dict) -> str:
    if entry.get("robust_successes") is None:
        return ""
    return (f"; robust (all {entry['robust_K']} perturbed rollouts succeed): "
            f"{entry['robust_successes']}/{entry['successes']}")


def _moving_cell(entry: dict) -> str:
    m = entry.get("moving")
    if not m:
        return ""
    return (f"; with DEP moving (every step of the scored turn ≥ {m['min_motion']:g} DEP units): the search finds "
            f"{m['found']}/{entry['total']}, and {m['found_moving']} of the paper-arithmetic solutions qualify")


def _modes(counts: dict) -> str:
    """Mode counts as "rest 3, oscillation 17", leaving out modes no run was in."""
    return ", ".join(f"{mode} {n}" for mode, n in counts.items() if n) or "–"


def _attractor_name(a: dict) -> str:
    return a["label"] if a["angle"] is None else f"{a['label']} {a['angle']:+.2f} rad"


def summary_markdown(suite: Suite) -> str:
    """The paper's numbers next to ours, as a Markdown table."""
    s = suite.summary()
    lines = [f"# Paper vs. this run (seed {suite.seed}, {suite.elapsed_s:.0f} s)", "",
             "| experiment | paper | here |", "|---|---|---|"]
    if "reach" in s:
        r = s["reach"]
        lines.append(f"| reach, ε = 0.01 m | 100/100; examples 1,541 and 179 search steps | "
                     f"{r['successes']}/{r['total']}; median {_fmt(r['median_search_steps'])} search steps "
                     f"(IQR {_fmt(r['q1_search_steps'])}–{_fmt(r['q3_search_steps'])}, max "
                     f"{_fmt(r['max_search_steps'])}), median hit at DEP step {_fmt(r['median_hit_step'])}"
                     f"{_robust_cell(r)} |")
    if "circle" in s:
        c = s["circle"]
        lines.append(f"| circle, ε = 0.01 m² | 25/25; examples 50 and 3,412 search steps | "
                     f"{c['successes']}/{c['total']}; median {_fmt(c['median_search_steps'])} search steps "
                     f"(range {_fmt(c['min_search_steps'])}–{_fmt(c['max_search_steps'])}){_robust_cell(c)}"
                     f"{_moving_cell(c)} |")
    if "tolerance" in s:
        t = s["tolerance"]
        cells = ", ".join(f"{row['tolerance']:g}: {_fmt(row['median_search_steps'])} "
                          f"({row['successes']}/{row['trials']})"
                          for row in t["rows"])
        reduction = t["reduction_0.01_to_0.025"]
        lines.append(f"| tolerance | fewer search steps as ε grows; 0.01 → 0.025 m: −75 % | median search steps "
                     f"(successes) per ε: {cells}; 0.01 → 0.025 m: "
                     f"{'–' if reduction is None else f'{-100 * reduction:+.0f} %'} |")
    if "attractors" in s:
        for m in s["attractors"]["maps"]:
            # Every kind above 0.1 % of the cells (a cut-off after six kinds once dropped +π/4 and zero),
            # and how much the rarer ones hold together.
            shown = [a for a in m["attractors"] if a["fraction"] >= 0.001]
            rest = [a for a in m["attractors"] if a["fraction"] < 0.001]
            kinds = ", ".join(f"{_attractor_name(a)} {100 * a['fraction']:.1f} %" for a in shown)
            if rest:
                kinds += f", and {len(rest)} rarer rotations ({100 * sum(a['fraction'] for a in rest):.1f} % together)"
            C0 = [[round(v, 3) for v in row] for row in m["C0"]]
            lines.append(f"| attractor map, {m['variant']}, C0 = {C0} | reset variant has basins, strict "
                         f"does not; same attractors | {kinds} |")
    if "limit-cycles" in s:
        lc = s["limit-cycles"]
        lines.append(f"| limit cycles | rotations, period-2, decay | {lc['successes']}/{lc['total']} kinds found |")
    if "chaos" in s:
        ch = s["chaos"]
        cells = ", ".join(f"{b['lo']}–{b['hi']}: {b['robust']}/{b['solutions']}" for b in ch["bins"] if b["solutions"])
        lines.append(f"| chaos horizon (reach + circle solutions) | – | robust / solutions by hit step [DEP steps]: "
                     f"{cells} |")
        m = ch["divergence_map"]
        lines.append(f"| divergence over the grid ({m['candidates']} C0, start {np.round(m['start'][:2], 3).tolist()} "
                     f"m, x0 by {m['perturbation']['delta']}) | – | median divergence step "
                     f"{'never' if m['median_divergence_step'] is None else m['median_divergence_step']} "
                     f"(never left the band: {m['never']}; of the {m['candidates'] - m['never']} that left: median "
                     f"{_fmt(m['median_divergence_step_of_those_that_left'])}, IQR "
                     f"{_fmt(m['q1_divergence_step'])}–{_fmt(m['q3_divergence_step'])}, min "
                     f"{_fmt(m['min_divergence_step'])}) |")
    if "sensitivity" in s:
        rows = s["sensitivity"]["rows"]
        cells = "; ".join(f"κ {row['kappa']:g} τ {row['tau']:g}: {row['successes']}/{row['trials']}, "
                          f"median {_fmt(row['median_search_steps'])}" for row in rows)
        lines.append(f"| sensitivity (reach, 25 pairs) | – | {cells} |")
    if "body" in s:
        cells = "; ".join(f"{row['rule']} {row['plane']} κ {row['kappa']:g}: {_modes(row['emerged'])}, push back in "
                          f"the unpushed twin's mode {row['recovered']}/{row['pushed']}" for row in s["body"]["rows"])
        rule = "; ".join(f"{row['rule']} κ {row['kappa']:g}: {_modes(row['short_circuit_body_start'])}"
                         for row in s["body"]["contrast"])
        lines.append(f"| a rule through a body (modes before the push) | – (the paper's DEP is open loop) | "
                     f"{cells}; the same rule without the body, from the body's start: {rule} |")
    return "\n".join(lines) + "\n"


# --------------------------------------------------------------------------- figures


def traceable_radii_figure(attractor_study, circle_study: SearchStudy, arm: Arm, path: Path) -> Path:
    """What DEP can trace: the radius eq 12 gives for a rotation of φ per step (θ2 = π − φ), the
    rotations DEP's limit cycles take (the attractor census, marker area ∝ basin share), and the
    radii of the circle protocol, solved or not."""
    q_start = np.zeros(arm.n_joints)
    theta2 = np.linspace(0.0, math.pi, 361)
    sweep = np.tile(q_start, (len(theta2), 1))
    sweep[:, 1] = theta2
    origin, axis = arm.base_axis
    d = arm.fk_many(sweep) - origin
    radius = np.linalg.norm(d - np.outer(d @ axis, axis), axis=1)
    phi = math.pi - theta2
    fig = figure(11, 5)
    ax = fig.subplots()
    ax.plot(phi, radius, color=ARM, linewidth=1.5, label="radius traced on a rotation of φ per step (θ2 = π − φ)")
    seen = {}
    for m in attractor_study.maps:
        for a in m.attractors():
            if a["label"] == "rotation":
                key = round(abs(a["angle"]), 2)
                seen[key] = max(seen.get(key, 0.0), a["fraction"])
            elif a["label"] == "period-2":
                seen[round(math.pi, 2)] = max(seen.get(round(math.pi, 2), 0.0), a["fraction"])
    major = {a: f for a, f in seen.items() if f >= 0.01}  # basins of at least 1 % of a map's cells
    rare = [a for a, f in seen.items() if f < 0.01]
    rare_r = np.interp(rare, phi[::-1], radius[::-1]) if rare else []
    ax.scatter(rare, rare_r, s=8, color="#999999", zorder=2, label=f"rarer rotations ({len(rare)}, < 1 % each)")
    for k, (angle, share) in enumerate(sorted(major.items())):
        r = float(np.interp(angle, phi[::-1], radius[::-1]))
        ax.axhspan(r - 0.1, r + 0.1, color="#1f77b4", alpha=0.08)
        ax.scatter([angle], [r], s=40 + 600 * share, color="#1f77b4", zorder=3,
                   label="limit cycles with a basin ≥ 1 % (area: largest basin share)" if k == 0 else None)
        ax.annotate(f"φ = {angle:.2f} rad → r = {r:.2f} m", (angle, r), textcoords="offset points", xytext=(8, -14),
                    fontsize=8)
    for found, x, label in ((True, -0.05, "circle trial solved"), (False, -0.11, "circle trial not solved")):
        radii = [r.task.radius for r in circle_study.trials if r.found == found]
        ax.plot([x] * len(radii), radii, "<", color=START if found else TARGET, markersize=7, linestyle="none",
                label=f"{label} ({len(radii)})")
    ax.set_xlim(-0.18, math.pi + 0.1)
    ax.set_xlabel("rotation of x per DEP step φ [rad]")
    ax.set_ylabel("radius about the first joint [m]")
    ax.set_title("What DEP can trace: eq 12 on DEP's limit cycles; the shaded bands are ±0.1 m "
                 "(RMS of ε = 0.01 m²)", fontsize=10)
    ax.legend(loc="upper left", fontsize=8)
    return save(fig, path)
