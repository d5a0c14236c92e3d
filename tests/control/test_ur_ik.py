"""Closed-form UR inverse kinematics (mpci_codegen.control.ur_ik), checked against Pinocchio's FK.

Pinocchio is the authority: every candidate the closed form calls valid must reproduce the
pose with ``framesForwardKinematics``, the set of candidates must be the set a numerical
IK finds, and the CasADi backend must agree with the float backend.
"""

import dataclasses

import casadi as ca
import numpy as np
import pinocchio as pin
import pytest

from mpci_codegen.control.task import CASADI_OPS
from mpci_codegen.control.ur_ik import (
    NUMPY_OPS,
    NotURFamilyError,
    ik_all,
    ik_nearest,
    ur_geometry,
)
from mpci_codegen.model.robot import load_robot

UR = ["ur3", "ur5", "ur10"]
SEED = {"ur3": 3, "ur5": 5, "ur10": 10}


class Arm:
    """A UR robot, its closed-form geometry and a Pinocchio FK."""

    def __init__(self, name):
        self.robot = load_robot(name)
        self.geom = ur_geometry(self.robot)
        self.model = self.robot.model
        self.data = self.model.createData()

    def fk(self, q):
        pin.framesForwardKinematics(self.model, self.data, np.asarray(q, dtype=float))
        return self.data.oMf[self.robot.frame_id].homogeneous.copy()

    def placement(self, q):
        pin.framesForwardKinematics(self.model, self.data, np.asarray(q, dtype=float))
        return self.data.oMf[self.robot.frame_id].copy()


@pytest.fixture(  # the UR5 in the one-minute loop, every size in the full suite
    scope="module", params=[a if a == "ur5" else pytest.param(a, marks=pytest.mark.slow) for a in UR]
)
def arm(request):
    return Arm(request.param)


@pytest.fixture(scope="module")
def sx(arm):
    """CasADi Functions (ik_nearest, ik_all) of the arm, built once."""
    return symbolic_functions(arm.geom)


@pytest.fixture(scope="module")
def ur5_arm():
    return Arm("ur5")


def angle_diff(a, b):
    """Elementwise a − b wrapped to (−π, π]."""
    return np.angle(np.exp(1j * (np.asarray(a, dtype=float) - np.asarray(b, dtype=float))))


def valid_solutions(sols, valid):
    return [np.array(q, dtype=float) for q, ok in zip(sols, valid, strict=True) if ok == 1.0]


def distinct(qs, tol=1e-6):
    """Joint vectors that differ mod 2π by more than ``tol`` in some joint."""
    out = []
    for q in qs:
        if all(np.abs(angle_diff(q, o)).max() > tol for o in out):
            out.append(np.asarray(q, dtype=float))
    return out


def symbolic_functions(geom):
    T = ca.SX.sym("T", 4, 4)
    q_prev = ca.SX.sym("q_prev", 6)
    q6 = ca.SX.sym("q6_fallback")
    q, reached = ik_nearest(geom, T, q_prev, CASADI_OPS)
    nearest = ca.Function("ik_nearest", [T, q_prev], [ca.vertcat(*q), reached])
    sols, valid = ik_all(geom, T, q6, CASADI_OPS)
    every = ca.Function("ik_all", [T, q6], [ca.horzcat(*[ca.vertcat(*s) for s in sols]), ca.vertcat(*valid)])
    return nearest, every


# ----------------------------------------------------------------------------- geometry


def test_geometry_is_pinocchio_product_of_exponentials(arm):
    """The PoE built from the extracted axes, points and home pose is Pinocchio's FK."""
    g = arm.geom
    rng = np.random.default_rng(SEED[arm.robot.name])
    worst = 0.0
    for _ in range(100):
        q = rng.uniform(-np.pi, np.pi, 6)
        worst = max(worst, np.abs(poe_fk(g, q) - arm.fk(q)).max())
    assert worst < 1e-12
    # the wrist centre is on both wrist axes
    for k in (4, 5):
        d = np.array(g.wrist_center) - np.array(g.points[k])
        assert np.linalg.norm(np.cross(d, g.axes[k])) < 1e-9


def poe_fk(geom, q):
    """T(q) = exp([S1] q1) ⋯ exp([S6] q6) M from the geometry alone."""
    T = pin.SE3.Identity()
    for w, p, qi in zip(geom.axes, geom.points, q, strict=True):
        w, p = np.array(w), np.array(p)
        T = T * pin.exp6(pin.Motion(np.cross(p, w) * qi, w * qi))
    return (T * pin.SE3(np.array(geom.home_rotation), np.array(geom.home_translation))).homogeneous


def test_antiparallel_axes_are_handled(ur5_arm):
    """Axes 3 and 4 pointing against axis 2 (another joint sign convention) still solve exactly."""
    g = ur5_arm.geom
    flipped = tuple(tuple(-x for x in a) if i in (2, 3) else a for i, a in enumerate(g.axes))
    geom = dataclasses.replace(g, axes=flipped)
    assert (geom.sign3, geom.sign4) == (-1.0, -1.0)
    rng = np.random.default_rng(11)
    for _ in range(100):
        q_true = rng.uniform(-np.pi, np.pi, 6)
        T = poe_fk(geom, q_true)
        sols, valid = ik_all(geom, T, q_true[5], NUMPY_OPS)
        good = valid_solutions(sols, valid)
        assert max(np.abs(poe_fk(geom, q) - T).max() for q in good) < 1e-10
        assert min(np.abs(angle_diff(q, q_true)).max() for q in good) < 1e-8


def test_geometry_is_not_snapped(ur5_arm):
    """The URDF's rpy = 1.57079632679 leaves ~1e-11 in axis 5; it must be kept, not rounded."""
    assert 1e-12 < abs(ur5_arm.geom.axes[4][0]) < 1e-10


# ----------------------------------------------------------------------------- 1. correctness


def test_every_valid_solution_reaches_the_pose(arm):
    rng = np.random.default_rng(SEED[arm.robot.name])
    worst, counts = 0.0, {}
    for _ in range(1000):
        q_true = rng.uniform(-np.pi, np.pi, 6)
        T = arm.fk(q_true)
        sols, valid = ik_all(arm.geom, T, q_true[5], NUMPY_OPS)
        assert all(v in (0.0, 1.0) for v in valid)
        good = valid_solutions(sols, valid)
        counts[len(good)] = counts.get(len(good), 0) + 1
        for q in good:
            assert np.all((q > -np.pi) & (q <= np.pi))
            worst = max(worst, np.abs(arm.fk(q) - T).max())
        assert min(np.abs(angle_diff(q, q_true)).max() for q in good) < 1e-8
    print(
        f"\n{arm.robot.name}: max |fk(ik(T)) - T| = {worst:.2e}, valid-solution counts {dict(sorted(counts.items()))}"
    )
    assert worst < 1e-10
    assert counts.get(8, 0) > 600  # the generic case


# ----------------------------------------------------------------------------- 2. completeness


def newton_ik(arm, target, q, iterations=40):
    """Damped Newton on Pinocchio's log6 error with its LOCAL frame Jacobian; (q, converged)."""
    m, d, fid = arm.model, arm.data, arm.robot.frame_id
    for _ in range(iterations):
        pin.framesForwardKinematics(m, d, q)
        iMd = d.oMf[fid].actInv(target)
        err = pin.log6(iMd).vector
        if np.linalg.norm(err) < 1e-13:
            break
        J = -pin.Jlog6(iMd.inverse()) @ pin.computeFrameJacobian(m, d, q, fid, pin.LOCAL)
        step = -J.T @ np.linalg.solve(J @ J.T + 1e-10 * np.eye(6), err)
        q = q + step * min(1.0, 0.5 / max(np.linalg.norm(step), 1e-300))
    pin.framesForwardKinematics(m, d, q)
    return q, np.linalg.norm(pin.log6(d.oMf[fid].actInv(target)).vector) < 1e-10


@pytest.mark.slow
def test_closed_form_finds_all_solutions(arm):
    # over a second: the full suite runs it, the one-minute loop does not
    rng = np.random.default_rng(100 + SEED[arm.robot.name])
    seen = []
    for _ in range(8):
        q_true = rng.uniform(-np.pi, np.pi, 6)
        target = arm.placement(q_true)
        sols, valid = ik_all(arm.geom, target.homogeneous, q_true[5], NUMPY_OPS)
        closed = distinct(valid_solutions(sols, valid))
        converged = []
        for _ in range(150):
            q, ok = newton_ik(arm, target, rng.uniform(-np.pi, np.pi, 6))
            if ok:
                converged.append(q)
        numeric = distinct(converged)
        seen.append((len(closed), len(numeric)))
        assert len(numeric) == len(closed)
        for q in numeric:
            assert min(np.abs(angle_diff(q, c)).max() for c in closed) < 1e-6
    print(f"\n{arm.robot.name}: (closed-form, numerical) distinct solutions per pose: {seen}")
    assert any(n == 8 for n, _ in seen)


# ----------------------------------------------------------------------------- 3. CasADi backend


def test_casadi_backend_matches_numpy(arm, sx):
    nearest, every = sx
    print(f"\n{arm.robot.name}: SX instructions ik_nearest {nearest.n_instructions()}, ik_all {every.n_instructions()}")
    rng = np.random.default_rng(200 + SEED[arm.robot.name])
    worst = 0.0
    for _ in range(200):
        q_true = rng.uniform(-np.pi, np.pi, 6)
        T = arm.fk(q_true)
        q_prev = q_true + rng.normal(0.0, 0.2, 6)
        q_sx, reached_sx = nearest(T, q_prev)
        q_np, reached_np = ik_nearest(arm.geom, T, q_prev, NUMPY_OPS)
        assert float(reached_sx) == reached_np == 1.0
        worst = max(worst, np.abs(np.array(q_sx).ravel() - q_np).max())
        sols_sx, valid_sx = every(T, q_prev[5])
        sols_np, valid_np = ik_all(arm.geom, T, q_prev[5], NUMPY_OPS)
        assert np.array(valid_sx).ravel().tolist() == valid_np
        worst = max(worst, np.abs(angle_diff(np.array(sols_sx), np.array(sols_np).T)).max())
    print(f"{arm.robot.name}: max |casadi - numpy| = {worst:.2e}")
    assert worst < 1e-12


def hostile_poses():
    far = np.eye(4)
    far[:3, 3] = [3.0, 0.0, 0.0]  # 3 m away: out of every UR's reach
    not_rotation = np.random.default_rng(7).uniform(-2, 2, (4, 4))
    return {"3 m away": far, "zero matrix": np.zeros((4, 4)), "not a rotation": not_rotation}


@pytest.mark.parametrize("case", list(hostile_poses()))
def test_unreachable_pose_gives_no_nan(arm, sx, case):
    T = hostile_poses()[case]
    nearest, every = sx
    q_prev = np.array([0.1, -1.0, 1.2, -0.3, 0.7, 2.0])
    q, reached = nearest(T, q_prev)
    sols, valid = every(T, 0.5)
    for out in (q, reached, sols, valid):
        assert np.all(np.isfinite(np.array(out)))
    q_np, reached_np = ik_nearest(arm.geom, T, q_prev, NUMPY_OPS)
    assert np.abs(np.array(q).ravel() - q_np).max() < 1e-12 and float(reached) == reached_np
    if case == "3 m away":
        assert float(reached) == 0.0
        assert np.array_equal(np.array(q).ravel(), q_prev)
        assert np.all(np.array(valid) == 0.0)


# ----------------------------------------------------------------------------- 4. continuity


def test_nearest_solution_tracks_a_smooth_path(arm):
    """Seeded with its previous result, ik_nearest stays on the branch of a smooth path."""
    rng = np.random.default_rng(300 + SEED[arm.robot.name])
    direction = rng.normal(size=6)
    direction /= np.linalg.norm(direction)
    # θ5 ∈ 1.3 ± 0.3 and θ3 ∈ 1.4 ± 0.3: away from the wrist and elbow singularities
    q0 = np.array([0.4, -1.1, 1.4, -0.9, 1.3, 0.6])
    q_prev, worst = q0.copy(), 0.0
    for t in np.linspace(0.0, 4 * np.pi, 2000):
        q_true = q0 + 0.3 * np.sin(t) * direction
        q, reached = ik_nearest(arm.geom, arm.fk(q_true), q_prev, NUMPY_OPS)
        assert reached == 1.0
        worst = max(worst, np.abs(np.array(q) - q_true).max())
        q_prev = np.array(q)
    print(f"\n{arm.robot.name}: path tracking max |q - q_true| = {worst:.2e}")
    assert worst <= 1e-9


# ----------------------------------------------------------------------------- 5. wrist singularity


@pytest.mark.parametrize("theta5", [0.0, 1e-9, -1e-9])
def test_wrist_singularity(arm, sx, theta5):
    nearest, _ = sx
    rng = np.random.default_rng(400 + SEED[arm.robot.name])
    for _ in range(20):
        q_true = rng.uniform(-np.pi, np.pi, 6)
        q_true[4] = theta5
        T = arm.fk(q_true)
        # at θ5 = 0 any θ6 near the truth has a solution (θ2..θ4 absorb it); a far one may put
        # the remaining planar arm out of reach
        sols, valid = ik_all(arm.geom, T, q_true[5] + 0.05, NUMPY_OPS)
        assert np.all(np.isfinite(sols))
        good = valid_solutions(sols, valid)
        assert good
        for q in good:
            assert np.abs(arm.fk(q) - T).max() < 1e-9
        q_prev = q_true + rng.normal(0.0, 0.05, 6)
        q, reached = ik_nearest(arm.geom, T, q_prev, NUMPY_OPS)
        assert reached == 1.0 and np.all(np.isfinite(q))
        assert np.abs(arm.fk(q) - T).max() < 1e-9
        q_sx, reached_sx = nearest(T, q_prev)
        assert float(reached_sx) == 1.0 and np.all(np.isfinite(np.array(q_sx)))
        assert np.abs(arm.fk(np.array(q_sx).ravel()) - T).max() < 1e-9
        if theta5 == 0.0:
            # θ6 falls back to q_prev[5]; seeded with the truth, the truth comes back
            q, _ = ik_nearest(arm.geom, T, q_true, NUMPY_OPS)
            assert np.abs(np.array(q) - q_true).max() < 1e-8


# ----------------------------------------------------------------------------- 6. refusals


def test_panda_is_refused():
    with pytest.raises(NotURFamilyError) as info:
        ur_geometry(load_robot("panda"))
    message = str(info.value)
    assert "robot 'panda' is not of the UR family: it has 7 joints, not 6" in message
    assert "task_ik needs a UR-family arm (UR3, UR5, UR10)" in message


def _modified(robot, jid, placement):
    model = pin.Model(robot.model)
    model.jointPlacements[jid] = placement * model.jointPlacements[jid]
    return dataclasses.replace(robot, model=model)


def test_broken_ur_structure_is_refused(ur5_arm):
    robot = ur5_arm.robot
    tilt = pin.SE3(pin.utils.rpyToMatrix(1e-6, 0.0, 0.0), np.zeros(3))
    with pytest.raises(NotURFamilyError, match="robot 'ur5' is not of the UR family: axes 2, 3 and 4 are not parallel"):
        ur_geometry(_modified(robot, 3, tilt))

    # move joint 6 by 1 mm along the common normal of axes 5 and 6
    g = ur5_arm.geom
    normal = np.cross(g.axes[4], g.axes[5])
    pin.framesForwardKinematics(robot.model, ur5_arm.data, np.zeros(6))
    local = ur5_arm.data.oMi[5].rotation.T @ normal
    shift = pin.SE3(np.eye(3), 1e-3 * local)
    with pytest.raises(NotURFamilyError, match="axes 5 and 6 do not intersect"):
        ur_geometry(_modified(robot, 6, shift))
