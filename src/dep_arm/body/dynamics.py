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
    """Work arrays of one body with n joints (:func:`scratch`); the kernel allocates them once.
    Everything is indexed in place, never sliced: a slice of an array is a new reference, and
    its reference counting (atomic) cost more than the arithmetic."""

    R: np.ndarray  # (n, 3, 3) joint frames' rotations
    p: np.ndarray  # (n, 3) joint origins [m]
    S: np.ndarray  # (n, 6) motion subspaces
    h: np.ndarray  # (n, 3) first moments m c [kg m]
    J: np.ndarray  # (n + 1, 3, 3) rotational inertias about O [kg m²]; row n: a composite's
    V: np.ndarray  # (n, 6) body velocities
    A: np.ndarray  # (n, 6) body accelerations (bias)
    F: np.ndarray  # (n + 1, 6) body forces, then their suffix sums; row n: one spatial force
    M: np.ndarray  # (n, n) mass matrix, then its Cholesky factor
    b: np.ndarray  # (n,) bias torques
    rot: np.ndarray  # (3, 3) one joint's Rot(a, q)
    tmp: np.ndarray  # (3, 3)
    comp: np.ndarray  # (4,) a composite inertia's m, h


def scratch(n: int) -> Scratch:
    return Scratch(np.zeros((n, 3, 3)), np.zeros((n, 3)), np.zeros((n, 6)), np.zeros((n, 3)), np.zeros((n + 1, 3, 3)),
                   np.zeros((n, 6)), np.zeros((n, 6)), np.zeros((n + 1, 6)), np.zeros((n, n)), np.zeros(n),
                   np.zeros((3, 3)), np.zeros((3, 3)), np.zeros(4))


@jit(forceinline=True, cache=False)
def _rotation(body, i, angle, out):
    """Rot(a_i, angle) = 1 + sin K + (1 − cos) K² (Rodrigues), K the cross-product matrix of joint i's unit axis."""
    s, c = sin_cos(angle)
    x, y, z = body.joint_axis[i, 0], body.joint_axis[i, 1], body.joint_axis[i, 2]
    t = 1.0 - c
    out[0, 0], out[0, 1], out[0, 2] = c + t * x * x, t * x * y - s * z, t * x * z + s * y
    out[1, 0], out[1, 1], out[1, 2] = t * x * y + s * z, c + t * y * y, t * y * z - s * x
    out[2, 0], out[2, 1], out[2, 2] = t * x * z - s * y, t * y * z + s * x, c + t * z * z


@jit(forceinline=True, cache=False)
def place(body, q, s):
    """Joint poses, motion subspaces and body inertias about O at q (fills s.R, p, S, h, J[:n])."""
    for i in range(q.shape[0]):
        for r in range(3):  # tmp = R_{i-1} Rj_i, p_i = p_{i-1} + R_{i-1} o_i
            if i == 0:
                s.p[i, r] = body.joint_origin[i, r]
                for c in range(3):
                    s.tmp[r, c] = body.joint_rot[i, r, c]
            else:
                s.p[i, r] = s.p[i - 1, r] + ((s.R[i - 1, r, 0] * body.joint_origin[i, 0]
                                              + s.R[i - 1, r, 1] * body.joint_origin[i, 1])
                                             + s.R[i - 1, r, 2] * body.joint_origin[i, 2])
                for c in range(3):
                    s.tmp[r, c] = ((s.R[i - 1, r, 0] * body.joint_rot[i, 0, c]
                                    + s.R[i - 1, r, 1] * body.joint_rot[i, 1, c])
                                   + s.R[i - 1, r, 2] * body.joint_rot[i, 2, c])
        _rotation(body, i, q[i], s.rot)
        for r in range(3):
            for c in range(3):
                s.R[i, r, c] = (s.tmp[r, 0] * s.rot[0, c] + s.tmp[r, 1] * s.rot[1, c]) + s.tmp[r, 2] * s.rot[2, c]
        a0, a1, a2 = body.joint_axis[i, 0], body.joint_axis[i, 1], body.joint_axis[i, 2]
        zx = (s.R[i, 0, 0] * a0 + s.R[i, 0, 1] * a1) + s.R[i, 0, 2] * a2
        zy = (s.R[i, 1, 0] * a0 + s.R[i, 1, 1] * a1) + s.R[i, 1, 2] * a2
        zz = (s.R[i, 2, 0] * a0 + s.R[i, 2, 1] * a1) + s.R[i, 2, 2] * a2
        px, py, pz = s.p[i, 0], s.p[i, 1], s.p[i, 2]
        s.S[i, 0], s.S[i, 1], s.S[i, 2] = zx, zy, zz
        s.S[i, 3], s.S[i, 4], s.S[i, 5] = py * zz - pz * zy, pz * zx - px * zz, px * zy - py * zx
        m, k0, k1, k2 = body.mass[i], body.com[i, 0], body.com[i, 1], body.com[i, 2]
        cx = px + ((s.R[i, 0, 0] * k0 + s.R[i, 0, 1] * k1) + s.R[i, 0, 2] * k2)
        cy = py + ((s.R[i, 1, 0] * k0 + s.R[i, 1, 1] * k1) + s.R[i, 1, 2] * k2)
        cz = pz + ((s.R[i, 2, 0] * k0 + s.R[i, 2, 1] * k1) + s.R[i, 2, 2] * k2)
        s.h[i, 0], s.h[i, 1], s.h[i, 2] = m * cx, m * cy, m * cz
        for r in range(3):  # tmp = R Ī, then J = (R Ī) Rᵀ + m (|c|² 1 − c cᵀ)
            for c in range(3):
                s.tmp[r, c] = ((s.R[i, r, 0] * body.inertia[i, 0, c] + s.R[i, r, 1] * body.inertia[i, 1, c])
                               + s.R[i, r, 2] * body.inertia[i, 2, c])
        c2 = (cx * cx + cy * cy) + cz * cz
        for r in range(3):
            cr = cx if r == 0 else (cy if r == 1 else cz)
            for c in range(3):
                cc = cx if c == 0 else (cy if c == 1 else cz)
                shift = m * ((c2 if r == c else 0.0) - cr * cc)
                s.J[i, r, c] = ((s.tmp[r, 0] * s.R[i, c, 0] + s.tmp[r, 1] * s.R[i, c, 1])
                                + s.tmp[r, 2] * s.R[i, c, 2]) + shift


@jit(forceinline=True, cache=False)
def _apply_inertia(m, hx, hy, hz, J, k, w0, w1, w2, v0, v1, v2, out, o):
    """out[o] = I (ω; v) = (J ω + h × v; m v − h × ω) for an inertia (m, h, J[k]) about O."""
    out[o, 0] = ((J[k, 0, 0] * w0 + J[k, 0, 1] * w1) + J[k, 0, 2] * w2) + (hy * v2 - hz * v1)
    out[o, 1] = ((J[k, 1, 0] * w0 + J[k, 1, 1] * w1) + J[k, 1, 2] * w2) + (hz * v0 - hx * v2)
    out[o, 2] = ((J[k, 2, 0] * w0 + J[k, 2, 1] * w1) + J[k, 2, 2] * w2) + (hx * v1 - hy * v0)
    out[o, 3] = m * v0 - (hy * w2 - hz * w1)
    out[o, 4] = m * v1 - (hz * w0 - hx * w2)
    out[o, 5] = m * v2 - (hx * w1 - hy * w0)


@jit(forceinline=True, cache=False)
def mass_matrix(body, s):
    """M (n, n) [kg m²] into s.M from the placed bodies (CRBA over suffix sums of the inertias)."""
    n = s.M.shape[0]
    for r in range(4):
        s.comp[r] = 0.0
    for r in range(3):
        for c in range(3):
            s.J[n, r, c] = 0.0
    for j in range(n - 1, -1, -1):
        s.comp[0] += body.mass[j]
        for r in range(3):
            s.comp[1 + r] += s.h[j, r]
            for c in range(3):
                s.J[n, r, c] += s.J[j, r, c]
        _apply_inertia(s.comp[0], s.comp[1], s.comp[2], s.comp[3], s.J, n,
                       s.S[j, 0], s.S[j, 1], s.S[j, 2], s.S[j, 3], s.S[j, 4], s.S[j, 5], s.F, n)
        for i in range(j + 1):
            value = 0.0
            for r in range(6):
                value += s.S[i, r] * s.F[n, r]
            s.M[i, j] = value
            s.M[j, i] = value


@jit(forceinline=True, cache=False)
def bias(body, qd, s):
    """b = C(q, q̇) q̇ + g(q) (n,) [N m] into s.b from the placed bodies (RNEA with q̈ = 0)."""
    n = qd.shape[0]
    g = body.gravity
    for i in range(n):
        for r in range(6):
            s.V[i, r] = (0.0 if i == 0 else s.V[i - 1, r]) + s.S[i, r] * qd[i]
        w0, w1, w2, v0, v1, v2 = s.V[i, 0], s.V[i, 1], s.V[i, 2], s.V[i, 3], s.V[i, 4], s.V[i, 5]
        S0, S1, S2, S3, S4, S5 = s.S[i, 0], s.S[i, 1], s.S[i, 2], s.S[i, 3], s.S[i, 4], s.S[i, 5]
        # Ṡ_i q̇_i = (V_i ×m S_i) q̇_i
        d0 = (w1 * S2 - w2 * S1) * qd[i]
        d1 = (w2 * S0 - w0 * S2) * qd[i]
        d2 = (w0 * S1 - w1 * S0) * qd[i]
        d3 = ((w1 * S5 - w2 * S4) + (v1 * S2 - v2 * S1)) * qd[i]
        d4 = ((w2 * S3 - w0 * S5) + (v2 * S0 - v0 * S2)) * qd[i]
        d5 = ((w0 * S4 - w1 * S3) + (v0 * S1 - v1 * S0)) * qd[i]
        if i == 0:
            s.A[i, 0], s.A[i, 1], s.A[i, 2] = d0, d1, d2
            s.A[i, 3], s.A[i, 4], s.A[i, 5] = -g[0] + d3, -g[1] + d4, -g[2] + d5
        else:
            s.A[i, 0], s.A[i, 1], s.A[i, 2] = s.A[i - 1, 0] + d0, s.A[i - 1, 1] + d1, s.A[i - 1, 2] + d2
            s.A[i, 3], s.A[i, 4], s.A[i, 5] = s.A[i - 1, 3] + d3, s.A[i - 1, 4] + d4, s.A[i - 1, 5] + d5
        m, hx, hy, hz = body.mass[i], s.h[i, 0], s.h[i, 1], s.h[i, 2]
        _apply_inertia(m, hx, hy, hz, s.J, i, s.A[i, 0], s.A[i, 1], s.A[i, 2], s.A[i, 3], s.A[i, 4], s.A[i, 5],
                       s.F, i)
        _apply_inertia(m, hx, hy, hz, s.J, i, w0, w1, w2, v0, v1, v2, s.F, n)  # momentum I V
        n0, n1, n2, f0, f1, f2 = s.F[n, 0], s.F[n, 1], s.F[n, 2], s.F[n, 3], s.F[n, 4], s.F[n, 5]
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


@jit(forceinline=True, cache=False)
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


@jit(forceinline=True, cache=False)
def accelerations(body, q, qd, tau, s, out):
    """q̈ (n,) [rad/s²] into out: M(q)⁻¹ (τ − b(q, q̇)), τ (n,) [N m] the joint torques."""
    place(body, q, s)
    mass_matrix(body, s)
    bias(body, qd, s)
    for i in range(q.shape[0]):
        s.b[i] = tau[i] - s.b[i]
    solve_spd(s.M, s.b, out)


@jit
def forward_dynamics(body, q, qd, tau, s, out):
    """:func:`accelerations` for Python callers (tests, the bench), compiled once and cached."""
    accelerations(body, q, qd, tau, s, out)


@jit
def joint_inertias(body, q):
    """The mass matrix's diagonal (n,) [kg m²] at q: each joint's inertia with the others locked."""
    n = q.shape[0]
    s = Scratch(np.zeros((n, 3, 3)), np.zeros((n, 3)), np.zeros((n, 6)), np.zeros((n, 3)), np.zeros((n + 1, 3, 3)),
                np.zeros((n, 6)), np.zeros((n, 6)), np.zeros((n + 1, 6)), np.zeros((n, n)), np.zeros(n),
                np.zeros((3, 3)), np.zeros((3, 3)), np.zeros(4))
    place(body, q, s)
    mass_matrix(body, s)
    out = np.zeros(n)
    for i in range(n):
        out[i] = s.M[i, i]
    return out


@jit
def bias_torques(body, q, qd, s):
    """:func:`bias` at (q, q̇) into s.b, for Python callers; leaves the bodies placed."""
    place(body, q, s)
    bias(body, qd, s)


@jit
def energies(body, q, qd, s):
    """(kinetic ½ q̇ᵀ M q̇, potential −g·Σ m c) [J] at (q, q̇); leaves the bodies placed."""
    place(body, q, s)
    n = q.shape[0]
    kinetic, h0, h1, h2 = 0.0, 0.0, 0.0, 0.0
    for i in range(n):
        for r in range(6):
            s.V[i, r] = (0.0 if i == 0 else s.V[i - 1, r]) + s.S[i, r] * qd[i]
        _apply_inertia(body.mass[i], s.h[i, 0], s.h[i, 1], s.h[i, 2], s.J, i,
                       s.V[i, 0], s.V[i, 1], s.V[i, 2], s.V[i, 3], s.V[i, 4], s.V[i, 5], s.F, n)
        for r in range(6):
            kinetic += s.V[i, r] * s.F[n, r]
        h0, h1, h2 = h0 + s.h[i, 0], h1 + s.h[i, 1], h2 + s.h[i, 2]
    g = body.gravity
    return 0.5 * kinetic, -((g[0] * h0 + g[1] * h1) + g[2] * h2)


@jit(forceinline=True, cache=False)
def ee_position(body, s, out, o):
    """End-effector position [m] in the base frame into out[o] (3,), from the placed joints."""
    j = body.ee_joint
    for r in range(3):
        out[o, r] = s.p[j, r] + ((s.R[j, r, 0] * body.ee_offset[0] + s.R[j, r, 1] * body.ee_offset[1])
                                 + s.R[j, r, 2] * body.ee_offset[2])
