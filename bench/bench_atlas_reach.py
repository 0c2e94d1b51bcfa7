"""Latency of reach answers from the atlas against the grid search, on random (start, target) pairs.

Usage: python bench/bench_atlas_reach.py ATLAS_DIR [--pairs 1000] [--search-pairs 30] [--python-pairs 200]
       [--seed 2023] [--threads 0]

Warm: the index is opened and every kernel loaded before the clock. Per pair, what ``dep-arm
reach --atlas`` does before any fallback: the query, then :func:`dep_arm.atlas.reach.verify_candidates`
(the kernel's rollouts of the 64 candidates from the actual start, to 256, 2,048, then 20,000
steps until one reaches, and the reference re-run of the soonest), each timed. The reference
re-run alone (:func:`dep_arm.atlas.reach.reference_rollout`) is timed again on each answer, and
the same re-run by the Python reference stepper (:func:`dep_arm.rollout.simulate`, what it cost
before) on the first ``--python-pairs`` answers, checked equal. Reported: the fraction
answered without fallback, the median and p99 latency of the answered ones (wall and CPU
seconds), and the grid search's own elapsed_s on the first ``--search-pairs`` pairs in the same
run as the baseline (both from after the start's IK, as SearchResult.elapsed_s). The load
average says how loaded the machine was. Writes one JSON object on stdout.
"""

from __future__ import annotations

import argparse
import json
import os
import time

import numpy as np


def _stats(values) -> dict:
    a = 1e3 * np.asarray(values, dtype=float)
    if not a.size:
        return {"n": 0}
    return {"n": int(a.size), "median_ms": float(np.median(a)), "p99_ms": float(np.quantile(a, 0.99)),
            "mean_ms": float(a.mean())}


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("atlas")
    parser.add_argument("--pairs", type=int, default=1000)
    parser.add_argument("--search-pairs", type=int, default=30)
    parser.add_argument("--python-pairs", type=int, default=200)
    parser.add_argument("--threads", type=int, default=0, help="numba threads (0: numba's default)")
    parser.add_argument("--seed", type=int, default=2023)
    parser.add_argument("--tolerance", type=float, default=0.01)
    args = parser.parse_args()

    import numba

    if args.threads:
        numba.set_num_threads(args.threads)
    from dep_arm.atlas import open_atlas
    from dep_arm.atlas.reach import DEFAULT_TRIES, reference_rollout, verify_candidates
    from dep_arm.experiments import protocols
    from dep_arm.kinematics import Arm, default_urdf_path
    from dep_arm.params import DepParams
    from dep_arm.rollout import simulate
    from dep_arm.search.engines import run_kernel
    from dep_arm.search.search import check_search, search
    from dep_arm.tasks import ReachTask

    load_before = os.getloadavg()
    arm = Arm.from_urdf(default_urdf_path())
    index = open_atlas(args.atlas)
    params, steps, grid = DepParams(**index.identity["params"]), index.identity["steps"], index.grid()
    starts = protocols.random_positions(arm, args.pairs, args.seed, protocols.STARTS)
    targets = protocols.random_positions(arm, args.pairs, args.seed, protocols.TARGETS)
    prepared = []
    for start, target in zip(starts, targets):
        task = ReachTask(target=target, tolerance=args.tolerance)
        setup = check_search(arm, task, start, params, steps=steps, grid=grid)
        prepared.append((start, task, setup.q_start, setup.x0))
    # Warm-up: the kernels loaded (search, verification, replay), the index pages read once.
    start, task, q_start, x0 = prepared[0]
    C0 = grid.candidate(0)[None]
    run_kernel("simd", task, arm, params, C0, x0, q_start, 10)
    reference_rollout(arm, task, params, C0[0], x0, q_start, 10)
    search(arm, task, start, params, steps=10, grid=grid)
    for start, task, _, _ in prepared:
        index.query(start, task.target, task.tolerance, DEFAULT_TRIES)
    phases = {"query": [], "verify": [], "reference": [], "answer": [], "answer_cpu": [], "python_reference": []}
    tries, hit_steps, positions, answered = [], [], [], 0
    for start, task, q_start, x0 in prepared:
        c0, t0 = time.process_time(), time.perf_counter()
        proposals = index.query(start, task.target, task.tolerance, DEFAULT_TRIES)
        C0s = np.stack([p.C0 for p in proposals])
        t1 = time.perf_counter()
        offset, rollout, tried, _, _ = verify_candidates(arm, task, params, C0s, x0, q_start, steps=steps)
        t2, c2 = time.perf_counter(), time.process_time()
        if offset is None:
            continue
        answered += 1
        for name, value in (("query", t1 - t0), ("verify", t2 - t1), ("answer", t2 - t0), ("answer_cpu", c2 - c0)):
            phases[name].append(value)
        tries.append(tried)
        positions.append(offset + 1)
        hit_steps.append(rollout.hit_step)
        t3 = time.perf_counter()
        again = reference_rollout(arm, task, params, C0s[offset], x0, q_start, rollout.hit_step)
        phases["reference"].append(time.perf_counter() - t3)
        if answered > args.python_pairs:
            continue
        t4 = time.perf_counter()
        old = simulate(arm, task, params, C0s[offset], x0, q_start, rollout.hit_step)
        phases["python_reference"].append(time.perf_counter() - t4)
        for name in ("x", "C", "C_hat", "joint_angles", "ee", "error"):
            assert np.array_equal(getattr(old, name), getattr(again, name)), name
        assert old.hit_step == again.hit_step == rollout.hit_step
    search_s = [search(arm, task, start, params, steps=steps, grid=grid).elapsed_s
                for start, task, _, _ in prepared[:args.search_pairs]]
    answer_ms = np.median(phases["answer"])
    compared = len(phases["python_reference"])
    print(json.dumps({
        "atlas": os.path.basename(os.path.normpath(args.atlas)), "resolution": index.resolution,
        "keep": index.meta["keep"], "index_bytes": index.nbytes, "pairs": args.pairs, "seed": args.seed,
        "tolerance": args.tolerance, "answered": answered, "answered_fraction": answered / args.pairs,
        "answered_latency": _stats(phases["answer"]), "answered_cpu": _stats(phases["answer_cpu"]),
        "phases": {k: _stats(v) for k, v in phases.items() if k not in ("answer", "answer_cpu")},
        "answer_with_python_reference_median_ms": 1e3 * float(np.median(
            np.array(phases["answer"][:compared]) - np.array(phases["reference"][:compared])
            + np.array(phases["python_reference"]))),
        "answer_median_ms_same_answers": 1e3 * float(np.median(phases["answer"][:compared])),
        "atlas_tries_median": float(np.median(tries)), "answer_position_median": float(np.median(positions)),
        "hit_step_median": float(np.median(hit_steps)),
        "hit_step_p99": float(np.quantile(hit_steps, 0.99)),
        "search": _stats(search_s), "speedup_median": float(np.median(search_s) / answer_ms),
        "numba_threads": numba.get_num_threads(), "cpus": os.cpu_count(),
        "load_average_before": load_before, "load_average_after": os.getloadavg()},
        indent=1))


if __name__ == "__main__":
    main()
