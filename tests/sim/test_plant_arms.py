"""The plant of arms nobody on the project wrote: locked joints, MJCF, meshes, contacts, divergence.

Each robot is loaded as a user would (:func:`~mpci_codegen.model.robot.load_robot`), and its
MuJoCo plant is checked against the model it was built from.
"""

import mujoco
import numpy as np
import pinocchio as pin
import pytest
from helpers import ROOT
from mpci_codegen.sim.plant import MISMATCH, NOMINAL, Mismatch, Plant, flange_frame

from mpci_codegen.errors import PlantBuildError, PlantDivergedError
from mpci_codegen.model.robot import ROBOTS, load_robot, robots_dir

GEN3 = ROOT / "mpci_codegen" / "configs" / "models" / "kinova_gen3" / "gen3.xml"
ARMS = {
    "panda": dict(robot="panda"),  # two locked fingers, one a URDF mimic joint
    "kinova": dict(urdf="kinova_description/robots/kinova.urdf", frame="j2s6s200_end_effector"),  # .dae meshes
    "so101": dict(urdf="so_arm_description/urdf/so101.urdf", frame="gripper_frame_link"),  # a gripper joint
    "xarm7": dict(urdf="xarm_description/urdf/xarm7.urdf", frame="link_eef"),  # damping 2-10, friction 1
    "gen3": dict(mjcf=GEN3, frame="pinch_site"),  # MJCF with position servos
}


def _load(name):
    kw = dict(ARMS[name])
    if "urdf" in kw:
        kw["urdf"] = robots_dir() / kw["urdf"]
    return load_robot(**kw)


def _middle(robot):
    lo = np.where(np.isfinite(robot.lower), robot.lower, -np.pi)
    hi = np.where(np.isfinite(robot.upper), robot.upper, np.pi)
    return 0.5 * (lo + hi)


def _mass(plant):
    out = np.zeros((plant.model.nv, plant.model.nv))
    mujoco.mj_fullM(plant.model, plant.data, out)
    return out


@pytest.mark.parametrize("name", list(ARMS))
def test_the_nominal_plant_is_the_model(name):
    robot = _load(name)
    plant = Plant(robot)
    q = _middle(robot)
    plant.reset(q)
    assert plant.model.nv == robot.n  # the locked joints are welded, as in the model
    data = robot.model.createData()
    mass = pin.crba(robot.model, data, q)
    mass = np.triu(mass) + np.triu(mass, 1).T
    np.testing.assert_allclose(_mass(plant), mass, rtol=0, atol=1e-9)  # the armature included
    gravity = pin.rnea(robot.model, data, q, np.zeros(robot.n), np.zeros(robot.n))
    np.testing.assert_allclose(plant.data.qfrc_bias, gravity, rtol=0, atol=1e-9)
    np.testing.assert_allclose(plant.model.dof_damping, robot.terms.damping)
    np.testing.assert_allclose(plant.model.dof_frictionloss, robot.terms.friction)
    np.testing.assert_allclose(plant.limit, robot.effort_limit)
    assert plant.data.ncon == 0  # contacts off by default


def test_unreadable_meshes_are_dropped_with_a_note():
    plant = Plant(_load("kinova"))
    assert any(n.startswith("meshes MuJoCo cannot read were dropped") and "base.dae" in n for n in plant.notes)


def test_contacts_when_asked():
    robot = _load("so101")
    assert Plant(robot, collisions=True).data.ncon > 0  # the file's links touch at q = 0
    assert Plant(robot).data.ncon == 0


def test_the_integrator_is_chosen_where_rk4_would_diverge_and_a_divergence_raises():
    robot = _load("kinova")  # light wrist links: 0.5 N·m·s/rad makes a mode of 5,700 /s
    mismatch = Mismatch(damping=0.5)
    rk4 = Plant(robot, mismatch, integrator=int(mujoco.mjtIntegrator.mjINT_RK4))
    rk4.reset(_middle(robot))
    with pytest.raises(PlantDivergedError) as exc:
        for _ in range(40):
            rk4.apply(np.zeros(robot.n), 0.025)
    msg = str(exc.value)
    assert msg.startswith("the simulation diverged at joint 'j2s6s200_joint_")
    assert "mjWARN_BADQACC" in msg and exc.value.time < 0.1 and exc.value.joint in robot.joint_names
    chosen = Plant(robot, mismatch)
    assert chosen.model.opt.integrator == mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    assert any("implicitfast" in n for n in chosen.notes)
    chosen.reset(_middle(robot))
    for _ in range(40):  # the same second of free fall, now without a divergence
        chosen.apply(np.zeros(robot.n), 0.025)
    assert np.all(np.isfinite(chosen.state()[1]))


def test_the_payload_sits_beyond_the_flange():
    ur5 = load_robot("ur5")
    R, p = flange_frame(ur5)
    frame = ur5.model.frames[ur5.frame_id]
    assert np.array_equal(R, frame.placement.rotation) and np.array_equal(p, frame.placement.translation)  # tool0
    robot = _load("gen3")
    R, p = flange_frame(robot)
    assert np.allclose(R.T @ R, np.eye(3)) and np.isclose(np.linalg.det(R), 1.0)
    assert R[:, 2] @ p > 0  # out of the arm, along the last joint's axis
    plant = Plant(robot, MISMATCH)
    assert plant.model.body("payload").mass[0] == MISMATCH.payload_mass
    assert plant.model.nbody == Plant(robot, NOMINAL).model.nbody + 1


TIAGO = "tiago_description/robots/tiago_no_hand.urdf"
TIAGO_TOML = """
[robot]
urdf = "{urdf}"
frame = "arm_tool_link"
locked_joints = ["torso_lift_joint"]

[controller]
dt = 0.025
p = 5
m = 5
gamma_theta = [150.0, 120.0, 90.0, 60.0, 30.0]
gamma_w = [0.5, 0.4, 0.3, 0.2, 0.1]
k_i = [0.003, 0.003, 0.003, 0.003, 0.003]
"""
#: The note of TIAGo's antennas (a mobile base's links, welded to the world, whose inertia MuJoCo rejects).
ANTENNA_NOTE = (
    "MuJoCo rejects the inertia of base_antenna_left_link, base_antenna_right_link (error 'inertia must have "
    "positive eigenvalues' in fullinertia); no controlled joint moves them (welded to the world, not acting on "
    "the arm), so the plant has a point mass of the same mass at the same centre there"
)


@pytest.fixture(scope="module")
def tiago_cfg(tmp_path_factory):
    from mpci_codegen.config import load_config

    path = tmp_path_factory.mktemp("tiago") / "tiago.toml"
    path.write_text(TIAGO_TOML.format(urdf=robots_dir() / TIAGO), encoding="utf-8")
    return load_config(path)


def test_a_mobile_base_whose_inertia_mujoco_rejects_is_repaired_and_the_arm_is_the_model(tiago_cfg):
    from mpci_codegen.model.robot import robot_for

    robot = robot_for(tiago_cfg)
    assert robot.n == 7 and "torso_lift_joint" in robot.locked and "head_1_joint" in robot.locked
    plant = Plant(robot)
    assert ANTENNA_NOTE in plant.notes
    data = robot.model.createData()
    rng = np.random.default_rng(3)
    lo, hi = np.clip(robot.lower, -np.pi, np.pi), np.clip(robot.upper, -np.pi, np.pi)
    for q in (_middle(robot), np.zeros(robot.n), *(lo + rng.random((2, robot.n)) * (hi - lo))):
        plant.reset(q)
        mass = pin.crba(robot.model, data, q)
        np.testing.assert_allclose(_mass(plant), np.triu(mass) + np.triu(mass, 1).T, rtol=0, atol=1e-9)
        gravity = pin.rnea(robot.model, data, q, np.zeros(robot.n), np.zeros(robot.n))
        np.testing.assert_allclose(plant.data.qfrc_bias, gravity, rtol=0, atol=1e-9)


def test_tiago_runs_the_joint_move_under_mpci(tiago_cfg):
    from mpci_codegen.sim.closed_loop import run
    from mpci_codegen.sim.metrics import joint_metrics
    from mpci_codegen.sim.simulate import joint_move

    from mpci_codegen.check.reference import Reference
    from mpci_codegen.model.robot import robot_for
    from mpci_codegen.runtime.controllers import JointMPCI

    robot = robot_for(tiago_cfg)
    scenario = joint_move(robot)
    c = tiago_cfg.controller
    trace = run(JointMPCI(Reference(robot, tiago_cfg)), Plant(robot), scenario, c.dt, c.p, duration=2.0)
    metrics = joint_metrics(trace, scenario)
    assert np.all(np.isfinite(trace.q)) and trace.t[-1] >= 2.0 - c.dt
    assert max(metrics["max_error_deg"]) < 10.0  # deg, mid-move at 1 N·m friction per joint; measured 5.26


def test_an_inertia_mujoco_rejects_on_an_arm_link_is_an_error_naming_it(tmp_path):
    source = ROBOTS["ur5"].path
    good = '<inertia ixx="0.049443313556" ixy="0.0" ixz="0.0" iyy="0.049443313556" iyz="0.0" izz="0.004095"/>'
    bad = '<inertia ixx="0.049443313556" ixy="0.06" ixz="0.0" iyy="0.049443313556" iyz="0.0" izz="0.004095"/>'
    text = source.read_text(encoding="utf-8")
    assert text.count(good) == 1  # the forearm's
    urdf = tmp_path / "ur5_bad_forearm.urdf"
    urdf.write_text(text.replace(good, bad), encoding="utf-8")
    robot = load_robot(urdf=urdf, frame="tool0")
    with pytest.raises(PlantBuildError) as exc:
        Plant(robot)
    assert str(exc.value) == (
        f"MuJoCo cannot build the plant of {urdf} at 'forearm_link': error 'inertia must have positive eigenvalues' "
        "in fullinertia; the body is moved by joint 'elbow_joint', so the plant keeps its inertia as the file gives "
        "it: correct 'forearm_link''s inertial in the file (a mass > 0, principal moments > 0, each at most the sum "
        "of the other two)"
    )
    assert exc.value.element == "forearm_link" and exc.value.source == urdf
