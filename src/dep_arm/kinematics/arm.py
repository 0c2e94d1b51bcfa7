"""The arm: a URDF loaded with Pinocchio, its forward and inverse kinematics and workspace.

Pinocchio is the source of kinematic truth (ECOSYSTEM.md); the fast path for search kernels,
:class:`dep_arm.kinematics.chain.KinematicChain`, is derived from this model and tested equal to it.
dep_arm drives fixed-base serial chains of revolute and continuous joints, with fixed joints
anywhere; :meth:`Arm.from_urdf` rejects everything else with a message saying what and why.
"""

from __future__ import annotations

import contextlib
import functools
import math
import os
import sys
import tempfile
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pinocchio as pin

from dep_arm.errors import FrameError, OutOfReachError, ParameterError, UrdfError

#: Pinocchio joint models dep_arm can drive; the unbounded ones are URDF `continuous` (nq = 2).
REVOLUTE = {"JointModelRX", "JointModelRY", "JointModelRZ", "JointModelRevoluteUnaligned"}
CONTINUOUS = {"JointModelRUBX", "JointModelRUBY", "JointModelRUBZ", "JointModelRevoluteUnboundedUnaligned"}
SUPPORTED = "a fixed-base serial chain of revolute and continuous joints (fixed joints anywhere)"

#: Seed of every sampled quantity (IK seeds, workspace samples): results are reproducible.
SAMPLE_SEED = 0
WORKSPACE_SAMPLES = 4096
#: The IK polish (Arm._polish): at most this many Gauss-Newton steps, a central-difference step
#: of this size [rad] for the Jacobian, and this damping [m²] (it only matters near singularities).
POLISH_ITERATIONS = 12
POLISH_FD_STEP = 1e-6
POLISH_DAMPING = 1e-12
#: Positions within this distance [m] of the estimated workspace count as reachable.
REACH_SLACK = 1e-6


def bundled_urdf_dir() -> Path:
    """The folder of the URDFs that come with dep_arm: the repository's top-level ``urdf/``, which
    a wheel installs inside the package as ``dep_arm/urdf`` (pyproject's package-dir mapping), and
    which a checkout or an editable install finds beside ``src/``."""
    package = Path(__file__).resolve().parents[1]
    installed = package / "urdf"
    return installed if installed.is_dir() else package.parents[1] / "urdf"


def default_urdf_path() -> Path:
    """The paper's arm, ``urdf/planar_2dof/planar_2dof.urdf`` (see :func:`bundled_urdf_dir`)."""
    path = bundled_urdf_dir() / "planar_2dof" / "planar_2dof.urdf"
    if not path.is_file():
        raise UrdfError(
            f"default URDF not found at {path}: this dep_arm installation lacks its bundled URDFs; "
            "reinstall it (pip install dep_arm) or pass the URDF path with --urdf"
        )
    return path


@contextlib.contextmanager
def _captured_fd2():
    """Redirect file descriptor 2 into a list's only string: urdfdom writes its reasons there."""
    sys.stderr.flush()
    saved = os.dup(2)
    captured: list[str] = []
    with tempfile.TemporaryFile() as tmp:
        os.dup2(tmp.fileno(), 2)
        try:
            yield captured
        finally:
            os.dup2(saved, 2)
            os.close(saved)
            tmp.seek(0)
            captured.append(tmp.read().decode(errors="replace").strip())


def _load_model(path: Path):
    """Pinocchio model of `path`, or UrdfError with the parser's own reason."""
    with _captured_fd2() as stderr:
        try:
            model, failure = pin.buildModelFromUrdf(str(path)), None
        except (ValueError, RuntimeError) as exc:
            model, failure = None, exc
    if failure is not None:
        # urdfdom's lines are "Error:   <reason>" then "at line N in <file>.cpp": keep the reasons.
        lines = [ln.strip().removeprefix("Error:").strip() for ln in stderr[0].splitlines()]
        reasons = [ln for ln in lines if ln and not ln.startswith("at line ")]
        raise UrdfError(f"URDF {path} is not valid: {'; '.join(reasons) or failure}")
    return model


def _urdf_joint_types(path: Path, kept=None) -> dict[str, str]:
    """Joint name → URDF type; rejects mimic joints (among the names in `kept`, default all),
    which Pinocchio would silently ignore."""
    try:
        root = ET.parse(path).getroot()
    except ET.ParseError as exc:
        raise UrdfError(f"URDF {path} is not valid XML: {exc}") from None
    # Direct children only: a <transmission> names joints too, without a type.
    joints = root.findall("joint")
    for joint in joints:
        mimic = joint.find("mimic")
        if mimic is not None and (kept is None or joint.get("name") in kept):
            raise UrdfError(
                f"URDF {path}: joint {joint.get('name')!r} mimics {mimic.get('joint')!r}; mimic "
                f"joints are not supported, dep_arm drives {SUPPORTED}"
            )
    return {j.get("name"): j.get("type") for j in joints}


def _check_supported(model, path: Path, types: dict[str, str]) -> None:
    """Raise UrdfError unless the actuated joints form one chain of revolute/continuous joints."""
    if model.njoints < 2:
        raise UrdfError(f"URDF {path} has no actuated joints (all are fixed); dep_arm drives {SUPPORTED}")
    for j in range(1, model.njoints):
        kind = model.joints[j].shortname()
        if kind not in REVOLUTE | CONTINUOUS:
            name = model.names[j]
            raise UrdfError(
                f"URDF {path}: joint {name!r} is {types.get(name, kind)!r} ({kind}); dep_arm drives {SUPPORTED}"
            )
    # Pinocchio numbers joints depth first, so a chain is exactly "each joint's parent is the one before".
    for j in range(1, model.njoints):
        if model.parents[j] != j - 1:
            parent = model.parents[j]
            siblings = [model.names[k] for k in range(1, model.njoints) if model.parents[k] == parent]
            where = "the base" if parent == 0 else f"joint {model.names[parent]!r}"
            raise UrdfError(
                f"URDF {path} branches: joints {', '.join(map(repr, siblings))} all hang from {where}; "
                f"dep_arm drives {SUPPORTED}"
            )


def _frame_id(model, name: str) -> int:
    """Id of frame `name`; the link (BODY) frame where a joint has the same name, which makes
    ``getFrameId(name)`` raise."""
    if model.existFrame(name, pin.FrameType.BODY):
        return model.getFrameId(name, pin.FrameType.BODY)
    return model.getFrameId(name)


def _lock_off_chain(model, ee_frame: str):
    """`model` with every joint that does not move `ee_frame` locked at its neutral value (0 for
    revolute and prismatic joints), and the locked joints' names. Locked joints move nothing
    the arm drives, so where they are locked changes only how the gripper is drawn."""
    on_chain, j = set(), model.frames[_frame_id(model, ee_frame)].parentJoint
    while j != 0:
        on_chain.add(j)
        j = model.parents[j]
    locked = [j for j in range(1, model.njoints) if j not in on_chain]
    if not locked:
        return model, []
    return pin.buildReducedModel(model, locked, pin.neutral(model)), [model.names[j] for j in locked]


def _default_ee_frame(model) -> str:
    """The deepest link frame moved by the last joint (BODY preferred, then the later one)."""
    last = model.njoints - 1

    def depth(f: int) -> int:
        d = 0
        while model.frames[f].type != pin.FrameType.JOINT:
            f, d = model.frames[f].parentFrame, d + 1
        return d

    kinds = (pin.FrameType.BODY, pin.FrameType.FIXED_JOINT)
    candidates = [f for f in range(model.nframes) if model.frames[f].parentJoint == last and model.frames[f].type in kinds]
    best = max(candidates, key=lambda f: (depth(f), model.frames[f].type == pin.FrameType.BODY, f))
    return model.frames[best].name


def _joint_axis(model, j: int) -> np.ndarray:
    """Unit rotation axis (3,) of joint j in its own frame: the angular part of its motion subspace."""
    jdata = model.joints[j].createData()
    model.joints[j].calc(jdata, pin.neutral(model))
    return np.asarray(jdata.S).reshape(6, -1)[3:6, 0].copy()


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

    def _clamp(self, theta: np.ndarray) -> np.ndarray:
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

    def _position_jacobian(self, theta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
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

    def _seeds(self, seeds) -> np.ndarray:
        """IK starts (k, n) [rad]: an array as given, or a count: the joint-range centre, then
        seeded uniform random poses (extended to 8× the count when none of the first converge)."""
        if isinstance(seeds, (int, np.integer)):
            if seeds < 1:
                raise ParameterError("seeds", seeds, "must be a count >= 1 or an array (k, n) of θ [rad]")
            rng = np.random.default_rng(SAMPLE_SEED)
            random = rng.uniform(self.lower, self.upper, size=(8 * int(seeds) - 1, self.n_joints))
            return np.vstack([self.joint_centre, random])
        return np.asarray(seeds, dtype=float).reshape(-1, self.n_joints)

    def _dls(self, theta: np.ndarray, target: np.ndarray, tol: float, max_iter: int):
        """Damped least squares from θ; returns (θ, final error [m]).

        Damping λ² = |e|² + 1e-6 m² (Sugihara 2011): large far away, where steps must be cautious,
        vanishing at the solution, where the step becomes Gauss-Newton and converges fast.
        A step that does not reduce the error is halved.
        """
        pos, jac = self._position_jacobian(theta)
        err = target - pos
        norm = float(np.linalg.norm(err))
        for _ in range(max_iter):
            if norm < tol:
                break
            step = jac.T @ np.linalg.solve(jac @ jac.T + (norm**2 + 1e-6) * np.eye(3), err)
            for _ in range(20):
                cand = self._clamp(theta + step)
                cpos, cjac = self._position_jacobian(cand)
                cnorm = float(np.linalg.norm(target - cpos))
                if cnorm < norm:
                    break
                step *= 0.5
            else:
                break  # stuck at a local minimum of the error, e.g. against a joint limit
            theta, pos, jac, norm = cand, cpos, cjac, cnorm
            err = target - pos
        return theta, norm

    def ik(self, position, seeds=16, tol: float = 1e-6, max_iter: int = 200) -> np.ndarray:
        """Joint angles θ (n,) [rad] within the limits that put the ee at `position` (3,) [m].

        Damped least squares from each seed (an int k: the joint-range centre plus k − 1 seeded
        random poses, then up to 8k when none converges; or an array (k, n) [rad]); of the
        solutions within `tol` [m], the one nearest the joint-range centre in range-normalised
        distance |(θ − centre) / half_range|. Deterministic.

        Raises:
            OutOfReachError: outside the workspace, or no seed converged.
        """
        target = self._position(position)
        self.check_reachable(target, tol)
        centre, half_range = self.joint_centre, self.joint_half_range
        starts = self._seeds(seeds)
        first = int(seeds) if isinstance(seeds, (int, np.integer)) else len(starts)
        best, best_score, closest = None, math.inf, math.inf
        for k, seed in enumerate(starts):
            if k == first and best is not None:
                break  # the extra seeds are only for targets the first ones miss
            theta, err = self._dls(self._clamp(seed), target, tol, max_iter)
            closest = min(closest, err)
            score = float(np.linalg.norm((theta - centre) / half_range))
            if err < tol and score < best_score:
                best, best_score = theta, score
        if best is None:
            raise OutOfReachError(
                self._reach_message(target, f"inverse kinematics did not converge (closest {closest:.3g} m)")
            )
        return self._polish(best, target)

    def _polish(self, theta: np.ndarray, target: np.ndarray) -> np.ndarray:
        """θ refined to full precision with arithmetic that is the same on every machine.

        Why: the start pose's θ becomes x0, the initial DEP state, and DEP is chaotic. The DLS above
        uses LAPACK, BLAS and Pinocchio (libm), whose last bits differ between CPUs (measured: an
        Intel Xeon and an AMD Zen 2 gave x0 several ulps apart for the same start), and stops within
        ``tol``. So its answer is first rounded to a grid of 2^-30 rad (~1e-9; two machines then
        disagree only if their DLS answers straddle a grid point, ~1e-6 of the time), then refined
        by damped Gauss-Newton steps on the kernels' forward kinematics (own sin and cos) with
        every sum in a fixed order (:mod:`dep_arm.numerics.fixed_order`), while the error shrinks.
        """
        from dep_arm.numerics.fixed_order import matmul, matvec, norm, solve3

        chain = self.chain
        theta = self._clamp(np.round(np.asarray(theta, dtype=float) * 2.0**30) / 2.0**30)
        residual = target - chain.position(theta)
        error = norm(residual)
        h = POLISH_FD_STEP
        for _ in range(POLISH_ITERATIONS):
            if error == 0.0:
                break
            probes = np.concatenate([theta + h * np.eye(self.n_joints), theta - h * np.eye(self.n_joints)])
            ee = chain.positions(probes)
            jac = ((ee[: self.n_joints] - ee[self.n_joints :]) / (2.0 * h)).T  # (3, n), central differences
            system = matmul(jac, jac.T) + POLISH_DAMPING * np.eye(3)
            candidate = self._clamp(theta + matvec(jac.T, solve3(system, residual)))
            candidate_residual = target - chain.position(candidate)
            candidate_error = norm(candidate_residual)
            if not candidate_error < error:
                break
            theta, residual, error = candidate, candidate_residual, candidate_error
        return theta

    def _position(self, position) -> np.ndarray:
        position = np.asarray(position, dtype=float)
        if position.shape != (3,) or not np.all(np.isfinite(position)):
            raise ParameterError("position", position, "must be 3 finite world coordinates [m]")
        return position

    def check_reachable(self, position, tol: float = REACH_SLACK) -> None:
        """Raise OutOfReachError if `position` (3,) [m] is outside :attr:`reach_range` or off :attr:`plane`."""
        p = self._position(position)
        r_min, r_max = self.reach_range
        d = float(np.linalg.norm(p - self.base_axis[0]))
        if not r_min - tol <= d <= r_max + tol:
            raise OutOfReachError(self._reach_message(p, "outside the reachable range"))
        plane = self.plane
        if plane is not None and abs(float((p - plane[0]) @ plane[1])) > tol:
            raise OutOfReachError(self._reach_message(p, "off the arm's plane"))

    def _reach_message(self, p: np.ndarray, why: str) -> str:
        origin, direction = self.base_axis
        rel = p - origin
        r_min, r_max = self.reach_range
        msg = (
            f"position ({p[0]:.4g}, {p[1]:.4g}, {p[2]:.4g}) m is out of reach: {why}. It is "
            f"{np.linalg.norm(rel):.4g} m from the base (first joint at ({origin[0]:.4g}, {origin[1]:.4g}, "
            f"{origin[2]:.4g})) and {np.linalg.norm(np.cross(rel, direction)):.4g} m from the first joint's axis; "
            f"the reachable range is {r_min:.3f}-{r_max:.3f} m from the base"
        )
        if self.plane is not None:
            point, normal = self.plane
            msg += (
                f"; the arm moves in the plane through ({point[0]:.4g}, {point[1]:.4g}, {point[2]:.4g}) with normal "
                f"({normal[0]:.4g}, {normal[1]:.4g}, {normal[2]:.4g}), {(p - point) @ normal:.4g} m off it"
            )
        return msg

    @functools.cached_property
    def chain(self):
        """The ee's kinematic chain as arrays for compiled kernels (:class:`KinematicChain`)."""
        from dep_arm.kinematics.chain import KinematicChain

        return KinematicChain.from_arm(self)

    # --- workspace ---------------------------------------------------------------------------

    @functools.cached_property
    def _samples(self) -> tuple[np.ndarray, np.ndarray]:
        """Seeded uniform random θ (S, n) [rad] within the limits and their ee positions (S, 3) [m]."""
        rng = np.random.default_rng(SAMPLE_SEED)
        thetas = rng.uniform(self.lower, self.upper, size=(WORKSPACE_SAMPLES, self.n_joints))
        return thetas, self.fk_many(thetas)

    def _extreme_distance(self, theta: np.ndarray, sign: float) -> float:
        """Local max (sign +1) or min (-1) of |ee − base| [m] by projected gradient from θ."""
        base = self.base_axis[0]
        pos, jac = self._position_jacobian(theta)
        f, rate = float((pos - base) @ (pos - base)), 1.0
        for _ in range(200):
            grad = sign * 2 * jac.T @ (pos - base)
            while rate > 1e-12:
                cand = self._clamp(theta + rate * grad)
                cpos, cjac = self._position_jacobian(cand)
                cf = float((cpos - base) @ (cpos - base))
                if sign * (cf - f) > 0:
                    theta, pos, jac, f, rate = cand, cpos, cjac, cf, rate * 2
                    break
                rate *= 0.5
            else:
                break
        return math.sqrt(f)

    @functools.cached_property
    def reach_range(self) -> tuple[float, float]:
        """(r_min, r_max) [m]: range of the ee's distance from the base point (first joint's origin).

        Estimated from seeded samples refined by gradient steps, capped above by the chain's
        total length (sum of the distances between successive joints and the ee).
        """
        thetas, pos = self._samples
        dist = np.linalg.norm(pos - self.base_axis[0], axis=1)
        order = np.argsort(dist)
        r_min = min(self._extreme_distance(thetas[i], -1.0) for i in order[:4])
        r_max = max(self._extreme_distance(thetas[i], +1.0) for i in order[-4:])
        return max(0.0, min(r_min, float(dist.min()))), min(max(r_max, float(dist.max())), self._length_bound())

    def _length_bound(self) -> float:
        model, j = self.model, self.model.frames[self._fid].parentJoint
        total = float(np.linalg.norm(self.model.frames[self._fid].placement.translation))
        while model.parents[j] != 0:
            total += float(np.linalg.norm(model.jointPlacements[j].translation))
            j = model.parents[j]
        return total

    @functools.cached_property
    def plane(self) -> tuple[np.ndarray, np.ndarray] | None:
        """(point (3,) [m], unit normal (3,)) of the plane the ee moves in, or None.

        Exists when the axes of all joints that move the ee are parallel: the ee then stays in the
        plane perpendicular to them through its position (z = 0 for the default arm).
        """
        model, data = self.model, self.model.createData()
        pin.forwardKinematics(model, data, pin.neutral(model))
        chain, j = [], model.frames[self._fid].parentJoint
        while j != 0:
            chain.append(j)
            j = model.parents[j]
        normal = data.oMi[chain[-1]].rotation @ self.axes[chain[-1] - 1]
        for j in chain:
            if np.linalg.norm(np.cross(data.oMi[j].rotation @ self.axes[j - 1], normal)) > 1e-9:
                return None
        origin = self.base_axis[0]
        height = float((self.fk(self.joint_centre) - origin) @ normal)
        return origin + height * normal, normal

    def workspace_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Axis-aligned box (min (3,), max (3,)) [m] around seeded sampled ee positions (an inner estimate)."""
        pos = self._samples[1]
        return pos.min(axis=0), pos.max(axis=0)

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
