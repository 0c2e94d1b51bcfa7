"""The arm in a recording: its URDF logged once as static, its joints posed over a timeline."""

from __future__ import annotations

import os
from collections.abc import Sequence
from contextlib import contextmanager
from pathlib import Path

import numpy as np

from dep_arm.errors import RecordingError

#: Entity of the static transform from the implicit world frame to the URDF's root link.
ROOT_BRIDGE = "world/tf/root"


@contextmanager
def ros_package_path(package_dirs: Sequence[Path | str] | None):
    """``ROS_PACKAGE_PATH`` extended by ``package_dirs`` for the duration, then restored: rerun
    resolves ``package://`` mesh URIs through it alone."""
    if not package_dirs:
        yield
        return
    old = os.environ.get("ROS_PACKAGE_PATH")
    dirs = [str(Path(d).absolute()) for d in package_dirs]
    os.environ["ROS_PACKAGE_PATH"] = os.pathsep.join(dirs + ([old] if old else []))
    try:
        yield
    finally:
        if old is None:
            os.environ.pop("ROS_PACKAGE_PATH", None)
        else:
            os.environ["ROS_PACKAGE_PATH"] = old


def log_posed_urdf(rec, urdf: str, joint_names: Sequence[str], angles: np.ndarray, indexes, package_dirs=None,
                   base_rotation=None):
    """Log the URDF under ``world`` (static) and pose its joints: column j of ``angles`` (T, n) [rad]
    is joint ``joint_names[j]`` at the T rows of ``indexes`` (rerun time columns). Returns the tree.

    ``base_rotation`` (3×3, world from base) turns the whole arm, e.g. into a vertical plane.

    Raises:
        RecordingError: rerun cannot read the URDF, or a name is not one of its actuated joints.
    """
    import rerun as rr

    with ros_package_path(package_dirs):
        try:
            tree = rr.urdf.UrdfTree.from_file_path(urdf, "world", static_transform_entity_path="world/tf/urdf_static")
            tree.log_urdf_to_recording(rec)
        except Exception as e:  # rerun raises plain exceptions for unreadable URDFs
            raise RecordingError(f"rerun cannot load the URDF {urdf!r}: {e}") from e
    # The URDF lives in named frames (link names); our entities in implicit ones (tf#/<path>).
    turn = {} if base_rotation is None else {"mat3x3": np.asarray(base_rotation, dtype=float)}
    rec.log(ROOT_BRIDGE, rr.Transform3D(parent_frame="tf#/world", child_frame=tree.root_link().name, **turn),
            static=True)
    actuated = [j.name for j in tree.joints() if j.joint_type != "fixed"]
    for column, name in enumerate(joint_names):
        joint = tree.get_joint_by_name(name)
        if joint is None or joint.joint_type == "fixed":
            raise RecordingError(f"joint {name!r} is not an actuated joint of {urdf!r}; "
                                 f"its actuated joints are: {', '.join(actuated)}")
        rec.send_columns(f"world/tf/{name}", indexes=indexes,
                         columns=joint.compute_transform_columns(angles[:, column].tolist(), clamp=False))
    return tree
