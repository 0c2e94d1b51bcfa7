"""Other arms: generated planar URDFs, the shipped planar_3dof, and real robots (optional extra)."""

from __future__ import annotations

import inspect
import math
import subprocess
import sys
from importlib import metadata
from pathlib import Path

import numpy as np
import pytest

from dep_arm.errors import OutOfReachError, ParameterError, UrdfError
from dep_arm.kinematics import Arm
from dep_arm.kinematics import robots as robots_module
from dep_arm.kinematics.generate import planar_arm_urdf, planar_fk, write_planar_arm
from dep_arm.kinematics.robots import resolve_robot, robot_names
from dep_arm.search.grid import Grid
from dep_arm.search.search import circle_radius_range, make_circle_task, search, start_pose
from dep_arm.tasks import ReachTask

REPO = Path(__file__).resolve().parents[1]
PLANAR_2DOF = REPO / "urdf" / "planar_2dof" / "planar_2dof.urdf"
PLANAR_3DOF = REPO / "urdf" / "planar_3dof" / "planar_3dof.urdf"
PLANAR_3DOF_LINKS = [0.4, 0.35, 0.25]

#: (links [m], plane, base offset [m]) of the generated arms under test.
GENERATED = {
    "xy_3": ([0.4, 0.35, 0.25], "xy", (0.0, 0.0, 0.0)),
    "xy_offset_1": ([0.7], "xy", (0.3, -0.1, 0.25)),
    "xy_offset_5": ([0.3, 0.25, 0.2, 0.15, 0.1], "xy", (-0.2, 0.4, 1.0)),
    "xz_offset_3": ([0.5, 0.3, 0.2], "xz", (0.1, -0.2, 0.5)),
    "xz_2": ([0.6, 0.4], "xz", (0.0, 0.0, 0.0)),
}


@pytest.fixture(scope="module")
def generated(tmp_path_factory):
    """name → (Arm, links, plane, offset) for every GENERATED arm, written once."""
    folder = tmp_path_factory.mktemp("generated")
    arms = {}
    for name, (links, plane, offset) in GENERATED.items():
        path = write_planar_arm(links, folder / f"{name}.urdf", plane=plane, base_offset=offset)
        arms[name] = (Arm.from_urdf(path), links, plane, np.array(offset))
    return arms


def random_thetas(arm, count, seed=7):
    return np.random.default_rng(seed).uniform(arm.lower, arm.upper, size=(count, arm.n_joints))


def rerun_rows(path: Path, component: str, content: str = "/**") -> int:
    from rerun.chunk import RrdReader

    return sum(chunk.num_rows for chunk in RrdReader(path).stream().filter(content=content, components=[component]))


def log_urdf(urdf: Path, rrd: Path):
    """Load `urdf` with rerun and log it into a recording saved to `rrd`; returns the tree."""
    import rerun as rr

    rec = rr.RecordingStream("dep_arm_test", recording_id="urdf")
    rec.save(rrd)
    tree = rr.urdf.UrdfTree.from_file_path(urdf)
    tree.log_urdf_to_recording(rec)
    rec.flush()
    rec.disconnect()
    return tree


# --- generated planar arms: they load, and mean what was asked ------------------------------


@pytest.mark.parametrize("name", GENERATED)
def test_a_generated_arm_loads_in_pinocchio_with_n_joints_limited_to_plus_minus_pi(generated, name):
    arm, links, plane, offset = generated[name]
    assert arm.joint_names == [f"joint{i + 1}" for i in range(len(links))]
    assert arm.ee_frame == "ee_link"
    np.testing.assert_array_equal(arm.lower, -math.pi)
    np.testing.assert_array_equal(arm.upper, math.pi)
    expected_axis = [0, 0, 1] if plane == "xy" else [0, -1, 0]
    np.testing.assert_allclose(arm.base_axis[0], offset, atol=1e-15)
    np.testing.assert_allclose(arm.base_axis[1], expected_axis, atol=1e-15)


@pytest.mark.parametrize("name", GENERATED)
def test_a_generated_arm_loads_in_rerun_with_every_part_drawn(generated, name, tmp_path):
    arm, links, _, _ = generated[name]
    tree = log_urdf(arm.urdf_path, tmp_path / "arm.rrd")
    assert [j.name for j in tree.joints() if j.joint_type != "fixed"] == arm.joint_names
    assert tree.root_link().name == "base_link"
    # Bars; hubs and the base; the tip.
    assert rerun_rows(tmp_path / "arm.rrd", "Boxes3D:half_sizes") == len(links)
    assert rerun_rows(tmp_path / "arm.rrd", "Cylinders3D:radii") == len(links) + 1
    assert rerun_rows(tmp_path / "arm.rrd", "Ellipsoids3D:half_sizes") == 1


@pytest.mark.parametrize("name", GENERATED)
def test_generated_fk_is_the_sum_of_the_link_vectors(generated, name):
    arm, links, plane, offset = generated[name]
    thetas = random_thetas(arm, 200)
    np.testing.assert_allclose(arm.fk_many(thetas), planar_fk(links, thetas, plane, offset), rtol=0, atol=1e-12)


@pytest.mark.parametrize("name", GENERATED)
def test_the_chain_of_a_generated_arm_equals_pinocchio(generated, name):
    arm = generated[name][0]
    thetas = random_thetas(arm, 200, seed=8)
    expected = arm.fk_many(thetas)
    np.testing.assert_allclose(arm.chain.positions(thetas), expected, rtol=0, atol=1e-12)
    for theta, p in zip(thetas[:20], expected):
        np.testing.assert_allclose(arm.chain.position(theta), p, rtol=0, atol=1e-12)


@pytest.mark.parametrize("name", ["xy_3", "xz_offset_3"])
def test_the_yourdfpy_model_agrees_with_the_planar_formula(generated, name):
    _, links, plane, offset = generated[name]
    urdf = planar_arm_urdf(links, plane, base_offset=offset)
    assert urdf.validate()
    for theta in np.random.default_rng(9).uniform(-math.pi, math.pi, size=(10, len(links))):
        # yourdfpy wants plain floats by joint name.
        urdf.update_cfg({f"joint{i + 1}": float(t) for i, t in enumerate(theta)})
        np.testing.assert_allclose(urdf.get_transform("ee_link")[:3, 3], planar_fk(links, theta, plane, offset),
                                   rtol=0, atol=1e-12)


def test_a_positive_angle_turns_an_xz_arm_from_plus_x_up_toward_plus_z(generated):
    arm, links, _, offset = generated["xz_2"]
    np.testing.assert_allclose(arm.fk([math.pi / 2, 0.0]), offset + [0, 0, sum(links)], atol=1e-15)
    np.testing.assert_allclose(arm.fk([0.0, math.pi / 2]), offset + [links[0], 0, links[1]], atol=1e-15)


MULTI_JOINT = [name for name, (links, _, _) in GENERATED.items() if len(links) > 1]


@pytest.mark.parametrize("name", MULTI_JOINT)
def test_a_generated_arm_moves_in_its_plane_and_reaches_its_length(generated, name):
    arm, links, plane, offset = generated[name]
    point, normal = arm.plane
    np.testing.assert_allclose(np.abs(normal), [0, 0, 1] if plane == "xy" else [0, 1, 0], atol=1e-15)
    assert (point - offset) @ normal == pytest.approx(0.0, abs=1e-15)
    r_min, r_max = arm.reach_range
    assert r_max == pytest.approx(sum(links), abs=1e-6)
    assert r_min == pytest.approx(max(0.0, links[0] - sum(links[1:])), abs=1e-3)


def test_a_one_joint_arm_reaches_exactly_its_length(generated):
    arm, links, _, _ = generated["xy_offset_1"]
    assert arm.reach_range == pytest.approx((links[0], links[0]), abs=1e-6)
    target = arm.fk([1.0])
    np.testing.assert_allclose(arm.fk(arm.ik(target)), target, atol=1e-6)


def test_the_generator_reproduces_the_papers_hand_written_arm(tmp_path):
    written = Arm.from_urdf(write_planar_arm([0.5, 0.5], tmp_path / "planar_2dof.urdf"))
    shipped = Arm.from_urdf(PLANAR_2DOF)
    assert written.joint_names == shipped.joint_names and written.ee_frame == shipped.ee_frame
    thetas = random_thetas(shipped, 100)
    np.testing.assert_allclose(written.fk_many(thetas), shipped.fk_many(thetas), rtol=0, atol=1e-15)
    for j in range(1, shipped.model.njoints):
        a, b = written.model.inertias[j], shipped.model.inertias[j]
        assert a.mass == pytest.approx(b.mass, rel=1e-4)
        # The last body includes the tip sphere, whose mass is written to 6 digits here, 3 there.
        np.testing.assert_allclose(a.lever, b.lever, rtol=1e-4, atol=1e-15)
        np.testing.assert_allclose(a.inertia, b.inertia, rtol=1e-4, atol=1e-12)


def test_importing_the_generator_loads_neither_yourdfpy_nor_pinocchio_nor_rerun():
    code = ("import sys, dep_arm.kinematics.generate, dep_arm.kinematics.robots; "
            "print(sorted({'yourdfpy', 'pinocchio', 'rerun', 'trimesh'} & set(sys.modules)))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"


def test_writing_replaces_an_existing_file_and_creates_missing_folders(tmp_path):
    path = tmp_path / "new" / "deeper" / "arm.urdf"
    write_planar_arm([0.3], path)
    write_planar_arm([0.3, 0.2], path)
    assert Arm.from_urdf(path).n_joints == 2
    assert sorted(p.name for p in path.parent.iterdir()) == ["arm.urdf"]  # no temporary left


def test_the_file_records_the_call_that_made_it(tmp_path):
    text = write_planar_arm([0.5, 0.25], tmp_path / "a.urdf", plane="xz", base_offset=(0, 0, 1)).read_text()
    assert ("write_planar_arm(links=[0.5, 0.25], plane='xz', name='planar_2dof_xz', "
            "base_offset=(0.0, 0.0, 1.0))") in text
    assert "-0.0" not in text
    dense = write_planar_arm([0.5], tmp_path / "b.urdf", density=7850).read_text()
    assert "base_offset=(0.0, 0.0, 0.0), density=7850.0)" in dense


# --- every bad input gets its message --------------------------------------------------------

BAD_INPUTS = {
    "empty links": (dict(links=[]), ParameterError, "links = \\[\\] is invalid: is empty"),
    "links as text": (dict(links="0.4,0.3"), ParameterError, "links = '0.4,0.3' is invalid: must be a list"),
    "links not a sequence": (dict(links=0.4), ParameterError, "links = 0.4 is invalid: must be a list"),
    "a zero length": (dict(links=[0.4, 0.0]), ParameterError,
                      "links\\[1\\] = 0.0 is invalid: must be a segment length from 1e-06 to 1000 m"),
    "a negative length": (dict(links=[-0.4]), ParameterError,
                          "links\\[0\\] = -0.4 is invalid: must be a segment length from"),
    "an absurd length": (dict(links=[1e308, 1.0]), ParameterError,
                         "links\\[0\\] = 1e\\+308 is invalid: must be a segment length from"),
    "a NaN length": (dict(links=[0.4, math.nan]), ParameterError, "links\\[1\\] = nan is invalid"),
    "an infinite length": (dict(links=[math.inf]), ParameterError, "links\\[0\\] = inf is invalid"),
    "a length that is text": (dict(links=[0.4, "0.3"]), ParameterError,
                              "links\\[1\\] = '0.3' is invalid: must be a number"),
    "a boolean length": (dict(links=[True]), ParameterError, "links\\[0\\] = True is invalid: must be a number"),
    "an unknown plane": (dict(plane="yz"), ParameterError, "plane = 'yz' is invalid: must be one of 'xy', 'xz'"),
    "a 2-vector offset": (dict(base_offset=(0, 1)), ParameterError,
                          "base_offset = \\(0, 1\\) is invalid: must be 3 finite"),
    "a NaN offset": (dict(base_offset=(0, math.nan, 0)), ParameterError, "base_offset .* must be 3 finite"),
    "a text offset": (dict(base_offset="0,0,1"), ParameterError, "base_offset = '0,0,1' is invalid"),
    "a zero density": (dict(density=0.0), ParameterError,
                       "density = 0.0 is invalid: must be a finite number > 0 \\[kg/m³\\]"),
    "a name with spaces": (dict(name="my arm"), ParameterError, "name = 'my arm' is invalid"),
}


@pytest.mark.parametrize("case", BAD_INPUTS)
def test_a_bad_generator_input_is_refused_saying_what_is_valid(tmp_path, case):
    overrides, error, message = BAD_INPUTS[case]
    kwargs = dict(links=[0.4, 0.3], plane="xy") | overrides
    with pytest.raises(error, match=message):
        planar_arm_urdf(**kwargs)
    with pytest.raises(error, match=message):
        write_planar_arm(path=tmp_path / "arm.urdf", **kwargs)
    assert list(tmp_path.iterdir()) == []


def test_a_path_under_a_file_is_refused_as_unwritable(tmp_path):
    (tmp_path / "file").write_text("")
    with pytest.raises(UrdfError,
                       match="cannot write the URDF to .*file/deeper/arm.urdf: .*file is a file, not a folder"):
        write_planar_arm([0.4], tmp_path / "file" / "deeper" / "arm.urdf")


def test_an_unwritable_folder_is_refused_with_the_systems_reason(tmp_path, monkeypatch):
    # Root ignores permission bits, so fail the final move as a read-only folder would.
    import dep_arm.kinematics.generate as generate

    def read_only(src, dst):
        raise PermissionError(13, "Permission denied")

    monkeypatch.setattr(generate.os, "replace", read_only)
    with pytest.raises(UrdfError, match="cannot write the URDF to .*arm.urdf: Permission denied"):
        write_planar_arm([0.4], tmp_path / "arm.urdf")
    assert list(tmp_path.iterdir()) == []


def test_a_folder_as_path_is_refused(tmp_path):
    with pytest.raises(UrdfError, match="it is a folder; give a file path"):
        write_planar_arm([0.4], tmp_path)


# --- the `dep-arm urdf planar` command (runs once cli.py has it) ----------------------------


def urdf_command():
    import dep_arm_cli as cli

    if "urdf" not in [group.name for group in cli.app.registered_groups]:
        pytest.skip("cli.py has no `dep-arm urdf` command yet")
    from typer.testing import CliRunner

    return lambda *args: CliRunner().invoke(cli.app, ["urdf", "planar", *args])


def test_the_urdf_planar_command_writes_the_shipped_planar_3dof(tmp_path):
    run = urdf_command()
    result = run("--links", "0.4,0.35,0.25", "--out", str(tmp_path / "planar_3dof.urdf"))
    assert result.exit_code == 0, result.output
    assert (tmp_path / "planar_3dof.urdf").read_text() == PLANAR_3DOF.read_text()
    assert "3 revolute joints" in result.output


def test_the_urdf_planar_command_writes_an_xz_arm_with_a_base_offset(tmp_path):
    run = urdf_command()
    result = run("--links", "0.5,0.5", "--plane", "xz", "--base-offset", "0,0,0.5", "--out", str(tmp_path / "a.urdf"))
    assert result.exit_code == 0, result.output
    np.testing.assert_allclose(Arm.from_urdf(tmp_path / "a.urdf").fk([math.pi / 2, 0]), [0, 0, 1.5], atol=1e-15)


@pytest.mark.parametrize("args, message", [
    (["--links", "0.4,-1"], "links[1] = -1.0 is invalid"),
    (["--links", "0.4", "--plane", "yz"], "plane = 'yz' is invalid"),
    (["--links", "0.4,abc"], "is not a list of numbers"),
    (["--links", "0.4", "--base-offset", "1,2"], "is not a list of numbers"),
])
def test_the_urdf_planar_command_refuses_bad_input_with_exit_code_2(tmp_path, args, message):
    result = urdf_command()(*args, "--out", str(tmp_path / "a.urdf"))
    assert result.exit_code == 2 and message in result.output, result.output
    assert not (tmp_path / "a.urdf").exists()


# --- the shipped planar_3dof -----------------------------------------------------------------


@pytest.fixture(scope="module")
def arm3():
    return Arm.from_urdf(PLANAR_3DOF)


def test_the_shipped_planar_3dof_is_what_its_readme_command_writes(tmp_path):
    written = write_planar_arm(PLANAR_3DOF_LINKS, tmp_path / "planar_3dof.urdf")
    assert written.read_text() == PLANAR_3DOF.read_text()


def test_the_shipped_planar_3dof_loads_and_its_chain_equals_pinocchio(arm3):
    assert arm3.joint_names == ["joint1", "joint2", "joint3"] and arm3.ee_frame == "ee_link"
    thetas = random_thetas(arm3, 200)
    expected = arm3.fk_many(thetas)
    np.testing.assert_allclose(expected, planar_fk(PLANAR_3DOF_LINKS, thetas), rtol=0, atol=1e-12)
    np.testing.assert_allclose(arm3.chain.positions(thetas), expected, rtol=0, atol=1e-12)
    assert arm3.reach_range[1] == pytest.approx(1.0, abs=1e-6)


def test_the_shipped_planar_3dof_loads_in_rerun(tmp_path):
    tree = log_urdf(PLANAR_3DOF, tmp_path / "arm.rrd")
    assert [j.name for j in tree.joints() if j.joint_type != "fixed"] == ["joint1", "joint2", "joint3"]


# --- searches on arms other than the paper's -------------------------------------------------

#: 2⁹ = 512 candidates: the full 8⁹ grid of a 3-joint arm is for the fast engine, not a test.
SMALL_GRID = Grid(3, size=2)


def reach_problem(arm, seed):
    """Start and target: FK of random angles, so both are reachable."""
    q = np.random.default_rng(seed).uniform(arm.lower, arm.upper, size=(2, arm.n_joints))
    return arm.fk(q[0]), arm.fk(q[1])


@pytest.mark.parametrize("name, seed", [("xy_3", 0), ("xy_3", 1), ("xz_offset_3", 0), ("xz_offset_3", 1)])
def test_a_reach_search_succeeds_on_a_three_joint_arm(generated, name, seed):
    arm = generated[name][0]
    start, target = reach_problem(arm, seed)
    result = search(arm, ReachTask(target, tolerance=0.05), start, steps=1000, grid=SMALL_GRID, engine="scalar")
    assert result.found, result.rollout.best
    assert result.C0.shape == (3, 3)
    hit = result.rollout.ee[result.hit_step]
    assert np.linalg.norm(hit - target) <= 0.05
    np.testing.assert_allclose(arm.fk(result.rollout.joint_angles[result.hit_step]), hit, atol=1e-12)
    point, normal = arm.plane
    assert np.all(np.abs((result.rollout.ee - point) @ normal) < 1e-12)  # never leaves the plane


def test_a_circle_search_succeeds_on_the_three_joint_arm(arm3):
    start = arm3.fk([0.4, 1.2, -0.8])
    q_start = start_pose(arm3, start)
    low, high = circle_radius_range(arm3, q_start, *arm3.base_axis)
    task = make_circle_task(arm3, q_start, low + 0.6 * (high - low), 2 * math.pi / 100, 0.01)
    result = search(arm3, task, start, steps=1500, grid=SMALL_GRID, engine="scalar")
    assert result.found and result.error_at_hit < 0.01
    # Eq 12 drives joints 1 and 2; the third holds its start angle.
    np.testing.assert_array_equal(result.rollout.joint_angles[:, 2], q_start[2])


def test_a_circle_beyond_what_the_arm_can_trace_is_refused(arm3):
    q_start = start_pose(arm3, arm3.fk([0.4, 1.2, -0.8]))
    with pytest.raises(OutOfReachError, match="radius 1.5 m is outside what the arm can trace"):
        make_circle_task(arm3, q_start, 1.5, 2 * math.pi / 100, 0.01)


def test_a_circle_on_a_one_joint_arm_is_refused(generated):
    arm = generated["xy_offset_1"][0]
    with pytest.raises(ParameterError, match="at least two actuated joints"):
        make_circle_task(arm, np.zeros(1), 0.5, 2 * math.pi / 100, 0.01)


# --- real robots (example-robot-data, the optional extra dep_arm[robots]) --------------------

#: Actuated joints from the base to each robot's end-effector frame.
CHAIN_JOINTS = {"panda": 7, "ur3": 6, "ur5": 6, "ur10": 6, "so101": 5, "xarm7": 7, "kinova": 6}
#: Whether Arm.from_urdf can lock the joints off the ee chain (grippers); see robots.py.
LOCKING = "lock_off_chain" in inspect.signature(Arm.from_urdf).parameters


@pytest.fixture(scope="module")
def robot_data():
    try:
        return metadata.version("example-robot-data")
    except metadata.PackageNotFoundError:
        pytest.skip("example-robot-data is not installed (pip install 'dep_arm[robots]')")


def load_robot(robot):
    locking = {"lock_off_chain": True} if LOCKING else {}
    return Arm.from_urdf(robot.urdf_path, ee_frame=robot.ee_frame, package_dirs=list(robot.package_dirs), **locking)


def test_the_robot_table_lists_every_robot_with_a_known_chain():
    assert robot_names() == sorted(CHAIN_JOINTS)


def test_an_unknown_robot_is_refused_listing_the_known_ones():
    with pytest.raises(ParameterError,
                       match="robot = 'pr2' is invalid: must be one of kinova, panda, so101, ur10, ur3, ur5, xarm7"):
        resolve_robot("pr2")


def test_a_robot_without_the_extra_installed_says_how_to_install_it(monkeypatch):
    def missing(name):
        raise metadata.PackageNotFoundError(name)

    monkeypatch.setattr(robots_module.metadata, "distribution", missing)
    with pytest.raises(UrdfError, match=r"example-robot-data .* not installed: pip install 'dep_arm\[robots\]'"):
        resolve_robot("panda")


@pytest.mark.parametrize("name", sorted(CHAIN_JOINTS))
def test_a_robot_resolves_to_an_existing_urdf_whose_ee_frame_exists(robot_data, name):
    robot = resolve_robot(name)
    assert robot.urdf_path.is_file() and robot.version == robot_data
    assert (robot.package_dirs[0] / "example-robot-data" / "robots").is_dir()
    text = robot.urdf_path.read_text()
    assert f'name="{robot.ee_frame}"' in text
    assert "package://example-robot-data/" in text
    assert robot.ros_package_path == str(robot.package_dirs[0])


@pytest.mark.parametrize("name", sorted(CHAIN_JOINTS))
def test_a_robot_loads_and_its_chain_equals_pinocchio(robot_data, name):
    robot = resolve_robot(name)
    if robot.off_chain_joints and not LOCKING:
        pytest.skip(f"{name} has joints off the ee chain ({', '.join(robot.off_chain_joints)}): needs lock_off_chain")
    arm = load_robot(robot)
    assert arm.n_joints == CHAIN_JOINTS[name] and arm.ee_frame == robot.ee_frame
    if LOCKING:
        assert tuple(arm.locked_joints) == robot.off_chain_joints
    thetas = random_thetas(arm, 100)
    np.testing.assert_allclose(arm.chain.positions(thetas), arm.fk_many(thetas), rtol=0, atol=1e-12)


needs_locking = pytest.mark.skipif(not LOCKING,
                                   reason="needs Arm.from_urdf(lock_off_chain=...), the proposed arm.py change")


@needs_locking
@pytest.mark.parametrize("name", sorted(CHAIN_JOINTS))
def test_a_robots_joint_types_are_its_joints_not_its_transmissions(robot_data, name):
    # <transmission> elements name joints too, without a type (so101, kinova).
    arm = load_robot(resolve_robot(name))
    assert set(arm.joint_types) <= {"revolute", "continuous"}, arm.joint_types


@needs_locking
def test_an_ee_frame_named_like_its_joint_is_the_link(tmp_path):
    path = tmp_path / "same_names.urdf"
    path.write_text(
        '<robot name="same_names"><link name="base"/><link name="arm"/><link name="tool"/>'
        '<joint name="j1" type="revolute"><parent link="base"/><child link="arm"/><axis xyz="0 0 1"/>'
        '<limit lower="-1" upper="1" effort="1" velocity="1"/></joint>'
        '<joint name="tool" type="fixed"><parent link="arm"/><child link="tool"/><origin xyz="0.5 0 0"/></joint>'
        '</robot>')
    arm = Arm.from_urdf(path, ee_frame="tool")
    np.testing.assert_allclose(arm.fk([math.pi / 2]), [0, 0.5, 0], atol=1e-15)
    np.testing.assert_allclose(arm.chain.position([math.pi / 2]), [0, 0.5, 0], atol=1e-15)


@needs_locking
def test_locking_keeps_only_the_joints_that_move_the_ee_frame(generated):
    arm = generated["xy_offset_5"][0]
    locked = Arm.from_urdf(arm.urdf_path, ee_frame="link3", lock_off_chain=True)
    assert locked.joint_names == ["joint1", "joint2", "joint3"]
    assert locked.locked_joints == ["joint4", "joint5"]
    free = Arm.from_urdf(arm.urdf_path, ee_frame="link3")
    for theta in random_thetas(locked, 20):
        np.testing.assert_allclose(locked.fk(theta), free.fk(np.r_[theta, 0.7, -0.2]), rtol=0, atol=1e-15)
        np.testing.assert_allclose(locked.chain.position(theta), locked.fk(theta), rtol=0, atol=1e-12)


@needs_locking
def test_locking_without_an_ee_frame_is_refused(generated):
    with pytest.raises(ParameterError, match="must name the end-effector frame when lock_off_chain"):
        Arm.from_urdf(generated["xy_3"][0].urdf_path, lock_off_chain=True)


def test_the_panda_without_locking_is_refused_for_its_mimic_finger(robot_data):
    robot = resolve_robot("panda")
    with pytest.raises(UrdfError, match="'panda_finger_joint2' mimics 'panda_finger_joint1'"):
        Arm.from_urdf(robot.urdf_path, ee_frame=robot.ee_frame)


@pytest.mark.parametrize("name", ["panda", "ur5", "so101"])
def test_rerun_loads_a_robots_meshes_through_ros_package_path(robot_data, name, tmp_path, monkeypatch):
    robot = resolve_robot(name)
    monkeypatch.setenv("ROS_PACKAGE_PATH", robot.ros_package_path)
    log_urdf(robot.urdf_path, tmp_path / "robot.rrd")
    assert rerun_rows(tmp_path / "robot.rrd", "Asset3D:blob") > 0


def test_without_ros_package_path_rerun_draws_no_robot_meshes(robot_data, tmp_path, monkeypatch):
    monkeypatch.delenv("ROS_PACKAGE_PATH", raising=False)
    monkeypatch.delenv("AMENT_PREFIX_PATH", raising=False)
    log_urdf(resolve_robot("ur5").urdf_path, tmp_path / "robot.rrd")
    assert rerun_rows(tmp_path / "robot.rrd", "Asset3D:blob") == 0


def test_a_search_on_a_real_robot_is_recorded_with_its_meshes(robot_data, tmp_path):
    from dep_arm.recording import record_search

    robot = resolve_robot("ur5")
    arm = load_robot(robot)
    start, target = reach_problem(arm, 3)
    result = search(arm, ReachTask(target, tolerance=0.05), start, steps=200, grid=Grid(6, size=1), engine="scalar")
    path = record_search(result, tmp_path / "ur5.rrd", arm.joint_names, package_dirs=arm.package_dirs)
    assert rerun_rows(path, "Asset3D:blob") > 0
