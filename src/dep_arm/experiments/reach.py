"""Reach (paper §3.1, Fig. 5): 10 random starts × 10 random targets, ε = 0.01 m; paper: 100/100."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from dep_arm.experiments import protocols
from dep_arm.experiments.plotting import (
    ARM, START, TARGET, arm_polyline, dep_axes, figure, project, ring, save, search_progress, steps_matrix,
    steps_text, time_colorbar, time_path, width, workspace,
)
from dep_arm.experiments.study import (  # noqa: F401 (default_arm: the experiments' import of it)
    Progress, SearchStudy, TrialSpec, default_arm, point_columns, run_study, to_stderr, write_outputs,
)
from dep_arm import paper
from dep_arm.params import DEFAULT_STEPS, DepParams

if TYPE_CHECKING:
    from dep_arm.kinematics import Arm
    from dep_arm.search.grid import Grid

DEFAULT_TOLERANCE = paper.TOLERANCE


def reach_specs(arm: Arm, protocol: protocols.ReachProtocol, tolerance: float,
                prefix: str = "reach") -> list[TrialSpec]:
    """One reach trial per (start, target) of ``protocol``, start-major."""
    from dep_arm.tasks import ReachTask

    width = len(str(max(len(protocol.starts), len(protocol.targets)) - 1))
    specs = []
    for i, j, start, target in protocol.pairs():
        label = {"trial": len(specs), "start_index": i, "target_index": j, "tolerance": tolerance,
                 **point_columns("start", start), **point_columns("target", target)}
        specs.append(TrialSpec(f"{prefix}-s{i:0{width}d}-t{j:0{width}d}", ReachTask(target=target, tolerance=tolerance),
                               start, label))
    return specs


def run_reach(
    arm: Arm | None = None,
    *,
    seed: int = 0,
    n_starts: int = 10,
    n_targets: int = 10,
    tolerance: float = DEFAULT_TOLERANCE,
    params: DepParams | None = None,
    steps: int = DEFAULT_STEPS,
    grid: Grid | None = None,
    engine: str = "simd",
    out: Path | str | None = None,
    record: bool = True,
    robust: bool = True,
    progress: Progress | None = to_stderr,
) -> SearchStudy:
    """The reach study: every start × every target of :func:`protocols.reach_protocol`.

    Args:
        tolerance: ε [m] (paper: 0.01).
        steps: rollout length per candidate [steps] (paper: 20,000).
        robust: also measure each solution's robustness (:func:`study.add_robustness`: K = 16
            perturbed rollouts; ``robust`` when all succeed).
        out: folder for ``reach.csv``, ``reach.json``, the figures and (with ``record``) one
            recording per trial under ``recordings/``; None writes nothing.
    """
    def plan(arm, seed, params):
        protocol = protocols.reach_protocol(arm, seed, n_starts, n_targets)
        return reach_specs(arm, protocol, tolerance), {
            "protocol": {"starts": protocol.starts.tolist(), "targets": protocol.targets.tolist(),
                         "tolerance": tolerance, "steps": steps, "engine": engine,
                         "sampling": "joint angles uniform within the limits, then FK; "
                                     "numpy default_rng([seed, 0]) for starts, [seed, 1] for targets"},
            "params": params.to_dict(),
            "paper": {"trials": 100, "successes": 100, "tolerance": paper.TOLERANCE,
                      "example_search_steps": [1541, 179]},
        }

    return run_study("reach", arm, plan, seed=seed, params=params, steps=steps, grid=grid, engine=engine, out=out,
                     record=record, progress=progress, robust=robust, outputs=write_reach_outputs)


def write_reach_outputs(study: SearchStudy, arm: Arm, out: Path) -> None:
    write_outputs(study, out, [lambda: reach_examples(study, arm, out / "fig5-reach-examples.png"),
                               lambda: reach_overview(study, arm, out / "reach-overview.png")])


# --------------------------------------------------------------------------- figures


def pick_examples(study: SearchStudy, count: int = 3) -> list[tuple[str, int]]:
    """Trials to show, as (why, index): the one that hit latest in its rollout (a limit
    cycle, like Fig. 5's first row), the one that hit earliest (a transient, the second
    row), then the median by search steps; distinct trials only."""
    found = [k for k, r in enumerate(study.trials) if r.found]
    if not found:
        return [("best candidate (not found)", k) for k in range(min(count, len(study.trials)))]
    picks: list[tuple[str, int]] = []

    def add(why: str, k: int) -> None:
        if k not in [p[1] for p in picks] and len(picks) < count:
            picks.append((why, k))

    add("latest hit in its rollout", max(found, key=lambda k: (study.trials[k].hit_step, -k)))
    add("earliest hit in its rollout", min(found, key=lambda k: (study.trials[k].hit_step, k)))
    by_steps = sorted(found, key=lambda k: (study.trials[k].search_steps, k))
    add("median search steps", by_steps[len(by_steps) // 2])
    for k in by_steps[::-1]:
        add("most search steps", k)
    return picks


def reach_examples(study: SearchStudy, arm: Arm, path: Path, count: int = 3) -> Path:
    """Fig. 5: per example (A) start (green) and target (red), (B) search progress,
    (C) the solution in DEP space, (D) the solution in robot space."""
    picks = pick_examples(study, count)
    fig = figure(17, 4.1 * len(picks))
    axes = fig.subplots(len(picks), 4, squeeze=False)
    for row, (why, k) in enumerate(picks):
        r = study.trials[k]
        label = study.labels[k]
        a, b, c, d = axes[row]
        workspace(a, arm)
        a.plot(*arm_polyline(arm, r.q_start).T, "-o", color=ARM, linewidth=2.5, markersize=4, zorder=2)
        start, target = project(arm, r.start)[0], project(arm, r.target)[0]
        a.plot(*start, "o", color=START, markersize=9, zorder=3, label="start")
        a.plot(*target, "o", color=TARGET, markersize=9, zorder=3, label="target")
        a.legend(loc="lower left", fontsize=7)
        a.set_title(f"(A) trial {k}: start {label['start_index']}, target {label['target_index']}", fontsize=9)
        search_progress(b, r, "m")
        found = f"found at search step {r.search_steps}" if r.found else "not found"
        b.set_title(f"(B) search: {found} — {why}", fontsize=9)
        steps = r.rollout.steps
        dep_axes(c)
        lines = time_path(c, r.rollout.x, linewidth=width(steps))
        c.plot(*r.x0, "o", color=START, markersize=7, zorder=4)
        time_colorbar(fig, c, lines, steps)
        c.set_title(f"(C) DEP space, {steps_text(steps)}" + (" to the hit" if r.found else ""), fontsize=9)
        workspace(d, arm)
        lines = time_path(d, project(arm, r.rollout.ee), linewidth=width(steps))
        d.plot(*arm_polyline(arm, r.rollout.joint_angles[-1]).T, "-o", color=ARM, linewidth=2, markersize=3,
               alpha=0.6, zorder=1)
        d.plot(*start, "o", color=START, markersize=8, zorder=4)
        d.plot(*target, "o", color=TARGET, markersize=8, zorder=4)
        d.add_patch(ring(target, r.tolerance))
        time_colorbar(fig, d, lines, steps)
        d.set_title(f"(D) robot space: end effector, C0 = {np.round(r.C0, 2).tolist()}", fontsize=9)
    fig.suptitle(f"Reach examples (cf. paper Fig. 5): {study.successes}/{study.total} trials found a C0, "
                 f"ε = {study.trials[0].tolerance:g} m", fontsize=11)
    return save(fig, path)


def reach_overview(study: SearchStudy, arm: Arm, path: Path) -> Path:
    """All reach trials: the random starts and targets, search steps per pair, and how the
    search steps and hit steps are distributed."""
    fig = figure(17, 5)
    a, b, c = fig.subplots(1, 3)
    workspace(a, arm)
    starts = np.array(study.info["protocol"]["starts"])
    targets = np.array(study.info["protocol"]["targets"])
    for points, colour, name in ((starts, START, "start"), (targets, TARGET, "target")):
        xy = project(arm, points)
        a.plot(xy[:, 0], xy[:, 1], "o", color=colour, markersize=7, label=f"{name}s")
        for i, p in enumerate(xy):
            a.annotate(str(i), p, textcoords="offset points", xytext=(4, 4), fontsize=7, color=colour)
    a.legend(loc="lower left", fontsize=8)
    a.set_title(f"random starts and targets (seed {study.seed})", fontsize=10)
    steps_matrix(b, fig, study, "start_index", "target_index", "start", "target")
    b.set_title(f"search steps per trial: {study.successes}/{study.total} found", fontsize=10)
    steps = study.search_steps()
    hits = np.array([r.hit_step for r in study.trials if r.found], dtype=float)
    if steps.size:
        c.hist(steps, bins=np.linspace(0, len(study.trials[0].grid), 33), color="#4292c6", label="search steps")
        c.axvline(np.median(steps), color="#08306b", linestyle="--",
                  label=f"median {np.median(steps):.0f} (hit step median {np.median(hits):.0f})")
        c.legend(fontsize=8)
    c.set_xlabel("search steps (C0 candidates tried)")
    c.set_ylabel("trials")
    c.set_title("distribution of search steps", fontsize=10)
    fig.suptitle(f"Reach: {study.total} trials, ε = {study.trials[0].tolerance:g} m (paper: 100/100)", fontsize=11)
    return save(fig, path)
