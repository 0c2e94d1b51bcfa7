"""The circle driver's motion floor F (``min_motion``) in every engine against the reference rollout.

Eq 12 is scale-free, so a DEP decaying towards rest still draws a circle; with F > 0 a step whose
DEP moved by less than F (b or c below F) is degenerate under the "miss" rule and no window holding
it succeeds. The reference is ``rollout.simulate`` with ``CircleDriver(min_motion=F)``; the SIMD
search kernel, the scalar kernel and the compiled replay must give its hit steps for every F, and
F = 0 must be the exact rule of before, bit for bit (the golden tests hold that too).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from dep_arm.drivers import CircleDriver, MOTION_FLOOR
from dep_arm.engine import scalar, simd
from dep_arm.engine.trajectory import replay
from dep_arm.errors import ParameterError
from dep_arm.params import DepParams
from dep_arm.rollout import simulate
from dep_arm.search.grid import Grid
from dep_arm.search.search import make_circle_task

STEPS = 400
OMEGA = 2 * math.pi / 100
FLOORS = (0.0, 1e-12, 1e-6, 1e-3, 3e-2)
#: Loose enough that many candidates succeed at F = 0 (ε = 0.05 m², radius 0.165 m): the floor decides.
TOLERANCE = 0.05
RADIUS = 0.1647


@pytest.fixture(scope="module")
def problem(arm):
    # Candidates of the paper's grid from the start of the circle protocol's first trial (seed 0):
    # misses, decaying spirals whose DEP steps fall through 1e-12, 1e-6 and 1e-3 before or during
    # their window, and candidates that trace the circle moving (1646, 1935).
    q_start = np.array([-1.5369476918727272, -2.264550693639694])
    x0 = (q_start - arm.joint_centre) / arm.joint_half_range
    chosen = [0, 1, 463, 519, 527, 559, 567, 631, 982, 1061, 1646, 1935]
    return q_start, x0, np.ascontiguousarray(Grid(2).candidates(0, 4096)[chosen])


def reference_hits(arm, q_start, x0, C0s, floor):
    task = make_circle_task(arm, q_start, RADIUS, OMEGA, TOLERANCE, "miss", floor)
    return task, np.array([-1 if (r := simulate(arm, task, DepParams(), C0, x0, q_start, STEPS)).hit_step is None
                           else r.hit_step for C0 in C0s])


def test_every_engine_gives_the_reference_hit_steps_at_every_floor(arm, problem):
    q_start, x0, C0s = problem
    hits = {}
    for floor in FLOORS:
        task, expected = reference_hits(arm, q_start, x0, C0s, floor)
        args = (C0s, x0, DepParams(), STEPS, q_start, OMEGA, arm.chain, task.axis_origin, task.axis_dir,
                task.radius, task.tolerance, True)
        simd_hit = simd.circle_search(*args, min_motion=floor)[0]
        scalar_hit = scalar.circle_search(*args, min_motion=floor)[0]
        uncycled = simd.circle_search(*args, min_motion=floor, cycles=False)[0]
        replayed = replay(arm, task, DepParams(), C0s, x0, q_start=q_start, steps=STEPS).hit_step
        for name, got in (("simd", simd_hit), ("scalar", scalar_hit), ("simd, every step", uncycled),
                          ("replay", replayed)):
            assert got.tolist() == expected.tolist(), f"{name} at F = {floor:g}"
        hits[floor] = expected
    # The floors matter on these candidates: some window that counts at F = 0 no longer counts.
    assert np.sum(hits[0.0] >= 0) > np.sum(hits[3e-2] >= 0)
    assert all(not np.array_equal(a, b) for a, b in zip(list(hits.values())[:3], list(hits.values())[1:4]))
    # A higher floor only ever removes windows: a hit comes at the same step or later, or not at all.
    for low, high in zip(FLOORS, FLOORS[1:]):
        kept = hits[high] >= 0
        assert np.all(hits[low][kept] >= 0) and np.all(hits[high][kept] >= hits[low][kept])


def test_a_zero_floor_is_the_exact_rule_bit_for_bit(arm, problem):
    q_start, x0, C0s = problem
    task = make_circle_task(arm, q_start, RADIUS, OMEGA, TOLERANCE)
    args = (C0s, x0, DepParams(), STEPS, q_start, OMEGA, arm.chain, task.axis_origin, task.axis_dir,
            task.radius, task.tolerance, True)
    for engine in (simd, scalar):
        before, after = engine.circle_search(*args), engine.circle_search(*args, min_motion=0.0)
        for a, b in zip(before, after):
            assert a.tobytes() == b.tobytes()


def test_the_driver_reads_a_step_below_the_floor_as_degenerate():
    from dep_arm.dep import DepState

    state = DepState(np.array([0.0, 0.0]), np.array([1e-7, 0.0]), np.array([1e-7, 1e-7]), np.eye(2))
    assert CircleDriver().elbow_angle(state) == pytest.approx(math.pi / 2)
    assert CircleDriver(min_motion=1e-8).elbow_angle(state) == pytest.approx(math.pi / 2)
    assert CircleDriver(min_motion=MOTION_FLOOR).elbow_angle(state) is None


@pytest.mark.parametrize("floor, rule, message", [(-1e-6, "miss", "≥ 0"), (math.inf, "miss", "finite"),
                                                  (1e-6, "hold", "miss rule only")])
def test_a_meaningless_floor_is_refused_naming_it(floor, rule, message):
    with pytest.raises(ParameterError, match=message) as error:
        CircleDriver(degenerate=rule, min_motion=floor)
    assert "min_motion" in str(error.value)
