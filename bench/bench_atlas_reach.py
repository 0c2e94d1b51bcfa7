"""Latency of reach answers from the atlas against the grid search, on random (start, target) pairs.

Usage: python bench/bench_atlas_reach.py ATLAS_DIR [--pairs 1000] [--search-pairs 30] [--seed 2023]

Warm: the index is opened and the kernels loaded before the clock. Per pair, what ``dep-arm reach
--atlas`` does before any fallback: the query and the verification of up to 64 candidates from the
actual start (kernel, then the reference stepper's re-run of the first success). Reported: the
fraction answered without fallback and the median and p99 latency of the answered ones; the grid
search's own elapsed_s on the first ``--search-pairs`` pairs in the same run is the baseline (both
from after the start's IK, as SearchResult.elapsed_s). Writes one JSON object on stdout.
"""

from __future__ import annotations

import argparse
import json
import os
import time

import numpy as np


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("atlas")
    parser.add_argument("--pairs", type=int, default=1000)
    parser.add_argument("--search-pairs", type=int, default=30)
    parser.add_argument("--seed", type=int, default=2023)
    parser.add_argument("--tolerance", type=float, default=0.01)
    args = parser.parse_args()

    from dep_arm.atlas import open_atlas
    from dep_arm.atlas.reach import DEFAULT_TRIES, verify_candidates
    from dep_arm.experiments import protocols
    from dep_arm.kinematics import Arm, default_urdf_path
    from dep_arm.params import DepParams
    from dep_arm.search.search import check_search, search
    from dep_arm.tasks import ReachTask

    arm = Arm.from_urdf(default_urdf_path())
    index = open_atlas(args.atlas)
    params, steps, grid = DepParams(**index.identity["params"]), index.identity["steps"], index.grid()
    starts = protocols.random_positions(arm, args.pairs, args.seed, protocols.STARTS)
    targets = protocols.random_positions(arm, args.pairs, args.seed, protocols.TARGETS)
    prepared = []
    for start, target in zip(starts, targets):
        task = ReachTask(target=target, tolerance=args.tolerance)
        setup = check_search(arm, task, start, params, steps=steps, grid=grid)
        q_start, x0 = setup.q_start, setup.x0
        prepared.append((start, task, q_start, x0))
    # Warm-up: the kernels loaded, the index pages read once.
    start, task, q_start, x0 = prepared[0]
    verify_candidates(arm, task, params, np.stack([grid.candidate(0)]), x0, q_start, steps=10)
    search(arm, task, start, params, steps=10, grid=grid)
    latencies, answered, tries = [], 0, []
    for start, task, q_start, x0 in prepared:
        t0 = time.perf_counter()
        proposals = index.query(start, task.target, task.tolerance, DEFAULT_TRIES)
        offset, _, tried, _, _ = verify_candidates(arm, task, params, np.stack([p.C0 for p in proposals]), x0,
                                                   q_start, steps=steps)
        elapsed = time.perf_counter() - t0
        if offset is not None:
            answered += 1
            latencies.append(elapsed)
            tries.append(tried)
    search_s = [search(arm, task, start, params, steps=steps, grid=grid).elapsed_s
                for start, task, _, _ in prepared[:args.search_pairs]]
    lat = np.array(latencies)
    print(json.dumps({
        "atlas": os.path.basename(os.path.normpath(args.atlas)), "resolution": index.resolution,
        "index_bytes": index.nbytes, "pairs": args.pairs, "seed": args.seed, "tolerance": args.tolerance,
        "answered": answered, "answered_fraction": answered / args.pairs,
        "atlas_median_ms": 1e3 * float(np.median(lat)), "atlas_p99_ms": 1e3 * float(np.quantile(lat, 0.99)),
        "atlas_tries_median": float(np.median(tries)),
        "search_pairs": len(search_s), "search_median_ms": 1e3 * float(np.median(search_s)),
        "search_p99_ms": 1e3 * float(np.quantile(search_s, 0.99)),
        "speedup_median": float(np.median(search_s) / np.median(lat)), "cpus": os.cpu_count(),
        "load_average_1min": os.getloadavg()[0]}, indent=1))


if __name__ == "__main__":
    main()
