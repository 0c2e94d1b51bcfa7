"""What the default robustness costs: ``elapsed_s`` of reach/circle with and without ``--no-robust``.

Every reach and circle answer now carries its robustness (K = 16 perturbed re-runs: x0 moved by a
relative 1e-9, libm's tanh; :func:`dep_arm.robustness.solution_robustness`), inside the search's
``elapsed_s``. This measures, for a few representative commands (an early reach hit, a late circle
hit that survives, a late fragile circle hit, a search that finds nothing), the search's
``elapsed_s`` with the default robustness and with ``--no-robust``, in the same process after a
warm-up (kernels compiled and loaded), alternating the two so that load drifts hit both alike.
Each command's ratio is of the medians of ``--repeat`` runs; the worst ratio is the number to
watch (the acceptance bar: at most 1.10).

    PYTHONPATH=src python bench/bench_robust_default.py [--repeat 7] [--json docs/results/robust-default-cost.json]

It also checks that the default's robustness is exactly ``--robust 16``'s and the routine's own
(:func:`~dep_arm.robustness.solution_robustness` called alone after the search), and that the
answer (C0, search step, hit step) is the same with and without it.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import sys
import time

import numpy as np

COMMANDS = {
    "reach, early hit": ("reach", (0.6, 0.3), {"target": (-0.5, 0.5)}),
    "circle, late hit": ("circle", (0.6, 0.3), {"radius": 0.6}),
    "circle, fragile late hit": ("circle", (0.3, 0.5), {"radius": 0.6}),
    "reach, not found": ("reach", (0.6, 0.3), {"target": (0.2, -0.6), "tolerance": 1e-4}),
}


def _task(arm, kind, extra):
    from dep_arm.search.search import make_circle_task
    from dep_arm.tasks import ReachTask

    if kind == "reach":
        return ReachTask(target=extra["target"], **({"tolerance": extra["tolerance"]} if "tolerance" in extra else {}))
    return make_circle_task(arm, None, extra["radius"])


def _once(arm, kind, start, extra, robust):
    from dep_arm.runs import run_search

    return run_search(arm, _task(arm, kind, extra), start, record=False, robust=robust).result


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=7)
    parser.add_argument("--json", help="write the table as JSON here")
    args = parser.parse_args()

    from dep_arm.kinematics import Arm, default_urdf_path

    arm = Arm.from_urdf(default_urdf_path())
    load_before = os.getloadavg()[0]
    rows = []
    for name, (kind, start, extra) in COMMANDS.items():
        default = _once(arm, kind, start, extra, {"K": 16})  # warm-up: kernels loaded, replays compiled
        plain = _once(arm, kind, start, extra, None)
        explicit = _once(arm, kind, start, extra, {"K": 16, "perturb": ("x0", "tanh"), "delta": 1e-9})
        assert default.robustness == explicit.robustness, name  # the default is --robust 16, exactly
        if default.found:  # and the routine's own answer, called on its own after the search
            from dep_arm.robustness import solution_robustness

            alone = solution_robustness(arm, default.task, default.params, default.C0, default.x0,
                                        q_start=default.q_start, steps=default.rollout_steps, K=16)
            assert alone.to_json() == default.robustness, name
        assert (plain.found, plain.search_steps, plain.hit_step) == (default.found, default.search_steps,
                                                                     default.hit_step), name
        assert np.array_equal(plain.C0, default.C0), name
        with_robust, without = [], []
        for _ in range(args.repeat):
            with_robust.append(_once(arm, kind, start, extra, {"K": 16}).elapsed_s)
            without.append(_once(arm, kind, start, extra, None).elapsed_s)
        a, b = statistics.median(with_robust), statistics.median(without)
        r = default.robustness
        rows.append({"command": name, "found": default.found, "search_steps": default.search_steps,
                     "hit_step": default.hit_step, "robustness": None if r is None else f"{r['k']}/{r['K']}",
                     "elapsed_s_default": a, "elapsed_s_no_robust": b, "ratio": a / b,
                     "min_default": min(with_robust), "min_no_robust": min(without)})
    load_after = os.getloadavg()[0]
    print(f"# default robustness vs --no-robust ({platform.processor() or platform.machine()}, "
          f"{os.cpu_count()} CPUs, load {load_before:.1f} → {load_after:.1f}, median of {args.repeat})\n")
    print("| command | answer | robustness | elapsed_s default | elapsed_s --no-robust | ratio |")
    print("|---|---|---|---|---|---|")
    for row in rows:
        answer = (f"step {row['search_steps']}, hit {row['hit_step']}" if row["found"] else "not found")
        print(f"| {row['command']} | {answer} | {row['robustness'] or '—'} | {row['elapsed_s_default']:.3f} | "
              f"{row['elapsed_s_no_robust']:.3f} | {row['ratio']:.3f} |")
    worst = max(rows, key=lambda row: row["ratio"])
    print(f"\nworst ratio: {worst['ratio']:.3f} ({worst['command']})")
    if args.json:
        with open(args.json, "w") as f:
            json.dump({"command": " ".join(["python", "bench/bench_robust_default.py", *sys.argv[1:]]),
                       "date_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
                       "load_average": [load_before, load_after], "cpus": os.cpu_count(), "repeat": args.repeat,
                       "rows": rows, "worst_ratio": worst["ratio"]}, f, indent=2)


if __name__ == "__main__":
    main()
