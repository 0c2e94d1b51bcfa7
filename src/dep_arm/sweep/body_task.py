"""The ``body`` task kind of a sweep: one run of a plasticity rule through the simulated body per task
(:mod:`dep_arm.body`; ``dep-arm experiment body``'s protocol, module docstring there), pushed once and
judged against its unpushed twin when a push is given. No starts: each run starts at its joints'
range centre plus the seed's small offset. Besides the rule's parameters it crosses the rule and the
body: ``rule``, ``servo_hz`` (the servos' bandwidth), ``effort`` (their torque limit), ``mass_scale``
(the links' masses), ``gravity`` and ``plane`` (the factorial study of docs/body-study.md).
"""

from __future__ import annotations

import math

from dep_arm.body.controller import body_params
from dep_arm.body.result import PLANE_ROTATIONS, BodyOptions, Push
from dep_arm.body.rules import C0_CHOICES, RULES
from dep_arm.errors import ParameterError
from dep_arm.experiments import body as body_experiment
from dep_arm.params import DepParams
from dep_arm.checks import check_bool, check_finite, check_positive, check_text, check_whole, choice
from dep_arm.sweep.tasks import COMMON_AXES, PAPER_ARM, Kind, load_arm, typed_columns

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


def check_c0(name: str, value) -> str:
    if value not in ("rule", *C0_CHOICES):
        raise ParameterError(name, value, f"must be \"rule\" (each rule's own C0) or one of {', '.join(C0_CHOICES)}")
    return value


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
                       gravity=fields["gravity"], plane=fields["plane"], pushes=pushes, seed=fields["seed"],
                       effort=servo_effort(fields["arm"], fields["effort"]), rule=fields["rule"],
                       servo_hz=fields["servo_hz"], mass_scale=fields["mass_scale"],
                       c0=None if o["c0"] == "rule" else o["c0"])


def check_body_task(arm, fields: dict) -> None:
    """The simulator's own checks (:func:`dep_arm.body.check_options`, the URDF's joints and masses, the
    physics rate against the stiffest term and the run's memory) on a task, named as the spec's keys."""
    from dep_arm.body import check_options
    from dep_arm.body.model import check_body, check_stability

    try:
        options = body_options(arm, fields)
        check_options(arm, DepParams(**fields["params"]), options)
        check_body(arm)
        check_stability(arm, options)
    except ParameterError as error:
        axes = ("plane", "rule", "servo_hz", "mass_scale", "effort", "gravity")
        where = f"axes.{error.name}" if error.name in axes else f"options.{error.name.replace('push ', 'push.')}"
        raise ParameterError(where, error.value, error.valid) from None


def run_body(fields: dict) -> dict:
    """One body run (and its unpushed control when pushed): a row with its mode, joints and push outcome."""
    arm = load_arm(fields["arm"])
    options = body_options(arm, fields)
    from dep_arm.body import simulate
    from dep_arm.body.rules import DEFAULT_C0

    result = simulate(arm, DepParams(**fields["params"]), options)
    p = fields["params"]
    row = {"task": fields["key"], "arm": fields["arm"], **{k: p[k] for k in ("kappa", "tau", "rho", "h")},
           "seed": fields["seed"], "plane": options.plane, "seconds": options.seconds,
           "physics_hz": options.physics_hz, "control_hz": options.control_hz, "gravity": options.gravity,
           "effort": options.effort, "servo_hz": options.servo_hz, "mass_scale": options.mass_scale,
           "c0": options.c0 or DEFAULT_C0[options.rule], **body_experiment.run_columns(result),
           "joint_names": list(result.joint_names), "amplitude": [j.amplitude for j in result.joints],
           "frequency": [j.frequency for j in result.joints], "sim_seconds": result.sim_seconds}
    return typed_columns([row], BODY)


BODY = Kind(
    "body", run_body,
    options={"seconds": (body_experiment.DEFAULT_SECONDS, check_positive),
             "physics_hz": (_BODY_OPTIONS.physics_hz, check_positive),
             "control_hz": (_BODY_OPTIONS.control_hz, check_positive),
             "c0": ("rule", check_c0), "push": (dict(PUSH_KEYS), check_push)},
    # Left out, an axis takes dep-arm experiment body's values: κ 1, 2, 3, both planes, 20 seeds.
    axes={"arm": COMMON_AXES["arm"], "kappa": (body_experiment.DEFAULT_KAPPAS, check_positive),
          "tau": (_BODY_DEP.tau, check_positive), "rho": (_BODY_DEP.rho, check_positive),
          "h": (_BODY_DEP.h, check_finite), "plane": (body_experiment.PLANES, choice(*PLANE_ROTATIONS)),
          "rule": ("dep", choice(*RULES)), "servo_hz": (_BODY_OPTIONS.servo_hz, check_positive),
          "effort": ("auto", check_effort), "mass_scale": (_BODY_OPTIONS.mass_scale, check_positive),
          "gravity": (_BODY_OPTIONS.gravity, check_bool),
          "seed": (tuple(range(body_experiment.DEFAULT_SEEDS)), check_whole)},
    columns={"seconds": "float64", "physics_hz": "float64", "control_hz": "float64", "gravity": "bool",
             "effort": "float64", "servo_hz": "float64", "mass_scale": "float64", "c0": "string", "rule": "string",
             "mode_emerged": "string", "mode_end": "string", "mode_before": "string", "twin_mode": "string",
             "mode_after": "string", "outcome": "string", "recovery_s": "float64", "rejoin_s": "float64",
             "peak_q_divergence": "float64", "end_q_divergence": "float64", "peak_c_divergence": "float64",
             "end_c_divergence": "float64", "window_s": "float64", "push_time": "float64", "push_joint": "int64",
             "push_torque": "float64", "push_duration": "float64", "energy_end": "float64", "max_speed": "float64",
             "amplitude_emerged": "float64", "joint_names": "list<string>", "amplitude": "list<float64>",
             "frequency": "list<float64>", "sim_seconds": "float64"},
    takes_starts=False,
    task_columns={"task": "string", "arm": "string", "kappa": "float64", "tau": "float64", "rho": "float64",
                  "h": "float64", "seed": "int64", "plane": "string"},
    check_task=check_body_task)
