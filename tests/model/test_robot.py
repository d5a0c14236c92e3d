import pytest

from mpci_codegen.errors import FrameNotFoundError, RobotModelError, UnknownRobotError, UnsupportedJointError
from mpci_codegen.model.robot import load_robot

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
    "name, n, frame", [("ur5", 6, "tool0"), ("ur3", 6, "tool0"), ("ur10", 6, "tool0"), ("panda", 7, "panda_hand_tcp")]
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
        "unknown robot 'ur6': known robots are panda, ur10, ur3, ur5; or give the path of a URDF file instead"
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
    msg = str(exc.value)
    assert msg.startswith("robot 'ur5' has no frame 'tool1'; its frames are: universe, ")
    assert "tool0" in exc.value.frames and msg.endswith("tool0")


def test_unsupported_joint(tmp_path):
    path = tmp_path / "cont.urdf"
    path.write_text(TWO_LINK.format(kind="continuous"))
    with pytest.raises(UnsupportedJointError) as exc:
        load_robot(urdf=path, frame="l2")
    assert str(exc.value).startswith(
        "joint 'j2' is of type JointModelRUBY, which mpci-codegen does not support: "
        "only single-axis revolute joints (URDF 'revolute') and prismatic joints (URDF 'prismatic') are"
    )


def test_name_or_path_not_both(tmp_path):
    with pytest.raises(RobotModelError, match="give either a robot name or a URDF path, not both or neither"):
        load_robot()
    with pytest.raises(RobotModelError, match="give the end-effector frame name for the URDF"):
        load_robot(urdf=tmp_path / "x.urdf")
