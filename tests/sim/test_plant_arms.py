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

from mpci_codegen.errors import PlantDivergedError
from mpci_codegen.model.robot import load_robot, robots_dir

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
