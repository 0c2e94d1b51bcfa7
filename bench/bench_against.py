"""A kernel timed on this tree and on an earlier commit in the same run: the ratio of a refactor.

For a change that must not cost speed (a helper folded into a kernel, arguments bundled), each case
runs in a fresh process on both trees — the earlier commit's ``src/`` (and ``urdf/``) exported by ``git archive``
into a temporary folder, each tree with its own numba cache — alternating between the two trees for
``--rounds`` rounds, so load on a shared machine falls on both. A case's time is the best of its
rounds, after one warm-up call (compile or cache load) in each process. Prints a Markdown table of
the times and the ratio this tree / base (< 1: faster now).

``--cpu``: one numba thread and the process's CPU time instead of wall time. On a machine shared
with other work, wall time swings with everyone else's load (two wall-time runs here disagreed by
±40 %); the CPU time of one thread is the kernel's own work and barely moves.

Run: ``python bench/bench_against.py --base d9681b6`` (``--cases scalar-reach,body``: some cases).
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

#: What every case has: the paper's two-link arm built by hand (as bench_search.py), the 8⁴ grid.
SETUP = """
import math, time
import numpy as np
import dep_arm
from dep_arm.drivers import JointRange
from dep_arm.params import DepParams
assert dep_arm.__file__.startswith({src!r}), dep_arm.__file__
DEP = DepParams(tau=10.0, kappa=2.0, rho=1e-6, h=0.0)
ARM = (np.array([[0.0, 0.0, 0.0], [0.5, 0.0, 0.0]]), np.array([np.eye(3), np.eye(3)]),
       np.array([[0.0, 0.0, 1.0], [0.0, 0.0, 1.0]]), np.array([0, 1], dtype=np.int64), np.array([0.5, 0.0, 0.0]))
JOINTS = JointRange(np.zeros(2), np.full(2, math.pi))
g = np.linspace(-1.0, 1.0, 8)
GRID = np.ascontiguousarray(np.array(np.meshgrid(g, g, g, g, indexing="ij")).reshape(4, -1).T.reshape(-1, 2, 2))
X0 = np.array([0.1, 0.6])
TARGET = np.array([-0.4, 0.5, 0.0])
def best(run, repeat, clock):
    run()
    times = []
    for _ in range(repeat):
        t = clock()
        run()
        times.append(clock() - t)
    print(min(times))
"""

#: case -> (what it times, the code that defines run()); every case simulates every step (tol 1e-12).
CASES = {
    "scalar-reach": ("engine.scalar.reach_search, 4096 × 2,000 steps", """
from dep_arm.engine.scalar import reach_search
run = lambda: reach_search(GRID, X0, DEP, 2000, JOINTS, ARM, TARGET, 1e-12)
"""),
    "scalar-circle": ("engine.scalar.circle_search, 4096 × 2,000 steps", """
from dep_arm.engine.scalar import circle_search
run = lambda: circle_search(GRID, X0, DEP, 2000, np.array([0.2, 1.1]), 2 * math.pi / 100, ARM, np.zeros(3),
                            np.array([0.0, 0.0, 1.0]), 0.5, 1e-12)
"""),
    "null-dep": ("engine.null_models.null_rollouts 'dep', 4096 × 2,000 steps, 2 workers", """
from dep_arm.engine.null_models import null_rollouts
lim = np.full(2, math.pi)
run = lambda: null_rollouts("dep", GRID, X0, DEP, 2000, JOINTS, -lim, lim, ARM, TARGET, 1e-12, workers=2,
                            cycles=False)
"""),
    "null-hebbian": ("engine.null_models.null_rollouts 'hebbian', 4096 × 2,000 steps, 2 workers", """
from dep_arm.engine.null_models import null_rollouts
lim = np.full(2, math.pi)
run = lambda: null_rollouts("hebbian", GRID, X0, DEP, 2000, JOINTS, -lim, lim, ARM, TARGET, 1e-12, workers=2,
                            cycles=False)
"""),
    "body": ("body.simulate, planar_2dof in x–z, κ = 2, 10 s at 1 kHz", """
from dep_arm.body import simulate
from dep_arm.body.controller import body_params
from dep_arm.body.result import BodyOptions
from dep_arm.kinematics import Arm
arm = Arm.from_urdf({root!r} + "/urdf/planar_2dof/planar_2dof.urdf")
options, params = BodyOptions(seconds=10.0, plane="xz", effort=30.0), body_params(kappa=2.0)
run = lambda: simulate(arm, params, options)
"""),
    "replay-reach": ("engine.trajectory.reach_trajectories, 4096 × 2,000 steps, all steps", """
from dep_arm.engine.trajectory import reach_trajectories
X = np.broadcast_to(X0, (len(GRID), 2))
run = lambda: reach_trajectories(X, GRID, DEP, 2000, JOINTS, ARM, TARGET, 1e-12, until="steps", cycles=False)
"""),
    "replay-circle": ("engine.trajectory.circle_trajectories, 4096 × 2,000 steps, all steps, noise on half", """
from dep_arm.engine.trajectory import circle_trajectories
X = np.broadcast_to(X0, (len(GRID), 2))
sigma = np.where(np.arange(len(GRID)) % 2 == 0, 1e-3, 0.0)
run = lambda: circle_trajectories(X, GRID, DEP, 2000, np.array([0.2, 1.1]), 2 * math.pi / 100, ARM, np.zeros(3),
                                  np.array([0.0, 0.0, 1.0]), 0.5, 1e-12, sigma=sigma, until="steps",
                                  cycles=False)
"""),
    "simd-reach": ("engine.simd.reach_search, 4096 × 20,000 steps, cycles=False", """
from dep_arm.engine.simd import reach_search
run = lambda: reach_search(GRID, X0, DEP, 20000, JOINTS, ARM, TARGET, 1e-12, cycles=False)
"""),
}


def time_case(src: Path, cache: Path, case: str, repeat: int, cpu: bool) -> float:
    clock = "time.process_time" if cpu else "time.perf_counter"
    code = SETUP.format(src=str(src)) + CASES[case][1].format(root=str(ROOT)) + f"best(run, {repeat}, {clock})\n"
    env = {**os.environ, "PYTHONPATH": str(src), "NUMBA_CACHE_DIR": str(cache)}
    if cpu:
        env["NUMBA_NUM_THREADS"] = "1"
    out = subprocess.run([sys.executable, "-c", code], env=env, check=True, capture_output=True, text=True)
    return float(out.stdout.strip().splitlines()[-1])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--base", required=True, help="the earlier commit (e.g. main's)")
    parser.add_argument("--cases", default=",".join(CASES), help=f"comma-separated, of: {', '.join(CASES)}")
    parser.add_argument("--rounds", type=int, default=3, help="processes per tree and case, alternating")
    parser.add_argument("--repeat", type=int, default=3, help="timed calls per process")
    parser.add_argument("--cpu", action="store_true", help="one numba thread, CPU time (robust to a loaded machine)")
    args = parser.parse_args()
    cases = args.cases.split(",")
    unknown = sorted(set(cases) - set(CASES))
    if unknown:
        parser.error(f"--cases: unknown {', '.join(unknown)}; valid: {', '.join(CASES)}")
    with tempfile.TemporaryDirectory() as tmp:
        base = Path(tmp) / "base"
        base.mkdir()
        archive = subprocess.run(["git", "-C", str(ROOT), "archive", args.base, "src", "urdf"], check=True,
                                 capture_output=True).stdout
        subprocess.run(["tar", "-x", "-C", str(base)], input=archive, check=True)
        trees = {"base": (base / "src").resolve(), "this": (ROOT / "src").resolve()}
        load = os.getloadavg()[0]
        clock = "CPU time, 1 numba thread" if args.cpu else "wall time"
        print(f"base {args.base}; {args.rounds} rounds × best of {args.repeat}, {clock}; "
              f"load average {load:.2f} before\n")
        print("| case | what | base [s] | this tree [s] | this / base |\n|---|---|---:|---:|---:|")
        for case in cases:
            best = {name: float("inf") for name in trees}
            for _ in range(args.rounds):
                for name, src in trees.items():
                    best[name] = min(best[name], time_case(src, Path(tmp) / f"cache-{name}", case, args.repeat,
                                                           args.cpu))
            print(f"| {case} | {CASES[case][0]} | {best['base']:.3f} | {best['this']:.3f} | "
                  f"{best['this'] / best['base']:.3f} |", flush=True)
        print(f"\nload average {os.getloadavg()[0]:.2f} after")


if __name__ == "__main__":
    main()
