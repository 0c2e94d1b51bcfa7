"""The census's figures (PNG) from its tables (:mod:`dep_arm.experiments.census`)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from dep_arm.census.classify import CLASSES
from dep_arm.experiments.plotting import figure, save

COLOURS = {"zero": "#d62728", "fixed": "#ff9896", "periodic": "#17becf", "quasi-periodic": "#2ca02c",
           "chaotic": "#9467bd", "undecided": "#7f7f7f"}


def _classes_panel(ax, table, title):
    ns = [r["n"] for r in table]
    for c in CLASSES:
        frac = np.array([r[f"{c}_fraction"] for r in table])
        if not frac.any():
            continue
        ax.plot(ns, frac, "-o", color=COLOURS[c], markersize=3.5, label=c)
        ax.fill_between(ns, [r[f"{c}_low"] for r in table], [r[f"{c}_high"] for r in table], color=COLOURS[c],
                        alpha=0.2, linewidth=0)
    ax.set_xlabel("n (DEP neurons = joints)")
    ax.set_ylabel("fraction of runs")
    ax.set_ylim(0, 1)
    ax.set_title(title, fontsize=10)


def classes_figure(tables: dict, rows: dict, path: Path) -> Path:
    """Class fractions, periods, rotation angles and settling steps against n."""
    fig = figure(12.5, 9.0)
    (a, b), (c, d) = fig.subplots(2, 2)
    runs = tables["classes"][0]["runs"]
    _classes_panel(a, tables["classes"], f"attractor classes ({runs:,} runs per n, 95 % Wilson bands)")
    a.legend(fontsize=8, loc="center right")
    ns = sorted({r["n"] for r in tables["classes"]})
    periods = sorted({r["period"] for r in tables["periods"]}) or [2]
    grid = np.zeros((len(periods), len(ns)))
    for r in tables["periods"]:
        grid[periods.index(r["period"]), ns.index(r["n"])] = r["fraction"]
    from matplotlib.colors import LogNorm

    # Log colours: period 2 holds most runs, and the rare periods are the news.
    im = b.imshow(np.where(grid > 0, grid, np.nan), origin="lower", aspect="auto", cmap="viridis",
                  norm=LogNorm(1e-4, 1), extent=(ns[0] - 0.5, ns[-1] + 0.5, -0.5, len(periods) - 0.5))
    b.set_yticks(range(len(periods)), [str(p) for p in periods])
    b.set_xlabel("n")
    b.set_ylabel("period p [steps]")
    b.set_title("periodic runs by period (fraction of all runs of that n)", fontsize=10)
    fig.colorbar(im, ax=b, shrink=0.8, label="periodic runs of that period [share of the n's runs], log")
    bins = [r for r in tables["angles"]]
    edges = sorted({r["angle_low"] for r in bins}) + [math.pi]
    heat = np.zeros((len(edges) - 1, len(ns)))
    for r in bins:
        heat[edges.index(r["angle_low"]), ns.index(r["n"])] += r["runs"]
    heat = heat / np.maximum(heat.sum(axis=0, keepdims=True), 1)
    im = c.imshow(np.where(heat > 0, heat, np.nan), origin="lower", aspect="auto", cmap="magma",
                  norm=LogNorm(1e-4, 1), extent=(ns[0] - 0.5, ns[-1] + 0.5, 0, math.pi))
    c.set_yticks([0, math.pi / 4, math.pi / 2, 3 * math.pi / 4, math.pi], ["0", "π/4", "π/2", "3π/4", "π"])
    c.set_xlabel("n")
    c.set_ylabel("leading rotation angle of Ĉ [rad]")
    c.set_title("leading rotation angle, periodic and quasi-periodic runs (share per n)", fontsize=10)
    fig.colorbar(im, ax=c, shrink=0.8, label="runs in the angle bin [share of the n's runs], log")
    for cls, colour in (("any", "black"), ("zero", COLOURS["zero"]), ("periodic", COLOURS["periodic"])):
        rs = [r for r in tables["settling"] if r["attractor"] == cls and r["runs"]]
        x = [r["n"] for r in rs]
        d.plot(x, [r["median"] for r in rs], "-o", color=colour, markersize=3.5, label=f"{cls}: median")
        d.fill_between(x, [r["q25"] for r in rs], [r["q75"] for r in rs], color=colour, alpha=0.15, linewidth=0)
        d.plot(x, [r["q90"] for r in rs], ":", color=colour, linewidth=1, label=f"{cls}: 90th percentile")
    d.set_yscale("log")
    d.set_xlabel("n")
    d.set_ylabel("settling step [steps]")
    d.set_title("settling step (zero, fixed, periodic runs; quartile bands)", fontsize=10)
    d.legend(fontsize=7)
    for ax in (a, b, c, d):
        ax.set_xticks(ns)
    steps = int(rows["steps"][0])
    fig.suptitle(f"Census of short-circuit DEP's attractors: x0, C0 uniform on [−1, 1], {steps:,} steps, "
                 f"κ = {rows['kappa'][0]:g}, τ = {rows['tau'][0]:g}, ρ = {rows['rho'][0]:g}", fontsize=11)
    return save(fig, path)


def slice_figure(table: list[dict], path: Path) -> Path:
    """Class fractions against n, one panel per (τ, κ) of the slice."""
    kappas = sorted({r["kappa"] for r in table})
    taus = sorted({r["tau"] for r in table})
    fig = figure(4.2 * len(kappas), 3.6 * len(taus))
    axes = fig.subplots(len(taus), len(kappas), squeeze=False)
    for i, tau in enumerate(taus):
        for j, kappa in enumerate(kappas):
            cell = sorted((r for r in table if r["tau"] == tau and r["kappa"] == kappa), key=lambda r: r["n"])
            if not cell:
                axes[i, j].set_axis_off()
                continue
            _classes_panel(axes[i, j], cell, f"κ = {kappa:g}, τ = {tau:g} ({cell[0]['runs']} runs per n)")
    from matplotlib.lines import Line2D

    fig.legend(handles=[Line2D([], [], color=COLOURS[c], marker="o", label=c) for c in CLASSES],
               loc="outside lower center", ncol=len(CLASSES), fontsize=8)
    fig.suptitle("κ × τ slice of the census: attractor classes against n (95 % Wilson bands)", fontsize=11)
    return save(fig, path)


def arm_figure(tables: dict, path: Path) -> Path:
    """What the runs mean for an arm: how many joints move, and the eq 12 radius on the paper's arm."""
    fig = figure(11.0, 4.2)
    a, b = fig.subplots(1, 2)
    for cls in ("periodic", "quasi-periodic", "chaotic"):
        rs = [r for r in tables["arm"] if r["attractor"] == cls and r["runs"]]
        if not rs:
            continue
        x = [r["n"] for r in rs]
        a.plot(x, [r["moving_joints_median"] for r in rs], "-o", color=COLOURS[cls], markersize=3.5,
               label=f"{cls}: joints that move")
        a.plot(x, [r["active_modes_mean"] for r in rs], "--s", color=COLOURS[cls], markersize=3.5,
               label=f"{cls}: active modes of Ĉ")
        b.plot(x, [r["radius_median"] for r in rs], "-o", color=COLOURS[cls], markersize=3.5, label=cls)
        b.fill_between(x, [r["radius_q25"] for r in rs], [r["radius_q75"] for r in rs], color=COLOURS[cls],
                       alpha=0.15, linewidth=0)
    ns = sorted({r["n"] for r in tables["arm"]})
    a.plot(ns, ns, "--", color="grey", linewidth=0.8, label="all n joints")
    a.set_xlabel("n")
    a.set_ylabel("joints that move (participation ratio, median);\nactive modes (|eigenvalue of Ĉ| > 1, mean)")
    a.legend(fontsize=7)
    b.set_xlabel("n")
    b.set_ylabel("eq 12 radius on the paper's arm [m] (median, quartiles)")
    b.set_ylim(0, 1.05)
    b.legend(fontsize=8)
    fig.suptitle("What an n-joint arm would do: joints in motion, and the circle eq 12 reads from the run", fontsize=11)
    return save(fig, path)


def write_figures(tables: dict, rows: dict, out: Path) -> list[str]:
    files = [classes_figure(tables, rows, out / "fig-census.png"), arm_figure(tables, out / "fig-census-arm.png")]
    if "slice" in tables:
        files.append(slice_figure(tables["slice"], out / "fig-census-slice.png"))
    return [Path(f).name for f in files]
