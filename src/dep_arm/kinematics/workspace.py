"""Where an arm's end effector can go: its reach range, its plane (if any), a bounding box, and
the check (with a message that says what is reachable) that a position lies there."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin

from dep_arm.errors import OutOfReachError, ParameterError

if TYPE_CHECKING:
    from dep_arm.kinematics.arm import Arm

#: Seed of every sampled quantity (IK seeds, workspace samples): results are reproducible.
SAMPLE_SEED = 0
WORKSPACE_SAMPLES = 4096
#: Positions within this distance [m] of the estimated workspace count as reachable.
REACH_SLACK = 1e-6


def as_position(position) -> np.ndarray:
    """``position`` as a (3,) float array [m]; ParameterError unless 3 finite coordinates."""
    position = np.asarray(position, dtype=float)
    if position.shape != (3,) or not np.all(np.isfinite(position)):
        raise ParameterError("position", position, "must be 3 finite world coordinates [m]")
    return position


def check_reachable(arm: Arm, position, tol: float = REACH_SLACK) -> None:
    """Raise OutOfReachError if `position` (3,) [m] is outside :attr:`reach_range` or off :attr:`plane`."""
    p = as_position(position)
    r_min, r_max = arm.reach_range
    d = float(np.linalg.norm(p - arm.base_axis[0]))
    if not r_min - tol <= d <= r_max + tol:
        raise OutOfReachError(reach_message(arm, p, "outside the reachable range"))
    plane = arm.plane
    if plane is not None and abs(float((p - plane[0]) @ plane[1])) > tol:
        raise OutOfReachError(reach_message(arm, p, "off the arm's plane"))


def reach_message(arm: Arm, p: np.ndarray, why: str) -> str:
    origin, direction = arm.base_axis
    rel = p - origin
    r_min, r_max = arm.reach_range
    msg = (
        f"position ({p[0]:.4g}, {p[1]:.4g}, {p[2]:.4g}) m is out of reach: {why}. It is "
        f"{np.linalg.norm(rel):.4g} m from the base (first joint at ({origin[0]:.4g}, {origin[1]:.4g}, "
        f"{origin[2]:.4g})) and {np.linalg.norm(np.cross(rel, direction)):.4g} m from the first joint's axis; "
        f"the reachable range is {r_min:.3f}-{r_max:.3f} m from the base"
    )
    if arm.plane is not None:
        point, normal = arm.plane
        msg += (
            f"; the arm moves in the plane through ({point[0]:.4g}, {point[1]:.4g}, {point[2]:.4g}) with normal "
            f"({normal[0]:.4g}, {normal[1]:.4g}, {normal[2]:.4g}), {(p - point) @ normal:.4g} m off it"
        )
    return msg





def _extreme_distance(arm: Arm, theta: np.ndarray, sign: float) -> float:
    """Local max (sign +1) or min (-1) of |ee − base| [m] by projected gradient from θ."""
    base = arm.base_axis[0]
    pos, jac = arm.position_jacobian(theta)
    f, rate = float((pos - base) @ (pos - base)), 1.0
    for _ in range(200):
        grad = sign * 2 * jac.T @ (pos - base)
        while rate > 1e-12:
            cand = arm.clamp(theta + rate * grad)
            cpos, cjac = arm.position_jacobian(cand)
            cf = float((cpos - base) @ (cpos - base))
            if sign * (cf - f) > 0:
                theta, pos, jac, f, rate = cand, cpos, cjac, cf, rate * 2
                break
            rate *= 0.5
        else:
            break
    return math.sqrt(f)





def _length_bound(arm: Arm) -> float:
    model, j = arm.model, arm.model.frames[arm.ee_frame_id].parentJoint
    total = float(np.linalg.norm(arm.model.frames[arm.ee_frame_id].placement.translation))
    while model.parents[j] != 0:
        total += float(np.linalg.norm(model.jointPlacements[j].translation))
        j = model.parents[j]
    return total





def sample_poses(arm: Arm) -> tuple[np.ndarray, np.ndarray]:
    """Seeded uniform random θ (S, n) [rad] within the limits and their ee positions (S, 3) [m]."""
    rng = np.random.default_rng(SAMPLE_SEED)
    thetas = rng.uniform(arm.lower, arm.upper, size=(WORKSPACE_SAMPLES, arm.n_joints))
    return thetas, arm.fk_many(thetas)


def reach_range(arm: Arm) -> tuple[float, float]:
    """(r_min, r_max) [m]: range of the ee's distance from the base point (first joint's origin).

    Estimated from seeded samples refined by gradient steps, capped above by the chain's
    total length (sum of the distances between successive joints and the ee).
    """
    thetas, pos = arm.samples
    dist = np.linalg.norm(pos - arm.base_axis[0], axis=1)
    order = np.argsort(dist)
    r_min = min(_extreme_distance(arm, thetas[i], -1.0) for i in order[:4])
    r_max = max(_extreme_distance(arm, thetas[i], +1.0) for i in order[-4:])
    return max(0.0, min(r_min, float(dist.min()))), min(max(r_max, float(dist.max())), _length_bound(arm))


def plane(arm: Arm) -> tuple[np.ndarray, np.ndarray] | None:
    """(point (3,) [m], unit normal (3,)) of the plane the ee moves in, or None.

    Exists when the axes of all joints that move the ee are parallel: the ee then stays in the
    plane perpendicular to them through its position (z = 0 for the default arm).
    """
    model, data = arm.model, arm.model.createData()
    pin.forwardKinematics(model, data, pin.neutral(model))
    chain, j = [], model.frames[arm.ee_frame_id].parentJoint
    while j != 0:
        chain.append(j)
        j = model.parents[j]
    normal = data.oMi[chain[-1]].rotation @ arm.axes[chain[-1] - 1]
    for j in chain:
        if np.linalg.norm(np.cross(data.oMi[j].rotation @ arm.axes[j - 1], normal)) > 1e-9:
            return None
    origin = arm.base_axis[0]
    height = float((arm.fk(arm.joint_centre) - origin) @ normal)
    return origin + height * normal, normal


def workspace_bounds(arm: Arm) -> tuple[np.ndarray, np.ndarray]:
    """Axis-aligned box (min (3,), max (3,)) [m] around seeded sampled ee positions (an inner estimate)."""
    pos = arm.samples[1]
    return pos.min(axis=0), pos.max(axis=0)
