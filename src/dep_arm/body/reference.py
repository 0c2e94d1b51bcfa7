"""The readable reference of a body run: one Python iteration per physics step over Pinocchio calls.

The same model as the kernel (:mod:`.model`'s torques, :mod:`.kernel`'s RK4 and tick order,
:mod:`.controller`'s DEP through :func:`dep_arm.dep.dep_step`), with ``pin.aba`` for the
dynamics, ``pin.computeKineticEnergy``/``computePotentialEnergy`` and ``framesForwardKinematics``
for what is recorded. It is the oracle the compiled run is tested against and the baseline of
``bench/bench_body.py``; ~100× slower than the kernel, so for short runs.
"""

from __future__ import annotations

import math

import numpy as np

from dep_arm.body.controller import sensor_reading, targets
from dep_arm.body.model import FRICTION_SPEED, BodyArrays
from dep_arm.body.rules import initial_c, initial_rule_state, rule_tick
from dep_arm.numerics.scalar_math import tanh
from dep_arm.params import DepParams


def stop_torque(q: float, qd: float, stop: float, side: float, stiffness: float, damping: float) -> float:
    """A one-sided spring-damper at ``stop`` [rad] (side +1 blocks q > stop); pushes, never pulls."""
    depth = side * (q - stop)
    if depth <= 0.0:
        return 0.0
    push = stiffness * depth + damping * (side * qd)
    return -side * push if push > 0.0 else 0.0


def torques(body: BodyArrays, q, qd, target, external, obstacles=()) -> tuple[np.ndarray, np.ndarray]:
    """(all joint torques besides gravity, the servos' alone), each (n,) [N m]; obstacles as
    (joint, angle [rad], side ±1) triples."""
    n = len(q)
    servo, total = np.zeros(n), np.zeros(n)
    for i in range(n):
        error = target[i] - q[i]
        if body.continuous[i]:
            error = error - 2 * math.pi * math.floor((error + math.pi) / (2 * math.pi))
        speed = qd[i] / body.velocity[i]  # the motor's torque-speed line (model docstring)
        high = body.effort[i] * min(1.0, max(0.0, 1.0 - speed))
        low = -body.effort[i] * min(1.0, max(0.0, 1.0 + speed))
        servo[i] = min(max(body.kp[i] * error - body.kd[i] * qd[i], low), high)
        total[i] = (servo[i] + external[i] - body.damping[i] * qd[i]
                    - body.friction[i] * tanh(qd[i] / FRICTION_SPEED)
                    + stop_torque(q[i], qd[i], body.upper[i], 1.0, body.stop_k[i], body.stop_d[i])
                    + stop_torque(q[i], qd[i], body.lower[i], -1.0, body.stop_k[i], body.stop_d[i]))
    for joint, angle, side in obstacles:
        total[joint] += stop_torque(q[joint], qd[joint], angle, side, body.stop_k[joint], body.stop_d[joint])
    return total, servo


def rk4_step(model, data, body: BodyArrays, q, qd, target, external, dt: float, obstacles=()):
    """(q, q̇) after one classic RK4 step of dt [s], q̈ from ``pin.aba``."""
    import pinocchio as pin

    def derivative(q_stage, qd_stage):
        tau, _ = torques(body, q_stage, qd_stage, target, external, obstacles)
        return qd_stage, pin.aba(model, data, q_pin(model, q_stage), qd_stage, tau)

    k1q, k1v = derivative(q, qd)
    k2q, k2v = derivative(q + 0.5 * dt * k1q, qd + 0.5 * dt * k1v)
    k3q, k3v = derivative(q + 0.5 * dt * k2q, qd + 0.5 * dt * k2v)
    k4q, k4v = derivative(q + dt * k3q, qd + dt * k3v)
    return (q + dt / 6 * (k1q + 2 * k2q + 2 * k3q + k4q), qd + dt / 6 * (k1v + 2 * k2v + 2 * k3v + k4v))


def reference_run(model, body: BodyArrays, q0, params: DepParams, centre, half_range, ticks: int,
                  steps_per_tick: int, dt: float, push_steps=(), obstacles=(), ee_frame_id: int | None = None,
                  noise=None, rule: str = "dep", c0: str = "zero", timedist: int = 1, smoothing: int = 1) -> dict:
    """The run of :func:`dep_arm.body.kernel.run` in Python: arrays keyed as BodyTrajectory's fields
    (ee in the base frame, no time). ``model``: the Pinocchio model with the body's gravity;
    push_steps: (k_start, k_end, joint, torque) per push; noise (ticks, n): added to the sensors;
    rule, c0, timedist, smoothing: :mod:`dep_arm.body.rules`'."""
    import pinocchio as pin

    data = model.createData()
    n = len(q0)
    q, qd = np.array(q0, dtype=float), np.zeros(n)
    noise = np.zeros((ticks, n)) if noise is None else noise
    continuous = np.asarray(body.continuous) > 0.5
    state = initial_rule_state(sensor_reading(q, centre, half_range, noise[0], continuous), initial_c(c0, n),
                               params.h, timedist)
    rows: dict[str, list] = {k: [] for k in ("q", "qd", "target", "torque", "external", "x", "y", "C", "C_hat",
                                             "h", "kinetic", "potential", "ee")}
    step = 0
    for tick in range(ticks):
        x = sensor_reading(q, centre, half_range, noise[tick], continuous)
        state, y = rule_tick(rule, state, x, params, continuous, timedist, smoothing)
        target = targets(y, centre, half_range)
        for k in range(steps_per_tick):
            external = np.zeros(n)
            for start, end, joint, torque in push_steps:
                if start <= step < end:
                    external[joint] += torque
            if k == 0:
                _, servo = torques(body, q, qd, target, external, obstacles)
                pin.computeKineticEnergy(model, data, q_pin(model, q), qd)
                pin.computePotentialEnergy(model, data, q_pin(model, q))
                pin.framesForwardKinematics(model, data, q_pin(model, q))
                ee = data.oMf[ee_frame_id].translation.copy() if ee_frame_id is not None else np.zeros(3)
                for key, value in (("q", q), ("qd", qd), ("target", target), ("torque", servo),
                                   ("external", external), ("x", x), ("y", y), ("C", state.C),
                                   ("C_hat", state.C_hat), ("h", state.h), ("kinetic", data.kinetic_energy),
                                   ("potential", data.potential_energy), ("ee", ee)):
                    rows[key].append(np.copy(value))
            q, qd = rk4_step(model, data, body, q, qd, target, external, dt, obstacles)
            step += 1
    return {key: np.array(values) for key, values in rows.items()}


def q_pin(model, q: np.ndarray) -> np.ndarray:
    """Pinocchio's configuration (nq,) of joint angles q (nv,) [rad]: (cos, sin) for a continuous joint."""
    if model.nq == model.nv:
        return q
    out = np.zeros(model.nq)
    for j in range(1, model.njoints):
        joint = model.joints[j]
        angle = q[joint.idx_v]
        if joint.nq == 2:
            out[joint.idx_q], out[joint.idx_q + 1] = math.cos(angle), math.sin(angle)
        else:
            out[joint.idx_q] = angle
    return out
