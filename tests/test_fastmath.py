"""The vectorisable sin/cos/tanh of the SIMD engine, against the truth and against libm.

"Truth" is x86's 80-bit ``long double`` evaluation (numpy's ``np.sin``/``np.tanh`` on
``np.longdouble``: 11 more bits than float64, so the ulp errors below are exact to ~1/1000 ulp).
The bounds asserted here are the ones stated in ``dep_arm.numerics.fastmath``'s docstring.
"""

from __future__ import annotations

import math
import platform
import re
import warnings

import numba
import numpy as np
import pytest

with warnings.catch_warnings():
    warnings.filterwarnings("ignore", message="nopython is set for njit", category=RuntimeWarning)
    from dep_arm.numerics import fastmath
    from dep_arm.numerics.fastmath import SIN_COS_MAX_ARGUMENT, fast_cos, fast_sin, fast_tanh, sin_cos

HAVE_LONG_DOUBLE = np.finfo(np.longdouble).nmant >= 63
needs_long_double = pytest.mark.skipif(not HAVE_LONG_DOUBLE, reason="needs x86 80-bit long double as the truth")

#: Max errors in ulps of the true value, observed on the grids below (x86-64, AVX2): sin 0.78,
#: cos 0.76, tanh 0.83 (vs truth); 1 and 2 ulps vs libm, whose own tanh error reaches 2.06 ulp.
SIN_COS_ULP = 0.8
TANH_ULP = 0.85
SIN_COS_VS_LIBM_ULP = 1.0
TANH_VS_LIBM_ULP = 2.0


# Lane loops compiled in the test (not cached): the same shape as the engine's stage loops.
@numba.njit(error_model="numpy")
def _sin_cos_many(x, s, c):
    for i in range(x.size):
        s[i], c[i] = sin_cos(x[i])


@numba.njit(error_model="numpy")
def _tanh_many(x, out):
    for i in range(x.size):
        out[i] = fast_tanh(x[i])


def _sin_cos(x):
    s, c = np.empty_like(x), np.empty_like(x)
    _sin_cos_many(np.ascontiguousarray(x, dtype=np.float64), s, c)
    return s, c


def _tanh(x):
    out = np.empty_like(x)
    _tanh_many(np.ascontiguousarray(x, dtype=np.float64), out)
    return out


def ulp_error(got, true):
    """|got − true| in units of the spacing of float64 at the true value (true: long double)."""
    as_double = np.abs(true.astype(np.float64))
    spacing = np.spacing(np.maximum(as_double, np.finfo(np.float64).tiny))
    return np.abs(got.astype(np.longdouble) - true) / spacing


def ulp_apart(a, b):
    """|a − b| in ulps of b (both float64)."""
    spacing = np.spacing(np.maximum(np.abs(b), np.finfo(np.float64).tiny))
    return np.abs(a - b) / spacing


def near_multiples_of_half_pi(k_max):
    """The doubles nearest to k π/2, k = -k_max … k_max, and their neighbours."""
    half_pi = 2 * np.arctan(np.longdouble(1))  # π/2 to 64 bits
    centre = (np.arange(-k_max, k_max + 1, dtype=np.longdouble) * half_pi).astype(np.float64)
    return np.concatenate([centre, np.nextafter(centre, np.inf), np.nextafter(centre, -np.inf)])


def sin_cos_arguments(rng):
    return np.concatenate(
        [
            np.linspace(-2 * np.pi, 2 * np.pi, 400_001),  # every joint angle of the reach driver
            rng.uniform(-SIN_COS_MAX_ARGUMENT, SIN_COS_MAX_ARGUMENT, 300_000),
            rng.uniform(-1e-3, 1e-3, 20_000),
            np.ldexp(1.0, np.arange(-1074, 13)),  # tiny to the domain bound
            -np.ldexp(1.0, np.arange(-1074, 13)),
            near_multiples_of_half_pi(int(SIN_COS_MAX_ARGUMENT / (np.pi / 2))),
            [0.0, -0.0, 5e-324, np.pi / 4, -np.pi / 4, 45.553093477052, SIN_COS_MAX_ARGUMENT, -SIN_COS_MAX_ARGUMENT],
        ]
    )


def tanh_arguments(rng):
    return np.concatenate(
        [
            np.linspace(-20, 20, 800_001),
            rng.uniform(-1, 1, 200_000),
            rng.uniform(0.5, 0.6, 100_000),  # either side of the small/large switch at 0.55
            rng.standard_normal(100_000) * 1e-3,
            rng.uniform(-40, 40, 50_000),
            np.ldexp(1.0, np.arange(-1074, 1024)),
            -np.ldexp(1.0, np.arange(-1074, 1024)),
            [0.0, -0.0, 5e-324, -5e-324, 0.55, np.nextafter(0.55, 0), 19.06, 19.1, 1e300, -1e300],
        ]
    )


@needs_long_double
def test_sin_cos_are_within_stated_ulps_of_the_truth_over_the_whole_domain(rng):
    x = sin_cos_arguments(rng)
    s, c = _sin_cos(x)
    xl = x.astype(np.longdouble)
    assert ulp_error(s, np.sin(xl)).max() <= SIN_COS_ULP
    assert ulp_error(c, np.cos(xl)).max() <= SIN_COS_ULP


def test_sin_cos_agree_with_libm_to_one_ulp(rng):
    x = sin_cos_arguments(rng)[::7]
    s, c = _sin_cos(x)
    assert ulp_apart(s, np.array([math.sin(v) for v in x])).max() <= SIN_COS_VS_LIBM_ULP
    assert ulp_apart(c, np.array([math.cos(v) for v in x])).max() <= SIN_COS_VS_LIBM_ULP


def test_sin_cos_keep_exact_values_and_signs():
    s, c = _sin_cos(np.array([0.0, -0.0, 5e-324, -1e-300]))
    assert list(s) == [0.0, -0.0, 5e-324, -1e-300] and list(c) == [1.0, 1.0, 1.0, 1.0]
    assert not math.copysign(1, s[0]) < 0 and math.copysign(1, s[1]) < 0
    assert fast_sin(0.5) == sin_cos(0.5)[0] and fast_cos(0.5) == sin_cos(0.5)[1]


def test_sin_cos_are_odd_and_even_bit_for_bit(rng):
    x = rng.uniform(0, SIN_COS_MAX_ARGUMENT, 100_000)
    s, c = _sin_cos(x)
    s_neg, c_neg = _sin_cos(-x)
    assert np.array_equal(s_neg, -s) and np.array_equal(c_neg, c)


@needs_long_double
def test_tanh_is_within_stated_ulps_of_the_truth_for_every_float(rng):
    x = tanh_arguments(rng)
    assert ulp_error(_tanh(x), np.tanh(x.astype(np.longdouble))).max() <= TANH_ULP


def test_tanh_agrees_with_libm_to_two_ulps(rng):
    x = tanh_arguments(rng)[::5]
    assert ulp_apart(_tanh(x), np.array([math.tanh(v) for v in x])).max() <= TANH_VS_LIBM_ULP


def test_tanh_is_odd_bit_for_bit_and_exact_at_zero(rng):
    x = np.abs(tanh_arguments(rng))
    assert np.array_equal(_tanh(-x), -_tanh(x))
    zero, minus_zero = _tanh(np.array([0.0, -0.0]))
    assert zero == 0.0 and math.copysign(1, zero) > 0 and minus_zero == 0.0 and math.copysign(1, minus_zero) < 0
    tiny = np.ldexp(1.0, np.arange(-1074, -30))
    assert np.array_equal(_tanh(tiny), tiny)  # tanh x rounds to x below 2^-27


def test_tanh_saturates_to_exactly_one_where_the_rounded_tanh_is_one():
    x = np.array([19.07, 19.1, 20.0, 25.0, 700.0, 1e300, np.inf])
    assert np.all(_tanh(x) == 1.0) and np.all(_tanh(-x) == -1.0)
    assert fast_tanh(19.0) < 1.0  # the correctly rounded tanh(19) is 1 − 2^-53: not saturated yet


def test_tanh_is_monotone_on_a_fine_grid_across_its_branch_switch():
    x = np.linspace(0.5, 0.6, 1_000_001)
    assert np.all(np.diff(_tanh(x)) >= 0.0)


@pytest.mark.skipif(platform.machine() not in ("x86_64", "AMD64"), reason="checks x86 vector instructions")
def test_lane_loops_over_the_approximations_compile_to_packed_vector_code():
    """No libm calls and packed (ymm/zmm) arithmetic: what lets the engine vectorise."""
    for kernel, args in ((_tanh_many, (np.ones(8), np.empty(8))),
                         (_sin_cos_many, (np.ones(8), np.empty(8), np.empty(8)))):
        kernel(*args)
        asm = kernel.inspect_asm(kernel.signatures[0])
        assert not re.search(r"call\w*\s+\S*(tanh|sin|cos|exp)", asm)
        packed = re.findall(r"\bv(?:fn?madd\d+|mul|add|sub|div)pd\s+[^\n]*%[yz]mm", asm)
        assert len(packed) >= 20, "the lane loop did not vectorise"


@numba.njit
def _fma(a, b, c):
    return fastmath.fma(a, b, c)


def test_fma_is_fused_not_two_roundings():
    a = 1.0 + 2.0**-30
    # a² = 1 + 2^-29 + 2^-60: a separate multiply rounds the 2^-60 away, a fused one keeps it.
    assert _fma(a, a, -(1.0 + 2.0**-29)) == 2.0**-60


def test_tanh_of_nan_is_nan():
    assert np.isnan(_tanh(np.array([np.nan, -np.nan]))).all()


def test_the_reference_steppers_cached_tanh_is_fast_tanh_bit_for_bit(rng):
    x = tanh_arguments(rng)[::50]
    got = np.array([fastmath.reference_tanh(v) for v in x])
    assert np.array_equal(got, _tanh(x), equal_nan=True)
    assert all(math.copysign(1, g) == math.copysign(1, v) for g, v in zip(got, x) if g == 0)


# --------------------------------------------------------------------------- acos (eq 12)

#: fdlibm's acos is < 1 ulp from the truth; observed max on the arguments below: see the test.
ACOS_ULP = 1.0


@numba.njit(error_model="numpy")
def _acos_many(x, out):
    for i in range(x.size):
        out[i] = fastmath.fixed_acos(x[i])


def _acos(x):
    out = np.empty_like(x)
    _acos_many(np.ascontiguousarray(x, dtype=np.float64), out)
    return out


def acos_arguments(rng):
    """The whole domain [−1, 1]: uniform, dense near ±1 and ±0.5 (the branch switches), tiny."""
    return np.concatenate([
        rng.uniform(-1.0, 1.0, 200_000), np.linspace(-1.0, 1.0, 20_001),
        1.0 - rng.uniform(0.0, 1e-6, 5_000), -1.0 + rng.uniform(0.0, 1e-6, 5_000),
        0.5 + rng.uniform(-1e-9, 1e-9, 5_000), -0.5 + rng.uniform(-1e-9, 1e-9, 5_000),
        rng.uniform(-1e-17, 1e-17, 1_000), [0.0, -0.0, 0.5, -0.5, 1.0, -1.0, 2.0**-57, -(2.0**-57)],
    ])


@needs_long_double
def test_acos_is_within_one_ulp_of_the_truth_over_its_domain(rng):
    x = acos_arguments(rng)
    assert ulp_error(_acos(x), np.arccos(x.astype(np.longdouble))).max() < ACOS_ULP


def test_acos_agrees_with_libm_to_one_ulp_and_keeps_exact_values(rng):
    x = acos_arguments(rng)
    assert ulp_apart(_acos(x), np.array([math.acos(v) for v in x])).max() <= 1.0
    assert _acos(np.array([1.0, -1.0]))[0] == 0.0 and _acos(np.array([-1.0]))[0] == math.pi
    assert np.isnan(_acos(np.array([1.0 + 2**-52, -1.0 - 2**-52, np.nan, np.inf]))).all()


def test_the_drivers_cached_acos_is_fixed_acos_bit_for_bit(rng):
    x = acos_arguments(rng)[::100]
    assert np.array_equal(np.array([fastmath.reference_acos(v) for v in x]), _acos(x))
