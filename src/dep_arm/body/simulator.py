"""One body run: check the options, run the compiled kernel, summarise (:func:`simulate`).

Time: control tick i is at i / control_hz [s]; a run of ``seconds`` has round(seconds ·
control_hz) ticks and ends at the last tick's end. Pushes act on whole physics steps
(:func:`push_steps`). A state that stops being finite (an absurd torque, a body the step cannot
resolve) raises :class:`~dep_arm.errors.SimulationError`; a result never holds a NaN.
"""

from __future__ import annotations

import math
import numbers
import time

import numpy as np

from dep_arm._interrupt import interruptible
from dep_arm.body.result import PLANE_ROTATIONS, BodyOptions, BodyResult, BodyTrajectory
from dep_arm.errors import ParameterError, SimulationError
from dep_arm.numerics.fixed_order import matmul
from dep_arm.params import DepParams

#: Longest simulated run accepted [s] (an hour: ~0.6 GB of trajectory at 50 Hz for 2 joints is far beyond).
MAX_SECONDS = 3600.0
#: Physics and control rates accepted [Hz].
MAX_PHYSICS_HZ, MAX_CONTROL_HZ = 100_000.0, 1000.0
#: Largest push torque and servo frequency accepted [N m], [Hz].
MAX_TORQUE, MAX_SERVO_HZ = 1e6, 100.0


def _real(value) -> bool:
    return isinstance(value, numbers.Real) and not isinstance(value, bool) and math.isfinite(value)


def check_options(arm, params: DepParams, options: BodyOptions) -> None:
    """ParameterError for options the simulator cannot run (before anything is compiled)."""
    if params.c_reset:
        raise ParameterError("c_reset", True, "is a variant of short-circuit DEP; classic DEP through a body has none")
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
        if isinstance(push.joint, bool) or not isinstance(push.joint, numbers.Integral) or not 0 <= push.joint < n:
            raise ParameterError("push joint", push.joint, f"must be a joint index 0-{n - 1} or a name "
                                 f"({', '.join(arm.joint_names)})")
        if not _real(push.time) or not 0 <= push.time < options.seconds:
            raise ParameterError("push time", push.time, f"must be within [0, {options.seconds:g}) s, the run")
        if not _real(push.torque) or abs(push.torque) > MAX_TORQUE:
            raise ParameterError("push torque", push.torque, f"must be a finite torque within ±{MAX_TORQUE:g} N m")
        if not _real(push.duration) or not 0 < push.duration <= options.seconds:
            raise ParameterError("push duration", push.duration, f"must be a number of seconds in (0, "
                                 f"{options.seconds:g}], the run")
    for obstacle in options.obstacles:
        j = obstacle.joint
        if isinstance(j, bool) or not isinstance(j, numbers.Integral) or not 0 <= j < n:
            raise ParameterError("obstacle joint", j, f"must be a joint index 0-{n - 1} or a name "
                                 f"({', '.join(arm.joint_names)})")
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


def simulate(arm, params: DepParams | None = None, options: BodyOptions = BodyOptions()) -> BodyResult:
    """Classic DEP driving ``arm`` (a :class:`dep_arm.kinematics.Arm`) through its simulated body.

    ``params`` default: :func:`dep_arm.body.controller.body_params` (dep.cpp's τ and ρ, not the
    short-circuit defaults: see there). Writes no files. Raises ParameterError / UrdfError for what
    cannot be run, SimulationError when the state stops being finite.
    """
    from dep_arm.body import dynamics, kernel, modes
    from dep_arm.body.controller import body_params, initial_angles, sensor_noise, target_reach
    from dep_arm.body.model import body_arrays

    params = body_params() if params is None else params
    check_options(arm, params, options)
    body = body_arrays(arm, options)
    n = arm.n_joints
    ticks = int(round(options.seconds * options.control_hz))
    steps_per_tick = int(round(options.physics_hz / options.control_hz))
    centre, half = np.array(arm.joint_centre, dtype=float), np.array(arm.joint_half_range, dtype=float)
    q = initial_angles(centre, half, options.seed)
    noise = sensor_noise(options.sensor_noise, ticks, n, options.seed)
    C = np.zeros((n, n))
    steps = push_steps(options)
    obstacles = options.obstacles
    out = {name: np.zeros((ticks, n)) for name in ("q", "qd", "target", "torque", "external", "x", "y")}
    out.update(C=np.zeros((ticks, n, n)), C_hat=np.zeros((ticks, n, n)), kinetic=np.zeros(ticks),
               potential=np.zeros(ticks), ee=np.zeros((ticks, 3)))
    arguments = lambda rows: (  # noqa: E731 - the same call, warmed up on 0 rows so wall_s excludes the compile
        body, q, C, params.tau, params.kappa, params.rho, params.h, centre, half, target_reach(half),
        noise[:max(rows, 1)], 1.0 / options.physics_hz, steps_per_tick, steps[:, 0].copy(), steps[:, 1].copy(),
        np.array([p.joint for p in options.pushes], dtype=np.int64),
        np.array([p.torque for p in options.pushes], dtype=float),
        np.array([o.joint for o in obstacles], dtype=np.int64), np.array([o.angle for o in obstacles], float),
        np.array([1.0 if o.side == "above" else -1.0 for o in obstacles]), dynamics.scratch(n), kernel.stages(n),
        *(out[k][:rows] for k in ("q", "qd", "target", "torque", "external", "x", "y", "C", "C_hat", "kinetic",
                                  "potential", "ee")))
    # In a worker thread (the kernel releases the GIL), so that Ctrl-C and SIGTERM stop a long run at once.
    interruptible(kernel.run, *arguments(0))
    start = time.perf_counter()
    failed = interruptible(kernel.run, *arguments(ticks))
    wall = time.perf_counter() - start
    if failed or not all(np.all(np.isfinite(v)) for v in out.values()):
        at = (failed or 1) / options.control_hz
        raise SimulationError(f"the simulated body blew up (a non-finite state) by t = {at:g} s; lower the push "
                              f"torques or the efforts, or raise --physics-hz (now {options.physics_hz:g} Hz)")
    dt = 1.0 / options.control_hz
    out["ee"] = matmul(out["ee"], np.array(PLANE_ROTATIONS[options.plane]).T)  # base → world, in a fixed order
    trajectory = BodyTrajectory(time=np.arange(ticks) / options.control_hz, **out)
    joints, mode = modes.summarise(trajectory.q, dt, arm.joint_names)
    starts = [p.time for p in options.pushes]
    outcomes = tuple(modes.recovery(trajectory.q, dt, push, min((t for t in starts if t > push.time), default=None))
                     for push in options.pushes)
    sim_seconds = ticks / options.control_hz
    return BodyResult(
        urdf=str(arm.urdf_path), joint_names=tuple(arm.joint_names), params=params, options=options,
        trajectory=trajectory, joints=joints, mode=mode,
        energy_end=float(trajectory.kinetic[-1] + trajectory.potential[-1]), pushes=outcomes,
        sim_seconds=sim_seconds, wall_s=wall, realtime_factor=sim_seconds / max(wall, 1e-9),
    )
