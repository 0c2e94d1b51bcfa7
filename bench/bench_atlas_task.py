"""What one task of the 0.05 m atlas costs: its maps one at a time against one pass of every ε.

Usage: python bench/bench_atlas_task.py [--starts 4] [--resolution 0.05] [--keep 4]

On one numba thread (as a sweep task runs), for a few start cells of the atlas: (a) the plain
single-map cost, one coverage map at ε = 0.01 m, and (b) two such maps (how an atlas task made its
maps before), against (c) one pass of rollouts for both ε with ``keep`` candidates kept per cell,
and (d) the whole task as the sweep runs it (c plus the start's IK and the rows). The atlas' wall
time on 2 workers is projected as cells × (d) / 2. Writes one JSON object on stdout.
"""

from __future__ import annotations

import argparse
import json
import os
import time


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--starts", type=int, default=4)
    parser.add_argument("--resolution", type=float, default=0.05)
    parser.add_argument("--keep", type=int, default=4)
    args = parser.parse_args()

    import numba

    numba.set_num_threads(1)
    from dep_arm.coverage import coverage_map, coverage_maps
    from dep_arm.params import DepParams
    from dep_arm.sweep.atlas import TOLERANCES, atlas_spec
    from dep_arm.sweep.expand import expand_tasks
    from dep_arm.sweep.kinds import run_task
    from dep_arm.sweep.tasks import _grid, load_arm

    tasks = expand_tasks(atlas_spec(args.resolution, keep=args.keep))
    picked = tasks[:: max(1, len(tasks) // args.starts)][:args.starts]
    arm = load_arm("paper")
    timing = {"single_map": 0.0, "two_maps": 0.0, "one_pass": 0.0, "task": 0.0}
    for i, task in enumerate(picked):
        f = task.fields
        grid, params = _grid(arm, f), DepParams(**f["params"])

        def single(tol):
            return coverage_map(arm, f["start"], params, resolution=args.resolution, tolerance=tol, steps=20000,
                                grid=grid)

        def one_pass():
            return coverage_maps(arm, f["start"], params, resolution=args.resolution, tolerances=TOLERANCES,
                                 steps=20000, grid=grid, keep=args.keep)

        if i == 0:  # compile or load every kernel before the clock
            single(TOLERANCES[0])
            one_pass()
        t = time.perf_counter()
        single(TOLERANCES[0])
        timing["single_map"] += time.perf_counter() - t
        t = time.perf_counter()
        for tol in TOLERANCES:
            single(tol)
        timing["two_maps"] += time.perf_counter() - t
        t = time.perf_counter()
        one_pass()
        timing["one_pass"] += time.perf_counter() - t
        t = time.perf_counter()
        run_task(task)
        timing["task"] += time.perf_counter() - t
    per = {k: v / len(picked) for k, v in timing.items()}
    print(json.dumps({"resolution": args.resolution, "keep": args.keep, "starts_timed": len(picked),
                      "atlas_cells": len(tasks), "seconds_per_start_one_thread": per,
                      "one_pass_over_two_maps": per["one_pass"] / per["two_maps"],
                      "one_pass_over_single_map": per["one_pass"] / per["single_map"],
                      "projected_atlas_s_on_2_workers": len(tasks) * per["task"] / 2,
                      "cpus": os.cpu_count(), "load_average_1min": os.getloadavg()[0]}, indent=1))


if __name__ == "__main__":
    main()
