"""Circle (paper §3.2, Fig. 6): 5 random starts × 5 random radii; paper: 25/25."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from typing import TYPE_CHECKING

from dep_arm.experiments import protocols
from dep_arm.experiments.plotting import (
    START, TARGET, dep_axes, figure, project, save, search_progress, steps_matrix, steps_text, time_colorbar,
    time_path, workspace,
)
from dep_arm.experiments.study import (Progress, SearchStudy, TrialSpec, point_columns, run_study, to_stderr,
                                       write_outputs)
from dep_arm import paper
from dep_arm.params import DEFAULT_STEPS, DepParams

if TYPE_CHECKING:
    from dep_arm.kinematics import Arm
    from dep_arm.search.grid import Grid

#: ε on the mean squared radius error over one rotation [m²] (paper: 0.01).
DEFAULT_TOLERANCE = paper.TOLERANCE
#: Joint 1 speed [rad/step]; the paper does not give it (DESIGN.md §2).
DEFAULT_OMEGA = paper.OMEGA


def circle_specs(arm: Arm, protocol: protocols.CircleProtocol, omega: float, tolerance: float,
                 degenerate: str = "miss") -> list[TrialSpec]:
    """One circle trial per (start, radius) of ``protocol``, start-major."""
    from dep_arm.search.search import make_circle_task

    width = len(str(max(len(protocol.starts), len(protocol.radii)) - 1))
    specs = []
    for i, j, start, radius in protocol.pairs():
        task = make_circle_task(arm, protocol.q_starts[i], radius, omega, tolerance, degenerate)
        label = {"trial": len(specs), "start_index": i, "radius_index": j, "radius": radius,
                 "omega": omega, "tolerance": tolerance, "degenerate": degenerate, **point_columns("start", start)}
        specs.append(TrialSpec(f"circle-s{i:0{width}d}-r{j:0{width}d}", task, start, label))
    return specs


def elbow_analysis(r) -> dict:
    """How a circle solution traced its circle, over the last rotation before the hit.

    ``elbow_held_fraction``: share of those steps at which eq 12's triangle was degenerate under
    the "hold" rule (b or c below DEGENERATE_SPEED), so that rule holds θ2 (DESIGN.md §2); 1.0
    means DEP had decayed to a fixed point and the circle comes from a frozen elbow, not from a
    DEP limit cycle (under the default "miss" rule such a window cannot succeed, so it is 0 or
    near it there). ``dep_amplitude_at_hit``: max |x_i| at the hit (0 after a decay).
    """
    from dep_arm.drivers import DEGENERATE_SPEED
    from dep_arm.numerics.fixed_order import row_norms

    x = r.rollout.x
    T = r.task.rotation_steps
    speed = row_norms(np.diff(x, axis=0)) if len(x) > 1 else np.zeros(0)  # speed[t-1] = |x^{t+1} − x^t|
    held = (speed[1:] < DEGENERATE_SPEED) | (speed[:-1] < DEGENERATE_SPEED)
    window = held[-T:] if len(held) else held
    return {"elbow_held_fraction": float(window.mean()) if window.size else 0.0,
            "dep_amplitude_at_hit": float(np.abs(x[-1]).max())}


def run_circle(
    arm: Arm | None = None,
    *,
    seed: int = 0,
    n_starts: int = 5,
    n_radii: int = 5,
    omega: float = DEFAULT_OMEGA,
    tolerance: float = DEFAULT_TOLERANCE,
    degenerate: str = "miss",
    params: DepParams | None = None,
    steps: int = DEFAULT_STEPS,
    grid: Grid | None = None,
    engine: str = "simd",
    out: Path | str | None = None,
    record: bool = True,
    robust: bool = True,
    progress: Progress | None = to_stderr,
) -> SearchStudy:
    """The circle study: every start × every radius of :func:`protocols.circle_protocol`.

    Args:
        omega: joint 1 speed ω [rad/step].
        tolerance: ε on the mean squared radius error over one rotation [m²].
        degenerate: eq 12's degenerate steps: "miss" (the paper's arithmetic) or "hold".
        out: folder for ``circle.csv``, ``circle.json``, the figures and (with ``record``)
            one recording per trial under ``recordings/``; None writes nothing.
        robust: also measure each solution's robustness (:func:`study.add_robustness`).
    """
    def plan(arm, seed, params):
        protocol = protocols.circle_protocol(arm, seed, n_starts, n_radii)
        return circle_specs(arm, protocol, omega, tolerance, degenerate), {
            "protocol": {"starts": protocol.starts.tolist(), "radii": protocol.radii.tolist(),
                         "radius_range": list(protocol.radius_range), "omega": omega, "tolerance": tolerance,
                         "degenerate": degenerate, "steps": steps, "engine": engine,
                         "sampling": "starts: joint angles uniform within the limits, then FK "
                                     "(default_rng([seed, 3])); radii uniform in radius_range "
                                     "(default_rng([seed, 2]))"},
            "params": params.to_dict(),
            "paper": {"trials": 25, "successes": 25, "tolerance": paper.TOLERANCE, "example_search_steps": [50, 3412]},
        }

    return run_study("circle", arm, plan, seed=seed, params=params, steps=steps, grid=grid, engine=engine, out=out,
                     record=record, progress=progress, analyse=elbow_analysis, robust=robust,
                     outputs=write_circle_outputs)


def write_circle_outputs(study: SearchStudy, arm: Arm, out: Path) -> None:
    write_outputs(study, out, [lambda: circle_examples(study, arm, out / "fig6-circle-examples.png"),
                               lambda: circle_overview(study, arm, out / "circle-overview.png")])


# --------------------------------------------------------------------------- figures


def circle_examples(study: SearchStudy, arm: Arm, path: Path, count: int = 3) -> Path:
    """Fig. 6: per example (A) search progress, (B) the solution in DEP space, (C) the
    solution in robot space with the requested circle."""
    picks = []
    found = sorted((k for k, r in enumerate(study.trials) if r.found), key=lambda k: (study.trials[k].search_steps, k))
    # The rows are chosen among the solutions where DEP is still moving at the hit (the paper's
    # limit cycles), when there are any: a decaying DEP traces its circle with a nearly frozen elbow.
    moving = [k for k in found if study.analysis and study.analysis[k]["dep_amplitude_at_hit"] > 0.01]
    pool = moving or found
    for why, k in (("fewest search steps", pool[0] if pool else None),
                   ("most search steps", pool[-1] if pool else None),
                   ("median search steps", pool[len(pool) // 2] if pool else None)):
        if k is not None and k not in [p[1] for p in picks]:
            picks.append((why, k))
    if not picks:
        picks = [("best candidate (not found)", 0)]
    picks = picks[:count]
    fig = figure(14, 4.3 * len(picks))
    axes = fig.subplots(len(picks), 3, squeeze=False)
    for row, (why, k) in enumerate(picks):
        r = study.trials[k]
        a, b, c = axes[row]
        search_progress(a, r, "m²")
        found_text = f"found at search step {r.search_steps}" if r.found else "not found"
        a.set_title(f"(A) trial {k}, r = {r.task.radius:.3f} m: {found_text} — {why}", fontsize=9)
        steps = r.rollout.steps
        dep_axes(b)
        lines = time_path(b, r.rollout.x, linewidth=0.8)
        b.plot(*r.x0, "o", color=START, markersize=7, zorder=4)
        time_colorbar(fig, b, lines, steps)
        how = ""
        if study.analysis:
            a = study.analysis[k]
            amplitude = a["dep_amplitude_at_hit"]
            how = (f"\nDEP decayed to 0: elbow held {100 * a['elbow_held_fraction']:.0f} % of the last turn"
                   if amplitude < 1e-6 else
                   f"\nDEP decaying, near rest at the hit (|x| ≤ {amplitude:.0e})" if amplitude < 1e-2
                   else "\nDEP moving at the hit (max |x| = %.2f)" % amplitude)
        b.set_title(f"(B) DEP space, {steps_text(steps)}" + (" to the hit" if r.found else "") + how, fontsize=9)
        workspace(c, arm)
        ring = np.linspace(0, 2 * math.pi, 256)
        c.plot(r.task.radius * np.cos(ring), r.task.radius * np.sin(ring), "--", color=TARGET, linewidth=1,
               label=f"r = {r.task.radius:.3f} m", zorder=1)
        lines = time_path(c, project(arm, r.rollout.ee), linewidth=0.8)
        c.plot(*project(arm, r.start)[0], "o", color=START, markersize=8, zorder=4, label="start")
        c.legend(loc="lower left", fontsize=7)
        time_colorbar(fig, c, lines, steps)
        mse = "" if r.error_at_hit is None else f", MSE {r.error_at_hit:.2g} m²"
        c.set_title(f"(C) robot space{mse}", fontsize=9)
    among = (f"; rows chosen among the {len(moving)} solutions where DEP still moves at the hit (max |x| > 0.01)"
             if moving else "")
    fig.suptitle(f"Circle examples (cf. paper Fig. 6): {study.successes}/{study.total} trials found a C0, "
                 f"ε = {study.trials[0].tolerance:g} m²{among}", fontsize=11)
    return save(fig, path)


def circle_overview(study: SearchStudy, arm: Arm, path: Path) -> Path:
    """All circle trials: starts and radii, search steps per (start, radius)."""
    fig = figure(12, 5)
    a, b = fig.subplots(1, 2)
    workspace(a, arm)
    starts = project(arm, np.array(study.info["protocol"]["starts"]))
    ring = np.linspace(0, 2 * math.pi, 256)
    for j, radius in enumerate(study.info["protocol"]["radii"]):
        a.plot(radius * np.cos(ring), radius * np.sin(ring), "--", color=TARGET, linewidth=0.8)
        angle = math.pi / 4 - j * 2 * math.pi / max(len(study.info["protocol"]["radii"]), 1)
        a.annotate(f"r{j} = {radius:.2f}", (radius * math.cos(angle), radius * math.sin(angle)), fontsize=7,
                   color=TARGET, ha="center", va="center", backgroundcolor=(1, 1, 1, 0.7))
    a.plot(starts[:, 0], starts[:, 1], "o", color=START, markersize=7)
    for i, p in enumerate(starts):
        a.annotate(str(i), p, textcoords="offset points", xytext=(4, 4), fontsize=7, color=START)
    a.set_title(f"random starts (green) and radii (seed {study.seed})", fontsize=10)
    steps_matrix(b, fig, study, "start_index", "radius_index", "start", "radius")
    b.set_title(f"search steps per trial: {study.successes}/{study.total} found", fontsize=10)
    fig.suptitle(f"Circle: {study.total} trials (paper: 25/25)", fontsize=11)
    return save(fig, path)
