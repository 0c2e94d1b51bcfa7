"""The body experiment's figure: which modes emerged per rule × κ × plane beside the same rule's
without the body (one classifier), and how far each push took a run from its unpushed twin."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from dep_arm.body.result import MODES
from dep_arm.experiments.plotting import figure, save

if TYPE_CHECKING:
    from dep_arm.experiments.body import BodyStudy

#: One colour per mode, in MODES order: rest grey, oscillation blue, rotation green, irregular orange.
MODE_COLOURS = dict(zip(MODES, ("#9e9e9e", "#1f77b4", "#2ca02c", "#ff7f0e")))
PLANE_NAMES = {"xz": "x–z (vertical, gravity)", "xy": "x–y (horizontal)"}


def _bars(ax, study: BodyStudy) -> None:
    """Stacked mode counts, one group per (rule, κ): the body in each plane, then the rule without it."""
    contrast = study.contrast()
    columns = [("body_xz", "body\nx–z", None), ("body_xy", "body\nx–y", None),
               ("short_circuit_body_start", "no body\nsame start", ".."),
               ("short_circuit_identity", "no body\nC0=I", "//")]
    width, gap = 0.8, 1.0
    ticks, names = [], []
    for g, row in enumerate(contrast):
        for c, (key, name, hatch) in enumerate(columns):
            x = g * (len(columns) + gap) + c
            bottom = 0
            for mode in MODES:
                n = row.get(key, {}).get(mode, 0)
                if n:
                    ax.bar(x, n, width, bottom=bottom, color=MODE_COLOURS[mode], hatch=hatch, edgecolor="white",
                           linewidth=0.6)
                    ax.text(x, bottom + n / 2, str(n), ha="center", va="center", fontsize=7, color="white")
                bottom += n
            ticks.append(x)
            names.append(name)
        centre = g * (len(columns) + gap) + (len(columns) - 1) / 2
        ax.text(centre, -0.17, f"{row['rule']} κ = {row['kappa']:g}", ha="center", va="top", fontsize=9,
                transform=ax.get_xaxis_transform())
    ax.set_xticks(ticks, names, fontsize=6)
    ax.set_ylabel(f"runs (of {study.seeds} per bar)")
    ax.set_ylim(0, study.seeds * 1.05)
    from matplotlib.patches import Patch

    ax.legend(handles=[Patch(color=MODE_COLOURS[m], label=m) for m in MODES], loc="upper center",
              bbox_to_anchor=(0.5, -0.26), ncol=len(MODES), fontsize=8, frameon=False)
    ax.set_title("Mode over the 10 s before the push, one classifier on joint angles: the rule through the body "
                 "vs the same rule without it\n(no body: from the body's own start, or the attractor map's C0 = I "
                 "at random x0)", fontsize=9)


def _divergences(ax, study: BodyStudy) -> None:
    """Each pushed run's peak divergence from its unpushed twin [rad], coloured by how it ended."""
    rows = study.summary_rows()
    colours = {"rejoined": "#2ca02c", "recovered": "#1f77b4", "new mode": "#d62728"}
    rng = np.random.default_rng(0)  # horizontal jitter of the dots only
    for k, row in enumerate(rows):
        for r, label in zip(study.runs, study.labels):
            if (label["rule"], label["plane"], label["kappa"]) == (row["rule"], row["plane"], row["kappa"]) \
                    and r.pushes:
                o = r.pushes[0]
                ax.plot(k + rng.uniform(-0.25, 0.25), o.peak_q_divergence, "o", color=colours[o.outcome],
                        markersize=3.5, alpha=0.8)
        o = row["outcomes"]
        ax.text(k, 1.0, f"{o['rejoined']} rej.\n{o['recovered']} rec.\n{o['new mode']} new", ha="center",
                va="bottom", fontsize=6, transform=ax.get_xaxis_transform())
    ax.set_xticks(range(len(rows)), [f"{r['rule']}\n{'x–z' if r['plane'] == 'xz' else 'x–y'}\nκ {r['kappa']:g}"
                                     for r in rows], fontsize=6)
    ax.set_yscale("log")
    ax.set_ylabel("peak divergence from the unpushed twin, max |Δq| [rad]")
    from matplotlib.lines import Line2D

    ax.legend(handles=[Line2D([], [], marker="o", linestyle="", color=c, label=n) for n, c in colours.items()],
              loc="lower right", fontsize=7)
    push = study.push
    ax.set_title(f"A push of {push.torque:g} N m on joint {push.joint} for {push.duration:g} s at t = {push.time:g} s, "
                 f"judged against the same run unpushed\n(rejoined its trajectory / back in its mode / new mode)",
                 fontsize=9, pad=40)


def body_figure(study: BodyStudy, path: Path, effort: float) -> Path:
    """Mode frequencies (stacked bars) and the pushes' divergences, side by side; ``effort``: the servos' [N m]."""
    fig = figure(14.5, 5.8)
    left, right = fig.subplots(1, 2, width_ratios=[1.35, 1])
    _bars(left, study)
    _divergences(right, study)
    fig.suptitle(f"Plasticity rules through a simulated body: the paper's arm with {effort:g} N m servos, "
                 f"{study.seeds} seeds per cell, {study.seconds:g} s runs", fontsize=11)
    return save(fig, path)
