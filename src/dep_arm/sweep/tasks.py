"""The task kinds of a sweep: one pure function per kind, task fields → rows, no Ray.

The same function runs in the one-process reference (:func:`run_tasks_here`) and in a Ray worker
(:mod:`.runner`), so a sweep's table equals the one-process table row for row. A kind is registered
in :data:`KINDS` with its options, the axes it crosses and its columns; a new kind is one more entry.
The kinds: ``coverage``, ``reach-protocol`` and ``circle-protocol`` (short-circuit DEP, one task per
start) and ``body`` (classic DEP through the simulated body, :mod:`dep_arm.body`: one task per run,
with no starts, as ``dep-arm experiment body`` runs them). Rows carry everything needed to
re-simulate them (parameters, arm, start, target, rollout length, C0 sampler; for the body its
options and plane) and nothing that varies between runs (no timings: those go to the manifest);
"not found", "no push" are nulls, never NaN.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from collections.abc import Callable
from dataclasses import dataclass

from dep_arm.body.controller import body_params
from dep_arm.body.result import PLANE_ROTATIONS, BodyOptions, Push
from dep_arm.errors import ParameterError
from dep_arm.experiments import body as body_experiment
from dep_arm.params import DEFAULT_STEPS, DepParams
from dep_arm.sweep.checks import (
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
            "list<float64>", "list<string>"), after :attr:`task_columns`.
        own_starts: whether the kind draws its own random starts when the spec gives none.
        protocol_starts: (count option, random stream) of those starts.
        takes_starts: whether a task has a start (False: the spec refuses ``[starts]``).
        task_columns: the columns its rows start with.
        check_task: (arm, task fields) → None or a ParameterError naming the spec's key, for what only
            the arm can tell (run before anything is written).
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


def task_row(fields: dict, grid) -> dict:
    """The :data:`TASK_COLUMNS` of a task's rows."""
    from dep_arm.sweep.spec import canonical

    p, start, cell = fields["params"], fields["start"], fields["start_cell"] or (None, None)
    return {"task": fields["key"], "arm": fields["arm"], **{k: p[k] for k in ("kappa", "tau", "rho", "h")},
            "c_reset": p["c_reset"], "seed": fields["seed"], "steps": fields["options"]["steps"],
            "grid": canonical(grid.describe()), "start_index": fields["start_index"], "start_u": cell[0],
            "start_v": cell[1], "start_x": start[0], "start_y": start[1], "start_z": start[2]}


def _columns(rows: list[dict], kind: Kind) -> dict:
    names = [*kind.task_columns, *kind.columns]
    return {name: [row[name] for row in rows] for name in names}


def _or_none(value: int, none: int) -> int | None:
    return None if value == none else int(value)


def run_coverage(fields: dict) -> dict:
    """One coverage map per tolerance from the task's start: a row per reachable target cell."""
    import numpy as np

    from dep_arm.coverage import coverage_map

    arm, o = load_arm(fields["arm"]), fields["options"]
    grid = _grid(arm, fields)
    base = task_row(fields, grid)
    rows = []
    for tolerance in o["tolerances"]:
        cov = coverage_map(arm, fields["start"], DepParams(**fields["params"]), resolution=o["resolution"],
                           tolerance=tolerance, steps=o["steps"], grid=grid)
        N = cov.half_cells
        for i, j in np.argwhere(cov.reachable):
            target = cov.centre(i, j)
            rows.append({**base, "resolution": cov.resolution, "tolerance": cov.tolerance, "cell_u": int(i - N),
                         "cell_v": int(j - N), "target_x": float(target[0]), "target_y": float(target[1]),
                         "target_z": float(target[2]),
                         "first_candidate": _or_none(cov.first_candidate[i, j], 0),
                         "first_step": _or_none(cov.first_step[i, j], -1),
                         "fastest_candidate": _or_none(cov.fastest_candidate[i, j], 0),
                         "fastest_step": _or_none(cov.fastest_step[i, j], -1)})
    return _columns(rows, COVERAGE)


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
    return _columns(rows, REACH_PROTOCOL)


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
        task = make_circle_task(arm, q_start, float(radius), fields["omega"], o["tolerance"], fields["degenerate"])
        result = search(arm, task, fields["start"], DepParams(**fields["params"]), steps=o["steps"], grid=grid)
        rows.append({**base, "radius_index": j, "radius": float(radius), "omega": fields["omega"],
                     "degenerate": fields["degenerate"], "tolerance": o["tolerance"], **_search_columns(result)})
    return _columns(rows, CIRCLE_PROTOCOL)


_OUTCOME = {"found": "bool", "search_steps": "int64", "hit_step": "int64", "candidates_tried": "int64",
            "error_at_hit": "float64", "best_error": "float64", "C0": "list<float64>"}

COVERAGE = Kind(
    "coverage", run_coverage,
    options={"resolution": (0.02, check_length), "tolerances": ([0.01], check_lengths),
             # auto: as dep-arm coverage, the paper's grid up to 2 joints, Sobol beyond (8^9 grid candidates for 3)
             "sampler": ("auto", choice("auto", "grid", "random", "sobol")), "candidates": (None, check_count),
             **_SEARCH_OPTIONS},
    axes=COMMON_AXES,
    columns={"resolution": "float64", "tolerance": "float64", "cell_u": "int64", "cell_v": "int64",
             "target_x": "float64", "target_y": "float64", "target_z": "float64", "first_candidate": "int64",
             "first_step": "int64", "fastest_candidate": "int64", "fastest_step": "int64"})
REACH_PROTOCOL = Kind(
    "reach-protocol", run_reach_protocol,
    options={"tolerance": (0.01, check_length), "targets": (10, check_count), "starts": (10, check_count),
             **_SEARCH_OPTIONS},
    axes=COMMON_AXES,
    columns={"target_index": "int64", "target_x": "float64", "target_y": "float64", "target_z": "float64",
             "tolerance": "float64", **_OUTCOME},
    own_starts=True, protocol_starts=("starts", 0))
CIRCLE_PROTOCOL = Kind(
    "circle-protocol", run_circle_protocol,
    options={"tolerance": (0.01, check_positive), "radii": (5, check_count), "starts": (5, check_count),
             **_SEARCH_OPTIONS},
    axes={**COMMON_AXES, "omega": (2 * math.pi / 100, check_positive),
          "degenerate": ("miss", choice("miss", "hold"))},
    columns={"radius_index": "int64", "radius": "float64", "omega": "float64", "degenerate": "string",
             "tolerance": "float64", **_OUTCOME},
    own_starts=True, protocol_starts=("starts", 3))



# The body kind: one run of classic DEP through the simulated body per task (dep-arm experiment body's
# protocol, module docstring there), pushed once and beside its unpushed control when a push is given.
_BODY_OPTIONS, _BODY_DEP = BodyOptions(), body_params()
#: The push's keys, and their defaults (the experiment's; time None: half the run).
PUSH_KEYS = {"time": None, "joint": body_experiment.PUSH_JOINT, "torque": body_experiment.PUSH_TORQUE,
             "duration": body_experiment.PUSH_DURATION}
#: What ``options.effort`` may be besides a torque [N m].
EFFORT_WORDS = ("auto", "urdf")
_PUSH_FORMAT = ("a table {time = T [s], joint = J (index or name), torque = NM [N m], duration = D [s]} (missing "
                f"keys: half the run, joint {PUSH_KEYS['joint']}, {PUSH_KEYS['torque']:g} N m for "
                f"{PUSH_KEYS['duration']:g} s, as dep-arm experiment body) or \"none\" (no push, no control run)")


def check_push(name: str, value) -> dict | None:
    """The push option: "none" → None, a table → its four keys (missing: :data:`PUSH_KEYS`' defaults)."""
    if value == "none":
        return None
    if not isinstance(value, dict):
        raise ParameterError(name, value, f"must be {_PUSH_FORMAT}")
    for key in value:
        if key not in PUSH_KEYS:
            raise ParameterError(f"{name}.{key}", value[key], f"is not a key of {name}; valid: {', '.join(PUSH_KEYS)}")
    push = {**PUSH_KEYS, **value}
    check_joint = check_text if isinstance(push["joint"], str) else check_whole  # a joint's name or its index
    return {"time": None if push["time"] is None else check_finite(f"{name}.time", push["time"]),
            "joint": check_joint(f"{name}.joint", push["joint"]),
            "torque": check_finite(f"{name}.torque", push["torque"]),
            "duration": check_positive(f"{name}.duration", push["duration"])}


def check_effort(name: str, value) -> float | str:
    if value in EFFORT_WORDS:
        return value
    if not isinstance(value, (int, float)) or isinstance(value, bool) or not math.isfinite(value) or value <= 0:
        raise ParameterError(name, value, "must be a servo torque limit > 0 [N m], \"auto\" (the paper's arm "
                             f"{body_experiment.SERVO_EFFORT:g} N m as dep-arm experiment body, any other its URDF's) "
                             "or \"urdf\" (every arm its URDF's <limit effort>)")
    return float(value)


def servo_effort(arm_name: str, effort: float | str) -> float | None:
    """The servos' torque limit [N m] of ``options.effort`` on the arm; None: the URDF's."""
    if effort == "auto":
        # The paper's URDF's 10 N m is a placeholder below what holds the arm against gravity
        # (experiments.body.SERVO_EFFORT); a real robot's URDF limits are its own.
        return body_experiment.SERVO_EFFORT if arm_name == PAPER_ARM else None
    return None if effort == "urdf" else float(effort)


def body_options(arm, fields: dict) -> BodyOptions:
    """The :class:`~dep_arm.body.result.BodyOptions` of a body task on ``arm``."""
    o, push = fields["options"], fields["options"]["push"]
    pushes = ()
    if push is not None:
        joint = push["joint"]
        joint = arm.joint_names.index(joint) if isinstance(joint, str) and joint in arm.joint_names else joint
        pushes = (Push(time=o["seconds"] / 2 if push["time"] is None else push["time"], joint=joint,
                       torque=push["torque"], duration=push["duration"]),)
    return BodyOptions(seconds=o["seconds"], physics_hz=o["physics_hz"], control_hz=o["control_hz"],
                       gravity=o["gravity"], plane=fields["plane"], pushes=pushes, seed=fields["seed"],
                       effort=servo_effort(fields["arm"], o["effort"]))


def check_body_task(arm, fields: dict) -> None:
    """The simulator's own checks (:func:`dep_arm.body.check_options`) on a task, named as the spec's keys."""
    from dep_arm.body import check_options

    try:
        check_options(arm, DepParams(**fields["params"]), body_options(arm, fields))
    except ParameterError as error:
        where = {"plane": "axes.plane"}.get(error.name) or f"options.{error.name.replace('push ', 'push.')}"
        raise ParameterError(where, error.value, error.valid) from None


def run_body(fields: dict) -> dict:
    """One body run (and its unpushed control when pushed): a row with its mode, joints and push outcome."""
    arm = load_arm(fields["arm"])
    options = body_options(arm, fields)
    result, control = body_experiment.run_with_control(arm, DepParams(**fields["params"]), options)
    p = fields["params"]
    row = {"task": fields["key"], "arm": fields["arm"], **{k: p[k] for k in ("kappa", "tau", "rho", "h")},
           "seed": fields["seed"], "plane": options.plane, "seconds": options.seconds,
           "physics_hz": options.physics_hz, "control_hz": options.control_hz, "gravity": options.gravity,
           "effort": options.effort, **body_experiment.run_columns(result, control),
           "joint_names": list(result.joint_names), "amplitude": [j.amplitude for j in result.joints],
           "frequency": [j.frequency for j in result.joints], "sim_seconds": result.sim_seconds}
    return _columns([row], BODY)


BODY = Kind(
    "body", run_body,
    options={"seconds": (body_experiment.DEFAULT_SECONDS, check_positive),
             "physics_hz": (_BODY_OPTIONS.physics_hz, check_positive),
             "control_hz": (_BODY_OPTIONS.control_hz, check_positive),
             "gravity": (_BODY_OPTIONS.gravity, check_bool), "effort": ("auto", check_effort),
             "push": (dict(PUSH_KEYS), check_push)},
    # Left out, an axis takes dep-arm experiment body's values: κ 1, 2, 3, both planes, 20 seeds.
    axes={"arm": COMMON_AXES["arm"], "kappa": (body_experiment.DEFAULT_KAPPAS, check_positive),
          "tau": (_BODY_DEP.tau, check_positive), "rho": (_BODY_DEP.rho, check_positive),
          "h": (_BODY_DEP.h, check_finite), "plane": (body_experiment.PLANES, choice(*PLANE_ROTATIONS)),
          "seed": (tuple(range(body_experiment.DEFAULT_SEEDS)), check_whole)},
    columns={"seconds": "float64", "physics_hz": "float64", "control_hz": "float64", "gravity": "bool",
             "effort": "float64", "mode_emerged": "string", "mode_before": "string", "outcome": "string",
             "recovery_s": "float64", "window_s": "float64", "needed_s": "float64", "control_outcome": "string",
             "control_recovery_s": "float64", "control_window_s": "float64", "mode_after": "string",
             "mode_end": "string", "push_time": "float64", "push_joint": "int64", "push_torque": "float64",
             "push_duration": "float64", "energy_end": "float64", "joint_names": "list<string>",
             "amplitude": "list<float64>", "frequency": "list<float64>", "sim_seconds": "float64"},
    takes_starts=False,
    task_columns={"task": "string", "arm": "string", "kappa": "float64", "tau": "float64", "rho": "float64",
                  "h": "float64", "seed": "int64", "plane": "string"},
    check_task=check_body_task)

#: Every task kind by its spec name.
KINDS: dict[str, Kind] = {k.name: k for k in (COVERAGE, REACH_PROTOCOL, CIRCLE_PROTOCOL, BODY)}


def schema(kind: Kind):
    """The Arrow schema of a kind's parts: its :attr:`~Kind.task_columns` then its own columns."""
    import pyarrow as pa

    types = {"int64": pa.int64(), "float64": pa.float64(), "bool": pa.bool_(), "string": pa.string(),
             "list<float64>": pa.list_(pa.float64()), "list<string>": pa.list_(pa.string())}
    return pa.schema([(name, types[t]) for name, t in {**kind.task_columns, **kind.columns}.items()])


def run_task(task: Task):
    """The rows of ``task`` as an Arrow table (the kind's :func:`schema`)."""
    import pyarrow as pa

    kind = KINDS[task.kind]
    return pa.Table.from_pydict(kind.run({**task.fields, "key": task.key}), schema=schema(kind))


def run_tasks_here(tasks) -> object:
    """Every task in this process, in order, as one table: the reference a sweep must equal."""
    import pyarrow as pa

    return pa.concat_tables([run_task(t) for t in tasks])
