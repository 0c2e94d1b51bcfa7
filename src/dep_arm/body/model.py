"""The body as the dynamics kernel sees it: an arm's links, joints, motors and stops as arrays.

Read off the arm's Pinocchio model (``pin.buildModelFromUrdf``: a fixed joint's child link is
merged into its parent's inertia): per actuated joint i (0-based, chain order) its placement in
joint i-1's frame, its unit axis, and the inertia of the body it moves (mass, centre of mass and
rotational inertia about it, in joint i's frame). The forces on joint i besides gravity
(:func:`dep_arm.body.dynamics.applied_torques`)::

    servo     τ_s = clip(kp e − kd q̇, [−E·s(−q̇), E·s(q̇)]),  s(w) = clip(1 − w/v_max, 0, 1)
              e = target − q (wrapped into [−π, π) on a continuous joint); a PD position servo
              whose DC motor has stall torque E = effort and no-load speed v_max = the URDF's
              <limit velocity>: it cannot drive the joint faster than v_max, only brake it
    damping   −b q̇                     friction  −f tanh(q̇ / FRICTION_SPEED)
    stops     −s·max(0, k_stop δ + d_stop s q̇)  while δ = s (q − stop) > 0   (limits, obstacles)
    push      the scheduled external torque

Gains, stated. A joint's inertia I_i is M_ii (the kernel's own CRBA, so that the gains have the
same last bits on every machine) with every joint at its range's centre. The servo is a
critically damped second-order system of natural frequency ω = 2π·``servo_hz``: kp = I ω²,
kd = 2 I ω; a small step settles to 2 % in 5.83/ω (0.19 s at 5 Hz), a large one is slower while
the torque limit holds. The stops are the same with STOP_HZ = 50 Hz: ten times stiffer than the
servo, still resolved by a 1 ms step (ω dt = 0.31). Coulomb friction is regularised as
f·tanh(q̇/0.05 rad/s): smooth, so the integrator keeps its order; below 0.05 rad/s it acts as
viscous damping f/0.05.

Stability, checked. RK4 is stable for real decay rates λ with λ dt < 2.78 and for oscillation
frequencies with ω dt < 2.83; :func:`check_stability` refuses a physics rate at which a joint's
stiffest term (the stop's frequency and (kd + d_stop + b + f/FRICTION_SPEED)/I) exceeds
STIFFNESS_LIMIT = 2 per step, saying which rate would do.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from dep_arm.body.result import PLANE_ROTATIONS, BodyOptions
from dep_arm.errors import ParameterError, UrdfError

#: Standard gravity [m/s²], along the world's −z.
GRAVITY = 9.81
#: Natural frequency of the joint limits' and obstacles' spring-damper stops [Hz], critically damped.
STOP_HZ = 50.0
#: Speed below which Coulomb friction fades out linearly (its tanh regularisation) [rad/s].
FRICTION_SPEED = 0.05
#: Largest (rate × physics step) of any joint's stiffest term that is accepted (RK4's limit: 2.78).
STIFFNESS_LIMIT = 2.0
#: Highest physics rate a run may ask for [Hz].
MAX_PHYSICS_HZ = 100_000.0


class BodyArrays(NamedTuple):
    """The kernel's arguments, float64 C-contiguous; n actuated joints in chain order.

    joint_origin (n, 3) [m] and joint_rot (n, 3, 3): joint i's placement in joint i-1's frame (the
    base's for i = 0); joint_axis (n, 3) its unit axis in its own frame; mass (n,) [kg], com (n, 3)
    [m] and inertia (n, 3, 3) [kg m²] of the body it moves (rotational inertia about the centre of
    mass, joint i's frame); gravity (3,) [m/s²] in the base frame; damping [N m s/rad], friction,
    effort [N m], lower, upper [rad], kp [N m/rad], kd [N m s/rad], stop_k, stop_d: (n,) per joint;
    ee_joint: the joint whose frame carries the end effector, at ee_offset (3,) [m] in it;
    velocity (n,) [rad/s]: the URDF's ``<limit velocity>``, the motor's no-load speed (inf: none);
    continuous (n,) 1.0 for a continuous joint (no stops; its sensor and servo error wrap), else 0.0.
    """

    joint_origin: np.ndarray
    joint_rot: np.ndarray
    joint_axis: np.ndarray
    mass: np.ndarray
    com: np.ndarray
    inertia: np.ndarray
    gravity: np.ndarray
    damping: np.ndarray
    friction: np.ndarray
    effort: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    kp: np.ndarray
    kd: np.ndarray
    stop_k: np.ndarray
    stop_d: np.ndarray
    ee_joint: int
    ee_offset: np.ndarray
    velocity: np.ndarray
    continuous: np.ndarray


def gravity_in_base(options: BodyOptions) -> np.ndarray:
    """Gravity (3,) [m/s²] in the arm's base frame: Rᵀ (0, 0, −g) for the plane's world-from-base R."""
    if not options.gravity:
        return np.zeros(3)
    rotation = np.array(PLANE_ROTATIONS[options.plane])
    return rotation.T[:, 2] * -GRAVITY


#: Most memory one body run may hold [bytes]: its trajectory, (7n + 2n² + 5) doubles per control tick.
MAX_RUN_BYTES = 4 << 30


def check_body(arm) -> None:
    """UrdfError for a joint the body cannot simulate. Revolute joints with limits and continuous
    joints (no stops; a wrapped sensor and servo error, :mod:`.kernel`) are both simulated; a
    ``<limit velocity>`` (the servo motor's no-load speed) must not be negative (0: no limit)."""
    model = arm.model
    for name, j in zip(arm.joint_names, range(1, model.njoints)):
        speed = float(model.velocityLimit[model.joints[j].idx_v])
        if math.isnan(speed) or speed < 0:
            raise UrdfError(f"URDF {arm.urdf_path}: joint {name!r} has <limit velocity> = {speed:g} rad/s; the "
                            "servo's no-load speed must be ≥ 0 (0: no limit)")
    check_inertias(arm)


def _link_of_joint(model, j: int) -> str:
    names = [f.name for f in model.frames if f.parentJoint == j and str(f.type).endswith("BODY")]
    return names[0] if names else model.names[j]


def check_inertias(arm) -> None:
    """UrdfError naming the link whose mass is not a finite number > 0 or whose inertia is not a finite,
    symmetric, positive semi-definite matrix meeting the triangle inequality of its principal moments
    (a link without <inertial> has none: Pinocchio reads mass 0), before anything is compiled."""
    model = arm.model
    for j in range(1, model.njoints):
        inertia = model.inertias[j]
        link, mass = _link_of_joint(model, j), float(inertia.mass)
        where = f"URDF {arm.urdf_path}: link {link!r} (moved by joint {model.names[j]!r})"
        if not math.isfinite(mass) or mass <= 0:
            raise UrdfError(f"{where} has mass {mass:g} kg; the body needs a finite mass > 0: give the link an "
                            "<inertial> with <mass value=\"...\"> > 0 and its <inertia>")
        matrix = np.array(inertia.inertia, dtype=float)
        if not np.all(np.isfinite(matrix)):
            raise UrdfError(f"{where} has a non-finite inertia; give finite <inertia ixx … izz> [kg m²]")
        moments = np.linalg.eigvalsh((matrix + matrix.T) / 2)
        scale = max(float(np.abs(moments).max()), 1e-300)
        a, b, c = moments
        if a < -1e-9 * scale or a + b < c * (1 - 1e-9) - 1e-300:
            raise UrdfError(f"{where} has an inertia whose principal moments {a:.3g}, {b:.3g}, {c:.3g} kg m² are not "
                            "those of a body (each ≥ 0, any two summing to at least the third); fix its <inertia>")


def check_memory(arm, options: BodyOptions) -> None:
    """ParameterError naming --seconds when one run's trajectory would not fit :data:`MAX_RUN_BYTES`."""
    n = arm.n_joints
    ticks = options.seconds * options.control_hz
    need = ticks * (7 * n + 2 * n * n + 5) * 8
    if need > MAX_RUN_BYTES:
        most = MAX_RUN_BYTES / ((7 * n + 2 * n * n + 5) * 8 * options.control_hz)
        raise ParameterError("seconds", options.seconds, f"would keep a trajectory of {need / 2**30:.3g} GiB "
                             f"({n} joints × {ticks:.3g} control ticks), more than a run may hold "
                             f"({MAX_RUN_BYTES / 2**30:g} GiB); give at most {most:.4g} s, or a lower control rate")


def pinocchio_model(arm, options: BodyOptions):
    """A copy of ``arm``'s Pinocchio model with the options' gravity (the arm's own is left as it is)."""
    import pinocchio as pin

    model = pin.Model(arm.model)
    model.gravity = pin.Motion(gravity_in_base(options), np.zeros(3))
    return model


def _per_joint(given: float | None, from_urdf: np.ndarray, n: int) -> np.ndarray:
    if given is None:
        return np.array(from_urdf, dtype=float).reshape(n)
    return np.full(n, float(given))


def _gains(inertia: np.ndarray, options: BodyOptions):
    """(kp, kd, stop_k, stop_d) (n,) each, from the joints' inertias [kg m²] (module docstring)."""
    servo_w, stop_w = 2 * math.pi * options.servo_hz, 2 * math.pi * STOP_HZ
    return inertia * (servo_w * servo_w), 2 * inertia * servo_w, inertia * (stop_w * stop_w), 2 * inertia * stop_w


def check_stability(arm, options: BodyOptions) -> None:
    """ParameterError where the physics rate is too low for a joint's stiffest term (module docstring), or
    the run would not fit in memory. Pinocchio's CRBA gives the inertias here: no kernel is compiled
    before the options are checked."""
    import pinocchio as pin


    check_memory(arm, options)

    model = pinocchio_model(arm, options)
    n = arm.n_joints
    inertia = np.diag(pin.crba(model, model.createData(), arm.theta_to_q(arm.joint_centre))).copy()
    _, kd, _, stop_d = _gains(inertia, options)
    damping = _per_joint(options.damping, model.damping, n)
    friction = _per_joint(options.friction, model.friction, n)
    stop_w = 2 * math.pi * STOP_HZ
    rate = np.maximum(stop_w, (kd + stop_d + damping + friction / FRICTION_SPEED) / inertia)
    worst = int(np.argmax(rate))
    if not math.isfinite(rate[worst]) or rate[worst] / STIFFNESS_LIMIT > MAX_PHYSICS_HZ:
        given = [name for name, value in (("damping", options.damping), ("friction", options.friction))
                 if value is not None]
        raise ParameterError(given[0] if given else "physics_hz", getattr(options, given[0]) if given else
                             options.physics_hz, f"makes joint {arm.joint_names[worst]!r} too stiff to simulate: its "
                             f"stiffest term decays at {rate[worst]:.3g} 1/s, beyond what any physics rate up to "
                             f"{MAX_PHYSICS_HZ:g} Hz steps; give less damping or friction (or a heavier link)")
    if rate[worst] / options.physics_hz > STIFFNESS_LIMIT:
        need = math.ceil(rate[worst] / STIFFNESS_LIMIT)
        raise ParameterError("physics_hz", options.physics_hz,
                             f"is too low for joint {arm.joint_names[worst]!r}: its stiffest term decays at "
                             f"{rate[worst]:.4g} 1/s, and RK4 needs rate × step ≤ {STIFFNESS_LIMIT:g}; give "
                             f"--physics-hz ≥ {need} (a multiple of the control rate), or less damping/friction")


def body_arrays(arm, options: BodyOptions) -> BodyArrays:
    """The kernel's arrays for ``arm`` under ``options`` (already checked by the simulator).

    Raises:
        UrdfError: a joint with effort ≤ 0.
        ParameterError: a physics rate too low for the stiffest term (module docstring).
    """
    check_body(arm)
    check_stability(arm, options)
    model = pinocchio_model(arm, options)
    n = arm.n_joints
    joints = range(1, model.njoints)
    damping = _per_joint(options.damping, model.damping, n)
    friction = _per_joint(options.friction, model.friction, n)
    effort = _per_joint(options.effort, model.effortLimit, n)
    for name, value in zip(arm.joint_names, effort):
        if not (math.isfinite(value) and value > 0):
            raise UrdfError(f"URDF {arm.urdf_path}: joint {name!r} has effort = {value:g} N m; its servo needs a "
                            "torque limit > 0: give <limit effort=\"...\"> or --effort")
    frame, zeros = model.frames[arm.ee_frame_id], np.zeros(n)
    continuous = np.asarray(arm.continuous, dtype=bool)
    # The URDF's velocity is the servo motor's no-load speed; 0 or absent means none was given.
    speed = np.array([model.velocityLimit[model.joints[j].idx_v] for j in joints], dtype=float)
    speed = np.where(np.isfinite(speed) & (speed > 0), speed, np.inf)
    body = BodyArrays(
        joint_origin=np.array([model.jointPlacements[j].translation for j in joints]).reshape(n, 3),
        joint_rot=np.array([model.jointPlacements[j].rotation for j in joints]).reshape(n, 3, 3),
        joint_axis=np.ascontiguousarray(arm.axes, dtype=float).reshape(n, 3),
        mass=np.array([model.inertias[j].mass for j in joints], dtype=float),
        com=np.array([model.inertias[j].lever for j in joints]).reshape(n, 3),
        inertia=np.array([model.inertias[j].inertia for j in joints]).reshape(n, 3, 3),
        gravity=gravity_in_base(options),
        damping=damping, friction=friction, effort=effort,
        lower=np.where(continuous, -np.inf, np.array(arm.lower, dtype=float)),
        upper=np.where(continuous, np.inf, np.array(arm.upper, dtype=float)),
        kp=zeros, kd=zeros, stop_k=zeros, stop_d=zeros,
        ee_joint=int(frame.parentJoint - 1),
        ee_offset=np.array(frame.placement.translation, dtype=float),
        velocity=speed, continuous=continuous.astype(float),
    )
    from dep_arm.body.dynamics import joint_inertias

    kp, kd, stop_k, stop_d = _gains(joint_inertias(body, np.array(arm.joint_centre, dtype=float)), options)
    return body._replace(kp=kp, kd=kd, stop_k=stop_k, stop_d=stop_d)
