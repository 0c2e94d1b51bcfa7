"""The DEP rule (eqs 6-8), step by step against arithmetic done by hand."""

import math

import numpy as np
import pytest

from dep_arm.dep import C_RESET_STEP, dep_step, initial_state, normalise, rollout
from dep_arm.errors import ParameterError
from dep_arm.params import DepParams

# Simple numbers so each step can be followed on paper: tau = 2 halves C's distance to its
# target each step, kappa = 1, rho = 1.
P = DepParams(tau=2.0, kappa=1.0, rho=1.0, h=0.0)


def test_the_initial_state_has_zero_velocities_and_C0():
    s = initial_state([0.5, -0.25], [[1.0, 2.0], [3.0, 4.0]])
    assert s.t == 0
    for x in (s.x_prev, s.x, s.x_next):
        assert x.tolist() == [0.5, -0.25]
    assert s.C.tolist() == [[1.0, 2.0], [3.0, 4.0]]


def test_first_step_by_hand_only_decays_C_because_both_velocities_are_zero():
    s1 = dep_step(initial_state([0.5, -0.25], [[1.0, 0.0], [0.0, 1.0]]), P)
    # C1 = C0 + (0 - C0)/2 = 0.5 I;  ||C1||_F = 0.5*sqrt(2);  Ĉ = 0.5 I / (0.5 sqrt 2 + 1)
    c_hat = 0.5 / (0.5 * math.sqrt(2) + 1.0)
    assert s1.C.tolist() == [[0.5, 0.0], [0.0, 0.5]]
    assert s1.x_next[0] == pytest.approx(math.tanh(c_hat * 0.5), abs=1e-16)
    assert s1.x_next[1] == pytest.approx(math.tanh(c_hat * -0.25), abs=1e-16)
    assert s1.x.tolist() == [0.5, -0.25] and s1.x_prev.tolist() == [0.5, -0.25]
    assert s1.t == 1


def test_third_step_by_hand_picks_up_the_outer_product_of_new_and_old_velocity():
    x0 = np.array([0.5, -0.25])
    C0 = np.array([[0.0, -1.0], [1.0, 0.0]])  # a rotation generator
    s = initial_state(x0, C0)
    s1, s2 = dep_step(s, P), None
    s2 = dep_step(s1, P)
    # Step 2: old velocity x^1 - x^0 is still zero, so C only decays again: C2 = C0/4.
    assert np.array_equal(s2.C, C0 / 4)
    s3 = dep_step(s2, P)
    new = s2.x_next - s2.x  # x^3 - x^2 in the paper's indexing: the newer velocity (rows)
    old = s2.x - s2.x_prev  # x^2 - x^1: the older velocity (columns)
    C3 = np.array([[C0[i, j] / 4 + (new[i] * old[j] - C0[i, j] / 4) / 2 for j in range(2)] for i in range(2)])
    norm = math.sqrt(sum(C3[i, j] ** 2 for i in range(2) for j in range(2)))
    y = [math.tanh(sum(C3[i, j] / (norm + 1.0) * s2.x_next[j] for j in range(2))) for i in range(2)]
    np.testing.assert_allclose(s3.C, C3, rtol=0, atol=1e-16)
    np.testing.assert_allclose(s3.x_next, y, rtol=0, atol=1e-16)
    assert np.array_equal(s3.x, s2.x_next) and np.array_equal(s3.x_prev, s2.x)


def test_the_bias_h_shifts_every_neuron_before_tanh():
    s = dep_step(initial_state([0.0, 0.0], np.zeros((2, 2))), DepParams(tau=2, kappa=1, rho=1, h=0.3))
    assert s.x_next.tolist() == [math.tanh(0.3), math.tanh(0.3)]


def test_zero_C_and_zero_input_is_a_fixed_point():
    states = rollout(initial_state([0.0, 0.0], np.zeros((2, 2))), P, 50)
    assert all(np.all(s.x_next == 0) and np.all(s.C == 0) for s in states)


def test_normalise_scales_to_kappa_over_the_frobenius_norm():
    C = np.array([[3.0, 0.0], [0.0, 4.0]])
    np.testing.assert_allclose(normalise(C, DepParams(kappa=2.0, rho=1.0)), 2.0 * C / 6.0)


def test_c_reset_zeroes_C_at_t_2_only():
    params = DepParams(tau=2.0, kappa=1.0, rho=1.0, c_reset=True)
    s = initial_state([0.5, -0.25], np.eye(2))
    states = rollout(s, params, 4)
    strict = rollout(s, P, 4)
    for t in range(C_RESET_STEP + 1):
        assert np.array_equal(states[t].C, strict[t].C)
    # From t = 2 the reset run's C starts again from zero: C3 = (new ⊗ old) / tau.
    s2 = states[C_RESET_STEP]
    expected = np.outer(s2.x_next - s2.x, s2.x - s2.x_prev) / 2.0
    np.testing.assert_allclose(states[3].C, expected, atol=1e-16)
    assert not np.allclose(states[3].C, strict[3].C)


def test_a_large_rotation_persists_only_when_kappa_exceeds_root_two():
    x0 = [0.3, 0.1]
    C0 = np.array([[0.0, -1.0], [1.0, 0.0]])
    strong = rollout(initial_state(x0, C0), DepParams(kappa=2.0, tau=10), 3000)[-1]
    weak = rollout(initial_state(x0, C0), DepParams(kappa=1.2, tau=10), 3000)[-1]
    assert np.linalg.norm(strong.x_next) > 0.1
    assert np.linalg.norm(weak.x_next) < 1e-6


@pytest.mark.parametrize(
    "kwargs, name",
    [({"tau": 0}, "tau"), ({"tau": -1}, "tau"), ({"kappa": float("nan")}, "kappa"),
     ({"rho": 0.0}, "rho"), ({"h": float("inf")}, "h"), ({"tau": "10"}, "tau"), ({"c_reset": 1}, "c_reset")],
)
def test_invalid_parameters_are_refused_naming_the_parameter(kwargs, name):
    with pytest.raises(ParameterError, match=name):
        DepParams(**kwargs)


def test_params_are_frozen_and_serialise():
    p = DepParams()
    with pytest.raises(AttributeError):
        p.tau = 3.0
    # The defaults chosen by bench/defaults_study.py (docs/design.md "Parameters").
    assert p.to_dict() == {"tau": 100.0, "kappa": 2.5, "rho": 1e-6, "h": 0.0, "c_reset": False}


def test_importing_the_rules_loads_no_compiler_until_the_first_step():
    import subprocess
    import sys

    code = ("import sys, dep_arm.dep, dep_arm.drivers, dep_arm.tasks, dep_arm.rollout\n"
            "print(sorted({'numba', 'llvmlite', 'pinocchio'} & set(sys.modules)))\n"
            "from dep_arm.dep import dep_step, initial_state\nfrom dep_arm.params import DepParams\n"
            "dep_step(initial_state([0.5, -0.25], [[1.0, 0.0], [0.0, 1.0]]), DepParams())\n"
            "print('numba' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.split("\n")[:2] == ["[]", "True"]  # light on import; the step loads the tanh
