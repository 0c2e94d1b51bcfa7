"""The full default coverage map, SIMD kernel against the scalar one.

The map of ``dep-arm coverage`` with its defaults: the paper's 2-link arm, start (0.6, 0.3) m,
0.02 m cells (tolerance 0.01 m), the 8⁴ = 4096-candidate grid, 20,000 steps per candidate.
Times :func:`dep_arm.coverage.coverage_map` with ``engine="simd"`` (after a warm-up call on a
small map, so compilation is excluded; best of ``--repeat``) and ``engine="scalar"`` (once),
prints both times, their ratio and the covered fraction, and checks that the two maps are
identical; also the SIMD reach search alone on the same rollouts (what the cells add to). Not
part of the unit tests: ``python bench/bench_coverage.py`` (``--steps`` for a
shorter rollout, ``--threads`` to limit numba's threads). The machine may be shared: the load
average before and after is printed.
"""

from __future__ import annotations

import argparse
import os
import platform
import time

import numba
import numpy as np

from dep_arm.coverage import coverage_map
from dep_arm.coverage.map import CHUNK
from dep_arm.drivers import JointRange
from dep_arm.kinematics import Arm, default_urdf_path
from dep_arm.params import DepParams
from dep_arm.search.grid import Grid

START = (0.6, 0.3)  # [m]
RESOLUTION = 0.02  # [m]; tolerance: resolution / 2


def run(arm, engine, steps, grid, chunk_size=None):
    t0 = time.perf_counter()
    extra = {} if chunk_size is None else {"chunk_size": chunk_size}
    cov = coverage_map(arm, START, resolution=RESOLUTION, steps=steps, grid=grid, engine=engine, **extra)
    return time.perf_counter() - t0, cov


def reach_floor(arm, grid, steps):
    """Best of 2 of the SIMD engine's reach kernel on the same rollouts, nothing hit."""
    from dep_arm.engine import simd
    from dep_arm.search.search import start_pose

    jr = JointRange.of(arm)
    x0 = (start_pose(arm, START) - jr.centre) / jr.half_range
    C0s = np.ascontiguousarray(grid.candidates(0, len(grid)))
    p = DepParams()
    args = (C0s, x0, p, steps, jr, arm.chain, np.array([-0.4, 0.5, 0.0]), 1e-12)
    simd.reach_search(*args[:3], 10, *args[4:])
    best = np.inf
    for _ in range(2):
        t0 = time.perf_counter()
        simd.reach_search(*args)
        best = min(best, time.perf_counter() - t0)
    return best


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=20_000)
    parser.add_argument("--repeat", type=int, default=3, help="SIMD runs; the best is reported")
    parser.add_argument("--threads", type=int, default=None)
    parser.add_argument("--no-scalar", action="store_true", help="skip the scalar kernel")
    args = parser.parse_args()
    if args.threads:
        numba.set_num_threads(args.threads)
    arm = Arm.from_urdf(default_urdf_path())
    grid = Grid(arm.n_joints)
    print(f"{platform.processor() or platform.machine()}, {os.cpu_count()} CPUs, numba {numba.__version__}, "
          f"{numba.get_num_threads()} threads; load average before: {os.getloadavg()[0]:.2f}")
    print(f"map: start {START} m, {RESOLUTION} m cells, tolerance {RESOLUTION / 2} m, "
          f"{len(grid)} candidates x {args.steps} steps")

    for engine in ("simd",) + (() if args.no_scalar else ("scalar",)):  # warm-up: compile or load the cache
        coverage_map(arm, START, resolution=0.1, steps=10, grid=Grid(arm.n_joints, size=2), engine=engine)

    simd_times = []
    for _ in range(args.repeat):
        wall, simd = run(arm, "simd", args.steps, grid)
        simd_times.append((wall, simd.elapsed_s))
    wall, kernel = min(simd_times, key=lambda w: w[1])
    candidate_steps = len(grid) * args.steps
    print(f"simd:   {kernel:7.3f} s kernel ({wall:.3f} s with setup), {1e9 * kernel / candidate_steps:.2f} ns "
          f"per candidate-step; all runs: {', '.join(f'{k:.3f}' for _, k in simd_times)} s; "
          f"covered {simd.fraction:.6f} ({int(simd.covered.sum())} of {int(simd.reachable.sum())} cells)")
    one_call = min((run(arm, "simd", args.steps, grid, chunk_size=len(grid)) for _ in range(args.repeat)),
                   key=lambda r: r[1].elapsed_s)[1]
    same_map = all(np.array_equal(getattr(simd, a), getattr(one_call, a))
                   for a in ("first_candidate", "first_step", "fastest_candidate", "fastest_step"))
    print(f"one call: {one_call.elapsed_s:7.3f} s for all {len(grid)} candidates in one kernel call (the default "
          f"streams chunks of {CHUNK}: {kernel / one_call.elapsed_s:.2f}x its time); maps identical: {same_map}")
    floor = reach_floor(arm, grid, args.steps)
    print(f"floor:  {floor:7.3f} s for the SIMD reach search alone (same rollouts, a target nothing reaches): "
          f"the cells cost {kernel - floor:.3f} s")
    if not args.no_scalar:
        wall_s, scalar = run(arm, "scalar", args.steps, grid)
        print(f"scalar: {scalar.elapsed_s:7.3f} s kernel ({wall_s:.3f} s with setup), "
              f"{1e9 * scalar.elapsed_s / candidate_steps:.2f} ns per candidate-step; "
              f"covered {scalar.fraction:.6f} ({int(scalar.covered.sum())} of {int(scalar.reachable.sum())} cells)")
        same = all(np.array_equal(getattr(simd, a), getattr(scalar, a))
                   for a in ("first_candidate", "first_step", "fastest_candidate", "fastest_step"))
        print(f"scalar / simd: {scalar.elapsed_s / kernel:.1f}x; maps identical: {same}; "
              f"fractions equal: {simd.fraction == scalar.fraction}")
    print(f"load average after: {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
