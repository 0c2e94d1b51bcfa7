"""Drivers (eqs 11, 12) and the task success rules of paper §2.4."""

import itertools
import math

import numpy as np
import pytest

from dep_arm.dep import DepState, initial_state
from dep_arm.drivers import DEGENERATE_SPEED, CircleDriver, JointRange, ReachDriver
from dep_arm.errors import ParameterError
from dep_arm.search.grid import Grid
from dep_arm.tasks import CircleTask, ReachTask

PAPER_JOINTS = JointRange(centre=np.zeros(2), half_range=np.full(2, math.pi))


def state(x_prev, x, x_next, t=5):
    return DepState(np.array(x_prev, float), np.array(x, float), np.array(x_next, float), np.zeros((2, 2)), t)


def test_reach_driver_is_pi_times_y_for_limits_of_plus_minus_pi():
    s = state([0, 0], [0, 0], [0.25, -0.5])
    np.testing.assert_allclose(ReachDriver().joint_angles(s, PAPER_JOINTS), [math.pi / 4, -math.pi / 2])


def test_reach_driver_maps_y_onto_other_joint_ranges_and_inverts():
    joints = JointRange(centre=np.array([0.5, -1.0]), half_range=np.array([1.0, 0.25]))
    q = np.array([1.0, -1.2])
    x0 = ReachDriver().initial_input(q, joints)
    np.testing.assert_allclose(x0, [0.5, -0.8])
    np.testing.assert_allclose(ReachDriver().joint_angles(initial_state(x0, np.eye(2)), joints), q)


def test_circle_elbow_angle_follows_the_law_of_cosines():
    # x_prev -> x -> x_next turn a right angle: b = c = 1, a = sqrt 2, so θ2 = acos(0) = π/2.
    assert CircleDriver().elbow_angle(state([0, 0], [1, 0], [1, 1])) == pytest.approx(math.pi / 2)
    # Straight on: a = b + c, cos = -1, θ2 = π.  Straight back: a = 0, θ2 = 0.
    assert CircleDriver().elbow_angle(state([0, 0], [1, 0], [2, 0])) == pytest.approx(math.pi)
    assert CircleDriver().elbow_angle(state([0, 0], [1, 0], [0, 0])) == pytest.approx(0.0)


@pytest.mark.parametrize("points", [([0, 0], [0, 0], [1, 1]), ([0, 0], [1, 1], [1, 1]), ([1, 1], [1, 1], [1, 1])])
def test_a_degenerate_circle_triangle_holds_the_previous_elbow_angle_instead_of_nan(points):
    s = state(*points)
    assert CircleDriver().elbow_angle(s) is None
    q = CircleDriver().joint_trajectory([s, s], np.array([0.2, -0.7]), PAPER_JOINTS)
    assert np.all(np.isfinite(q)) and q[:, 1].tolist() == [-0.7, -0.7]


def test_the_miss_rule_is_the_papers_arithmetic_and_hold_the_earlier_threshold():
    slow = state([0, 0], [1e-13, 0], [1e-13, 1e-13])  # b = c = 1e-13: a right angle, below 1e-12
    assert CircleDriver().elbow_angle(slow) == pytest.approx(math.pi / 2)  # "miss": only exact zeros
    assert CircleDriver(degenerate="hold").elbow_angle(slow) is None
    at_rest = state([0.3, 0.1], [0.3, 0.1], [0.3, 0.1])
    for rule in ("miss", "hold"):
        assert CircleDriver(degenerate=rule).elbow_angle(at_rest) is None
    states = [at_rest, slow, state([0, 0], [1, 0], [1, 1])]
    assert CircleDriver().degenerate_steps(states).tolist() == [True, False, False]
    assert CircleDriver(degenerate="hold").degenerate_steps(states).tolist() == [False, False, False]
    with pytest.raises(ParameterError, match="degenerate"):
        CircleDriver(degenerate="ignore")


def test_a_degenerate_step_is_an_infinite_error_for_every_window_holding_it():
    from dep_arm.tasks import CircleTask

    task = CircleTask(radius=0.5, axis_origin=[0, 0, 0], axis_dir=[0, 0, 1], driver=CircleDriver(omega=math.pi / 2))
    T = task.rotation_steps  # 4
    ee = np.array([[0.5, 0.0, 0.0]] * 12)  # exactly on the circle at every step
    uncounted = np.zeros(12, dtype=bool)
    uncounted[6] = True
    outcome = task.evaluate(ee, uncounted)
    assert np.isinf(outcome.error[6:6 + T]).all() and outcome.error[T] == 0.0 and outcome.hit_step == T
    outcome = task.evaluate(ee, np.arange(12) % 3 == 0)  # one in every window
    assert outcome.hit_step is None and math.isinf(outcome.best)


def test_circle_driver_turns_joint_one_at_omega_and_holds_later_joints():
    driver = CircleDriver(omega=0.1)
    states = [DepState(np.zeros(3), np.zeros(3), np.zeros(3), np.zeros((3, 3)), t) for t in range(4)]
    q = driver.joint_trajectory(states, np.array([1.0, 0.5, -0.3]), None)
    np.testing.assert_allclose(q[:, 0], [1.0, 1.1, 1.2, 1.3])
    assert q[:, 2].tolist() == [-0.3] * 4


def test_velocities_just_above_the_degenerate_speed_still_give_a_finite_angle():
    tiny = 10 * DEGENERATE_SPEED
    angle = CircleDriver().elbow_angle(state([0, 0], [tiny, 0], [tiny, tiny]))
    assert angle == pytest.approx(math.pi / 2, abs=1e-3)


def test_one_rotation_is_ceil_two_pi_over_omega_steps():
    assert CircleDriver().rotation_steps == 100
    assert CircleDriver(omega=1.0).rotation_steps == 7


@pytest.mark.parametrize("omega", [0, -1, float("nan"), float("inf")])
def test_omega_must_be_positive_and_finite(omega):
    with pytest.raises(ParameterError, match="omega"):
        CircleDriver(omega)


def test_reach_succeeds_at_the_first_step_within_tolerance_and_never_at_step_zero():
    ee = np.array([[0.5, 0, 0], [0.8, 0, 0], [0.995, 0, 0], [1.0, 0, 0]])
    out = ReachTask(target=[1.0, 0.0], tolerance=0.01).evaluate(ee)
    assert out.hit_step == 2 and out.best == pytest.approx(0.005)
    start_is_target = ReachTask(target=[0.5, 0.0], tolerance=0.01).evaluate(ee)
    assert start_is_target.hit_step is None  # t ≥ 1 only


def test_reach_tolerance_is_inclusive():
    ee = np.array([[0.0, 0, 0], [0.75, 0, 0]])
    assert ReachTask(target=[1.0, 0.0], tolerance=0.25).evaluate(ee).hit_step == 1


def test_circle_succeeds_only_after_a_full_rotation_of_small_mean_squared_error():
    task = CircleTask(radius=0.5, axis_origin=[0, 0, 0], axis_dir=[0, 0, 1], tolerance=0.01,
                      driver=CircleDriver(omega=2 * math.pi / 10))
    T = task.rotation_steps
    angles = np.arange(30) * task.omega
    radii = np.where(np.arange(30) < 12, 0.9, 0.5)  # wrong radius for 12 steps, then right
    ee = np.stack([radii * np.cos(angles), radii * np.sin(angles), np.full(30, 0.7)], axis=1)
    out = task.evaluate(ee)
    # The window t-T+1..t must hold few enough wrong steps: 0.16 * k / 10 < 0.01 needs k = 0.
    assert out.hit_step == 11 + T
    assert np.all(np.isinf(out.error[:T])) and out.error[T] == pytest.approx(0.16)
    assert task.radial_distance(ee)[20] == pytest.approx(0.5)  # height along the axis ignored


def test_grid_order_is_itertools_product_reshaped_row_major():
    grid = Grid(2)
    values = np.linspace(-1, 1, 8)
    expected = np.array([np.reshape(c, (2, 2)) for c in itertools.product(values, repeat=4)])
    np.testing.assert_array_equal(grid.candidates(0, len(grid)), expected)
    assert len(grid) == 4096
    assert grid.candidate(0).tolist() == [[-1, -1], [-1, -1]]
    assert grid.candidate(1)[1, 1] == values[1] and grid.candidate(512)[0, 0] == values[1]


def test_grid_candidates_are_computed_lazily_for_large_grids():
    grid = Grid(3)
    assert len(grid) == 8**9
    last = grid.candidate(len(grid) - 1)
    assert last.shape == (3, 3) and np.all(last == 1.0)
    np.testing.assert_array_equal(grid.candidates(10, 13)[1], grid.candidate(11))


def test_grid_size_and_range_are_configurable():
    grid = Grid(2, size=3, low=-0.5, high=0.5)
    assert len(grid) == 81 and grid.candidate(80).tolist() == [[0.5, 0.5], [0.5, 0.5]]
    with pytest.raises(ParameterError):
        Grid(2, size=0)
    with pytest.raises(ParameterError):
        Grid(2, low=1.0, high=-1.0)
