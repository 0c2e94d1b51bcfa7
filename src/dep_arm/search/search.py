"""The C0 search of paper Fig. 3B: try candidates in grid order, stop at the first success.

Candidates go through a compiled kernel in chunks, in grid order, so the search stops soon
after the first success instead of simulating the whole grid. The kernel's claim is then
re-run by the reference stepper with Pinocchio kinematics (:func:`dep_arm.rollout.simulate`)
and only that verified rollout is reported.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from collections.abc import Callable
from typing import TYPE_CHECKING

import numpy as np

from dep_arm.drivers import JointRange
from dep_arm.errors import OutOfReachError, ParameterError
from dep_arm.numerics.fixed_order import row_dots, row_norms
from dep_arm.paper import TOLERANCE
from dep_arm.params import DepParams
from dep_arm.rollout import Rollout, simulate
from dep_arm.engine.select import run_kernel
from dep_arm.search.grid import check_searchable
from dep_arm.search.options import (  # noqa: F401 (the checks the coverage map shares)
    DEFAULT_ROBUST, OBJECTIVES, SearchOptions, check_chunk_size, check_steps, search_options,
)
from dep_arm.search.result import SearchResult
from dep_arm.tasks import CircleTask, ReachTask, for_arm

if TYPE_CHECKING:
    from dep_arm.kinematics import Arm

#: Candidates per kernel call. Each call lasts as long as its slowest lanes (the ~5 % of
#: candidates whose DEP state never repeats run every step), so fewer calls are faster: the
#: paper's whole grid took 0.43 s in four calls of 1,024 and 0.20 s in one (Xeon, 2 cores). For
#: the "first" objective the SIMD engine stops by itself once the first success in grid order is
#: certain (``first_only``), so one call can hold the whole grid; the bound keeps a call's arrays
#: small for samplers with millions of candidates. "fastest" shortens the rollouts after each
#: success, which needs calls small enough to do it often.
DEFAULT_CHUNK = 1 << 16
FASTEST_CHUNK = 1024
Progress = Callable[[int, int], None]
#: Told the name of each phase of a search as it starts: "kernels" (compile or load them), "search",
#: "robustness" (the answer's perturbed rollouts); a front end shows it and times it.
Phase = Callable[[str], None]


def circle_radius_range(arm: Arm, q_start: np.ndarray, axis_origin, axis_dir) -> tuple[float, float]:
    """Radii the circle driver can trace from ``q_start``: θ2 = arccos(·) spans [0, π] [m]."""
    sweep = np.tile(np.asarray(q_start, dtype=float), (721, 1))
    sweep[:, 1] = np.linspace(0.0, math.pi, 721)
    d = arm.fk_many(sweep) - axis_origin
    radial = row_norms(d - np.outer(row_dots(d, axis_dir), axis_dir))
    return float(radial.min()), float(radial.max())


def check_moving_start(x0: np.ndarray, params: DepParams, start) -> None:
    """ParameterError when x0 = 0 and h = 0: DEP's fixed point (y = tanh(Ĉ·0) = 0 at every step), from
    which no C0 moves; it is the start pose at the centre of every joint's range."""
    if params.h == 0.0 and not np.any(x0):
        raise ParameterError("start", [float(v) for v in start],
                             "is the pose at the centre of every joint's range, so x0 = 0: a fixed point of DEP "
                             "with h = 0 (y = tanh(Ĉ·0) = 0 at every step), from which no C0 moves the arm; choose "
                             "another start, or a bias --h ≠ 0")


def start_pose(arm: Arm, start) -> np.ndarray:
    """Joint angles of the start position ee0 by IK [rad]; the error names it as the start."""
    from dep_arm.tasks import as_point

    try:
        return arm.ik(as_point(start, "start"))
    except OutOfReachError as error:
        raise OutOfReachError(f"start {error}") from None


def make_circle_task(arm: Arm, q_start, radius, omega=None, tolerance: float = TOLERANCE,
                     degenerate: str = "miss", min_motion: float = 0.0) -> CircleTask:
    """A circle task about the arm's first joint axis (omega None: the circle driver's default, the
    paper's 2π/100 rad/step; min_motion: the "miss" rule's motion floor [DEP units/step], 0 for the
    paper's exact rule), refusing radii it cannot trace from ``q_start`` [rad]; with ``q_start`` None
    that is left to :func:`check_search`, which solves the start pose."""
    from dep_arm.drivers import DEFAULT_OMEGA, CircleDriver

    if arm.n_joints < 2:
        raise ParameterError("circle", arm.urdf_path.name,
                             "needs an arm with at least two actuated joints (eq 12 drives joints 1 and 2)")
    origin, direction = arm.base_axis
    task = CircleTask(radius=radius, axis_origin=origin, axis_dir=direction, tolerance=tolerance,
                      driver=CircleDriver(DEFAULT_OMEGA if omega is None else omega, degenerate, min_motion))
    if q_start is not None:
        check_traceable(arm, q_start, task)
    return task


def check_traceable(arm: Arm, q_start, task: CircleTask) -> None:
    """ParameterError or OutOfReachError unless eq 12 can trace ``task``'s radius from ``q_start`` [rad]."""
    low, high = circle_radius_range(arm, q_start, task.axis_origin, task.axis_dir)
    if high - low < 1e-9:
        raise ParameterError("circle", arm.urdf_path.name,
                             "the arm's second joint does not change the distance from the first joint's axis,"
                             " so eq 12 cannot trace a circle of a chosen radius")
    if not low <= task.radius <= high:
        raise OutOfReachError(
            f"radius {task.radius:g} m is outside what the arm can trace about its first joint "
            f"from this start: {low:.3f} to {high:.3f} m")


@dataclass(frozen=True)
class SearchSetup:
    """A search with every input checked, ready to run (:func:`run_setup`).

    Attributes:
        arm, task, params: as given (params defaulted); options: with the grid and the chunk size
            chosen for the arm and objective; start: (3,) [m]; q_start: its joint angles by IK (n,)
            [rad]; x0: the initial DEP input (n,).
    """

    arm: Arm
    task: ReachTask | CircleTask
    params: DepParams
    options: SearchOptions
    start: np.ndarray
    q_start: np.ndarray
    x0: np.ndarray


def check_search(arm: Arm, task, start, params: DepParams | None = None, options: SearchOptions | None = None,
                 **keywords) -> SearchSetup:
    """Every check :func:`search` makes before it runs a kernel (ParameterError, OutOfReachError), so
    that a caller can refuse bad input before it creates files, then run what it checked
    (:func:`run_setup`) without checking again. ``options`` and ``keywords``: as :func:`search`."""
    from dep_arm.tasks import as_point

    task = for_arm(task, arm)  # CircleTask(radius=r): the arm's first joint axis
    options = search_options(options, **keywords)
    params = params or DepParams()
    grid = options.grid
    if grid is None:
        from dep_arm.search.samplers import make_sampler

        grid = make_sampler(None, arm.n_joints)  # the paper's grid up to 2 joints, Sobol beyond
    if grid.n != arm.n_joints:
        raise ParameterError("grid.n", grid.n, f"must equal the arm's {arm.n_joints} actuated joints")
    check_searchable(grid)
    steps = options.steps
    if getattr(grid, "adaptive", False) and options.objective == "fastest":
        raise ParameterError("objective", options.objective, "needs every candidate simulated to its end; the "
                             f"{grid.kind} sampler minimises the task error: use --objective first or robust")
    if isinstance(task, CircleTask) and steps < task.rotation_steps:
        raise ParameterError("steps", steps, f"is shorter than one rotation of the circle (T = {task.rotation_steps} "
                             f"steps at omega = {task.omega:g} rad/step), so no window can be scored; give at "
                             f"least {task.rotation_steps} steps or a larger omega")
    start = as_point(start, "start")
    q_start = start_pose(arm, start)
    if isinstance(task, CircleTask):
        check_traceable(arm, q_start, task)
    x0 = task.driver.initial_input(q_start, JointRange.of(arm))
    check_moving_start(x0, params, start)
    chunk_size = options.chunk_size
    if chunk_size is None:
        # Only the SIMD engine stops a call by itself at the first success (first_only).
        chunk_size = DEFAULT_CHUNK if options.engine == "simd" and options.objective != "fastest" else FASTEST_CHUNK
    return SearchSetup(arm, task, params, options.replace(grid=grid, chunk_size=chunk_size), start, q_start, x0)


#: Most steps of the best candidate's rollout a not-found result keeps [steps] (~110 B a step for
#: 2 joints: 22 MB). A longer search keeps its first steps; its best error and step cover them all.
MAX_KEPT_STEPS = 200_000


#: (task, joints) whose replay kernels this process has compiled or loaded (search's warm-up).
_REPLAY_LOADED: set[tuple[str, int]] = set()


def best_candidate_rollout(arm: Arm, task, params: DepParams, C0, x0, q_start, steps: int) -> Rollout:
    """The best candidate's rollout when no candidate succeeded, by the compiled replay
    (:func:`dep_arm.engine.trajectory.replay`) instead of the Python reference stepper: the same
    DEP states, C and joint angles bit for bit (tested), end-effector positions and errors from
    the kernels' forward kinematics (within a few ulps of Pinocchio's), about 40× faster and
    without the reference's ~1.5 KB of Python objects per step. It keeps at most
    :data:`MAX_KEPT_STEPS` steps; ``best`` is over every step (a second replay, keeping nothing).
    """
    from dep_arm.engine.trajectory import replay
    from dep_arm.rollout import normalise_each

    kept = min(int(steps), MAX_KEPT_STEPS)
    trajectory = replay(arm, task, params, C0, x0, q_start=q_start, steps=kept, every=1, until="steps")
    best = float(trajectory.best[0])
    if kept < steps:
        best = float(replay(arm, task, params, C0, x0, q_start=q_start, steps=int(steps)).best[0])
    C = trajectory.C[0]
    return Rollout(C0=np.asarray(C0, dtype=float), x0=np.asarray(x0, dtype=float), x=trajectory.x[0], C=C,
                   C_hat=normalise_each(C, params), joint_angles=trajectory.joint_angles[0], ee=trajectory.ee[0],
                   error=trajectory.error[0], hit_step=None, best=best)


def _robust_claims(arm, task, params, C0s, x0, q_start, hits, steps, options):
    """The "robust" objective's claims in grid order, each with its robustness: the first kernel
    success after the last claim that all K perturbed rollouts also reach
    (:func:`dep_arm.robustness.robust_first`, batched). The next is asked for only when the
    reference rejected this one."""
    from dep_arm.robustness import robust_first

    pending = np.array(hits)
    while (pick := robust_first(arm, task, params, C0s, x0, q_start=q_start, nominal_hits=pending, steps=steps,
                                **options)).index is not None:
        yield pick.index, pick.robustness
        pending[:pick.index + 1] = -1


def search(
    arm: Arm,
    task: ReachTask | CircleTask,
    start,
    params: DepParams | None = None,
    options: SearchOptions | None = None,
    *,
    progress: Progress | None = None,
    phase: Phase | None = None,
    **keywords,
) -> SearchResult:
    """Search the C0 grid for a candidate that solves ``task`` from ``start``.

    Args:
        arm: the arm (URDF + Pinocchio).
        task: a :class:`ReachTask` or :class:`CircleTask`.
        start: end-effector start position ee0, 2 or 3 coordinates [m].
        params: DEP parameters (default :class:`DepParams`).
        options: how the search runs (:class:`~dep_arm.search.options.SearchOptions`: steps, grid,
            chunk_size, engine, objective, robust); ``keywords`` are the same options one by one
            (``steps=5000``), given alone or replacing those of ``options``. With "fastest" every
            candidate is simulated, each only as far as the best hit so far (so ``candidate_best``
            of later candidates covers shorter rollouts).
        progress: called as progress(candidates_tried, total) after each chunk.
        phase: called with each phase's name as it starts (:data:`Phase`).
    """
    return run_setup(check_search(arm, task, start, params, options, **keywords), progress, phase)


def _quiet(name: str) -> None:
    pass


def run_setup(setup: SearchSetup, progress: Progress | None = None, phase: Phase | None = None) -> SearchResult:
    """The search that :func:`check_search` checked (``progress``, ``phase``: as :func:`search`)."""
    arm, task, params, options = setup.arm, setup.task, setup.params, setup.options
    start, q_start, x0 = setup.start, setup.q_start, setup.x0
    steps, grid, chunk_size, engine, objective = (options.steps, options.grid, options.chunk_size, options.engine,
                                                  options.objective)
    robust_options = options.robust_options
    phase = phase or _quiet

    phase("kernels")
    # Compile (first run) or load the cached kernels before the clock starts, so that elapsed_s
    # is the search: one candidate, and for the circle one window (fewer steps skip the kernel);
    # the replay of the not-found path and of the robustness checks, one window.
    warm_up = min(steps, task.rotation_steps) if isinstance(task, CircleTask) else 1
    run_kernel(engine, task, arm, params, grid.candidates(0, 1), x0, q_start, warm_up)
    replay_kind = (task.name, arm.n_joints)
    if replay_kind not in _REPLAY_LOADED:  # ~8 ms a call once loaded: once per process is enough
        best_candidate_rollout(arm, task, params, grid.candidate(0), x0, q_start, warm_up)
        _REPLAY_LOADED.add(replay_kind)
    phase("search")
    t0 = time.perf_counter()
    total = len(grid)
    hits, bests = [], []
    found_index = None
    verified: Rollout | None = None
    tried = 0
    horizon = steps  # "fastest": later candidates only need to beat the best hit so far
    # "first" stops at its first verified claim, so that claim's robustness can start before the verification.
    ahead_wanted, ahead = bool(robust_options) and objective == "first", None
    while tried < total and horizon >= 1 and (found_index is None or objective == "fastest"):
        C0s = grid.candidates(tried, tried + chunk_size)
        hit, best, simulated = run_kernel(engine, task, arm, params, C0s, x0, q_start, horizon,
                                          first_only=objective == "first")
        # "first": the kernel drops the candidates after the lowest one that hits; those before
        # the first dropped one are complete, and only they count.
        used = len(C0s) if simulated.all() else int(np.argmin(simulated))
        # Claims in the order the objective prefers them: grid order, or fewest steps first.
        claims = np.flatnonzero(hit[:used] >= 0)
        if objective == "fastest":
            claims = claims[np.argsort(hit[claims], kind="stable")]
        claims = ((offset, None) for offset in claims) if objective != "robust" else \
            _robust_claims(arm, task, params, C0s[:used], x0, q_start, hit[:used], steps, robust_options)
        for offset, robustness in claims:
            if ahead_wanted:  # the claim's robustness runs (compiled, another core) while the reference verifies it
                from dep_arm.robustness import RobustnessAhead

                if ahead is not None:
                    ahead.discard()  # the last claim's, rejected: one compiled call at a time
                ahead = RobustnessAhead(arm, task, params, C0s[offset], x0, q_start=q_start, steps=steps,
                                        **robust_options)
            # The reference only needs to run as far as the kernel's claim.
            rollout = simulate(arm, task, params, C0s[offset], x0, q_start, int(hit[offset]))
            if rollout.hit_step is None:
                hit[offset] = -1  # the kernel's claim did not survive the reference: it is the truth
                continue
            hit[offset] = rollout.hit_step
            found_index, verified, found_robustness = tried + int(offset), rollout, robustness
            if objective in ("first", "robust"):
                used = int(offset) + 1
            else:
                horizon = rollout.hit_step - 1
            break
        if ahead is not None and found_index is None:
            ahead.discard()  # every claim of this chunk rejected: done before the next kernel call
            ahead = None
        hits.append(hit[:used])
        bests.append(best[:used])
        tried += used
        if getattr(grid, "adaptive", False):  # the continuous search chooses its next candidates from these
            grid.tell(tried - used, best[:used])
        if progress:
            progress(tried, total)
    candidate_hit = np.concatenate(hits)
    candidate_best = np.concatenate(bests)

    if found_index is None:
        best_index = int(np.argmin(candidate_best))
        verified = best_candidate_rollout(arm, task, params, grid.candidate(best_index), x0, q_start, steps)
    else:
        best_index = found_index
    reported = None
    if found_index is not None and robust_options:
        from dep_arm.robustness import solution_robustness

        if objective != "robust":
            phase("robustness")
        if objective == "robust":
            reported = found_robustness.to_json()
        elif ahead is not None:  # started with the verified claim, on the same C0 (C0s[offset] is verified.C0)
            reported = ahead.result().to_json()
        else:
            reported = solution_robustness(arm, task, params, verified.C0, x0, q_start=q_start, steps=steps,
                                           **robust_options).to_json()
    elapsed = time.perf_counter() - t0

    return SearchResult(
        task=task,
        found=found_index is not None,
        search_steps=None if found_index is None else found_index + 1,
        candidates_tried=tried,
        hit_step=verified.hit_step if found_index is not None else None,
        C0=verified.C0,
        best_candidate=best_index + 1,
        x0=x0,
        q_start=q_start,
        start=start,
        params=params,
        rollout_steps=steps,
        grid=grid,
        urdf=str(arm.urdf_path),
        ee_frame=arm.ee_frame,
        elapsed_s=elapsed,
        rollout=verified,
        candidate_best=candidate_best,
        candidate_hit=candidate_hit,
        objective=objective,
        robustness=reported,
    )
