"""A sweep's cost, estimated from its spec before a task is expanded, and the caps it must stay under.

The estimate is arithmetic on the spec (axis lengths, start counts, the arm's reach for every_cell
starts, candidates × rollout steps), so a spec of 10⁹ tasks is refused in microseconds instead of
dying in a MemoryError while it expands. Beyond a cap, a ParameterError gives the estimate and what to
change (the CLI: exit 2, nothing created). The time is an upper bound: every candidate's rollout
simulated to its last step at :data:`STEPS_PER_CPU_S` (the SIMD engine with every step simulated,
bench/README.md); the engine usually decides most rollouts far sooner.
"""

from __future__ import annotations

import math

from dep_arm.errors import ParameterError

#: Most tasks in one sweep (the driver holds each task, and the manifest a record of each).
MAX_TASKS = 100_000
#: Most rows of all parts together (at ~100-200 bytes a row on disk).
MAX_ROWS = 200_000_000
#: Most CPU time the estimate may reach [CPU s] (a year of one CPU).
MAX_CPU_S = 365 * 86400.0
#: Candidate-steps per second per CPU, every step simulated (bench/README.md: 1.1e8 on 2 CPUs).
STEPS_PER_CPU_S = 5e7
#: Physics steps per second of the body's kernel for a 2-joint arm (bench: 511x real time at 1 kHz).
BODY_STEPS_PER_S = 5e5
DEFAULT_CANDIDATES = 4096


def _duration(seconds: float) -> str:
    for unit, size in (("years", 365 * 86400), ("days", 86400), ("h", 3600), ("min", 60)):
        if seconds >= size:
            return f"{seconds / size:.3g} {unit}"
    return f"{seconds:.3g} s"


def every_cell_count(arm, resolution: float) -> int:
    """Cells whose centre lies in the arm's annulus of reach at ``resolution`` [m] (an estimate within a ring)."""
    r_min, r_max = arm.reach_range
    return max(1, int(math.pi * (r_max * r_max - r_min * r_min) / (resolution * resolution)
                      + 2 * math.pi * (r_max + r_min) / resolution))


def _starts(spec, kind, arm) -> int:
    if not kind.takes_starts:
        return 1
    s = spec.starts
    if "list" in s:
        return len(s["list"])
    if "random" in s:
        return s["random"]
    if "every_cell" in s:
        return every_cell_count(arm, s["every_cell"])
    return spec.options[kind.protocol_starts[0]]


def _candidates(options: dict, n_joints: int) -> int:
    sampler = options.get("sampler", "auto")
    if sampler == "grid" or (sampler == "auto" and n_joints <= 2):
        return options["grid_size"] ** (n_joints * n_joints)
    return options.get("candidates") or DEFAULT_CANDIDATES


def task_cost(spec, arm) -> tuple[int, float]:
    """(rows, CPU seconds) of one task of ``spec`` on ``arm`` (None for a census) (upper bounds)."""
    o, name = spec.options, spec.kind
    if name == "census":  # runs × steps of an n × n network, n at its largest on the axis (an upper bound)
        n = max(spec.axes["n"])
        return o["runs"], o["runs"] * o["steps"] * n * n / STEPS_PER_CPU_S
    if name == "body":
        ticks = o["seconds"] * o["physics_hz"] * (1 if o["push"] is None else 2)  # a pushed run and its control
        return 1, ticks / (BODY_STEPS_PER_S * (2.0 / max(2, arm.n_joints)) ** 2)
    steps = _candidates(o, arm.n_joints) * o["steps"]
    if name == "coverage":
        searches, rows = len(o["tolerances"]), len(o["tolerances"]) * every_cell_count(arm, o["resolution"])
    elif name == "reach-protocol":
        searches = rows = o["targets"]
    else:
        searches = rows = o["radii"]
    return rows, searches * steps / STEPS_PER_CPU_S


def estimate(spec) -> dict:
    """tasks, rows, cpu_s (upper bound) of ``spec``, without expanding it."""
    from dep_arm.sweep.kinds import KINDS
    from dep_arm.sweep.tasks import load_arm

    kind = KINDS[spec.kind]
    per_arm = math.prod(len(values) for key, values in spec.axes.items() if key != "arm")
    tasks = rows = cpu_s = 0.0
    for arm_name in spec.axes.get("arm", (None,)):  # a census has no arm
        arm = None if arm_name is None else load_arm(arm_name)
        n = per_arm * _starts(spec, kind, arm)
        r, s = task_cost(spec, arm)
        tasks, rows, cpu_s = tasks + n, rows + n * r, cpu_s + n * s
    return {"tasks": int(tasks), "rows": int(rows), "cpu_s": cpu_s}


def check_cost(spec, cpus: int, threads: int = 1) -> dict:
    """The :func:`estimate`, or a ParameterError naming what is over its cap and what to change."""
    e = estimate(spec)
    cpus = max(1, cpus)
    said = (f"this spec is {e['tasks']:,} tasks, {e['rows']:,} rows, up to {_duration(e['cpu_s'])} of CPU time "
            f"(~{_duration(e['cpu_s'] / cpus)} on {cpus} CPU(s))")
    if e["tasks"] > MAX_TASKS:
        raise ParameterError("spec", f"{e['tasks']:,} tasks", f"is more than a sweep runs ({MAX_TASKS:,}): {said}; "
                             "give fewer axis values, seeds or starts (a coarser starts.every_cell), or split it")
    if e["rows"] > MAX_ROWS:
        raise ParameterError("spec", f"{e['rows']:,} rows", f"is more than a sweep writes ({MAX_ROWS:,}): {said}; "
                             "give a coarser options.resolution, fewer targets, radii or starts")
    if e["cpu_s"] > MAX_CPU_S:
        raise ParameterError("spec", f"{_duration(e['cpu_s'])} of CPU time", f"is more than a sweep may take "
                             f"({_duration(MAX_CPU_S)}): {said}; give fewer options.steps, candidates (a smaller "
                             "grid_size) or tasks")
    return e
