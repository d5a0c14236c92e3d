"""Symbolic dynamics against Pinocchio's numeric algorithms, 200 random states per robot."""

import casadi as ca
import numpy as np
import pinocchio as pin
import pytest
from helpers import MIXED_ARM, ROOT

from mpci_codegen.control.functions import n_operations
from mpci_codegen.model.dynamics import body_jacobian, dynamics_functions, local_jacobian, rnea
from mpci_codegen.model.robot import load_robot, robots_dir

TOL = 1e-10
GEN3 = ROOT / "mpci_codegen" / "configs" / "models" / "kinova_gen3" / "gen3.xml"


def _states(robot, seed, count=200):
    rng = np.random.default_rng(seed)
    lo = np.maximum(robot.lower, -np.pi)
    hi = np.minimum(robot.upper, np.pi)
    for _ in range(count):
        yield rng.uniform(lo, hi), rng.uniform(-3, 3, robot.n), rng.uniform(-10, 10, robot.n)


@pytest.fixture(scope="module", params=["ur5", "panda", "ur10", "mixed", "kinova", "xarm7", "gen3-terms"])
def robot_fns(request, tmp_path_factory):
    if request.param == "mixed":  # unaligned revolute and prismatic joints
        path = tmp_path_factory.mktemp("urdf") / "mixed.urdf"
        path.write_text(MIXED_ARM)
        robot = load_robot(urdf=path, frame="tip")
        assert robot.joint_kinds == (
            "JointModelRZ",
            "JointModelRevoluteUnaligned",
            "JointModelPrismaticUnaligned",
            "JointModelPX",
        )
    elif request.param == "kinova":  # three continuous joints
        robot = load_robot(urdf=robots_dir() / "kinova_description/robots/kinova.urdf", frame="j2s6s200_end_effector")
        assert len(robot.continuous) == 3
    elif request.param == "xarm7":  # the URDF's <dynamics damping friction>
        robot = load_robot(urdf=robots_dir() / "xarm_description/urdf/xarm7.urdf", frame="link_eef")
        assert robot.terms.source == {"armature": "none", "damping": "urdf", "friction": "urdf"}
    elif request.param == "gen3-terms":  # an MJCF, with armature, damping and friction from the configuration
        robot = load_robot(
            mjcf=GEN3, frame="pinch_site", armature=0.1, damping=200.0, friction=1.5, friction_compensation=True
        )
    else:
        robot = load_robot(request.param)
    q, ddq = ca.SX.sym("q", robot.n), ca.SX.sym("ddq", robot.n)
    # M(q) = ∂tau/∂ddq of the symbolic RNEA
    m_fn = ca.Function("M", [q, ddq], [ca.jacobian(rnea(robot, q, ca.SX.zeros(robot.n), ddq), ddq)])
    return robot, dynamics_functions(robot), m_fn


def test_rnea_matches_pinocchio(robot_fns):
    robot, fns, _ = robot_fns
    data = robot.model.createData()
    worst = max(  # Pinocchio's rnea includes the armature; damping and friction are the joint terms'
        np.abs(
            np.array(fns["rnea"](q, dq, ddq)).ravel() - pin.rnea(robot.model, data, q, dq, ddq) - robot.terms.torque(dq)
        ).max()
        for q, dq, ddq in _states(robot, 1)
    )
    assert worst <= TOL


def test_mass_matrix_matches_crba(robot_fns):
    robot, _, m_fn = robot_fns
    data = robot.model.createData()
    worst = 0.0
    for q, _, ddq in _states(robot, 2):
        crba = pin.crba(robot.model, data, q)
        crba = np.triu(crba) + np.triu(crba, 1).T
        worst = max(worst, np.abs(np.array(m_fn(q, ddq)) - crba).max())
    assert worst <= TOL


def test_forward_kinematics_matches(robot_fns):
    robot, fns, _ = robot_fns
    data = robot.model.createData()
    worst = 0.0
    for q, _, _ in _states(robot, 3):
        pin.framesForwardKinematics(robot.model, data, q)
        worst = max(worst, np.abs(np.array(fns["fk"](q)) - data.oMf[robot.frame_id].homogeneous).max())
    assert worst <= TOL


def test_body_jacobian_matches_local_frame_jacobian(robot_fns):
    robot, fns, _ = robot_fns
    data = robot.model.createData()
    worst = 0.0
    for q, _, _ in _states(robot, 4):
        pin.computeJointJacobians(robot.model, data, q)
        pin.framesForwardKinematics(robot.model, data, q)
        j = pin.getFrameJacobian(robot.model, data, robot.frame_id, pin.LOCAL)  # rows [v; ω]
        worst = max(worst, np.abs(np.array(fns["jacobian"](q)) - np.vstack([j[3:], j[:3]])).max())
    assert worst <= TOL


def test_local_jacobian_is_the_aligned_jacobian_in_the_first_joints_axes(robot_fns):
    """J_1 = diag(R_1ᵀ, R_1ᵀ) J_world-aligned and R_1f = R_1ᵀ R_f, with R_1 the first joint's rotation."""
    robot = robot_fns[0]
    q_sym = ca.SX.sym("q", robot.n)
    jac, rot = local_jacobian(robot, q_sym)
    fn = ca.Function("j1", [q_sym], [jac, ca.vertcat(*[ca.horzcat(*row) for row in rot])])
    data = robot.model.createData()
    worst = 0.0
    for q, _, _ in _states(robot, 6, count=50):
        pin.computeJointJacobians(robot.model, data, q)
        pin.framesForwardKinematics(robot.model, data, q)
        j = pin.getFrameJacobian(robot.model, data, robot.frame_id, pin.LOCAL_WORLD_ALIGNED)
        r1 = data.oMi[1].rotation
        expected = np.vstack([r1.T @ j[3:], r1.T @ j[:3]])
        j1, r1f = (np.array(x) for x in fn(q))
        worst = max(worst, np.abs(j1 - expected).max(), np.abs(r1f - r1.T @ data.oMf[robot.frame_id].rotation).max())
    assert worst <= TOL


def test_body_jacobian_is_twist_of_fk():
    """J_b dq equals the body twist from differentiating T numerically: [T⁻¹ Ṫ]∨ = [ω; v]."""
    robot = load_robot("ur5")
    fns = dynamics_functions(robot)
    rng = np.random.default_rng(5)
    q, dq = rng.uniform(-np.pi, np.pi, 6), rng.uniform(-1, 1, 6)
    eps = 1e-6
    t0 = np.array(fns["fk"](q))
    t_dot = (np.array(fns["fk"](q + eps * dq)) - np.array(fns["fk"](q - eps * dq))) / (2 * eps)
    tw = np.linalg.inv(t0) @ t_dot
    twist = np.array([tw[2, 1], tw[0, 2], tw[1, 0], *tw[:3, 3]])
    assert np.allclose(np.array(fns["jacobian"](q)) @ dq, twist, atol=1e-8)


def test_ur5_rnea_graph_is_lean():
    fns = dynamics_functions(load_robot("ur5"))
    assert n_operations(fns["rnea"]) <= 600  # a few hundred, not thousands
    assert n_operations(fns["fk"]) <= 200


def test_symbolic_jacobian_shape_panda():
    robot = load_robot("panda")
    assert body_jacobian(robot, ca.SX.sym("q", 7)).shape == (6, 7)
