"""Branch-free sin, cos and tanh that LLVM can vectorise, for the SIMD search engine.

numba lowers ``math.sin``/``math.cos``/``math.tanh`` to libm calls, which LLVM cannot vectorise
(the PyPI llvmlite has no SVML, ECOSYSTEM.md), and in the search those calls are most of the
cost. The functions here are straight-line arithmetic (adds, multiplies, one division, fused
multiply-adds, bit casts and selects; no branches, no tables), so a lane loop that calls them
vectorises like any other arithmetic. Each is a numba function compiled with
``forceinline=True`` (LLVM's ``alwaysinline``) and ``cache=False``: it only exists inlined in
the kernel that calls it. (A cached copy would be linked into a freshly compiled caller as
object code, which LLVM cannot inline: the lane loops would silently stop vectorising.)
They can be called from Python, slowly, to test them.

Accuracy, measured by ``tests/test_fastmath.py`` against the truth (x86 80-bit ``long double``,
11 bits more than float64) and against libm (``math.*``) on dense grids and random samples of
the whole valid domain, including ±0, subnormals, powers of two and the doubles nearest to
every multiple of π/2 in the domain; error in ulps of the true value:

=================  ======================  ===========  ==========================================
function           valid domain            max vs true  max vs libm
=================  ======================  ===========  ==========================================
``sin_cos``        ``|x| <= 8192`` [rad]    0.78 ulp     1 ulp
``fast_tanh``      every float64            0.84 ulp     2 ulp (libm's own tanh is off by 2.07)
=================  ======================  ===========  ==========================================

All results are at most 1 in magnitude, so that is < 9.4e-17 absolute (observed). The tests
assert these bounds with a hair of margin: change a coefficient and they say so.

* ``sin_cos``: Cody-Waite reduction by π/2 with fused multiply-adds, done unconditionally, so
  it is branch-free: π/2 is split into three doubles (159 bits); x − k·PIO2_HI is exact in one
  fma, the product k·PIO2_MID is kept with its exact rounding error, and the reduced argument
  is kept as head + tail. That goes through fdlibm's ``__kernel_sin``/``__kernel_cos`` (the
  branch-free versions of FreeBSD and musl, < 1 ulp on [-π/4, π/4], here evaluated with fused
  multiply-adds); the quadrant picks the result with selects and signs it by flipping the sign
  bit. The domain bound is where the split still gives every argument its full precision:
  below 8192 rad the closest a double comes to a multiple of π/2 is 6.2e-19 (at x ≈ 45.55,
  searched exhaustively), and the reduction error there is < 0.02 ulp. sin(−x) = −sin(x) and
  cos(−x) = cos(x) bit for bit, sin(±0) = ±0.
* ``fast_tanh``: below |x| = 0.55 an odd polynomial, x + x z P(z) with z = x² and P of degree
  10 (a least-squares fit on 300 Chebyshev nodes in exact rational arithmetic; < 0.06 ulp).
  Above, tanh|x| = t/(t + 2) with t = expm1(2|x|): 2|x| = k ln2 + r (|r| <= ln2/2, ln2 split as
  fdlibm's ln2_hi + ln2_lo, the low part of r kept), a degree-13 Taylor polynomial for
  expm1(r) (truncation < 0.05 ulp), then 2^k (1 + p) − 1 in one fused multiply-add with 2^k
  built from its bits; the quotient takes one division and one correction step, so it is as
  good as if t + 2 had been exact. |x| is clamped to 20 first: tanh rounds to exactly ±1 from
  19.06 on, and the formula gives exactly 1.0 there, so large inputs and ±inf saturate without
  overflow. The sign is copied from x with bit operations: tanh(−x) = −tanh(x) bit for bit and
  tanh(±0) = ±0; below 2^-27, tanh(x) = x exactly.

Both functions are also exposed as their *stages* (``reduce_pio2`` → ``sin_cos_reduced``;
``tanh_reduce`` → ``tanh_expm1``, ``tanh_small`` → ``tanh_finish``). Composing the stages is
the function, bit for bit; the engine runs each stage as its own lane loop, which is faster
than one long loop body (see :mod:`dep_arm.engine.simd`).

Fused multiply-adds (``llvm.fma``: one rounding, the same result on every machine, one
instruction on any x86-64 with FMA) are used inside these approximations and in the engine's
forward kinematics, and nowhere in the DEP arithmetic, which keeps the reference's rounding.
"""

from __future__ import annotations

import math

from llvmlite import ir
from numba import types
from numba.extending import intrinsic

from dep_arm.numerics.jit import jit

# --------------------------------------------------------------------------- intrinsics


@intrinsic
def fma(typingctx, a, b, c):
    """a·b + c rounded once (``llvm.fma.f64``); vectorises to ``vfmadd`` on FMA hardware."""
    if a == types.float64 and b == types.float64 and c == types.float64:

        def codegen(context, builder, signature, args):
            return builder.fma(*args)

        return types.float64(types.float64, types.float64, types.float64), codegen
    return None


@intrinsic
def as_bits(typingctx, x):
    """The IEEE-754 bit pattern of float64 ``x`` as an int64 (a free register reinterpretation)."""
    if x == types.float64:

        def codegen(context, builder, signature, args):
            return builder.bitcast(args[0], ir.IntType(64))

        return types.int64(types.float64), codegen
    return None


@intrinsic
def from_bits(typingctx, i):
    """The float64 whose IEEE-754 bit pattern is int64 ``i``."""
    if i == types.int64:

        def codegen(context, builder, signature, args):
            return builder.bitcast(args[0], ir.DoubleType())

        return types.float64(types.int64), codegen
    return None


_SIGN_BIT = -0x8000000000000000  # 0x8000000000000000 as an int64

# --------------------------------------------------------------------------- sin and cos

#: Largest |x| [rad] for which sin_cos keeps its accuracy (see the module docstring).
SIN_COS_MAX_ARGUMENT = 8192.0

_TWO_OVER_PI = 6.36619772367581382433e-01  # 0x3FE45F30 6DC9C883
#: 1.5 · 2^52: adding it rounds a double to an integer, which lands in the low mantissa bits.
_SHIFTER = 6755399441055744.0
# π/2 = PIO2_HI + PIO2_MID + PIO2_LO to 159 bits, each the double nearest to what is left.
_PIO2_HI = 1.5707963267948966  # 0x3FF921FB 54442D18
_PIO2_MID = 6.123233995736766e-17  # 0x3C91A626 33145C07
_PIO2_LO = -1.4973849048591698e-33  # 0xB91F1976 B7ED8FBC

# fdlibm k_sin.c / k_cos.c minimax coefficients on [-π/4, π/4].
_S1 = -1.66666666666666324348e-01
_S2 = 8.33333333332248946124e-03
_S3 = -1.98412698298579493134e-04
_S4 = 2.75573137070700676789e-06
_S5 = -2.50507602534068634195e-08
_S6 = 1.58969099521155010221e-10
_C1 = 4.16666666666666019037e-02
_C2 = -1.38888888888741095749e-03
_C3 = 2.48015872894767294178e-05
_C4 = -2.75573143513906633035e-07
_C5 = 2.08757232129817482790e-09
_C6 = -1.13596475577881948265e-11


@jit(forceinline=True, cache=False)
def _kernel_sin(x, y):
    """sin(x + y) for |x| <= π/4, y the tail of x (fdlibm __kernel_sin, iy = 1)."""
    z = x * x
    w = z * z
    r = fma(z * w, fma(z, _S6, _S5), fma(z, fma(z, _S4, _S3), _S2))
    v = z * x
    return x - fma(-v, _S1, fma(z, fma(-v, r, 0.5 * y), -y))


@jit(forceinline=True, cache=False)
def _kernel_cos(x, y):
    """cos(x + y) for |x| <= π/4, y the tail of x (FreeBSD/musl branch-free __kernel_cos)."""
    z = x * x
    w = z * z
    r = fma(w * w, fma(z, fma(z, _C6, _C5), _C4), z * fma(z, fma(z, _C3, _C2), _C1))
    hz = 0.5 * z
    w = 1.0 - hz
    return w + (((1.0 - w) - hz) + fma(z, r, -(x * y)))


@jit(forceinline=True, cache=False)
def reduce_pio2(x):
    """Stage 1 of :func:`sin_cos`: x = k π/2 + y0 + y1, |y0| <= π/4 + ε; returns (y0, y1, q).

    q is the float k + 1.5·2^52, whose low mantissa bits hold k (two's complement).
    """
    shifted = x * _TWO_OVER_PI + _SHIFTER
    k = shifted - _SHIFTER
    # x − k·PIO2_HI is exact: both are multiples of 2^-53 (x of a coarser power of two when
    # |x| >= 1) and the difference is below π/4 + ε, so it fits in 53 bits; the fma never rounds.
    r = fma(-k, _PIO2_HI, x)
    w = k * _PIO2_MID
    w_err = fma(k, _PIO2_MID, -w)  # k·PIO2_MID − w, exactly
    y0 = r - w
    y1 = ((r - y0) - w) - fma(k, _PIO2_LO, w_err)
    return y0, y1, shifted


@jit(forceinline=True, cache=False)
def sin_cos_reduced(y0, y1, q):
    """Stage 2 of :func:`sin_cos`: (sin x, cos x) from :func:`reduce_pio2`'s (y0, y1, q)."""
    quadrant = as_bits(q)
    s = _kernel_sin(y0, y1)
    c = _kernel_cos(y0, y1)
    odd = (quadrant & 1) != 0
    sin_x = c if odd else s
    cos_x = s if odd else c
    # Quadrants 2, 3 negate sin and 1, 2 negate cos: bit 1 of k (of k + 1) moved to the sign.
    sin_x = from_bits(as_bits(sin_x) ^ ((quadrant << 62) & _SIGN_BIT))
    cos_x = from_bits(as_bits(cos_x) ^ (((quadrant + 1) << 62) & _SIGN_BIT))
    return sin_x, cos_x


@jit(forceinline=True, cache=False)
def sin_cos(x):
    """(sin x, cos x) for |x| <= :data:`SIN_COS_MAX_ARGUMENT` [rad], branch-free, max 0.78 ulp.

    Outside that domain the result is finite garbage (no exception, no NaN for finite x).
    The two stages are also exposed, so that a lane loop can run them as two shorter loops.
    """
    y0, y1, q = reduce_pio2(x)
    return sin_cos_reduced(y0, y1, q)


@jit(forceinline=True, cache=False)
def fast_sin(x):
    """sin x for |x| <= :data:`SIN_COS_MAX_ARGUMENT` [rad]; see :func:`sin_cos`."""
    return sin_cos(x)[0]


@jit(forceinline=True, cache=False)
def fast_cos(x):
    """cos x for |x| <= :data:`SIN_COS_MAX_ARGUMENT` [rad]; see :func:`sin_cos`."""
    return sin_cos(x)[1]


# --------------------------------------------------------------------------- tanh

#: Beyond this |x| the correctly rounded tanh is exactly ±1; inputs are clamped to it.
_TANH_CLAMP = 20.0
_INV_LN2 = 1.4426950408889634
_LN2_HI = 6.93147180369123816490e-01  # 0x3FE62E42 FEE00000: k·_LN2_HI exact for k < 2^11
_LN2_LO = 1.90821492927058770002e-10
# 1/k! for k = 2 … 13: expm1(r) = r + r² (E2 + r (E3 + …)).
_E2 = 0.5
_E3 = 1.0 / 6.0
_E4 = 1.0 / 24.0
_E5 = 1.0 / 120.0
_E6 = 1.0 / 720.0
_E7 = 1.0 / 5040.0
_E8 = 1.0 / 40320.0
_E9 = 1.0 / 362880.0
_E10 = 1.0 / 3628800.0
_E11 = 1.0 / 39916800.0
_E12 = 1.0 / 479001600.0
_E13 = 1.0 / 6227020800.0


@jit(forceinline=True, cache=False)
def tanh_reduce(x):
    """Stage 1 of :func:`fast_tanh`: 2|x| (clamped) = k ln2 + r + r_tail; returns (r, r_tail, q).

    |r| <= ln2/2; q is the float k + 1.5·2^52 (k = 0 … 58 in its low mantissa bits).
    """
    y = min(2.0 * abs(x), 2.0 * _TANH_CLAMP)
    shifted = y * _INV_LN2 + _SHIFTER
    k = shifted - _SHIFTER  # round(y / ln 2)
    hi = y - k * _LN2_HI  # exact
    lo = k * _LN2_LO
    r = hi - lo
    r_tail = (hi - r) - lo  # r + r_tail = y − k ln2 to ~2^-100
    return r, r_tail, shifted


@jit(forceinline=True, cache=False)
def tanh_expm1(r, r_tail, q):
    """Stage 2 of :func:`fast_tanh`: t = e^(2|x|) − 1 from :func:`tanh_reduce`, < 1 ulp."""
    # Q(r) = E2 + E3 r + … + E13 r^11 by Estrin's scheme: a short dependency chain, so that
    # the out-of-order core overlaps neighbouring lanes instead of waiting on one long Horner.
    r2 = r * r
    r4 = r2 * r2
    r8 = r4 * r4
    poly = fma(
        fma(fma(_E13, r, _E12), r2, fma(_E11, r, _E10)),
        r8,
        fma(
            fma(fma(_E9, r, _E8), r2, fma(_E7, r, _E6)),
            r4,
            fma(fma(_E5, r, _E4), r2, fma(_E3, r, _E2)),
        ),
    )
    p = fma(r2, poly, r)  # expm1(r)
    p = fma(r_tail, p + 1.0, p)  # expm1(r + r_tail) = expm1(r) + r_tail e^r
    scale = from_bits((as_bits(q) - as_bits(_SHIFTER) + 1023) << 52)  # 2^k
    return fma(scale, p, scale - 1.0)


#: Below this |x|, tanh x = x + x z P(z), z = x²: P is a degree-10 weighted least-squares fit
#: of (tanh x − x)/x³ on 300 Chebyshev nodes of z in [0, 0.55²], solved in exact rational
#: arithmetic from 60-digit decimal tanh values; its relative error is < 0.06 ulp.
_TANH_SMALL = 0.55
_T0 = -0.333333333333333
_T1 = 0.13333333333326325
_T2 = -0.05396825396361135
_T3 = 0.02186948838202139
_T4 = -0.008863232543810601
_T5 = 0.003592091488465451
_T6 = -0.0014555395618353084
_T7 = 0.000588431669416535
_T8 = -0.0002333504355849831
_T9 = 8.327364281792357e-05
_T10 = -1.9469233179243163e-05


@jit(forceinline=True, cache=False)
def tanh_small(x):
    """Stage 3 of :func:`fast_tanh`: the odd polynomial for |x| < 0.55 (of |x|)."""
    ax = abs(x)
    z = ax * ax
    z2 = z * z
    z4 = z2 * z2
    p = fma(
        fma(fma(_T10, z2, fma(_T9, z, _T8)), z4, fma(fma(_T7, z, _T6), z2, fma(_T5, z, _T4))),
        z4,
        fma(fma(_T3, z, _T2), z2, fma(_T1, z, _T0)),
    )  # Estrin's scheme, as in tanh_expm1
    return fma(ax, z * p, ax)


@jit(forceinline=True, cache=False)
def tanh_finish(x, t, small):
    """Stage 4 of :func:`fast_tanh`: select small, or t / (t + 2), and copy the sign of x."""
    # t / (t + 2) for |x| >= 0.55, where t >= 2: the denominator as an exact sum q + q_tail
    # (Fast2Sum), then one division and a correction step, so the quotient is as good as if
    # t + 2 had been exact.
    q = t + 2.0
    q_tail = 2.0 - (q - t)
    inv = 1.0 / q
    u = t * inv
    residual = fma(-u, q, t) - u * q_tail  # t − u (q + q_tail)
    large = fma(residual, inv, u)
    magnitude = small if abs(x) < _TANH_SMALL else large
    result = from_bits(as_bits(magnitude) | (as_bits(x) & _SIGN_BIT))
    return x if x != x else result  # NaN in, NaN out (the clamp would turn it into ±1)


@jit(forceinline=True, cache=False)
def fast_tanh(x):
    """tanh x for every float64 x, branch-free, max error 0.84 ulp (measured); NaN gives NaN.

    tanh(−x) = −tanh(x) and tanh(±0) = ±0 exactly. The four stages are also exposed, so that a
    lane loop can run them as shorter loops.
    """
    r, r_tail, q = tanh_reduce(x)
    return tanh_finish(x, tanh_expm1(r, r_tail, q), tanh_small(x))


@jit
def reference_tanh(x):
    """:func:`fast_tanh`, bit for bit, compiled once and cached: the reference stepper's tanh.

    ``fast_tanh`` itself is inline-only (``cache=False``), so calling it from Python compiles it
    again in every process, 0.7 s before the first DEP step of every command.
    """
    return fast_tanh(x)


# --------------------------------------------------------------------------- acos

# acos by the method of fdlibm's e_acos.c (Sun Microsystems, 1993; freely redistributable): a
# rational approximation R(z) of asin on |x| <= 0.5 and the half-angle identities above, with
# fdlibm's coefficients. Only +, −, ×, ÷ and sqrt (no fused multiply-adds: LLVM does not contract
# without fast-math), so it rounds the same in Python-called compiled code, in every kernel and on
# every machine, unlike libm's acos (glibc picks an FMA variant at run time). < 1 ulp from the
# correctly rounded value (fdlibm's bound; tests/test_fastmath.py measures it against libm).
_ACOS_PIO2_HI = float.fromhex("0x1.921fb54442d18p+0")
_ACOS_PIO2_LO = float.fromhex("0x1.1a62633145c07p-54")
_ACOS_PI = float.fromhex("0x1.921fb54442d18p+1")
_PS0 = float.fromhex("0x1.5555555555555p-3")
_PS1 = float.fromhex("-0x1.4d61203eb6f7dp-2")
_PS2 = float.fromhex("0x1.9c1550e884455p-3")
_PS3 = float.fromhex("-0x1.48228b5688f3bp-5")
_PS4 = float.fromhex("0x1.9efe07501b288p-11")
_PS5 = float.fromhex("0x1.23de10dfdf709p-15")
_QS1 = float.fromhex("-0x1.33a271c8a2d4bp+1")
_QS2 = float.fromhex("0x1.02ae59c598ac8p+1")
_QS3 = float.fromhex("-0x1.6066c1b8d0159p-1")
_QS4 = float.fromhex("0x1.3b8c5b12e9282p-4")
_HIGH_WORD = -0x100000000  # 0xFFFFFFFF00000000 as an int64: keeps a double's upper 32 bits


@jit(forceinline=True, cache=False)
def _asin_ratio(z):
    """R(z) = p(z)/q(z), asin(x) ≈ x + x R(x²) (fdlibm's coefficients)."""
    p = z * (_PS0 + z * (_PS1 + z * (_PS2 + z * (_PS3 + z * (_PS4 + z * _PS5)))))
    q = 1.0 + z * (_QS1 + z * (_QS2 + z * (_QS3 + z * _QS4)))
    return p / q


@jit(forceinline=True, cache=False)
def fixed_acos(x):
    """arccos x [rad] for x in [−1, 1]; NaN outside (and for NaN). Inline-only, like fast_tanh."""
    ax = abs(x)
    if not ax <= 1.0:
        return math.nan
    if ax == 1.0:
        return 0.0 if x > 0.0 else _ACOS_PI + 2.0 * _ACOS_PIO2_LO
    if ax < 0.5:
        if ax <= 2.0**-57:
            return _ACOS_PIO2_HI + _ACOS_PIO2_LO
        return _ACOS_PIO2_HI - (x - (_ACOS_PIO2_LO - x * _asin_ratio(x * x)))
    if x < 0.0:
        z = (1.0 + x) * 0.5
        s = math.sqrt(z)
        w = _asin_ratio(z) * s - _ACOS_PIO2_LO
        return _ACOS_PI - 2.0 * (s + w)
    z = (1.0 - x) * 0.5
    s = math.sqrt(z)
    df = from_bits(as_bits(s) & _HIGH_WORD)
    c = (z - df * df) / (s + df)
    w = _asin_ratio(z) * s + c
    return 2.0 * (df + w)


@jit
def reference_acos(x):
    """:func:`fixed_acos`, compiled once and cached: the circle driver's arccos (eq 12)."""
    return fixed_acos(x)
