"""The census: its any-n kernel is the reference stepper bit for bit, its tangent map the derivative of
one DEP step, its Lyapunov routine right on maps with known exponents, and its classifier right on
constructed DEP systems (a nilpotent, a period-2 and a rotation C0)."""

import math

import numpy as np
import pytest

from dep_arm.census.classify import Thresholds, dynamics_class, eq12_radius, moving_joints, periodicity
from dep_arm.census.draws import draw
from dep_arm.census.lyapunov import NEGATIVE, NEUTRAL, POSITIVE, UNSETTLED, LyapunovEstimate, judge, largest_lyapunov
from dep_arm.census.run import CensusSettings, census_runs, classify_runs, simulate
from dep_arm.census.tangent import as_vector, dep_tangent, from_vector
from dep_arm.dep import dep_step, initial_state, rollout
from dep_arm.errors import ParameterError
from dep_arm.params import DepParams

SHORT = CensusSettings(steps=400, window=100, max_period=8)


def rotation(phi):
    return np.array([[math.cos(phi), -math.sin(phi)], [math.sin(phi), math.cos(phi)]])


def one_run(x0, C0, params, settings):
    n = len(x0)
    v0 = np.ones((1, 3 * n + n * n)) / math.sqrt(3 * n + n * n)
    return classify_runs(simulate(np.array([x0]), np.array([C0]), v0, params, settings), params, settings)[0]


@pytest.mark.parametrize("n, c_reset", [(1, False), (2, False), (3, True), (5, False)])
def test_the_kernel_trajectories_are_the_reference_steppers_bit_for_bit_and_so_are_its_trackers(n, c_reset):
    params = DepParams(kappa=2.5, tau=10.0, c_reset=c_reset)
    d = draw(n, seed=3, runs=3)
    xs, C, _, _, last_moved, residual, last_nonzero, _, _ = simulate(d.x0s, d.C0s, d.v0s, params, SHORT)
    for k in range(3):
        states = rollout(initial_state(d.x0s[k], d.C0s[k]), params, SHORT.steps)
        y = np.array([s.x_next for s in states])
        assert np.array_equal(xs[k], y[-SHORT.window:]) and np.array_equal(C[k], states[-1].C)
        # The trackers, recomputed from the reference path.
        for p in range(1, SHORT.max_period + 1):
            moved = [t for t in range(p, len(y)) if np.abs(y[t] - y[t - p]).max() >= SHORT.thresholds.same]
            assert last_moved[k, p] == (moved[-1] if moved else -1)
            assert residual[k, p] == np.abs(y[-SHORT.window:] - y[-SHORT.window - p:len(y) - p]).max()
        nonzero = [t for t in range(len(y)) if np.abs(y[t]).max() >= SHORT.thresholds.zero]
        assert last_nonzero[k] == (nonzero[-1] if nonzero else -1)


def test_the_tangent_map_is_the_derivative_of_one_dep_step_by_central_differences():
    params = DepParams(kappa=2.0, tau=7.0)
    n, rng = 3, np.random.default_rng(0)
    state = rollout(initial_state(rng.uniform(-1, 1, n), rng.uniform(-1, 1, (n, n))), params, 5)[-1]
    d = rng.standard_normal(3 * n + n * n)
    exact = as_vector(dep_tangent(state, params, from_vector(d, n)))
    h = 1e-6
    plus = as_vector(dep_step(from_vector(as_vector(state) + h * d, n, state.t), params))
    minus = as_vector(dep_step(from_vector(as_vector(state) - h * d, n, state.t), params))
    assert np.allclose(exact, (plus - minus) / (2 * h), rtol=1e-6, atol=1e-8)


def test_the_kernels_lyapunov_sums_are_the_readable_routines_bit_for_bit_on_the_same_dep_run():
    params = DepParams(kappa=2.5, tau=10.0)
    d = draw(3, seed=1, runs=1)
    out = simulate(d.x0s, d.C0s, d.v0s, params, SHORT)
    n = 3
    reference = largest_lyapunov(lambda s: dep_step(s, params),
                                 lambda s, v: as_vector(dep_tangent(s, params, from_vector(v, n))),
                                 initial_state(d.x0s[0], d.C0s[0]), d.v0s[0], SHORT.steps, SHORT.lyap_from)
    est = dynamics_class(out[7][0, 0], out[7][0, 1], out[8][0], SHORT.steps, SHORT.lyap_from, Thresholds())[1]
    assert (est.first, est.second) == (reference.first, reference.second)


def test_the_lyapunov_routine_gives_ln2_for_the_logistic_map_at_r_4():
    est = largest_lyapunov(lambda x: 4.0 * x * (1.0 - x), lambda x, v: 4.0 * (1.0 - 2.0 * x) * v, 0.3141,
                           np.array([1.0]), 40_000, 100)
    assert abs(est.exponent - math.log(2)) < 0.01
    assert judge(est, band=0.05) == POSITIVE


def test_the_lyapunov_routine_gives_the_log_spectral_radius_of_a_linear_map():
    A = np.zeros((3, 3))
    A[:2, :2] = 1.3 * rotation(0.7)  # spectral radius 1.3, a complex pair: the vector rotates as it grows
    A[2, 2] = 0.5
    est = largest_lyapunov(lambda s: A @ s, lambda s, v: A @ v, np.ones(3), np.array([0.2, -1.0, 0.4]), 400, 20)
    assert est.exponent == pytest.approx(math.log(1.3), abs=1e-9)
    neutral = largest_lyapunov(lambda s: rotation(0.7) @ s, lambda s, v: rotation(0.7) @ v, np.ones(2),
                               np.ones(2), 400)
    assert abs(neutral.exponent) < 1e-12 and judge(neutral, band=1e-3) == NEUTRAL


def test_judge_needs_both_halves_to_agree():
    band = 1e-3
    assert judge(LyapunovEstimate(0.0, 5e-3, 4e-3, False), band) == POSITIVE
    assert judge(LyapunovEstimate(0.0, 5e-4, -5e-4, False), band) == NEUTRAL
    assert judge(LyapunovEstimate(0.0, -5e-3, -4e-3, False), band) == NEGATIVE
    assert judge(LyapunovEstimate(0.0, 5e-3, 5e-4, False), band) == UNSETTLED
    assert judge(LyapunovEstimate(0.0, 0.0, 0.0, True), band) == NEGATIVE  # collapsed tangent: super-stable


@pytest.mark.parametrize("n", [2, 5])
def test_a_nilpotent_c0_decays_to_zero_exactly_at_step_2_with_the_c_relaxation_as_its_exponent(n):
    # C0 = e_0 e_{n-1}ᵀ: y^1 = (tanh(s x0_{n-1}), 0, …), and Ĉ ∝ C0 still at step 2 (the first velocity
    # product is zero), so y^2 = Ĉ y^1 = 0, and tanh(Ĉ 0) = 0 for ever after.
    C0 = np.zeros((n, n))
    C0[0, n - 1] = 1.0
    params = DepParams(kappa=2.5, tau=10.0)
    run = one_run(np.linspace(0.5, -0.3, n), C0, params, CensusSettings(steps=2000, window=100))
    assert (run["attractor"], run["period"], run["settling_step"]) == ("zero", 1, 2)
    # At x = 0 only C moves, C ← (1 − 1/τ) C: the largest exponent is ln(1 − 1/τ).
    assert run["lyapunov"] == pytest.approx(math.log(1 - 1 / params.tau), abs=1e-9)
    assert run["amplitude"] == 0.0 and run["moving_joints"] == 0.0 and run["eq12_radius"] is None


@pytest.mark.parametrize("n", [2, 3])
def test_c0_minus_identity_is_a_period_2_orbit(n):
    run = one_run(np.linspace(0.3, -0.4, n), -np.eye(n), DepParams(kappa=2.5, tau=10.0),
                  CensusSettings(steps=2000, window=100))
    assert (run["attractor"], run["period"]) == ("periodic", 2)
    assert 0 < run["settling_step"] < 1900 and run["lyapunov_first"] < 0 and run["lyapunov_second"] < 0
    # Ĉ → −κ v̂v̂ᵀ (rank one): one eigenvalue −κ, the rest 0; x flips along v̂.
    assert run["eig_abs"][0] == pytest.approx(2.5, rel=1e-6) and max(run["eig_abs"][1:]) < 1e-6
    assert run["rotation_angles"] == [pytest.approx(math.pi)]
    # x^{t+1} = x^{t-1}: the triangle's angle at x^t is 0, so eq 12 stretches the arm out, r = l1 + l2.
    assert run["eq12_radius"] == pytest.approx(1.0, abs=1e-12) and run["eq12_radius_std"] < 1e-12


def test_a_rotation_c0_in_two_dimensions_locks_onto_the_quarter_turn_a_square_orbit():
    # Ĉ = s R(π/2) commutes with the odd, elementwise tanh: the orbit is a square, period 4, θ2 = π/2.
    run = one_run(np.array([0.3, -0.2]), rotation(1.0), DepParams(kappa=2.5, tau=10.0),
                  CensusSettings(steps=2000, window=100))
    assert (run["attractor"], run["period"]) == ("periodic", 4)
    assert run["rotation_angles"] == [pytest.approx(math.pi / 2, abs=1e-9)]
    # A complex pair, |λ|² = det Ĉ ≤ ‖Ĉ‖²/2 < κ²/2 (C weights the latest velocity products most: not quite a rotation).
    assert run["eig_abs"][0] == pytest.approx(run["eig_abs"][1], rel=1e-12) and 1.7 < run["eig_abs"][0] < 2.5 / 2**0.5
    assert run["eq12_radius"] == pytest.approx(math.sqrt(0.5), abs=1e-9) and run["eq12_radius_std"] < 1e-9


def test_periodicity_reads_the_smallest_period_and_its_settling_step_from_the_trackers():
    steps, window = 1000, 100
    moved = np.array([-1, 950, 940, 600, 980])  # p = 3 holds over the tail (last moved at 600)
    assert periodicity(moved, last_nonzero=1000, steps=steps, window=window) == ("periodic", 3, 601)
    assert periodicity(np.array([-1, 300, 200]), 1000, steps, window) == ("fixed", 1, 301)
    assert periodicity(np.array([-1, 950, 950]), 500, steps, window) == ("zero", 1, 501)
    assert periodicity(np.array([-1, 950, 950]), 1000, steps, window) == (None, None, None)


def test_dynamics_class_is_chaotic_quasi_periodic_or_undecided_by_the_two_halves():
    th, steps, start = Thresholds(band=1e-3), 1000, 500  # halves of 250 steps
    assert dynamics_class(250 * 5e-3, 250 * 6e-3, False, steps, start, th)[0] == "chaotic"
    assert dynamics_class(250 * 2e-4, -250 * 3e-4, False, steps, start, th)[0] == "quasi-periodic"
    assert dynamics_class(250 * 5e-3, 250 * 2e-4, False, steps, start, th)[0] == "undecided"
    assert dynamics_class(-250 * 5e-3, -250 * 5e-3, False, steps, start, th)[0] == "undecided"


def test_eq12_radius_and_moving_joints_on_constructed_tails():
    square = np.array([[1, 0], [0, 1], [-1, 0], [0, -1]] * 3, dtype=float)
    assert eq12_radius(square) == (pytest.approx(math.sqrt(0.5)), pytest.approx(0.0))
    flip = np.array([[0.5, 0.5], [-0.5, -0.5]] * 4)
    assert eq12_radius(flip) == (pytest.approx(1.0), pytest.approx(0.0))
    assert moving_joints(np.stack([np.arange(8.0), np.zeros(8), np.arange(8.0)], axis=1)) == pytest.approx(2.0)
    assert eq12_radius(np.full((5, 3), 1e-200)) == (None, None)


def test_a_batch_is_the_same_runs_whatever_its_size_and_a_ulp_perturbation_moves_only_x0s_first_bit():
    small, large = draw(4, 7, 3), draw(4, 7, 10)
    assert all(np.array_equal(a, b[:3]) for a, b in zip(small, large))
    moved = draw(4, 7, 3, perturb="ulp")
    assert np.array_equal(moved.x0s[:, 0], np.nextafter(small.x0s[:, 0], np.inf))
    assert np.array_equal(moved.x0s[:, 1:], small.x0s[:, 1:]) and np.array_equal(moved.C0s, small.C0s)
    sobol = draw(3, 0, 8, sampler="sobol")
    assert sobol.x0s.shape == (8, 3) and np.abs(sobol.C0s).max() <= 1.0


def test_census_runs_rows_are_complete_and_finite_and_bad_settings_are_refused_by_name():
    rows = census_runs(3, DepParams(), runs=4, seed=0, settings=SHORT)
    assert [r["run"] for r in rows] == [0, 1, 2, 3]
    for r in rows:
        assert r["attractor"] in ("zero", "fixed", "periodic", "quasi-periodic", "chaotic", "undecided")
        assert all(not isinstance(v, float) or math.isfinite(v) for v in r.values())
        assert len(r["eig_abs"]) == 3 and (r["period"] is None) == (r["attractor"] not in ("zero", "fixed",
                                                                                           "periodic"))
    with pytest.raises(ParameterError, match="window = 200 is invalid: must be ≤ steps // 4 = 100"):
        CensusSettings(steps=400, window=200)
    with pytest.raises(ParameterError, match="n = 0 is invalid: must be a dimension 1"):
        census_runs(0, DepParams(), runs=1)
    with pytest.raises(ParameterError, match="runs = 3 is invalid: must be a power of two"):
        draw(2, 0, 3, sampler="sobol")


def test_the_reports_wilson_interval_and_its_pairing_of_reruns():
    from dep_arm.experiments.census import agreement_rows, class_rows, wilson

    assert wilson(5, 10) == (pytest.approx(0.2366, abs=1e-4), pytest.approx(0.7634, abs=1e-4))
    assert wilson(0, 10) == (0.0, pytest.approx(0.2775, abs=1e-4))
    nan = float("nan")
    base = {"n": np.array([2, 2, 3]), "seed": np.array([0, 0, 0]), "run": np.array([0, 1, 0]),
            "attractor": np.array(["zero", "periodic", "chaotic"]), "period": np.array([1.0, 2.0, nan]),
            "settling_step": np.array([5.0, 90.0, nan])}
    rerun = {"n": np.array([2, 2, 3]), "seed": np.array([0, 0, 0]), "run": np.array([1, 0, 0]),
             "attractor": np.array(["periodic", "zero", "undecided"]), "period": np.array([4.0, 1.0, nan]),
             "settling_step": np.array([90.0, 5.0, nan])}
    table, transitions = agreement_rows(base, rerun, "ulp")
    assert [(r["n"], r["runs"], r["same_class"], r["same_class_and_period"], r["same_settling_step"])
            for r in table] == [(2, 2, 2, 1, 2), (3, 1, 0, 0, 1)]
    assert transitions == {"periodic -> periodic": 1, "zero -> zero": 1, "chaotic -> undecided": 1}
    counts = class_rows(base)
    assert [(r["n"], r["runs"], r["zero"], r["periodic"], r["chaotic"]) for r in counts] == [(2, 2, 1, 1, 0),
                                                                                          (3, 1, 0, 0, 1)]
