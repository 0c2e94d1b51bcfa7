"""The compiled DEP step (eqs 6-8): the scalar kernels' one copy of :func:`dep_arm.dep.dep_step`.

The scalar search engine (:mod:`dep_arm.engine.scalar`), the null models' kernel
(:mod:`dep_arm.engine.null_models`), the body's controller (:mod:`dep_arm.body.kernel`) and,
through the scalar engine, its coverage kernel all learn, normalise and act through these
functions, in place on preallocated arrays. Each performs the reference's IEEE operations in its
order (:mod:`dep_arm.dep`'s "Rounding"): the C update elementwise as written, ‖C‖² summed in
row-major order, each row of Ĉx summed left to right, the project's tanh; so a kernel built from
them is the reference stepper bit for bit (tested).

The pieces are separate because the rules differ in which they use: the null models' frozen C
only normalises and acts, their Hebbian rule has its own C update, the body's dep.cpp variant
normalises each row. The SIMD engine keeps its own lane-wise step (``engine.simd.stages``): its
loops run over lanes, not over one state, and it is tested equal to this one.

Inlined into every kernel (``forceinline``), so calling them costs no more than writing them out;
numba's cache does not see inlined helpers, which is why this file is in ``KERNEL_SOURCES``.
"""

from __future__ import annotations

import math

from dep_arm.numerics.fastmath import fast_tanh
from dep_arm.numerics.jit import jit


@jit(forceinline=True, cache=False)
def learn(C, chi, v, tau):
    """Eq 8 in place: C_ij ← C_ij + (χ_i v_j − C_ij) / τ (DEP: χ the newer velocity, v the older)."""
    n = chi.shape[0]
    for i in range(n):
        for j in range(n):
            C[i, j] = C[i, j] + (chi[i] * v[j] - C[i, j]) / tau


@jit(forceinline=True, cache=False)
def normalise(C, C_hat, kappa, rho):
    """Eq 6 into C_hat: Ĉ = κ C / (‖C‖_F + ρ), ‖C‖² summed row-major as ``dep.frobenius``."""
    n = C.shape[0]
    total = 0.0
    for i in range(n):
        for j in range(n):
            total += C[i, j] * C[i, j]
    scale = math.sqrt(total) + rho
    for i in range(n):
        for j in range(n):
            C_hat[i, j] = kappa * C[i, j] / scale


@jit(forceinline=True, cache=False)
def _bias(h, i):
    """Neuron i's bias: h itself if it is one number for all, else h[i]."""
    if isinstance(h, float):  # resolved when numba compiles, per type of h
        return h
    return h[i]


@jit(forceinline=True, cache=False)
def activate(C_hat, x, h, y):
    """Eq 7 into y: y_i = tanh(Σ_j Ĉ_ij x_j + h_i), each row summed left to right from 0.0; h a
    float (one bias for all) or (n,)."""
    n = x.shape[0]
    for i in range(n):
        z = 0.0
        for j in range(n):
            z = z + C_hat[i, j] * x[j]
        y[i] = fast_tanh(z + _bias(h, i))


@jit(forceinline=True, cache=False)
def shift(x_prev, x, x_next, y):
    """The short circuit closes: x^{t−1} ← x^t, x^t ← x^{t+1}, x^{t+1} ← y."""
    for i in range(x.shape[0]):
        x_prev[i] = x[i]
        x[i] = x_next[i]
        x_next[i] = y[i]


@jit(forceinline=True, cache=False)
def dep_step(x_prev, x, x_next, C, C_hat, y, tau, kappa, rho, h):
    """One step of :func:`dep_arm.dep.dep_step` in place: eq 8 on C, eq 6 into C_hat, eq 7 into y,
    then the shift; h is one bias for all neurons or (n,) of them.

    Until they are overwritten, y holds the newer velocity χ = x^{t+1} − x^t and x_prev the older
    v = x^t − x^{t−1} (eq 7 writes y, the shift x_prev), so the step needs no work arrays.
    """
    for i in range(x.shape[0]):
        y[i] = x_next[i] - x[i]
        x_prev[i] = x[i] - x_prev[i]
    learn(C, y, x_prev, tau)
    normalise(C, C_hat, kappa, rho)
    activate(C_hat, x_next, h, y)
    shift(x_prev, x, x_next, y)
