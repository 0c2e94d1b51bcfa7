"""Where one atlas task's time goes, against the plain single coverage map of the same start.

Usage: python bench/bench_atlas_task.py [--starts 8] [--resolution 0.05] [--keep 8] [--sweep 0]

On one numba thread (as a sweep task runs), for start cells spread over the atlas, CPU seconds
(``time.process_time``: what the task costs the machine, whatever else runs on it) of:

* ``engine_floor``: the SIMD engine's reach search on the same rollouts with a target nothing
  reaches (every candidate to its end or its repeat): the rollouts alone, no cells;
* ``single_map``: the plain single coverage map, ε = 0.01 m, first and fastest only (the kernel
  call, nothing around it);
* ``one_pass``: the atlas kernel call, every ε of the task in one pass, ``keep`` kept;
* ``maps``: :func:`dep_arm.coverage.coverage_maps` (its checks, the start's IK, the kernel's
  load call, the one pass, the merges and the map objects);
* ``task``: the task as a sweep worker runs it (:func:`dep_arm.sweep.kinds.run_task`: the maps,
  the rows, the Arrow table), and ``rows_and_table`` = task − maps;
* ``part``: writing the task's part as the sweep's driver does (Parquet, sha256, fsync).

Wall seconds of the same, and the load average, say how loaded the machine was. With
``--sweep M`` it also runs a real sweep of M atlas tasks on a local Ray of 2 workers (Ray's start
excluded) and reports its wall time and each task's CPU seconds as the worker measured them: what
the scheduling adds. The atlas' wall time on an idle 2-core machine is projected as cells ×
(task + part) CPU seconds / 2. Writes one JSON object on stdout.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import statistics
import tempfile
import time
from pathlib import Path


def _clock(fn):
    """(result, CPU seconds, wall seconds) of fn()."""
    c, w = time.process_time(), time.perf_counter()
    out = fn()
    return out, time.process_time() - c, time.perf_counter() - w


def _sweep(tasks, spec_args) -> dict:
    """A real sweep of ``tasks``' starts on 2 local workers: wall [s] and the workers' task seconds."""
    import ray

    from dep_arm.sweep.runner import run_sweep
    from dep_arm.sweep.spec import parse_spec
    from dep_arm.sweep.store import SweepStore
    from dep_arm.sweep.cluster import start_ray

    spec = parse_spec({"kind": "coverage", "options": spec_args,
                       "starts": {"list": [list(t.fields["start"][:2]) for t in tasks]}})
    folder = Path(tempfile.mkdtemp(prefix="bench-atlas-"))
    try:
        start_ray(None, 2)
        t0 = time.perf_counter()
        outcome = run_sweep(spec, folder / "out", workers=2, bar=False)
        wall = time.perf_counter() - t0
        manifest = SweepStore(folder / "out").read_manifest()
        ray.shutdown()
        assert outcome.done == outcome.total == len(tasks), outcome
    finally:
        shutil.rmtree(folder, ignore_errors=True)
    cpu = [e["cpu_s"] for e in manifest["tasks"].values() if "cpu_s" in e]
    elapsed = [e["elapsed_s"] for e in manifest["tasks"].values()]
    return {"tasks": len(tasks), "wall_s": wall, "wall_s_per_task_on_2_workers": wall / len(tasks),
            "task_elapsed_s_mean": statistics.mean(elapsed),
            "task_cpu_s_mean": statistics.mean(cpu) if cpu else None}


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--starts", type=int, default=8)
    parser.add_argument("--resolution", type=float, default=0.05)
    parser.add_argument("--keep", type=int, default=8)
    parser.add_argument("--sweep", type=int, default=0, help="also run a real sweep of this many tasks (2 workers)")
    args = parser.parse_args()

    import numba
    import numpy as np

    numba.set_num_threads(1)
    from dep_arm.coverage import coverage_maps
    from dep_arm.coverage.map import coverage_setup
    from dep_arm.engine.simd.coverage import coverage_kernel_multi
    from dep_arm.params import DepParams
    from dep_arm.sweep.atlas import TOLERANCES, atlas_spec
    from dep_arm.sweep.expand import expand_tasks
    from dep_arm.sweep.kinds import run_task
    from dep_arm.sweep.store import SweepStore
    from dep_arm.sweep.tasks import _grid, load_arm

    load_before = os.getloadavg()
    tasks = expand_tasks(atlas_spec(args.resolution, keep=args.keep))
    picked = tasks[:: max(1, len(tasks) // args.starts)][:args.starts]
    arm = load_arm("paper")
    keys = ("engine_floor", "single_map", "one_pass", "maps", "task", "part")
    cpu = {k: [] for k in keys}
    wall = {k: [] for k in keys}
    store_dir = Path(tempfile.mkdtemp(prefix="bench-atlas-part-"))
    store = SweepStore(store_dir)
    store.parts.mkdir(parents=True)
    try:
        for i, task in enumerate(picked):
            f = task.fields
            grid, params = _grid(arm, f), DepParams(**f["params"])
            setup = coverage_setup(arm, f["start"], params, resolution=args.resolution, tolerances=TOLERANCES,
                                   steps=20000, grid=grid, keep=args.keep)
            C0s = np.ascontiguousarray(grid.candidates(0, len(grid)))

            def kernel(tols, keep):
                return coverage_kernel_multi(C0s, setup.x0, params, 20000, setup.joints, arm.chain, setup.origin,
                                             setup.e_u, setup.e_v, args.resolution, setup.half_cells, tols, 1,
                                             keep=keep)

            def maps():
                return coverage_maps(arm, f["start"], params, resolution=args.resolution, tolerances=TOLERANCES,
                                     steps=20000, grid=grid, keep=args.keep)

            if i == 0:  # compile or load every kernel before the clock
                kernel([TOLERANCES[0]], 0)
                kernel(list(TOLERANCES), args.keep)
                run_task(task)
            floor_target = np.array([9.0, 9.0, 0.0])

            def floor():
                from dep_arm.engine import simd

                return simd.reach_search(C0s, setup.x0, params, 20000, setup.joints, arm.chain, floor_target, 1e-12)

            if i == 0:
                floor()
            steps = (("engine_floor", floor), ("single_map", lambda: kernel([TOLERANCES[0]], 0)),
                     ("one_pass", lambda: kernel(list(TOLERANCES), args.keep)), ("maps", maps),
                     ("task", lambda: run_task(task)))
            for name, fn in steps:
                out, c, w = _clock(fn)
                cpu[name].append(c)
                wall[name].append(w)
            _, c, w = _clock(lambda: store.write_part(task.key, out, {"rows": out.num_rows}))
            cpu["part"].append(c)
            wall["part"].append(w)
    finally:
        shutil.rmtree(store_dir, ignore_errors=True)
    mean_cpu = {k: statistics.mean(v) for k, v in cpu.items()}
    mean_cpu["rows_and_table"] = mean_cpu["task"] - mean_cpu["maps"]
    result = {
        "resolution": args.resolution, "keep": args.keep, "tolerances": list(TOLERANCES),
        "starts_timed": len(picked), "atlas_cells": len(tasks),
        "cpu_s_per_start_one_thread": mean_cpu,
        "cpu_s_per_start_each": cpu,
        "wall_s_per_start_one_thread": {k: statistics.mean(v) for k, v in wall.items()},
        "task_over_single_map_cpu": (mean_cpu["task"] + mean_cpu["part"]) / mean_cpu["single_map"],
        "single_map_over_engine_floor_cpu": mean_cpu["single_map"] / mean_cpu["engine_floor"],
        "one_pass_over_single_map_cpu": mean_cpu["one_pass"] / mean_cpu["single_map"],
        "projected_idle_atlas_s_on_2_cores": len(tasks) * (mean_cpu["task"] + mean_cpu["part"]) / 2,
        "cpus": os.cpu_count(), "load_average_before": load_before, "load_average_after": os.getloadavg(),
    }
    if args.sweep:
        spread = tasks[:: max(1, len(tasks) // args.sweep)][:args.sweep]
        result["sweep"] = _sweep(spread, {"resolution": args.resolution, "tolerances": list(TOLERANCES),
                                          "sampler": "grid", "keep": args.keep})
        result["sweep"]["load_average_after"] = os.getloadavg()
    print(json.dumps(result, indent=1))


if __name__ == "__main__":
    main()
