"""The attractor map's figure (paper Fig. 2B), built from maps in memory (or, through
:mod:`.attractor_files`, from the committed ``attractors.npz`` and ``attractors.json``).

Two colour scales that never share a colour: per map, one panel of the attractor's kind
(a categorical palette: zero matrix, period-2, rotation) and one of the rotation angle of Ĉ, drawn
only on the cells whose attractor is a rotation (a cyclic scale; every other cell light grey).
The paper's one-panel map coloured the angle as a hue and the kinds as two of the same hues (red
was both "zero matrix" and rotation 0, cyan both period-2 and ±π).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from dep_arm.experiments.attractor_labels import PERIOD2, ROTATION, ZERO
from dep_arm.experiments.plotting import figure, save

if TYPE_CHECKING:
    from dep_arm.experiments.attractors import AttractorMap

#: Okabe–Ito colours (distinct for colour-blind readers), one per kind of attractor.
CLASS_COLOURS = {ZERO: "#000000", PERIOD2: "#E69F00", ROTATION: "#56B4E9"}
CLASS_LABELS = {ZERO: "zero matrix (decay)", PERIOD2: "period-2 oscillation", ROTATION: "rotation (angle: right)"}
#: Cells without a rotation in the angle panel.
NO_ROTATION = "#e6e6e6"
#: A cyclic hue scale for the angle (−π and π are the same rotation); it holds no grey, so the
#: cells without a rotation stand out.
ANGLE_SATURATION, ANGLE_VALUE = 0.85, 0.92


def _title(m) -> str:
    counts = m.counts()
    share = {name: 100 * counts[name] / m.cells for name in counts}
    variant = "C reset at t = 2 (Pinneri & Martius 2018)" if m.params.c_reset else "strict DEP"
    return (f"{variant}: zero {share['zero']:.1f} %, period-2 {share['period-2']:.1f} %, "
            f"rotation {share['rotation']:.1f} %")


def attractor_map_figure(maps: list[AttractorMap]):
    """One row per map (strict above, C reset below, as in the paper): the kind of attractor
    (categorical) and the rotation angle where there is a rotation (cyclic). Returns the Figure."""
    from matplotlib.colors import ListedColormap, Normalize
    from matplotlib.patches import Patch

    fig = figure(11.5, 5.0 * len(maps) + 1.2)
    axes = np.atleast_2d(fig.subplots(len(maps), 2))
    codes = sorted(CLASS_COLOURS)
    kinds = ListedColormap([CLASS_COLOURS[c] for c in codes])
    angle_image = None
    for (kind_ax, angle_ax), m in zip(axes, maps):
        extent = (m.x1[0], m.x1[-1], m.x2[0], m.x2[-1])
        kind_ax.imshow(np.searchsorted(codes, m.label), origin="lower", extent=extent, interpolation="nearest",
                       cmap=kinds, vmin=-0.5, vmax=len(codes) - 0.5)
        kind_ax.set_title(f"{_title(m)}\nkind of attractor", fontsize=9)
        angle = np.where(m.label == ROTATION, m.angle, np.nan)
        cmap = _angle_cmap()
        angle_image = angle_ax.imshow(angle, origin="lower", extent=extent, interpolation="nearest", cmap=cmap,
                                      norm=Normalize(-math.pi, math.pi))
        angle_ax.set_title("rotation angle of Ĉ where the attractor is a rotation\n(grey: no rotation)", fontsize=9)
        for ax in (kind_ax, angle_ax):
            ax.set_xlabel("initial $x_1$")
            ax.set_ylabel("initial $x_2$")
            ax.set_aspect("equal")
    bar = fig.colorbar(angle_image, ax=axes[:, 1].tolist(), shrink=0.8, pad=0.02)
    bar.set_ticks([-math.pi, -math.pi / 2, 0, math.pi / 2, math.pi], labels=["−π", "−π/2", "0", "π/2", "π"])
    bar.set_label("rotation angle of Ĉ, atan2(Ĉ₁₀ − Ĉ₀₁, Ĉ₀₀ + Ĉ₁₁) [rad]")
    fig.legend(handles=[Patch(color=CLASS_COLOURS[c], label=CLASS_LABELS[c]) for c in codes]
               + [Patch(facecolor=NO_ROTATION, edgecolor="#999999", label="no rotation (angle panel)")],
               loc="outside lower center", ncol=4, fontsize=9, title="kind of attractor", title_fontsize=9)
    m = maps[0]
    fig.suptitle(f"Attractor map (cf. paper Fig. 2B): C0 = {np.round(m.C0, 3).tolist()}, {m.steps} steps, "
                 f"κ = {m.params.kappa:g}, τ = {m.params.tau:g}, zero initial velocities", fontsize=11)
    return fig


def _angle_cmap():
    from matplotlib.colors import ListedColormap, hsv_to_rgb

    hue = np.linspace(0.0, 1.0, 256, endpoint=False)
    colours = hsv_to_rgb(np.stack([hue, np.full(256, ANGLE_SATURATION), np.full(256, ANGLE_VALUE)], -1))
    return ListedColormap(colours).with_extremes(bad=NO_ROTATION)


def save_attractor_map(maps: list[AttractorMap], path: Path) -> Path:
    return save(attractor_map_figure(maps), path)
