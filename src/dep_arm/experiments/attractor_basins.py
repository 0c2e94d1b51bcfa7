"""Basins measured: how an attractor map (paper Fig. 2B) is organised, as numbers against a null.

A map labels every initial (x1, x2) of a grid with the attractor its run ends in (zero, period-2,
or a rotation, binned by angle: :func:`attractor_classes`). "The map has basins" is a claim about
neighbouring cells ending in the same attractor, measured here two ways:

* **neighbour agreement** (:func:`neighbour_agreement`): the fraction of interior cells whose 4
  neighbours (up, down, left, right) all end in the cell's own attractor. 1 for one attractor
  everywhere, near 1 for large basins with smooth boundaries, 0 for a checkerboard.
* **basin entropy** (Daza, Wagemakers, Georgeot, Guéry-Odelin & Sanjuán 2016, Sci. Rep. 6:31416):
  the map is cut into boxes of ``box`` × ``box`` cells; in box i, with p_ij the share of its cells
  ending in attractor j, S_i = −Σ_j p_ij ln p_ij. S_b is the mean of S_i over all boxes (0 for one
  attractor per box), S_bb the mean over the boxes that hold more than one attractor (the
  boundary boxes); S_bb > ln 2 is their sufficient criterion for fractal basin boundaries.

The null is the same map with its labels shuffled (:func:`shuffled_baseline`: a uniformly random
permutation of the cells, so the attractors' shares are kept and any spatial order is destroyed),
repeated with seeded shuffles. A map has basins, in this sense, when its agreement is far above
and its entropy far below the shuffled maps'; "salt and pepper" when they are close to them.
"""

from __future__ import annotations

import math

import numpy as np

from dep_arm.experiments.attractor_labels import PERIOD2, ROTATION, ZERO

#: Box side [cells] of the basin entropy: 5 × 5 cells, as Daza et al.'s examples (25 runs per box).
DEFAULT_BOX = 5
#: Shuffled maps of the null.
DEFAULT_SHUFFLES = 20


def attractor_classes(label: np.ndarray, angle: np.ndarray, angle_bin: float) -> np.ndarray:
    """Integer classes (R, R): 0 zero, 1 period-2, 2 + k a rotation whose angle rounds to k·angle_bin
    (the attractor table's binning), shifted to be ≥ 2."""
    label = np.asarray(label)
    out = np.full(label.shape, -1, dtype=np.int64)
    out[label == ZERO] = 0
    out[label == PERIOD2] = 1
    rotation = label == ROTATION
    bins = np.round(np.where(rotation, angle, 0.0) / angle_bin).astype(np.int64)
    lowest = int(bins[rotation].min()) if rotation.any() else 0
    out[rotation] = 2 + bins[rotation] - lowest
    return out


def neighbour_agreement(classes: np.ndarray) -> float:
    """Share of interior cells whose 4 neighbours all have the cell's class (needs ≥ 3 × 3 cells)."""
    c = np.asarray(classes)
    if c.ndim != 2 or min(c.shape) < 3:
        raise ValueError(f"a map of at least 3 × 3 cells is needed, not {c.shape}")
    inner = c[1:-1, 1:-1]
    same = ((inner == c[:-2, 1:-1]) & (inner == c[2:, 1:-1]) & (inner == c[1:-1, :-2]) & (inner == c[1:-1, 2:]))
    return float(same.mean())


def box_entropies(classes: np.ndarray, box: int = DEFAULT_BOX) -> np.ndarray:
    """S_i = −Σ_j p_ij ln p_ij of each box of box × box cells [nats] (cells beyond the last whole box dropped)."""
    c = np.asarray(classes)
    rows, cols = c.shape[0] // box, c.shape[1] // box
    if rows == 0 or cols == 0:
        raise ValueError(f"a box of {box} × {box} cells does not fit a map of {c.shape}")
    blocks = c[:rows * box, :cols * box].reshape(rows, box, cols, box).transpose(0, 2, 1, 3).reshape(-1, box * box)
    entropies = np.zeros(len(blocks))
    for j in np.unique(blocks):
        p = (blocks == j).mean(axis=1)
        nz = p > 0
        entropies[nz] -= p[nz] * np.log(p[nz])
    return entropies


def basin_entropy(classes: np.ndarray, box: int = DEFAULT_BOX) -> tuple[float, float | None]:
    """(S_b, S_bb) of Daza et al. 2016 [nats]; S_bb is None when no box holds two attractors."""
    s = box_entropies(classes, box)
    boundary = s[s > 1e-12]
    return float(s.mean()), (float(boundary.mean()) if boundary.size else None)


def measures(classes: np.ndarray, box: int = DEFAULT_BOX) -> dict:
    """Neighbour agreement, S_b, S_bb and the share of boundary boxes of one map."""
    s = box_entropies(classes, box)
    boundary = s > 1e-12
    return {"neighbour_agreement": neighbour_agreement(classes), "basin_entropy": float(s.mean()),
            "boundary_basin_entropy": float(s[boundary].mean()) if boundary.any() else None,
            "boundary_box_fraction": float(boundary.mean())}


def shuffled_baseline(classes: np.ndarray, *, box: int = DEFAULT_BOX, shuffles: int = DEFAULT_SHUFFLES,
                      seed: int = 0) -> dict:
    """:func:`measures` of ``shuffles`` seeded random permutations of the map's cells: mean and SD of each."""
    c = np.asarray(classes)
    rng = np.random.default_rng(seed)
    runs = [measures(rng.permutation(c.ravel()).reshape(c.shape), box) for _ in range(shuffles)]
    out = {}
    for key in runs[0]:
        values = np.array([r[key] for r in runs if r[key] is not None], dtype=float)
        out[key] = {"mean": float(values.mean()) if values.size else None,
                    "sd": float(values.std(ddof=1)) if values.size > 1 else None}
    return out


def basin_report(classes: np.ndarray, *, box: int = DEFAULT_BOX, shuffles: int = DEFAULT_SHUFFLES,
                 seed: int = 0) -> dict:
    """The map's measures beside its shuffled null, and the verdict's numbers: the agreement's
    excess over the null in the null's SDs, and S_b as a fraction of the null's S_b."""
    own = measures(classes, box)
    null = shuffled_baseline(classes, box=box, shuffles=shuffles, seed=seed)
    agreement_sd = null["neighbour_agreement"]["sd"] or 0.0
    excess = own["neighbour_agreement"] - null["neighbour_agreement"]["mean"]
    null_sb = null["basin_entropy"]["mean"]
    return {**own, "shuffled": null, "box": box, "shuffles": shuffles, "classes": int(len(np.unique(classes))),
            "agreement_excess": excess,
            "agreement_excess_in_null_sd": (excess / agreement_sd) if agreement_sd > 0 else None,
            "entropy_ratio_to_shuffled": (own["basin_entropy"] / null_sb) if null_sb else None,
            "fractal_boundary_criterion": (own["boundary_basin_entropy"] is not None
                                           and own["boundary_basin_entropy"] > math.log(2))}
