"""A spec's tasks: every combination of its axes, times every start, each with a stable key.

The key is a hash of the task's fields, so it does not depend on the order of the axes or on which
other tasks the sweep has; a resumed sweep finds its finished tasks by key.
"""

from __future__ import annotations

import hashlib
import itertools

import numpy as np

from dep_arm.errors import ParameterError
from dep_arm.sweep.spec import SweepSpec, canonical
from dep_arm.sweep.kinds import KINDS
from dep_arm.sweep.tasks import Task, load_arm

_PARAMS = ("tau", "kappa", "rho", "h", "c_reset")


def task_key(kind: str, fields: dict) -> str:
    return f"{kind}-{hashlib.sha256(canonical(fields).encode()).hexdigest()[:16]}"


def check_values(spec: SweepSpec) -> None:
    """The kind's checks (the commands' own) on one task per arm and combination of the kind's own axes,
    with the first of the other values: what a spec gets wrong is refused before its cost is estimated
    or a task expanded. :func:`expand_tasks` then checks every combination."""
    kind = KINDS[spec.kind]
    if kind.check_task is None:
        return
    names = [a for a in _PARAMS if a in spec.axes]
    own = [a for a in spec.axes if a not in ("arm", "seed", *_PARAMS)]
    params = {a: spec.axes[a][0] for a in names}
    for arm_name in spec.axes.get("arm", (None,)):  # a census has no arm
        arm = None if arm_name is None else load_arm(arm_name)
        where = {} if arm_name is None else {"arm": arm_name}
        for extra in itertools.product(*(spec.axes[a] for a in own)):
            kind.check_task(arm, {**where, "params": params, "seed": spec.axes["seed"][0],
                                  "options": spec.options, **dict(zip(own, extra))})


def expand_tasks(spec: SweepSpec) -> list[Task]:
    """The tasks of ``spec``: arm (for the kinds that have one) × the other axes × seed × start, in that order."""
    from dep_arm.params import DepParams

    kind = KINDS[spec.kind]
    names = [a for a in _PARAMS if a in spec.axes]  # the body has no c_reset
    own = [a for a in spec.axes if a not in ("arm", "seed", *_PARAMS)]
    tasks: list[Task] = []
    checked: set[str] = set()  # the kind's checks do not look at the start: once per other fields
    for arm_name in spec.axes.get("arm", (None,)):  # a census has no arm
        arm = None if arm_name is None else load_arm(arm_name)
        for values in itertools.product(*(spec.axes[a] for a in names)):
            params = dict(zip(names, values))
            try:
                DepParams(**params)
            except ParameterError as error:
                raise ParameterError(f"axes.{error.name}", error.value, error.valid) from None
            for extra in itertools.product(*(spec.axes[a] for a in own)):
                for seed in spec.axes["seed"]:
                    for start in _start_fields(spec, kind, arm, seed, params["h"]):
                        fields = {**({} if arm_name is None else {"arm": arm_name}), "params": params, "seed": seed,
                                  **start, "options": spec.options, **dict(zip(own, extra))}
                        if kind.check_task is not None:
                            once = canonical({k: v for k, v in fields.items()
                                              if k not in ("start", "start_index", "start_cell")})
                            if once not in checked:
                                kind.check_task(arm, fields)
                                checked.add(once)
                        tasks.append(Task(task_key(spec.kind, fields), spec.kind, fields))
    return tasks


def _start_fields(spec: SweepSpec, kind, arm, seed: int, h: float) -> list[dict]:
    """Per start, the task's start fields; one task without any for a kind that takes no starts."""
    if not kind.takes_starts:
        return [{}]
    return [{"start": start, "start_index": index, "start_cell": cell}
            for index, (start, cell) in enumerate(task_starts(spec, arm, seed, h))]


def task_starts(spec: SweepSpec, arm, seed: int, h: float) -> list[tuple[list, list | None]]:
    """(start [m], its cell (u, v) for every_cell starts, else None) for each start of ``spec``."""
    from dep_arm.experiments import protocols

    starts = spec.starts
    if "list" in starts:
        return [(list(p), None) for p in starts["list"]]
    if "random" in starts:
        points = protocols.random_positions(arm, starts["random"], starts["seed"], protocols.STARTS)
        return [([float(v) for v in p], None) for p in points]
    if "every_cell" in starts:
        return every_cell(arm, starts["every_cell"], h)
    count, stream = KINDS[spec.kind].protocol_starts
    points = protocols.random_positions(arm, spec.options[count], seed, stream)
    return [([float(v) for v in p], None) for p in points]


def every_cell(arm, resolution: float, h: float = 0.0) -> list[tuple[list, list]]:
    """The centre of every reachable cell of the arm's plane at ``resolution`` [m], with its cell (u, v),
    as :class:`dep_arm.coverage.CoverageMap` lays its cells (centre of cell (u, v): origin + u·res·e_u +
    v·res·e_v). Left out: the one start whose pose is the centre of every joint's range when h = 0,
    where x0 = 0 is DEP's fixed point and no C0 moves the arm (coverage_map refuses it)."""
    from dep_arm.coverage.map import _plane_axes, check_cells
    from dep_arm.drivers import JointRange, ReachDriver
    from dep_arm.search.search import start_pose

    if arm.plane is None:
        raise ParameterError("starts.every_cell", resolution, "lays cells on a planar arm's plane; this arm "
                             "moves in 3D: give list = [...] or random = N")
    r_min, r_max = arm.reach_range
    N = check_cells(r_min, r_max, resolution, threads=1)
    origin = arm.base_axis[0]
    e_u, e_v = _plane_axes(arm.plane[1])
    rest = arm.fk(arm.joint_centre)
    jr = JointRange.of(arm)
    out = []
    for u in range(-N, N + 1):
        for v in range(-N, N + 1):
            du, dv = u * resolution, v * resolution
            if not r_min <= float(np.sqrt(du * du + dv * dv)) <= r_max:
                continue
            centre = origin + du * e_u + dv * e_v
            if h == 0.0 and np.linalg.norm(centre - rest) < resolution:
                if not np.any(ReachDriver().initial_input(start_pose(arm, centre), jr)):
                    continue
            out.append(([float(c) for c in centre], [u, v]))
    return out
