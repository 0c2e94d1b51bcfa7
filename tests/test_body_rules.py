"""The body's rules (dep, depcpp, frozen, hebbian, none), the compiled tick equal to their reference, continuous
joints, the servo's speed limit, the shared classifier and the push judged against its unpushed twin."""

import math
from pathlib import Path

import numpy as np
import pytest

from dep_arm.body import modes, simulate, twin
from dep_arm.body.controller import body_params, initial_angles
from dep_arm.body.model import body_arrays, pinocchio_model
from dep_arm.body.reference import reference_run
from dep_arm.body.result import BodyOptions, Push
from dep_arm.body.rules import RULES, initial_rule_state, rule_tick, short_circuit
from dep_arm.body.simulator import push_steps
from dep_arm.dep import dep_step, initial_state
from dep_arm.errors import ParameterError
from dep_arm.kinematics import Arm
from dep_arm.params import DepParams

WHEEL = Path(__file__).parent / "fixtures" / "wheel_2dof.urdf"
FLAT = np.zeros(2, dtype=bool)
DT = 0.02


@pytest.fixture(scope="module")
def wheel():
    return Arm.from_urdf(WHEEL)


def _state(history, C, h, y_prev):
    state = initial_rule_state(np.zeros(2), np.array(C), 0.0, timedist=len(history) - 2)
    return state._replace(history=np.array(history, dtype=float), h=np.array(h, dtype=float),
                          y_prev=np.array(y_prev, dtype=float))


def test_depcpp_normalises_each_motor_and_learns_its_bias_as_a_hand_computed_dep_cpp_step():
    # x_{t-1} = (0.1, -0.2), x_{t-2} = (0.05, -0.1); x_t = (0.3, -0.1): χ = (0.2, 0.1), v = (0.05, -0.1).
    state = _state([[0.1, -0.2], [0.05, -0.1], [0.0, 0.0]], [[0.01, 0.0], [0.0, 0.02]], [0.1, -0.2], [0.8, -0.9])
    params = DepParams(tau=10.0, kappa=2.0, rho=1e-12)
    new, y = rule_tick("depcpp", state, np.array([0.3, -0.1]), params, FLAT)
    # C + (χ vᵀ − C)/τ = [[0.01, -0.002], [0.0005, 0.017]]
    np.testing.assert_allclose(new.C, [[0.01, -0.002], [0.0005, 0.017]], rtol=0, atol=1e-15)
    # each row to κ/√2 = √2: row 0 / 0.0101980, row 1 / 0.0170074
    np.testing.assert_allclose(new.C_hat, [[1.386750, -0.277350], [0.041577, 1.413602]], rtol=0, atol=2e-6)
    np.testing.assert_allclose(np.sqrt((new.C_hat ** 2).sum(axis=1)), [math.sqrt(2)] * 2, rtol=1e-9)  # ρ: 1e-12 on 0.01
    # h − (clip(0.1 y_{t−1}, ±0.05) + 0.001 h): 0.1 − (0.05 + 0.0001), −0.2 − (−0.05 − 0.0002)
    np.testing.assert_allclose(new.h, [0.0499, -0.1498], rtol=0, atol=1e-15)
    # y = tanh(Ĉ x_t + h): tanh(0.443760 + 0.0499), tanh(-0.128887 - 0.1498)
    np.testing.assert_allclose(y, [math.tanh(0.49366), math.tanh(-0.278687)], rtol=0, atol=3e-6)
    # dep on the same state: one global norm (‖Ĉ‖_F = κ, the rows unequal) and h untouched
    dep, _ = rule_tick("dep", state, np.array([0.3, -0.1]), params, FLAT)
    assert math.sqrt((dep.C_hat ** 2).sum()) == pytest.approx(2.0, rel=1e-9)
    assert np.array_equal(dep.h, state.h) and np.array_equal(dep.C, new.C)


def test_depcpp_takes_its_velocity_product_at_the_time_distance_and_averages_its_sensors():
    state = _state([[0.1, 0.0], [0.05, 0.0], [0.02, 0.0], [0.0, 0.0]], np.zeros((2, 2)), [0.0, 0.0], [0.0, 0.0])
    params = DepParams(tau=1.0, kappa=1.0, rho=1e-12)
    new, _ = rule_tick("depcpp", state, np.array([0.3, 0.0]), params, FLAT, timedist=2)
    assert new.C[0, 0] == pytest.approx((0.3 - 0.1) * (0.05 - 0.02), abs=1e-15)  # χ = x_t − x_{t−1}, v at t−2
    smooth, _ = rule_tick("depcpp", state._replace(x_smooth=np.array([0.1, 0.0])), np.array([0.3, 0.0]), params,
                          FLAT, timedist=2, smoothing=4)
    assert smooth.history[0, 0] == pytest.approx(0.1 + (0.3 - 0.1) / 4, abs=1e-15)


def test_hebbian_learns_the_sensor_times_the_last_motor_and_frozen_and_none_learn_nothing():
    state = _state([[0.2, -0.4], [0.2, -0.4], [0.2, -0.4]], np.eye(2), [0.0, 0.0], [0.5, -0.25])
    params = DepParams(tau=4.0, kappa=2.0, rho=1e-12)
    hebb, _ = rule_tick("hebbian", state, np.array([0.4, 0.2]), params, FLAT)
    np.testing.assert_allclose(hebb.C, np.eye(2) + (np.outer([0.4, 0.2], [0.5, -0.25]) - np.eye(2)) / 4, atol=1e-15)
    frozen, y = rule_tick("frozen", state, np.array([0.4, 0.2]), params, FLAT)
    assert np.array_equal(frozen.C, np.eye(2))
    np.testing.assert_allclose(frozen.C_hat, math.sqrt(2) * np.eye(2), rtol=1e-12)
    np.testing.assert_allclose(y, np.tanh(math.sqrt(2) * np.array([0.4, 0.2])), atol=1e-15)
    none, y = rule_tick("none", state, np.array([0.4, 0.2]), params, FLAT)
    assert not none.C_hat.any() and not y.any()


def test_rule_dep_is_the_papers_dep_step_bit_for_bit(rng):
    params = DepParams(tau=10.0, kappa=2.0, rho=1e-12, h=0.05)
    xs = rng.uniform(-1, 1, size=(200, 2))
    mine = initial_rule_state(xs[0], np.zeros((2, 2)), params.h)
    paper = initial_state(xs[0], np.zeros((2, 2)))
    for x in xs:
        mine, y = rule_tick("dep", mine, x, params, FLAT)
        paper = dep_step(paper._replace(x_next=x), params)
        assert np.array_equal(mine.C, paper.C) and np.array_equal(y, paper.x_next)


@pytest.mark.parametrize("rule", RULES)
def test_the_compiled_tick_is_each_rules_reference_bit_for_bit(arm, rule):
    """Replaying the sensors a compiled run read through rules.rule_tick gives its C, Ĉ, h and motors to the
    last bit (sensor noise, so that every rule has something to learn from)."""
    options = BodyOptions(seconds=2.0, plane="xz", effort=30.0, sensor_noise=1e-3, rule=rule,
                          timedist=2 if rule == "depcpp" else 1, smoothing=3 if rule == "depcpp" else 1)
    result = simulate(arm, body_params(kappa=2.0, h=0.02), options)
    t = result.trajectory
    from dep_arm.body.rules import DEFAULT_C0, initial_c

    state = initial_rule_state(t.x[0], initial_c(DEFAULT_C0[rule], 2), 0.02, options.timedist)
    for i in range(t.x.shape[0]):
        state, y = rule_tick(rule, state, t.x[i], result.params, FLAT, options.timedist, options.smoothing)
        assert np.array_equal(state.C, t.C[i]) and np.array_equal(state.C_hat, t.C_hat[i]), i
        assert np.array_equal(y, t.y[i]) and np.array_equal(state.h, t.h[i]), i
    assert (rule == "depcpp") == bool(np.any(t.h != 0.02))  # only depcpp learns its bias


def test_a_continuous_joint_run_equals_the_python_pinocchio_loop_through_a_wrap(wheel):
    options = BodyOptions(seconds=1.0, rule="depcpp", pushes=(Push(0.1, 0, 25.0, 0.4),))
    params = body_params(kappa=2.0)
    result = simulate(wheel, params, options)
    assert np.max(np.abs(result.trajectory.q[:, 0])) > math.pi  # the wheel went through ±π
    body, model = body_arrays(wheel, options), pinocchio_model(wheel, options)
    q0 = initial_angles(wheel.joint_centre, wheel.joint_half_range, options.seed)
    pushes = [(a, b, p.joint, p.torque) for (a, b), p in zip(push_steps(options), options.pushes)]
    reference = reference_run(model, body, q0, params, wheel.joint_centre, wheel.joint_half_range, 50, 20, 1e-3,
                              pushes, (), wheel.ee_frame_id, rule="depcpp")
    for name in ("q", "qd", "x", "y", "C", "C_hat", "h", "torque", "kinetic"):
        np.testing.assert_allclose(getattr(result.trajectory, name), reference[name], rtol=0, atol=1e-9, err_msg=name)
    assert np.all((result.trajectory.x >= -1) & (result.trajectory.x < 1))  # the wheel's sensor wraps


def test_a_continuous_joint_turned_by_a_push_rotates_and_comes_to_rest_whole_turns_on(wheel):
    result = simulate(wheel, None, BodyOptions(seconds=12.0, rule="none", pushes=(Push(0.5, 0, 8.0, 1.5),)))
    q = result.trajectory.q
    assert modes.classify(q[25:100], DT) == "rotation" and modes.classify(q[-100:], DT) == "rest"
    turns = q[-1, 0] / (2 * math.pi)
    assert turns > 1.5 and abs(turns - round(turns)) < 1e-6  # at the servo's target, whole turns on
    o = result.pushes[0]  # back at rest like its twin, never on its trajectory (whole turns away)
    assert (o.outcome, o.twin_mode, o.mode_after, o.rejoin_s) == ("recovered", "rest", "rest", None)
    assert o.end_q_divergence == pytest.approx(2 * math.pi * round(turns), abs=1e-6)


def test_the_servo_never_drives_a_joint_faster_than_the_urdfs_velocity_limit(arm):
    """The servo's torque-speed line: a stiff servo ordered across the range tops out at <limit velocity>."""
    from dep_arm.body import kernel

    options = BodyOptions(gravity=False, effort=200.0, servo_hz=20.0)
    body = body_arrays(arm, options)
    assert body.velocity.tolist() == [2 * math.pi] * 2
    q, qd = np.array([-2.5, 0.0]), np.zeros(2)
    count = 1500
    q_out, qd_out, servo = np.zeros((count, 2)), np.zeros((count, 2)), np.zeros((count, 2))
    from dep_arm.body import dynamics

    kernel.hold(body, q, qd, np.array([2.5, 0.0]), np.zeros(2), np.zeros(0, np.int64), np.zeros(0), np.zeros(0),
                1e-3, count, dynamics.scratch(2), kernel.stages(2), q_out, qd_out, servo)
    assert np.max(np.abs(qd_out)) <= 2 * math.pi * 1.001 and abs(q_out[-1, 0] - 2.5) < 0.01
    unlimited = body._replace(velocity=np.full(2, np.inf))
    q, qd = np.array([-2.5, 0.0]), np.zeros(2)
    kernel.hold(unlimited, q, qd, np.array([2.5, 0.0]), np.zeros(2), np.zeros(0, np.int64), np.zeros(0), np.zeros(0),
                1e-3, count, dynamics.scratch(2), kernel.stages(2), q_out, qd_out, servo)
    assert np.max(np.abs(qd_out)) > 3 * math.pi  # without the limit the same servo goes much faster


def test_the_shared_classifier_names_rest_oscillation_and_the_rotation_of_a_continuous_joint():
    t = np.arange(500) * DT
    assert modes.classify(np.stack([0.01 * np.sin(3 * t), np.full_like(t, 0.4)], axis=1), DT) == "rest"
    period_two = np.stack([0.3 * (-1.0) ** np.arange(500), -0.2 * (-1.0) ** np.arange(500)], axis=1)
    assert modes.classify(period_two, DT) == "oscillation"  # short-circuit DEP's period 2, at the Nyquist rate
    turning = np.stack([2.0 * t + 0.3 * np.sin(2 * math.pi * 0.5 * t), 0.1 * np.sin(t)], axis=1)  # 20 rad, one way
    assert modes.classify(turning, DT) == "rotation"
    wrapped = (turning + math.pi) % (2 * math.pi) - math.pi  # the same motion read mod 2π is not a rotation
    assert modes.classify(wrapped, DT) != "rotation"
    # the short circuit's rotation attractor, read out as joint angles, moves each joint back and forth
    angle = 2 * math.pi * 0.9 * t
    readout = math.pi * 0.8 * np.stack([np.cos(angle), np.sin(angle)], axis=1)
    assert modes.classify(readout, DT) == "oscillation"


def _pushed(twin_q, start, perturbation):
    q = twin_q.copy()
    q[start:] += perturbation
    return q


def test_a_push_is_judged_against_its_twin_rejoined_back_in_its_mode_or_in_a_new_one():
    t = np.arange(1500) * DT  # 30 s
    twin_q = np.stack([0.8 * np.sin(2 * math.pi * 0.5 * t), 0.4 * np.cos(2 * math.pi * 0.5 * t)], axis=1)
    C = np.zeros((1500, 2, 2))
    push = Push(time=10.0, joint=0, torque=5.0, duration=0.1)
    start = 500  # the push ends at 505
    # a knock that decays with a 0.2 s time constant: within 0.02 rad of the twin after 0.2 ln(0.5/0.02) = 0.64 s
    decay = 0.5 * np.exp(-(t[start:] - t[start]) / 0.2)
    knocked = twin.judge_push(_pushed(twin_q, start, decay[:, None] * [1, 0]), C, twin_q, C, DT, push, None)
    assert knocked.outcome == "rejoined" and knocked.peak_q_divergence == pytest.approx(0.5)
    assert knocked.rejoin_s == pytest.approx(0.2 * math.log(0.5 / 0.02) - 0.1, abs=DT)
    assert knocked.twin_mode == knocked.mode_after == knocked.mode_before == "oscillation"
    # a lasting phase shift: never back on the trajectory, back in its mode at once
    shifted = twin_q.copy()
    shifted[start:] = np.stack([0.8 * np.sin(2 * math.pi * 0.5 * t[start:] + 1.0),
                                0.4 * np.cos(2 * math.pi * 0.5 * t[start:] + 1.0)], axis=1)
    phase = twin.judge_push(shifted, C, twin_q, C, DT, push, None)
    assert phase.outcome == "recovered" and phase.rejoin_s is None and phase.recovery_s == 0.0
    assert phase.end_q_divergence > 0.3
    # knocked to rest from 20 s on: the windows ending before 20 s agree, the later ones do not
    stopped = twin_q.copy()
    stopped[1000:] = 0.1
    gone = twin.judge_push(stopped, C, twin_q, C, DT, push, None)
    assert (gone.outcome, gone.mode_after, gone.twin_mode) == ("new mode", "rest", "oscillation")
    assert gone.recovery_s is None
    # a divergence in Ĉ alone is reported, not judged (a resting Ĉ is scale-free: twin.py)
    other_C = C.copy()
    other_C[start:, 0, 1] = 1.0
    judged = twin.judge_push(twin_q, other_C, twin_q, C, DT, push, None)
    assert judged.outcome == "rejoined" and judged.peak_c_divergence == judged.end_c_divergence == 1.0


def test_a_pushed_run_is_its_twin_bit_for_bit_until_the_push_and_the_verdict_is_never_undecided(arm):
    options = BodyOptions(seconds=8.0, plane="xz", effort=30.0, pushes=(Push(4.0, 0, 60.0, 0.1),))
    pushed = simulate(arm, body_params(kappa=2.0), options)
    unpushed = simulate(arm, body_params(kappa=2.0), BodyOptions(seconds=8.0, plane="xz", effort=30.0))
    assert np.array_equal(pushed.trajectory.q[:200], unpushed.trajectory.q[:200])
    assert not np.array_equal(pushed.trajectory.q[201:], unpushed.trajectory.q[201:])
    o = pushed.pushes[0]
    assert o.outcome in ("rejoined", "recovered", "new mode") and o.twin_mode == modes.classify(
        unpushed.trajectory.q[-int(o.window_s / DT):], DT)
    assert o.peak_q_divergence == pytest.approx(np.max(np.abs(pushed.trajectory.q[200:] - unpushed.trajectory.q[200:])))


def test_the_short_circuit_runs_the_same_rule_from_the_same_start_with_the_body_removed():
    params = DepParams(tau=10.0, kappa=2.0, rho=1e-12)
    still = short_circuit("dep", np.array([0.05, -0.03]), np.zeros((2, 2)), params, 50)
    # From C0 = 0 and zero velocities, x_1 = tanh(0) = 0 and no two velocities ever overlap: DEP never starts.
    assert not still["x"][1:].any() and not still["C_hat"].any()
    moving = short_circuit("frozen", np.array([0.3, -0.2]), np.eye(2), params, 50)
    assert np.array_equal(moving["x"][1:], moving["y"][:-1])  # x_t = y_{t−1}
    np.testing.assert_allclose(moving["y"][0], np.tanh(math.sqrt(2) * np.array([0.3, -0.2])), atol=1e-15)


@pytest.mark.parametrize("options, message", [
    (BodyOptions(rule="oja"), "rule = 'oja' is invalid: must be one of dep, depcpp, frozen, hebbian, none"),
    (BodyOptions(c0="random"), "c0 = 'random' is invalid"),
    (BodyOptions(timedist=11), "timedist = 11 is invalid"),
    (BodyOptions(mass_scale=0.0), "mass_scale = 0.0 is invalid"),
    (BodyOptions(pushes=(Push(2.0, 0, 1.0), Push(1.0, 0, 1.0))), "must be in time order"),
])
def test_bad_rule_options_are_refused_naming_the_option(arm, options, message):
    with pytest.raises(ParameterError, match=message.replace("(", r"\(").replace(")", r"\)")):
        simulate(arm, None, options)


def test_heavier_links_scale_the_servo_gains_and_keep_its_bandwidth(arm):
    from dep_arm.body.simulator import scale_masses

    body = body_arrays(arm, BodyOptions())
    heavy = scale_masses(body, 2.0)
    assert np.allclose(heavy.kp / heavy.mass[0], body.kp / body.mass[0]) and np.allclose(heavy.mass, 2 * body.mass)
