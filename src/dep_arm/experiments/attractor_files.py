"""The attractor maps the experiment wrote (``attractors.npz`` + ``attractors.json``) read back, and
their figures redrawn from them without re-running a rollout."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from dep_arm.experiments.attractor_figures import save_attractor_map
from dep_arm.experiments.attractor_labels import CLASS_NAMES
from dep_arm.experiments.attractors import AttractorMap
from dep_arm.params import DepParams


def maps_from_files(folder: Path) -> list[AttractorMap]:
    """The maps of ``folder``'s attractors.npz (labels, angles, C0, grid) with their parameters from
    attractors.json, in the order the experiment ran them (strict, c-reset per C0)."""
    folder = Path(folder)
    trials = json.loads((folder / "attractors.json").read_text())["trials"]
    arrays = np.load(folder / "attractors.npz")
    maps = []
    for i, trial in enumerate(trials):
        key = f"{trial['variant']}_{i // 2}"
        label = arrays[f"{key}_label"]
        counts = {name: int((label == code).sum()) for code, name in CLASS_NAMES.items()}
        if counts != trial["counts"]:
            raise ValueError(f"{folder}/attractors.npz map {key} does not match attractors.json: {counts} "
                             f"against {trial['counts']}")
        x = arrays[f"{key}_x"]
        maps.append(AttractorMap(variant=trial["variant"], params=DepParams(**trial["params"]),
                                 C0=arrays[f"{key}_C0"], steps=trial["steps"], window=trial["window"], x1=x, x2=x,
                                 label=label, angle=arrays[f"{key}_angle"].astype(float),
                                 settled=np.ones_like(label, dtype=bool), elapsed_s=trial["elapsed_s"]))
    return maps


def redraw(folder: Path) -> list[Path]:
    """fig2b-attractor-map.png (and attractor-map-contrast.png with four maps) from ``folder``'s files."""
    maps = maps_from_files(folder)
    files = [save_attractor_map(maps[:2], Path(folder) / "fig2b-attractor-map.png")]
    if len(maps) > 2:
        files.append(save_attractor_map(maps[2:], Path(folder) / "attractor-map-contrast.png"))
    return files
