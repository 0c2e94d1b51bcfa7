"""The reference rollout (Python stepper + Pinocchio), as the search re-runs a not-found best candidate.

    PYTHONPATH=src python bench/bench_reference.py

Times :func:`dep_arm.rollout.simulate` for 20,000 steps of one candidate, reach and circle, on the
paper's arm from start (0.6, 0.3) m with κ = 2, τ = 10 (best of 3, after a short warm-up). Not part
of the unit tests.
"""

from __future__ import annotations

import math
import time

import numpy as np

from dep_arm.kinematics import Arm, default_urdf_path
from dep_arm.params import DepParams
from dep_arm.rollout import simulate
from dep_arm.search.search import make_circle_task, start_pose
from dep_arm.tasks import ReachTask

STEPS = 20_000


def main() -> None:
    arm = Arm.from_urdf(default_urdf_path())
    q = start_pose(arm, [0.6, 0.3])
    x0 = (q - arm.joint_centre) / arm.joint_half_range
    C0 = np.array([[1 / 7, -1.0], [5 / 7, 5 / 7]])
    params = DepParams(kappa=2.0, tau=10.0)
    for name, task in (("reach", ReachTask(target=[-0.2, 0.7], tolerance=1e-9)),
                       ("circle", make_circle_task(arm, q, 0.5, 2 * math.pi / 100, 1e-9))):
        simulate(arm, task, params, C0, x0, q, 100)
        times = []
        for _ in range(3):
            t0 = time.perf_counter()
            simulate(arm, task, params, C0, x0, q, STEPS, stop_at_hit=False)
            times.append(time.perf_counter() - t0)
        print(f"{name}: {min(times):.3f} s for {STEPS:,} steps (best of 3)")


if __name__ == "__main__":
    main()
