"""DEP alone (no arm): batched rollouts, an attractor classifier and the map of paper Fig. 2B.

Every run starts from the convention of DESIGN.md §1, x^{-1} = x^0 = x^1 = x0 (zero initial
velocities) and C^0 = C0, and is rolled out for ``steps`` DEP steps.

The runs (:func:`dep_tails`) go through the engine: the paper's two neurons, many runs side by
side in SIMD lanes, stepped by the engine's one DEP step (:mod:`dep_arm.engine.simd.dep_only`),
which reproduces the reference stepper :func:`dep_arm.dep.dep_step` bit for bit (tested).

Classification of a run (thresholds are in :class:`Thresholds`, documented there):

* ``zero``: the system decayed, x → 0 (or Ĉ → 0);
* ``period-2``: x^{t} ≈ x^{t-2} and x^{t} ≉ x^{t-1} over the last steps;
* ``rotation``: everything else, coloured by the rotation angle of Ĉ averaged over the last
  ``window`` steps, ``atan2(Ĉ10 − Ĉ01, Ĉ00 + Ĉ11)`` [rad] (for Ĉ = s·R(φ) this is φ; the
  average removes the phase wobble Ĉ has on a rotation whose angle does not divide 2π).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import NamedTuple

import numpy as np

from dep_arm.checks import check_integer
# Class codes of :func:`classify` (shared with the basin measures).
from dep_arm.experiments.attractor_labels import CLASS_NAMES, PERIOD2, ROTATION, ZERO  # noqa: F401
from dep_arm.experiments.study import Outcome
# The reference's own tanh (dep.tanh), so the kernel follows it if it ever changes.
from dep_arm.errors import ParameterError
from dep_arm.params import DepParams


#: C0 of the attractor map. The paper does not give its C0 (Pinneri & Martius (2018) held
#: "all initial values constant except x1, x2"); the identity is DEP's neutral start (each
#: neuron feeds back on itself). With it the C-reset map shows basins of attraction (with a
#: four-fold symmetry) and the strict map has none (every run ends in period-2), as the paper
#: reports. :data:`CONTRAST_MAP_C0` shows that a strict map has structure for other C0.
DEFAULT_MAP_C0 = ((1.0, 0.0), (0.0, 1.0))
#: A C0 of the search grid (position 3173 in grid order: [[5, −5], [1, 1]]/7) whose strict map
#: reaches all three kinds of attractor, in regions.
CONTRAST_MAP_C0 = tuple(tuple(float(v) for v in row) for row in np.linspace(-1.0, 1.0, 8)[[[6, 1], [4, 4]]])
DEFAULT_MAP_STEPS = 5000
DEFAULT_RESOLUTION = 200
DEFAULT_WINDOW = 100
DEFAULT_KEEP = 8


# --------------------------------------------------------------------------- kernel


class Tails(NamedTuple):
    """The end of N DEP runs of ``steps`` steps.

    Attributes:
        x: x^{t+1} (the newest output) at the last ``keep`` steps, oldest first, (N, keep, 2);
            with keep = steps + 1, the whole path from t = 0.
        C, C_hat: C^T and Ĉ^T at the last step T, (N, 2, 2).
        C_hat_mean: Ĉ averaged over steps T − window + 1 … T, (N, 2, 2).
        C_hat_mean_before: Ĉ averaged over the ``window`` steps before those, (N, 2, 2).
    """

    x: np.ndarray
    C: np.ndarray
    C_hat: np.ndarray
    C_hat_mean: np.ndarray
    C_hat_mean_before: np.ndarray


def dep_tails(x0s, C0s, params: DepParams, steps: int, keep: int = DEFAULT_KEEP,
              window: int = DEFAULT_WINDOW) -> Tails:
    """Roll out N two-neuron DEP systems from x0s (N, 2) and C0s (N, 2, 2) or one C0 (2, 2).

    Args:
        steps: DEP steps per run, ≥ 1 [steps].
        keep: how many of the last outputs to return, 1 … steps + 1.
        window: steps averaged into ``C_hat_mean`` (and ``C_hat_mean_before``), 1 … steps // 2.
    """
    x0s = np.ascontiguousarray(x0s, dtype=np.float64)
    if x0s.ndim != 2 or x0s.shape[1] != 2:
        raise ParameterError("x0s", x0s.shape, "must have shape (N, 2): the map is of the paper's two neurons")
    C0s = np.asarray(C0s, dtype=np.float64)
    if C0s.shape == (2, 2):
        C0s = np.broadcast_to(C0s, (len(x0s), 2, 2))
    if C0s.shape != (len(x0s), 2, 2):
        raise ParameterError("C0s", C0s.shape, f"must have shape (2, 2) or ({len(x0s)}, 2, 2)")
    steps = check_integer("steps", steps, 1)
    keep = check_integer("keep", keep, 1)
    window = check_integer("window", window, 1)
    if keep > steps + 1:
        raise ParameterError("keep", keep, f"must be at most steps + 1 = {steps + 1}")
    if 2 * window > steps:
        raise ParameterError("window", window, f"must be at most steps // 2 = {steps // 2}")
    from dep_arm._interrupt import interruptible

    from dep_arm.engine.simd.dep_only import dep_tails_kernel

    return Tails(*interruptible(dep_tails_kernel, x0s, np.ascontiguousarray(C0s), params.tau, params.kappa, params.rho,
                                params.h, params.c_reset, steps, keep, window))


#: Largest attractor map side (runs = side²): their tails are kept in memory.
MAX_MAP_RESOLUTION = 1000


# --------------------------------------------------------------------------- classifier


@dataclass(frozen=True)
class Thresholds:
    """Where the classifier draws its lines (DEP units, |x| ≤ 1).

    Attributes:
        zero_x: a run whose |x_i| stayed below this over the kept tail decayed ("zero").
        zero_c_hat: ... as did one whose ‖Ĉ‖_F / kappa is below this (C has fallen below rho).
        same: x^{t} ≈ x^{t-2} when every component differs by less than this.
        moving: x^{t} ≉ x^{t-1} when some component differs by more than this.
        settled: a rotation whose angle moved less than this [rad] between the last two
            windows, and whose x moved by more than ``moving`` at every kept step, counts as
            settled (reported, not used to classify).
    """

    zero_x: float = 1e-6
    zero_c_hat: float = 1e-3
    same: float = 1e-6
    moving: float = 1e-3
    settled: float = 0.01


class Classes(NamedTuple):
    """Per run: ``label`` (ZERO, PERIOD2 or ROTATION), ``angle`` of the averaged Ĉ [rad] in
    (−π, π] (NaN unless a rotation), and ``settled`` (see :class:`Thresholds`; True off rotations)."""

    label: np.ndarray
    angle: np.ndarray
    settled: np.ndarray


def rotation_angle(C_hat: np.ndarray) -> np.ndarray:
    """atan2(Ĉ10 − Ĉ01, Ĉ00 + Ĉ11) of (..., 2, 2) matrices [rad]; φ for Ĉ = s·R(φ)."""
    C_hat = np.asarray(C_hat, dtype=float)
    return np.arctan2(C_hat[..., 1, 0] - C_hat[..., 0, 1], C_hat[..., 0, 0] + C_hat[..., 1, 1])


def classify(tails: Tails, params: DepParams, thresholds: Thresholds | None = None) -> Classes:
    """Label each run zero / period-2 / rotation (module docstring; thresholds documented)."""
    th = thresholds or Thresholds()
    x = tails.x
    if x.shape[1] < 3:
        raise ParameterError("keep", x.shape[1], "must be ≥ 3 to tell period-2 from a rotation")
    amplitude = np.abs(x).max(axis=(1, 2))
    c_hat_norm = np.sqrt((tails.C_hat**2).sum(axis=(1, 2))) / params.kappa
    zero = (amplitude < th.zero_x) | (c_hat_norm < th.zero_c_hat)
    two_back = np.abs(x[:, 2:] - x[:, :-2]).max(axis=(1, 2))
    one_back = np.abs(x[:, 1:] - x[:, :-1]).max(axis=2).min(axis=1)
    period2 = ~zero & (two_back < th.same) & (one_back > th.moving)
    label = np.where(zero, ZERO, np.where(period2, PERIOD2, ROTATION)).astype(np.int8)
    angle = rotation_angle(tails.C_hat_mean)
    before = rotation_angle(tails.C_hat_mean_before)
    drift = np.abs(np.angle(np.exp(1j * (angle - before))))
    rotation = label == ROTATION
    # A rotation has settled when its angle has stopped drifting and x keeps moving (a run
    # creeping towards a non-zero fixed point is neither, and its "angle" means nothing yet).
    settled = ~rotation | ((drift < th.settled) & (one_back > th.moving))
    return Classes(label, np.where(rotation, angle, np.nan), settled)


# --------------------------------------------------------------------------- the map (Fig. 2B)

#: Rotation angles closer than this [rad] count as one attractor in the tables.
ANGLE_BIN = 0.05


@dataclass(frozen=True)
class AttractorMap:
    """Where DEP ends up, over initial (x1, x2) on a square grid, C0 fixed (paper Fig. 2B).

    Attributes:
        variant: "strict" (the DEP equations) or "c-reset" (C zeroed at t = 2).
        params: the DEP parameters (``c_reset`` matches the variant).
        C0: the initial weights, (2, 2).
        steps: DEP steps per run [steps]; window: steps averaged for the angle [steps].
        x1, x2: the grid's initial values, (R,) each; the maps are indexed [x2 index, x1 index].
        label: ZERO, PERIOD2 or ROTATION, (R, R) int8.
        angle: rotation angle of the averaged Ĉ [rad], NaN where not a rotation, (R, R).
        settled: the angle moved < Thresholds.settled over the last window (True off rotations), (R, R).
        elapsed_s: time of the rollouts [s].
    """

    variant: str
    params: DepParams
    C0: np.ndarray
    steps: int
    window: int
    x1: np.ndarray
    x2: np.ndarray
    label: np.ndarray
    angle: np.ndarray
    settled: np.ndarray
    elapsed_s: float
    thresholds: Thresholds = field(default_factory=Thresholds)

    @property
    def cells(self) -> int:
        return self.label.size

    def counts(self) -> dict[str, int]:
        return {name: int((self.label == code).sum()) for code, name in CLASS_NAMES.items()}

    def attractors(self) -> list[dict]:
        """The distinct attractors and how many cells reach each: zero, period-2, and each
        rotation angle (binned to ANGLE_BIN rad), most frequent first."""
        rows = [{"label": "zero", "angle": None, "cells": self.counts()["zero"]},
                {"label": "period-2", "angle": None, "cells": self.counts()["period-2"]}]
        angles = self.angle[self.label == ROTATION]
        bins, cells = np.unique(np.round(angles / ANGLE_BIN).astype(int), return_counts=True)
        rows += [{"label": "rotation", "angle": float(np.median(angles[np.round(angles / ANGLE_BIN) == b])),
                  "cells": int(c)} for b, c in zip(bins, cells)]
        rows = [r for r in rows if r["cells"]]
        rows.sort(key=lambda r: -r["cells"])
        for r in rows:
            r["fraction"] = r["cells"] / self.cells
        return rows

    def classes(self) -> np.ndarray:
        """Each cell's attractor as an integer class (:func:`.attractor_basins.attractor_classes`)."""
        from dep_arm.experiments.attractor_basins import attractor_classes

        return attractor_classes(self.label, self.angle, ANGLE_BIN)

    def basins(self) -> dict:
        """Neighbour agreement and basin entropy beside the shuffled map (:mod:`.attractor_basins`)."""
        from dep_arm.experiments.attractor_basins import basin_report

        return basin_report(self.classes())

    def to_json(self) -> dict:
        return {"variant": self.variant, "C0": self.C0.tolist(), "params": self.params.to_dict(),
                "steps": self.steps, "window": self.window, "resolution": len(self.x1),
                "x_range": [float(self.x1[0]), float(self.x1[-1])], "cells": self.cells,
                "counts": self.counts(), "settled_fraction": float(self.settled.mean()),
                "attractors": self.attractors(), "basins": self.basins(), "thresholds": vars(self.thresholds),
                "angle": "atan2(Ĉ10 − Ĉ01, Ĉ00 + Ĉ11) of Ĉ averaged over the last `window` steps [rad]",
                "elapsed_s": self.elapsed_s}


def attractor_map(C0=DEFAULT_MAP_C0, params: DepParams | None = None, *, resolution: int = DEFAULT_RESOLUTION,
                  steps: int = DEFAULT_MAP_STEPS, window: int = DEFAULT_WINDOW, low: float = -1.0,
                  high: float = 1.0, thresholds: Thresholds | None = None) -> AttractorMap:
    """Classify the attractor of every initial (x1, x2) on a resolution × resolution grid over
    [low, high]² (paper: [−1, 1]²), C0 fixed."""
    params = params or DepParams()
    resolution = check_integer("resolution", resolution, 2)
    if resolution > MAX_MAP_RESOLUTION:
        raise ParameterError("resolution", resolution, f"would run {resolution ** 2:.3g} DEP rollouts of {steps} steps "
                             f"and hold {resolution ** 2 * DEFAULT_KEEP * 64:.2g} bytes of their tails; at most "
                             f"{MAX_MAP_RESOLUTION} per side ({MAX_MAP_RESOLUTION ** 2:,} runs)")
    C0 = np.asarray(C0, dtype=float)
    values = np.linspace(low, high, resolution)
    X1, X2 = np.meshgrid(values, values)
    t0 = time.perf_counter()
    tails = dep_tails(np.stack([X1.ravel(), X2.ravel()], axis=1), C0, params, steps, DEFAULT_KEEP, window)
    classes = classify(tails, params, thresholds)
    shape = (resolution, resolution)
    return AttractorMap("c-reset" if params.c_reset else "strict", params, C0, steps, window, values, values.copy(),
                        classes.label.reshape(shape), classes.angle.reshape(shape), classes.settled.reshape(shape),
                        time.perf_counter() - t0, thresholds or Thresholds())


# --------------------------------------------------------------------------- the experiment


@dataclass
class AttractorStudy(Outcome):
    """The attractor maps of one C0, strict and with the C reset (paper Fig. 2B top and
    bottom), and of CONTRAST_MAP_C0 (strict and reset) when asked for.

    ``total`` counts maps and ``successes`` the maps whose every run ended in a finite state
    (so a classification); each map's JSON is one of ``trials``.
    """

    seed: int
    maps: list[AttractorMap]
    elapsed_s: float
    files: list[str] = field(default_factory=list)
    experiment: str = "attractors"

    @property
    def total(self) -> int:
        return len(self.maps)

    @property
    def successes(self) -> int:
        return sum(1 for m in self.maps if np.isfinite(np.where(m.label == ROTATION, m.angle, 0.0)).all())

    def rows(self) -> list[dict]:
        """One row per (map, attractor): variant, C0, label, angle, cells, fraction."""
        return [{"variant": m.variant, "C0": str(np.round(m.C0, 4).tolist()), "steps": m.steps,
                 "label": a["label"], "angle": "" if a["angle"] is None else a["angle"],
                 "cells": a["cells"], "fraction": a["fraction"]}
                for m in self.maps for a in m.attractors()]

    def to_json(self) -> dict:
        return {"experiment": self.experiment, "seed": self.seed, "total": self.total,
                "successes": self.successes, "trials": [m.to_json() for m in self.maps],
                "elapsed_s": self.elapsed_s, "files": self.files,
                "note": "DEP alone, no arm; seed unused (the map is a regular grid)"}


def run_attractors(
    *,
    seed: int = 0,
    C0=DEFAULT_MAP_C0,
    params: DepParams | None = None,
    resolution: int = DEFAULT_RESOLUTION,
    steps: int = DEFAULT_MAP_STEPS,
    window: int = DEFAULT_WINDOW,
    contrast: bool = True,
    out: Path | str | None = None,
    progress=None,
) -> AttractorStudy:
    """Fig. 2B: the maps of ``C0`` strict and with the C reset (and of CONTRAST_MAP_C0 with
    ``contrast``); ``params`` gives tau, kappa, rho, h (its c_reset is set per map).

    Writes ``attractors.csv`` (one row per map and attractor), ``attractors.json``,
    ``attractors.npz`` (every map's labels and angles) and the figures into ``out``.
    """
    from dataclasses import replace

    from dep_arm.experiments.protocols import check_seed
    from dep_arm.experiments.study import ensure_out, prepare_out, quiet, write_csv, write_study_json

    seed = check_seed(seed)
    base = params or DepParams()
    progress = progress or quiet
    out = prepare_out(out) if out is not None else None
    t0 = time.perf_counter()
    maps = []
    for c0 in [C0, CONTRAST_MAP_C0] if contrast else [C0]:
        for reset in (False, True):
            m = attractor_map(c0, replace(base, c_reset=reset), resolution=resolution, steps=steps, window=window)
            counts = m.counts()
            progress(f"attractors {m.variant} C0 = {np.round(m.C0, 3).tolist()}: {resolution}×{resolution} runs of "
                     f"{steps} steps, zero {counts['zero']}, period-2 {counts['period-2']}, rotation "
                     f"{counts['rotation']} ({m.elapsed_s:.1f} s)")
            maps.append(m)
    study = AttractorStudy(seed, maps, time.perf_counter() - t0)
    if out is not None:
        ensure_out(out)
        files = [write_csv(out / "attractors.csv", study.rows()),
                 attractor_figure(maps[:2], out / "fig2b-attractor-map.png")]
        if contrast:
            files.append(attractor_figure(maps[2:], out / "attractor-map-contrast.png"))
        npz = out / "attractors.npz"
        np.savez_compressed(npz, **{f"{m.variant}_{i // 2}_{key}": value for i, m in enumerate(maps)
                                    for key, value in (("label", m.label), ("angle", m.angle.astype(np.float32)),
                                                       ("C0", m.C0), ("x", m.x1))})
        write_study_json(study, out, [*files, npz])
    return study


# --------------------------------------------------------------------------- figures


def attractor_figure(maps: list[AttractorMap], path: Path) -> Path:
    """Fig. 2B: per map its kind of attractor and its rotation angle (dep_arm.experiments.attractor_figures)."""
    from dep_arm.experiments.attractor_figures import save_attractor_map

    return save_attractor_map(maps, path)
