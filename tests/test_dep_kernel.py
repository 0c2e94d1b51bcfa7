"""The compiled DEP step shared by the scalar engine, the null models and the body is the reference
stepper (:func:`dep_arm.dep.dep_step`) bit for bit, piece by piece and over whole rollouts."""

from __future__ import annotations

import numpy as np
import pytest

from dep_arm import dep, dep_kernel
from dep_arm.params import DepParams

PARAMS = DepParams(tau=10.0, kappa=2.0, rho=1e-6, h=0.0)


def _hand_built_state(rng, n):
    x_prev, x, x_next = (rng.uniform(-1, 1, n) for _ in range(3))
    return dep.DepState(x_prev, x, x_next, rng.normal(size=(n, n)), 5)


@pytest.mark.parametrize("n", [2, 3, 6])
@pytest.mark.parametrize("h", [0.0, 0.05])
def test_the_compiled_step_is_the_reference_step_bit_for_bit(rng, n, h):
    params = DepParams(tau=7.0, kappa=1.7, rho=1e-3, h=h)
    for _ in range(20):
        state = _hand_built_state(rng, n)
        want = dep.dep_step(state, params)
        x_prev, x, x_next, C = (a.copy() for a in state[:4])
        C_hat, y = np.empty((n, n)), np.empty(n)
        dep_kernel.dep_step(x_prev, x, x_next, C, C_hat, y, params.tau, params.kappa, params.rho, params.h)
        for got, ref in zip((x_prev, x, x_next, C), want[:4]):
            assert np.array_equal(got, ref)
        assert np.array_equal(C_hat, dep.normalise(want.C, params))


def test_a_bias_per_neuron_equal_to_one_for_all_steps_the_same_bits(rng):
    state = _hand_built_state(rng, 3)
    outs = []
    for h in (0.05, np.full(3, 0.05)):
        x_prev, x, x_next, C = (a.copy() for a in state[:4])
        dep_kernel.dep_step(x_prev, x, x_next, C, np.empty((3, 3)), np.empty(3), 10.0, 2.0, 1e-6, h)
        outs.append(x_next)
    assert np.array_equal(outs[0], outs[1])
    assert not np.array_equal(outs[0], dep.dep_step(state, PARAMS).x_next)  # the bias is used at all


def test_the_pieces_are_eqs_8_6_and_7_of_the_reference(rng):
    C = rng.normal(size=(3, 3))
    chi, v = rng.normal(size=3), rng.normal(size=3)
    learned = C.copy()
    dep_kernel.learn(learned, chi, v, 4.0)
    assert np.array_equal(learned, C + (np.outer(chi, v) - C) / 4.0)
    C_hat = np.empty((3, 3))
    dep_kernel.normalise(learned, C_hat, 2.0, 1e-6)
    assert np.array_equal(C_hat, dep.normalise(learned, DepParams(tau=4.0, kappa=2.0, rho=1e-6)))
    x, y = rng.uniform(-1, 1, 3), np.empty(3)
    dep_kernel.activate(C_hat, x, 0.1, y)
    assert np.array_equal(y, dep.activate(C_hat, x, 0.1))


def test_a_thousand_compiled_steps_follow_the_reference_rollout(rng):
    """DEP is chaotic: one differently rounded operation would show long before step 1000."""
    state = dep.initial_state(np.array([0.3, -0.2]), np.array([[0.5, -1.0], [1.0, 0.5]]))
    ref = dep.rollout(state, PARAMS, 1000)[-1]
    x_prev, x, x_next, C = (a.copy() for a in state[:4])
    C_hat, y = np.empty((2, 2)), np.empty(2)
    for _ in range(1000):
        dep_kernel.dep_step(x_prev, x, x_next, C, C_hat, y, PARAMS.tau, PARAMS.kappa, PARAMS.rho, PARAMS.h)
    assert np.array_equal(x_next, ref.x_next) and np.array_equal(C, ref.C)
