"""Forward kinematics of every lane, in the kernels' form of the chain (see the package docstring)."""

from __future__ import annotations

import numpy as np

from dep_arm.numerics.jit import jit
from dep_arm.errors import ParameterError
from dep_arm.numerics.fixed_order import dot, matmul, matvec, norm
from dep_arm.numerics.fastmath import fma
from dep_arm.engine.simd.inputs import _array
from dep_arm.engine.simd.lanes import LANES


@jit(forceinline=True, cache=False)
def _forward_kinematics(S, cos_row, sin_row, fk, chain):
    """End-effector position of every lane into rows fk … fk + 2 (see the package docstring).

    The joints are applied last to first, to the tip vector and then to the vector so far. While
    they only turn (``turn_only``), the vector's z is the same in every lane: it stays a scalar,
    summed in the same order as the general joints would, until a general joint needs its row.
    """
    joint_index, G, B, w_tip, turn_only = chain
    m = joint_index.shape[0]
    w2 = w_tip[2]
    z_in_row = False
    for lane in range(LANES):
        S[fk, lane] = w_tip[0]
        S[fk + 1, lane] = w_tip[1]
    for j in range(m - 1, -1, -1):
        cr, sr = cos_row + joint_index[j], sin_row + joint_index[j]
        b0, b1, b2 = B[j, 0], B[j, 1], B[j, 2]
        if turn_only[j]:  # G_j = I: its products are exact, so this rounds as the general case
            for lane in range(LANES):
                co, si = S[cr, lane], S[sr, lane]
                w0, w1 = S[fk, lane], S[fk + 1, lane]
                S[fk, lane] = fma(co, w0, -(si * w1)) + b0
                S[fk + 1, lane] = fma(si, w0, co * w1) + b1
            if z_in_row:
                for lane in range(LANES):
                    S[fk + 2, lane] = S[fk + 2, lane] + b2
            else:
                w2 = w2 + b2
            continue
        if not z_in_row:
            for lane in range(LANES):
                S[fk + 2, lane] = w2
            z_in_row = True
        g00, g01, g02 = G[j, 0, 0], G[j, 0, 1], G[j, 0, 2]
        g10, g11, g12 = G[j, 1, 0], G[j, 1, 1], G[j, 1, 2]
        g20, g21, g22 = G[j, 2, 0], G[j, 2, 1], G[j, 2, 2]
        for lane in range(LANES):
            co, si = S[cr, lane], S[sr, lane]
            w0, w1, w2_lane = S[fk, lane], S[fk + 1, lane], S[fk + 2, lane]
            u0 = fma(co, w0, -(si * w1))
            u1 = fma(si, w0, co * w1)
            S[fk, lane] = fma(g00, u0, fma(g01, u1, fma(g02, w2_lane, b0)))
            S[fk + 1, lane] = fma(g10, u0, fma(g11, u1, fma(g12, w2_lane, b1)))
            S[fk + 2, lane] = fma(g20, u0, fma(g21, u1, fma(g22, w2_lane, b2)))
    if not z_in_row:
        for lane in range(LANES):
            S[fk + 2, lane] = w2


def _chain_in_axis_frames(joint_origin, joint_rot, joint_axis, joint_index, ee_offset):
    """The kernels' FK form: (joint_index, G (m, 3, 3), B (m, 3), w_tip (3,), turn_only (m,))."""
    joint_origin = np.asarray(joint_origin, dtype=np.float64).reshape(-1, 3)
    joint_rot = np.asarray(joint_rot, dtype=np.float64).reshape(-1, 3, 3)
    joint_axis = np.asarray(joint_axis, dtype=np.float64).reshape(-1, 3)
    joint_index = _array(joint_index, np.int64).reshape(-1)
    ee_offset = np.asarray(ee_offset, dtype=np.float64).reshape(3)
    m = joint_index.shape[0]
    if not (joint_origin.shape[0] == joint_rot.shape[0] == joint_axis.shape[0] == m):
        raise ParameterError("chain arrays", (joint_origin.shape, joint_rot.shape, joint_axis.shape, joint_index.shape),
                             "must describe the same number of joints m: (m, 3), (m, 3, 3), (m, 3), (m,)")
    # Every product and norm in a fixed order (dep_arm.numerics.fixed_order): these constants are the FK.
    Q = np.empty((m, 3, 3))
    for j in range(m):
        a = joint_axis[j] / norm(joint_axis[j])
        helper = np.array([1.0, 0.0, 0.0]) if abs(a[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
        e0 = helper - dot(helper, a) * a
        e0 /= norm(e0)
        Q[j] = np.column_stack([e0, np.cross(a, e0), a])
    G = np.empty((m, 3, 3))
    B = np.empty((m, 3))
    for j in range(m):
        if j == 0:
            G[j] = matmul(joint_rot[0], Q[0])
            B[j] = joint_origin[0]
        else:
            G[j] = matmul(matmul(Q[j - 1].T, joint_rot[j]), Q[j])
            B[j] = matvec(Q[j - 1].T, joint_origin[j])
    w_tip = matvec(Q[m - 1].T, ee_offset) if m else ee_offset.copy()
    # turn_only[j]: G_j = I, the joint only turns the vector about its axis before B_j is added
    # (every joint of a planar arm after the first; the first too when it is the base's z).
    turn_only = np.array([np.array_equal(g, np.eye(3)) for g in G], dtype=np.bool_)
    return joint_index, G, B, _array(w_tip), turn_only
