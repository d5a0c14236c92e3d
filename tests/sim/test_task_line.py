"""MPC-I_NIK on a redundant (xArm 7) and a short (SO-101) arm, closed loop: the line of docs/arms.md.

The NumPy reference in the loop (the generated C equals it: verify), on the nominal MuJoCo
plant. The xArm 7's URDF gives every joint a Coulomb friction of 1 N·m (``<dynamics>``); it is
left out of model and plant alike here (``[robot] friction = 0``), see docs/arms.md.
"""

import numpy as np
import pytest
from mpci_codegen.sim.task_line import default_direction, line_scenario, run_line

from mpci_codegen.check.reference import Reference
from mpci_codegen.config import default_config
from mpci_codegen.control.posture import rest_posture
from mpci_codegen.model.robot import robot_for, robots_dir

pytestmark = pytest.mark.slow

#: A start away from the xArm 7's rest posture (the middle of its joint ranges) [rad].
AWAY = np.array([0.3, 0.2, -0.4, -0.3, 0.5, -0.2, 0.3])
#: The line's direction in the base frame for the single line: across and down, not in the arm's plane.
ACROSS = np.array([0.0, 1.0, -1.0]) / np.sqrt(2.0)


def _arm(name, **changes):
    if name == "xarm7":
        where = dict(urdf="xarm_description/urdf/xarm7.urdf", frame="link_eef", friction=0.0)
    else:
        where = dict(urdf="so_arm_description/urdf/so101.urdf", frame="gripper_frame_link", locked_joints=("gripper",))
    where["urdf"] = str(robots_dir() / where["urdf"])
    cfg = default_config().replace(
        robot={"name": None, **where}, output={"prefix": f"mpci_{name}", "laws": ["fk", "task_nik"]}, **changes
    )
    return robot_for(cfg), cfg


@pytest.fixture(scope="module")
def xarm7():
    return _arm("xarm7")


def test_line_scenario(xarm7):
    robot, cfg = xarm7
    sc = line_scenario(robot, cfg, direction=ACROSS)
    start = rest_posture(cfg, robot)
    assert np.array_equal(sc.start, start) and sc.duration == 4.0 and sc.horizon == 8.0
    T0 = robot.pose(start)
    assert np.allclose(sc.at(0.0), T0) and np.allclose(sc.at(8.0)[:3, :3], T0[:3, :3])
    assert np.allclose(sc.at(4.0)[:3, 3] - T0[:3, 3], 0.1 * ACROSS)
    assert np.allclose(default_direction(robot, start), [-1.0, 0.0, 0.0], atol=1e-5)  # its end effector is at y = 0
    there_and_back = line_scenario(robot, cfg, legs=4)
    assert there_and_back.duration == 16.0 and np.allclose(there_and_back.at(8.0), T0)


def test_xarm7_line_holds_its_null_space(xarm7):
    """10 cm across and down in 4 s from the rest posture, 8 s: tracked, no divergence, drift ≤ 0.05 rad."""
    robot, cfg = xarm7
    res = run_line(robot, cfg, direction=ACROSS)
    assert res.max_position_error <= 1e-3  # [m]; measured 1.3e-4
    assert res.final_position_error <= 1e-4  # [m]; measured 3.9e-6
    assert res.max_rotation_error <= 2e-3  # [rad]; measured 6.1e-4
    assert res.drift <= 0.05  # [rad]; measured 0.013 (the posture objective's own self-motion; 3.3e-3 without it)
    assert res.hold_motion <= 1e-2  # [rad]; measured 3.3e-3
    assert res.sigma_min > 0.05 and res.limit_margin > 0.5


def test_xarm7_back_and_forth_repeats_with_the_posture_objective_and_drifts_without(xarm7):
    """Three round trips from a posture away from rest: the joints come back to the same vector each time.

    With ``nullspace_gain = 0`` (the chain of (69) alone) the self-motion accumulates from trip
    to trip: the test's bound would fail.
    """
    robot, cfg = xarm7
    start = rest_posture(cfg, robot) + AWAY
    ref = Reference(robot, cfg)
    res = run_line(robot, cfg, reference=ref, start=start, legs=6)
    assert res.max_position_error <= 1e-3  # [m]; measured 2.5e-4
    assert res.repeatability <= 1e-3  # [rad]; measured 2.2e-5
    off = cfg.replace(task={"nullspace_gain": 0.0})
    res_off = run_line(robot, off, start=start, legs=6)
    assert res_off.max_position_error <= 1e-3  # it tracks the line as well …
    assert res_off.repeatability >= 0.02  # … but the joints wander: measured 0.087 rad


def test_so101_follows_the_positions():
    """5 joints: the position-only law; the line's positions are followed, its rotation is not held."""
    robot, cfg = _arm("so101")
    assert robot.n == 5
    res = run_line(robot, cfg, direction=(0.0, 1.0, 0.0))
    assert res.max_position_error <= 1e-3  # [m]; measured 1.8e-4
    assert res.final_position_error <= 1e-4  # [m]; measured 4.0e-6
    assert res.max_rotation_error > 0.05  # [rad]: ignored (measured 0.28), as docs/arms.md says
