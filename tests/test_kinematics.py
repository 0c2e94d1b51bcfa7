"""Kinematics: the URDF loads into Pinocchio, FK/IK are right, the fast chain equals Pinocchio."""

from __future__ import annotations

import json
import math
import subprocess
import sys
import warnings

import numpy as np
import pytest

from dep_arm.errors import FrameError, OutOfReachError, UrdfError
from dep_arm.kinematics import DEFAULT_URDF, Arm

with warnings.catch_warnings():
    # dep_arm.numerics.jit passes nopython=True to numba.njit, which warns that it is redundant.
    warnings.filterwarnings("ignore", message="nopython is set for njit", category=RuntimeWarning)
    from dep_arm.kinematics.chain import KinematicChain, chain_position_reference

L1 = L2 = 0.5  # [m], paper §2.3

LIMIT = '<limit lower="{lo}" upper="{hi}" effort="1" velocity="1"/>'


def joint(name, parent, child, kind="revolute", xyz="0 0 0", rpy="0 0 0", axis="0 0 1", lo=-2.5, hi=2.5, extra=""):
    """One URDF <joint> element; revolute/prismatic ones get limits [lo, hi]."""
    limit = LIMIT.format(lo=lo, hi=hi) if kind in ("revolute", "prismatic") else ""
    axis_xml = f'<axis xyz="{axis}"/>' if kind not in ("fixed", "floating") else ""
    return (
        f'<joint name="{name}" type="{kind}"><parent link="{parent}"/><child link="{child}"/>'
        f'<origin xyz="{xyz}" rpy="{rpy}"/>{axis_xml}{limit}{extra}</joint>'
    )


def write_urdf(tmp_path, name, *joints, base="base"):
    """A URDF named `name` from joint elements; links are every parent and child mentioned."""
    links = [base] + [j.split('child link="')[1].split('"')[0] for j in joints]
    body = "".join(f'<link name="{link}"/>' for link in dict.fromkeys(links)) + "".join(joints)
    path = tmp_path / f"{name}.urdf"
    path.write_text(f'<?xml version="1.0"?><robot name="{name}">{body}</robot>')
    return path


# Test arms, each exercising one thing the chain must get right.
ARMS = {
    "offset_3dof": lambda tmp: write_urdf(
        tmp, "offset_3dof",
        joint("a", "base", "l1", xyz="0.1 -0.2 0.3", rpy="0.2 -0.1 0.4", axis="0 1 0"),
        joint("b", "l1", "l2", xyz="0.4 0 0.05", rpy="0 0.3 0", axis="1 0 0"),
        joint("c", "l2", "l3", xyz="0 0.3 0.1", axis="0.6 0 0.8"),
        joint("tip", "l3", "tip_link", kind="fixed", xyz="0.2 0.1 0"),
    ),
    "xz_plane": lambda tmp: write_urdf(
        tmp, "xz_plane",
        joint("a", "base", "l1", axis="0 1 0", lo=-math.pi, hi=math.pi),
        joint("b", "l1", "l2", xyz="0.6 0 0", axis="0 1 0", lo=-math.pi, hi=math.pi),
        joint("tip", "l2", "tip_link", kind="fixed", xyz="0.4 0 0"),
    ),
    "continuous": lambda tmp: write_urdf(
        tmp, "continuous",
        joint("a", "base", "l1", kind="continuous", axis="0 0 1"),
        joint("b", "l1", "l2", xyz="0.5 0 0", axis="0 1 0"),
        joint("c", "l2", "l3", kind="continuous", xyz="0.3 0 0.1", axis="0 0.6 0.8"),
        joint("tip", "l3", "tip_link", kind="fixed", xyz="0.2 0 0"),
    ),
    "fixed_between": lambda tmp: write_urdf(
        tmp, "fixed_between",
        joint("mount", "base", "pedestal", kind="fixed", xyz="0 0 0.2", rpy="0 0 0.5"),
        joint("a", "pedestal", "l1", axis="0 0 1"),
        joint("bracket", "l1", "l1b", kind="fixed", xyz="0.3 0 0", rpy="0.3 0 -0.2"),
        joint("b", "l1b", "l2", xyz="0.2 0 0", axis="0 0 1"),
        joint("tip", "l2", "tip_link", kind="fixed", xyz="0.3 0.05 0"),
    ),
}


def load(name, tmp_path):
    if name == "default":
        return Arm.from_urdf(DEFAULT_URDF)
    if name == "mid_chain":
        return Arm.from_urdf(ARMS["offset_3dof"](tmp_path), ee_frame="l2")
    return Arm.from_urdf(ARMS[name](tmp_path))


def random_thetas(arm, count, seed=1):
    return np.random.default_rng(seed).uniform(arm.lower, arm.upper, size=(count, arm.n_joints))


@pytest.fixture(scope="module")
def arm():
    return Arm.from_urdf(DEFAULT_URDF)


# --- the default arm ------------------------------------------------------------------------


def test_default_arm_has_two_joints_limited_to_plus_minus_pi_ending_at_ee_link(arm):
    assert arm.joint_names == ["joint1", "joint2"]
    assert arm.n_joints == 2 and arm.ee_frame == "ee_link"
    np.testing.assert_array_equal(arm.lower, [-math.pi, -math.pi])
    np.testing.assert_array_equal(arm.upper, [math.pi, math.pi])
    np.testing.assert_array_equal(arm.joint_centre, [0, 0])
    np.testing.assert_array_equal(arm.joint_half_range, [math.pi, math.pi])


@pytest.mark.parametrize(
    "theta, expected",
    [((0, 0), (1, 0, 0)), ((math.pi / 2, 0), (0, 1, 0)), ((0, math.pi / 2), (0.5, 0.5, 0))],
)
def test_default_arm_fk_puts_the_tip_where_the_geometry_says(arm, theta, expected):
    np.testing.assert_allclose(arm.fk(theta), expected, atol=1e-15)


def test_default_arm_fk_equals_the_two_link_formula_at_random_angles(arm):
    thetas = random_thetas(arm, 200)
    t1, t12 = thetas[:, 0], thetas.sum(axis=1)
    expected = np.stack([L1 * np.cos(t1) + L2 * np.cos(t12), L1 * np.sin(t1) + L2 * np.sin(t12), 0 * t1], axis=1)
    np.testing.assert_allclose(arm.fk_many(thetas), expected, rtol=0, atol=1e-12)


def test_default_arm_fk_agrees_with_yourdfpy(arm):
    yourdfpy = pytest.importorskip("yourdfpy")
    robot = yourdfpy.URDF.load(str(DEFAULT_URDF), load_meshes=False)
    for theta in random_thetas(arm, 20):
        # yourdfpy crashes on numpy scalars and ints and orders joints by XML: plain floats by name.
        robot.update_cfg({name: float(t) for name, t in zip(arm.joint_names, theta)})
        np.testing.assert_allclose(arm.fk(theta), robot.get_transform("ee_link")[:3, 3], rtol=0, atol=1e-10)


def test_default_arm_reaches_from_zero_to_one_metre_in_the_plane_z_equals_zero(arm):
    r_min, r_max = arm.reach_range
    assert r_min == pytest.approx(0.0, abs=1e-3) and r_max == pytest.approx(L1 + L2, abs=1e-3)
    point, normal = arm.plane
    assert abs(point[2]) < 1e-12 and abs(abs(normal[2]) - 1) < 1e-12
    origin, direction = arm.base_axis
    np.testing.assert_allclose(origin, 0, atol=1e-15)
    np.testing.assert_allclose(direction, [0, 0, 1], atol=1e-15)


def test_default_arm_workspace_bounds_are_the_unit_disc_box(arm):
    lo, hi = arm.workspace_bounds()
    np.testing.assert_allclose(lo, [-1, -1, 0], atol=1e-2)
    np.testing.assert_allclose(hi, [1, 1, 0], atol=1e-2)


def test_describe_is_json_serialisable_and_names_the_joints(arm):
    described = json.loads(json.dumps(arm.describe()))
    assert [j["name"] for j in described["joints"]] == ["joint1", "joint2"]
    assert described["ee_frame"] == "ee_link" and "ee_link" in described["frames"]
    assert described["plane"]["normal"] == [0.0, 0.0, 1.0]


def test_importing_kinematics_loads_neither_pinocchio_nor_numba_nor_yourdfpy():
    code = "import sys, dep_arm.kinematics; print(sorted({'pinocchio', 'numba', 'yourdfpy'} & set(sys.modules)))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"


# --- other arms: the chain equals Pinocchio -------------------------------------------------


@pytest.mark.parametrize("name", ["default", "mid_chain", *ARMS])
def test_chain_positions_equal_pinocchio_fk(name, tmp_path):
    arm = load(name, tmp_path)
    chain = KinematicChain.from_arm(arm)
    thetas = random_thetas(arm, 200)
    expected = arm.fk_many(thetas)
    np.testing.assert_allclose(chain.positions(thetas), expected, rtol=0, atol=1e-12)
    for theta, p in zip(thetas[:20], expected):
        np.testing.assert_allclose(chain.position(theta), p, rtol=0, atol=1e-12)
        np.testing.assert_allclose(chain_position_reference(chain, theta), p, rtol=0, atol=1e-12)


@pytest.mark.parametrize("name", ["default", *ARMS])
def test_chain_base_axis_is_the_arms_first_joint_axis(name, tmp_path):
    arm = load(name, tmp_path)
    for got, want in zip(KinematicChain.from_arm(arm).base_axis, arm.base_axis):
        np.testing.assert_allclose(got, want, atol=1e-15)


def test_an_ee_frame_mid_chain_ignores_the_joints_below_it(tmp_path):
    arm = load("mid_chain", tmp_path)
    theta = np.array([0.3, -0.4, 0.0])
    moved = theta + [0, 0, 1.0]
    np.testing.assert_allclose(arm.fk(theta), arm.fk(moved), atol=1e-15)
    assert KinematicChain.from_arm(arm).joint_index.tolist() == [0, 1]


def test_continuous_joints_are_read_as_angles_within_plus_minus_pi(tmp_path):
    arm = load("continuous", tmp_path)
    assert arm.continuous.tolist() == [True, False, True]
    np.testing.assert_array_equal(arm.lower[[0, 2]], -math.pi)
    theta = np.array([3.0, -1.2, -2.9])
    q = arm.theta_to_q(theta)
    assert q.shape == (arm.model.nq,) == (5,)
    np.testing.assert_allclose(arm.q_to_theta(q), theta, atol=1e-15)


def test_xz_arm_moves_in_the_plane_y_equals_zero(tmp_path):
    arm = load("xz_plane", tmp_path)
    point, normal = arm.plane
    np.testing.assert_allclose(np.abs(normal), [0, 1, 0], atol=1e-15)
    assert arm.reach_range[1] == pytest.approx(1.0, abs=1e-6)
    assert np.all(np.abs(arm.fk_many(random_thetas(arm, 50))[:, 1]) < 1e-15)


def test_a_3d_arm_has_no_plane(tmp_path):
    assert load("offset_3dof", tmp_path).plane is None


def test_the_default_ee_frame_is_the_deepest_link_below_the_last_joint(tmp_path):
    path = write_urdf(
        tmp_path, "two_tips",
        joint("a", "base", "l1"),
        joint("tool", "l1", "tool_link", kind="fixed", xyz="0.3 0 0"),
        joint("tcp", "tool_link", "tcp_link", kind="fixed", xyz="0.1 0 0"),
        joint("camera", "l1", "camera_link", kind="fixed", xyz="0 0.1 0"),
    )
    assert Arm.from_urdf(path).ee_frame == "tcp_link"


# --- inverse kinematics ---------------------------------------------------------------------


def test_ik_round_trips_random_reachable_positions_on_the_default_arm(arm):
    rng = np.random.default_rng(2)
    for r, phi in zip(rng.uniform(0.05, 0.95, 20), rng.uniform(-math.pi, math.pi, 20)):
        target = np.array([r * math.cos(phi), r * math.sin(phi), 0.0])
        theta = arm.ik(target)
        assert np.all(theta >= arm.lower) and np.all(theta <= arm.upper)
        np.testing.assert_allclose(arm.fk(theta), target, rtol=0, atol=1e-6)


@pytest.mark.parametrize("name", ["offset_3dof", "continuous", "fixed_between"])
def test_ik_round_trips_positions_the_arm_was_put_at(name, tmp_path):
    arm = load(name, tmp_path)
    centre, half = arm.joint_centre, arm.joint_half_range
    for theta in centre + 0.6 * half * np.random.default_rng(3).uniform(-1, 1, (5, arm.n_joints)):
        target = arm.fk(theta)
        np.testing.assert_allclose(arm.fk(arm.ik(target)), target, rtol=0, atol=1e-6)


def test_ik_chooses_the_elbow_nearest_the_joint_range_centre(arm):
    target = np.array([0.3, 0.6, 0.0])
    # The two elbows, from the law of cosines.
    elbow = math.acos((target @ target - L1**2 - L2**2) / (2 * L1 * L2))
    solutions = []
    for t2 in (elbow, -elbow):
        t1 = math.atan2(target[1], target[0]) - math.atan2(L2 * math.sin(t2), L1 + L2 * math.cos(t2))
        solutions.append(np.array([(t1 + math.pi) % (2 * math.pi) - math.pi, t2]))
    nearest = min(solutions, key=lambda s: np.linalg.norm(s / arm.joint_half_range))
    np.testing.assert_allclose(arm.ik(target), nearest, atol=1e-5)


def test_ik_is_deterministic(arm):
    np.testing.assert_array_equal(arm.ik([0.2, -0.5, 0]), arm.ik([0.2, -0.5, 0]))


def test_ik_is_exact_to_the_last_bits_of_the_kernels_forward_kinematics(arm):
    rng = np.random.default_rng(5)
    for r, phi in zip(rng.uniform(0.05, 0.95, 20), rng.uniform(-math.pi, math.pi, 20)):
        target = np.array([r * math.cos(phi), r * math.sin(phi), 0.0])
        assert np.linalg.norm(arm.chain.position(arm.ik(target)) - target) < 2e-16  # DLS alone: 1e-6


def test_ik_gives_the_same_bits_when_its_search_rounds_differently(arm, monkeypatch):
    # Another CPU's LAPACK/BLAS/libm moves the DLS answer by a few ulps (measured: Xeon vs Zen 2);
    # the polish must take every such answer to the same θ, bit for bit.
    from dep_arm.kinematics import ik

    searched = []
    polish = ik.polish
    monkeypatch.setattr(ik, "polish", lambda arm, theta, target: searched.append(theta) or polish(arm, theta, target))
    rng = np.random.default_rng(6)
    for r, phi in zip(rng.uniform(0.05, 0.95, 20), rng.uniform(-math.pi, math.pi, 20)):
        target = np.array([r * math.cos(phi), r * math.sin(phi), 0.0])
        exact = arm.ik(target)
        for ulps in (-7, -1, 1, 3, 40):
            np.testing.assert_array_equal(polish(arm, searched[-1] + ulps * np.spacing(searched[-1]), target), exact)


@pytest.mark.parametrize("target, why", [((1.5, 0, 0), "outside the reachable range"),
                                         ((0, 0, 0.3), "off the arm's plane")])
def test_ik_of_an_unreachable_position_says_what_is_reachable(arm, target, why):
    with pytest.raises(OutOfReachError, match="reachable range is 0.000-1.000 m") as info:
        arm.ik(target)
    assert why in str(info.value)
    with pytest.raises(OutOfReachError, match=why):
        arm.check_reachable(target)


# --- what from_urdf rejects -----------------------------------------------------------------


def test_a_missing_urdf_is_reported_with_its_path(tmp_path):
    with pytest.raises(UrdfError, match="URDF file not found: .*nowhere.urdf"):
        Arm.from_urdf(tmp_path / "nowhere.urdf")


@pytest.mark.parametrize(
    "text, reason",
    [
        ('<robot name="x"><link name="a"></robot>', "XML_ERROR_MISMATCHED_ELEMENT"),
        (
            '<robot name="x"><link name="a"/><link name="b"/><joint name="j" type="revolute">'
            '<parent link="a"/><child link="b"/><axis xyz="0 0 1"/></joint></robot>',
            "does not specify limits",
        ),
    ],
)
def test_a_malformed_urdf_reports_the_parsers_reason(tmp_path, text, reason):
    path = tmp_path / "bad.urdf"
    path.write_text(text)
    with pytest.raises(UrdfError, match=reason):
        Arm.from_urdf(path)


UNSUPPORTED = {
    "all_fixed": (["no actuated joints"], [joint("f", "base", "l1", kind="fixed")]),
    "prismatic": (["'slide'", "prismatic"], [joint("slide", "base", "l1", kind="prismatic", axis="1 0 0")]),
    "floating": (["'free'", "floating"], [joint("free", "base", "l1", kind="floating"), joint("a", "l1", "l2")]),
    "planar": (["'flat'", "planar"], [joint("flat", "base", "l1", kind="planar"), joint("a", "l1", "l2")]),
    "mimic": (
        ["'b' mimics 'a'"],
        [joint("a", "base", "l1"), joint("b", "l1", "l2", xyz="1 0 0", extra='<mimic joint="a" multiplier="1"/>')],
    ),
    "branching": (
        ["branches", "'b'", "'c'"],
        [joint("a", "base", "l1"), joint("b", "l1", "l2", xyz="1 0 0"), joint("c", "l1", "l3", xyz="0 1 0")],
    ),
}


@pytest.mark.parametrize("case", UNSUPPORTED)
def test_an_unsupported_arm_is_rejected_saying_which_joint_and_what_is_supported(tmp_path, case):
    fragments, joints = UNSUPPORTED[case]
    with pytest.raises(UrdfError) as info:
        Arm.from_urdf(write_urdf(tmp_path, case, *joints))
    message = str(info.value)
    assert all(f in message for f in fragments), message
    assert "serial chain of revolute and continuous joints" in message


def test_an_unknown_ee_frame_is_rejected_listing_the_frames():
    with pytest.raises(FrameError, match="'hand'.*ee_link") as info:
        Arm.from_urdf(DEFAULT_URDF, ee_frame="hand")
    assert "link2" in info.value.available


def test_an_ee_frame_on_the_base_is_rejected():
    with pytest.raises(UrdfError, match="fixed to the base"):
        Arm.from_urdf(DEFAULT_URDF, ee_frame="base_link")
