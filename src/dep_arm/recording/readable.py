"""What makes a recording read at a glance: y ranges whose ticks the viewer labels, colour keys in
view titles (in place of legends that cover the data), and metre scales drawn where rerun's 3D and
2D views have no axis ticks.

Rerun's plots (egui_plot) put y ticks at powers of ten only and label a tick only when it lies
at least ~20 px from the next one. A torque range of ±45 N m in a 150 px plot puts its 10 N m ticks
14 px apart (no labels) and its 100 N m ticks outside but for 0: the plot reads "0" and nothing
else. :func:`readable_range` picks the range from the decade whose ticks fit.

Rerun 0.41's spatial views draw no axis ticks at all, so :func:`scale_geometry` draws a light
grid and labelled ticks as ordinary line strips and points in the data's own units.
"""

from __future__ import annotations

import math

import numpy as np

#: Labelled ticks a plot of the default layouts holds at most: its plot area is ≥ ~170 px high in a
#: 1600 × 900 window, so 8 intervals are ≥ 21 px high.
MAX_TICKS = 8

#: Names of the colours of style._PALETTE, in order (matplotlib's tab10).
PALETTE_NAMES = ("blue", "orange", "green", "red", "purple", "brown", "pink", "grey", "olive", "cyan")


def tick_step(low: float, high: float, max_ticks: int = MAX_TICKS) -> float:
    """The smallest power of ten of which at most ``max_ticks`` intervals span [low, high]: the
    finest ticks the viewer labels there."""
    span = max(high - low, 1e-12 * max(abs(low), abs(high), 1.0))
    step = 10.0 ** math.floor(math.log10(span / max_ticks))
    while span / step > max_ticks + 1e-9:
        step *= 10.0
    return step


def readable_range(values, *, include: tuple[float, ...] = (), max_ticks: int = MAX_TICKS,
                   pad: float = 0.05) -> tuple[float, float]:
    """A y range that holds every finite value of ``values`` (and of ``include``) with a margin of
    ``pad`` of its height, on which the viewer labels at least two ticks: where fewer than two
    ticks of :func:`tick_step` fall inside, it is widened to the nearest ticks (and 4 % more, so
    the end labels are not cut by the plot's edge)."""
    values = np.concatenate([np.ravel(np.asarray(values, dtype=float)), np.asarray(include, dtype=float)])
    finite = values[np.isfinite(values)]
    if not len(finite):
        return (-1.0, 1.0)
    low, high = float(finite.min()), float(finite.max())
    if high - low < 1e-9 * max(abs(low), abs(high), 1.0):  # a constant: half a unit either side
        half = max(abs(low), 1.0) * 0.5
        low, high = low - half, high + half
    margin = pad * (high - low)
    low, high = low - margin, high + margin
    step = tick_step(low, high, max_ticks)
    if math.floor(high / step + 1e-9) - math.ceil(low / step - 1e-9) + 1 < 2:
        low, high = min(low, math.floor(low / step + 1e-9) * step), max(high, math.ceil(high / step - 1e-9) * step)
        margin = 0.04 * (high - low)
        low, high = low - margin, high + margin
    return (low, high)


def labelled_ticks(low: float, high: float, max_ticks: int = MAX_TICKS) -> list[float]:
    """The ticks the viewer labels on ``(low, high)`` from :func:`readable_range` (for tests)."""
    step = tick_step(low, high, max_ticks)
    first, last = math.ceil(low / step - 1e-9), math.floor(high / step + 1e-9)
    return [k * step for k in range(first, last + 1)]


def colour_key(names, colours=None) -> str:
    """"a blue, b orange, …": the series of a plot by the colour they are drawn in (the palette's
    order unless ``colours``, names of colours, is given)."""
    colours = colours or [PALETTE_NAMES[i % len(PALETTE_NAMES)] for i in range(len(names))]
    return ", ".join(f"{n} {c}" for n, c in zip(names, colours))


def scale_geometry(low, high, step: float | None = None, unit: str = "m") -> dict:
    """A light grid over the rectangle ``low``–``high`` (x, y) and labels at its left and bottom
    edges every ``step`` (default: a round step giving 2–5 intervals), in the data's units.

    Returns: {"lines": list of (2, 2) segments, "labels": (k, 2) positions, "texts": k strings,
    "step": the step}."""
    low, high = np.asarray(low, dtype=float)[:2], np.asarray(high, dtype=float)[:2]
    span = float(np.max(high - low))
    if step is None:  # the smallest round step (1, 2 or 5 × 10^k) giving at most 5 intervals
        base = 10.0 ** math.floor(math.log10(max(span, 1e-9) / 5))
        step = next(m * base for m in (1, 2, 5, 10) if span / (m * base) <= 5 + 1e-9)
    first = np.floor(low / step + 1e-9) * step
    last = np.ceil(high / step - 1e-9) * step
    xs = np.arange(first[0], last[0] + step / 2, step)
    ys = np.arange(first[1], last[1] + step / 2, step)
    lines = [np.array([[x, ys[0]], [x, ys[-1]]]) for x in xs] + [np.array([[xs[0], y], [xs[-1], y]]) for y in ys]
    decimals = max(0, -math.floor(math.log10(step) + 1e-9))
    text = f"{{:.{decimals}f}}"
    below = ys[0] - 0.06 * (ys[-1] - ys[0] or 1.0)
    left = xs[0] - 0.08 * (xs[-1] - xs[0] or 1.0)
    labels = [[x, below] for x in xs] + [[left, y] for y in ys]
    texts = [text.format(x + 0.0) + (f" {unit}" if unit and k == len(xs) - 1 else "") for k, x in enumerate(xs)]
    texts += [text.format(y + 0.0) + (f" {unit}" if unit and k == len(ys) - 1 else "") for k, y in enumerate(ys)]
    return {"lines": lines, "labels": np.array(labels), "texts": texts, "step": step}
