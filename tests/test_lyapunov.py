"""The finite-time Lyapunov exponent on maps with a known exponent, and DEP's Jacobian against differences."""

from __future__ import annotations

import math

import numpy as np
import pytest

from dep_arm.dep import dep_step, initial_state
from dep_arm.lyapunov import dep_exponent, dep_jacobian, flatten, largest_exponent
from dep_arm.params import DepParams


def test_the_cat_map_has_the_log_of_its_golden_eigenvalue():
    # Arnold's cat map (x, y) -> (2x + y, x + y) mod 1: constant Jacobian, λ = ln((3 + √5)/2).
    J = np.array([[2.0, 1.0], [1.0, 1.0]])
    lam = largest_exponent(lambda s: (J @ s) % 1.0, lambda s: J, np.array([0.1, 0.7]), 200, transient=20)
    assert lam == pytest.approx(math.log((3 + math.sqrt(5)) / 2), rel=1e-3)


def test_a_contraction_has_the_log_of_its_slowest_rate_and_the_logistic_map_ln2():
    J = np.diag([0.5, 0.25])
    assert largest_exponent(lambda s: J @ s, lambda s: J, np.ones(2), 100, transient=60) == pytest.approx(math.log(0.5),
                                                                                             rel=1e-6)
    # The logistic map at r = 4 has λ = ln 2 for almost every start (a long run to average over its density).
    lam = largest_exponent(lambda s: 4 * s * (1 - s), lambda s: np.array([[4 - 8 * s[0]]]), np.array([0.2345]),
                           20_000)
    assert lam == pytest.approx(math.log(2), abs=0.03)


@pytest.mark.parametrize("C0", [np.eye(2), np.array([[-0.7, 0.7], [-0.4, 0.7]])])
def test_the_dep_jacobian_is_the_derivative_of_the_reference_step(C0):
    params = DepParams(tau=10.0, kappa=2.0)
    state = initial_state(np.array([0.3, -0.5]), C0)
    for _ in range(7):  # away from the zero initial velocities
        state = dep_step(state, params)
    J = dep_jacobian(state, params)
    s0, h = flatten(state), 1e-6
    n = 2
    for k in range(len(s0)):
        plus, minus = s0.copy(), s0.copy()
        plus[k] += h
        minus[k] -= h
        def step(s):
            st = state._replace(x_prev=s[:n], x=s[n:2 * n], x_next=s[2 * n:3 * n], C=s[3 * n:].reshape(n, n))
            return flatten(dep_step(st, params))
        assert J[:, k] == pytest.approx((step(plus) - step(minus)) / (2 * h), abs=1e-7)


def test_a_decayed_dep_contracts_at_the_rate_of_eq_8s_relaxation():
    # κ = 1 < √2: x decays to 0, and what is left is C relaxing by (1 − 1/τ) per step (eq 8 with zero
    # velocities), so λ = ln(1 − 1/τ).
    params = DepParams(kappa=1.0, tau=50.0)
    lam = dep_exponent([0.4, 0.2], [[0.0, -1.0], [1.0, 0.0]], params, 3000, transient=1000)
    assert lam == pytest.approx(math.log(1 - 1 / params.tau), rel=1e-3)
