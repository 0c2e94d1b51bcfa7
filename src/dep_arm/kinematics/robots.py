"""Real arms to swap in for the paper's: URDFs with meshes from ``example-robot-data``.

``example-robot-data`` (BSD-3, ~131 MB) is the optional extra ``dep_arm[robots]``; nothing here
imports it, and without it :func:`resolve_robot` says how to install it. Its wheel installs the
robots under ``<site-packages>/cmeel.prefix/share/example-robot-data/robots/`` and their mesh URIs
read ``package://example-robot-data/...``, so the folder that resolves them is
``<prefix>/share``: Pinocchio takes it as ``package_dirs``, rerun through ``ROS_PACKAGE_PATH``
(:func:`dep_arm.recording.record_search` sets it from ``package_dirs`` while it loads the URDF).

Each robot comes with a named end-effector frame: the tool point its makers define.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from importlib import metadata
from pathlib import Path
from typing import NamedTuple

from dep_arm.errors import ParameterError, UrdfError

DISTRIBUTION = "example-robot-data"
INSTALL_HINT = "pip install 'dep_arm[robots]'"


class _Entry(NamedTuple):
    urdf: str  # relative to <prefix>/share/example-robot-data/robots
    ee_frame: str
    off_chain: tuple[str, ...]  # actuated joints that do not move ee_frame
    description: str


ROBOTS: dict[str, _Entry] = {
    "panda": _Entry(
        "panda_description/urdf/panda.urdf", "panda_hand_tcp", ("panda_finger_joint1", "panda_finger_joint2"),
        "Franka Emika Panda: 7 revolute joints to the hand's tool centre point (panda_hand_tcp, 0.1034 m "
        "past the flange); two prismatic finger joints, one mimicking the other, off that chain"),
    "ur3": _Entry(
        "ur_description/urdf/ur3_robot.urdf", "tool0", (),
        "Universal Robots UR3: 6 revolute joints to the tool flange (tool0, the ROS-Industrial tool frame)"),
    "ur5": _Entry(
        "ur_description/urdf/ur5_robot.urdf", "tool0", (),
        "Universal Robots UR5: 6 revolute joints to the tool flange (tool0, the ROS-Industrial tool frame)"),
    "ur10": _Entry(
        "ur_description/urdf/ur10_robot.urdf", "tool0", (),
        "Universal Robots UR10: 6 revolute joints to the tool flange (tool0, the ROS-Industrial tool frame)"),
    "so101": _Entry(
        "so_arm_description/urdf/so101.urdf", "gripper_frame_link", ("gripper",),
        "SO-ARM101 (LeRobot): 5 revolute joints to the gripper's frame between the jaws (gripper_frame_link); "
        "the revolute jaw joint 'gripper' is off that chain"),
    "xarm7": _Entry(
        "xarm_description/urdf/xarm7.urdf", "link_eef", (),
        "UFACTORY xArm7: 7 revolute joints to the end-effector flange (link_eef)"),
    "kinova": _Entry(
        "kinova_description/robots/kinova.urdf", "j2s6s200_end_effector", (),
        "Kinova Jaco 2 (j2s6s200): 6 joints, three of them continuous, to the hand's end-effector frame "
        "(j2s6s200_end_effector); the fingers are fixed"),
}


@dataclass(frozen=True)
class RobotDescription:
    """Where a robot's URDF is and how to load it.

    Attributes:
        name: the name :func:`resolve_robot` knows it by, e.g. "panda".
        urdf_path: the URDF file (absolute).
        package_dirs: folders that resolve its ``package://`` mesh URIs: Pinocchio's
            ``package_dirs``, rerun's ``ROS_PACKAGE_PATH`` (see :attr:`ros_package_path`).
        ee_frame: the end-effector frame dep_arm drives.
        description: what the robot is and why that frame.
        off_chain_joints: actuated joints that do not move ``ee_frame`` (grippers). dep_arm
            cannot drive prismatic or mimic joints even off the chain, so these must be locked
            when the arm is loaded.
        version: the installed example-robot-data version.
    """

    name: str
    urdf_path: Path
    package_dirs: tuple[Path, ...]
    ee_frame: str
    description: str
    off_chain_joints: tuple[str, ...] = ()
    version: str = ""

    @property
    def ros_package_path(self) -> str:
        """``ROS_PACKAGE_PATH`` value under which rerun finds the meshes."""
        return os.pathsep.join(str(d) for d in self.package_dirs)


def robot_names() -> list[str]:
    """The robots :func:`resolve_robot` knows, sorted."""
    return sorted(ROBOTS)


def _share() -> tuple[Path, str]:
    """``<prefix>/share`` of the installed example-robot-data and its version."""
    try:
        dist = metadata.distribution(DISTRIBUTION)
    except metadata.PackageNotFoundError:
        raise UrdfError(
            f"the real robots ({', '.join(robot_names())}) come from the optional package {DISTRIBUTION} "
            f"(~131 MB), which is not installed: {INSTALL_HINT}"
        ) from None
    share = Path(dist.locate_file("cmeel.prefix/share")).absolute()
    if not (share / DISTRIBUTION / "robots").is_dir():
        raise UrdfError(
            f"{DISTRIBUTION} {dist.version} is installed but has no robots folder at "
            f"{share / DISTRIBUTION / 'robots'}; reinstall it: {INSTALL_HINT}"
        )
    return share, dist.version


def resolve_robot(name: str) -> RobotDescription:
    """The URDF, mesh folders and end-effector frame of the robot called ``name``.

    Raises:
        ParameterError: ``name`` is not one of :func:`robot_names`.
        UrdfError: example-robot-data is not installed (the message gives the install
            command), or its version lacks this robot's file.
    """
    if name not in ROBOTS:
        raise ParameterError("robot", name, f"must be one of {', '.join(robot_names())}")
    entry = ROBOTS[name]
    share, version = _share()
    urdf = share / DISTRIBUTION / "robots" / entry.urdf
    if not urdf.is_file():
        raise UrdfError(f"robot {name!r}: {DISTRIBUTION} {version} has no {entry.urdf} (looked at {urdf}); "
                        f"dep_arm's robot table was made with {DISTRIBUTION} 6.0.0")
    return RobotDescription(name=name, urdf_path=urdf, package_dirs=(share,), ee_frame=entry.ee_frame,
                            description=entry.description, off_chain_joints=entry.off_chain, version=version)
