"""Reading a URDF into a Pinocchio model, and refusing what dep_arm cannot drive (with why).

dep_arm drives fixed-base serial chains of revolute and continuous joints, with fixed joints
anywhere; everything else is rejected with a message saying what and why. The URDFs that come
with dep_arm (:func:`bundled_urdf_dir`) include the paper's arm (:func:`default_urdf_path`).
"""

from __future__ import annotations

import contextlib
import os
import sys
import tempfile
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pinocchio as pin

from dep_arm.errors import UrdfError

#: Pinocchio joint models dep_arm can drive; the unbounded ones are URDF `continuous` (nq = 2).
REVOLUTE = {"JointModelRX", "JointModelRY", "JointModelRZ", "JointModelRevoluteUnaligned"}
CONTINUOUS = {"JointModelRUBX", "JointModelRUBY", "JointModelRUBZ", "JointModelRevoluteUnboundedUnaligned"}
SUPPORTED = "a fixed-base serial chain of revolute and continuous joints (fixed joints anywhere)"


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
    candidates = [f for f in range(model.nframes)
                  if model.frames[f].parentJoint == last and model.frames[f].type in kinds]
    best = max(candidates, key=lambda f: (depth(f), model.frames[f].type == pin.FrameType.BODY, f))
    return model.frames[best].name


def _joint_axis(model, j: int) -> np.ndarray:
    """Unit rotation axis (3,) of joint j in its own frame: the angular part of its motion subspace."""
    jdata = model.joints[j].createData()
    model.joints[j].calc(jdata, pin.neutral(model))
    return np.asarray(jdata.S).reshape(6, -1)[3:6, 0].copy()
