"""Fixed problems with exact answers: the same on every machine, or the arithmetic contract is broken.

``tests/golden_answers.json`` holds, for each problem below, its parameters (all of them, stated
explicitly, so that a later change of a default leaves the problem what it was) and the answers the
search gave when the file was made: search step, hit step, the best candidate, the best error, and
the bits of x0 (the start pose's DEP input, from Pinocchio's IK: outside the contract, so a change
there is named as such), and digests of the reported rollout's DEP path and joint angles (eqs 6-12
with no kinematics: the contract, bit for bit). ``tests/test_golden.py`` re-runs every problem and compares; the file is
regenerated only by ``bench/make_golden.py``, deliberately (see its docstring).

The problems cover what a rounding difference would move first: hits after DEP step 200 (where the
chaos of DEP transients amplifies a last-bit difference to O(1)), the C reset, ``fastest``, both
engines, the 3-joint arm with the Sobol sampler, an arm moving in the x-z plane, circles, a search
that finds nothing, and cells of a coverage map.
"""

from __future__ import annotations

import hashlib
import os
import platform
import sys
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
GOLDEN_FILE = Path(__file__).resolve().parent / "golden_answers.json"

#: The defaults of the paper's system when this file was written, stated once so that every
#: problem names its parameters explicitly.
PAPER_DEP = {"tau": 10.0, "kappa": 2.0, "rho": 1e-6, "h": 0.0, "c_reset": False}
PAPER_GRID = {"sampler": "grid", "size": 8, "low": -1.0, "high": 1.0}
PAPER_ARM = {"urdf": "planar_2dof/planar_2dof.urdf"}
ARM_3DOF = {"urdf": "planar_3dof/planar_3dof.urdf"}
ARM_XZ = {"planar": {"links": [0.5, 0.5], "plane": "xz"}}
SOBOL_3 = {"sampler": "sobol", "candidates": 4096, "seed": 0, "low": -1.0, "high": 1.0}
OMEGA = 0.06283185307179587  # 2π/100 [rad/step]


def _reach(name, start, target, *, arm=PAPER_ARM, dep=PAPER_DEP, grid=PAPER_GRID, tolerance=0.01,
           steps=20_000, objective="first", engine="simd"):
    return {"name": name, "kind": "reach", "arm": arm, "start": start, "target": target, "tolerance": tolerance,
            "dep": dep, "grid": grid, "steps": steps, "objective": objective, "engine": engine}


def _circle(name, start, radius, *, arm=PAPER_ARM, dep=PAPER_DEP, grid=PAPER_GRID, tolerance=0.01,
            omega=OMEGA, steps=20_000, engine="simd", degenerate="miss"):
    return {"name": name, "kind": "circle", "arm": arm, "start": start, "radius": radius, "omega": omega,
            "degenerate": degenerate, "tolerance": tolerance, "dep": dep, "grid": grid, "steps": steps,
            "objective": "first", "engine": engine}


# Starts, targets and radii of the seed-0 reach and circle protocols (docs/results), exactly.
_S = {
    "a": [0.007847089530103407, 0.003526656357239921, 0.0],
    "b": [0.13433080851147677, 0.7390471320948576, 0.0],
    "c": [-0.26860765903277584, -0.033329698503335226, 0.0],
    "d": [0.742610795029478, 0.1026206263553936, 0.0],
    "e": [0.06737065869439335, -0.9683072483217087, 0.0],
    "f": [-0.0158012004104513, 0.0494359005120204, 0.0],
    "g": [-0.01419378354335682, 0.2020665971742308, 0.0],
    "p": [-0.10614040437263686, -0.8322854996612032, 0.0],
    "q": [0.6953984468760238, -0.3180255517887805, 0.0],
}
_T = {
    "A": [-0.8571379439690512, 0.4831534811833242, 0.0],
    "B": [-0.6060155738116316, 0.3001226719581064, 0.0],
    "C": [0.8325073131110181, -0.06766053000453562, 0.0],
    "D": [-0.1193433345967802, 0.31165518121643887, 0.0],
}
_C_RESET = dict(PAPER_DEP, c_reset=True)

PROBLEMS = [
    _reach("reach readme example", [0.6, 0.3, 0.0], [-0.5, 0.5, 0.0]),
    _reach("reach late hit a-A", _S["a"], _T["A"]),
    _reach("reach late hit b-B", _S["b"], _T["B"]),
    _reach("reach late hit c-B", _S["c"], _T["B"]),
    _reach("reach late hit d-A", _S["d"], _T["A"]),
    _reach("reach late hit d-B", _S["d"], _T["B"]),
    _reach("reach late hit e-B", _S["e"], _T["B"]),
    _reach("reach f-C, start near the base", _S["f"], _T["C"]),
    _reach("reach early hit g-D", _S["g"], _T["D"]),
    _reach("reach tolerance 0.005", [0.6, 0.3, 0.0], [-0.5, 0.5, 0.0], tolerance=0.005),
    _reach("reach kappa 3 tau 50", _S["c"], _T["B"], dep=dict(PAPER_DEP, kappa=3.0, tau=50.0)),
    _reach("reach not found (2000 steps, 1 mm)", [0.6, 0.3, 0.0], [-0.2, 0.7, 0.0], tolerance=0.001, steps=2000),
    _reach("reach c reset readme example", [0.6, 0.3, 0.0], [-0.5, 0.5, 0.0], dep=_C_RESET),
    _reach("reach c reset d-A", _S["d"], _T["A"], dep=_C_RESET),
    _reach("reach fastest readme example", [0.6, 0.3, 0.0], [-0.5, 0.5, 0.0], objective="fastest"),
    _reach("reach fastest b-B", _S["b"], _T["B"], objective="fastest"),
    _reach("reach scalar engine b-B", _S["b"], _T["B"], engine="scalar"),
    _reach("reach 3-joint sobol", [0.6, 0.3, 0.0], [-0.5, 0.5, 0.0], arm=ARM_3DOF, grid=SOBOL_3),
    _reach("reach 3-joint sobol d-A", _S["d"], _T["A"], arm=ARM_3DOF, grid=SOBOL_3),
    _reach("reach x-z plane", [0.6, 0.0, 0.3], [-0.5, 0.0, 0.5], arm=ARM_XZ),
    _reach("reach x-z plane b-B", [0.13433080851147677, 0.0, 0.7390471320948576],
           [-0.6060155738116316, 0.0, 0.3001226719581064], arm=ARM_XZ),
    _circle("circle late p r=0.581", _S["p"], 0.5810313649902127),
    _circle("circle late p r=0.422", _S["p"], 0.4219502335948697),
    _circle("circle late q r=0.165", _S["q"], 0.16465923133854998),
    _circle("circle readme example", [0.6, 0.3, 0.0], 0.5),
    _circle("circle c reset", _S["q"], 0.4219502335948697, dep=_C_RESET),
    _circle("circle omega 2pi/50", [0.6, 0.3, 0.0], 0.5, omega=0.12566370614359174),
    _circle("circle scalar engine", _S["q"], 0.16465923133854998, engine="scalar"),
    _circle("circle 3-joint sobol", [0.6, 0.3, 0.0], 0.5, arm=ARM_3DOF, grid=SOBOL_3),
    _circle("circle x-z plane", [0.6, 0.0, 0.3], 0.5, arm=ARM_XZ),
    _circle("circle hold rule, nilpotent C0", [-0.37810392680406546, -0.19319240572503538, 0.0],
            0.16465923133854998, degenerate="hold"),
    _circle("circle hold rule, scalar engine", [-0.37810392680406546, -0.19319240572503538, 0.0],
            0.16465923133854998, degenerate="hold", engine="scalar"),
]

#: One coverage map; the answers are the first and fastest candidate and step of these cells
#: (index offsets from the map's centre, in cells) and the covered count of the whole map.
COVERAGE = {"name": "coverage 0.05 m from the readme start", "kind": "coverage", "arm": PAPER_ARM,
            "start": [0.6, 0.3, 0.0], "resolution": 0.05, "tolerance": 0.025, "dep": PAPER_DEP,
            "grid": PAPER_GRID, "steps": 20_000, "engine": "simd",
            "cells": [[0, 5], [-10, 6], [12, -3], [3, 3], [-4, -15], [18, 2], [-7, 7]]}


def load_arm(spec: dict, workdir: Path):
    """The arm of a problem: a bundled URDF by its name under ``urdf/``, or a generated planar arm."""
    from dep_arm.kinematics import Arm

    if "urdf" in spec:
        return Arm.from_urdf(REPO / "urdf" / spec["urdf"])
    from dep_arm.kinematics.generate import write_planar_arm

    planar = spec["planar"]
    path = workdir / f"planar_{planar['plane']}_{'_'.join(map(str, planar['links']))}.urdf"
    if not path.is_file():
        write_planar_arm(planar["links"], path, planar["plane"])
    return Arm.from_urdf(path)


def make_sampler(spec: dict, n: int):
    from dep_arm.search.grid import Grid
    from dep_arm.search.samplers import make_sampler as make

    if spec["sampler"] == "grid":
        return Grid(n, spec["size"], spec["low"], spec["high"])
    return make(spec["sampler"], n, candidates=spec["candidates"], seed=spec["seed"], low=spec["low"],
                high=spec["high"])


def _bits(values) -> list[str]:
    return [float(v).hex() for v in np.asarray(values, dtype=float).ravel()]


def digest(values) -> str:
    """SHA-256 of an array's float64 values (little-endian): a whole trajectory, bit for bit."""
    return hashlib.sha256(np.ascontiguousarray(values, dtype="<f8").tobytes()).hexdigest()


def solve(problem: dict, workdir: Path) -> dict:
    """The answers to one problem, as stored in the golden file."""
    from dep_arm.params import DepParams

    arm = load_arm(problem["arm"], workdir)
    params = DepParams(**problem["dep"])
    grid = make_sampler(problem["grid"], arm.n_joints)
    if problem["kind"] == "coverage":
        return _solve_coverage(problem, arm, params, grid)
    from dep_arm.search.search import make_circle_task, search, start_pose
    from dep_arm.tasks import ReachTask

    if problem["kind"] == "reach":
        task = ReachTask(target=problem["target"], tolerance=problem["tolerance"])
    else:
        q_start = start_pose(arm, problem["start"])
        task = make_circle_task(arm, q_start, problem["radius"], problem["omega"], problem["tolerance"],
                                problem["degenerate"])
    result = search(arm, task, problem["start"], params, steps=problem["steps"], grid=grid,
                    engine=problem["engine"], objective=problem["objective"])
    return {
        "found": result.found,
        "search_steps": result.search_steps,
        "hit_step": result.hit_step,
        "candidates_tried": result.candidates_tried,
        "best_candidate": result.best_candidate,
        "best_error": float(result.rollout.best),
        "C0": np.asarray(result.C0).tolist(),
        "x0_bits": _bits(result.x0),
        # The reference rollout of the reported C0 (to the hit, or every step): the DEP path and the
        # driver's joint angles are inside the contract (no Pinocchio), so they must match exactly.
        "rollout_steps_kept": int(result.rollout.steps),
        "dep_path_sha256": digest(result.rollout.x),
        "joint_angles_sha256": digest(result.rollout.joint_angles),
    }


def _solve_coverage(problem: dict, arm, params, grid) -> dict:
    from dep_arm.coverage.map import coverage_map

    cov = coverage_map(arm, problem["start"], params, resolution=problem["resolution"],
                       tolerance=problem["tolerance"], steps=problem["steps"], grid=grid, engine=problem["engine"])
    centre = cov.first_candidate.shape[0] // 2
    cells = {}
    for du, dv in problem["cells"]:
        i, j = centre + du, centre + dv
        cells[f"{du},{dv}"] = [int(cov.first_candidate[i, j]), int(cov.first_step[i, j]),
                               int(cov.fastest_candidate[i, j]), int(cov.fastest_step[i, j])]
    return {"cells": cells, "cells_covered": int(np.count_nonzero(cov.covered)),
            "cells_reachable": int(np.count_nonzero(cov.reachable)), "x0_bits": _bits(cov.x0)}


def machine() -> dict:
    """What made (or re-ran) the answers: CPU, its vector extensions, and the numeric stack."""
    import numba

    cpu, flags = platform.processor() or platform.machine(), ""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name") and cpu in ("", platform.processor() or platform.machine()):
                cpu = line.split(":", 1)[1].strip()
            if line.startswith("flags") and not flags:
                have = set(line.split(":", 1)[1].split())
                flags = " ".join(f for f in ("sse4_2", "avx", "avx2", "fma", "avx512f") if f in have)
    except OSError:
        pass
    return {"cpu": cpu, "cpu_flags": flags, "machine": platform.machine(), "os": platform.platform(),
            "python": sys.version.split()[0], "numpy": np.__version__, "numba": numba.__version__,
            "cpu_count": os.cpu_count()}
