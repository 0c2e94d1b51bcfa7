"""The body experiment's figure: which modes emerged per rule × κ × plane beside the same rule's
without the body (one classifier), and how far each push took a run from its unpushed twin.

Built from plain numbers (:func:`figure_data`), so it is drawn the same from a study in memory or
from the committed ``body.json`` and ``body.csv`` (:func:`data_from_files`), with no run re-done.
"""

from __future__ import annotations

import csv
import json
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
#: How a push ended against its unpushed twin, and its colour.
OUTCOME_COLOURS = {"rejoined": "#2ca02c", "recovered": "#1f77b4", "new mode": "#d62728"}
OUTCOME_NAMES = {"rejoined": "back on its twin's trajectory", "recovered": "back in its twin's mode, off its path",
                 "new mode": "in a new mode"}
#: The bars of each (rule, κ) group: key in a contrast row, tick label, hatch.
COLUMNS = (("body_xz", "body, x–z", None), ("body_xy", "body, x–y", None),
           ("short_circuit_body_start", "no body, body's start", ".."),
           ("short_circuit_identity", "no body, C0 = I", "//"))


def figure_data(study: BodyStudy) -> dict:
    """The numbers the figure draws: the contrast and summary rows, one row per pushed run, the protocol."""
    push = study.push
    runs = [{"rule": label["rule"], "plane": label["plane"], "kappa": float(label["kappa"]),
             "outcome": r.pushes[0].outcome, "peak_q_divergence": float(r.pushes[0].peak_q_divergence)}
            for r, label in zip(study.runs, study.labels) if r.pushes]
    return {"contrast": study.contrast(), "summary": study.summary_rows(), "runs": runs, "seeds": study.seeds,
            "seconds": study.seconds, "push": {"time": push.time, "joint": push.joint, "torque": push.torque,
                                               "duration": push.duration}}


def data_from_files(folder: Path) -> dict:
    """:func:`figure_data` of the study written to ``folder`` (body.json, body.csv)."""
    folder = Path(folder)
    saved = json.loads((folder / "body.json").read_text())
    with open(folder / "body.csv", newline="") as handle:
        runs = [{"rule": row["rule"], "plane": row["plane"], "kappa": float(row["kappa"]), "outcome": row["outcome"],
                 "peak_q_divergence": float(row["peak_q_divergence"])}
                for row in csv.DictReader(handle) if row["outcome"]]
    protocol = saved["protocol"]
    return {"contrast": saved["contrast"], "summary": saved["summary"], "runs": runs, "seeds": protocol["seeds"],
            "seconds": protocol["seconds"], "push": protocol["push"], "effort": protocol["effort"]}


def _bars(ax, data: dict) -> None:
    """Stacked mode counts, one group per (rule, κ): the body in each plane, then the rule without it."""
    from matplotlib.patches import Patch

    seeds = data["seeds"]
    gap = 1.0
    ticks, names = [], []
    for g, row in enumerate(data["contrast"]):
        for c, (key, name, hatch) in enumerate(COLUMNS):
            x = g * (len(COLUMNS) + gap) + c
            bottom = 0
            for mode in MODES:
                n = row.get(key, {}).get(mode, 0)
                if n:
                    ax.bar(x, n, 0.8, bottom=bottom, color=MODE_COLOURS[mode], hatch=hatch, edgecolor="white",
                           linewidth=0.6)
                    ax.text(x, bottom + n / 2, str(n), ha="center", va="center", fontsize=7, color="white")
                bottom += n
            ticks.append(x)
            names.append(name)
        centre = g * (len(COLUMNS) + gap) + (len(COLUMNS) - 1) / 2
        ax.text(centre, 1.01, f"rule {row['rule']}, κ = {row['kappa']:g}", ha="center", va="bottom", fontsize=9,
                transform=ax.get_xaxis_transform())
    ax.set_xticks(ticks, names, fontsize=7, rotation=60, ha="right", rotation_mode="anchor")
    ax.set_ylabel(f"runs (of {seeds} per bar)")
    ax.set_xlabel("per rule and κ: the body in each plane, then the same rule without the body", fontsize=8)
    ax.set_ylim(0, seeds * 1.05)
    ax.legend(handles=[Patch(color=MODE_COLOURS[m], label=m) for m in MODES], loc="upper center",
              bbox_to_anchor=(0.5, -0.34), ncol=len(MODES), fontsize=8, frameon=False,
              title="mode (last 10 s before the push)", title_fontsize=8)
    ax.set_title("Modes through the body beside the same rule without it (one classifier, on joint angles)",
                 fontsize=9, pad=18)


def _divergences(ax, data: dict) -> None:
    """Each pushed run's peak divergence from its unpushed twin [rad], coloured by how it ended."""
    from matplotlib.lines import Line2D

    rng = np.random.default_rng(0)  # horizontal jitter of the dots only
    for k, row in enumerate(data["summary"]):
        mine = [r for r in data["runs"] if (r["rule"], r["plane"], r["kappa"]) == (row["rule"], row["plane"],
                                                                                   float(row["kappa"]))]
        values = np.array([r["peak_q_divergence"] for r in mine])
        for r, jitter in zip(mine, rng.uniform(-0.28, 0.28, len(mine))):
            ax.plot(k + jitter, r["peak_q_divergence"], "o", color=OUTCOME_COLOURS[r["outcome"]], markersize=3.5,
                    alpha=0.8)
        if len(values) > 1 and np.ptp(values) <= 1e-6 * np.max(np.abs(values)):
            # Every run the same number: the dots lie on one another, say so.
            ax.annotate(f"all {len(values)}\nequal", (k, values[0]), xytext=(0, 8), textcoords="offset points",
                        ha="center", va="bottom", fontsize=6.5)
        counts = row["outcomes"]
        for i, (outcome, colour) in enumerate(OUTCOME_COLOURS.items()):
            ax.text(k + (i - 1) * 0.3, 1.01, str(counts.get(outcome, 0)), color=colour, ha="center", va="bottom",
                    fontsize=7.5, fontweight="bold", transform=ax.get_xaxis_transform())
    names = [f"{r['rule']}, κ = {r['kappa']:g}\n{'x–z' if r['plane'] == 'xz' else 'x–y'}" for r in data["summary"]]
    ax.set_xticks(range(len(names)), names, fontsize=7)
    ax.set_xlabel("rule, κ and plane of the runs", fontsize=8)
    ax.set_yscale("log")
    ax.set_ylabel("peak divergence from the unpushed twin, max |Δq| [rad]")
    ax.legend(handles=[Line2D([], [], marker="o", linestyle="", color=c, label=f"{OUTCOME_NAMES[n]}")
                       for n, c in OUTCOME_COLOURS.items()],
              loc="upper center", bbox_to_anchor=(0.5, -0.14), ncol=3, fontsize=7.5, frameon=False,
              title="after the push (numbers above: runs per outcome)", title_fontsize=8)
    push = data["push"]
    ax.set_title(f"Each run pushed {push['torque']:g} N m on joint {push['joint']} for {push['duration']:g} s at "
                 f"t = {push['time']:g} s, against the same run unpushed", fontsize=9, pad=18)


def body_modes_figure(data: dict, effort: float):
    """Mode frequencies (stacked bars) and the pushes' divergences, side by side; ``effort``: the
    servos' limit [N m]. Returns the Figure."""
    fig = figure(14.5, 6.4)
    left, right = fig.subplots(1, 2, width_ratios=[1.35, 1])
    _bars(left, data)
    _divergences(right, data)
    fig.suptitle(f"Plasticity rules through a simulated body: the paper's arm with {effort:g} N m servos, "
                 f"{data['seeds']} seeds per cell, {data['seconds']:g} s runs", fontsize=11)
    return fig


def body_figure(study: BodyStudy, path: Path, effort: float) -> Path:
    """Write :func:`body_modes_figure` of ``study`` to ``path``."""
    return save(body_modes_figure(figure_data(study), effort), path)


def redraw(folder: Path) -> Path:
    """body-modes.png from ``folder``'s body.json and body.csv."""
    data = data_from_files(folder)
    return save(body_modes_figure(data, data["effort"]), Path(folder) / "body-modes.png")
