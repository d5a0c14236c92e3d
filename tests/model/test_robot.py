import numpy as np
import pytest
from helpers import ROOT

from mpci_codegen.errors import (
    AmbiguousFrameError,
    FrameNotFoundError,
    RobotModelError,
    UnknownRobotError,
    UnsupportedJointError,
)
from mpci_codegen.model.robot import load_robot, robots_dir

GEN3 = ROOT / "mpci_codegen" / "configs" / "models" / "kinova_gen3" / "gen3.xml"

TWO_LINK = """<?xml version="1.0"?>
<robot name="two">
  <link name="base"/>
  <link name="l1"><inertial><mass value="1"/><inertia ixx="0.1" iyy="0.1" izz="0.1" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="l2"><inertial><mass value="1"/><inertia ixx="0.1" iyy="0.1" izz="0.1" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="j1" type="revolute"><parent link="base"/><child link="l1"/><axis xyz="0 0 1"/>
    <limit lower="-3" upper="3" effort="10" velocity="1"/></joint>
  <joint name="j2" type="{kind}"><parent link="l1"/><child link="l2"/><origin xyz="0 0 0.5"/><axis xyz="0 1 0"/>
    <limit lower="-3" upper="3" effort="10" velocity="1"/></joint>
</robot>
"""


@pytest.mark.parametrize(
    "name, n, frame",
    [
        ("ur5", 6, "tool0"),
        ("ur3", 6, "tool0"),
        ("ur10", 6, "tool0"),
        ("panda", 7, "panda_hand_tcp"),
        ("xarm7", 7, "link_eef"),
        ("z1", 6, "gripperStator"),
        ("kinova", 6, "j2s6s200_end_effector"),
        ("so101", 5, "gripper_frame_link"),
        ("gen3", 7, "pinch_site"),
    ],
)
def test_named_robots_load(name, n, frame):
    robot = load_robot(name)
    assert robot.n == n and robot.frame == frame
    assert robot.model.frames[robot.frame_id].name == frame
    assert robot.effort_limit.shape == (n,)


def test_ur5_facts():
    robot = load_robot("ur5")
    assert robot.joint_names[0] == "shoulder_pan_joint" and robot.joint_names[-1] == "wrist_3_joint"
    assert list(robot.effort_limit) == [150, 150, 150, 28, 28, 28]


def test_urdf_path(tmp_path):
    path = tmp_path / "two.urdf"
    path.write_text(TWO_LINK.format(kind="revolute"))
    robot = load_robot(urdf=path, frame="l2")
    assert robot.n == 2 and robot.name == "two"
    prismatic = tmp_path / "twop.urdf"
    prismatic.write_text(TWO_LINK.format(kind="prismatic"))
    assert load_robot(urdf=prismatic, frame="l2").joint_kinds[1] == "JointModelPY"


def test_unknown_robot():
    with pytest.raises(UnknownRobotError) as exc:
        load_robot("ur6")
    assert str(exc.value) == (
        "unknown robot 'ur6': known robots are gen3, kinova, panda, so101, ur10, ur3, ur5, xarm7, z1; or give the path of a URDF file instead"
    )


def test_missing_file(tmp_path):
    with pytest.raises(RobotModelError, match=r"^URDF file not found: .*nothing\.urdf$"):
        load_robot(urdf=tmp_path / "nothing.urdf", frame="tool0")


def test_unparsable_urdf(tmp_path):
    path = tmp_path / "bad.urdf"
    path.write_text("<robot name='x'><link name='a'></robot>")
    with pytest.raises(RobotModelError, match=r"^Pinocchio cannot parse the URDF .*bad\.urdf: "):
        load_robot(urdf=path, frame="a")


def test_unknown_frame_lists_frames():
    with pytest.raises(FrameNotFoundError) as exc:
        load_robot("ur5", frame="tool1")
    assert str(exc.value) == "robot 'ur5' has no frame 'tool1'; the nearest of its 22 frames: 'tool0'"
    assert "tool0" in exc.value.frames and exc.value.nearest == ["tool0"]
    with pytest.raises(FrameNotFoundError) as exc:  # nothing close: every frame
        load_robot("ur5", frame="xyz")
    msg = str(exc.value)
    assert msg.startswith("robot 'ur5' has no frame 'xyz'; its frames are: universe, ") and msg.endswith("tool0")


def test_continuous_joint_is_a_revolute_joint_without_limits(tmp_path):
    path = tmp_path / "cont.urdf"
    path.write_text(TWO_LINK.format(kind="continuous"))
    robot = load_robot(urdf=path, frame="l2")
    assert robot.n == 2 and robot.model.nq == 2  # one angle, not Pinocchio's (cos, sin)
    assert robot.joint_kinds == ("JointModelRZ", "JointModelRY") and robot.continuous == ("j2",)
    assert robot.lower[1] == -np.inf and robot.upper[1] == np.inf and robot.lower[0] == -3
    # the rebuilt model is the same arm: the same pose as Pinocchio's unbounded joint at the same angle
    import pinocchio as pin

    raw = pin.buildModelFromUrdf(str(path))
    data = raw.createData()
    q = np.array([0.3, 2.5])
    pin.framesForwardKinematics(raw, data, np.array([0.3, np.cos(2.5), np.sin(2.5)]))
    np.testing.assert_allclose(robot.pose(q), data.oMf[raw.getFrameId("l2")].homogeneous, atol=1e-14)


def test_unsupported_joint(tmp_path):
    path = tmp_path / "planar.urdf"
    path.write_text(TWO_LINK.format(kind="planar"))
    with pytest.raises(UnsupportedJointError) as exc:
        load_robot(urdf=path, frame="l2")
    assert str(exc.value).startswith(
        "joint 'j2' is of type JointModelPlanar, which mpci-codegen does not support: "
        "only single-axis revolute joints (URDF 'revolute' and 'continuous', MJCF 'hinge') and"
    )


def test_a_gripper_joint_is_locked_and_said_so():
    robot = load_robot(urdf=robots_dir() / "so_arm_description/urdf/so101.urdf", frame="gripper_frame_link")
    assert robot.n == 5 and "gripper" not in robot.joint_names
    assert robot.locked == {"gripper": "does not move the end-effector frame 'gripper_frame_link'"}
    panda = load_robot("panda")
    assert set(panda.locked) == {"panda_finger_joint1", "panda_finger_joint2"} and panda.n == 7


def test_mjcf_robot_with_its_actuators_torque_limits():
    robot = load_robot(mjcf=GEN3, frame="pinch_site")
    assert robot.n == 7 and robot.source_format == "mjcf"
    assert list(robot.effort_limit) == [105, 105, 105, 105, 52, 52, 52]  # forcerange; Pinocchio leaves inf
    assert robot.continuous == ("joint_1", "joint_3", "joint_5", "joint_7")
    assert robot.upper[1] == 2.24


def test_joint_terms_from_the_file_or_the_configuration(tmp_path):
    text = GEN3.read_text().replace("<default>", '<default>\n    <joint armature="0.1" damping="200"/>', 1)
    damped = tmp_path / "damped.xml"
    damped.write_text(text)
    robot = load_robot(mjcf=damped, frame="pinch_site")
    assert np.all(robot.terms.armature == 0.1) and np.all(robot.terms.damping == 200)
    assert robot.terms.source == {"armature": "mjcf", "damping": "mjcf", "friction": "none"}
    assert np.all(robot.model.armature == 0.1)  # Pinocchio's rnea and crba include it
    given = load_robot(mjcf=damped, frame="pinch_site", damping=[1, 2, 3, 4, 5, 6, 7], friction=0.5)
    assert list(given.terms.damping) == [1, 2, 3, 4, 5, 6, 7] and given.terms.source["damping"] == "config"
    # the friction is the robot's (the plant has it); the laws compensate it only when asked
    np.testing.assert_array_equal(given.terms.torque(np.full(7, 1.0)), given.terms.damping)
    compensated = load_robot(mjcf=damped, frame="pinch_site", friction=0.5, friction_compensation=True)
    np.testing.assert_allclose(compensated.terms.torque(np.full(7, 1.0)), 200 + 0.5 * np.tanh(100.0))
    with pytest.raises(RobotModelError, match=r"^\[robot\] damping must be one number or 7 numbers >= 0"):
        load_robot(mjcf=damped, frame="pinch_site", damping=[1, 2])
    with pytest.raises(RobotModelError, match=r"^\[robot\] friction_smoothing must be a number > 0"):
        load_robot(mjcf=damped, frame="pinch_site", friction_smoothing=0)


AMBIGUOUS = """<?xml version="1.0"?>
<robot name="amb">
  <link name="base"/>
  <link name="l1"><inertial><mass value="1"/><inertia ixx="0.1" iyy="0.1" izz="0.1" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="tip"/>
  <joint name="j1" type="revolute"><parent link="base"/><child link="l1"/><axis xyz="0 0 1"/>
    <limit lower="-3" upper="3" effort="10" velocity="1"/></joint>
  <joint name="tip" type="fixed"><parent link="l1"/><child link="tip"/><origin xyz="0 0 {z}"/></joint>
</robot>
"""


def test_a_name_two_frames_share(tmp_path):
    path = tmp_path / "amb.urdf"
    path.write_text(AMBIGUOUS.format(z=0.0))  # the fixed joint and its link at the same place: one frame
    assert load_robot(urdf=path, frame="tip").n == 1
    z1 = load_robot(urdf=robots_dir() / "z1_description/urdf/z1.urdf", frame="gripperStator")
    assert z1.n == 6 and "jointGripper" in z1.locked


def test_an_ambiguous_frame_name_says_how_to_choose(tmp_path):
    path = tmp_path / "amb.urdf"
    # a URDF fixed joint sits at its child's origin, so make a frame of another kind with the name
    path.write_text(
        AMBIGUOUS.format(z=0.2)
        .replace('<link name="tip"/>', '<link name="tip"/><link name="l9"/>')
        .replace(
            "</robot>",
            '<joint name="l1" type="fixed"><parent link="l1"/><child link="l9"/>'
            '<origin xyz="0.1 0 0"/></joint></robot>',
        )
    )
    with pytest.raises(AmbiguousFrameError) as exc:
        load_robot(urdf=path, frame="l1")
    msg = str(exc.value)
    assert msg.startswith("robot 'amb' has 2 different frames named 'l1': body frame on joint 'j1' at (0, 0, 0) m; ")
    assert msg.endswith("say which one with [robot] frame_kind = one of 'body', 'fixed'")
    chosen = load_robot(urdf=path, frame="l1", frame_kind="fixed")  # the fixed joint's frame, 0.1 m along x
    np.testing.assert_allclose(chosen.pose([0.0])[:3, 3], [0.1, 0.0, 0.0], atol=1e-15)
    np.testing.assert_allclose(load_robot(urdf=path, frame="l1", frame_kind="body").pose([0.0])[:3, 3], 0.0)


def test_name_or_path_not_both(tmp_path):
    with pytest.raises(RobotModelError, match="give one of a robot name, a URDF path or an MJCF path"):
        load_robot()
    with pytest.raises(RobotModelError, match="give the end-effector frame name for the URDF"):
        load_robot(urdf=tmp_path / "x.urdf")
