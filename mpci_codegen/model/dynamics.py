"""The model stage of the pipeline: symbolic dynamics and kinematics in CasADi SX.

Everything here is built from the Pinocchio model's own data (joint placements, joint
axes, link inertias, gravity) with 3-vector algebra, so that the expression graphs stay
lean. PyPI's ``pin`` wheels carry no ``pinocchio.casadi``; these functions take its
place and are checked against Pinocchio's numeric ``rnea``, ``crba``,
``framesForwardKinematics`` and ``getFrameJacobian``.

Conventions:
    * joint frames follow Pinocchio: the pose of joint ``i`` in its parent is
      ``jointPlacements[i] * M_joint(q_i)``;
    * twists and Jacobian rows are ordered ``[ω; v]`` (Lynch & Park, the paper's
      source); Pinocchio's ``[v; ω]`` is converted at the boundary;
    * model constants within ``SNAP = 1e-14`` of 0 or ±1 (rounding residue of
      ``rpy`` angles such as ``cos(π/2) = 6e-17``) are taken as exactly 0 or ±1, which
      removes dead operations and moves no result by more than 1e-15.

Units: q in rad (m for prismatic joints), dq in rad/s, ddq in rad/s², tau in N·m (N).
"""

from __future__ import annotations

import casadi as ca
import numpy as np
import pinocchio as pin

from . import vec3 as v3
from .robot import RobotModel

__all__ = [
    "SNAP",
    "rnea",
    "payload_regressor",
    "joint_torque",
    "compensation",
    "forward_kinematics",
    "body_jacobian",
    "local_jacobian",
    "joint_trig",
    "shift_trig",
    "dynamics_functions",
]

SNAP = 1e-14


def _const(a: np.ndarray) -> np.ndarray:
    """Snap rounding residue to exact 0 and ±1."""
    a = np.array(a, dtype=float, copy=True)
    a[np.abs(a) < SNAP] = 0.0
    a[np.abs(a - 1.0) < SNAP] = 1.0
    a[np.abs(a + 1.0) < SNAP] = -1.0
    return a


def _rows(a: np.ndarray):
    a = _const(a)
    return [[float(x) for x in row] for row in a] if a.ndim == 2 else [float(x) for x in a]


class _Joint:
    """One joint's constant data: placement, axis, kind and link inertia."""

    def __init__(self, model: pin.Model, jid: int):
        kind = model.joints[jid].shortname()
        placement = model.jointPlacements[jid]
        self.R0 = _rows(placement.rotation)
        self.p0 = _rows(placement.translation)
        self.revolute = kind.startswith("JointModelR")
        if kind[-1] in "XYZ" and not kind.endswith("Unaligned"):
            axis = np.zeros(3)
            axis["XYZ".index(kind[-1])] = 1.0
        else:
            axis = np.array(model.joints[jid].extract().axis, dtype=float)
        self.axis = _rows(axis)
        self.aligned = int(np.count_nonzero(_const(axis))) == 1
        inertia = model.inertias[jid]
        self.mass = float(inertia.mass)
        self.com = _rows(inertia.lever)
        self.Ic = _rows(inertia.inertia)

    def motion(self, q, cs=None):
        """Pose (R, p) of the joint frame in its parent frame at position ``q``.

        ``cs``: ``(cos q, sin q)`` when the caller has them already (revolute joints).
        """
        if not self.revolute:
            return self.R0, v3.add(self.p0, v3.mul(self.R0, v3.scale(q, self.axis)))
        c, s = (ca.cos(q), ca.sin(q)) if cs is None else cs
        a = self.axis
        if self.aligned:
            k = [i for i in range(3) if a[i] != 0.0][0]
            sg = a[k]
            i, j = (k + 1) % 3, (k + 2) % 3
            Rj = [[0.0] * 3 for _ in range(3)]
            Rj[k][k] = 1.0
            Rj[i][i] = c
            Rj[j][j] = c
            Rj[i][j] = -sg * s
            Rj[j][i] = sg * s
        else:  # Rodrigues' formula about a unit axis
            t = 1 - c
            Rj = [
                [c + a[0] * a[0] * t, a[0] * a[1] * t - a[2] * s, a[0] * a[2] * t + a[1] * s],
                [a[1] * a[0] * t + a[2] * s, c + a[1] * a[1] * t, a[1] * a[2] * t - a[0] * s],
                [a[2] * a[0] * t - a[1] * s, a[2] * a[1] * t + a[0] * s, c + a[2] * a[2] * t],
            ]
        return v3.matmul(self.R0, Rj), self.p0

    def subspace(self):
        """Motion subspace (linear, angular) of the joint, in its own frame."""
        zero = [0.0, 0.0, 0.0]
        return (zero, self.axis) if self.revolute else (self.axis, zero)


def _joints(robot: RobotModel) -> list[_Joint]:
    return [_Joint(robot.model, jid) for jid in range(1, robot.model.njoints)]


def _elems(x) -> list:
    return [x[k] for k in range(x.numel())]


def rnea(robot: RobotModel, q, dq, ddq, trig=None) -> ca.SX:
    """Recursive Newton-Euler: ``tau = M(q) ddq + h(q, dq)`` as an SX column.

    The classical form (Luh, Walker and Paul): the forward pass carries each joint frame's
    angular velocity ``ω``, angular acceleration ``α`` and the linear acceleration of its
    origin (gravity as a base acceleration ``−g``), each link's force ``F = m a_c`` and
    moment ``N = I_c α + ω × I_c ω`` come from its centre of mass, and the backward pass
    sums them down the chain. About a quarter fewer operations than the spatial form
    ``f = I a + v ×* I v`` for the UR5 (441 against 576).

    Args:
        q, dq, ddq: SX (or DM) columns of length ``n`` [rad, rad/s, rad/s²].
        trig: optional ``(cos q_i, sin q_i)`` per joint (see :func:`joint_trig`).

    Returns:
        SX column ``tau`` [N·m], gravity included (the model's ``gravity``), plus the known
        joint terms (:class:`~mpci_codegen.model.robot.JointTerms`): ``a_j q̈_j + d_j q̇_j``, and
        ``f_j tanh(q̇_j / v_s)`` when the friction is compensated, each only where non-zero.
    """
    return ca.vertcat(*_rigid_rnea(robot, q, dq, ddq, trig)) + joint_torque(robot, dq, ddq)


def compensation(robot: RobotModel, q, dq) -> ca.SX:
    """What a robot that compensates gravity adds to the command itself: ``g(q)`` and the joints' friction.

    ``g(q) = RNEA(q, 0, 0)`` of the rigid bodies and the model's joint friction at ``dq``
    (``d q̇`` and, when compensated, ``f tanh(q̇/v_s)``) [N·m]: the torque ``[output] gravity =
    "excluded"`` leaves out of every law's command.
    """
    zero = ca.SX.zeros(robot.n)
    return ca.vertcat(*_rigid_rnea(robot, q, zero, zero)) + joint_torque(robot, dq, zero)


def joint_torque(robot: RobotModel, dq, ddq) -> ca.SX:
    """The joint terms' torque ``a q̈ + d q̇ + f tanh(q̇/v_s)`` (SX column, exact zeros where none) [N·m]."""
    terms = robot.terms
    dq, ddq = _elems(dq), _elems(ddq)
    out = []
    for j in range(robot.n):
        t = ca.SX(0)
        if terms is not None:
            a, d, f = (float(x) for x in (terms.armature[j], terms.damping[j], terms.model_friction[j]))
            if a:
                t = t + a * ddq[j]
            if d:
                t = t + d * dq[j]
            if f:
                t = t + f * ca.tanh(dq[j] / terms.smoothing)
        out.append(t)
    return ca.vertcat(*out)


def payload_regressor(robot: RobotModel, q, dq, ddq) -> ca.SX:
    """The joint torques' regressor ``Y`` (``n × 10``) of a change of the last body's inertial parameters.

    ``τ += Y(q, q̇, q̈) π`` for a change ``π`` of the last link's parameters in Pinocchio's order
    (``m`` [kg], ``m c`` [kg·m], ``I`` about the joint origin ``xx, xy, yy, xz, yz, zz`` [kg·m²], in
    the joint frame): a payload at the flange. Exact: RNEA is linear in ``π``, and ``Y`` is its
    Jacobian in ``π``, taken with ``π`` symbolic in the last body's wrench.
    """
    pi = ca.SX.sym("pi", 10)
    tau = ca.vertcat(*_rigid_rnea(robot, q, dq, ddq, payload=pi))
    return ca.densify(ca.substitute(ca.jacobian(tau, pi), pi, ca.SX.zeros(10)))


def _payload_wrench(pi, acc, alpha, w) -> list:
    """The wrench ``[force, moment about the origin]`` of inertial parameters ``pi`` at the frame's motion."""
    m, h = pi[0], [pi[1], pi[2], pi[3]]
    inertia = [[pi[4], pi[5], pi[7]], [pi[5], pi[6], pi[8]], [pi[7], pi[8], pi[9]]]
    force = v3.add(v3.add(v3.scale(m, acc), v3.cross(alpha, h)), v3.cross(w, v3.cross(w, h)))
    moment = v3.add(v3.add(v3.mul(inertia, alpha), v3.cross(w, v3.mul(inertia, w))), v3.cross(h, acc))
    return [force, moment]


def _rigid_rnea(robot: RobotModel, q, dq, ddq, trig=None, payload=None) -> list:
    """The rigid bodies' part of :func:`rnea`: a list of ``n`` SX scalars (``payload``: ``π`` on the last body)."""
    joints = _joints(robot)
    trig = trig or [None] * len(joints)
    q, dq, ddq = _elems(q), _elems(dq), _elems(ddq)
    g = _rows(robot.model.gravity.linear)
    w, alpha, acc = [0.0] * 3, [0.0] * 3, [-g[0], -g[1], -g[2]]
    poses, wrenches = [], []
    for i, jt in enumerate(joints):
        R, p = jt.motion(q[i], trig[i])
        s_l, s_a = jt.subspace()
        # The origin's acceleration, carried over the rigid offset p of the parent, in this frame.
        acc = v3.mul_t(R, v3.add(acc, v3.add(v3.cross(alpha, p), v3.cross(w, v3.cross(w, p)))))
        w_p, alpha = v3.mul_t(R, w), v3.mul_t(R, alpha)
        if jt.revolute:
            w = v3.add(w_p, v3.scale(dq[i], s_a))
            alpha = v3.add(v3.add(alpha, v3.scale(ddq[i], s_a)), v3.cross(w_p, v3.scale(dq[i], s_a)))
        else:  # prismatic: the slide's acceleration and Coriolis term
            w = w_p
            acc = v3.add(v3.add(acc, v3.scale(ddq[i], s_l)), v3.scale(2.0, v3.cross(w, v3.scale(dq[i], s_l))))
        c = jt.com
        a_c = v3.add(acc, v3.add(v3.cross(alpha, c), v3.cross(w, v3.cross(w, c))))
        force = v3.scale(jt.mass, a_c)
        moment = v3.add(v3.mul(jt.Ic, alpha), v3.cross(w, v3.mul(jt.Ic, w)))
        poses.append((R, p))
        wrenches.append([force, v3.add(moment, v3.cross(c, force))])  # moment about the joint origin
        if payload is not None and i == len(joints) - 1:
            extra = _payload_wrench(payload, acc, alpha, w)
            wrenches[-1] = [v3.add(wrenches[-1][0], extra[0]), v3.add(wrenches[-1][1], extra[1])]
    tau = [None] * len(joints)
    for i in reversed(range(len(joints))):
        force, moment = wrenches[i]
        s_l, s_a = joints[i].subspace()
        tau[i] = v3.dot(s_l, force) + v3.dot(s_a, moment)
        if i > 0:
            R, p = poses[i]
            f_parent = v3.mul(R, force)
            wrenches[i - 1][0] = v3.add(wrenches[i - 1][0], f_parent)
            wrenches[i - 1][1] = v3.add(wrenches[i - 1][1], v3.add(v3.mul(R, moment), v3.cross(p, f_parent)))
    return tau


def joint_trig(robot: RobotModel, q) -> list:
    """``(cos q_i, sin q_i)`` of every revolute joint (``None`` for prismatic ones)."""
    q = _elems(q)
    return [(ca.cos(q[i]), ca.sin(q[i])) if jt.revolute else None for i, jt in enumerate(_joints(robot))]


def shift_trig(trig: list, delta) -> list:
    """``(cos, sin)`` of ``q + δ`` from those of ``q`` by the angle-addition formulas.

    For the small steps of a chain (``δ`` of a control period) libm's ``sincos`` takes its
    fast path on ``δ``, where it would reduce ``q + δ`` first: fewer instructions, the
    same values to within a few ulp.
    """
    delta = _elems(delta)
    out = []
    for i, cs in enumerate(trig):
        if cs is None:
            out.append(None)
            continue
        c, s = cs
        cd, sd = ca.cos(delta[i]), ca.sin(delta[i])
        out.append((c * cd - s * sd, s * cd + c * sd))
    return out


def _chain(robot: RobotModel, q, trig=None, local: bool = False):
    """Poses (R, p) of every joint frame, and of the end-effector frame.

    In the base frame, or with ``local`` in the first joint's frame (after its motion).
    """
    q = _elems(q)
    R_w, p_w = v3.IDENTITY, [0.0, 0.0, 0.0]
    out = []
    joints = _joints(robot)
    trig = trig or [None] * len(joints)
    for i, jt in enumerate(joints):
        if local and i == 0:
            out.append((R_w, p_w, jt))
            continue
        R, p = jt.motion(q[i], trig[i])
        p_w = v3.add(p_w, v3.mul(R_w, p))
        R_w = v3.matmul(R_w, R)
        out.append((R_w, p_w, jt))
    frame = robot.model.frames[robot.frame_id]
    R_j, p_j, _ = out[frame.parentJoint - 1]
    Rf, pf = _rows(frame.placement.rotation), _rows(frame.placement.translation)
    ee = (v3.matmul(R_j, Rf), v3.add(p_j, v3.mul(R_j, pf)))
    return out, ee


def forward_kinematics(robot: RobotModel, q, trig=None) -> ca.SX:
    """Homogeneous pose ``T`` (4×4 SX) of the end-effector frame in the base frame [m]."""
    _, (R, p) = _chain(robot, q, trig)
    rows = [R[r] + [p[r]] for r in range(3)] + [[0.0, 0.0, 0.0, 1.0]]
    return ca.vertcat(*[ca.horzcat(*row) for row in rows])


def _jacobian(robot: RobotModel, q, body: bool, trig=None, local: bool = False):
    joints, (Rf, pf) = _chain(robot, q, trig, local)
    parent = robot.model.frames[robot.frame_id].parentJoint
    cols = []
    for i, (R_j, p_j, jt) in enumerate(joints):
        if i >= parent:  # joints after the frame's parent do not move it
            cols.append(ca.SX.zeros(6, 1))
            continue
        axis_w = v3.mul(R_j, jt.axis)
        w, v = (axis_w, v3.cross(axis_w, v3.sub(pf, p_j))) if jt.revolute else ([0.0, 0.0, 0.0], axis_w)
        if body:
            w, v = v3.mul_t(Rf, w), v3.mul_t(Rf, v)
        cols.append(ca.vertcat(*w, *v))
    return ca.horzcat(*cols), Rf


def body_jacobian(robot: RobotModel, q) -> ca.SX:
    """Body Jacobian ``J_b`` (6×n SX) of the end-effector frame, rows ``[ω; v]``.

    ``V_b = J_b(q) dq`` is the frame's twist expressed in the frame itself
    (rad/s for ω, m/s for v).
    """
    return _jacobian(robot, q, body=True)[0]


def local_jacobian(robot: RobotModel, q, trig=None) -> tuple[ca.SX, list]:
    """``(J_1, R_1f)``: the Jacobian at the frame's origin in the first joint's axes, rows ``[ω; v]``.

    ``J_1 = diag(R_1f, R_1f) J_b`` with ``R_1f`` the frame's rotation relative to the first
    joint's frame after its motion (rows of SX). The rotation is orthogonal, so a damped
    pseudo-inverse of ``J_1`` applied to ``diag(R_1f, R_1f) V_b`` equals that of ``J_b``
    applied to ``V_b``, while ``J_1`` skips the ``R_fᵀ`` products of every column. In these
    axes the first joint's column does not depend on ``q`` at all and, for parallel axes
    after it (the UR's joints 2 to 4), their angular rows are constants: the Jacobian has
    many exact zeros, and ``JᵀJ`` is cheaper.
    """
    return _jacobian(robot, q, body=False, trig=trig, local=True)


def dynamics_functions(robot: RobotModel, prefix: str = "") -> dict[str, ca.Function]:
    """CasADi functions ``rnea(q, dq, ddq) -> tau``, ``fk(q) -> T``, ``jacobian(q) -> J_b``."""
    n = robot.n
    q, dq, ddq = ca.SX.sym("q", n), ca.SX.sym("dq", n), ca.SX.sym("ddq", n)
    opts = {"cse": True}
    return {
        "rnea": ca.Function(
            prefix + "rnea", [q, dq, ddq], [rnea(robot, q, dq, ddq)], ["q", "dq", "ddq"], ["tau"], opts
        ),
        "fk": ca.Function(prefix + "fk", [q], [forward_kinematics(robot, q)], ["q"], ["T"], opts),
        "jacobian": ca.Function(prefix + "jacobian", [q], [body_jacobian(robot, q)], ["q"], ["J_b"], opts),
    }
