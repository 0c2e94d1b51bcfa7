"""Names and colours every dep_arm recording shares: timelines, series aggregation, palette, entity names."""

from __future__ import annotations

STEP = "step"
SEARCH_STEP = "search_step"
#: Simulated time [s] of a body recording, beside its `step` (control tick) timeline.
TIME = "time"
#: How every line series is aggregated when zoomed out (see _scalar_series).
SERIES_AGGREGATION = "MinMax"

# Colours (sRGB). Rerun ignores alpha on lines, so "faint" is a darker colour on the dark background.
_PATH = (60, 190, 150)
_CURRENT = (255, 205, 40)
_START = (200, 200, 200)
_TARGET = (230, 60, 230)
_BAND = (100, 45, 100)
_HIT = (90, 230, 90)
_BEST = (255, 120, 40)
_DEP_PATH = (100, 150, 255)
_BOUNDS = (90, 90, 90)
_CANDIDATE = (70, 70, 80)
_CANDIDATE_HIT = (60, 140, 60)
_SEARCH = (70, 170, 70)
#: The perturbed rollouts of --robust: those that succeed too, and those that fail.
_FAN_OK = (90, 210, 240)
_FAN_FAIL = (235, 75, 60)
#: The metre scale's grid lines and labels in the top-down and DEP views.
_SCALE = (75, 75, 80)
_SCALE_TEXT = (170, 170, 170)
_PALETTE = [(31, 119, 180), (255, 127, 14), (44, 160, 44), (214, 39, 40), (148, 103, 189),
            (140, 86, 75), (227, 119, 194), (127, 127, 127), (188, 189, 34), (23, 190, 207)]

#: Steps of end-effector trail in the arm view of a reach (a circle shows one rotation).
TRAIL_STEPS = 25

#: Height above an x-y planar arm at which the target, ε ring and hit are drawn, so that the links
#: (a few cm thick) never hide them [m]. Their x, y are exact.
MARKER_LIFT = 0.05


def entry_name(i: int, j: int, n: int) -> str:
    """The entity name of entry (i, j) of an n × n matrix (C, Ĉ): "01", or "0_1" beyond 10 joints."""
    return f"{i}{j}" if n <= 10 else f"{i}_{j}"
