"""Shared drawing for the experiments' figures in the style of the paper's Figs 2, 5, 6 and 7
(matplotlib, PNG). Each experiment module draws its own figures with these.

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
    from dep_arm.experiments.study import SearchStudy
    from dep_arm.kinematics import Arm
    from dep_arm.search.result import SearchResult

DPI = 110
START = "#2ca02c"
TARGET = "#d62728"
ARM = "#555555"
#: Bright red for the zero matrix and cyan for period-2 (paper Fig. 2B).
ZERO_RGB = (1.0, 0.0, 0.0)
PERIOD2_RGB = (0.0, 1.0, 1.0)


def figure(width: float, height: float):
    from matplotlib.figure import Figure

    return Figure(figsize=(width, height), dpi=DPI, layout="constrained")


def save(fig, path: Path) -> Path:
    path = Path(path)
    fig.savefig(path, dpi=DPI, bbox_inches="tight", pad_inches=0.15)
    return path


def time_path(ax, points: np.ndarray, *, linewidth: float = 1.2, zorder: int = 2):
    """A 2-D path coloured light → dark blue over time (paper Figs 5, 6)."""
    from matplotlib.collections import LineCollection
    from matplotlib.colors import Normalize

    points = np.asarray(points, dtype=float)[:, :2]
    if len(points) < 2:
        ax.plot(points[:, 0], points[:, 1], "o", color="#08306b")
        return None
    segments = np.stack([points[:-1], points[1:]], axis=1)
    lines = LineCollection(segments, cmap=blues(), norm=Normalize(0, len(segments) - 1),
                           linewidth=linewidth, zorder=zorder)
    lines.set_array(np.arange(len(segments)))
    ax.add_collection(lines)
    ax.plot(*points[-1], "o", color="#08306b", markersize=4, zorder=zorder + 1)
    return lines


def blues():
    from matplotlib import colormaps
    from matplotlib.colors import ListedColormap

    return ListedColormap(colormaps["Blues"](np.linspace(0.25, 1.0, 256)))


def time_colorbar(fig, ax, lines, steps: int, label: str = "DEP step") -> None:
    if lines is None:
        return
    bar = fig.colorbar(lines, ax=ax, shrink=0.8, pad=0.01)
    bar.set_ticks([0, max(steps - 1, 0)])
    bar.set_ticklabels(["0", f"{steps}"])
    bar.set_label(label)


def plane_axes(arm: Arm):
    """Two in-plane axes (3,) for plotting positions of a planar arm (x, y for the default)."""
    plane = arm.plane
    if plane is None or abs(plane[1][2]) > 0.9:
        return np.array([1.0, 0.0, 0.0]), np.array([0.0, 1.0, 0.0])
    normal = plane[1]
    u = np.cross(normal, [0.0, 0.0, 1.0])
    u /= np.linalg.norm(u)
    return u, np.cross(normal, u)


def project(arm: Arm, points) -> np.ndarray:
    u, v = plane_axes(arm)
    p = np.asarray(points, dtype=float).reshape(-1, 3) - arm.base_axis[0]
    return np.stack([p @ u, p @ v], axis=1)


def arm_polyline(arm: Arm, theta: np.ndarray) -> np.ndarray:
    """Joint origins and the end effector at θ, projected, (joints + 2, 2)."""
    import pinocchio as pin

    data = arm.model.createData()
    pin.framesForwardKinematics(arm.model, data, arm.theta_to_q(theta))
    points = [data.oMi[j].translation for j in range(1, arm.model.njoints)]
    points.append(arm.fk(theta))
    return project(arm, np.vstack([arm.base_axis[0], *points]))


def workspace(ax, arm: Arm) -> None:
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


def dep_axes(ax) -> None:
    ax.plot([-1, 1, 1, -1, -1], [-1, -1, 1, 1, -1], color="#bbbbbb", linewidth=0.8, zorder=0)
    ax.set_xlim(-1.1, 1.1)
    ax.set_ylim(-1.1, 1.1)
    ax.set_aspect("equal")
    ax.set_xlabel("$x_1$")
    ax.set_ylabel("$x_2$")


def search_progress(ax, r: SearchResult, unit: str) -> None:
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


def steps_text(steps: int) -> str:
    return f"{steps} step" + ("" if steps == 1 else "s")


def width(steps: int) -> float:
    """Thinner lines for long paths, so a limit cycle's many turns stay readable."""
    return 1.4 if steps < 100 else (0.8 if steps < 1000 else 0.5)


def ring(centre, radius: float):
    from matplotlib.patches import Circle

    return Circle(tuple(centre), radius, fill=False, color=TARGET, linewidth=0.8, zorder=4)


def steps_matrix(ax, fig, study: SearchStudy, rows: str, cols: str, row_title: str, col_title: str) -> None:
    n_rows = max(label[rows] for label in study.labels) + 1
    n_cols = max(label[cols] for label in study.labels) + 1
    grid = np.full((n_rows, n_cols), np.nan)
    for label, r in zip(study.labels, study.trials):
        grid[label[rows], label[cols]] = r.search_steps if r.found else np.nan
    image = ax.imshow(grid, cmap="viridis", vmin=1, vmax=len(study.trials[0].grid), origin="upper")
    for (i, j), v in np.ndenumerate(grid):
        ax.text(j, i, "×" if np.isnan(v) else f"{int(v)}", ha="center", va="center", fontsize=6.5,
                color="red" if np.isnan(v) else text_colour(image, v))
    ax.set_xticks(range(n_cols))
    ax.set_yticks(range(n_rows))
    ax.set_xlabel(col_title)
    ax.set_ylabel(row_title)
    fig.colorbar(image, ax=ax, shrink=0.8, label="search steps (× = not found)")


def text_colour(image, value: float) -> str:
    """Black on light cells, white on dark ones."""
    r, g, b, _ = image.cmap(image.norm(value))
    return "black" if 0.299 * r + 0.587 * g + 0.114 * b > 0.5 else "white"


def attractor_colours_for_angles(angles: np.ndarray) -> np.ndarray:
    from matplotlib.colors import hsv_to_rgb

    hue = np.mod(angles / (2 * math.pi), 1.0)
    return hsv_to_rgb(np.stack([hue, np.full_like(hue, 0.85), np.full_like(hue, 0.95)], axis=-1))
