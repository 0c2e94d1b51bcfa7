"""The structures every engine entry point takes, unpacked into what compiled code needs.

Callers hand an engine the objects the rest of dep_arm uses — DEP parameters
(:class:`~dep_arm.params.DepParams`), the joint range (:class:`~dep_arm.drivers.JointRange`) and
the kinematic chain (:class:`~dep_arm.kinematics.chain.KinematicChain`) — never long positional
lists; the compiled kernels behind the entry points take the plain floats and arrays these give.
Nothing here imports numba.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from dep_arm.errors import ParameterError


class DepConstants(NamedTuple):
    """DepParams as compiled code takes them (a kernel may take the tuple whole or unpacked)."""

    tau: float
    kappa: float
    rho: float
    h: float
    c_reset: bool


def dep_constants(dep) -> DepConstants:
    """(τ, κ, ρ, h, c_reset) of DEP parameters (a DepParams, or anything with those attributes)."""
    try:
        return DepConstants(float(dep.tau), float(dep.kappa), float(dep.rho), float(dep.h), bool(dep.c_reset))
    except AttributeError:
        raise ParameterError("dep", type(dep).__name__, "must be DEP parameters (dep_arm.params.DepParams)") from None


def joint_arrays(joints) -> tuple[np.ndarray, np.ndarray]:
    """(centre, half_range) [rad] of a JointRange: θ = centre + half_range · y (eq 11)."""
    try:
        return joints.centre, joints.half_range
    except AttributeError:
        raise ParameterError("joints", type(joints).__name__, "must be a dep_arm.drivers.JointRange") from None


def chain_arrays(chain) -> tuple[np.ndarray, ...]:
    """(joint_origin, joint_rot, joint_axis, joint_index, ee_offset) of a KinematicChain (or of
    such a 5-tuple of arrays, as the engine tests build chains by hand)."""
    arrays = tuple(getattr(chain, "arrays", chain))
    if len(arrays) != 5:
        raise ParameterError("chain", type(chain).__name__, "must be a dep_arm.kinematics.chain.KinematicChain")
    return arrays
