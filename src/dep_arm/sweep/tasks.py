"""A sweep's task, what a task kind is, and the short-circuit kinds: one pure function per kind, task
fields → rows, no Ray.

The same function runs in the one-process reference (:func:`dep_arm.sweep.kinds.run_tasks_here`) and
in a Ray worker (:mod:`.runner`), so a sweep's table equals the one-process table row for row. A kind
is a :class:`Kind` with its options, the axes it crosses and its columns, registered in
:data:`dep_arm.sweep.kinds.KINDS`; a new kind is one more entry. Here: ``coverage``,
``reach-protocol`` and ``circle-protocol`` (short-circuit DEP, one task per start); ``body`` (classic
DEP through the simulated body) is :mod:`.body_task`'s. Rows carry everything needed to
re-simulate them (parameters, arm, start, target, rollout length, C0 sampler; for the body its
options and plane) and nothing that varies between runs (no timings: those go to the manifest);
"not found", "no push" are nulls, never NaN.
"""

from __future__ import annotations

import dataclasses
import functools
from collections.abc import Callable
from dataclasses import dataclass

from dep_arm import paper
from dep_arm.params import DEFAULT_STEPS, DepParams
from dep_arm.checks import (
    check_bool, check_count, check_finite, check_length, check_lengths, check_positive, check_text, check_whole,
    choice,
)

#: The arm axis' name for the paper's 2-link planar arm (the bundled URDF).
PAPER_ARM = "paper"
_DEP = DepParams()
#: The axes every kind crosses, with their defaults (one value each when a spec leaves them out).
COMMON_AXES = {
    "arm": (PAPER_ARM, check_text),
    "kappa": (_DEP.kappa, check_positive),
    "tau": (_DEP.tau, check_positive),
    "rho": (_DEP.rho, check_positive),
    "h": (_DEP.h, check_finite),
    "c_reset": (_DEP.c_reset, check_bool),
    "seed": (0, check_whole),
}
_SEARCH_OPTIONS = {
    "steps": (DEFAULT_STEPS, check_count),
    "grid_size": (8, check_count),
    "grid_low": (-1.0, check_finite),
    "grid_high": (1.0, check_finite),
}


#: The columns a search kind's rows start with: which task, and the task's parameters, arm and start.
TASK_COLUMNS = {
    "task": "string", "arm": "string", "kappa": "float64", "tau": "float64", "rho": "float64", "h": "float64",
    "c_reset": "bool", "seed": "int64", "steps": "int64", "grid": "string", "start_index": "int64",
    "start_u": "int64", "start_v": "int64", "start_x": "float64", "start_y": "float64", "start_z": "float64",
}


@dataclass(frozen=True)
class Kind:
    """A task kind.

    Attributes:
        name: the spec's ``kind``.
        run: task fields → columns (a dict of equal-length lists, in :attr:`columns` order).
        options: option → (default, check), the same for every task of a sweep.
        axes: axis → (default, check): the values crossed; a tuple default is several values.
        columns: the kind's own columns and their Arrow types ("int64", "float64", "bool", "string",
            "list<float64>", "list<int64>", "list<string>"), after :attr:`task_columns`.
        own_starts: whether the kind draws its own random starts when the spec gives none.
        protocol_starts: (count option, random stream) of those starts.
        takes_starts: whether a task has a start (False: the spec refuses ``[starts]``).
        task_columns: the columns its rows start with.
        check_task: (arm, task fields) → None or a ParameterError naming the spec's key, for what only
            the arm can tell (run before anything is written).
        no_starts: where a kind without starts starts, for the error that refuses ``[starts]``.
    """

    name: str
    run: Callable[[dict], dict]
    options: dict
    axes: dict
    columns: dict
    own_starts: bool = False
    protocol_starts: tuple[str, int] | None = None
    takes_starts: bool = True
    task_columns: dict = dataclasses.field(default_factory=lambda: TASK_COLUMNS)
    check_task: Callable[[object, dict], None] | None = None
    no_starts: str = "each run starts at its joints' range centre plus the seed's small offset"


@dataclass(frozen=True)
class Task:
    """One task: ``key`` (stable: a hash of the fields), its ``kind`` and ``fields`` (JSON values: arm,
    params, seed, start [m], start_index, start_cell, options and the kind's own axes)."""

    key: str
    kind: str
    fields: dict


@functools.lru_cache(maxsize=8)
def load_arm(name: str):
    """The arm of an ``arm`` axis value: the paper's, a robot name or a URDF path (absolute)."""
    from dep_arm.kinematics import Arm, default_urdf_path

    if name == PAPER_ARM:
        return Arm.from_urdf(default_urdf_path())
    from dep_arm.kinematics.robots import ROBOTS, resolve_robot

    if name in ROBOTS:
        description = resolve_robot(name)
        return Arm.from_urdf(description.urdf_path, ee_frame=description.ee_frame,
                             package_dirs=list(description.package_dirs), lock_off_chain=True)
    return Arm.from_urdf(name)


def _grid(arm, fields: dict):
    from dep_arm.search.samplers import make_sampler

    o = fields["options"]
    sampler = o.get("sampler", "auto")
    return make_sampler(None if sampler == "auto" else sampler, arm.n_joints, candidates=o.get("candidates"),
                        seed=fields["seed"], grid_size=o["grid_size"], low=o["grid_low"], high=o["grid_high"])


#: A library check's name → the spec key it comes from (the checks are the commands' own).
_SPEC_KEYS = {"steps": "options.steps", "resolution": "options.resolution", "tolerance": "options.tolerance",
              "grid size": "options.grid_size", "grid range": "options.grid_low", "grid low": "options.grid_low",
              "grid high": "options.grid_high", "sampler": "options.sampler", "seed": "axes.seed",
              "omega": "axes.omega", "degenerate": "axes.degenerate", "min_motion": "axes.min_motion",
              "coverage": "axes.arm", "circle": "axes.arm",
              "grid.n": "axes.arm"}


def check_search_task(arm, fields: dict) -> None:
    """The checks the commands make before a search or map (steps, the C0 sampler and its size, the map's
    cells, the circle's ω and window), on one task's fields, named as the spec's keys; the start's own
    checks (out of reach, DEP's fixed point) stay the task's, a failed task's message."""
    from dep_arm.errors import ParameterError
    from dep_arm.search.grid import check_searchable
    from dep_arm.search.search import check_steps

    o = fields["options"]
    try:
        check_steps(o["steps"])
        grid = _grid(arm, fields)
        if grid.n != arm.n_joints:
            raise ParameterError("grid.n", grid.n, f"must equal the arm's {arm.n_joints} actuated joints")
        try:
            check_searchable(grid)
        except ParameterError as error:
            key = "options.grid_size" if o.get("sampler") in ("auto", "grid", None) else "options.candidates"
            raise ParameterError(key, o.get("grid_size") if key.endswith("grid_size") else o.get("candidates"),
                                 error.valid) from None
        if "resolution" in o:
            from dep_arm.coverage.map import check_cells

            if arm.plane is None:
                raise ParameterError("coverage", fields["arm"], "maps need a planar arm (all joint axes parallel); "
                                     "this arm moves in 3D")
            check_cells(*arm.reach_range, o["resolution"], threads=1)
        if "omega" in fields:
            from dep_arm.drivers import CircleDriver

            driver = CircleDriver(fields["omega"], fields["degenerate"], fields["min_motion"])
            if o["steps"] < driver.rotation_steps:
                raise ParameterError("steps", o["steps"], f"is shorter than one rotation of the circle (T = "
                                     f"{driver.rotation_steps} steps at omega = {driver.omega:g} rad/step), so no "
                                     f"window can be scored; give at least {driver.rotation_steps} steps or a larger "
                                     "omega")
            if arm.n_joints < 2:
                raise ParameterError("circle", fields["arm"], "needs an arm with at least two actuated joints")
    except ParameterError as error:
        raise ParameterError(_SPEC_KEYS.get(error.name, f"options.{error.name}"), error.value, error.valid) from None


def task_row(fields: dict, grid) -> dict:
    """The :data:`TASK_COLUMNS` of a task's rows."""
    from dep_arm.strict_json import canonical_json as canonical

    p, start, cell = fields["params"], fields["start"], fields["start_cell"] or (None, None)
    return {"task": fields["key"], "arm": fields["arm"], **{k: p[k] for k in ("kappa", "tau", "rho", "h")},
            "c_reset": p["c_reset"], "seed": fields["seed"], "steps": fields["options"]["steps"],
            "grid": canonical(grid.describe()), "start_index": fields["start_index"], "start_u": cell[0],
            "start_v": cell[1], "start_x": start[0], "start_y": start[1], "start_z": start[2]}


def typed_columns(rows: list[dict], kind: Kind) -> dict:
    """Rows → {column: values} in the kind's column order (its task columns, then its own)."""
    names = [*kind.task_columns, *kind.columns]
    return {name: [row[name] for row in rows] for name in names}


def run_coverage(fields: dict) -> dict:
    """The coverage maps of every tolerance from the task's start, in one pass of rollouts: a row per
    tolerance and reachable target cell; with ``keep`` = K, each row also lists the K fewest-step
    candidates reaching the cell (1-based) and their steps."""
    from dep_arm.coverage import coverage_maps

    arm, o = load_arm(fields["arm"]), fields["options"]
    grid = _grid(arm, fields)
    maps = coverage_maps(arm, fields["start"], DepParams(**fields["params"]), resolution=o["resolution"],
                         tolerances=o["tolerances"], steps=o["steps"], grid=grid, keep=o.get("keep", 0))
    return coverage_columns(task_row(fields, grid), maps)


def coverage_columns(base: dict, maps) -> dict:
    """A coverage task's columns from its maps, built as arrays (a dict per row cost a tenth of the task):
    per map (in order) its reachable cells in row-major order, nulls where no candidate reaches the cell;
    the same table as one row per cell (tested)."""
    import numpy as np
    import pyarrow as pa

    parts = {name: [] for name in ("resolution", "tolerance", "cell_u", "cell_v", "target_x", "target_y",
                                   "target_z", "first_candidate", "first_step", "fastest_candidate",
                                   "fastest_step", "kept_candidates", "kept_steps", "kept_counts")}
    for cov in maps:
        N = cov.half_cells
        i, j = np.nonzero(cov.reachable)
        a, b = (i - N) * cov.resolution, (j - N) * cov.resolution  # as CoverageMap.centre, per coordinate
        target = cov.origin[None, :] + a[:, None] * cov.e_u[None, :] + b[:, None] * cov.e_v[None, :]
        kept = cov.kept_candidate[i, j] > 0
        parts["resolution"].append(np.full(i.size, cov.resolution))
        parts["tolerance"].append(np.full(i.size, cov.tolerance))
        parts["cell_u"].append(i - N)
        parts["cell_v"].append(j - N)
        for axis, name in enumerate(("target_x", "target_y", "target_z")):
            parts[name].append(target[:, axis])
        for name in ("first_candidate", "first_step", "fastest_candidate", "fastest_step"):
            parts[name].append(getattr(cov, name)[i, j])
        parts["kept_candidates"].append(cov.kept_candidate[i, j][kept])
        parts["kept_steps"].append(cov.kept_step[i, j][kept])
        parts["kept_counts"].append(kept.sum(axis=1))
    col = {name: np.concatenate(values) for name, values in parts.items()}
    rows = col["cell_u"].size
    out = {name: [value] * rows for name, value in base.items()}
    for name in ("resolution", "tolerance", "target_x", "target_y", "target_z"):
        out[name] = pa.array(col[name], pa.float64())
    for name in ("cell_u", "cell_v"):
        out[name] = pa.array(col[name].astype(np.int64), pa.int64())
    for name, none in (("first_candidate", 0), ("first_step", -1), ("fastest_candidate", 0), ("fastest_step", -1)):
        out[name] = pa.array(col[name].astype(np.int64), pa.int64(), mask=col[name] == none)
    offsets = pa.array(np.concatenate([[0], np.cumsum(col["kept_counts"])]).astype(np.int32), pa.int32())
    for name in ("kept_candidates", "kept_steps"):
        out[name] = pa.ListArray.from_arrays(offsets, pa.array(col[name].astype(np.int64), pa.int64()))
    return {name: out[name] for name in (*COVERAGE.task_columns, *COVERAGE.columns)}


def _search_columns(result) -> dict:
    """A search's outcome (the protocols' per-trial fields, as study.trial_row without the timing)."""
    found = result.found
    row = {"found": found, "search_steps": result.search_steps if found else None,
           "hit_step": result.hit_step if found else None, "candidates_tried": int(result.candidates_tried),
           "error_at_hit": None if result.error_at_hit is None else float(result.error_at_hit),
           "best_error": float(result.rollout.best),
           # The solution's C0 (or the best candidate's), n×n row-major: any arm's, re-runnable as it is.
           "C0": [float(v) for v in result.C0.ravel()]}
    return row


def run_reach_protocol(fields: dict) -> dict:
    """The reach protocol's targets (paper §2.4, seeded) searched from the task's start: a row per target."""
    from dep_arm.experiments import protocols
    from dep_arm.search.search import search
    from dep_arm.tasks import ReachTask

    arm, o = load_arm(fields["arm"]), fields["options"]
    grid = _grid(arm, fields)
    base = task_row(fields, grid)
    rows = []
    for j, target in enumerate(protocols.random_positions(arm, o["targets"], fields["seed"], protocols.TARGETS)):
        result = search(arm, ReachTask(target=target, tolerance=o["tolerance"]), fields["start"],
                        DepParams(**fields["params"]), steps=o["steps"], grid=grid)
        rows.append({**base, "target_index": j, "target_x": float(target[0]), "target_y": float(target[1]),
                     "target_z": float(target[2]), "tolerance": o["tolerance"], **_search_columns(result)})
    return typed_columns(rows, REACH_PROTOCOL)


def run_circle_protocol(fields: dict) -> dict:
    """The circle protocol's radii (paper §2.4, seeded) traced from the task's start: a row per radius."""
    from dep_arm.experiments import protocols
    from dep_arm.search.search import make_circle_task, search, start_pose

    arm, o = load_arm(fields["arm"]), fields["options"]
    grid = _grid(arm, fields)
    base = task_row(fields, grid)
    radii = protocols.circle_protocol(arm, fields["seed"], o["starts"], o["radii"]).radii
    q_start = start_pose(arm, fields["start"])
    rows = []
    for j, radius in enumerate(radii):
        task = make_circle_task(arm, q_start, float(radius), fields["omega"], o["tolerance"], fields["degenerate"],
                                fields["min_motion"])
        result = search(arm, task, fields["start"], DepParams(**fields["params"]), steps=o["steps"], grid=grid)
        rows.append({**base, "radius_index": j, "radius": float(radius), "omega": fields["omega"],
                     "degenerate": fields["degenerate"], "min_motion": fields["min_motion"],
                     "tolerance": o["tolerance"], **_search_columns(result)})
    return typed_columns(rows, CIRCLE_PROTOCOL)


_OUTCOME = {"found": "bool", "search_steps": "int64", "hit_step": "int64", "candidates_tried": "int64",
            "error_at_hit": "float64", "best_error": "float64", "C0": "list<float64>"}

COVERAGE = Kind(
    "coverage", run_coverage,
    options={"resolution": (0.02, check_length), "tolerances": ([paper.TOLERANCE], check_lengths),
             # auto: as dep-arm coverage, the paper's grid up to 2 joints, Sobol beyond (8^9 grid candidates for 3)
             "sampler": ("auto", choice("auto", "grid", "random", "sobol")), "candidates": (None, check_count),
             # Per cell, also the K fewest-step candidates (0: first and fastest only): the atlas index.
             "keep": (0, check_whole),
             **_SEARCH_OPTIONS},
    axes=COMMON_AXES, check_task=check_search_task,
    columns={"resolution": "float64", "tolerance": "float64", "cell_u": "int64", "cell_v": "int64",
             "target_x": "float64", "target_y": "float64", "target_z": "float64", "first_candidate": "int64",
             "first_step": "int64", "fastest_candidate": "int64", "fastest_step": "int64",
             "kept_candidates": "list<int64>", "kept_steps": "list<int64>"})
REACH_PROTOCOL = Kind(
    "reach-protocol", run_reach_protocol,
    options={"tolerance": (paper.TOLERANCE, check_length), "targets": (10, check_count), "starts": (10, check_count),
             **_SEARCH_OPTIONS},
    axes=COMMON_AXES, check_task=check_search_task,
    columns={"target_index": "int64", "target_x": "float64", "target_y": "float64", "target_z": "float64",
             "tolerance": "float64", **_OUTCOME},
    own_starts=True, protocol_starts=("starts", 0))
CIRCLE_PROTOCOL = Kind(
    "circle-protocol", run_circle_protocol,
    options={"tolerance": (paper.TOLERANCE, check_positive), "radii": (5, check_count), "starts": (5, check_count),
             **_SEARCH_OPTIONS},
    axes={**COMMON_AXES, "omega": (paper.OMEGA, check_positive),
          "degenerate": ("miss", choice("miss", "hold")),
          # The miss rule's motion floor F [DEP units/step], as dep-arm circle --min-motion (0: the paper's rule).
          "min_motion": (0.0, check_finite)}, check_task=check_search_task,
    columns={"radius_index": "int64", "radius": "float64", "omega": "float64", "degenerate": "string",
             "min_motion": "float64", "tolerance": "float64", **_OUTCOME},
    own_starts=True, protocol_starts=("starts", 3))
