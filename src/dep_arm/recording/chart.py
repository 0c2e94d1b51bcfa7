"""The search chart: each tried candidate's best error against its grid position, drawn as static
geometry in a 2D view.

Rerun's time series views plot against the time panel's timeline only (rerun#6828), and a search
recording opens on the rollout's ``step``; a bar chart has no axis names, no log scale and no line
for ε. So the chart is drawn: points, a labelled ε line, the solution (or best) marked, axes with
ticks, on a log₁₀ error axis, visible whatever the timeline.
"""

from __future__ import annotations

import math

import numpy as np

from dep_arm.recording.style import _BOUNDS, _CANDIDATE_HIT, _CURRENT, _SEARCH, _TARGET

#: Chart size in view units: x spans [0, WIDTH], the log error axis [0, HEIGHT] (y down on screen).
WIDTH, HEIGHT = 3.2, 1.0


def decades(best: np.ndarray, tolerance: float) -> tuple[int, int]:
    """(low, high) powers of ten that hold every finite best error and ε."""
    finite = best[np.isfinite(best) & (best > 0)]
    values = np.concatenate([finite, [tolerance]]) if len(finite) else np.array([tolerance])
    return int(math.floor(math.log10(values.min()))), int(math.ceil(math.log10(values.max()) + 1e-12))


def _nice_step(n: int) -> int:
    raw = max(1, n) / 5
    power = 10 ** math.floor(math.log10(raw))
    return max(1, int(next(m * power for m in (1, 2, 2.5, 5, 10) if m * power >= raw)))


def chart_geometry(best: np.ndarray, hit: np.ndarray, tolerance: float, unit: str,
                   marked: int | None, marked_label: str) -> dict:
    """Everything the chart draws, as arrays in view coordinates (x right, y down), by part.

    Args:
        best: each candidate's best error, (K,); non-finite ones are left out.
        hit: each candidate's hit step or -1, (K,).
        tolerance: ε, drawn as a line.
        unit: the error's unit, for the axis name.
        marked: 1-based candidate marked (the solution, or the best when none), or None.
    """
    best = np.asarray(best, dtype=float)
    k = len(best)
    low, high = decades(best, tolerance)
    span = max(high - low, 1)

    def x_of(index):
        return WIDTH * (np.asarray(index, dtype=float) - 1) / max(k - 1, 1)

    def y_of(value):
        return HEIGHT * (high - np.log10(value)) / span

    ok = np.isfinite(best) & (best > 0)
    index = np.arange(1, k + 1)
    points = np.stack([x_of(index[ok]), y_of(best[ok])], axis=1) if ok.any() else np.zeros((0, 2))
    colours = np.where(hit[ok, None] >= 0, np.asarray(_CANDIDATE_HIT), np.asarray(_SEARCH)).astype(np.uint8)
    every = max(1, math.ceil(span / 4))  # at most ~5 labelled decades: a short view has no room for more
    powers = np.arange(high, low - 1, -every)
    step = _nice_step(k)
    x_ticks = [t for t in range(0, k + 1, step) if t >= 1] or [1]
    if 1 not in x_ticks:
        x_ticks = [1, *x_ticks]
    parts = {
        "points": (points, colours),
        "tolerance": np.array([[0.0, y_of(tolerance)], [WIDTH, y_of(tolerance)]]),
        "tolerance_label": (np.array([[WIDTH * 0.1, y_of(tolerance) - 0.07]]), f"ε = {tolerance:g} {unit}"),
        "axes": np.array([[0.0, 0.0], [0.0, HEIGHT], [WIDTH, HEIGHT]]),
        "x_ticks": (np.stack([x_of(x_ticks), np.full(len(x_ticks), HEIGHT + 0.02)], axis=1), [str(t) for t in x_ticks]),
        "y_ticks": (np.stack([np.full(len(powers), -0.15), y_of(10.0 ** powers)], axis=1),
                    [f"1e{p}" for p in powers]),
        "x_name": (np.array([[WIDTH / 2, HEIGHT + 0.16]]), "candidate (grid order = search step)"),
        "y_name": (np.array([[0.0, -0.12]]), f"best error [{unit}], log scale"),
    }
    if marked is not None and 1 <= marked <= k and ok[marked - 1]:
        parts["marked"] = (np.array([[x_of(marked), y_of(best[marked - 1])]]), marked_label)
    return parts


def log_chart(rec, entity: str, parts: dict) -> None:
    """Log :func:`chart_geometry`'s parts under ``entity`` (static)."""
    import rerun as rr

    ui = rr.components.Radius.ui_points
    points, colours = parts["points"]
    rec.log(f"{entity}/candidates", rr.Points2D(points, colors=colours, radii=ui(2.0)), static=True)
    rec.log(f"{entity}/axes", rr.LineStrips2D([parts["axes"]], colors=[_BOUNDS], radii=ui(1.0)), static=True)
    rec.log(f"{entity}/tolerance", rr.LineStrips2D([parts["tolerance"]], colors=[_TARGET], radii=ui(1.5)),
            static=True)
    for name, colour in (("tolerance_label", _TARGET), ("x_ticks", _BOUNDS), ("y_ticks", _BOUNDS),
                         ("x_name", _BOUNDS), ("y_name", _BOUNDS)):
        at, labels = parts[name]
        labels = [labels] if isinstance(labels, str) else labels
        rec.log(f"{entity}/{name}", rr.Points2D(at, labels=labels, colors=[colour], radii=ui(0.5),
                                                show_labels=True), static=True)
    if "marked" in parts:
        at, label = parts["marked"]
        rec.log(f"{entity}/marked", rr.Points2D(at, labels=[label], colors=[_CURRENT], radii=ui(6.0),
                                                show_labels=True), static=True)


def chart_bounds() -> tuple[list[float], list[float]]:
    """(x range, y range) of the view that shows the whole chart with its labels."""
    return [-0.35, WIDTH + 0.45], [-0.2, HEIGHT + 0.3]
