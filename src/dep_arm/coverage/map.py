"""Coverage maps of the reach space (paper title; DESIGN.md §5, "coverage of the task space")."""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from dep_arm.drivers import JointRange, ReachDriver
from dep_arm.errors import ParameterError
from dep_arm.numerics.fixed_order import dot, norm
from dep_arm.params import DEFAULT_STEPS, DepParams
from dep_arm.search.grid import Grid, check_searchable

if TYPE_CHECKING:
    from dep_arm.kinematics import Arm


@dataclass(frozen=True)
class CoverageMap:
    """Which cells of a planar arm's workspace some C0 candidate reaches from one start.

    Cell (i, j) has its centre at ``origin + (i − N)·resolution·e_u + (j − N)·resolution·e_v``.

    Attributes:
        resolution: cell size [m]; tolerance: reach tolerance ε around each centre [m].
        origin, e_u, e_v: the map's centre (the first joint's origin) and in-plane axes, (3,).
        reachable: cells whose centre the arm can reach at all, (2N+1, 2N+1) bool.
        first_candidate, first_step: the first candidate in grid order (1-based; 0: none) to
            reach the cell and its hit step (-1: none) — what ``dep-arm reach`` reports.
        fastest_candidate, fastest_step: the fewest-step candidate (``--objective fastest``).
        kept_candidate, kept_step: with ``keep`` = K, the K fewest-step candidates reaching the cell
            (1-based; 0: none) and their first steps there (-1: none), ranked, (2N+1, 2N+1, K);
            the first is the fastest. Empty (K = 0) unless asked for.
    """

    resolution: float
    tolerance: float
    origin: np.ndarray
    e_u: np.ndarray
    e_v: np.ndarray
    reachable: np.ndarray
    first_candidate: np.ndarray
    first_step: np.ndarray
    fastest_candidate: np.ndarray
    fastest_step: np.ndarray
    start: np.ndarray
    x0: np.ndarray
    params: DepParams
    steps: int
    grid: Grid
    elapsed_s: float
    kept_candidate: np.ndarray | None = None
    kept_step: np.ndarray | None = None

    @property
    def half_cells(self) -> int:
        return (self.reachable.shape[0] - 1) // 2

    def centre(self, i: int, j: int) -> np.ndarray:
        """Centre of cell (i, j) [m], shape (3,)."""
        N = self.half_cells
        return self.origin + ((i - N) * self.resolution) * self.e_u + ((j - N) * self.resolution) * self.e_v

    @property
    def covered(self) -> np.ndarray:
        return self.reachable & (self.first_candidate > 0)

    @property
    def fraction(self) -> float:
        return float(np.count_nonzero(self.covered) / max(1, np.count_nonzero(self.reachable)))

    def to_json(self) -> dict:
        cells = [{"center": self.centre(i, j).tolist(), "candidate": int(self.first_candidate[i, j]),
                  "step": int(self.first_step[i, j]), "fastest_candidate": int(self.fastest_candidate[i, j]),
                  "fastest_step": int(self.fastest_step[i, j])}
                 for i, j in zip(*np.nonzero(self.covered))]
        return {
            "coverage": self.fraction,
            "cells_reachable": int(np.count_nonzero(self.reachable)),
            "cells_covered": int(np.count_nonzero(self.covered)),
            "resolution": self.resolution,
            "tolerance": self.tolerance,
            "rollout_steps": self.steps,
            "elapsed_s": self.elapsed_s,
            "params": self.params.to_dict(),
            "initial_state": {"x_prev": self.x0.tolist(), "x": self.x0.tolist(), "x_next": self.x0.tolist()},
            "start": self.start.tolist(),
            "grid": self.grid.describe(),
            "cells": cells,
        }


#: Candidates per coverage kernel call: the candidates are never all materialised (8^9 for a 3-joint
#: grid), but a call lasts as long as its slowest lane, so calls are large (bench/bench_coverage.py:
#: chunks of 1024 took 2.46x the time of one call on the default map; this many take one call there).
CHUNK = 65536
#: Memory the per-thread cell maps may take [bytes]: 4 int64 maps of (2N+1)² cells per thread.
MAX_MAP_BYTES = 2**29


def check_cells(r_min: float, r_max: float, resolution: float, threads: int, maps: int = 1) -> int:
    """N, the map's half width in cells, or ParameterError when the map would be empty or too large
    (``maps``: how many sets of 4 int64 maps each thread holds, e.g. tolerances × (1 + kept/2))."""
    if resolution > r_max:
        raise ParameterError("resolution", resolution, f"is larger than the arm's reach ({r_max:.3g} m): no cell "
                             f"centre but the base's; use a resolution below {r_max / 2:.3g} m")
    side = 2 * r_max / resolution + 1  # a float: the side of 1e-300 m cells does not fit an int's float
    if side * side * threads * 32 * maps > MAX_MAP_BYTES:
        finest = 2 * r_max / (math.isqrt(MAX_MAP_BYTES // (threads * 32 * maps)) - 1)
        raise ParameterError("resolution", resolution, f"would need {side * side:.3g} cells ({side:.3g}² over the "
                             f"reach of {r_max:.3g} m), more than fit in memory; use a resolution ≥ {finest:.2g} m")
    return math.ceil(r_max / resolution)


def _plane_axes(normal: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """In-plane axes (e_u, e_v) with e_u × e_v = normal; world x, y for the x-y plane."""
    normal = normal / norm(normal)
    seed = np.array([1.0, 0.0, 0.0]) if abs(normal[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    e_u = seed - dot(seed, normal) * normal
    e_u /= norm(e_u)
    return e_u, np.cross(normal, e_u)


def coverage_map(
    arm: Arm,
    start,
    params: DepParams | None = None,
    *,
    resolution: float = 0.02,
    tolerance: float | None = None,
    steps: int = DEFAULT_STEPS,
    grid=None,
    engine: str = "simd",
    chunk_size: int = CHUNK,
    keep: int = 0,
) -> CoverageMap:
    """Roll out every candidate from ``start`` and mark the cells each one reaches.

    Args:
        resolution: cell size [m], > 0.
        tolerance: a cell is reached when the ee is within this of its centre [m]; default
            ``resolution / 2``, the largest disc inside a cell (0.01 m at 0.02 m: the paper's ε).
        steps: rollout length [steps].
        engine: "simd" (:mod:`dep_arm.engine.simd.coverage`, candidates in SIMD lanes, fast) or
            "scalar" (:mod:`dep_arm.engine.scalar_coverage`, one candidate at a time); same results.
        chunk_size: candidates per kernel call (the same map for any size; bench/bench_coverage.py
            times it against one call).
        keep: also keep, per cell, the K fewest-step candidates (:attr:`CoverageMap.kept_candidate`).
    """
    tolerance = resolution / 2 if tolerance is None and _is_length(resolution) else tolerance
    return coverage_maps(arm, start, params, resolution=resolution, tolerances=[tolerance], steps=steps, grid=grid,
                         engine=engine, chunk_size=chunk_size, keep=keep)[0]


def _is_length(value) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value) and value > 0


@dataclass(frozen=True)
class CoverageSetup:
    """What a coverage kernel call needs besides the candidates, checked (:func:`coverage_setup`).

    Attributes:
        start: the start position [m], (3,); x0: DEP's initial input there (the start pose by IK);
        joints: the arm's joint ranges; origin, e_u, e_v: the map's centre and in-plane axes, (3,);
        half_cells: N (cells −N … N per axis); tolerances: [m], in the order given; grid: the C0
        candidates; params, steps [steps], resolution [m], keep: as given.
    """

    start: np.ndarray
    x0: np.ndarray
    joints: JointRange
    origin: np.ndarray
    e_u: np.ndarray
    e_v: np.ndarray
    half_cells: int
    tolerances: tuple
    grid: Grid
    params: DepParams
    steps: int
    resolution: float
    keep: int


def coverage_setup(arm: Arm, start, params: DepParams | None = None, *, resolution: float = 0.02,
                   tolerances=(0.01,), steps: int = DEFAULT_STEPS, grid=None, chunk_size: int = CHUNK,
                   keep: int = 0) -> CoverageSetup:
    """The checks of :func:`coverage_maps` (each bad value a ParameterError naming it) and the start's
    IK: everything a kernel call takes but the candidates."""
    import numba

    from dep_arm.search.samplers import make_sampler
    from dep_arm.search.search import check_chunk_size, check_moving_start, check_steps, start_pose
    from dep_arm.tasks import as_point

    params = params or DepParams()
    if not _is_length(resolution):
        raise ParameterError("resolution", resolution, "must be a finite length > 0 [m]")
    tolerances = list(tolerances)
    for value in tolerances:
        if not _is_length(value):
            raise ParameterError("tolerance", value, "must be a finite length > 0 [m]")
    if not tolerances or len(set(tolerances)) != len(tolerances):
        raise ParameterError("tolerances", tolerances, "must be one or more distinct lengths > 0 [m]")
    if isinstance(keep, bool) or not isinstance(keep, (int, np.integer)) or keep < 0:
        raise ParameterError("keep", keep, "must be a whole number of candidates ≥ 0 (0: first and fastest only)")
    keep = int(keep)
    check_steps(steps)
    check_chunk_size(chunk_size)
    if arm.plane is None:
        raise ParameterError("coverage", arm.urdf_path.name,
                             "maps need a planar arm (all joint axes parallel); this arm moves in 3D")
    if grid is None:
        grid = make_sampler(None, arm.n_joints)  # as the reach search: the paper's grid to 2 joints, Sobol beyond
    if grid.n != arm.n_joints:
        raise ParameterError("grid.n", grid.n, f"must equal the arm's {arm.n_joints} actuated joints")
    check_searchable(grid)
    if getattr(grid, "adaptive", False):
        raise ParameterError("sampler", grid.kind, "adapts its candidates to one task's errors; a coverage map needs "
                             "a fixed candidate set: use grid, random or sobol")
    r_min, r_max = arm.reach_range
    N = check_cells(r_min, r_max, float(resolution), numba.get_num_threads(),
                    maps=len(tolerances) * (1 + (keep + 1) // 2))
    start = as_point(start, "start")
    q_start = start_pose(arm, start)
    jr = JointRange.of(arm)
    x0 = ReachDriver().initial_input(q_start, jr)
    check_moving_start(x0, params, start)
    e_u, e_v = _plane_axes(arm.plane[1])
    return CoverageSetup(start=start, x0=x0, joints=jr, origin=arm.base_axis[0], e_u=e_u, e_v=e_v, half_cells=N,
                         tolerances=tuple(float(t) for t in tolerances), grid=grid, params=params, steps=int(steps),
                         resolution=float(resolution), keep=keep)


def coverage_maps(
    arm: Arm,
    start,
    params: DepParams | None = None,
    *,
    resolution: float = 0.02,
    tolerances=(0.01,),
    steps: int = DEFAULT_STEPS,
    grid=None,
    engine: str = "simd",
    chunk_size: int = CHUNK,
    keep: int = 0,
) -> list[CoverageMap]:
    """:func:`coverage_map` at every tolerance of ``tolerances`` [m] from one pass of rollouts (the
    same maps as one call per tolerance, tested); one map per tolerance, in the order given."""
    import numba

    from dep_arm._interrupt import interruptible

    if engine == "simd":
        from dep_arm.engine.simd.coverage import NEVER, coverage_kernel_multi, merge_kept
    elif engine == "scalar":
        from dep_arm.engine.scalar_coverage import NEVER, coverage_kernel_multi
        from dep_arm.engine.simd.coverage import merge_kept
    else:
        raise ParameterError("engine", engine, "must be one of simd, scalar")
    setup = coverage_setup(arm, start, params, resolution=resolution, tolerances=tolerances, steps=steps, grid=grid,
                           chunk_size=chunk_size, keep=keep)
    params, grid, keep, N, tols = setup.params, setup.grid, setup.keep, setup.half_cells, list(setup.tolerances)
    r_min, r_max = arm.reach_range

    def run(C0s, rollout_steps):
        return interruptible(
            coverage_kernel_multi, np.ascontiguousarray(C0s), setup.x0, params, int(rollout_steps), setup.joints,
            arm.chain, setup.origin, setup.e_u, setup.e_v, setup.resolution, N, tols, numba.get_num_threads(),
            keep=keep)

    run(grid.candidates(0, 1), 1)  # compile or load the kernel before the clock starts
    t0 = time.perf_counter()
    side, T = 2 * N + 1, len(tols)
    first_c, fast_c = np.full((T, side, side), -1, dtype=np.int64), np.full((T, side, side), -1, dtype=np.int64)
    first_s, fast_s = np.full((T, side, side), NEVER, dtype=np.int64), np.full((T, side, side), NEVER, dtype=np.int64)
    kept_c = np.full((T, side, side, keep), -1, dtype=np.int64)
    kept_s = np.full((T, side, side, keep), NEVER, dtype=np.int64)
    # Candidates stream through in chunks (memory stays bounded, a signal is seen between chunks); chunks
    # come in grid order, so an earlier chunk keeps a cell's first candidate and wins ties on steps.
    for lo in range(0, len(grid), chunk_size):
        fc, fs, qc, qs, kc, ks = run(grid.candidates(lo, lo + chunk_size), steps)
        new = (first_c < 0) & (fc >= 0)
        first_c[new], first_s[new] = fc[new] + lo, fs[new]
        faster = qs < fast_s
        fast_c[faster], fast_s[faster] = qc[faster] + lo, qs[faster]
        if keep:
            both_c = np.stack([kept_c, np.where(kc >= 0, kc + lo, -1)]).reshape(2, T, side * side, keep)
            both_s = np.stack([kept_s, ks]).reshape(2, T, side * side, keep)
            kept_c, kept_s = merge_kept(both_c, both_s, keep, side)
    elapsed = time.perf_counter() - t0

    offsets = (np.arange(2 * N + 1) - N) * resolution
    radius = np.sqrt(offsets[:, None] * offsets[:, None] + offsets[None, :] * offsets[None, :])
    reachable = (radius >= r_min) & (radius <= r_max)  # the centre itself is a reachable target
    return [CoverageMap(
        resolution=setup.resolution, tolerance=tols[t], origin=setup.origin, e_u=setup.e_u, e_v=setup.e_v,
        reachable=reachable,
        first_candidate=first_c[t] + 1, first_step=np.where(first_s[t] == NEVER, -1, first_s[t]),
        fastest_candidate=fast_c[t] + 1, fastest_step=np.where(fast_s[t] == NEVER, -1, fast_s[t]),
        start=setup.start, x0=setup.x0, params=params, steps=int(steps), grid=grid, elapsed_s=elapsed,
        kept_candidate=kept_c[t] + 1, kept_step=np.where(kept_s[t] == NEVER, -1, kept_s[t]),
    ) for t in range(T)]
