"""The simulated body: dynamics equal to Pinocchio's, the integrator, the servo, DEP in the loop, the modes."""

import math

import numpy as np
import pinocchio as pin
import pytest

from dep_arm.body import dynamics, kernel, modes, simulate
from dep_arm.body.controller import body_params, initial_angles, sensor_noise
from dep_arm.body.model import body_arrays, pinocchio_model
from dep_arm.body.reference import reference_run
from dep_arm.body.result import MODES, OUTCOMES, BodyOptions, Obstacle, Push
from dep_arm.body.simulator import push_steps
from dep_arm.errors import ParameterError, SimulationError
from dep_arm.kinematics import Arm
from dep_arm.params import DepParams

PLANAR_3DOF = "urdf/planar_3dof/planar_3dof.urdf"
#: Strong enough servos to hold the paper's arm out horizontally in the x–z plane (needs 11.5 N m at
#: the shoulder; its URDF's effort of 10 N m is a placeholder, kinematics.generate.EFFORT).
HOLDING_EFFORT = 30.0

LINK = """<link name="{name}"><inertial><origin xyz="{com}" rpy="{rpy}"/><mass value="{mass}"/>
<inertia ixx="{ixx}" ixy="{ixy}" ixz="{ixz}" iyy="{iyy}" iyz="{iyz}" izz="{izz}"/></inertial></link>"""
JOINT = """<joint name="{name}" type="{kind}"><parent link="{parent}"/><child link="{child}"/>
<origin xyz="{xyz}" rpy="{rpy}"/><axis xyz="{axis}"/>
<limit lower="-3.14159" upper="3.14159" effort="{effort}" velocity="10"/>{extra}</joint>"""


def _urdf(tmp_path, name, links, joints):
    text = f'<?xml version="1.0"?><robot name="{name}"><link name="base"/>' + "".join(links) + "".join(joints)
    path = tmp_path / f"{name}.urdf"
    path.write_text(text + "</robot>")
    return path


def _link(name, mass=1.0, com="0 0 0", rpy="0 0 0", ixx=0.01, ixy=0.0, ixz=0.0, iyy=0.01, iyz=0.0, izz=0.01):
    return LINK.format(**locals())


def _joint(name, parent, child, xyz="0 0 0", rpy="0 0 0", axis="0 0 1", kind="revolute", effort=10, extra=""):
    return JOINT.format(**locals())


@pytest.fixture(scope="module")
def pendulum(tmp_path_factory):
    """One 0.5 m bar about z: m = 2 kg, centre of mass d = 0.3 m from the pivot, I_com,zz = 0.02 kg m²."""
    path = _urdf(tmp_path_factory.mktemp("pendulum"), "pendulum", [_link("bar", 2.0, "0.3 0 0", izz=0.02)],
                 [_joint("pivot", "base", "bar")])
    return Arm.from_urdf(path)


@pytest.fixture(scope="module")
def tilted(tmp_path_factory):
    """A 3-D chain: non-parallel axes, offsets, turned placements, off-diagonal and offset inertias."""
    links = [_link("a", 1.3, "0.1 0.05 -0.02", "0.1 0.2 0.3", 0.02, 0.003, -0.002, 0.03, 0.001, 0.025),
             _link("b", 0.8, "0.2 -0.03 0.04", "0.3 -0.1 0.2", 0.01, -0.001, 0.002, 0.015, -0.0015, 0.012),
             _link("c", 0.5, "0.05 0.05 0.1", "-0.2 0.4 0.1", 0.004, 0.0005, 0.0003, 0.005, 0.0002, 0.006)]
    joints = [_joint("j1", "base", "a", "0.1 0 0.2", "0.2 0 0.1", "0 0.6 0.8"),
              _joint("j2", "a", "b", "0.3 0.1 0", "0 0.5 -0.3", "1 0 0"),
              _joint("j3", "b", "c", "0.25 -0.05 0.1", "0.4 0.1 0", "0.48 0.6 0.64")]
    return Arm.from_urdf(_urdf(tmp_path_factory.mktemp("tilted"), "tilted", links, joints))


def _arms(arm, tilted):
    return [arm, Arm.from_urdf(PLANAR_3DOF), tilted]


@pytest.mark.parametrize("plane", ["xy", "xz"])
def test_forward_dynamics_equals_pinocchio_aba_and_inverts_rnea(arm, tilted, plane, rng):
    for a in _arms(arm, tilted):
        options = BodyOptions(plane=plane)
        body, model = body_arrays(a, options), pinocchio_model(a, options)
        data, n = model.createData(), a.n_joints
        s, qdd = dynamics.scratch(n), np.zeros(n)
        for _ in range(20):
            q, qd, tau = rng.uniform(-3, 3, n), rng.normal(0, 3, n), rng.normal(0, 5, n)
            dynamics.forward_dynamics(body, q, qd, tau, s, qdd)
            expected = pin.aba(model, data, q, qd, tau)
            assert np.all(np.abs(qdd - expected) <= 1e-10 * np.maximum(1.0, np.abs(expected)))
            # q̈ → τ → q̈: Pinocchio's inverse dynamics of our q̈ gives back the torque
            assert np.all(np.abs(pin.rnea(model, data, q, qd, qdd) - tau) <= 1e-10 * max(1.0, np.abs(tau).max()))
            kinetic, potential = dynamics.energies(body, q, qd, s)
            assert kinetic == pytest.approx(pin.computeKineticEnergy(model, data, q, qd), rel=1e-12, abs=1e-12)
            assert potential == pytest.approx(pin.computePotentialEnergy(model, data, q), rel=1e-12, abs=1e-12)


def test_gravity_torque_of_the_xz_arm_matches_a_hand_computation(arm):
    body = body_arrays(arm, BodyOptions(plane="xz"))
    s = dynamics.scratch(2)
    # URDF: link1 1.08 kg at 0.25 m; link2 1.08 kg at 0.25 m plus the ee sphere 0.0905 kg at 0.5 m, merged.
    m1, c1, l1 = 1.08, 0.25, 0.5
    m2, moment2 = 1.08 + 0.0905, 1.08 * 0.25 + 0.0905 * 0.5  # [kg], [kg m]
    for q1, q2 in [(0.0, 0.0), (0.4, -1.1), (-2.0, 2.5)]:
        dynamics.bias_torques(body, np.array([q1, q2]), np.zeros(2), s)
        # The torque that holds the arm still: g times the horizontal lever of the mass beyond each joint.
        hold2 = 9.81 * moment2 * math.cos(q1 + q2)
        hold1 = 9.81 * (m1 * c1 * math.cos(q1) + m2 * l1 * math.cos(q1) + moment2 * math.cos(q1 + q2))
        np.testing.assert_allclose(s.b, [hold1, hold2], rtol=1e-12, atol=1e-12)


def _passive(a, options):
    body = body_arrays(a, options)
    return body._replace(kp=np.zeros_like(body.kp), kd=np.zeros_like(body.kd))


def _hold(body, q0, qd0, target, dt, steps):
    n = q0.shape[0]
    q, qd = q0.astype(float).copy(), qd0.astype(float).copy()
    out = np.zeros((steps, n)), np.zeros((steps, n)), np.zeros((steps, n))
    none_i, none_f = np.zeros(0, dtype=np.int64), np.zeros(0)
    kernel.hold(body, q, qd, np.asarray(target, float), np.zeros(n), none_i, none_f, none_f, dt, steps,
                dynamics.scratch(n), kernel.stages(n), *out)
    return out


def _period(signal, dt):
    """Mean period [s] from upward zero crossings, linearly interpolated."""
    i = np.flatnonzero((signal[:-1] < 0) & (signal[1:] >= 0))
    times = (i + signal[i] / (signal[i] - signal[i + 1])) * dt
    return float(np.mean(np.diff(times)))


def test_a_pendulum_swings_with_its_small_angle_period(pendulum):
    body = _passive(pendulum, BodyOptions(plane="xz"))  # gravity along the base's −y: hangs at −π/2
    dt, hanging = 1e-3, -math.pi / 2
    q, _, _ = _hold(body, np.array([hanging + 0.01]), np.zeros(1), [0.0], dt, 10_000)
    m, d, izz = 2.0, 0.3, 0.02
    expected = 2 * math.pi * math.sqrt((izz + m * d * d) / (m * 9.81 * d))
    assert abs(_period(q[:, 0] - hanging, dt) / expected - 1) < 1e-3


def _energy_drift(body, q, qd, dt):
    s = dynamics.scratch(q.shape[1])
    energy = np.array([sum(dynamics.energies(body, a, b, s)) for a, b in zip(q, qd)])
    scale = float(np.sum(body.mass * np.sqrt(np.sum(body.com**2, axis=1)))) * 9.81  # m g d [J]
    return float(np.max(np.abs(energy - energy[0]))) / scale


def test_rk4_conserves_energy_where_semi_implicit_euler_does_not(pendulum, arm):
    """The integrator's choice: over 10 s at 1 ms, RK4 drifts far below 1e-4 of m g d; semi-implicit
    (symplectic) Euler's energy oscillates by more than 1e-4 at the same step."""
    dt, steps = 1e-3, 10_000
    for a, q0 in ((pendulum, [-0.3]), (arm, [-0.9, 0.8])):  # the paper's arm: a chaotic double pendulum
        body = _passive(a, BodyOptions(plane="xz"))
        q, qd, _ = _hold(body, np.array(q0), np.zeros(len(q0)), np.zeros(len(q0)), dt, steps)
        assert np.all(np.abs(q) < 3.0)  # never on a stop, whose damper would take energy out
        assert _energy_drift(body, q, qd, dt) < 1e-6
    body = _passive(pendulum, BodyOptions(plane="xz"))
    s, qdd = dynamics.scratch(1), np.zeros(1)
    q, qd, rows = np.array([-0.3]), np.zeros(1), []
    for _ in range(steps):
        dynamics.forward_dynamics(body, q, qd, np.zeros(1), s, qdd)
        qd = qd + dt * qdd
        q = q + dt * qd
        rows.append((q.copy(), qd.copy()))
    assert _energy_drift(body, np.array([r[0] for r in rows]), np.array([r[1] for r in rows]), dt) > 1e-4


def test_a_servo_step_settles_in_its_stated_time_and_never_exceeds_the_torque_limit(pendulum):
    options = BodyOptions(plane="xy", servo_hz=5.0)  # gravity along the axis: no torque
    body = body_arrays(pendulum, options)
    dt, settle = 1e-3, 5.83 / (2 * math.pi * options.servo_hz)  # critically damped, to 2 %
    q, _, servo = _hold(body, np.zeros(1), np.zeros(1), [0.05], dt, 1000)
    after = int(math.ceil(settle / dt))
    assert np.all(np.abs(q[after:, 0] - 0.05) <= 0.02 * 0.05)
    assert np.max(np.abs(q[: after - 20, 0] - 0.05)) > 0.02 * 0.05  # and not much earlier: the stated time is tight
    q, _, servo = _hold(body, np.zeros(1), np.zeros(1), [2.5], dt, 3000)  # a large step saturates
    assert np.max(np.abs(servo)) == pytest.approx(10.0) and np.all(np.abs(servo) <= 10.0)
    assert abs(q[-1, 0] - 2.5) < 1e-3


def test_the_compiled_run_equals_the_python_pinocchio_loop(arm):
    options = BodyOptions(seconds=1.5, plane="xz", effort=HOLDING_EFFORT, pushes=(Push(0.4, 1, -4.0, 0.1),),
                          obstacles=(Obstacle(0, -0.05, "below"),), sensor_noise=1e-3)
    params = body_params(kappa=2.0)
    result = simulate(arm, params, options)
    assert np.min(result.trajectory.q[:, 0]) < -0.05  # the obstacle was hit
    body, model = body_arrays(arm, options), pinocchio_model(arm, options)
    q0 = initial_angles(arm.joint_centre, arm.joint_half_range, options.seed)
    pushes = [(a, b, p.joint, p.torque) for (a, b), p in zip(push_steps(options), options.pushes)]
    reference = reference_run(model, body, q0, params, arm.joint_centre, arm.joint_half_range, 75, 20, 1e-3,
                              pushes, [(0, -0.05, -1.0)], arm.ee_frame_id, sensor_noise(1e-3, 75, 2, options.seed))
    trajectory = result.trajectory
    # rtol 1e-8: the servo's torque-speed line (a kink where it saturates) and the obstacle's contact grow
    # the last-bit difference between pin.aba and the kernel's CRBA to ~2e-9 relative within 1.5 s.
    for name in ("q", "qd", "target", "torque", "external", "x", "y", "C", "kinetic", "potential"):
        np.testing.assert_allclose(getattr(trajectory, name), reference[name], rtol=1e-8, atol=1e-9, err_msg=name)
    np.testing.assert_allclose(trajectory.ee, reference["ee"] @ np.array([[1, 0, 0], [0, 0, -1], [0, 1, 0]]).T,
                               atol=1e-9)
    assert np.any(trajectory.external[:, 1] == -4.0) and np.all(trajectory.external[:, 0] == 0.0)


@pytest.mark.parametrize("seed", [0, 1])
def test_dep_in_the_loop_keeps_the_xz_arm_moving_at_kappa_2_and_lets_it_rest_at_small_kappa(arm, seed):
    options = BodyOptions(seconds=20.0, plane="xz", effort=HOLDING_EFFORT, seed=seed)
    moving = simulate(arm, body_params(kappa=2.0), options)
    assert max(j.amplitude for j in moving.joints) > 0.1  # [rad] over the last 10 s
    assert moving.mode != "rest"
    resting = simulate(arm, body_params(kappa=0.1), options)
    assert max(j.amplitude for j in resting.joints) < modes.REST_AMPLITUDE and resting.mode == "rest"


def test_a_result_is_finite_and_complete(arm):
    result = simulate(arm, body_params(kappa=2.0),
                      BodyOptions(seconds=12.0, plane="xz", effort=HOLDING_EFFORT, pushes=(Push(6.0, 1, 3.0),)))
    t = result.trajectory
    assert t.q.shape == (600, 2) and t.C.shape == (600, 2, 2) and t.ee.shape == (600, 3)
    assert all(np.all(np.isfinite(getattr(t, f))) for f in ("q", "qd", "C", "C_hat", "kinetic", "ee"))
    assert result.mode in MODES and result.sim_seconds == 12.0 and result.realtime_factor > 0
    assert len(result.pushes) == 1 and result.pushes[0].outcome in OUTCOMES
    assert result.energy_end == pytest.approx(t.kinetic[-1] + t.potential[-1])
    # every ee is at the tip of the arm in the world's x–z plane
    assert np.all(np.abs(t.ee[:, 1]) < 1e-12)


def test_an_absurd_push_raises_instead_of_returning_nan(arm):
    options = BodyOptions(seconds=1.0, pushes=(Push(0.1, 0, 1e6, 1.0),))
    with pytest.raises(SimulationError, match="blew up .* t = 0.12 s"):
        simulate(arm, body_params(), options)


@pytest.mark.parametrize("options, message", [
    (BodyOptions(physics_hz=1000.0, control_hz=300.0), "whole multiple"),
    (BodyOptions(physics_hz=100.0, control_hz=50.0), "--physics-hz ≥"),
    (BodyOptions(seconds=0.0), "seconds"),
    (BodyOptions(pushes=(Push(40.0, 0, 1.0),)), "push time"),
    (BodyOptions(pushes=(Push(1.0, 2, 1.0),)), "push joint"),
    (BodyOptions(pushes=(Push(1.0, 0, math.nan),)), "push torque"),
    (BodyOptions(obstacles=(Obstacle(0, 4.0),)), "obstacle angle"),
    (BodyOptions(plane="yz"), "plane"),
])
def test_bad_options_are_refused_before_simulating(arm, options, message):
    with pytest.raises(ParameterError, match=message):
        simulate(arm, DepParams(), options)


def test_the_short_circuit_reset_variant_is_refused(arm):
    with pytest.raises(ParameterError, match="c_reset"):
        simulate(arm, DepParams(c_reset=True), BodyOptions(seconds=1.0))


DT = 0.02


def test_the_classifier_names_rest_oscillation_rotation_and_irregular(rng):
    t = np.arange(500) * DT
    sine = np.stack([0.5 * np.sin(2 * math.pi * 0.7 * t), 0.3 * np.cos(2 * math.pi * 0.7 * t)], axis=1)
    assert modes.classify(sine, DT) == "oscillation"
    assert modes.frequencies(sine, DT) == pytest.approx([0.7, 0.7], rel=0.01)
    assert modes.classify(0.005 * rng.normal(size=(500, 2)), DT) == "rest"
    assert modes.classify(0.5 * rng.normal(size=(500, 2)), DT) == "irregular"
    ramp = np.stack([1.5 * t + 0.05 * np.sin(t), np.zeros_like(t)], axis=1)  # 15 rad in 10 s, one way
    assert modes.classify(ramp, DT) == "rotation"
    growing = sine * np.linspace(0.2, 1.0, 500)[:, None]
    assert modes.classify(growing, DT) == "irregular"  # a dominant frequency, an unsteady amplitude


def test_the_compiled_run_of_a_3d_chain_equals_the_python_pinocchio_loop(tilted):
    options = BodyOptions(seconds=0.6, effort=5.0, pushes=(Push(0.2, 2, 1.0, 0.05),))
    params = body_params(kappa=2.0)
    result = simulate(tilted, params, options)
    body, model = body_arrays(tilted, options), pinocchio_model(tilted, options)
    q0 = initial_angles(tilted.joint_centre, tilted.joint_half_range, options.seed)
    pushes = [(a, b, p.joint, p.torque) for (a, b), p in zip(push_steps(options), options.pushes)]
    reference = reference_run(model, body, q0, params, tilted.joint_centre, tilted.joint_half_range, 30, 20, 1e-3,
                              pushes, (), tilted.ee_frame_id)
    for name in ("q", "qd", "torque", "y", "C", "kinetic", "potential", "ee"):
        np.testing.assert_allclose(getattr(result.trajectory, name), reference[name], rtol=0, atol=1e-9, err_msg=name)


def test_after_chaos_the_compiled_run_and_the_python_loop_agree_on_the_mode(arm):
    """DEP in the loop is chaotic: rounding differences (Pinocchio's ABA vs the kernel's CRBA) grow to
    O(1) within seconds, so beyond ~2 s only what the motion is, not where it is, can agree."""
    for kappa, expected in ((2.0, None), (0.1, "rest")):
        options = BodyOptions(seconds=12.0, plane="xz", effort=HOLDING_EFFORT)
        params = body_params(kappa=kappa)
        result = simulate(arm, params, options)
        body, model = body_arrays(arm, options), pinocchio_model(arm, options)
        q0 = initial_angles(arm.joint_centre, arm.joint_half_range, options.seed)
        reference = reference_run(model, body, q0, params, arm.joint_centre, arm.joint_half_range, 600, 20, 1e-3)
        _, mode = modes.summarise(reference["q"], 0.02, arm.joint_names)
        assert mode == result.mode and (expected is None or mode == expected)
        if expected is None:
            assert result.mode != "rest"


def test_a_pushed_arm_at_rest_comes_back_to_rest(arm):
    options = BodyOptions(seconds=20.0, plane="xz", effort=HOLDING_EFFORT, pushes=(Push(10.0, 1, 8.0, 0.1),))
    result = simulate(arm, body_params(kappa=0.1), options)
    knocked = np.max(np.abs(result.trajectory.q[500:600, 1] - result.trajectory.q[490, 1]))
    assert knocked > 2 * modes.REST_AMPLITUDE
    outcome = result.pushes[0]  # back on its unpushed twin's trajectory, which rests throughout
    assert outcome.mode_before == outcome.mode_after == outcome.twin_mode == "rest"
    assert outcome.outcome == "rejoined" and 0 < outcome.rejoin_s < 2.0
    assert outcome.peak_q_divergence > 2 * modes.REST_AMPLITUDE


def test_the_kernels_dep_is_the_reference_rule_bit_for_bit(arm):
    """Replaying the sensors the compiled run read through controller.control_tick (dep.dep_step)
    gives its C and motors to the last bit: the body's DEP is the paper's rule, not a copy of it."""
    from dep_arm.body.controller import control_tick
    from dep_arm.dep import initial_state

    result = simulate(arm, body_params(kappa=2.0), BodyOptions(seconds=4.0, plane="xz", sensor_noise=1e-3))
    t = result.trajectory
    state = initial_state(t.x[0], np.zeros((2, 2)))
    for i in range(t.x.shape[0]):
        state = control_tick(state, t.x[i], result.params)
        assert np.array_equal(state.C, t.C[i]) and np.array_equal(state.x_next, t.y[i])


def test_the_compiled_run_is_found_in_the_cache_after_a_run(arm):
    from dep_arm.body import kernel_cached

    simulate(arm, None, BodyOptions(seconds=0.1))
    assert kernel_cached()


def test_urdf_damping_and_friction_are_read_and_only_take_energy_out(tmp_path):
    path = _urdf(tmp_path, "damped", [_link("bar", 2.0, "0.3 0 0", izz=0.02)],
                 [_joint("pivot", "base", "bar", extra='<dynamics damping="0.4" friction="0.2"/>')])
    pendulum = Arm.from_urdf(path)
    body = _passive(pendulum, BodyOptions(plane="xz"))
    assert body.damping.tolist() == [0.4] and body.friction.tolist() == [0.2]
    assert body_arrays(pendulum, BodyOptions(damping=0.0, friction=0.0)).damping.tolist() == [0.0]
    q, qd, _ = _hold(body, np.array([-0.5]), np.zeros(1), [0.0], 1e-3, 5000)
    s = dynamics.scratch(1)
    energy = np.array([sum(dynamics.energies(body, a, b, s)) for a, b in zip(q, qd)])
    assert np.all(np.diff(energy) <= 1e-12) and energy[-1] < energy[0] - 0.5  # [J]
