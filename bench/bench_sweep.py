"""The sweep's scheduling overhead and its scaling, and the atlas' projected cost.

64 coverage tasks of the atlas (the paper's arm, default DEP parameters, the 8⁴ grid, 20,000 steps,
0.05 m target cells at ε = 0.01 and 0.02 m: two maps per task), from 64 start cells spread over the
reach space, run three ways, each a fresh process timed from its start to its exit ("in total":
imports, loading the cached kernels, Ray's start and shutdown, writing the parts):

1. a plain loop in one process (``run_tasks_here``, the one-process reference), numba on all cores;
2. ``dep-arm sweep SPEC --out DIR --workers 2``: a local Ray of 2 workers × 1 numba thread;
3. the same with ``--workers 1``: the 1 → 2 scaling.

Then the same sweeps inside this process with Ray already started (the tasks alone: what the
scheduling costs once Ray runs).

Then the machine's own ceiling: 16 of the tasks in one one-thread process against two such processes
side by side (no Ray): on a shared machine the second core may not be all ours, and no scheduler
scales past that. Then, with ``--project``, the per-task cost at 0.02 and 0.01 m (a few start cells, one thread) and the
projected atlas wall time on 64 cores. Ratios come from one run; the machine may be shared: the load
average is printed before and after. ``python bench/bench_sweep.py [--tasks 64] [--project]``.
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numba

from dep_arm.sweep.expand import every_cell, expand_tasks
from dep_arm.sweep.runner import run_sweep, start_ray
from dep_arm.sweep.spec import parse_spec
from dep_arm.sweep.kinds import run_task, run_tasks_here
from dep_arm.sweep.tasks import load_arm

RESOLUTION = 0.05


def spec_for(starts, resolution=RESOLUTION):
    return parse_spec({"kind": "coverage", "options": {"resolution": resolution, "tolerances": [0.01, 0.02]},
                       "starts": {"list": [list(s) for s in starts]}})


def spread_starts(count: int, resolution: float = RESOLUTION):
    cells = every_cell(load_arm("paper"), resolution)
    step = len(cells) / count
    return [cells[int(k * step)][0] for k in range(count)]


def timed_sweep(spec, workers: int) -> tuple[float, float]:
    """(total with Ray's start and shutdown, the tasks alone) [s] of a sweep into a fresh folder."""
    import ray

    folder = Path(tempfile.mkdtemp(prefix="bench-sweep-"))
    try:
        t0 = time.perf_counter()
        start_ray(None, workers)
        t1 = time.perf_counter()
        outcome = run_sweep(spec, folder / "out", workers=workers, bar=False)
        t2 = time.perf_counter()
        ray.shutdown()
        t3 = time.perf_counter()
        assert outcome.done == outcome.total and outcome.failed == 0
    finally:
        shutil.rmtree(folder, ignore_errors=True)
    return t3 - t0, t2 - t1


def spec_toml(starts, resolution=RESOLUTION) -> str:
    points = ", ".join(f"[{s[0]!r}, {s[1]!r}]" for s in starts)
    return (f'kind = "coverage"\n[options]\nresolution = {resolution!r}\ntolerances = [0.01, 0.02]\n'
            f"[starts]\nlist = [{points}]\n")


def timed_command(command: list[str]) -> float:
    t0 = time.perf_counter()
    subprocess.run(command, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    return time.perf_counter() - t0


PLAIN = ("import sys; from dep_arm.sweep.spec import load_spec; from dep_arm.sweep.expand import expand_tasks; "
         "from dep_arm.sweep.kinds import run_tasks_here; run_tasks_here(expand_tasks(load_spec(sys.argv[1])))")


ONE_THREAD = ("import sys, numba; numba.set_num_threads(1); from dep_arm.sweep.spec import load_spec; "
              "from dep_arm.sweep.expand import expand_tasks; from dep_arm.sweep.kinds import run_tasks_here; "
              "run_tasks_here(expand_tasks(load_spec(sys.argv[1]))[int(sys.argv[2])::int(sys.argv[3])])")


def machine_ceiling(starts, folder: Path) -> float:
    """What two cores give two one-thread processes of the same tasks, without Ray: the time of all the
    tasks in one process over that of two processes taking every other task, side by side. It is the
    most any scheduler can get from the second core of this machine at this moment."""
    spec = folder / "ceiling.toml"
    spec.write_text(spec_toml(starts))
    one = timed_command([sys.executable, "-c", ONE_THREAD, str(spec), "0", "1"])
    t0 = time.perf_counter()
    both = [subprocess.Popen([sys.executable, "-c", ONE_THREAD, str(spec), str(k), "2"]) for k in (0, 1)]
    assert all(p.wait() == 0 for p in both)
    return one / (time.perf_counter() - t0)


def commands_in_total(starts, folder: Path) -> dict:
    """Wall times [s] of the plain loop and of dep-arm sweep with 2 and 1 workers, each a fresh process."""
    spec = folder / "spec.toml"
    spec.write_text(spec_toml(starts))
    out = {"plain": timed_command([sys.executable, "-c", PLAIN, str(spec)])}
    for workers in (2, 1):
        out[f"sweep_{workers}"] = timed_command([sys.executable, "-m", "dep_arm_cli", "sweep", str(spec), "--out",
                                                 str(folder / f"out{workers}"), "--workers", str(workers)])
    return out


def per_task_cost(resolution: float, count: int) -> float:
    """Mean seconds of one atlas task at ``resolution`` on one thread, over ``count`` spread start cells."""
    numba.set_num_threads(1)
    tasks = expand_tasks(spec_for(spread_starts(count, resolution), resolution))
    run_task(expand_tasks(spec_for(spread_starts(1, 0.3), 0.3))[0])  # load the kernel
    t0 = time.perf_counter()
    for task in tasks:
        run_task(task)
    return (time.perf_counter() - t0) / count


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--tasks", type=int, default=64)
    parser.add_argument("--project", action="store_true", help="also the per-task cost at 0.02 and 0.01 m")
    parser.add_argument("--no-scaling", action="store_true", help="skip the 1-worker sweep")
    args = parser.parse_args()
    print(f"{os.cpu_count()} CPUs, numba {numba.__version__}; load average before: "
          f"{', '.join(f'{v:.2f}' for v in os.getloadavg())}")
    starts = spread_starts(args.tasks)
    folder = Path(tempfile.mkdtemp(prefix="bench-sweep-"))
    try:
        total = commands_in_total(starts, folder)
    finally:
        shutil.rmtree(folder, ignore_errors=True)
    print(f"in total, fresh processes: plain loop {total['plain']:.2f} s; dep-arm sweep --workers 2 "
          f"{total['sweep_2']:.2f} s (/ plain: {total['sweep_2'] / total['plain']:.3f}); --workers 1 "
          f"{total['sweep_1']:.2f} s (1 -> 2 workers: {total['sweep_1'] / total['sweep_2']:.2f}x)")
    print(f"load average: {', '.join(f'{v:.2f}' for v in os.getloadavg())}")
    folder = Path(tempfile.mkdtemp(prefix="bench-sweep-"))
    try:
        ceiling = machine_ceiling(starts[:16], folder)
    finally:
        shutil.rmtree(folder, ignore_errors=True)
    print(f"the machine's own 1 -> 2 core scaling (16 of the tasks, two one-thread processes, no Ray): {ceiling:.2f}x; "
          f"load average: {', '.join(f'{v:.2f}' for v in os.getloadavg())}")
    spec = spec_for(starts)
    tasks = expand_tasks(spec)
    run_task(expand_tasks(spec_for(spread_starts(1, 0.3), 0.3))[0])  # compile or load the kernels
    t0 = time.perf_counter()
    run_tasks_here(tasks)
    plain = time.perf_counter() - t0
    print(f"plain loop: {plain:.2f} s for {len(tasks)} tasks ({numba.get_num_threads()} numba threads)")
    two, two_tasks = timed_sweep(spec, 2)
    print(f"sweep, 2 workers x 1 thread: {two:.2f} s ({two_tasks:.2f} s without Ray's start and shutdown); "
          f"/ plain: {two / plain:.3f} ({two_tasks / plain:.3f} without)")
    if not args.no_scaling:
        one, one_tasks = timed_sweep(spec, 1)
        print(f"sweep, 1 worker x 1 thread: {one:.2f} s ({one_tasks:.2f} s without); 1 -> 2 workers: "
              f"{one / two:.2f}x ({one_tasks / two_tasks:.2f}x without); per task on one CPU: "
              f"{one_tasks / len(tasks):.3f} s")
    print(f"load average after the sweeps: {', '.join(f'{v:.2f}' for v in os.getloadavg())}")
    if args.project:
        for resolution, count in ((0.02, 8), (0.01, 4)):
            cost = per_task_cost(resolution, count)
            cells = len(every_cell(load_arm("paper"), resolution))
            print(f"atlas at {resolution} m: {cells} start cells x {cost:.2f} s per task (one thread, mean of "
                  f"{count}) = {cells * cost / 3600:.2f} CPU-hours: {cells * cost / 2 / 60:.1f} min on 2 cores, "
                  f"{cells * cost / 64 / 60:.1f} min on 64 (ideal scaling)")
        print(f"load average after: {', '.join(f'{v:.2f}' for v in os.getloadavg())}")


if __name__ == "__main__":
    main()
