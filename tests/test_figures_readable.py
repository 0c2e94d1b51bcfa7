"""Figures that read: axis labels present and inside the figure, no suptitle over a title, every
colour bar labelled with its quantity and unit, categorical keys for categories. The figures are
built in memory (each builder returns its Figure) from the committed data or constructed cases."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("matplotlib")

DOCS = Path(__file__).resolve().parents[1] / "docs"


def drawn(fig):
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    FigureCanvasAgg(fig)
    fig.canvas.draw()
    return fig.canvas.get_renderer()


def colour_bars(fig):
    return [ax for ax in fig.axes if hasattr(ax, "_colorbar")]


def plots(fig):
    return [ax for ax in fig.axes if not hasattr(ax, "_colorbar")]


def assert_readable(fig) -> None:
    renderer = drawn(fig)
    box = fig.bbox
    inside = lambda e: e.x0 >= box.x0 - 1 and e.y0 >= box.y0 - 1 and e.x1 <= box.x1 + 1 and e.y1 <= box.y1 + 1  # noqa: E731
    for ax in plots(fig):
        for label in (ax.xaxis.label, ax.yaxis.label):
            assert label.get_text(), f"an axis of {ax.get_title()!r} has no label"
            assert inside(label.get_window_extent(renderer)), f"{label.get_text()!r} is cut by the figure's edge"
    for ax in colour_bars(fig):
        text = ax._colorbar.ax.get_ylabel() or ax._colorbar.ax.get_xlabel()
        assert text and "[" in text, f"colour bar label {text!r} names no unit"
        assert inside(ax.yaxis.label.get_window_extent(renderer)), text
    title = fig._suptitle
    if title is not None:
        top = title.get_window_extent(renderer)
        assert inside(top)
        for ax in plots(fig):
            for t in (ax.title, ax._left_title, ax._right_title):
                if t.get_text():
                    assert not top.overlaps(t.get_window_extent(renderer)), f"suptitle over {t.get_text()!r}"
            assert not top.overlaps(ax.get_window_extent(renderer))


def all_text(fig) -> list[str]:
    from matplotlib.text import Text

    return [t.get_text() for t in fig.findobj(Text)]


# --- the attractor map ----------------------------------------------------------------------------


def small_maps():
    from dep_arm.experiments.attractor_labels import PERIOD2, ROTATION, ZERO
    from dep_arm.experiments.attractors import AttractorMap
    from dep_arm.params import DepParams

    x = np.linspace(-1, 1, 12)
    label = np.full((12, 12), ROTATION, dtype=np.int8)
    label[:4] = PERIOD2
    label[0, 0] = ZERO
    angle = np.where(label == ROTATION, np.linspace(-math.pi, math.pi, 144).reshape(12, 12), np.nan)
    return [AttractorMap(variant=v, params=DepParams(c_reset=v == "c-reset"), C0=np.eye(2), steps=100, window=10,
                         x1=x, x2=x, label=label, angle=angle, settled=np.ones_like(label, dtype=bool), elapsed_s=0.0)
            for v in ("strict", "c-reset")]


def test_the_attractor_map_keys_its_kinds_apart_from_its_angles():
    from matplotlib.colors import to_rgb

    from dep_arm.experiments.attractor_figures import CLASS_COLOURS, CLASS_LABELS, NO_ROTATION, attractor_map_figure

    fig = attractor_map_figure(small_maps())
    assert_readable(fig)
    (legend,) = fig.legends
    assert [t.get_text() for t in legend.get_texts()] == [*CLASS_LABELS.values(), "no rotation (angle panel)"]
    (bar,) = colour_bars(fig)
    assert "rotation angle" in bar.get_ylabel()
    # The angle panels draw only rotations; the cyclic scale holds none of the kinds' colours.
    cmap = bar._colorbar.cmap
    scale = cmap(np.linspace(0, 1, 256))[:, :3]
    for colour in [*CLASS_COLOURS.values(), NO_ROTATION]:
        assert np.min(np.linalg.norm(scale - np.array(to_rgb(colour)), axis=1)) > 0.1, colour
    angle_images = [ax.get_images()[0] for ax in plots(fig)[1::2]]  # right column
    assert len(angle_images) == 2
    for im in angle_images:
        shown = np.ma.filled(im.get_array().astype(float), np.nan)
        assert np.isnan(shown[:4]).all() and np.isfinite(shown[5:]).all()  # period-2 rows blank, rotations drawn


def test_the_committed_attractor_maps_are_read_back_as_the_experiment_wrote_them():
    from dep_arm.experiments.attractor_figures import attractor_map_figure
    from dep_arm.experiments.attractor_files import maps_from_files

    maps = maps_from_files(DOCS / "results")  # checks each map's counts against attractors.json
    assert [m.variant for m in maps] == ["strict", "c-reset", "strict", "c-reset"]
    assert_readable(attractor_map_figure(maps[:2]))


# --- the body experiment ------------------------------------------------------------------------


def test_the_body_figure_has_short_headers_and_says_when_its_dots_coincide():
    from dep_arm.experiments.body_figures import body_modes_figure, data_from_files

    data = data_from_files(DOCS / "results")
    fig = body_modes_figure(data, data["effort"])
    assert_readable(fig)
    texts = all_text(fig)
    assert not [t for t in texts if "rej." in t or "rec." in t]  # no undefined abbreviations
    for ax in plots(fig):
        assert max(label.get_text().count("\n") for label in ax.get_xticklabels()) <= 1
    # The unpushed-rule rows (rule none) end the same for every seed: said, not hidden in one dot.
    def values(row):
        return np.array([r["peak_q_divergence"] for r in data["runs"]
                         if (r["rule"], r["plane"], r["kappa"]) == (row["rule"], row["plane"], row["kappa"])])

    equal = [row for row in data["summary"] if np.ptp(values(row)) <= 1e-6 * np.max(values(row))]
    assert equal and sum("equal" in t for t in texts) == len(equal)


# --- the atlas ----------------------------------------------------------------------------------


def small_summary(blind: bool):
    from dep_arm.sweep.atlas import AtlasSummary

    N, tols = 2, (0.01, 0.02)
    starts = [{"start_u": u, "start_v": v, "start_x": 0.1 * u, "start_y": 0.1 * v, "fraction_0.01": 0.97 + 0.01 * u,
               "median_steps_0.01": 3.0 + (u > 0), "fraction_0.02": 0.999 + 0.0005 * (u > 0),
               "median_steps_0.02": 1.0} for u in range(-N, N + 1) for v in range(-N, N + 1) if u * u + v * v <= 4]
    counts = {}
    for tol in tols:
        grid = np.full((2 * N + 1, 2 * N + 1), -1)
        for s in starts:
            grid[s["start_u"] + N, s["start_v"] + N] = len(starts) - 1
        counts[tol] = grid
    if blind:
        counts[0.01][N + 1, N] = 0
    return AtlasSummary(0.1, tols, starts, N, counts, len(starts))


def test_the_atlas_coverage_figure_shares_one_scale_over_the_eps_panels_and_steps_are_whole():
    from dep_arm.sweep.atlas_figures import coverage_figure

    fig = coverage_figure(small_summary(blind=False))
    assert_readable(fig)
    bars = colour_bars(fig)
    assert len(bars) == 2
    images = [ax.get_images()[0] for ax in plots(fig)]
    assert images[0].norm.vmin == images[1].norm.vmin and images[0].norm.vmax == images[1].norm.vmax == 100
    ticks = bars[1]._colorbar.get_ticks()
    assert np.all(ticks == np.round(ticks)) and "[steps]" in bars[1].get_ylabel()
    assert all("x [m]" in ax.get_xlabel() and "y [m]" in ax.get_ylabel() for ax in plots(fig))


@pytest.mark.parametrize("blind", [False, True])
def test_the_targets_figure_names_blind_spots_only_where_there_are_some(blind):
    from dep_arm.sweep.atlas_figures import targets_figure

    fig = targets_figure(small_summary(blind))
    assert_readable(fig)
    assert len(colour_bars(fig)) == 1
    titles = [ax.get_title() for ax in plots(fig)]
    assert titles[1].startswith("ε = 0.02 m: no blind spot")
    assert titles[0].startswith("ε = 0.01 m: 1 blind spot" if blind else "ε = 0.01 m: no blind spot")
    assert ("no blind spots" in fig._suptitle.get_text()) is not blind
    assert bool(plots(fig)[0].get_legend()) is blind


def test_the_targets_csv_redraws_the_targets_figure_from_the_folder_alone(tmp_path):
    import csv

    from dep_arm.sweep.atlas_figures import write_targets_csv
    from dep_arm.sweep.atlas_files import summary_from_files

    summary = small_summary(blind=True)
    write_targets_csv(summary, tmp_path / "atlas-targets.csv")
    with open(tmp_path / "atlas.csv", "w", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=list(summary.starts[0]))
        writer.writeheader()
        writer.writerows(summary.starts)
    back = summary_from_files(tmp_path, summary.resolution, summary.tolerances)
    assert back.n_starts == summary.n_starts and back.half_cells == summary.half_cells
    for tol in summary.tolerances:
        np.testing.assert_array_equal(back.coverage_counts[tol], summary.coverage_counts[tol])
    assert back.starts[0]["fraction_0.01"] == pytest.approx(summary.starts[0]["fraction_0.01"])


def test_the_committed_atlas_csv_redraws_the_coverage_figure():
    from dep_arm.sweep.atlas_figures import coverage_figure
    from dep_arm.sweep.atlas_files import summary_from_files

    summary = summary_from_files(DOCS / "atlas", 0.05, (0.01, 0.02))
    assert summary.n_starts == 1255
    assert_readable(coverage_figure(summary))
