"""Classic DEP through the simulated body: the compiled run against a plain Python loop over Pinocchio.

The paper's arm (urdf/planar_2dof) turned into the x–z plane (gravity acts), 30 N m servos, the
body's DEP defaults with κ = 2, 1 kHz physics (RK4) and 50 Hz control, 30 s simulated; also
the 3-DOF arm. Two implementations, timed in the same run:

1. ``dep_arm.body.simulate``: one compiled kernel for the whole run (``wall_s``: after the
   compile or cache load), best of ``--repeat``;
2. ``dep_arm.body.reference.reference_run``: one Python iteration per physics step, four
   ``pin.aba`` calls per RK4 step, the same torques and DEP (``dep.dep_step``), on the first
   ``--baseline-seconds`` and extrapolated (it is linear in the simulated time).

Also the first compile, in a fresh process with an empty numba cache. Prints Markdown tables;
the machine may be shared, so the load average before and after is printed.
Run: ``PYTHONPATH=src python bench/bench_body.py`` (``--quick``: 3 s of baseline, 3 repeats).
"""

from __future__ import annotations

import argparse
import os
import platform
import subprocess
import sys
import tempfile
import time

from dep_arm.body import simulate
from dep_arm.body.controller import body_params, initial_angles, sensor_noise
from dep_arm.body.model import body_arrays, pinocchio_model
from dep_arm.body.reference import reference_run
from dep_arm.body.result import BodyOptions
from dep_arm.kinematics import Arm

ARMS = {"planar_2dof": "urdf/planar_2dof/planar_2dof.urdf", "planar_3dof": "urdf/planar_3dof/planar_3dof.urdf"}
OPTIONS = BodyOptions(seconds=30.0, plane="xz", effort=30.0)
PARAMS = body_params(kappa=2.0)

FIRST_COMPILE = """
import time
t = time.perf_counter()
from dep_arm.body import simulate
from dep_arm.body.result import BodyOptions
from dep_arm.kinematics import Arm
simulate(Arm.from_urdf({urdf!r}), None, BodyOptions(seconds=1.0))
print(time.perf_counter() - t)
"""


def compiled(arm, repeat: int) -> float:
    simulate(arm, PARAMS, BodyOptions(seconds=0.1, plane="xz", effort=30.0))  # compile or load
    return min(simulate(arm, PARAMS, OPTIONS).wall_s for _ in range(repeat))


def baseline(arm, seconds: float) -> float:
    options = BodyOptions(**{**OPTIONS.to_dict(), "seconds": seconds})
    body, model = body_arrays(arm, options), pinocchio_model(arm, options)
    ticks, steps = int(round(seconds * options.control_hz)), int(options.physics_hz / options.control_hz)
    q0 = initial_angles(arm.joint_centre, arm.joint_half_range, options.seed)
    noise = sensor_noise(0.0, ticks, arm.n_joints, options.seed)
    start = time.perf_counter()
    reference_run(model, body, q0, PARAMS, arm.joint_centre, arm.joint_half_range, ticks, steps,
                  1.0 / options.physics_hz, ee_frame_id=arm.ee_frame_id, noise=noise)
    return (time.perf_counter() - start) * OPTIONS.seconds / seconds


def first_compile(urdf: str) -> float:
    with tempfile.TemporaryDirectory() as cache:
        env = {**os.environ, "NUMBA_CACHE_DIR": cache}
        out = subprocess.run([sys.executable, "-c", FIRST_COMPILE.format(urdf=urdf)], env=env, check=True,
                             capture_output=True, text=True)
    return float(out.stdout.strip().splitlines()[-1])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="3 s of baseline, 3 repeats")
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--baseline-seconds", type=float, default=10.0)
    args = parser.parse_args()
    repeat, base_s = (3, 3.0) if args.quick else (args.repeat, args.baseline_seconds)
    print(f"{platform.processor() or platform.machine()}, Python {platform.python_version()}, "
          f"load average before: {os.getloadavg()[0]:.2f}\n")
    print("| arm | implementation | wall for 30 s simulated [s] | × real time | × the Python loop |")
    print("|---|---|---:|---:|---:|")
    for name, urdf in ARMS.items():
        arm = Arm.from_urdf(urdf)
        fast, slow = compiled(arm, repeat), baseline(arm, base_s)
        print(f"| {name} | compiled kernel (best of {repeat}) | {fast:.3f} | {OPTIONS.seconds / fast:.0f} | "
              f"{slow / fast:.0f} |")
        print(f"| {name} | Python loop over pin.aba ({base_s:g} s, extrapolated) | {slow:.2f} | "
              f"{OPTIONS.seconds / slow:.1f} | 1 |")
    print(f"\nfirst compile (fresh process, empty cache, 1 s simulated): {first_compile(ARMS['planar_2dof']):.1f} s")
    print(f"load average after: {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
