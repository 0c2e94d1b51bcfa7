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
from dep_arm import paper
from dep_arm.drivers import MOTION_FLOOR
from dep_arm.experiments.study import (Progress, SearchStudy, TrialSpec, point_columns, run_study, run_trials,
                                       to_stderr, write_outputs)
from dep_arm.params import DEFAULT_STEPS, DepParams

if TYPE_CHECKING:
    from dep_arm.kinematics import Arm
    from dep_arm.search.grid import Grid

#: ε on the mean squared radius error over one rotation [m²] (paper: 0.01).
DEFAULT_TOLERANCE = paper.TOLERANCE
#: Joint 1 speed [rad/step]; the paper does not give it (DESIGN.md §2).
DEFAULT_OMEGA = paper.OMEGA


def circle_specs(arm: Arm, protocol: protocols.CircleProtocol, omega: float, tolerance: float,
                 degenerate: str = "miss", min_motion: float = 0.0, prefix: str = "circle") -> list[TrialSpec]:
    """One circle trial per (start, radius) of ``protocol``, start-major; ``min_motion``: the motion
    floor of eq 12's miss rule [DEP units/step] (0: the paper's arithmetic)."""
    from dep_arm.search.search import make_circle_task

    width = len(str(max(len(protocol.starts), len(protocol.radii)) - 1))
    specs = []
    for i, j, start, radius in protocol.pairs():
        task = make_circle_task(arm, protocol.q_starts[i], radius, omega, tolerance, degenerate, min_motion)
        label = {"trial": len(specs), "start_index": i, "radius_index": j, "radius": radius,
                 "omega": omega, "tolerance": tolerance, "degenerate": degenerate, **point_columns("start", start)}
        specs.append(TrialSpec(f"{prefix}-s{i:0{width}d}-r{j:0{width}d}", task, start, label))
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
    # Step t's triangle has sides b = speed[t-1] and c = speed[t-2]; the window is t = hit-T+1 … hit.
    # Its smallest side decides the motion floors F under which the solution still counts (≥ F).
    sides = speed[-T - 1:] if r.found and len(speed) > T else np.zeros(0)
    return {"elbow_held_fraction": float(window.mean()) if window.size else 0.0,
            "dep_amplitude_at_hit": float(np.abs(x[-1]).max()),
            "window_min_step": float(sides.min()) if sides.size else None}


def moving_analysis(paper, moving, floor: float) -> list[dict]:
    """Per trial, the three readings of the circle protocol: found under the paper's arithmetic
    (``paper``: the searches with F = 0), whether that solution's window has DEP moving by ≥ F per
    step throughout (``found_moving``: the same C0, read with the floor), and the search's own answer
    when motion is required (``moving``: the searches with the floor F)."""
    rows = []
    for r, m in zip(paper, moving):
        a = elbow_analysis(r)
        row = {**a, "min_motion": floor,
               "found_moving": bool(r.found and a["window_min_step"] is not None and a["window_min_step"] >= floor),
               "moving_found": m.found, "moving_search_steps": m.search_steps, "moving_hit_step": m.hit_step,
               "moving_error_at_hit": m.error_at_hit,
               "moving_window_min_step": elbow_analysis(m)["window_min_step"] if m.found else None,
               "moving_dep_amplitude_at_hit": float(np.abs(m.rollout.x[-1]).max()) if m.found else None}
        n = m.C0.shape[0]
        row.update({f"moving_C0_{i}{j}": float(m.C0[i, j]) if m.found else None for i in range(n) for j in range(n)})
        rows.append(row)
    return rows


def run_circle(
    arm: Arm | None = None,
    *,
    seed: int = 0,
    n_starts: int = 5,
    n_radii: int = 5,
    omega: float = DEFAULT_OMEGA,
    tolerance: float = DEFAULT_TOLERANCE,
    degenerate: str = "miss",
    min_motion: float | None = MOTION_FLOOR,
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
        min_motion: the motion floor F [DEP units/step] of the moving-DEP reading (default
            drivers.MOTION_FLOOR, 1e-6): every trial is also searched with it (``moving`` in each
            trial's analysis), and Fig. 6 shows those solutions; None (or "hold") leaves it out.
        out: folder for ``circle.csv``, ``circle.json``, the figures and (with ``record``)
            one recording per trial under ``recordings/``; None writes nothing.
        robust: also measure each solution's robustness (:func:`study.add_robustness`).
    """
    protocol_of = {}  # the plan's protocol, for the moving-DEP searches of the same trials

    def plan(arm, seed, params):
        protocol = protocol_of["protocol"] = protocols.circle_protocol(arm, seed, n_starts, n_radii)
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

    def search_moving(study: SearchStudy, arm: Arm, params: DepParams, record_dir: Path | None) -> None:
        """The same trials searched again with DEP required to move (the motion floor ``min_motion``)."""
        study.moving = []
        if not (min_motion and degenerate == "miss"):  # F = 0 would repeat the paper's searches
            return
        moving_specs = circle_specs(arm, protocol_of["protocol"], omega, tolerance, degenerate, min_motion,
                                    prefix="circle-moving")
        moving, seconds = run_trials(arm, moving_specs, "circle (moving DEP)", params=params, steps=steps, grid=grid,
                                     engine=engine, record_dir=None if record_dir is None else record_dir / "moving",
                                     progress=progress)
        study.elapsed_s += seconds
        study.moving = moving
        study.analysis = moving_analysis(study.trials, moving, float(min_motion))
        study.info["moving"] = {
            "min_motion": float(min_motion),
            "rule": "a step is degenerate where |x^{t+1} − x^t| or |x^t − x^{t-1}| is below min_motion [DEP units]",
            "found": sum(1 for m in moving if m.found),
            "found_moving": sum(1 for a in study.analysis if a["found_moving"]),
            "trials": [m.to_json() for m in moving]}

    return run_study("circle", arm, plan, seed=seed, params=params, steps=steps, grid=grid, engine=engine, out=out,
                     record=record, progress=progress, analyse=elbow_analysis, extend=search_moving, robust=robust,
                     outputs=write_circle_outputs)


def write_circle_outputs(study: SearchStudy, arm: Arm, out: Path) -> None:
    write_outputs(study, out, [lambda: circle_examples(study, arm, out / "fig6-circle-examples.png"),
                               lambda: circle_overview(study, arm, out / "circle-overview.png")])


# --------------------------------------------------------------------------- figures


def circle_examples(study: SearchStudy, arm: Arm, path: Path, count: int = 3) -> Path:
    """Fig. 6: per example (A) search progress, (B) the solution in DEP space, (C) the solution in
    robot space with the requested circle and its band r ± √ε.

    The examples are the searches that required a moving DEP (``study.moving``, motion floor F),
    when they were run: under the paper's arithmetic alone a spiral decaying to 0 traces a perfect
    circle with DEP at rest (eq 12 is scale-free), which is not the behaviour Fig. 6 is about."""
    moving = getattr(study, "moving", [])
    trials = moving or study.trials
    floor = study.info.get("moving", {}).get("min_motion")
    found = sorted((k for k, r in enumerate(trials) if r.found), key=lambda k: (trials[k].search_steps, k))
    picks = []
    for why, k in (("fewest search steps", found[0] if found else None),
                   ("most search steps", found[-1] if found else None),
                   ("median search steps", found[len(found) // 2] if found else None)):
        if k is not None and k not in [p[1] for p in picks]:
            picks.append((why, k))
    if not picks:
        picks = [("best candidate (not found)", 0)]
    picks = picks[:count]
    fig = figure(14, 4.3 * len(picks))
    axes = fig.subplots(len(picks), 3, squeeze=False)
    for row, (why, k) in enumerate(picks):
        r = trials[k]
        a, b, c = axes[row]
        search_progress(a, r, "m²")
        found_text = f"found at search step {r.search_steps}" if r.found else "not found"
        a.set_title(f"(A) trial {k}, r = {r.task.radius:.3f} m: {found_text}\n({why})", fontsize=9)
        steps = r.rollout.steps
        dep_axes(b)
        lines = time_path(b, r.rollout.x, linewidth=0.8)
        b.plot(*r.x0, "o", color=START, markersize=7, zorder=4)
        time_colorbar(fig, b, lines, steps)
        info = elbow_analysis(r)
        how = (f"\nsmallest DEP step in the last turn {info['window_min_step']:.1e}, max |x| at the hit "
               f"{info['dep_amplitude_at_hit']:.2g}" if r.found and info["window_min_step"] is not None else "")
        b.set_title(f"(B) DEP space, {steps_text(steps)}" + (" to the hit" if r.found else "") + how, fontsize=9)
        workspace(c, arm)
        ring = np.linspace(0, 2 * math.pi, 256)
        band = math.sqrt(r.task.tolerance)
        for edge in (max(r.task.radius - band, 0.0), r.task.radius + band):
            c.plot(edge * np.cos(ring), edge * np.sin(ring), ":", color=TARGET, linewidth=0.6, zorder=1)
        c.plot(r.task.radius * np.cos(ring), r.task.radius * np.sin(ring), "--", color=TARGET, linewidth=1.2,
               label=f"requested r = {r.task.radius:.3f} m (dotted: ± √ε = {band:.2g} m)", zorder=1)
        lines = time_path(c, project(arm, r.rollout.ee), linewidth=0.8)
        if r.found:  # the window that passed the test: the last rotation up to the hit
            turn = r.rollout.ee[-r.task.rotation_steps:]
            c.plot(*project(arm, turn).T, "-", color="#08306b", linewidth=1.6, zorder=3, label="the scored turn")
        c.plot(*project(arm, r.start)[0], "o", color=START, markersize=8, zorder=4, label="start")
        c.legend(loc="lower left", fontsize=7)
        time_colorbar(fig, c, lines, steps)
        mse = "" if r.error_at_hit is None else f", MSE {r.error_at_hit:.2g} m² (RMS {math.sqrt(r.error_at_hit):.3f} m)"
        c.set_title(f"(C) robot space{mse}", fontsize=9)
    which = (f"searched with DEP moving (every step of the scored turn ≥ {floor:g} DEP units): "
             f"{sum(1 for m in moving if m.found)}/{len(moving)} found; the paper's arithmetic: "
             f"{study.successes}/{study.total}" if moving else f"{study.successes}/{study.total} trials found a C0")
    fig.suptitle(f"Circle examples (cf. paper Fig. 6), ε = {study.trials[0].tolerance:g} m², {which}", fontsize=11)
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
