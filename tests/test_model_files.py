"""A robot's file by path or by ROS ``package://`` address, and the digest of what it holds, not where it is."""

import shutil

import pytest

from mpci_codegen.config import ControllerConfig, load_config
from mpci_codegen.digest import config_digest, digest_form
from mpci_codegen.errors import RobotModelError
from mpci_codegen.model_files import file_sha256, resolve_model_file, robots_dir

UR5 = "ur_description/urdf/ur5_robot.urdf"


def _cfg(urdf: str) -> ControllerConfig:
    return ControllerConfig.from_dict({"robot": {"urdf": urdf, "frame": "tool0"}})


def test_a_package_address_is_found_in_example_robot_data_and_in_ros_package_path(tmp_path, monkeypatch):
    monkeypatch.delenv("ROS_PACKAGE_PATH", raising=False)
    assert resolve_model_file(f"package://{UR5}") == robots_dir() / UR5
    mine = tmp_path / "ws" / "ur_description" / "urdf"
    mine.mkdir(parents=True)
    shutil.copy(robots_dir() / UR5, mine)
    monkeypatch.setenv("ROS_PACKAGE_PATH", str(tmp_path / "ws"))  # a workspace's: it comes first
    assert resolve_model_file(f"package://{UR5}") == mine / "ur5_robot.urdf"
    monkeypatch.setenv("ROS_PACKAGE_PATH", str(tmp_path / "ws" / "ur_description"))  # the package's own folder
    assert resolve_model_file(f"package://{UR5}") == mine / "ur5_robot.urdf"
    assert resolve_model_file("arm.urdf").name == "arm.urdf"  # a path is a path


def test_a_package_nowhere_or_an_address_without_a_path_is_an_error_saying_what_to_do(monkeypatch):
    monkeypatch.setenv("ROS_PACKAGE_PATH", "/nonexistent")
    with pytest.raises(
        RobotModelError,
        match=r"the package 'my_arm' of 'package://my_arm/a.urdf' is in none .*"
        r"/nonexistent, .*robots\): add the folder that holds it to ROS_PACKAGE_PATH",
    ):
        resolve_model_file("package://my_arm/a.urdf")
    with pytest.raises(RobotModelError, match=r"is not a package address: write package://PACKAGE/PATH/TO/FILE"):
        resolve_model_file("package://my_arm")


def test_a_configuration_keeps_its_package_address_and_loads_the_robot(tmp_path):
    from mpci_codegen.model.robot import robot_for

    path = tmp_path / "arm.toml"
    path.write_text(f'[robot]\nurdf = "package://{UR5}"\nframe = "tool0"\n', encoding="utf-8")
    cfg = load_config(path)
    assert cfg.robot.urdf == f"package://{UR5}"  # not made relative to the file's folder
    robot = robot_for(cfg)
    assert robot.n == 6 and robot.source == robots_dir() / UR5


def test_the_digest_holds_the_files_contents_not_its_path(tmp_path):
    a, b = tmp_path / "a" / "ur5.urdf", tmp_path / "b" / "ur5.urdf"
    for f in (a, b):
        f.parent.mkdir()
        shutil.copy(robots_dir() / UR5, f)
    digest = config_digest(_cfg(str(a)).to_dict())
    assert config_digest(_cfg(str(b)).to_dict()) == digest  # the same file elsewhere
    assert digest_form(_cfg(str(a)).to_dict())["robot"]["urdf"] == {"file": "ur5.urdf", "sha256": file_sha256(a)}
    b.write_text(b.read_text(encoding="utf-8").replace('effort="150.0"', 'effort="140.0"', 1), encoding="utf-8")
    assert config_digest(_cfg(str(b)).to_dict()) != digest  # edited in place
    assert (
        config_digest(_cfg(f"package://{UR5}").to_dict())
        == config_digest(_cfg(str(robots_dir() / UR5)).to_dict())
        != digest
    )
