"""One body run: check the options, run the compiled kernel, summarise (:func:`simulate`).

Time: control tick i is at i / control_hz [s]; a run of ``seconds`` has round(seconds ·
control_hz) ticks and ends at the last tick's end. Pushes act on whole physics steps
(:func:`push_steps`). A state that stops being finite (an absurd torque, a body the step cannot
resolve) raises :class:`~dep_arm.errors.SimulationError`; a result never holds a NaN.
"""

from __future__ import annotations

import math
import time
from typing import NamedTuple

import numpy as np

from dep_arm._interrupt import interruptible
from dep_arm.body.model import MAX_PHYSICS_HZ
from dep_arm.body.result import PLANE_ROTATIONS, BodyOptions, BodyResult, BodyTrajectory
from dep_arm.checks import is_real, is_whole
from dep_arm.errors import ParameterError, SimulationError
from dep_arm.numerics.fixed_order import matmul
from dep_arm.params import DepParams

#: Longest simulated run accepted [s] (an hour: ~0.6 GB of trajectory at 50 Hz for 2 joints is far beyond).
MAX_SECONDS = 3600.0
#: Physics and control rates accepted [Hz].
MAX_CONTROL_HZ = 1000.0
#: Largest push torque and servo frequency accepted [N m], [Hz].
MAX_TORQUE, MAX_SERVO_HZ = 1e6, 100.0
#: The links' mass factors accepted (a tenth to ten times the URDF's).
MIN_MASS_SCALE, MAX_MASS_SCALE = 0.1, 10.0


def _real(value) -> bool:
    return is_real(value) and math.isfinite(value)


def check_options(arm, params: DepParams, options: BodyOptions) -> None:
    """ParameterError for options the simulator cannot run (before anything is compiled)."""
    from dep_arm.body.rules import C0_CHOICES, MAX_SMOOTHING, MAX_TIMEDIST, RULES

    if params.c_reset:
        raise ParameterError("c_reset", True, "is a variant of short-circuit DEP; classic DEP through a body has none")
    if options.rule not in RULES:
        raise ParameterError("rule", options.rule, f"must be one of {', '.join(RULES)}")
    if options.c0 is not None and options.c0 not in C0_CHOICES:
        raise ParameterError("c0", options.c0, f"must be one of {', '.join(C0_CHOICES)}, or None for the rule's own")
    for name, low, top in (("timedist", 0, MAX_TIMEDIST), ("smoothing", 1, MAX_SMOOTHING)):
        value = getattr(options, name)
        if not is_whole(value) or not low <= value <= top:
            raise ParameterError(name, value, f"must be a whole number of ticks in [{low}, {top}] (dep.cpp's range)")
    if not _real(options.mass_scale) or not MIN_MASS_SCALE <= options.mass_scale <= MAX_MASS_SCALE:
        raise ParameterError("mass_scale", options.mass_scale,
                             f"must be a factor in [{MIN_MASS_SCALE:g}, {MAX_MASS_SCALE:g}] on every link's mass")
    if not _real(options.seconds) or not 0 < options.seconds <= MAX_SECONDS:
        raise ParameterError("seconds", options.seconds, f"must be a number of seconds in (0, {MAX_SECONDS:g}]")
    for name, top in (("physics_hz", MAX_PHYSICS_HZ), ("control_hz", MAX_CONTROL_HZ), ("servo_hz", MAX_SERVO_HZ)):
        value = getattr(options, name)
        if not _real(value) or not 0 < value <= top:
            raise ParameterError(name, value, f"must be a rate in (0, {top:g}] Hz")
    ratio = options.physics_hz / options.control_hz
    if abs(ratio - round(ratio)) > 1e-9 * ratio or round(ratio) < 1:
        raise ParameterError("physics_hz", options.physics_hz, f"must be a whole multiple of control_hz = "
                             f"{options.control_hz:g} Hz (the servo targets change on physics steps)")
    if round(options.seconds * options.control_hz) < 1:
        raise ParameterError("seconds", options.seconds,
                             f"must last at least one control tick (1/{options.control_hz:g} s)")
    if options.plane not in PLANE_ROTATIONS:
        raise ParameterError("plane", options.plane, f"must be one of {', '.join(PLANE_ROTATIONS)}")
    if not isinstance(options.gravity, bool):
        raise ParameterError("gravity", options.gravity, "must be True or False")
    if not _real(options.sensor_noise) or not 0 <= options.sensor_noise <= 1:
        raise ParameterError("sensor_noise", options.sensor_noise, "must be a standard deviation in [0, 1] "
                             "(sensor units: 1 is half the joint's range)")
    for name in ("damping", "friction", "effort"):
        value = getattr(options, name)
        if value is not None and (not _real(value) or value < 0 or (name == "effort" and value == 0)):
            raise ParameterError(name, value, "must be a finite number ≥ 0 (effort > 0), or None for the URDF's")
    n = arm.n_joints
    for push in options.pushes:
        if not is_whole(push.joint) or not 0 <= push.joint < n:
            raise ParameterError("push joint", push.joint, f"must be a joint index 0-{n - 1} or a name "
                                 f"({', '.join(arm.joint_names)})")
        if not _real(push.time) or not 0 <= push.time < options.seconds:
            raise ParameterError("push time", push.time, f"must be within [0, {options.seconds:g}) s, the run")
        if not _real(push.torque) or abs(push.torque) > MAX_TORQUE:
            raise ParameterError("push torque", push.torque, f"must be a finite torque within ±{MAX_TORQUE:g} N m")
        if not _real(push.duration) or not 0 < push.duration <= options.seconds:
            raise ParameterError("push duration", push.duration, f"must be a number of seconds in (0, "
                                 f"{options.seconds:g}], the run")
    times = [p.time for p in options.pushes]
    if times != sorted(times):
        raise ParameterError("pushes", times, "must be in time order (each push is judged against the run "
                             "without it and the later ones)")
    for obstacle in options.obstacles:
        j = obstacle.joint
        if not is_whole(j) or not 0 <= j < n:
            raise ParameterError("obstacle joint", j, f"must be a joint index 0-{n - 1} or a name "
                                 f"({', '.join(arm.joint_names)})")
        if arm.continuous[j]:
            raise ParameterError("obstacle joint", arm.joint_names[j], "is a continuous joint: it turns for ever and "
                                 "has no range to put a stop in; give a revolute joint")
        if not _real(obstacle.angle) or not arm.lower[j] < obstacle.angle < arm.upper[j]:
            raise ParameterError("obstacle angle", obstacle.angle, f"must lie inside joint {arm.joint_names[j]!r}'s "
                                 f"range ({arm.lower[j]:g}, {arm.upper[j]:g}) rad")
        if obstacle.side not in ("above", "below"):
            raise ParameterError("obstacle side", obstacle.side, "must be 'above' (blocks larger angles) or 'below'")


def push_steps(options: BodyOptions) -> np.ndarray:
    """(k_start, k_end) per push (P, 2) int64: push p acts on physics steps k_start ≤ k < k_end, its time
    and duration rounded to whole steps (at least one)."""
    hz = options.physics_hz
    starts = [int(round(p.time * hz)) for p in options.pushes]
    return np.array([(s, s + max(1, int(round(p.duration * hz)))) for s, p in zip(starts, options.pushes)],
                    dtype=np.int64).reshape(-1, 2)


def scale_masses(body, factor: float):
    """The body with every link's mass and rotational inertia times ``factor``: M(q) is linear in them,
    so each joint's inertia scales by ``factor`` and the servo and stop gains (∝ inertia, :mod:`.model`)
    with it; the servo keeps its bandwidth. Raises ParameterError where damping or friction, which do not
    scale, would then be too stiff for the physics step (:func:`dep_arm.body.model.check_stability`)."""
    if factor == 1.0:
        return body
    return body._replace(mass=body.mass * factor, inertia=body.inertia * factor, kp=body.kp * factor,
                         kd=body.kd * factor, stop_k=body.stop_k * factor, stop_d=body.stop_d * factor)


def _check_scaled_stability(arm, body, options: BodyOptions) -> None:
    from dep_arm.body.model import FRICTION_SPEED, STIFFNESS_LIMIT

    servo_w = 2 * math.pi * options.servo_hz
    inertia = body.kp / (servo_w * servo_w)
    rate = (body.kd + body.stop_d + body.damping + body.friction / FRICTION_SPEED) / inertia
    worst = int(np.argmax(rate))
    if rate[worst] / options.physics_hz > STIFFNESS_LIMIT:
        raise ParameterError("mass_scale", options.mass_scale,
                             f"makes joint {arm.joint_names[worst]!r}'s damping and friction too stiff for the "
                             f"physics step ({rate[worst]:.4g} 1/s); give --physics-hz ≥ "
                             f"{math.ceil(rate[worst] / STIFFNESS_LIMIT)} or a larger mass_scale")


class _Run(NamedTuple):
    trajectory: BodyTrajectory
    wall_s: float


def _run(arm, params: DepParams, options: BodyOptions) -> _Run:
    """One kernel run of ``options`` (already checked): the trajectory, its wall time [s]."""
    from dep_arm.body import dynamics, kernel
    from dep_arm.body.controller import initial_angles, sensor_noise, sensor_reading, target_reach
    from dep_arm.body.model import body_arrays
    from dep_arm.body.rules import DEFAULT_C0, RULES, initial_c, initial_rule_state

    body = scale_masses(body_arrays(arm, options), options.mass_scale)
    _check_scaled_stability(arm, body, options)
    n = arm.n_joints
    ticks = int(round(options.seconds * options.control_hz))
    steps_per_tick = int(round(options.physics_hz / options.control_hz))
    centre, half = np.array(arm.joint_centre, dtype=float), np.array(arm.joint_half_range, dtype=float)
    q = initial_angles(centre, half, options.seed)
    noise = sensor_noise(options.sensor_noise, ticks, n, options.seed)
    continuous = body.continuous > 0.5
    steps = push_steps(options)
    obstacles = options.obstacles
    out = {name: np.zeros((ticks, n)) for name in ("q", "qd", "target", "torque", "external", "x", "y", "h")}
    out.update(C=np.zeros((ticks, n, n)), C_hat=np.zeros((ticks, n, n)), kinetic=np.zeros(ticks),
               potential=np.zeros(ticks), ee=np.zeros((ticks, 3)))

    def arguments(rows: int) -> tuple:
        # A fresh initial state per call: the kernel advances it (and q) in place.
        state = initial_rule_state(sensor_reading(q, centre, half, noise[0], continuous),
                                   initial_c(options.c0 or DEFAULT_C0[options.rule], n), params.h, options.timedist)
        return (body, q.copy(), RULES.index(options.rule), params.tau, params.kappa, params.rho, int(options.timedist),
                float(options.smoothing), state.history, state.x_smooth, state.y_prev, state.h, state.C, centre, half,
                target_reach(half), noise[:max(rows, 1)], 1.0 / options.physics_hz, steps_per_tick,
                steps[:, 0].copy(), steps[:, 1].copy(), np.array([p.joint for p in options.pushes], dtype=np.int64),
                np.array([p.torque for p in options.pushes], dtype=float),
                np.array([o.joint for o in obstacles], dtype=np.int64), np.array([o.angle for o in obstacles], float),
                np.array([1.0 if o.side == "above" else -1.0 for o in obstacles]), dynamics.scratch(n),
                kernel.stages(n), *(out[k][:rows] for k in ("q", "qd", "target", "torque", "external", "x", "y", "C",
                                                             "C_hat", "h", "kinetic", "potential", "ee")))

    # In a worker thread (the kernel releases the GIL), so that Ctrl-C and SIGTERM stop a long run at once;
    # warmed up on 0 rows first so that wall_s excludes the compile.
    interruptible(kernel.run, *arguments(0))
    start = time.perf_counter()
    failed = interruptible(kernel.run, *arguments(ticks))
    wall = time.perf_counter() - start
    if failed or not all(np.all(np.isfinite(v)) for v in out.values()):
        at = (failed or 1) / options.control_hz
        raise SimulationError(f"the simulated body blew up (a non-finite state) by t = {at:g} s; lower the push "
                              f"torques or the efforts, or raise --physics-hz (now {options.physics_hz:g} Hz)")
    out["ee"] = matmul(out["ee"], np.array(PLANE_ROTATIONS[options.plane]).T)  # base → world, in a fixed order
    return _Run(BodyTrajectory(time=np.arange(ticks) / options.control_hz, **out), wall)


def simulate(arm, params: DepParams | None = None, options: BodyOptions = BodyOptions()) -> BodyResult:
    """Classic DEP (``options.rule``) driving ``arm`` (a :class:`dep_arm.kinematics.Arm`) through its
    simulated body; each push judged against its unpushed twin (:mod:`dep_arm.body.twin`), which is
    run too: a run with P pushes costs P + 1 kernel runs.

    ``params`` default: :func:`dep_arm.body.controller.body_params` (dep.cpp's τ and ρ, not the
    short-circuit defaults: see there). Writes no files. Raises ParameterError / UrdfError for what
    cannot be run, SimulationError when the state stops being finite.
    """
    import dataclasses

    from dep_arm.body import modes, twin
    from dep_arm.body.controller import body_params

    params = body_params() if params is None else params
    check_options(arm, params, options)
    run = _run(arm, params, options)
    trajectory, dt = run.trajectory, 1.0 / options.control_hz
    joints, mode = modes.summarise(trajectory.q, dt, arm.joint_names)
    outcomes = []
    for p, push in enumerate(options.pushes):
        # The twin of push p: the pushes before it only (pushes are in time order, BodyOptions).
        twin_run = _run(arm, params, dataclasses.replace(options, pushes=options.pushes[:p])).trajectory
        next_start = options.pushes[p + 1].time if p + 1 < len(options.pushes) else None
        outcomes.append(twin.judge_push(trajectory.q, trajectory.C_hat, twin_run.q, twin_run.C_hat, dt, push,
                                        next_start))
    sim_seconds = trajectory.time.shape[0] / options.control_hz
    return BodyResult(
        urdf=str(arm.urdf_path), joint_names=tuple(arm.joint_names), params=params, options=options,
        trajectory=trajectory, joints=joints, mode=mode,
        energy_end=float(trajectory.kinetic[-1] + trajectory.potential[-1]), pushes=tuple(outcomes),
        sim_seconds=sim_seconds, wall_s=run.wall_s, realtime_factor=sim_seconds / max(run.wall_s, 1e-9),
    )
