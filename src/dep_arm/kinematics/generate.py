"""Planar n-link arms as URDF files, written with yourdfpy and proven by Pinocchio and rerun.

The arm generalises the paper's (urdf/planar_2dof, Birrell, Abdulali & Iida 2022 §2.3) to n
segments: a fixed base, segment i of length l_i along its link's x axis, revolute joints with
parallel axes, limits ±π [rad] (θ = π y, eq 11), and a fixed end-effector frame ``ee_link`` at
the tip. Geometry conventions, with φ_i = θ_1 + … + θ_i and o the base offset:

* ``plane="xy"``: joint axes +z; ee = o + Σ l_i (cos φ_i, sin φ_i, 0).
* ``plane="xz"``: joint axes −y; ee = o + Σ l_i (cos φ_i, 0, sin φ_i). About +y a positive angle
  would turn +x toward −z; about −y it turns +x toward +z, so the formula is the xy one with y
  renamed z, and seen from −y (x right, z up) positive angles turn counter-clockwise, as the xy
  arm seen from +z.

:func:`planar_fk` is that formula, the oracle the tests hold Pinocchio to. yourdfpy is imported
inside the functions: ``import yourdfpy`` costs ~1 s (ECOSYSTEM.md).
"""

from __future__ import annotations

import contextlib
import math
import os
import re
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from dep_arm.checks import is_real
from dep_arm.errors import ParameterError, UrdfError

if TYPE_CHECKING:
    import yourdfpy

PLANES = ("xy", "xz")
#: World direction of every joint axis, per plane.
AXES = {"xy": (0.0, 0.0, 1.0), "xz": (0.0, -1.0, 0.0)}

#: Aluminium [kg/m³]: the default density of every part, as in urdf/planar_2dof.
ALUMINIUM = 2700.0
#: Segment bar cross-section [m]: width in the arm's plane, thickness along the joint axis
#: (urdf/planar_2dof's 0.04 × 0.02 m).
BAR_WIDTH, BAR_THICKNESS = 0.04, 0.02
#: Base cylinder [m], its centre this far behind the arm's plane, along −axis: the top face sits
#: 0.01 m behind the plane, as urdf/planar_2dof's.
BASE_RADIUS, BASE_HEIGHT, BASE_DEPTH = 0.06, 0.05, 0.035
HUB_RADIUS, HUB_HEIGHT = 0.03, 0.03
EE_RADIUS = 0.02
#: Placeholders URDF requires; dep_arm ignores them [N·m], [rad/s].
EFFORT, VELOCITY = 10.0, 2 * math.pi
#: Significant digits of written masses [kg] and inertias [kg·m²]: readable, and far finer than
#: anything dep_arm uses them for (nothing: its kinematics need no masses).
DIGITS = 6
#: Segment colours (RGBA), repeating after the last; the first two are urdf/planar_2dof's.
PALETTE = (
    ("blue", (0.16, 0.45, 0.80, 1.0)),
    ("orange", (0.95, 0.55, 0.15, 1.0)),
    ("green", (0.20, 0.65, 0.30, 1.0)),
    ("purple", (0.55, 0.35, 0.75, 1.0)),
    ("teal", (0.10, 0.60, 0.65, 1.0)),
    ("yellow", (0.90, 0.75, 0.15, 1.0)),
)
FIXED_MATERIALS = (
    ("base_grey", (0.35, 0.35, 0.38, 1.0)),
    ("hub_dark", (0.12, 0.12, 0.14, 1.0)),
    ("ee_red", (0.85, 0.15, 0.15, 1.0)),
)
_NAME = re.compile(r"[A-Za-z_][A-Za-z0-9_.-]*\Z")
#: Tolerance [m] of the written file's FK against :func:`planar_fk`.
_FK_CHECK = 1e-9


#: Segment lengths [m] a generated arm may have.
MIN_LINK, MAX_LINK = 1e-6, 1e3


def check_links(links) -> tuple[float, ...]:
    """Segment lengths as floats [m]; ParameterError unless ≥ 1 finite lengths > 0."""
    example = "a list of segment lengths > 0 [m], e.g. [0.4, 0.35, 0.25]"
    if isinstance(links, (str, bytes)) or not isinstance(links, (Sequence, np.ndarray)):
        raise ParameterError("links", links, f"must be {example}")
    links = list(links)
    if not links:
        raise ParameterError("links", links, f"is empty: an arm needs at least one segment; give {example}")
    for i, length in enumerate(links):
        if not is_real(length):
            raise ParameterError(f"links[{i}]", length, "must be a number: a segment length > 0 [m]")
        if not math.isfinite(length) or not MIN_LINK <= length <= MAX_LINK:
            raise ParameterError(f"links[{i}]", length, f"must be a segment length from {MIN_LINK:g} to {MAX_LINK:g} m "
                                 "(beyond, workspace sums and squared distances lose their precision or overflow)")
    return tuple(float(length) for length in links)


def check_plane(plane) -> str:
    if plane not in PLANES:
        raise ParameterError("plane", plane, f"must be one of {', '.join(map(repr, PLANES))}")
    return plane


def _check_offset(base_offset) -> np.ndarray:
    try:
        offset = np.asarray(base_offset, dtype=float)
    except (TypeError, ValueError):
        offset = np.array([])
    if offset.shape != (3,) or not np.all(np.isfinite(offset)):
        raise ParameterError("base_offset", base_offset, "must be 3 finite coordinates X, Y, Z [m] of the first joint")
    return offset


def _check_positive(name: str, value, unit: str) -> float:
    if not is_real(value) or not math.isfinite(value) or value <= 0:
        raise ParameterError(name, value, f"must be a finite number > 0 [{unit}]")
    return float(value)


def default_name(links: Sequence[float], plane: str = "xy") -> str:
    """``planar_<n>dof``, with ``_xz`` for an arm in the xz plane."""
    return f"planar_{len(links)}dof" + ("_xz" if plane == "xz" else "")


def planar_fk(links, thetas, plane: str = "xy", base_offset=(0.0, 0.0, 0.0)) -> np.ndarray:
    """Analytic tip position [m]: o + Σ l_i (cos φ_i, sin φ_i) in the plane, φ_i = θ_1 + … + θ_i.

    Args:
        links: segment lengths (n,) [m].
        thetas: joint angles (n,) or (N, n) [rad].
    Returns:
        (3,) or (N, 3) world positions [m].
    """
    links, plane, offset = np.array(check_links(links)), check_plane(plane), _check_offset(base_offset)
    phi = np.cumsum(np.asarray(thetas, dtype=float), axis=-1)
    along, across = (np.cos(phi) * links).sum(axis=-1), (np.sin(phi) * links).sum(axis=-1)
    zero = np.zeros_like(along)
    p = np.stack([along, across, zero] if plane == "xy" else [along, zero, across], axis=-1)
    return offset + p


def _round(value: float) -> float:
    return float(f"{value:.{DIGITS}g}")


def _transform(xyz=(0.0, 0.0, 0.0), rotation=None) -> np.ndarray:
    T = np.eye(4)
    T[:3, 3] = xyz
    if rotation is not None:
        T[:3, :3] = rotation
    return T


def _box_inertia(mass: float, size) -> np.ndarray:
    a, b, c = size
    return np.diag([_round(mass * (b * b + c * c) / 12), _round(mass * (a * a + c * c) / 12),
                    _round(mass * (a * a + b * b) / 12)])


def planar_arm_urdf(
    links: Sequence[float],
    plane: str = "xy",
    *,
    name: str | None = None,
    base_offset: Sequence[float] = (0.0, 0.0, 0.0),
    density: float = ALUMINIUM,
) -> yourdfpy.URDF:
    """An n-link planar arm as a yourdfpy model (see the module docstring for the geometry).

    Args:
        links: segment lengths l_1 … l_n [m], each finite and > 0.
        plane: "xy" (joint axes +z) or "xz" (joint axes −y).
        name: the robot's name (default ``planar_<n>dof``, ``planar_<n>dof_xz``).
        base_offset: world position of the first joint [m]; the base link is the world origin.
        density: of every part [kg/m³], for the inertials (uniform bars, base cylinder, tip sphere).
    Returns:
        yourdfpy.URDF with links ``base_link, link1 … linkn, ee_link``, revolute joints
        ``joint1 … jointn`` (limits ±π [rad]) and the fixed ``ee_joint``.
    Raises:
        ParameterError: a bad argument, saying which and what is valid.
    """
    links, plane = check_links(links), check_plane(plane)
    offset = _check_offset(base_offset)
    density = _check_positive("density", density, "kg/m³")
    name = default_name(links, plane) if name is None else name
    if not isinstance(name, str) or not _NAME.match(name):
        raise ParameterError("name", name,
                             "must be a robot name of letters, digits, '_', '.', '-', not starting with a digit")

    import yourdfpy as y

    axis = np.array(AXES[plane])
    # Cylinders are along their local z: turn it onto the joint axis (about x by +90° for −y).
    turn = np.eye(3) if plane == "xy" else np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])
    # Bar size in the link frame: along x, the width in the plane, the thickness along the axis.
    def bar(length):
        return (length, BAR_WIDTH, BAR_THICKNESS) if plane == "xy" else (length, BAR_THICKNESS, BAR_WIDTH)

    def cylinder_inertial(centre):
        mass = density * math.pi * BASE_RADIUS**2 * BASE_HEIGHT
        across = _round(mass * (3 * BASE_RADIUS**2 + BASE_HEIGHT**2) / 12)
        inertia = np.diag([across, across, _round(mass * BASE_RADIUS**2 / 2)])
        return y.Inertial(origin=_transform(centre, turn), mass=_round(mass), inertia=inertia)

    colours = [(f"link{i + 1}_{PALETTE[i % len(PALETTE)][0]}", PALETTE[i % len(PALETTE)][1]) for i in range(len(links))]
    materials = [y.Material(name=n, color=y.Color(rgba=np.array(rgba))) for n, rgba in FIXED_MATERIALS + tuple(colours)]

    base_centre = offset - BASE_DEPTH * axis
    robot_links = [y.Link(
        name="base_link",
        visuals=[y.Visual(origin=_transform(base_centre, turn),
                          geometry=y.Geometry(cylinder=y.Cylinder(radius=BASE_RADIUS, length=BASE_HEIGHT)),
                          material=y.Material(name="base_grey"))],
        inertial=cylinder_inertial(base_centre),
    )]
    joints = []
    for i, length in enumerate(links):
        size = bar(length)
        mass = density * size[0] * size[1] * size[2]
        robot_links.append(y.Link(
            name=f"link{i + 1}",
            visuals=[
                y.Visual(origin=_transform((length / 2, 0.0, 0.0)), geometry=y.Geometry(box=y.Box(size=np.array(size))),
                         material=y.Material(name=colours[i][0])),
                y.Visual(origin=_transform(rotation=turn),
                         geometry=y.Geometry(cylinder=y.Cylinder(radius=HUB_RADIUS, length=HUB_HEIGHT)),
                         material=y.Material(name="hub_dark")),
            ],
            inertial=y.Inertial(origin=_transform((length / 2, 0.0, 0.0)), mass=_round(mass),
                                inertia=_box_inertia(mass, size)),
        ))
        joints.append(y.Joint(
            name=f"joint{i + 1}", type="revolute",
            parent="base_link" if i == 0 else f"link{i}", child=f"link{i + 1}",
            origin=_transform(offset if i == 0 else (links[i - 1], 0.0, 0.0)), axis=axis.copy(),
            limit=y.Limit(lower=-math.pi, upper=math.pi, effort=EFFORT, velocity=VELOCITY),
        ))
    ee_mass = density * 4 / 3 * math.pi * EE_RADIUS**3
    ee_inertia = _round(2 / 5 * ee_mass * EE_RADIUS**2)
    robot_links.append(y.Link(
        name="ee_link",
        visuals=[y.Visual(origin=_transform(), geometry=y.Geometry(sphere=y.Sphere(radius=EE_RADIUS)),
                          material=y.Material(name="ee_red"))],
        inertial=y.Inertial(origin=_transform(), mass=_round(ee_mass), inertia=np.diag([ee_inertia] * 3)),
    ))
    joints.append(y.Joint(name="ee_joint", type="fixed", parent=f"link{len(links)}", child="ee_link",
                          origin=_transform((links[-1], 0.0, 0.0))))
    robot = y.Robot(name=name, links=robot_links, joints=joints, materials=materials)
    return y.URDF(robot=robot, build_scene_graph=True, load_meshes=False)


def _provenance(links, plane, offset, name, density) -> str:
    # No "--" in an XML comment, and ASCII only: urdfdom and rerun both read it.
    extra = "" if density == ALUMINIUM else f", density={density!r}"
    call = (f"write_planar_arm(links=[{', '.join(repr(v) for v in links)}], plane={plane!r}, "
            f"name={name!r}, base_offset=({', '.join(repr(float(v)) for v in offset)}){extra})")
    axis = "+z" if plane == "xy" else "-y"
    return (f" Generated by dep_arm.kinematics.generate.{call}. {len(links)} revolute joints about {axis}, "
            f"limits +-pi rad, segments along x, end-effector frame ee_link at the tip. Regenerate rather "
            f"than edit: the generator's module docstring states the conventions. ")


def write_planar_arm(
    links: Sequence[float],
    path: str | os.PathLike,
    plane: str = "xy",
    *,
    name: str | None = None,
    base_offset: Sequence[float] = (0.0, 0.0, 0.0),
    density: float = ALUMINIUM,
) -> Path:
    """Write :func:`planar_arm_urdf` to ``path`` and prove it loads; returns the absolute path.

    The file is written next to ``path`` under a temporary name, loaded by Pinocchio
    (:meth:`dep_arm.kinematics.Arm.from_urdf`, with its FK checked against :func:`planar_fk`)
    and by rerun, and only then moved onto ``path`` (replacing a file there). Missing parent
    folders are created.

    Raises:
        ParameterError: a bad argument (see :func:`planar_arm_urdf`).
        UrdfError: ``path`` cannot be written, or the written file does not load as the arm asked for.
    """
    urdf = planar_arm_urdf(links, plane, name=name, base_offset=base_offset, density=density)
    links, offset = check_links(links), _check_offset(base_offset)
    path = Path(path).absolute()
    if path.is_dir():
        raise UrdfError(f"cannot write the URDF to {path}: it is a folder; "
                        f"give a file path such as {path / 'arm.urdf'}")
    blocking = next((p for p in path.parents if p.exists() and not p.is_dir()), None)
    if blocking is not None:
        raise UrdfError(f"cannot write the URDF to {path}: {blocking} is a file, not a folder")
    from lxml import etree  # yourdfpy's XML library

    tree = urdf.write_xml()
    root = tree.getroot()
    for element in root.iter("origin"):
        # yourdfpy writes the rpy of an identity rotation as "0.0 -0.0 0.0"; −0 means nothing here.
        for key in ("xyz", "rpy"):
            element.set(key, " ".join(repr(float(v) + 0.0) for v in element.get(key).split()))
    root.insert(0, etree.Comment(_provenance(links, plane, offset, urdf.robot.name, float(density))))
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
            # Written by Python, not lxml: lxml reports a full disk as an empty document, not an error.
            data = etree.tostring(tree, xml_declaration=True, pretty_print=True, encoding="UTF-8")
            with open(tmp, "wb") as f:
                f.write(data)
                f.flush()
                os.fsync(f.fileno())
            _validate(tmp, links, plane, offset)
            os.replace(tmp, path)
        finally:
            with contextlib.suppress(OSError):
                tmp.unlink(missing_ok=True)
    except OSError as e:
        import errno

        from dep_arm._files import describe_os_error
        from dep_arm.errors import OutputError

        reason = describe_os_error(e, path.parent)
        if e.errno in (errno.EACCES, errno.EPERM, errno.EROFS) and reason != "no space left on device":
            raise UrdfError(f"cannot write the URDF to {path}: {reason}") from None  # the path chosen
        raise OutputError(f"cannot write the URDF to {path}: {reason}; nothing was written there") from None
    return path


def _validate(path: Path, links: tuple[float, ...], plane: str, offset: np.ndarray) -> None:
    """UrdfError unless Pinocchio and rerun load ``path`` as the planar arm of ``links``."""
    from dep_arm.kinematics.arm import Arm

    arm = Arm.from_urdf(path)
    want = [f"joint{i + 1}" for i in range(len(links))]
    if arm.joint_names != want or arm.ee_frame != "ee_link":
        raise UrdfError(f"the written URDF {path} has joints {arm.joint_names} ending at {arm.ee_frame!r}; "
                        f"expected {want} ending at 'ee_link'")
    # A fixed, non-trivial pose: a wrong axis sign or origin shows here, where θ = 0 hides it.
    theta = np.linspace(0.3, -0.9, len(links))
    got, expected = arm.fk(theta), planar_fk(links, theta, plane, offset)
    if not np.allclose(got, expected, rtol=0, atol=_FK_CHECK):
        raise UrdfError(f"the written URDF {path} puts the tip at {got.tolist()} m for θ = {theta.tolist()} rad; "
                        f"the planar formula says {expected.tolist()} m")
    import rerun as rr

    try:
        tree = rr.urdf.UrdfTree.from_file_path(path)
    except Exception as e:  # rerun raises plain exceptions for unreadable URDFs
        raise UrdfError(f"rerun cannot load the written URDF {path}: {e}") from e
    moving = [j.name for j in tree.joints() if j.joint_type != "fixed"]
    if moving != want:
        raise UrdfError(f"rerun reads the written URDF {path} with actuated joints {moving}; expected {want}")
