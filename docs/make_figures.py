"""Redraw the committed figures from the committed data, without re-running any experiment.

    python docs/make_figures.py [--only attractors,body,atlas]

- attractors: ``results/fig2b-attractor-map.png`` and ``results/attractor-map-contrast.png`` (and the
  same in ``results/kappa2-tau10/``) from ``attractors.npz`` + ``attractors.json``;
- body: ``results/body-modes.png`` from ``body.json`` + ``body.csv``;
- atlas: ``atlas/atlas-coverage.png`` from ``atlas/atlas.csv``, and ``atlas/atlas-blind-spots.png`` when
  ``atlas/atlas-targets.csv`` (the per-target counts, written by ``dep-arm atlas`` since it exists) is there.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

DOCS = Path(__file__).resolve().parent


def attractors() -> list[Path]:
    from dep_arm.experiments.attractor_figures import redraw

    return [f for folder in (DOCS / "results", DOCS / "results" / "kappa2-tau10")
            if (folder / "attractors.npz").is_file() for f in redraw(folder)]


def body() -> list[Path]:
    from dep_arm.experiments.body_figures import redraw

    return [redraw(DOCS / "results")]


def atlas() -> list[Path]:
    from dep_arm.sweep.atlas_figures import TARGETS_CSV, coverage_figure, summary_from_files, targets_figure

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


KINDS = {"attractors": attractors, "body": body, "atlas": atlas}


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
