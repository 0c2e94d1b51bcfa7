"""Forward dynamics of a fixed-base chain of revolute joints, compiled: M(q) q̈ + b(q, q̇) = τ.

Why not ABA. For the arms here (n ≤ ~7) the composite-rigid-body algorithm (CRBA) for M, the
recursive Newton-Euler algorithm (RNEA, q̈ = 0) for b = C(q, q̇) q̇ + g(q), and an n × n Cholesky
solve cost about as much as the articulated-body algorithm, and each stage is checked on its own
against Pinocchio (``pin.crba``, ``pin.rnea``); q̈ is then checked against ``pin.aba`` to 1e-10.

Spatial vectors (angular; linear) in the base frame about its origin O, so that no transforms
between link frames are needed and every recursion is a plain sum. Joint i's world pose is
R_i = R_{i-1} Rj_i Rot(a_i, q_i), p_i = p_{i-1} + R_{i-1} o_i (Rodrigues, the project's sin/cos);
its motion subspace S_i = (z_i; p_i × z_i) with z_i = R_i a_i. Body i's inertia about O is
(m, h = m c, J = R Ī Rᵀ + m(|c|² 1 − c cᵀ)), acting on a motion (ω; v) as
(J ω + h × v; m v − h × ω). Then::

    V_i = V_{i-1} + S_i q̇_i                     A_i = A_{i-1} + (V_i ×m S_i) q̇_i,  A_{-1} = (0; −g)
    F_i = I_i A_i + V_i ×f I_i V_i              b_i = S_iᵀ Σ_{k ≥ i} F_k
    M_ij = S_iᵀ (Σ_{k ≥ j} I_k) S_j   (i ≤ j)   kinetic = ½ Σ V_iᵀ I_i V_i,  potential = −g·Σ h_i

with (ω; v) ×m (ω'; v') = (ω × ω'; ω × v' + v × ω') and (ω; v) ×f (n; f) = (ω × n + v × f; ω × f).
Every sum runs in a fixed order (no BLAS), as in every kernel of the project.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from dep_arm.numerics.fastmath import sin_cos
from dep_arm.numerics.jit import jit


class Scratch(NamedTuple):
    """Work arrays of one body with n joints (:func:`scratch`); the kernel allocates them once."""

    R: np.ndarray  # (n, 3, 3) joint frames' rotations
    p: np.ndarray  # (n, 3) joint origins [m]
    S: np.ndarray  # (n, 6) motion subspaces
    h: np.ndarray  # (n, 3) first moments m c [kg m]
    J: np.ndarray  # (n, 3, 3) rotational inertias about O [kg m²]
    V: np.ndarray  # (n, 6) body velocities
    A: np.ndarray  # (n, 6) body accelerations (bias)
    F: np.ndarray  # (n, 6) body forces, then their suffix sums
    M: np.ndarray  # (n, n) mass matrix, then its Cholesky factor
    b: np.ndarray  # (n,) bias torques
    rot: np.ndarray  # (3, 3) one joint's Rot(a, q)
    tmp: np.ndarray  # (3, 3)
    comp: np.ndarray  # (10,) a composite inertia: m, h (3), J (6: xx yy zz xy xz yz)
    f6: np.ndarray  # (6,) a spatial force


def scratch(n: int) -> Scratch:
    return Scratch(np.zeros((n, 3, 3)), np.zeros((n, 3)), np.zeros((n, 6)), np.zeros((n, 3)), np.zeros((n, 3, 3)),
                   np.zeros((n, 6)), np.zeros((n, 6)), np.zeros((n, 6)), np.zeros((n, n)), np.zeros(n),
                   np.zeros((3, 3)), np.zeros((3, 3)), np.zeros(10), np.zeros(6))


@jit
def _matmul3(A, B, out):
    for r in range(3):
        for c in range(3):
            out[r, c] = (A[r, 0] * B[0, c] + A[r, 1] * B[1, c]) + A[r, 2] * B[2, c]


@jit
def _rotation(axis, angle, out):
    """Rot(axis, angle) = 1 + sin K + (1 − cos) K² (Rodrigues), K the cross-product matrix of the unit axis."""
    s, c = sin_cos(angle)
    x, y, z = axis[0], axis[1], axis[2]
    t = 1.0 - c
    out[0, 0], out[0, 1], out[0, 2] = c + t * x * x, t * x * y - s * z, t * x * z + s * y
    out[1, 0], out[1, 1], out[1, 2] = t * x * y + s * z, c + t * y * y, t * y * z - s * x
    out[2, 0], out[2, 1], out[2, 2] = t * x * z - s * y, t * y * z + s * x, c + t * z * z


@jit
def place(body, q, s):
    """Joint poses, motion subspaces and body inertias about O at q (fills s.R, p, S, h, J)."""
    for i in range(q.shape[0]):
        o, Rj = body.joint_origin[i], body.joint_rot[i]
        if i == 0:
            for r in range(3):
                s.p[i, r] = o[r]
                for c in range(3):
                    s.tmp[r, c] = Rj[r, c]
        else:
            Rp = s.R[i - 1]
            for r in range(3):
                s.p[i, r] = s.p[i - 1, r] + ((Rp[r, 0] * o[0] + Rp[r, 1] * o[1]) + Rp[r, 2] * o[2])
            _matmul3(Rp, Rj, s.tmp)
        _rotation(body.joint_axis[i], q[i], s.rot)
        _matmul3(s.tmp, s.rot, s.R[i])
        R, a, p = s.R[i], body.joint_axis[i], s.p[i]
        zx = (R[0, 0] * a[0] + R[0, 1] * a[1]) + R[0, 2] * a[2]
        zy = (R[1, 0] * a[0] + R[1, 1] * a[1]) + R[1, 2] * a[2]
        zz = (R[2, 0] * a[0] + R[2, 1] * a[1]) + R[2, 2] * a[2]
        s.S[i, 0], s.S[i, 1], s.S[i, 2] = zx, zy, zz
        s.S[i, 3], s.S[i, 4], s.S[i, 5] = p[1] * zz - p[2] * zy, p[2] * zx - p[0] * zz, p[0] * zy - p[1] * zx
        m, k = body.mass[i], body.com[i]
        cx = p[0] + ((R[0, 0] * k[0] + R[0, 1] * k[1]) + R[0, 2] * k[2])
        cy = p[1] + ((R[1, 0] * k[0] + R[1, 1] * k[1]) + R[1, 2] * k[2])
        cz = p[2] + ((R[2, 0] * k[0] + R[2, 1] * k[1]) + R[2, 2] * k[2])
        s.h[i, 0], s.h[i, 1], s.h[i, 2] = m * cx, m * cy, m * cz
        _matmul3(R, body.inertia[i], s.tmp)  # R Ī, then (R Ī) Rᵀ
        c2 = (cx * cx + cy * cy) + cz * cz
        cv = (cx, cy, cz)
        for r in range(3):
            for c in range(3):
                shift = m * ((c2 if r == c else 0.0) - cv[r] * cv[c])
                s.J[i, r, c] = ((s.tmp[r, 0] * R[c, 0] + s.tmp[r, 1] * R[c, 1]) + s.tmp[r, 2] * R[c, 2]) + shift


@jit
def _apply_inertia(m, hx, hy, hz, J, w0, w1, w2, v0, v1, v2, out):
    """out = I (ω; v) = (J ω + h × v; m v − h × ω) for an inertia (m, h, J) about O."""
    out[0] = ((J[0, 0] * w0 + J[0, 1] * w1) + J[0, 2] * w2) + (hy * v2 - hz * v1)
    out[1] = ((J[1, 0] * w0 + J[1, 1] * w1) + J[1, 2] * w2) + (hz * v0 - hx * v2)
    out[2] = ((J[2, 0] * w0 + J[2, 1] * w1) + J[2, 2] * w2) + (hx * v1 - hy * v0)
    out[3] = m * v0 - (hy * w2 - hz * w1)
    out[4] = m * v1 - (hz * w0 - hx * w2)
    out[5] = m * v2 - (hx * w1 - hy * w0)


@jit
def mass_matrix(body, s):
    """M (n, n) [kg m²] into s.M from the placed bodies (CRBA over suffix sums of the inertias)."""
    n = s.M.shape[0]
    comp, Jc = s.comp, s.tmp
    for r in range(10):
        comp[r] = 0.0
    for r in range(3):
        for c in range(3):
            Jc[r, c] = 0.0
    for j in range(n - 1, -1, -1):
        comp[0] += body.mass[j]
        for r in range(3):
            comp[1 + r] += s.h[j, r]
            for c in range(3):
                Jc[r, c] += s.J[j, r, c]
        Sj = s.S[j]
        _apply_inertia(comp[0], comp[1], comp[2], comp[3], Jc, Sj[0], Sj[1], Sj[2], Sj[3], Sj[4], Sj[5], s.f6)
        for i in range(j + 1):
            Si = s.S[i]
            value = 0.0
            for r in range(6):
                value += Si[r] * s.f6[r]
            s.M[i, j] = value
            s.M[j, i] = value


@jit
def bias(body, qd, s):
    """b = C(q, q̇) q̇ + g(q) (n,) [N m] into s.b from the placed bodies (RNEA with q̈ = 0)."""
    n = qd.shape[0]
    g = body.gravity
    for i in range(n):
        Si = s.S[i]
        for r in range(6):
            s.V[i, r] = (0.0 if i == 0 else s.V[i - 1, r]) + Si[r] * qd[i]
        w0, w1, w2, v0, v1, v2 = s.V[i, 0], s.V[i, 1], s.V[i, 2], s.V[i, 3], s.V[i, 4], s.V[i, 5]
        # Ṡ_i q̇_i = (V_i ×m S_i) q̇_i
        d0 = (w1 * Si[2] - w2 * Si[1]) * qd[i]
        d1 = (w2 * Si[0] - w0 * Si[2]) * qd[i]
        d2 = (w0 * Si[1] - w1 * Si[0]) * qd[i]
        d3 = ((w1 * Si[5] - w2 * Si[4]) + (v1 * Si[2] - v2 * Si[1])) * qd[i]
        d4 = ((w2 * Si[3] - w0 * Si[5]) + (v2 * Si[0] - v0 * Si[2])) * qd[i]
        d5 = ((w0 * Si[4] - w1 * Si[3]) + (v0 * Si[1] - v1 * Si[0])) * qd[i]
        if i == 0:
            base = (0.0, 0.0, 0.0, -g[0], -g[1], -g[2])
        else:
            base = (s.A[i - 1, 0], s.A[i - 1, 1], s.A[i - 1, 2], s.A[i - 1, 3], s.A[i - 1, 4], s.A[i - 1, 5])
        s.A[i, 0], s.A[i, 1], s.A[i, 2] = base[0] + d0, base[1] + d1, base[2] + d2
        s.A[i, 3], s.A[i, 4], s.A[i, 5] = base[3] + d3, base[4] + d4, base[5] + d5
        m, hx, hy, hz, J = body.mass[i], s.h[i, 0], s.h[i, 1], s.h[i, 2], s.J[i]
        Ai = s.A[i]
        _apply_inertia(m, hx, hy, hz, J, Ai[0], Ai[1], Ai[2], Ai[3], Ai[4], Ai[5], s.F[i])
        _apply_inertia(m, hx, hy, hz, J, w0, w1, w2, v0, v1, v2, s.f6)  # momentum I V
        n0, n1, n2, f0, f1, f2 = s.f6[0], s.f6[1], s.f6[2], s.f6[3], s.f6[4], s.f6[5]
        s.F[i, 0] += (w1 * n2 - w2 * n1) + (v1 * f2 - v2 * f1)
        s.F[i, 1] += (w2 * n0 - w0 * n2) + (v2 * f0 - v0 * f2)
        s.F[i, 2] += (w0 * n1 - w1 * n0) + (v0 * f1 - v1 * f0)
        s.F[i, 3] += w1 * f2 - w2 * f1
        s.F[i, 4] += w2 * f0 - w0 * f2
        s.F[i, 5] += w0 * f1 - w1 * f0
    for i in range(n - 1, -1, -1):
        if i < n - 1:
            for r in range(6):
                s.F[i, r] += s.F[i + 1, r]
        value = 0.0
        for r in range(6):
            value += s.S[i, r] * s.F[i, r]
        s.b[i] = value


@jit
def solve_spd(M, rhs, out):
    """out = M⁻¹ rhs for a symmetric positive definite M (overwritten by its Cholesky factor L, M = L Lᵀ)."""
    n = rhs.shape[0]
    for j in range(n):
        d = M[j, j]
        for k in range(j):
            d -= M[j, k] * M[j, k]
        d = np.sqrt(d)
        M[j, j] = d
        for i in range(j + 1, n):
            v = M[i, j]
            for k in range(j):
                v -= M[i, k] * M[j, k]
            M[i, j] = v / d
    for i in range(n):  # L y = rhs
        v = rhs[i]
        for k in range(i):
            v -= M[i, k] * out[k]
        out[i] = v / M[i, i]
    for i in range(n - 1, -1, -1):  # Lᵀ x = y
        v = out[i]
        for k in range(i + 1, n):
            v -= M[k, i] * out[k]
        out[i] = v / M[i, i]


@jit
def accelerations(body, q, qd, tau, s, out):
    """q̈ (n,) [rad/s²] into out: M(q)⁻¹ (τ − b(q, q̇)), τ (n,) [N m] the joint torques."""
    place(body, q, s)
    mass_matrix(body, s)
    bias(body, qd, s)
    for i in range(q.shape[0]):
        s.b[i] = tau[i] - s.b[i]
    solve_spd(s.M, s.b, out)


@jit
def energies(body, q, qd, s):
    """(kinetic ½ q̇ᵀ M q̇, potential −g·Σ m c) [J] at (q, q̇)."""
    place(body, q, s)
    n = q.shape[0]
    kinetic, first = 0.0, np.zeros(3)
    V = np.zeros(6)
    for i in range(n):
        for r in range(6):
            V[r] += s.S[i, r] * qd[i]
        _apply_inertia(body.mass[i], s.h[i, 0], s.h[i, 1], s.h[i, 2], s.J[i], V[0], V[1], V[2], V[3], V[4], V[5],
                       s.f6)
        for r in range(6):
            kinetic += V[r] * s.f6[r]
        for r in range(3):
            first[r] += s.h[i, r]
    g = body.gravity
    return 0.5 * kinetic, -((g[0] * first[0] + g[1] * first[1]) + g[2] * first[2])


@jit
def ee_position(body, s, out):
    """End-effector position (3,) [m] in the base frame from the placed joints."""
    R, p, e = s.R[body.ee_joint], s.p[body.ee_joint], body.ee_offset
    for r in range(3):
        out[r] = p[r] + ((R[r, 0] * e[0] + R[r, 1] * e[1]) + R[r, 2] * e[2])
