"""Sums, dot products and norms in a fixed order: the only reductions inside the arithmetic contract.

Why this module exists. DEP is chaotic, so an answer (a hit step, a search step) is only the same on
every machine if every operation that feeds a DEP state, a driver output, a task error or a success
decision rounds the same way everywhere. Elementwise IEEE operations (+, −, ×, ÷, sqrt) do; a BLAS
dot product (``@``, ``np.dot``), ``np.linalg.norm``, ``np.sum`` and ``np.mean`` (pairwise, blocked
and vectorised by CPU) and libm's or numpy's transcendental functions (SIMD variants per CPU, e.g.
SVML on AVX-512) do not: measured on an Intel Xeon with AVX-512, ``v @ v`` differs in the last bit
from the left-to-right sum for 16 % of random 2-vectors. So every such reduction in the contract
modules is written here, as elementwise operations in a stated order, and
``tests/test_arithmetic_contract.py`` fails on any ``@``, ``np.dot``, ``linalg``, ``sum``, ``mean``,
``hypot`` or libm/numpy transcendental call in those modules.

What stays outside the contract, stated once: Pinocchio (``kinematics.Arm``: Eigen products and
libm sin/cos, built into its wheel), which gives the reference rollout's end-effector positions, and
the damped-least-squares search of the inverse kinematics (LAPACK, BLAS, Pinocchio). The reference
rollout's end-effector positions can therefore differ from the kernels' by ~1e-16 m, which decides
a reach or circle test only when a distance is within ~1e-16 of the tolerance (the kernel's claim is
then refused by the reference and the search goes on; not observed). The IK's answer becomes x0, so
it is made machine-independent: the search's answer (whose last bits did differ between an Intel
Xeon and an AMD Zen 2) is rounded to a 2^-30 rad grid and polished with this module's arithmetic on
the kernels' forward kinematics (``kinematics.ik.polish``); two machines can then disagree only when their
searches straddle a grid point (~1e-6 of starts). ``tests/golden_answers.json`` stores x0 bit for
bit, so such a difference is reported as what it is.

All functions take float64 arrays whose reduced axis is short (2-3 entries, or a circle window).
"""

from __future__ import annotations

import math

import numpy as np


def dot(a, b) -> float:
    """Σ a_i b_i, summed left to right (a, b: 1-D, the same length)."""
    a = np.asarray(a, dtype=np.float64)
    b = np.asarray(b, dtype=np.float64)
    total = 0.0
    for i in range(a.shape[0]):
        total = total + float(a[i]) * float(b[i])
    return total


def norm(v) -> float:
    """|v|: the square root of its squares summed left to right."""
    return math.sqrt(dot(v, v))


def row_dots(A, b) -> np.ndarray:
    """Σ_j A_ij b_j for each row i of A (N, m), each row summed left to right: shape (N,)."""
    A = np.asarray(A, dtype=np.float64)
    b = np.asarray(b, dtype=np.float64)
    total = A[:, 0] * b[0]
    for j in range(1, A.shape[1]):
        total = total + A[:, j] * b[j]
    return total


def row_norms(A) -> np.ndarray:
    """|A_i| for each row of A (N, m), its squares summed left to right: shape (N,)."""
    A = np.asarray(A, dtype=np.float64)
    total = A[:, 0] * A[:, 0]
    for j in range(1, A.shape[1]):
        total = total + A[:, j] * A[:, j]
    return np.sqrt(total)


def matvec(A, v) -> np.ndarray:
    """A v for A (m, k), each entry's products summed left to right: shape (m,)."""
    return row_dots(A, v)


def matmul(A, B) -> np.ndarray:
    """A B for A (m, k) and B (k, p), each entry's products summed left to right: shape (m, p)."""
    A = np.asarray(A, dtype=np.float64)
    B = np.asarray(B, dtype=np.float64)
    out = np.outer(A[:, 0], B[0])
    for j in range(1, A.shape[1]):
        out = out + np.outer(A[:, j], B[j])
    return out


def window_means(values, window: int) -> np.ndarray:
    """Mean of every run of ``window`` consecutive values, oldest first: shape (N − window + 1,).

    Entry i is (values[i] + values[i+1] + … + values[i+window−1]) / window, summed left to right
    (the order the kernels' scalar engine uses).
    """
    values = np.asarray(values, dtype=np.float64)
    count = values.shape[0] - window + 1
    if count <= 0:
        return np.empty(0)
    total = values[:count].copy()
    for j in range(1, window):
        total = total + values[j : j + count]
    return total / window


def solve3(A, b) -> np.ndarray:
    """x with A x = b for a 3×3 A, by Cramer's rule with every product in a fixed order (no LAPACK).

    For the small, well-conditioned damped systems of the IK polish; not a general solver.
    """
    A = np.asarray(A, dtype=np.float64)
    b = np.asarray(b, dtype=np.float64)

    def det(m):
        return ((m[0, 0] * (m[1, 1] * m[2, 2] - m[1, 2] * m[2, 1])
                 - m[0, 1] * (m[1, 0] * m[2, 2] - m[1, 2] * m[2, 0]))
                + m[0, 2] * (m[1, 0] * m[2, 1] - m[1, 1] * m[2, 0]))

    d = det(A)
    x = np.empty(3)
    for i in range(3):
        M = A.copy()
        M[:, i] = b
        x[i] = det(M) / d
    return x
