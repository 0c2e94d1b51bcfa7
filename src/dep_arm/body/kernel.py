"""The body's fast path: physics and classic DEP in one compiled loop, tested equal to :mod:`.reference`.

Per physics step of dt = 1/physics_hz the state (q, q̇) advances by classic RK4 on
q̈ = M⁻¹ (τ − b) (:mod:`.dynamics`) with τ = :func:`applied_torques` evaluated at every stage (the
servo is continuous; its target and the push torque are held over the step). RK4, not
semi-implicit Euler: the test on the pendulum measures RK4's energy drift over 10 s at 1 ms below
1e-9 relative, where semi-implicit Euler's energy oscillates by ~ω dt/2 (≈ 1e-3, ten times the
1e-4 allowed). Pushes are resolved to whole physics steps: push p acts on steps
k_start ≤ k < k_end (:func:`dep_arm.body.simulator.push_steps`).

Every control tick (physics_hz/control_hz steps) the controller reads the joint angles, runs one
tick of its rule (:func:`rule_tick`, :mod:`.rules`' reference operation for operation) and sets
the servo targets; the tick's row of the trajectory is written after that update, before the
tick's physics steps. A continuous joint's sensor is its angle wrapped into [−π, π) and its servo
error the short way round, so it can turn for ever; its trajectory angle q is not wrapped.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from dep_arm.body.dynamics import accelerations, ee_position, energies
from dep_arm.body.model import FRICTION_SPEED
from dep_arm.body.rules import BIAS_DECAY, BIAS_RATE, BIAS_STEP, RULES
from dep_arm.dep_kernel import activate, learn, normalise
from dep_arm.numerics.fastmath import fast_tanh
from dep_arm.numerics.jit import jit


TWO_PI = 2.0 * math.pi
#: The rules' codes (their index in :data:`dep_arm.body.rules.RULES`).
DEP, DEPCPP, FROZEN, HEBBIAN, NONE = (RULES.index(name) for name in ("dep", "depcpp", "frozen", "hebbian", "none"))


class Stages(NamedTuple):
    """RK4's work arrays for n joints (:func:`stages`)."""

    q: np.ndarray  # (n,) a stage's q
    qd: np.ndarray  # (n,) a stage's q̇
    kq: np.ndarray  # (4, n) the stages' q̇
    kv: np.ndarray  # (4, n) the stages' q̈
    tau: np.ndarray  # (n,) joint torques
    servo: np.ndarray  # (n,) servo torques
    acc: np.ndarray  # (n,) one stage's q̈


def stages(n: int) -> Stages:
    return Stages(np.zeros(n), np.zeros(n), np.zeros((4, n)), np.zeros((4, n)), np.zeros(n), np.zeros(n), np.zeros(n))


@jit(forceinline=True, cache=False)
def stop_torque(q, qd, stop, side, stiffness, damping):
    """A one-sided spring-damper at ``stop`` [rad]: side +1 blocks q > stop, −1 blocks q < stop.
    It pushes out of the stop and never pulls into it (the push is clamped at 0)."""
    depth = side * (q - stop)
    if depth <= 0.0:
        return 0.0
    push = stiffness * depth + damping * (side * qd)
    return -side * push if push > 0.0 else 0.0


@jit(forceinline=True, cache=False)
def wrap_unit(u):
    """u wrapped into [−1, 1) (:func:`dep_arm.body.rules.wrap_unit`)."""
    return u - 2.0 * math.floor((u + 1.0) / 2.0)


@jit(forceinline=True, cache=False)
def servo_error(body, i, target, q):
    """target − q [rad], the short way round (into [−π, π)) on a continuous joint."""
    e = target - q
    if body.continuous[i] > 0.5:
        e = e - TWO_PI * math.floor((e + math.pi) / TWO_PI)
    return e


@jit(forceinline=True, cache=False)
def applied_torques(body, q, qd, target, external, obstacle_joint, obstacle_angle, obstacle_side, servo, out):
    """Joint torques (n,) [N m] besides gravity into out, the servos' alone into servo
    (:mod:`.model`'s docstring has the terms). The motor's torque-speed line: at q̇ = ±v_max it can
    no longer drive the joint that way, only brake it (v_max = inf: q̇/v_max = 0, the plain clip)."""
    for i in range(q.shape[0]):
        u = body.kp[i] * servo_error(body, i, target[i], q[i]) - body.kd[i] * qd[i]
        ratio = qd[i] / body.velocity[i]
        hi = body.effort[i] * min(1.0, max(0.0, 1.0 - ratio))
        lo = -body.effort[i] * min(1.0, max(0.0, 1.0 + ratio))
        u = hi if u > hi else (lo if u < lo else u)
        servo[i] = u
        tau = u + external[i]
        tau -= body.damping[i] * qd[i]
        tau -= body.friction[i] * fast_tanh(qd[i] / FRICTION_SPEED)
        tau += stop_torque(q[i], qd[i], body.upper[i], 1.0, body.stop_k[i], body.stop_d[i])
        tau += stop_torque(q[i], qd[i], body.lower[i], -1.0, body.stop_k[i], body.stop_d[i])
        out[i] = tau
    for k in range(obstacle_joint.shape[0]):
        i = obstacle_joint[k]
        out[i] += stop_torque(q[i], qd[i], obstacle_angle[k], obstacle_side[k], body.stop_k[i], body.stop_d[i])


@jit(forceinline=True, cache=False)
def rk4_step(body, q, qd, target, external, obstacle_joint, obstacle_angle, obstacle_side, dt, s, w):
    """Advance (q, q̇) in place by one classic RK4 step of dt [s]."""
    n = q.shape[0]
    for stage in range(4):
        scale = 0.0 if stage == 0 else (dt if stage == 3 else 0.5 * dt)
        for i in range(n):
            w.q[i] = q[i] + scale * (0.0 if stage == 0 else w.kq[stage - 1, i])
            w.qd[i] = qd[i] + scale * (0.0 if stage == 0 else w.kv[stage - 1, i])
            w.kq[stage, i] = w.qd[i]
        applied_torques(body, w.q, w.qd, target, external, obstacle_joint, obstacle_angle, obstacle_side, w.servo,
                        w.tau)
        accelerations(body, w.q, w.qd, w.tau, s, w.acc)
        for i in range(n):
            w.kv[stage, i] = w.acc[i]
    sixth = dt / 6.0
    for i in range(n):
        q[i] += sixth * (((w.kq[0, i] + 2.0 * w.kq[1, i]) + 2.0 * w.kq[2, i]) + w.kq[3, i])
        qd[i] += sixth * (((w.kv[0, i] + 2.0 * w.kv[1, i]) + 2.0 * w.kv[2, i]) + w.kv[3, i])


@jit
def hold(body, q, qd, target, external, obstacle_joint, obstacle_angle, obstacle_side, dt, steps, s, w,
         q_out, qd_out, servo_out):
    """``steps`` RK4 steps with the servo target and external torque held; row k of the outputs is
    the state after step k and the servo torque during it (at its start)."""
    for k in range(steps):
        applied_torques(body, q, qd, target, external, obstacle_joint, obstacle_angle, obstacle_side, w.servo, w.tau)
        for i in range(q.shape[0]):
            servo_out[k, i] = w.servo[i]
        rk4_step(body, q, qd, target, external, obstacle_joint, obstacle_angle, obstacle_side, dt, s, w)
        for i in range(q.shape[0]):
            q_out[k, i] = q[i]
            qd_out[k, i] = qd[i]


@jit(forceinline=True, cache=False)
def _velocity(a, b, continuous):
    d = a - b
    return wrap_unit(d) if continuous > 0.5 else d


@jit(forceinline=True, cache=False)
def rule_tick(rule, tau, kappa, rho, timedist, smoothing, continuous, history, x_smooth, y_prev, h, C, C_hat,
              x, chi, v):
    """:func:`dep_arm.body.rules.rule_tick`, operation for operation, in place: the motors into y_prev.
    Eqs 6-8 are the search kernels' (:mod:`dep_arm.dep_kernel`); dep.cpp's per-row Ĉ is its own."""
    n = x.shape[0]
    for i in range(n):
        if rule == DEPCPP and smoothing > 1.0:
            if continuous[i] > 0.5:
                x_smooth[i] = wrap_unit(x_smooth[i] + _velocity(x[i], x_smooth[i], 1.0) / smoothing)
            else:
                x_smooth[i] = x_smooth[i] + (x[i] - x_smooth[i]) / smoothing
        else:
            x_smooth[i] = x[i]
        for k in range(history.shape[0] - 1, 0, -1):
            history[k, i] = history[k - 1, i]
        history[0, i] = x_smooth[i]
    if rule == DEP or rule == DEPCPP:
        d = 1 if rule == DEP else timedist
        for i in range(n):
            chi[i] = _velocity(history[0, i], history[1, i], continuous[i])
            v[i] = _velocity(history[d, i], history[d + 1, i], continuous[i])
        learn(C, chi, v, tau)
    elif rule == HEBBIAN:
        learn(C, x_smooth, y_prev, tau)
    if rule == DEPCPP:
        row_kappa = kappa / math.sqrt(n)
        for i in range(n):
            total = 0.0
            for j in range(n):
                total += C[i, j] * C[i, j]
            norm = math.sqrt(total) + rho
            for j in range(n):
                C_hat[i, j] = (row_kappa * C[i, j]) / norm
    elif rule == NONE:
        for i in range(n):
            for j in range(n):
                C_hat[i, j] = 0.0
    else:
        normalise(C, C_hat, kappa, rho)
    if rule == DEPCPP:
        for i in range(n):
            step = BIAS_RATE * y_prev[i]
            step = BIAS_STEP if step > BIAS_STEP else (-BIAS_STEP if step < -BIAS_STEP else step)
            h[i] = h[i] - (step + BIAS_DECAY * h[i])
    activate(C_hat, x_smooth, h, y_prev)


@jit
def run(body, q, rule, tau, kappa, rho, timedist, smoothing, history, x_smooth, y, h, C, centre, half, reach,
        noise, dt, steps_per_tick, push_start, push_end, push_joint, push_torque, obstacle_joint, obstacle_angle,
        obstacle_side, s, w, out_q, out_qd, out_target, out_torque, out_external, out_x, out_y, out_C, out_C_hat,
        out_h, out_kinetic, out_potential, out_ee):
    """The whole run from joint angles q (n,) at rest and the rule's initial state (history (d + 2, n),
    x_smooth, y (the last motors), h (n,), C (n, n): :func:`dep_arm.body.rules.initial_rule_state`, all
    advanced in place); one row of the outputs per control tick, whose sensors read the angles plus
    noise[tick] (ticks, n). Returns 0, or the 1-based tick after which the state stopped being finite."""
    n = q.shape[0]
    qd = np.zeros(n)
    x_new, chi, v, C_hat = np.empty(n), np.empty(n), np.empty(n), np.zeros((n, n))
    target, external = np.zeros(n), np.zeros(n)
    step = 0
    for tick in range(out_q.shape[0]):
        for i in range(n):
            x_new[i] = (q[i] - centre[i]) / half[i] + noise[tick, i]
            if body.continuous[i] > 0.5:
                x_new[i] = wrap_unit(x_new[i])
        rule_tick(rule, tau, kappa, rho, timedist, smoothing, body.continuous, history, x_smooth, y, h, C, C_hat,
                  x_new, chi, v)
        for i in range(n):
            target[i] = centre[i] + reach[i] * y[i]
        for k in range(steps_per_tick):
            for i in range(n):
                external[i] = 0.0
            for p in range(push_start.shape[0]):
                if push_start[p] <= step < push_end[p]:
                    external[push_joint[p]] += push_torque[p]
            if k == 0:  # the tick's row: the state it read, what it commanded, what acts now
                applied_torques(body, q, qd, target, external, obstacle_joint, obstacle_angle, obstacle_side,
                                w.servo, w.tau)
                for i in range(n):
                    out_q[tick, i], out_qd[tick, i], out_target[tick, i] = q[i], qd[i], target[i]
                    out_torque[tick, i], out_external[tick, i] = w.servo[i], external[i]
                    out_x[tick, i], out_y[tick, i], out_h[tick, i] = x_new[i], y[i], h[i]
                    for j in range(n):
                        out_C[tick, i, j] = C[i, j]
                        out_C_hat[tick, i, j] = C_hat[i, j]
                out_kinetic[tick], out_potential[tick] = energies(body, q, qd, s)
                ee_position(body, s, out_ee, tick)
            rk4_step(body, q, qd, target, external, obstacle_joint, obstacle_angle, obstacle_side, dt, s, w)
            step += 1
        for i in range(n):
            if not (math.isfinite(q[i]) and math.isfinite(qd[i])):
                return tick + 1
    return 0
