"""The body experiment's figure: which modes emerged per κ × plane beside short-circuit DEP's,
and how long the recoveries from the push took, beside the same runs without it."""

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
    """Stacked mode counts, one group per κ: the body in each plane, then short-circuit DEP."""
    contrast = study.contrast()
    columns = [("body_xz", "body\nx–z", None), ("body_xy", "body\nx–y", None),
               ("short_circuit_identity", "rule\nC0=I", "//"), ("short_circuit_body_start", "rule\nC0=0", "..")]
    width, gap = 0.8, 1.0
    ticks, names = [], []
    for g, row in enumerate(contrast):
        for c, (key, name, hatch) in enumerate(columns):
            x = g * (len(columns) + gap) + c
            counts = row.get(key, {})
            bottom = 0
            for mode in MODES:
                n = counts.get(mode, 0)
                if n:
                    ax.bar(x, n, width, bottom=bottom, color=MODE_COLOURS[mode], hatch=hatch, edgecolor="white",
                           linewidth=0.6)
                    ax.text(x, bottom + n / 2, str(n), ha="center", va="center", fontsize=7, color="white")
                bottom += n
            ticks.append(x)
            names.append(name)
        centre = g * (len(columns) + gap) + (len(columns) - 1) / 2
        ax.text(centre, -0.15, f"κ = {row['kappa']:g}", ha="center", va="top", fontsize=10,
                transform=ax.get_xaxis_transform())
    ax.set_xticks(ticks, names, fontsize=7)
    ax.set_ylabel(f"runs (of {study.seeds} per bar)")
    ax.set_ylim(0, study.seeds * 1.05)
    from matplotlib.patches import Patch

    ax.legend(handles=[Patch(color=MODE_COLOURS[m], label=m) for m in MODES], loc="upper center",
              bbox_to_anchor=(0.5, -0.24), ncol=len(MODES), fontsize=8, frameon=False)
    ax.set_title("Mode over the 10 s before the push: classic DEP through the body vs short-circuit DEP, the rule "
                 "alone\n"
                 "(C0 = I: random x0; C0 = 0: the body's start; zero → rest, period-2 → oscillation)", fontsize=9)


def _times(study: BodyStudy, runs, row: dict) -> list[float]:
    return [r.pushes[0].recovery_s for r, label in zip(runs, study.labels)
            if label["plane"] == row["plane"] and label["kappa"] == row["kappa"] and r.pushes
            and r.pushes[0].recovery_s is not None]


def _recoveries(ax, study: BodyStudy) -> None:
    """Each run's recovery time [s]: pushed runs as filled dots left, their unpushed controls
    hollow right, medians as bars; above, the counts of both."""
    rows = study.summary_rows()
    rng = np.random.default_rng(0)  # horizontal jitter of the dots only
    for k, row in enumerate(rows):
        colour = "#08519c" if row["plane"] == "xz" else "#e6550d"
        for times, centre, face in ((_times(study, study.runs, row), k - 0.18, colour),
                                    (_times(study, study.controls, row), k + 0.18, "none")):
            if times:
                ax.plot(centre + rng.uniform(-0.1, 0.1, len(times)), times, "o", color=colour, markerfacecolor=face,
                        markersize=3.5, alpha=0.75)
                ax.plot([centre - 0.14, centre + 0.14], [float(np.median(times))] * 2, color="black", linewidth=1.5)
        control = row["control"]
        ax.text(k, 1.0, f"push: {row['recovered']} rec.\n{row['new_mode']} new, {row['undecided']} und.\n"
                f"none: {control['recovered']} rec.\n{control['new mode']} new, {control['undecided']} und.",
                ha="center", va="bottom", fontsize=6, transform=ax.get_xaxis_transform())
    ax.set_xticks(range(len(rows)), [f"{'x–z' if r['plane'] == 'xz' else 'x–y'}\nκ = {r['kappa']:g}" for r in rows],
                  fontsize=8)
    ax.set_xlim(-0.6, len(rows) - 0.4)
    ax.set_ylim(bottom=0)
    ax.set_ylabel("recovery time after the push's end [s]")
    push = study.push
    joint = study.runs[0].joint_names[push.joint] if study.runs else f"joint {push.joint}"
    ax.set_title(f"Recovery from a push of {push.torque:g} N m on {joint} for {push.duration:g} s "
                 f"at t = {push.time:g} s, of {study.seeds} runs each\n(filled: pushed runs back in their mode; "
                 f"hollow: the same runs unpushed, judged alike; bar: median)", fontsize=9, pad=48)


def body_figure(study: BodyStudy, path: Path, effort: float) -> Path:
    """Mode frequencies (stacked bars) and recovery times, side by side; ``effort``: the servos' [N m]."""
    fig = figure(13.5, 5.6)
    left, right = fig.subplots(1, 2, width_ratios=[1.35, 1])
    _bars(left, study)
    _recoveries(right, study)
    fig.suptitle(f"Classic DEP through a simulated body: the paper's arm with {effort:g} N m servos, "
                 f"{study.seeds} seeds per κ × plane, {study.seconds:g} s runs", fontsize=11)
    return save(fig, path)
