"""Basins measured over parameters and C0 (``dep-arm experiment attractor-basins``; measures: :mod:`.attractor_basins`).

Paper Fig. 2B's claim is that the C-reset map has basins and the strict one does not. Here every
attractor map of (DEP parameters) × (C0) × (strict, C reset) is given its neighbour agreement and
basin entropy beside its shuffled null: the defaults (κ = 2.5, τ = 100) and the earlier κ = 2,
τ = 10; C0 = I (the experiment's map) and the contrast C0 at the map's resolution, and a seeded
sample of other C0 of the search grid at a coarser one.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from dep_arm.experiments.attractor_basins import basin_report
from dep_arm.experiments.attractors import (CONTRAST_MAP_C0, DEFAULT_MAP_C0, DEFAULT_MAP_STEPS, DEFAULT_RESOLUTION,
                                            DEFAULT_WINDOW, attractor_map)
from dep_arm.experiments.study import Measurement
from dep_arm.params import DepParams

#: The parameter sets compared: the defaults and the earlier κ = 2 / τ = 10 of DESIGN.md §1.
PARAMETER_SETS = (("defaults", {}), ("kappa2-tau10", {"kappa": 2.0, "tau": 10.0}))
SAMPLE_C0 = 12
SAMPLE_RESOLUTION = 100


@dataclass
class BasinStudy(Measurement):
    rows: list
    elapsed_s: float
    info: dict = field(default_factory=dict)
    files: list = field(default_factory=list)
    experiment: str = "basins"

    @property
    def successes(self) -> int:
        """Maps with basins in the measure's sense: agreement above the shuffled null by > 10 of its SDs."""
        return sum(1 for r in self.rows if (r["agreement_excess_in_null_sd"] or 0) > 10)

    def summary_lines(self) -> list[str]:
        return [f"{r['parameters']} {r['variant']} C0 {r['C0_kind']} {r['C0']}: agreement "
                f"{r['neighbour_agreement']:.3f} (shuffled {r['shuffled_agreement']:.3f}), "
                f"S_b {r['basin_entropy']:.3f} (shuffled {r['shuffled_basin_entropy']:.3f})"
                for r in self.rows if r["C0_kind"] != "sample"]

    def to_json(self) -> dict:
        return {"experiment": self.experiment, "rows": self.rows, "elapsed_s": self.elapsed_s, "files": self.files,
                **self.info}


def sample_C0s(count: int, seed: int = 0) -> list[np.ndarray]:
    """``count`` distinct C0 of the paper's 8^4 grid other than I and the contrast C0, seeded."""
    from dep_arm.search.grid import Grid

    grid = Grid(2)
    skip = {np.asarray(DEFAULT_MAP_C0).tobytes(), np.asarray(CONTRAST_MAP_C0).tobytes()}
    out = []
    for k in np.random.default_rng([seed, 17]).permutation(len(grid)):
        C0 = grid.candidate(int(k))
        if C0.tobytes() not in skip:
            out.append(C0)
        if len(out) == count:
            break
    return out


def run_basins(*, resolution: int = DEFAULT_RESOLUTION, sample: int = SAMPLE_C0,
               sample_resolution: int = SAMPLE_RESOLUTION, steps: int = DEFAULT_MAP_STEPS,
               out: Path | str | None = None, progress=None) -> BasinStudy:
    """Every map of PARAMETER_SETS × (I, contrast, ``sample`` grid C0) × (strict, C reset), measured."""
    from dep_arm.experiments.study import ensure_out, prepare_out, quiet, write_csv, write_study_json

    progress = progress or quiet
    out = prepare_out(out) if out is not None else None
    t0 = time.perf_counter()
    rows = []
    C0s = [("I", np.asarray(DEFAULT_MAP_C0), resolution), ("contrast", np.asarray(CONTRAST_MAP_C0), resolution)]
    C0s += [("sample", C0, sample_resolution) for C0 in sample_C0s(sample)]
    for name, overrides in PARAMETER_SETS:
        base = DepParams(**overrides)
        for kind, C0, side in C0s:
            for reset in (False, True):
                m = attractor_map(C0, replace(base, c_reset=reset), resolution=side, steps=steps,
                                  window=DEFAULT_WINDOW)
                b = m.basins()
                kinds = basin_report(m.label.astype(np.int64))  # zero / period-2 / rotation, angles not told apart
                rows.append({"parameters": name, "kappa": base.kappa, "tau": base.tau, "variant": m.variant,
                             "C0_kind": kind, "C0": str(np.round(C0, 4).tolist()), "resolution": side, "steps": steps,
                             "classes": b["classes"], "neighbour_agreement": b["neighbour_agreement"],
                             "shuffled_agreement": b["shuffled"]["neighbour_agreement"]["mean"],
                             "shuffled_agreement_sd": b["shuffled"]["neighbour_agreement"]["sd"],
                             "agreement_excess_in_null_sd": b["agreement_excess_in_null_sd"],
                             "basin_entropy": b["basin_entropy"],
                             "shuffled_basin_entropy": b["shuffled"]["basin_entropy"]["mean"],
                             "entropy_ratio_to_shuffled": b["entropy_ratio_to_shuffled"],
                             "boundary_basin_entropy": b["boundary_basin_entropy"],
                             "boundary_box_fraction": b["boundary_box_fraction"],
                             "kinds_agreement": kinds["neighbour_agreement"],
                             "kinds_shuffled_agreement": kinds["shuffled"]["neighbour_agreement"]["mean"],
                             "kinds_basin_entropy": kinds["basin_entropy"],
                             "kinds_shuffled_basin_entropy": kinds["shuffled"]["basin_entropy"]["mean"],
                             "largest_attractor_fraction": max(a["fraction"] for a in m.attractors()),
                             "settled_fraction": float(m.settled.mean())})
                progress(f"basins {name} {m.variant} {kind} {rows[-1]['C0']}: agreement "
                         f"{b['neighbour_agreement']:.3f} (shuffled {rows[-1]['shuffled_agreement']:.3f}), S_b "
                         f"{b['basin_entropy']:.3f} (shuffled {rows[-1]['shuffled_basin_entropy']:.3f})")
    study = BasinStudy(rows, time.perf_counter() - t0, info={
        "measures": "dep_arm.experiments.attractor_basins: neighbour agreement (interior cells whose 4 neighbours "
                    "end in the cell's attractor), basin entropy S_b and boundary basin entropy S_bb (Daza et al. "
                    "2016, boxes of 5 × 5 cells, natural log), each beside 20 seeded shuffles of the same map",
        "classes": "zero, period-2, and rotations binned to 0.05 rad (the attractor table's binning); kinds_*: the "
                   "same measures on the three kinds alone (rotation angles not told apart)",
        "sample": f"{sample} C0 of the 8^4 grid drawn with default_rng([0, 17]), at {sample_resolution}² cells"})
    if out is not None:
        ensure_out(out)
        write_study_json(study, out, [write_csv(out / "basins.csv", rows)])
    return study
