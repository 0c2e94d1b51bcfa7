"""The compiled trajectory routine against the reference rollout it replaces, and its memory per step.

    PYTHONPATH=src python bench/bench_trajectory.py [--steps 20000]

One candidate of the paper's arm from start (0.6, 0.3) m, κ = 2, τ = 10 (bench_reference.py's
problem), reach (target (−0.2, 0.7) m) and circle (r = 0.5 m, ω = 2π/100), tolerance 1e-9 so no
hit ends it early, every step simulated (``until="steps"``), timed in the same run (best of 3
after a warm-up call):

* ``simulate``: :func:`dep_arm.rollout.simulate`, the Python stepper + Pinocchio, every state kept;
* ``replay``: :func:`dep_arm.engine.trajectory.replay` keeping nothing per step (its results only);
* ``replay, paths``: the same keeping x, C, θ, p and the error at every step (the recording's need);
* ``replay, 17 lanes x0+tanh``: the nominal and K = 16 perturbed rollouts of
  :func:`dep_arm.robustness.solution_robustness` (one block, libm tanh in 16 lanes, divergence tracked).

Memory per step: the bytes the result holds per simulated step (tracemalloc peak for ``simulate``;
the arrays' sizes for ``replay``). Not part of the unit tests.

Measured (2-core AMD EPYC, shared and noisy: repeated runs vary by up to 2×; numba 0.68): reach
simulate 0.63 s, replay 0.030 s (21×), with every path 0.029 s (96 B/step against simulate's
745 B/step), 17 lanes x0+tanh 0.042 s; circle simulate 0.72 s, replay 0.052 s (14×). One rollout
fills 1 of a block's 64 lanes, so 16 more cost little: the replay is the engine's block step
(~1.5 µs per step for 64 lanes), not a scalar loop.
"""

from __future__ import annotations

import argparse
import math
import time
import tracemalloc

import numpy as np

from dep_arm.engine.trajectory import replay
from dep_arm.kinematics import Arm, default_urdf_path
from dep_arm.params import DepParams
from dep_arm.robustness import perturbed_starts
from dep_arm.rollout import simulate
from dep_arm.search.search import make_circle_task, start_pose
from dep_arm.tasks import ReachTask


def best_of(fn, repeat=3):
    fn()
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return min(times), out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=20_000)
    steps = parser.parse_args().steps
    arm = Arm.from_urdf(default_urdf_path())
    q = start_pose(arm, [0.6, 0.3])
    x0 = (q - arm.joint_centre) / arm.joint_half_range
    C0 = np.array([[1 / 7, -1.0], [5 / 7, 5 / 7]])
    params = DepParams(kappa=2.0, tau=10.0)
    X17 = np.vstack([x0, perturbed_starts(x0, 16, 1e-9, 0)])
    libm17 = np.array([False] + [True] * 16)
    ref17 = np.array([-1] + [0] * 16)
    print(f"{steps:,} steps, one candidate; best of 3")
    print("| task | implementation | time [s] | × replay | bytes per step |")
    print("|---|---|---:|---:|---:|")
    for name, task in (("reach", ReachTask(target=[-0.2, 0.7], tolerance=1e-9)),
                       ("circle", make_circle_task(arm, q, 0.5, 2 * math.pi / 100, 1e-9))):
        t_ref, _ = best_of(lambda: simulate(arm, task, params, C0, x0, q, steps, stop_at_hit=False))
        tracemalloc.start()
        simulate(arm, task, params, C0, x0, q, steps, stop_at_hit=False)
        peak = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
        t_fast, tr = best_of(lambda: replay(arm, task, params, C0, x0[None], q_start=q, steps=steps, until="steps"))
        assert tr.steps_run[0] == steps
        t_paths, tp = best_of(lambda: replay(arm, task, params, C0, x0[None], q_start=q, steps=steps, every=1,
                                             until="steps"))
        path_bytes = sum(a.nbytes for a in (tp.x, tp.C, tp.joint_angles, tp.ee, tp.error))
        t_17, _ = best_of(lambda: replay(arm, task, params, C0, X17, q_start=q, steps=steps, libm_tanh=libm17,
                                         reference=ref17, until="steps"))
        rows = [("simulate (reference)", t_ref, peak / steps), ("replay", t_fast, 0.0),
                ("replay, paths every step", t_paths, path_bytes / steps),
                ("replay, 17 lanes x0+tanh", t_17, 0.0)]
        for label, t, per_step in rows:
            print(f"| {name} | {label} | {t:.4f} | {t / t_fast:.1f} | {per_step:,.0f} |")
        print(f"| {name} | **simulate / replay** | | **{t_ref / t_fast:.0f}×** | |")


if __name__ == "__main__":
    main()
