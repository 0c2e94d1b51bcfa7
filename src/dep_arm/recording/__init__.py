"""Rerun recordings: every search and coverage map as an ``.rrd`` file to open in the rerun viewer.

==================  ==============================================================================
module              what
==================  ==============================================================================
:mod:`.search`      :func:`record_search`: the arm over the solution rollout, DEP space, C, Ĉ, the search
:mod:`.focus`       the step a recording opens at (hit, or best approach) and its headline
:mod:`.chart`       the search chart: best error per candidate on a log axis, drawn as 2D geometry
:mod:`.coverage`    :func:`record_coverage`: a coverage map, top-down, over the arm at its start
:mod:`.body`        :func:`record_body`: classic DEP through a simulated body, the arm in real time
:mod:`.body_layout` the headline, description and view layout a body recording opens with
:mod:`.urdf`        the URDF logged once, its joints posed over a timeline (search and body)
:mod:`.blueprint`   the description and view layout a search recording opens with
:mod:`.files`       where a recording goes; written whole or not at all (:func:`write_recording`)
:mod:`.readback`    :func:`read_summary`, :func:`check_recording`: complete? what is in it?
:mod:`.style`       timelines, series aggregation and colours shared by all recordings
:mod:`.readable`    y ranges the viewer labels, colour keys for titles, the drawn metre scales
==================  ==============================================================================

Everything over time is sent as columns (``send_columns``), never one ``log`` call per step:
20,000 steps take ~0.1 s that way and ~10 s step by step.

Entity tree of a search recording (timelines: ``step`` = DEP step of the solution rollout,
``search_step`` = 1-based grid position of a candidate). The rollout is shown up to its focus:
the hit, or for a search that found nothing the best approach (rerun opens a file at the last
step of its timeline, so that is where the cursor stands on open)::

    headline                   Markdown: FOUND / NOT FOUND, search step, hit step, error (static)
    events                     TextLog at the focus step: the hit or best approach as an event
    world/best_approach        not found: the end effector at the best approach (static)
    task/focus                 the focus step's error, a marker in the error plots
    world/<robot>/…            the URDF's geometry (rerun's URDF loader, named frames)
    world/tf/urdf_static       the URDF's joint origins (static)
    world/tf/root              bridge: implicit frame tf#/world → the URDF's root link (static)
    world/tf/<joint>           each actuated joint's transform over `step`
    world/ee/path              end-effector path of the solution (static line strip) [m]
    world/ee/point             end effector over `step` [m]
    world/ee/hit               end effector at the hit step (static), when there is one
    world/start                start position [m]
    world/target, …/tolerance  reach: the target and a ring of radius ε [m]
    world/target/label, …/leader  its label, outwards of it (off the arm), and a line back to it
    world/scale/grid, …/ticks  a light metre grid with labelled ticks under the path (top-down view)
    world/robust/<j>, …/tips, …/key  --robust: perturbed rollout j (cyan: succeeds, red: fails), the
                               K tips over `step`, a two-dot colour key
    world/circle, …/band       circle: the requested circle and the r ± √ε band [m]
    dep/x/path, dep/x/point    DEP-space path (x1, x2) (static) and the current point over `step`
    dep/x/start, dep/bounds    x0, and the square [-1, 1]² tanh lives in
    dep/scale/grid, …/ticks    ticks at −1, −0.5, 0, 0.5, 1 (DEP units); dep/x/robust/<j> the fan
    dep/C/<ij>, dep/C_hat/<ij> C^t and Ĉ^t entries over `step`
    task/error, task/tolerance the task error over `step` (non-finite values skipped)
    joints/<joint>             joint angles over `step`, wrapped to (-π, π] [rad]
    search/best_error          each tried candidate's best error over `search_step`
    search/found               the solution's best error at its `search_step`, when found
    search/chart/…             the search chart (static 2D): points, ε line, solution, axes
    search/candidates/ee/closest  with candidates: each one's closest sample, coloured by its error
    search/candidates/dep/<k>  with candidates: the nearest misses' DEP paths (static)
    search/candidates/ee/<k>   with candidates: the nearest misses' end-effector paths (static)
    description                Markdown: every parameter of the search and the versions
    meta/complete              logged last (static): the file is complete

Entity tree of a body recording (timelines: ``time`` = simulated time [s], ``step`` = control
tick, row i of the trajectory; it opens playing on ``time``)::

    headline                   Markdown: the mode, κ, plane, each push's outcome (static)
    events                     TextLog at each push's start, and when the motion is back in its mode
    world/<robot>/…, world/tf/… the URDF posed per tick; world/tf/root turns the base for plane "xz"
    world/ee/point, …/trail    end effector over time (trail: the last seconds in the arm view) [m]
    world/ee/path              the whole end-effector path (static) [m]
    world/gravity              plane "xz" with gravity: an arrow along g (static)
    world/push/arrow, …/joint  while a push acts (≥ 0.5 s): an arrow on the pushed link, a ring on its joint
    joints/q/<j>, …/target/<j> joint angles and servo targets [rad]; joints/pushes: a point at each push
    torque/servo/<j>, torque/external/<j>  servo and push torques [N m]
    dep/x/<j>, dep/y/<j>       DEP's sensors (joint angles scaled to [-1, 1]) and motors
    dep/C/<ij>, dep/C_hat/<ij> DEP's C and Ĉ
    energy/kinetic, …/potential, …/total   [J]
    description, meta/complete as in a search recording

Rerun's entity filters have no wildcard inside a path, so each candidate's two strips sit under
``dep/`` and ``ee/`` subtrees that the DEP and path views can include whole.
Rerun itself is imported only when a recording is written or read.
"""

from __future__ import annotations

import importlib

_HOMES = {
    "record_search": "search",
    "record_coverage": "coverage",
    "record_body": "body",
    "build_blueprint": "blueprint",
    "prepare_path": "files",
    "default_recording_path": "files",
    "write_recording": "files",
    "read_summary": "readback",
    "check_recording": "readback",
    "COMPLETE_ENTITY": "readback",
    "STEP": "style",
    "SEARCH_STEP": "style",
    "TIME": "style",
    "SERIES_AGGREGATION": "style",
}

__all__ = sorted(_HOMES)


def __getattr__(name: str):
    if name in _HOMES:
        return getattr(importlib.import_module(f"{__name__}.{_HOMES[name]}"), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__() -> list[str]:
    return __all__
