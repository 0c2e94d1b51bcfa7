"""Fast forward kinematics for search kernels: the ee's joint chain as plain float64 arrays.

Pinocchio has no batched FK (ECOSYSTEM.md), so the search kernels evaluate the chain themselves.
:class:`KinematicChain` is read off the Pinocchio model of an :class:`~dep_arm.kinematics.arm.Arm`
and :func:`chain_position` is tested equal to :meth:`Arm.fk` to 1e-12.

FK rule, chain joints j = 0 … m-1 from the base to the ee frame's parent joint::

    p = ee_offset
    for j = m-1 down to 0:
        p = joint_origin[j] + joint_rot[j] @ Rot(joint_axis[j], θ[joint_index[j]]) @ p

with Rot by Rodrigues' formula. :func:`chain_position_reference` is that rule in numpy.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numpy as np

from dep_arm.numerics.jit import jit
from dep_arm.errors import ParameterError
from dep_arm.numerics.fixed_order import matvec, row_norms
from dep_arm.numerics.fastmath import SIN_COS_MAX_ARGUMENT, sin_cos


@dataclass(frozen=True, eq=False)
class KinematicChain:
    """The joints between the base and the ee frame, as read-only C-contiguous float64 arrays.

    Attributes:
        joint_origin: (m, 3) [m] translation of chain joint j's placement in its parent joint's frame.
        joint_rot: (m, 3, 3) rotation of that placement.
        joint_axis: (m, 3) unit rotation axis of chain joint j in its own frame.
        joint_index: (m,) int64, the index into θ (the arm's joint order) of the angle driving joint j.
        ee_offset: (3,) [m] the ee frame's position in the frame of its parent joint (chain joint m-1).
        n_joints: length of θ, the arm's number of actuated joints (>= m: joints below the ee
            frame move nothing here).
    """

    joint_origin: np.ndarray
    joint_rot: np.ndarray
    joint_axis: np.ndarray
    joint_index: np.ndarray
    ee_offset: np.ndarray
    n_joints: int

    def __post_init__(self) -> None:
        for f in fields(self):
            if f.name == "n_joints":
                continue
            dtype = np.int64 if f.name == "joint_index" else np.float64
            value = np.array(getattr(self, f.name), dtype=dtype, order="C")
            value.setflags(write=False)
            object.__setattr__(self, f.name, value)
        m = self.joint_index.shape[0]
        shapes = {"joint_origin": (m, 3), "joint_rot": (m, 3, 3), "joint_axis": (m, 3), "ee_offset": (3,)}
        for name, shape in shapes.items():
            if getattr(self, name).shape != shape:
                raise ParameterError(name, getattr(self, name).shape, f"must have shape {shape} for {m} chain joints")
        if m and not (0 <= self.joint_index.min() and self.joint_index.max() < self.n_joints):
            raise ParameterError("joint_index", self.joint_index, f"must index θ of length {self.n_joints}")
        if not np.allclose(row_norms(self.joint_axis), 1.0, rtol=0, atol=1e-12):
            raise ParameterError("joint_axis", self.joint_axis, "rows must be unit vectors")

    @classmethod
    def from_arm(cls, arm) -> KinematicChain:
        """The chain from the world to `arm`'s ee frame, read off its Pinocchio model."""
        model = arm.model
        frame = model.frames[arm.ee_frame_id]
        path, j = [], frame.parentJoint
        while j != 0:
            path.append(j)
            j = model.parents[j]
        path.reverse()
        return cls(
            joint_origin=np.array([model.jointPlacements[j].translation for j in path]).reshape(-1, 3),
            joint_rot=np.array([model.jointPlacements[j].rotation for j in path]).reshape(-1, 3, 3),
            # Arm.axes is in the arm's joint order, Pinocchio joint id − 1.
            joint_axis=np.array([arm.axes[arm.joint_names.index(model.names[j])] for j in path]).reshape(-1, 3),
            joint_index=np.array([arm.joint_names.index(model.names[j]) for j in path], dtype=np.int64),
            ee_offset=frame.placement.translation,
            n_joints=arm.n_joints,
        )

    @property
    def arrays(self) -> tuple[np.ndarray, ...]:
        """(joint_origin, joint_rot, joint_axis, joint_index, ee_offset): the kernel's arguments."""
        return self.joint_origin, self.joint_rot, self.joint_axis, self.joint_index, self.ee_offset

    @property
    def base_axis(self) -> tuple[np.ndarray, np.ndarray]:
        """Origin (3,) [m] and unit world direction (3,) of chain joint 0's axis."""
        return self.joint_origin[0].copy(), matvec(self.joint_rot[0], self.joint_axis[0])

    def position(self, theta) -> np.ndarray:
        """ee world position (3,) [m] at joint angles θ (n_joints,) [rad]."""
        theta = np.ascontiguousarray(theta, dtype=np.float64)
        if theta.shape != (self.n_joints,):
            raise ParameterError("theta", theta.shape, f"must have shape ({self.n_joints},) [rad]")
        out = np.empty(3)
        chain_position(theta, *self.arrays, out)
        return out

    def positions(self, thetas) -> np.ndarray:
        """ee world positions (N, 3) [m] at joint angles θ (N, n_joints) [rad]."""
        thetas = np.ascontiguousarray(thetas, dtype=np.float64)
        if thetas.ndim != 2 or thetas.shape[1] != self.n_joints:
            raise ParameterError("thetas", thetas.shape, f"must have shape (N, {self.n_joints}) [rad]")
        out = np.empty((thetas.shape[0], 3))
        _chain_positions(thetas, *self.arrays, out)
        return out


def rotation(axis: np.ndarray, angle: float) -> np.ndarray:
    """Rotation matrix (3, 3) by `angle` [rad] about unit `axis` (3,): Rodrigues' formula."""
    k = np.array([[0.0, -axis[2], axis[1]], [axis[2], 0.0, -axis[0]], [-axis[1], axis[0], 0.0]])
    return np.eye(3) + math.sin(angle) * k + (1.0 - math.cos(angle)) * (k @ k)


def chain_position_reference(chain: KinematicChain, theta) -> np.ndarray:
    """ee world position (3,) [m] at θ (n_joints,) [rad]: the module docstring's rule, readably."""
    p = chain.ee_offset.copy()
    for j in reversed(range(chain.joint_index.shape[0])):
        p = chain.joint_origin[j] + chain.joint_rot[j] @ rotation(chain.joint_axis[j], theta[chain.joint_index[j]]) @ p
    return p


@jit
def chain_position(theta, joint_origin, joint_rot, joint_axis, joint_index, ee_offset, out):
    """Write the ee world position [m] at θ [rad] into out (3,); scalar code, allocates nothing."""
    px, py, pz = ee_offset[0], ee_offset[1], ee_offset[2]
    for j in range(joint_index.shape[0] - 1, -1, -1):
        angle = theta[joint_index[j]]
        if not abs(angle) <= SIN_COS_MAX_ARGUMENT:
            # Only the circle's θ_0 = q_0 + ω t, after ~1.3e5 steps. The remainder is exact (fmod)
            # plus at most one IEEE addition, so the same everywhere; the double 2π is off by
            # 2.4e-16, which moves such angles by ~1e-12 rad.
            angle = angle % (2.0 * math.pi)
        s, c = sin_cos(angle)  # the project's own sin and cos: the same last bit on every machine
        ax, ay, az = joint_axis[j, 0], joint_axis[j, 1], joint_axis[j, 2]
        # Rodrigues on the vector: v = p cos + (a × p) sin + a (a·p)(1 − cos).
        k = (ax * px + ay * py + az * pz) * (1.0 - c)
        vx = px * c + (ay * pz - az * py) * s + ax * k
        vy = py * c + (az * px - ax * pz) * s + ay * k
        vz = pz * c + (ax * py - ay * px) * s + az * k
        r = joint_rot[j]
        px = joint_origin[j, 0] + r[0, 0] * vx + r[0, 1] * vy + r[0, 2] * vz
        py = joint_origin[j, 1] + r[1, 0] * vx + r[1, 1] * vy + r[1, 2] * vz
        pz = joint_origin[j, 2] + r[2, 0] * vx + r[2, 1] * vy + r[2, 2] * vz
    out[0], out[1], out[2] = px, py, pz


@jit
def _chain_positions(thetas, joint_origin, joint_rot, joint_axis, joint_index, ee_offset, out):
    for i in range(thetas.shape[0]):
        chain_position(thetas[i], joint_origin, joint_rot, joint_axis, joint_index, ee_offset, out[i])
