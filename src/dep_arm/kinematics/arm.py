"""The arm: a URDF loaded with Pinocchio (:mod:`.urdf`), its forward kinematics and Jacobians here,
inverse kinematics in :mod:`.ik`, its workspace in :mod:`.workspace`.

Pinocchio is the source of kinematic truth (ECOSYSTEM.md); the fast path for search kernels,
:class:`dep_arm.kinematics.chain.KinematicChain`, is derived from this model and tested equal to it.
dep_arm drives fixed-base serial chains of revolute and continuous joints, with fixed joints
anywhere; :meth:`Arm.from_urdf` rejects everything else with a message saying what and why.
"""

from __future__ import annotations

import functools
import math
import os
from pathlib import Path

import numpy as np
import pinocchio as pin

from dep_arm.errors import FrameError, ParameterError, UrdfError
from dep_arm.kinematics.ik import solve_ik
from dep_arm.kinematics.urdf import (
    CONTINUOUS, _check_supported, _default_ee_frame, _frame_id, _joint_axis, _load_model, _lock_off_chain,
    _urdf_joint_types,
)
from dep_arm.kinematics.workspace import (
    REACH_SLACK, check_reachable, plane, reach_range, sample_poses, workspace_bounds,
)

class Arm:
    """A fixed-base serial arm loaded from a URDF; build it with :meth:`from_urdf`.

    θ (shape (n,), [rad]) holds one angle per actuated joint in chain order (:attr:`joint_names`);
    positions are world coordinates (3,) [m] of the end-effector frame :attr:`ee_frame`.
    """

    def __init__(self, model, urdf_path: Path, ee_frame: str, joint_types: dict[str, str], package_dirs=None,
                 locked_joints=()):
        self.model, self.urdf_path, self.ee_frame = model, urdf_path, ee_frame
        #: Kept for geometry/visual loaders; the kinematic model needs no meshes.
        self.package_dirs = package_dirs
        #: URDF joints held at their neutral value because they do not move the ee frame.
        self.locked_joints: list[str] = list(locked_joints)
        self._data = model.createData()
        self._fid = self.ee_frame_id = _frame_id(model, ee_frame)
        joints = range(1, model.njoints)
        self.joint_names: list[str] = [model.names[j] for j in joints]
        self.joint_types = [joint_types.get(model.names[j], "revolute") for j in joints]
        self.continuous = np.array([model.joints[j].shortname() in CONTINUOUS for j in joints])
        idx_q = np.array([model.joints[j].idx_q for j in joints])
        self._idx_v = np.array([model.joints[j].idx_v for j in joints])
        self._t1, self._tc = np.flatnonzero(~self.continuous), np.flatnonzero(self.continuous)
        self._q1, self._qc = idx_q[self._t1], idx_q[self._tc]
        self.lower = np.where(self.continuous, -math.pi, model.lowerPositionLimit[idx_q])
        self.upper = np.where(self.continuous, math.pi, model.upperPositionLimit[idx_q])
        for name, low, high in zip(self.joint_names, self.lower, self.upper):
            if not (math.isfinite(low) and math.isfinite(high) and low < high):
                raise UrdfError(f"URDF {urdf_path}: joint {name!r} has limits lower = {low:g}, upper = {high:g} rad; "
                                "a revolute joint needs finite limits with lower < upper (its DEP readout maps "
                                "y in (-1, 1) onto that range)")
        self.axes = np.array([_joint_axis(model, j) for j in joints])
        for name, axis in zip(self.joint_names, self.axes):
            if not (np.all(np.isfinite(axis)) and abs(float(np.sqrt(np.sum(axis * axis))) - 1.0) < 1e-9):
                raise UrdfError(f"URDF {urdf_path}: joint {name!r} has the rotation axis {axis.tolist()}; "
                                "an axis must be a non-zero vector, e.g. <axis xyz=\"0 0 1\"/>")

    @classmethod
    def from_urdf(cls, path: str | os.PathLike, ee_frame: str | None = None, package_dirs=None,
                  lock_off_chain: bool = False) -> Arm:
        """Load and validate a URDF.

        Args:
            path: URDF file.
            ee_frame: end-effector frame name; default: the deepest link frame below the last
                actuated joint (following fixed joints; a BODY (link) frame before a fixed-joint
                frame; among equals, the last in the file), e.g. ``ee_link`` for the default arm.
            package_dirs: where ``package://`` mesh URIs resolve; stored for geometry loaders.
            lock_off_chain: lock every joint that does not move ``ee_frame`` (a gripper's
                fingers, which may be prismatic or mimic joints) instead of rejecting or driving
                it; needs ``ee_frame``. The locked names are in :attr:`locked_joints`.
        Raises:
            UrdfError: missing, malformed or unsupported file. FrameError: unknown ee_frame.
            ParameterError: lock_off_chain without ee_frame.
        """
        path = Path(path)
        if not path.is_file():
            raise UrdfError(f"URDF file not found: {path}")
        model = _load_model(path)
        locked: list[str] = []
        if lock_off_chain:
            if ee_frame is None:
                raise ParameterError("ee_frame", ee_frame, "must name the end-effector frame when lock_off_chain "
                                     "is set: the joints that do not move it are the ones locked")
            if not model.existFrame(ee_frame):
                raise FrameError(ee_frame, [f.name for f in model.frames])
            model, locked = _lock_off_chain(model, ee_frame)
        types = _urdf_joint_types(path, kept=set(model.names) if lock_off_chain else None)
        _check_supported(model, path, types)
        if ee_frame is None:
            ee_frame = _default_ee_frame(model)
        elif not model.existFrame(ee_frame):
            raise FrameError(ee_frame, [f.name for f in model.frames])
        elif model.frames[_frame_id(model, ee_frame)].parentJoint == 0:
            raise UrdfError(f"frame {ee_frame!r} is fixed to the base: no joint moves it; choose a frame on the arm")
        return cls(model, path, ee_frame, types, package_dirs, locked)

    # --- joint space ------------------------------------------------------------------------

    @property
    def n_joints(self) -> int:
        return len(self.joint_names)

    @property
    def frame_names(self) -> list[str]:
        return [f.name for f in self.model.frames]

    @property
    def joint_centre(self) -> np.ndarray:
        """(lower + upper) / 2 [rad] of each actuated joint (0 for continuous joints)."""
        return (self.lower + self.upper) / 2

    @property
    def joint_half_range(self) -> np.ndarray:
        """(upper − lower) / 2 [rad] of each actuated joint (π for continuous joints)."""
        return (self.upper - self.lower) / 2

    def _theta(self, theta) -> np.ndarray:
        theta = np.asarray(theta, dtype=float)
        if theta.shape != (self.n_joints,):
            raise ParameterError("theta", theta, f"must have shape ({self.n_joints},) [rad]")
        return theta

    def theta_to_q(self, theta) -> np.ndarray:
        """Pinocchio configuration (nq,) of joint angles θ (n,) [rad]; continuous joints → (cos, sin)."""
        theta = self._theta(theta)
        q = np.empty(self.model.nq)
        q[self._q1] = theta[self._t1]
        q[self._qc], q[self._qc + 1] = np.cos(theta[self._tc]), np.sin(theta[self._tc])
        return q

    def q_to_theta(self, q) -> np.ndarray:
        """Joint angles θ (n,) [rad] of a Pinocchio configuration (nq,); continuous in (-π, π]."""
        q = np.asarray(q, dtype=float)
        theta = np.empty(self.n_joints)
        theta[self._t1] = q[self._q1]
        theta[self._tc] = np.arctan2(q[self._qc + 1], q[self._qc])
        return theta

    def clamp(self, theta: np.ndarray) -> np.ndarray:
        # Continuous joints wrap instead of stopping at ±π.
        wrapped = np.where(self.continuous, (theta + math.pi) % (2 * math.pi) - math.pi, theta)
        return np.clip(wrapped, self.lower, self.upper)

    # --- forward kinematics ------------------------------------------------------------------

    def fk(self, theta) -> np.ndarray:
        """World position (3,) [m] of the ee frame at joint angles θ (n,) [rad]."""
        pin.framesForwardKinematics(self.model, self._data, self.theta_to_q(theta))
        return self._data.oMf[self._fid].translation.copy()

    def fk_many(self, thetas) -> np.ndarray:
        """World positions (N, 3) [m] of the ee frame at joint angles θ (N, n) [rad]."""
        thetas = np.asarray(thetas, dtype=float).reshape(-1, self.n_joints)
        return np.array([self.fk(t) for t in thetas]).reshape(-1, 3)

    def position_jacobian(self, theta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """ee position (3,) [m] and ∂position/∂θ (3, n) [m/rad], world-aligned."""
        jac = pin.computeFrameJacobian(
            self.model, self._data, self.theta_to_q(theta), self._fid, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
        )
        # eigenpy returns a 6×1 matrix as shape (6,): a one-joint arm's Jacobian needs its column back.
        jac = np.asarray(jac).reshape(6, self.model.nv)
        # computeFrameJacobian also places the frame, so oMf[fid] is current.
        return self._data.oMf[self._fid].translation.copy(), jac[:3, self._idx_v]

    @property
    def base_axis(self) -> tuple[np.ndarray, np.ndarray]:
        """Origin (3,) [m] and unit direction (3,) of the first joint's axis in the world frame."""
        from dep_arm.numerics.fixed_order import matvec  # the circle task's axis: a fixed order (fixed_order)

        placement = self.model.jointPlacements[1]
        return placement.translation.copy(), matvec(np.asarray(placement.rotation), self.axes[0])

    # --- inverse kinematics ------------------------------------------------------------------

    def ik(self, position, seeds=16, tol: float = 1e-6, max_iter: int = 200) -> np.ndarray:
        """Joint angles θ (n,) [rad] within the limits that put the ee at `position` (3,) [m]
        (:func:`dep_arm.kinematics.ik.solve_ik`: damped least squares from seeds, then a polish that
        gives the same bits on every machine). Raises OutOfReachError."""
        return solve_ik(self, position, seeds, tol, max_iter)

    def check_reachable(self, position, tol: float = REACH_SLACK) -> None:
        """Raise OutOfReachError if `position` (3,) [m] is outside :attr:`reach_range` or off :attr:`plane`."""
        check_reachable(self, position, tol)

    @functools.cached_property
    def chain(self):
        """The ee's kinematic chain as arrays for compiled kernels (:class:`KinematicChain`)."""
        from dep_arm.kinematics.chain import KinematicChain

        return KinematicChain.from_arm(self)

    # --- workspace (dep_arm.kinematics.workspace) ------------------------------------------------

    @functools.cached_property
    def samples(self) -> tuple[np.ndarray, np.ndarray]:
        """Seeded uniform random θ (S, n) [rad] within the limits and their ee positions (S, 3) [m]."""
        return sample_poses(self)

    @functools.cached_property
    def reach_range(self) -> tuple[float, float]:
        """(r_min, r_max) [m]: range of the ee's distance from the base point (first joint's origin)."""
        return reach_range(self)

    @functools.cached_property
    def plane(self) -> tuple[np.ndarray, np.ndarray] | None:
        """(point (3,) [m], unit normal (3,)) of the plane the ee moves in, or None."""
        return plane(self)

    def workspace_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Axis-aligned box (min (3,), max (3,)) [m] around seeded sampled ee positions (an inner estimate)."""
        return workspace_bounds(self)

    def describe(self) -> dict:
        """JSON-serialisable summary: joints, frames, ee frame, reach range, plane, bounds."""
        lo, hi = self.workspace_bounds()
        plane = self.plane
        return {
            "urdf": str(self.urdf_path),
            "joints": [
                {"name": n, "type": t, "lower": float(a), "upper": float(b), "axis": ax.tolist()}
                for n, t, a, b, ax in zip(self.joint_names, self.joint_types, self.lower, self.upper, self.axes)
            ],
            "frames": self.frame_names,
            "ee_frame": self.ee_frame,
            "locked_joints": self.locked_joints,
            "reach_range": list(self.reach_range),
            "plane": None if plane is None else {"point": plane[0].tolist(), "normal": plane[1].tolist()},
            "bounds": {"min": lo.tolist(), "max": hi.tolist()},
        }

    def __repr__(self) -> str:
        return f"Arm({str(self.urdf_path)!r}, ee_frame={self.ee_frame!r}, joints={self.joint_names})"
