"""Redraw the committed figures from the committed data, without re-running any experiment.

    python docs/make_figures.py [--only attractors,body,atlas]

- attractors: ``results/fig2b-attractor-map.png`` and ``results/attractor-map-contrast.png`` (and the
  same in ``results/kappa2-tau10/``) from ``attractors.npz`` + ``attractors.json``;
- body: ``results/body-modes.png`` from ``body.json`` + ``body.csv``;
- coverage: ``results/coverage-map.png``, its one map computed again (seconds) and checked against
  ``coverage.csv``;
- atlas: ``atlas/atlas-coverage.png`` from ``atlas/atlas.csv``, and ``atlas/atlas-blind-spots.png`` when
  ``atlas/atlas-targets.csv`` (the per-target counts, written by ``dep-arm atlas`` since it exists) is there.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

DOCS = Path(__file__).resolve().parent


def attractors() -> list[Path]:
    from dep_arm.experiments.attractor_files import redraw

    return [f for folder in (DOCS / "results", DOCS / "results" / "kappa2-tau10")
            if (folder / "attractors.npz").is_file() for f in redraw(folder)]


def body() -> list[Path]:
    from dep_arm.experiments.body_figures import redraw

    return [redraw(DOCS / "results")]


def atlas() -> list[Path]:
    from dep_arm.sweep.atlas_figures import TARGETS_CSV, coverage_figure, targets_figure
    from dep_arm.sweep.atlas_files import summary_from_files

    folder = DOCS / "atlas"
    saved = json.loads((folder / "atlas.json").read_text())
    summary = summary_from_files(folder, saved["resolution"], tuple(saved["tolerances"]))
    coverage_figure(summary).savefig(folder / "atlas-coverage.png", dpi=90)
    files = [folder / "atlas-coverage.png"]
    if (folder / TARGETS_CSV).is_file():
        targets_figure(summary).savefig(folder / "atlas-blind-spots.png", dpi=90)
        files.append(folder / "atlas-blind-spots.png")
    else:
        print(f"atlas: no {TARGETS_CSV}; atlas-blind-spots.png needs the sweep's per-target counts "
              "(dep-arm atlas writes them)")
    return files


def coverage() -> list[Path]:
    """coverage-map.png: the study's map of its first start at ε = 0.01 m, computed again (one map,
    seconds) and checked against coverage.csv before it is drawn."""
    import csv

    from dep_arm.coverage import coverage_map
    from dep_arm.coverage.figures import plot_coverage
    from dep_arm.kinematics import Arm, default_urdf_path
    from dep_arm.params import DepParams

    folder = DOCS / "results"
    saved = json.loads((folder / "coverage.json").read_text())
    with open(folder / "coverage.csv", newline="") as handle:
        (row,) = [r for r in csv.DictReader(handle) if r["start_index"] == "0" and float(r["tolerance"]) == 0.01]
    start = [float(row[k]) for k in ("start_x", "start_y", "start_z")]
    cov = coverage_map(Arm.from_urdf(default_urdf_path()), start, DepParams(**saved["params"]),
                       resolution=saved["resolution"], tolerance=0.01, steps=saved["rollout_steps"])
    if int(cov.covered.sum()) != int(row["cells_covered"]):
        raise SystemExit(f"coverage: the map covers {int(cov.covered.sum())} cells, coverage.csv says "
                         f"{row['cells_covered']}; not redrawn")
    return [plot_coverage(cov, folder / "coverage-map.png")]


KINDS = {"attractors": attractors, "body": body, "atlas": atlas, "coverage": coverage}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--only", default=",".join(KINDS), help="comma-separated: " + ", ".join(KINDS))
    kinds = [k for k in parser.parse_args().only.split(",") if k]
    unknown = [k for k in kinds if k not in KINDS]
    if unknown:
        raise SystemExit(f"unknown kind(s) {', '.join(unknown)}; choose from {', '.join(KINDS)}")
    for kind in kinds:
        for path in KINDS[kind]():
            print(f"{kind}: {path.relative_to(DOCS.parent)}")


if __name__ == "__main__":
    main()
