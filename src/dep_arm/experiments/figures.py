"""Figures in the style of the paper's Figs 2, 5, 6 and 7 (matplotlib, PNG).

matplotlib is imported inside the functions, and figures are built with the object API
(``matplotlib.figure.Figure``, which renders PNG through Agg) rather than ``pyplot``, so no
global backend is chosen and nothing needs a display.

Paths are drawn as the paper draws them: the early part of a trajectory light blue, the most
recent positions dark blue (a ``Blues`` colour ramp over time); start green, target red.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from dep_arm.experiments.attractors import AttractorMap, CycleExample
    from dep_arm.experiments.sensitivity import SensitivityStudy
    from dep_arm.experiments.study import SearchStudy
    from dep_arm.experiments.tolerance import ToleranceStudy
    from dep_arm.kinematics import Arm
    from dep_arm.search.result import SearchResult

DPI = 110
START = "#2ca02c"
TARGET = "#d62728"
ARM = "#555555"
#: Bright red for the zero matrix and cyan for period-2 (paper Fig. 2B).
ZERO_RGB = (1.0, 0.0, 0.0)
PERIOD2_RGB = (0.0, 1.0, 1.0)


def _figure(width: float, height: float):
    from matplotlib.figure import Figure

    return Figure(figsize=(width, height), dpi=DPI, layout="constrained")


def _save(fig, path: Path) -> Path:
    path = Path(path)
    fig.savefig(path, dpi=DPI, bbox_inches="tight", pad_inches=0.15)
    return path


def _time_path(ax, points: np.ndarray, *, linewidth: float = 1.2, zorder: int = 2):
    """A 2-D path coloured light → dark blue over time (paper Figs 5, 6)."""
    from matplotlib.collections import LineCollection
    from matplotlib.colors import Normalize

    points = np.asarray(points, dtype=float)[:, :2]
    if len(points) < 2:
        ax.plot(points[:, 0], points[:, 1], "o", color="#08306b")
        return None
    segments = np.stack([points[:-1], points[1:]], axis=1)
    lines = LineCollection(segments, cmap=_blues(), norm=Normalize(0, len(segments) - 1),
                           linewidth=linewidth, zorder=zorder)
    lines.set_array(np.arange(len(segments)))
    ax.add_collection(lines)
    ax.plot(*points[-1], "o", color="#08306b", markersize=4, zorder=zorder + 1)
    return lines


def _blues():
    from matplotlib import colormaps
    from matplotlib.colors import ListedColormap

    return ListedColormap(colormaps["Blues"](np.linspace(0.25, 1.0, 256)))


def _time_colorbar(fig, ax, lines, steps: int, label: str = "DEP step") -> None:
    if lines is None:
        return
    bar = fig.colorbar(lines, ax=ax, shrink=0.8, pad=0.01)
    bar.set_ticks([0, max(steps - 1, 0)])
    bar.set_ticklabels(["0", f"{steps}"])
    bar.set_label(label)


def _plane_axes(arm: Arm):
    """Two in-plane axes (3,) for plotting positions of a planar arm (x, y for the default)."""
    plane = arm.plane
    if plane is None or abs(plane[1][2]) > 0.9:
        return np.array([1.0, 0.0, 0.0]), np.array([0.0, 1.0, 0.0])
    normal = plane[1]
    u = np.cross(normal, [0.0, 0.0, 1.0])
    u /= np.linalg.norm(u)
    return u, np.cross(normal, u)


def _project(arm: Arm, points) -> np.ndarray:
    u, v = _plane_axes(arm)
    p = np.asarray(points, dtype=float).reshape(-1, 3) - arm.base_axis[0]
    return np.stack([p @ u, p @ v], axis=1)


def _arm_polyline(arm: Arm, theta: np.ndarray) -> np.ndarray:
    """Joint origins and the end effector at θ, projected, (joints + 2, 2)."""
    import pinocchio as pin

    data = arm.model.createData()
    pin.framesForwardKinematics(arm.model, data, arm.theta_to_q(theta))
    points = [data.oMi[j].translation for j in range(1, arm.model.njoints)]
    points.append(arm.fk(theta))
    return _project(arm, np.vstack([arm.base_axis[0], *points]))


def _workspace(ax, arm: Arm) -> None:
    r_min, r_max = arm.reach_range
    circle = np.linspace(0, 2 * math.pi, 256)
    for r in {r_min, r_max}:
        if r > 1e-6:
            ax.plot(r * np.cos(circle), r * np.sin(circle), color="#bbbbbb", linewidth=0.8, zorder=0)
    ax.plot(0, 0, "s", color=ARM, markersize=5, zorder=1)
    lim = 1.08 * r_max
    ax.set_xlim(-lim, lim)
    ax.set_ylim(-lim, lim)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")


def _dep_axes(ax) -> None:
    ax.plot([-1, 1, 1, -1, -1], [-1, -1, 1, 1, -1], color="#bbbbbb", linewidth=0.8, zorder=0)
    ax.set_xlim(-1.1, 1.1)
    ax.set_ylim(-1.1, 1.1)
    ax.set_aspect("equal")
    ax.set_xlabel("$x_1$")
    ax.set_ylabel("$x_2$")


def _search_progress(ax, r: SearchResult, unit: str) -> None:
    """Best error of each tried candidate over the search steps (paper Figs 5B, 6A)."""
    k = np.arange(1, r.candidates_tried + 1)
    best = np.where(np.isfinite(r.candidate_best), r.candidate_best, np.nan)
    ax.plot(k, best, ".", color="#6baed6", markersize=2.5, label="candidate's best error")
    ax.axhline(r.tolerance, color=TARGET, linewidth=1, linestyle="--", label=f"ε = {r.tolerance:g} {unit}")
    if r.found:
        ax.plot(r.search_steps, r.candidate_best[-1], "*", color="#08306b", markersize=11,
                label=f"solution (search step {r.search_steps})")
    ax.set_yscale("log")
    ax.set_xlim(0, max(r.candidates_tried, 1) * 1.03 + 1)
    ax.set_xlabel("search step (C0 candidate)")
    ax.set_ylabel(f"best error [{unit}]")
    ax.legend(loc="upper right", fontsize=7)


# --------------------------------------------------------------------------- reach (Fig. 5)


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
    fig = _figure(17, 4.1 * len(picks))
    axes = fig.subplots(len(picks), 4, squeeze=False)
    for row, (why, k) in enumerate(picks):
        r = study.trials[k]
        label = study.labels[k]
        a, b, c, d = axes[row]
        _workspace(a, arm)
        a.plot(*_arm_polyline(arm, r.q_start).T, "-o", color=ARM, linewidth=2.5, markersize=4, zorder=2)
        start, target = _project(arm, r.start)[0], _project(arm, r.target)[0]
        a.plot(*start, "o", color=START, markersize=9, zorder=3, label="start")
        a.plot(*target, "o", color=TARGET, markersize=9, zorder=3, label="target")
        a.legend(loc="lower left", fontsize=7)
        a.set_title(f"(A) trial {k}: start {label['start_index']}, target {label['target_index']}", fontsize=9)
        _search_progress(b, r, "m")
        found = f"found at search step {r.search_steps}" if r.found else "not found"
        b.set_title(f"(B) search: {found} — {why}", fontsize=9)
        steps = r.rollout.steps
        _dep_axes(c)
        lines = _time_path(c, r.rollout.x, linewidth=_width(steps))
        c.plot(*r.x0, "o", color=START, markersize=7, zorder=4)
        _time_colorbar(fig, c, lines, steps)
        c.set_title(f"(C) DEP space, {_steps_text(steps)}" + (" to the hit" if r.found else ""), fontsize=9)
        _workspace(d, arm)
        lines = _time_path(d, _project(arm, r.rollout.ee), linewidth=_width(steps))
        d.plot(*_arm_polyline(arm, r.rollout.joint_angles[-1]).T, "-o", color=ARM, linewidth=2, markersize=3,
               alpha=0.6, zorder=1)
        d.plot(*start, "o", color=START, markersize=8, zorder=4)
        d.plot(*target, "o", color=TARGET, markersize=8, zorder=4)
        d.add_patch(_ring(target, r.tolerance))
        _time_colorbar(fig, d, lines, steps)
        d.set_title(f"(D) robot space: end effector, C0 = {np.round(r.C0, 2).tolist()}", fontsize=9)
    fig.suptitle(f"Reach examples (cf. paper Fig. 5): {study.successes}/{study.total} trials found a C0, "
                 f"ε = {study.trials[0].tolerance:g} m", fontsize=11)
    return _save(fig, path)


def _steps_text(steps: int) -> str:
    return f"{steps} step" + ("" if steps == 1 else "s")


def _width(steps: int) -> float:
    """Thinner lines for long paths, so a limit cycle's many turns stay readable."""
    return 1.4 if steps < 100 else (0.8 if steps < 1000 else 0.5)


def _ring(centre, radius: float):
    from matplotlib.patches import Circle

    return Circle(tuple(centre), radius, fill=False, color=TARGET, linewidth=0.8, zorder=4)


def _steps_matrix(ax, fig, study: SearchStudy, rows: str, cols: str, row_title: str, col_title: str) -> None:
    n_rows = max(label[rows] for label in study.labels) + 1
    n_cols = max(label[cols] for label in study.labels) + 1
    grid = np.full((n_rows, n_cols), np.nan)
    for label, r in zip(study.labels, study.trials):
        grid[label[rows], label[cols]] = r.search_steps if r.found else np.nan
    image = ax.imshow(grid, cmap="viridis", vmin=1, vmax=len(study.trials[0].grid), origin="upper")
    for (i, j), v in np.ndenumerate(grid):
        ax.text(j, i, "×" if np.isnan(v) else f"{int(v)}", ha="center", va="center", fontsize=6.5,
                color="red" if np.isnan(v) else _text_colour(image, v))
    ax.set_xticks(range(n_cols))
    ax.set_yticks(range(n_rows))
    ax.set_xlabel(col_title)
    ax.set_ylabel(row_title)
    fig.colorbar(image, ax=ax, shrink=0.8, label="search steps (× = not found)")


def _text_colour(image, value: float) -> str:
    """Black on light cells, white on dark ones."""
    r, g, b, _ = image.cmap(image.norm(value))
    return "black" if 0.299 * r + 0.587 * g + 0.114 * b > 0.5 else "white"


def reach_overview(study: SearchStudy, arm: Arm, path: Path) -> Path:
    """All reach trials: the random starts and targets, search steps per pair, and how the
    search steps and hit steps are distributed."""
    fig = _figure(17, 5)
    a, b, c = fig.subplots(1, 3)
    _workspace(a, arm)
    starts = np.array(study.info["protocol"]["starts"])
    targets = np.array(study.info["protocol"]["targets"])
    for points, colour, name in ((starts, START, "start"), (targets, TARGET, "target")):
        xy = _project(arm, points)
        a.plot(xy[:, 0], xy[:, 1], "o", color=colour, markersize=7, label=f"{name}s")
        for i, p in enumerate(xy):
            a.annotate(str(i), p, textcoords="offset points", xytext=(4, 4), fontsize=7, color=colour)
    a.legend(loc="lower left", fontsize=8)
    a.set_title(f"random starts and targets (seed {study.seed})", fontsize=10)
    _steps_matrix(b, fig, study, "start_index", "target_index", "start", "target")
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
    return _save(fig, path)


# --------------------------------------------------------------------------- circle (Fig. 6)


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
    fig = _figure(14, 4.3 * len(picks))
    axes = fig.subplots(len(picks), 3, squeeze=False)
    for row, (why, k) in enumerate(picks):
        r = study.trials[k]
        a, b, c = axes[row]
        _search_progress(a, r, "m²")
        found_text = f"found at search step {r.search_steps}" if r.found else "not found"
        a.set_title(f"(A) trial {k}, r = {r.radius:.3f} m: {found_text} — {why}", fontsize=9)
        steps = r.rollout.steps
        _dep_axes(b)
        lines = _time_path(b, r.rollout.x, linewidth=0.8)
        b.plot(*r.x0, "o", color=START, markersize=7, zorder=4)
        _time_colorbar(fig, b, lines, steps)
        how = ""
        if study.analysis:
            a = study.analysis[k]
            amplitude = a["dep_amplitude_at_hit"]
            how = (f"\nDEP decayed to 0: elbow held {100 * a['elbow_held_fraction']:.0f} % of the last turn"
                   if amplitude < 1e-6 else
                   f"\nDEP decaying, near rest at the hit (|x| ≤ {amplitude:.0e})" if amplitude < 1e-2
                   else "\nDEP moving at the hit (max |x| = %.2f)" % amplitude)
        b.set_title(f"(B) DEP space, {_steps_text(steps)}" + (" to the hit" if r.found else "") + how, fontsize=9)
        _workspace(c, arm)
        ring = np.linspace(0, 2 * math.pi, 256)
        c.plot(r.radius * np.cos(ring), r.radius * np.sin(ring), "--", color=TARGET, linewidth=1,
               label=f"r = {r.radius:.3f} m", zorder=1)
        lines = _time_path(c, _project(arm, r.rollout.ee), linewidth=0.8)
        c.plot(*_project(arm, r.start)[0], "o", color=START, markersize=8, zorder=4, label="start")
        c.legend(loc="lower left", fontsize=7)
        _time_colorbar(fig, c, lines, steps)
        mse = "" if r.error_at_hit is None else f", MSE {r.error_at_hit:.2g} m²"
        c.set_title(f"(C) robot space{mse}", fontsize=9)
    among = (f"; rows chosen among the {len(moving)} solutions where DEP still moves at the hit (max |x| > 0.01)"
             if moving else "")
    fig.suptitle(f"Circle examples (cf. paper Fig. 6): {study.successes}/{study.total} trials found a C0, "
                 f"ε = {study.trials[0].tolerance:g} m²{among}", fontsize=11)
    return _save(fig, path)


def circle_overview(study: SearchStudy, arm: Arm, path: Path) -> Path:
    """All circle trials: starts and radii, search steps per (start, radius)."""
    fig = _figure(12, 5)
    a, b = fig.subplots(1, 2)
    _workspace(a, arm)
    starts = _project(arm, np.array(study.info["protocol"]["starts"]))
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
    _steps_matrix(b, fig, study, "start_index", "radius_index", "start", "radius")
    b.set_title(f"search steps per trial: {study.successes}/{study.total} found", fontsize=10)
    fig.suptitle(f"Circle: {study.total} trials (paper: 25/25)", fontsize=11)
    return _save(fig, path)


# --------------------------------------------------------------------------- tolerance (Fig. 7)


def tolerance_figure(study: ToleranceStudy, path: Path) -> Path:
    """Fig. 7: search steps against ε — box plots of the successes, medians joined, and the
    number of successes per ε."""
    rows = study.summary_rows()
    fig = _figure(11, 4.6)
    a, b = fig.subplots(1, 2, width_ratios=[2.2, 1])
    data, positions = [], []
    for tol in study.tolerances:
        steps = [r.search_steps for r, label in zip(study.trials, study.labels) if label["tolerance"] == tol and r.found]
        data.append(steps if steps else [np.nan])
        positions.append(tol)
    width = 0.35 * min(np.diff(positions)) if len(positions) > 1 else 0.005
    a.boxplot(data, positions=positions, widths=width, showfliers=True, manage_ticks=False,
              medianprops={"color": "#08306b"}, flierprops={"markersize": 3})
    medians = [row["median_search_steps"] for row in rows]
    a.plot(positions, [np.nan if m is None else m for m in medians], "-o", color="#2171b5", markersize=4, label="median")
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
    return _save(fig, path)


# --------------------------------------------------------------------------- attractors (Fig. 2)


def attractor_colours(m: AttractorMap) -> np.ndarray:
    """RGB image (R, R, 3): rotation angle as hue (0 → red, π/2 → yellow-green, π → cyan,
    −π/2 → violet), the zero matrix bright red, period-2 cyan."""
    from matplotlib.colors import hsv_to_rgb

    from dep_arm.experiments.attractors import PERIOD2, ZERO

    hue = np.mod(np.nan_to_num(m.angle) / (2 * math.pi), 1.0)
    rgb = hsv_to_rgb(np.stack([hue, np.full_like(hue, 0.85), np.full_like(hue, 0.95)], axis=-1))
    rgb[m.label == ZERO] = ZERO_RGB
    rgb[m.label == PERIOD2] = PERIOD2_RGB
    return rgb


def attractor_figure(maps: list[AttractorMap], path: Path) -> Path:
    """Fig. 2B: one map per variant (strict above, C reset below, as in the paper)."""
    from matplotlib.colors import ListedColormap, Normalize
    from matplotlib.patches import Patch

    fig = _figure(6.3 * len(maps) + 1.2, 6.6)
    # A colour-bar axis of its own: constrained layout lets a bar shared by several
    # equal-aspect image axes push their titles into the suptitle.
    *axes, cax = fig.subplots(1, len(maps) + 1, width_ratios=[1] * len(maps) + [0.045])
    for ax, m in zip(axes, maps):
        extent = (m.x1[0], m.x1[-1], m.x2[0], m.x2[-1])
        ax.imshow(attractor_colours(m), origin="lower", extent=extent, interpolation="nearest")
        counts = m.counts()
        total = m.cells
        ax.set_title(f"{'C reset at t = 2 (Pinneri & Martius 2018)' if m.params.c_reset else 'strict DEP'}\n"
                     f"zero {100 * counts['zero'] / total:.1f} %, period-2 {100 * counts['period-2'] / total:.1f} %, "
                     f"rotation {100 * counts['rotation'] / total:.1f} %", fontsize=10)
        ax.set_xlabel("initial $x_1$")
        ax.set_ylabel("initial $x_2$")
    hue = ListedColormap(attractor_colours_for_angles(np.linspace(-math.pi, math.pi, 256)))
    from matplotlib.cm import ScalarMappable

    bar = fig.colorbar(ScalarMappable(Normalize(-math.pi, math.pi), hue), cax=cax)
    bar.set_ticks([-math.pi, -math.pi / 2, 0, math.pi / 2, math.pi], labels=["−π", "−π/2", "0", "π/2", "π"])
    bar.set_label("rotation angle of Ĉ, atan2(Ĉ₁₀ − Ĉ₀₁, Ĉ₀₀ + Ĉ₁₁) [rad]")
    fig.legend(handles=[Patch(color=ZERO_RGB, label="zero matrix (decay)"),
                        Patch(color=PERIOD2_RGB, label="period-2 oscillation")],
               loc="outside lower center", ncol=2, fontsize=9)
    m = maps[0]
    fig.suptitle(f"Attractor map (cf. paper Fig. 2B): C0 = {np.round(m.C0, 3).tolist()}, {m.steps} steps, "
                 f"κ = {m.params.kappa:g}, τ = {m.params.tau:g}, zero initial velocities", fontsize=11)
    return _save(fig, path)


def attractor_colours_for_angles(angles: np.ndarray) -> np.ndarray:
    from matplotlib.colors import hsv_to_rgb

    hue = np.mod(angles / (2 * math.pi), 1.0)
    return hsv_to_rgb(np.stack([hue, np.full_like(hue, 0.85), np.full_like(hue, 0.95)], axis=-1))


def limit_cycle_figure(examples: list[CycleExample], path: Path, tail: int = 24) -> Path:
    """Fig. 2A: each example's DEP-space path (light → dark blue), and x1, x2 over its last
    ``tail`` steps, where the limit cycle shows."""
    fig = _figure(4.2 * max(len(examples), 1), 7.6)
    axes = fig.subplots(2, max(len(examples), 1), squeeze=False, height_ratios=[1.35, 1])
    for col, ex in enumerate(examples):
        top, bottom = axes[0, col], axes[1, col]
        _dep_axes(top)
        steps = len(ex.x) - 1
        _time_path(top, ex.x, linewidth=0.9)
        top.plot(*ex.x0, "o", color=START, markersize=7, zorder=4)
        angle = "" if ex.angle is None else f", angle {ex.angle:+.3f} rad"
        top.set_title(f"{ex.kind}{angle}\nx0 = {np.round(ex.x0, 3).tolist()}, "
                      f"C0 = {np.round(ex.C0, 2).tolist()}", fontsize=8.5)
        t = np.arange(steps - tail + 1, steps + 1)
        for i, colour in enumerate(("#08519c", "#e6550d")):
            bottom.plot(t, ex.x[-tail:, i], "-o", color=colour, markersize=3, linewidth=1, label=f"$x_{i + 1}$")
        bottom.set_ylim(-1.1, 1.1)
        bottom.set_xlabel("DEP step")
        bottom.legend(loc="lower right", fontsize=7)
        bottom.set_title(f"last {tail} of {steps} steps", fontsize=8.5)
    if examples:
        p = examples[0].params
        fig.suptitle(f"Limit cycles of short-circuit DEP (cf. paper Fig. 2A): κ = {p.kappa:g}, τ = {p.tau:g}, "
                     f"{'C reset' if p.c_reset else 'strict'}", fontsize=11)
    return _save(fig, path)


# --------------------------------------------------------------------------- sensitivity


def sensitivity_figure(study: SensitivityStudy, path: Path) -> Path:
    """Success rate and median search steps over (kappa, tau)."""
    rows = study.summary_rows()
    kappas, taus = study.kappas, study.taus
    rate = np.array([[next(r["success_rate"] for r in rows if r["kappa"] == k and r["tau"] == t) for t in taus]
                     for k in kappas])
    median = np.array([[next((r["median_search_steps"] or np.nan) for r in rows if r["kappa"] == k and r["tau"] == t)
                        for t in taus] for k in kappas], dtype=float)
    fig = _figure(11, 1.4 + 1.1 * len(kappas))
    a, b = fig.subplots(1, 2)
    for ax, values, title, cmap, fmt in ((a, rate, "success rate", "Greens", "{:.0%}"),
                                         (b, median, "median search steps", "viridis", "{:.0f}")):
        image = ax.imshow(values, cmap=cmap, aspect="auto")
        for (i, j), v in np.ndenumerate(values):
            ax.text(j, i, "–" if np.isnan(v) else fmt.format(v), ha="center", va="center", fontsize=9,
                    color="black" if np.isnan(v) else _text_colour(image, v))
        ax.set_xticks(range(len(taus)), [f"{t:g}" for t in taus])
        ax.set_yticks(range(len(kappas)), [f"{k:g}" for k in kappas])
        ax.set_xlabel("τ [steps]")
        ax.set_ylabel("κ")
        ax.set_title(title, fontsize=10)
        fig.colorbar(image, ax=ax, shrink=0.9)
    trials = rows[0]["trials"] if rows else 0
    fig.suptitle(f"Reach sensitivity to κ and τ: {trials} trials per setting, "
                 f"ε = {study.info['protocol']['tolerance']:g} m", fontsize=11)
    return _save(fig, path)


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
    fig = _figure(11, 5)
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
        radii = [r.radius for r in circle_study.trials if r.found == found]
        ax.plot([x] * len(radii), radii, "<", color=START if found else TARGET, markersize=7, linestyle="none",
                label=f"{label} ({len(radii)})")
    ax.set_xlim(-0.18, math.pi + 0.1)
    ax.set_xlabel("rotation of x per DEP step φ [rad]")
    ax.set_ylabel("radius about the first joint [m]")
    ax.set_title("What DEP can trace: eq 12 on DEP's limit cycles; the shaded bands are ±0.1 m "
                 "(RMS of ε = 0.01 m²)", fontsize=10)
    ax.legend(loc="upper left", fontsize=8)
    return _save(fig, path)
