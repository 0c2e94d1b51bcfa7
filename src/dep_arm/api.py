"""The Python front door: one call per question, with the command line's checks and defaults.

``dep_arm.reach``, ``dep_arm.circle``, ``dep_arm.find_c0`` and ``dep_arm.reach_map`` are what
``dep-arm reach``, ``dep-arm circle`` and ``dep-arm coverage`` do, as functions that return the
result object: every input is checked before a kernel is compiled or a file is created, with the
same one-line messages (a target out of reach is refused, not searched through 4,096 candidates),
and a recording is written only when asked for (``record=True``: ``recordings/<task>-<UTC time>.rrd``;
or a ``.rrd`` path).

Each function imports the heavy libraries (Pinocchio, numba, rerun) when it is called, so
``import dep_arm`` stays light. The arm is the paper's unless ``arm`` says otherwise: an
:class:`~dep_arm.kinematics.Arm`, or a URDF path.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING

from dep_arm.errors import OutputNotWritten, ParameterError
from dep_arm.paper import TOLERANCE

if TYPE_CHECKING:
    from dep_arm.coverage import CoverageMap
    from dep_arm.kinematics import Arm
    from dep_arm.params import DepParams
    from dep_arm.search.result import SearchResult
    from dep_arm.tasks import CircleTask, ReachTask

#: A position: 2 coordinates (z = 0) or 3 [m].
Point = Sequence[float]
#: Perturbed re-runs of every answer unless ``robust=None`` (dep_arm.robustness.DEFAULT_K, as the commands').
DEFAULT_ROBUST_K = 16


def paper_arm() -> Arm:
    """The paper's arm (Fig. 3A): two revolute joints about z, links of 0.5 m, the tip as end effector."""
    from dep_arm.kinematics import Arm, default_urdf_path

    return Arm.from_urdf(default_urdf_path())


def load_arm(urdf: str | os.PathLike | None = None, *, robot: str | None = None,
             ee_frame: str | None = None) -> Arm:
    """An arm from its URDF (default: the paper's) or a real robot by name, as ``--urdf`` / ``--robot``.

    Args:
        urdf: a URDF file of a fixed-base chain of revolute or continuous joints.
        robot: panda, ur3, ur5, ur10, so101, xarm7 or kinova (needs ``pip install 'dep_arm[robots]'``).
        ee_frame: the end-effector frame (default: the tip of the chain; a robot's own tool frame).
    """
    from dep_arm.kinematics import Arm, default_urdf_path

    if robot is None:
        return Arm.from_urdf(default_urdf_path() if urdf is None else urdf, ee_frame=ee_frame)
    if urdf is not None:
        raise ParameterError("robot", robot, f"cannot be combined with urdf {os.fspath(urdf)!r}: give one arm")
    from dep_arm.kinematics.robots import resolve_robot

    description = resolve_robot(robot)
    # A gripper's joints do not move the ee frame, and dep_arm cannot drive their prismatic/mimic joints.
    return Arm.from_urdf(description.urdf_path, ee_frame=ee_frame or description.ee_frame,
                         package_dirs=list(description.package_dirs), lock_off_chain=True)


def reach_task(arm: Arm, target: Point, tolerance: float = TOLERANCE) -> ReachTask:
    """A reach task for ``arm``, refusing a target it cannot attain (``dep-arm reach``'s check).

    Args:
        target: end-effector target, 2 or 3 coordinates [m].
        tolerance: ε [m].
    Raises:
        OutOfReachError: the target is outside the arm's reach or off its plane; the message says
            how far and what the reachable range is.
    """
    from dep_arm.tasks import ReachTask

    task = ReachTask(target=target, tolerance=tolerance)
    _check_target(arm, task.target)
    return task


def _check_target(arm: Arm, target) -> None:
    from dep_arm.errors import OutOfReachError

    try:
        arm.check_reachable(target)
    except OutOfReachError as error:
        raise OutOfReachError(f"target {error}") from None


def reach(
    start: Point,
    target: Point,
    *,
    tolerance: float = TOLERANCE,
    arm: Arm | str | os.PathLike | None = None,
    params: DepParams | None = None,
    steps: int | None = None,
    grid=None,
    engine: str = "simd",
    objective: str = "first",
    robust: int | dict | bool | None = DEFAULT_ROBUST_K,
    record: bool | str | os.PathLike = False,
    record_candidates: int = 0,
    progress: Callable[[int, int], None] | None = None,
) -> SearchResult:
    """The first C0 (grid order) whose rollout brings the end effector from ``start`` to within
    ``tolerance`` of ``target`` (paper §2.4, eq 11): ``dep-arm reach``.

    Args:
        start, target: end-effector positions, 2 or 3 coordinates [m].
        tolerance: ε [m] (paper: 0.01).
        Others: as :func:`find_c0`.
    Returns:
        The :class:`~dep_arm.search.result.SearchResult`: ``found``, ``search_steps``, ``hit_step``,
        ``C0``, ``rollout``, ``recording`` (the path written, or None), ``to_json()``.
    """
    from dep_arm.tasks import ReachTask

    return find_c0(ReachTask(target=target, tolerance=tolerance), start, arm=arm, params=params, steps=steps, grid=grid,
                   engine=engine, objective=objective, robust=robust, record=record,
                   record_candidates=record_candidates, progress=progress)


def circle(
    start: Point,
    radius: float,
    *,
    omega: float | None = None,
    degenerate: str = "miss",
    tolerance: float = TOLERANCE,
    arm: Arm | str | os.PathLike | None = None,
    params: DepParams | None = None,
    steps: int | None = None,
    grid=None,
    engine: str = "simd",
    objective: str = "first",
    robust: int | dict | bool | None = DEFAULT_ROBUST_K,
    record: bool | str | os.PathLike = False,
    record_candidates: int = 0,
    progress: Callable[[int, int], None] | None = None,
) -> SearchResult:
    """The first C0 (grid order) whose rollout from ``start`` traces a circle of ``radius`` about the
    first joint's axis (paper eq 12): ``dep-arm circle``.

    Args:
        start: end-effector start position, 2 or 3 coordinates [m].
        radius: r [m], within what the arm can trace from ``start`` (refused otherwise).
        omega: joint 1's speed ω [rad/step] (default 2π/100, the paper's).
        degenerate: "miss" (a step where eq 12 has no angle never counts) or "hold" (the earlier convention).
        tolerance: ε [m²] on the mean squared radius error over one rotation (paper: 0.01).
        Others: as :func:`find_c0`.
    """
    from dep_arm.drivers import CircleDriver
    from dep_arm.tasks import CircleTask

    driver = CircleDriver(degenerate=degenerate) if omega is None else CircleDriver(omega, degenerate)
    return find_c0(CircleTask(radius=radius, tolerance=tolerance, driver=driver), start, arm=arm, params=params,
                   steps=steps, grid=grid, engine=engine, objective=objective, robust=robust, record=record,
                   record_candidates=record_candidates, progress=progress)


def find_c0(
    task: ReachTask | CircleTask,
    start: Point,
    *,
    arm: Arm | str | os.PathLike | None = None,
    params: DepParams | None = None,
    steps: int | None = None,
    grid=None,
    engine: str = "simd",
    objective: str = "first",
    robust: int | dict | bool | None = DEFAULT_ROBUST_K,
    record: bool | str | os.PathLike = False,
    record_candidates: int = 0,
    progress: Callable[[int, int], None] | None = None,
) -> SearchResult:
    """Search C0 for ``task`` from ``start`` (paper Fig. 3B), with the command line's checks.

    Args:
        task: a :class:`~dep_arm.tasks.ReachTask` or :class:`~dep_arm.tasks.CircleTask` (a circle
            without an axis goes about the arm's first joint).
        start: end-effector start position, 2 or 3 coordinates [m].
        arm: an :class:`~dep_arm.kinematics.Arm`, a URDF path, or None for the paper's arm.
        params: DEP's parameters (default :class:`~dep_arm.params.DepParams`: κ = 2.5, τ = 100).
        steps: rollout length per candidate [steps] (default 20,000).
        grid: the candidates (default: the paper's 8^(n²) grid up to 2 joints, 4,096 Sobol points beyond);
            a :class:`~dep_arm.search.grid.Grid` or a sampler of :mod:`dep_arm.search.samplers`.
        engine: "simd" or "scalar"; bit-identical answers.
        objective: "first" (the paper's), "fastest" (fewest DEP steps) or "robust" (the first that
            also succeeds in all K perturbed rollouts).
        robust: re-run the answer K times perturbed and report it (``result.robustness``, and
            ``result.fragile``: fewer than all K succeed): K (default 16, with x0 moved by 1e-9 and
            libm's tanh, as the commands), a dict of :func:`dep_arm.robustness.solution_robustness`'s
            options (K, perturb, delta, sigma, seed), or None / False for none (``--no-robust``).
        record: True for ``recordings/<task>-<UTC time>.rrd`` (relative to the working directory), a
            ``.rrd`` path, or False for none.
        record_candidates: also record every tried candidate's paths every this many steps (0: off).
        progress: called as progress(candidates_tried, total) after each kernel call.
    Raises:
        ParameterError, OutOfReachError, UrdfError: bad input, before any work (the CLI's exit 2).
        OutputNotWritten: the recording could not be written; the result is ``error.result``.
    """
    from dep_arm.runs import run_search
    from dep_arm.search.search import make_circle_task
    from dep_arm.tasks import CircleTask, ReachTask, for_arm

    arm = _arm(arm)
    if isinstance(task, CircleTask):
        # dep-arm circle's check of the arm (two joints); the radius against the start pose is checked
        # by the search's own checks, after the one IK of the start (as for the command).
        make_circle_task(arm, None, task.radius, task.omega, task.tolerance, task.degenerate, task.min_motion)
        task = for_arm(task, arm)
    elif isinstance(task, ReachTask):
        _check_target(arm, task.target)  # dep-arm reach's check: never 4,096 rollouts towards the unreachable
    else:
        raise ParameterError("task", task, "must be a dep_arm.ReachTask or dep_arm.CircleTask")
    options = {"grid": grid, "engine": engine, "objective": objective, "robust": _robust(robust)}
    if steps is not None:
        options["steps"] = steps
    run = run_search(arm, task, start, params, record=_record(record), record_candidates=record_candidates,
                     progress=progress, **options)
    if run.recording_error:
        raise OutputNotWritten(f"the search finished (found: {run.result.found}) but its recording was not written: "
                               f"{run.recording_error}; the result is error.result", run.result)
    return run.result


def reach_map(
    start: Point,
    *,
    resolution: float = 0.02,
    tolerance: float | None = None,
    arm: Arm | str | os.PathLike | None = None,
    params: DepParams | None = None,
    steps: int | None = None,
    grid=None,
    engine: str = "simd",
    out: bool | str | os.PathLike = False,
    record: bool = True,
) -> CoverageMap:
    """Which cells of a planar arm's reach space some C0 reaches from ``start``, and how fast:
    ``dep-arm coverage``.

    Args:
        start: end-effector start position, 2 or 3 coordinates [m].
        resolution: cell size [m].
        tolerance: a cell counts as reached within this of its centre [m] (default resolution/2).
        out: a folder for coverage.json, coverage.png and (with ``record``) coverage.rrd; True for
            ``recordings/coverage``; False (the default) writes nothing.
        Others: as :func:`find_c0`.
    Returns:
        The :class:`~dep_arm.coverage.CoverageMap` (``fraction``, ``covered``, ``to_json()``).
    Raises:
        OutputNotWritten: a file in ``out`` could not be written; the map is ``error.result``.
    """
    options = {"resolution": resolution, "tolerance": tolerance, "grid": grid, "engine": engine}
    if steps is not None:
        options["steps"] = steps
    arm = _arm(arm)
    if out is False or out is None:
        from dep_arm.coverage import coverage_map

        return coverage_map(arm, start, params, **options)
    from dep_arm.runs import DEFAULT_COVERAGE_OUT, run_coverage

    if not isinstance(record, bool):
        raise ParameterError("record", record, "must be True or False (the recording goes into out)")
    run = run_coverage(arm, start, params, out=DEFAULT_COVERAGE_OUT if out is True else out, record=record,
                       **options)
    if run.errors:
        raise OutputNotWritten(f"the map was made but not every file was written: {'; '.join(run.errors)}; "
                               "the map is error.result", run.coverage)
    return run.coverage


def _arm(arm) -> Arm:
    from dep_arm.kinematics import Arm

    if arm is None:
        return paper_arm()
    if isinstance(arm, Arm):
        return arm
    if isinstance(arm, (str, os.PathLike)):
        return load_arm(arm)
    raise ParameterError("arm", arm, "must be a dep_arm.Arm, a URDF path, or None for the paper's arm")


def _record(record):
    if record is None or isinstance(record, bool) or isinstance(record, (str, os.PathLike)):
        return Path(record) if isinstance(record, (str, os.PathLike)) else record
    raise ParameterError("record", record, "must be True (recordings/<task>-<UTC time>.rrd), a .rrd path, or False")


def _robust(robust) -> dict | None:
    if robust is None or robust is False:
        return None
    if isinstance(robust, dict):
        return dict(robust)
    if isinstance(robust, int) and not isinstance(robust, bool):
        return {"K": robust}
    raise ParameterError("robust", robust, "must be a number of perturbed rollouts K ≥ 1, a dict of "
                         "dep_arm.robustness options (K, perturb, delta, sigma, seed), or None for none")
