"""Closed-form inverse kinematics of the UR family (UR3, UR5, UR10).

One implementation serves two backends: :data:`NUMPY_OPS` evaluates it on Python floats
(the NumPy reference) and :data:`~mpci_codegen.control.task.CASADI_OPS` on CasADi ``SX`` scalars (emitted as C).
The algorithm never branches in Python on a value that depends on the pose: every
decision goes through ``ops.if_else``, so both backends run the same code path.

The geometry is read from the Pinocchio model (:func:`ur_geometry`): at ``q = 0`` the
world axis ``w_i`` and origin ``p_i`` of each joint and the home pose ``M`` of the
end-effector frame give the product of exponentials

    T(q) = exp([S1] q1) ⋯ exp([S6] q6) M,    S_i = (w_i, p_i × w_i)  (twist [ω; v]).

No value is rounded to an "ideal" one (the UR5's URDF has ``rpy = 1.57079632679``);
the structure is only *checked* with :data:`STRUCTURE_TOL`.

Algorithm (Paden–Kahan subproblems, generic in the geometry). ``w`` is the common
direction of axes 2, 3, 4 and ``P56`` the intersection of axes 5 and 6:

1. ``P56`` is fixed in the tool, so its world position is ``T · p56_tool``.
2. θ1 (subproblem 4): joints 2–4 preserve the coordinate along ``w`` and joints 5, 6
   do not move ``P56``, so ``(R1(θ1) w) · (P56 − p1) = w · (P56_home − p1)``: two
   solutions, none if the wrist centre is out of reach.
3. θ5 (proper Euler angle): the angle between ``w(θ1) = R1(θ1) w`` and the world axis 6,
   computed as ``atan2(±|w(θ1) × u6|, w(θ1) · u6)``, accurate near the wrist singularity.
4. θ6 (subproblem 1): rotate ``R(T)ᵀ w(θ1)`` (in tool coordinates) onto ``R5ᵀ w``. At the
   wrist singularity (``sin θ5 ≈ 0``) θ6 is undetermined and a fallback value is used.
5. φ = θ2 + θ3 + θ4 (subproblem 1): the rotation about ``w`` that is left.
6. θ3 (subproblem 3, reduced to 4): the distance from axis 2 to axis 4 fixes the elbow
   angle, two solutions; θ2 (subproblem 1); θ4 = φ − θ2 − θ3.

Up to 2 × 2 × 2 = 8 solutions (shoulder, wrist, elbow branches).

Units: angles in rad, lengths in m.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from functools import cached_property

import numpy as np
import pinocchio as pin

from ..errors import RobotModelError
from ..model import vec3 as v3
from ..model.robot import RobotModel

__all__ = [
    "STRUCTURE_TOL",
    "REACH_TOL",
    "WRIST_SINGULAR_TOL",
    "NotURFamilyError",
    "URGeometry",
    "ur_geometry",
    "Ops",
    "NUMPY_OPS",
    "ik_all",
    "ik_nearest",
]

#: Tolerance of the structural checks of :func:`ur_geometry` [-] for directions, [m] for distances.
STRUCTURE_TOL = 1e-9
#: Slack on ``|cos| ≤ 1`` when deciding that an arccosine branch exists [-]: poses that miss
#: the workspace boundary by rounding only still count as reached.
REACH_TOL = 1e-12
#: Below this ``|sin θ5|`` [-] the wrist is singular and θ6 takes its fallback value. The
#: pose error this costs is at most ``π · WRIST_SINGULAR_TOL`` × the tool offset [m].
WRIST_SINGULAR_TOL = 1e-12

_NUM_JOINTS = 6
_FAR = 1e30  # larger than any squared joint distance [rad²], and representable in float
_TWO_PI = 2.0 * math.pi

Vec = list  # a 3-vector: list of floats or SX scalars


class NotURFamilyError(RobotModelError):
    """The robot is not a UR-family arm, so the closed-form task_ik cannot be used."""


# --------------------------------------------------------------------------- 3-vector algebra
# mpci_codegen.vec3 works on floats and on SX scalars alike; constants stay Python floats.


def _reject(k, v):
    """The component of ``v`` perpendicular to the unit vector ``k``."""
    return v3.sub(v, v3.scale(v3.dot(k, v), k))


def _rotate(k, c, s, v):
    """Rodrigues: rotate ``v`` about the unit axis ``k`` by the angle with cosine ``c``, sine ``s``."""
    return v3.add(v3.add(v3.scale(c, v), v3.scale(s, v3.cross(k, v))), v3.scale((1.0 - c) * v3.dot(k, v), k))


def _rotate_about_line(k, p, c, s, x):
    """Rotate the point ``x`` [m] about the line through ``p`` [m] with unit direction ``k``."""
    return v3.add(p, _rotate(k, c, s, v3.sub(x, p)))


# --------------------------------------------------------------------------- math backends


@dataclass(frozen=True)
class Ops:
    """A tiny math backend, so that one IK code path runs on floats and on CasADi SX.

    Comparisons (``lt``, ``le``, ``gt``) return the backend's 1/0 scalars; flags are
    combined with ``*`` (logical and). ``if_else(cond, a, b)`` picks ``a`` where ``cond``
    is nonzero. ``cast`` turns one entry of an input pose or joint vector into a scalar.
    """

    name: str
    cos: Callable
    sin: Callable
    atan2: Callable
    sqrt: Callable
    acos: Callable
    fabs: Callable
    fmin: Callable
    fmax: Callable
    if_else: Callable
    lt: Callable
    le: Callable
    gt: Callable
    ceil: Callable
    cast: Callable

    def clamp(self, x, lo: float, hi: float):
        """``x`` limited to ``[lo, hi]``."""
        return self.fmin(self.fmax(x, lo), hi)


def _flag(cond: bool) -> float:
    return 1.0 if cond else 0.0


#: Python floats through :mod:`math` (the NumPy reference).
NUMPY_OPS = Ops(
    name="numpy",
    cos=math.cos,
    sin=math.sin,
    atan2=math.atan2,
    sqrt=math.sqrt,
    acos=math.acos,
    fabs=math.fabs,
    fmin=min,
    fmax=max,
    if_else=lambda cond, a, b: a if cond else b,
    lt=lambda a, b: _flag(a < b),
    le=lambda a, b: _flag(a <= b),
    gt=lambda a, b: _flag(a > b),
    ceil=lambda x: float(math.ceil(x)),
    cast=float,
)

# --------------------------------------------------------------------------- geometry


@dataclass(frozen=True)
class URGeometry:
    """Product-of-exponentials geometry of a UR-family arm at ``q = 0``, in the world frame.

    Attributes:
        name: the robot's name, for messages.
        axes: unit direction of each joint axis [-], 6 × 3.
        points: origin of each joint, a point on its axis [m], 6 × 3.
        home_rotation: rotation of the end-effector frame at ``q = 0`` [-], 3 × 3 rows.
        home_translation: position of the end-effector frame at ``q = 0`` [m].
        wrist_center: the intersection ``P56`` of axes 5 and 6 at ``q = 0`` [m].

    The derived constants (properties) are plain floats too, so that the symbolic IK
    folds them and emits no operation for them.

    """

    name: str
    axes: tuple[tuple[float, float, float], ...]
    points: tuple[tuple[float, float, float], ...]
    home_rotation: tuple[tuple[float, float, float], ...]
    home_translation: tuple[float, float, float]
    wrist_center: tuple[float, float, float]

    @cached_property
    def w(self) -> Vec:
        """Common direction of axes 2, 3, 4 (the direction of axis 2) [-]."""
        return list(self.axes[1])

    @cached_property
    def sign3(self) -> float:
        """+1 if axis 3 points along :attr:`w`, -1 if against it."""
        return math.copysign(1.0, v3.dot(self.axes[2], self.w))

    @cached_property
    def sign4(self) -> float:
        """+1 if axis 4 points along :attr:`w`, -1 if against it."""
        return math.copysign(1.0, v3.dot(self.axes[3], self.w))

    @cached_property
    def p56_tool(self) -> Vec:
        """The wrist centre in end-effector coordinates [m]."""
        return v3.mul_t(self.home_rotation, v3.sub(self.wrist_center, self.home_translation))

    @cached_property
    def w6_tool(self) -> Vec:
        """Axis 6 in end-effector coordinates [-]."""
        return v3.mul_t(self.home_rotation, self.axes[5])

    @cached_property
    def shoulder_offset(self) -> float:
        """``w · (P56_home − p1)``: the wrist centre's coordinate along ``w`` [m], kept by joints 2–6."""
        return v3.dot(self.w, v3.sub(self.wrist_center, self.points[0]))

    @cached_property
    def theta5_offset(self) -> float:
        """The angle ``α`` [rad] with ``w · R5(θ5) w6 = cos(θ5 − α)``: θ5 = α puts axis 6 along ``w``."""
        w5, w6 = self.axes[4], self.axes[5]
        return math.atan2(v3.dot(self.w, v3.cross(w5, w6)), v3.dot(self.w, w6))


def _unit(v: np.ndarray) -> tuple[float, float, float]:
    v = np.asarray(v, dtype=float)
    return tuple(float(x) for x in v / np.linalg.norm(v))


def _triple(v) -> tuple[float, float, float]:
    return tuple(float(x) for x in v)


def _closest_point_on_line(p: np.ndarray, k: np.ndarray, q: np.ndarray, m: np.ndarray) -> np.ndarray:
    """The point of the line (p, k) closest to the line (q, m); the lines are not parallel [m]."""
    n = np.cross(k, m)
    # p + t k − (q + s m) ⟂ k and ⟂ m  ⇒  t = ((q − p) × m) · n / |n|²
    t = np.dot(np.cross(q - p, m), n) / np.dot(n, n)
    return p + t * k


def _structure_failures(axes: np.ndarray, points: np.ndarray, tol: float) -> list[str]:
    """The UR-family conditions that the joint axes and origins violate (empty if none)."""
    w1, w2, w3, w4, w5, w6 = axes
    p1, p2, p3, p4, p5, p6 = points
    fails = []
    if np.linalg.norm(np.cross(w2, w3)) > tol or np.linalg.norm(np.cross(w2, w4)) > tol:
        fails.append("axes 2, 3 and 4 are not parallel")
    if abs(np.dot(w1, w2)) > tol:
        fails.append("axis 1 is not perpendicular to axes 2-4")
    if abs(np.dot(w4, w5)) > tol:
        fails.append("axis 5 is not perpendicular to axis 4")
    if abs(np.dot(w5, w6)) > tol:
        fails.append("axis 6 is not perpendicular to axis 5")
    else:
        n = np.cross(w5, w6)
        if abs(np.dot(p6 - p5, n)) / np.linalg.norm(n) > tol:
            fails.append("axes 5 and 6 do not intersect")
    for i, j, what in ((1, 2, "upper arm"), (2, 3, "forearm")):
        link = points[j] - points[i]
        if np.linalg.norm(link - np.dot(link, w2) * w2) <= tol:
            fails.append(f"axes {i + 1} and {j + 1} coincide (no {what})")
    return fails


def _refuse(robot: RobotModel, condition: str) -> NotURFamilyError:
    return NotURFamilyError(
        f"robot {robot.name!r} is not of the UR family: {condition}; task_ik needs a UR-family arm "
        "(UR3, UR5, UR10): 6 revolute joints, axes 2-4 parallel and perpendicular to axis 1, "
        "axis 5 perpendicular to axis 4, axes 5 and 6 perpendicular and intersecting"
    )


def ur_geometry(robot: RobotModel, tol: float = STRUCTURE_TOL) -> URGeometry:
    """Read the product-of-exponentials geometry of a UR-family arm from its Pinocchio model.

    At ``q = 0``, each joint's world axis is the angular part of its column of the world
    Jacobian and its origin ``data.oMi`` a point on the axis; the home pose is
    ``data.oMf[robot.frame_id]``. The values are used as they are, not rounded.

    Args:
        robot: the loaded arm.
        tol: tolerance of the structural checks [-] for directions, [m] for distances.

    Raises:
        NotURFamilyError: the arm does not have 6 revolute joints with the UR structure;
            the message names the robot and the first condition that fails.

    """
    model = robot.model
    if model.nv != _NUM_JOINTS or model.nq != _NUM_JOINTS:
        raise _refuse(robot, f"it has {model.nv} joints, not 6")
    for joint, kind in zip(robot.joint_names, robot.joint_kinds, strict=True):
        if not kind.startswith("JointModelR"):
            raise _refuse(robot, f"joint {joint!r} is of type {kind}, not revolute")

    data = model.createData()
    q0 = np.zeros(model.nq)
    pin.framesForwardKinematics(model, data, q0)
    pin.computeJointJacobians(model, data, q0)
    axes, points = [], []
    for jid in range(1, model.njoints):
        column = pin.getJointJacobian(model, data, jid, pin.ReferenceFrame.WORLD)[:, model.joints[jid].idx_v]
        axes.append(_unit(column[3:]))
        points.append(data.oMi[jid].translation.copy())
    axes_a, points_a = np.array(axes), np.array(points)

    fails = _structure_failures(axes_a, points_a, tol)
    if fails:
        raise _refuse(robot, "; ".join(fails))

    home = data.oMf[robot.frame_id]
    # on axis 6 (so joint 6 does not move it) and, within tol, on axis 5
    p56 = _closest_point_on_line(points_a[5], axes_a[5], points_a[4], axes_a[4])
    return URGeometry(
        name=robot.name,
        axes=tuple(axes),
        points=tuple(_triple(p) for p in points_a),
        home_rotation=tuple(_triple(row) for row in home.rotation),
        home_translation=_triple(home.translation),
        wrist_center=_triple(p56),
    )


# --------------------------------------------------------------------------- subproblems


def _wrap(x, ops: Ops):
    """The angle ``x`` [rad] wrapped to (−π, π]: ``x − 2π ⌈(x − π) / 2π⌉``."""
    return x - _TWO_PI * ops.ceil((x - math.pi) * (1.0 / _TWO_PI))


def _subproblem1(k, x, y, ops: Ops):
    """Paden–Kahan subproblem 1: the angle [rad] of the rotation about the unit axis ``k`` taking ``x`` to ``y``.

    Only the components perpendicular to ``k`` matter. They are taken as ``k × x`` and
    ``k × y`` (the projections turned by 90°), which keeps their relative accuracy when
    ``x`` and ``y`` are nearly along ``k`` (near the wrist singularity); ``x·y − (k·x)(k·y)``
    would cancel. ``atan2(0, 0) = 0`` when one of them vanishes.
    """
    a, b = v3.cross(k, x), v3.cross(k, y)
    return ops.atan2(v3.dot(k, v3.cross(a, b)), v3.dot(a, b))


def _subproblem4(k, h, p, d, ops: Ops):
    """Subproblem 4: the angles θ [rad] with ``h · R(k, θ) p = d`` (``k`` unit, ``h``, ``p``, ``d`` any).

    Writes the condition as ``a cos θ + b sin θ = e`` and returns ``(θ+, θ−, valid)``:
    ``θ± = atan2(b, a) ± acos(e / √(a² + b²))``; ``valid`` is 1 when ``|e| ≤ √(a² + b²)``
    (within :data:`REACH_TOL`). Invalid branches get a clamped, finite angle.
    """
    kp = v3.dot(k, p)
    a = v3.dot(h, v3.sub(p, v3.scale(kp, k)))
    b = v3.dot(h, v3.cross(k, p))
    e = d - v3.dot(h, k) * kp
    r = ops.sqrt(a * a + b * b)
    cos_rel = e / ops.if_else(ops.gt(r, 0.0), r, 1.0)
    valid = ops.le(ops.fabs(cos_rel), 1.0 + REACH_TOL) * ops.gt(r, 0.0)
    base = ops.atan2(b, a)
    half = ops.acos(ops.clamp(cos_rel, -1.0, 1.0))
    return base + half, base - half, valid


# --------------------------------------------------------------------------- inverse kinematics


def _pose(T, ops: Ops):
    """Rotation rows and translation of a 4×4 pose (nested lists, NumPy array or CasADi 4×4)."""
    if isinstance(T, (list, tuple)):
        entry = lambda i, j: T[i][j]  # noqa: E731
    else:
        entry = lambda i, j: T[i, j]  # noqa: E731
    R = [[ops.cast(entry(i, j)) for j in range(3)] for i in range(3)]
    p = [ops.cast(entry(i, 3)) for i in range(3)]
    return R, p


def _wrist_branch(geom: URGeometry, R, p, c1, s1, w1t, sigma5: float, q6_fallback, ops: Ops):
    """θ5, θ6, φ = θ2 + θ3 + θ4 [rad] and the image of axis 4's origin for one shoulder/wrist branch.

    ``w1t = R1(θ1) w``; ``sigma5`` (±1) selects the sign of ``sin(θ5 − α)``.
    """
    w, w5, w6 = geom.w, geom.axes[4], geom.axes[5]
    p1, p4, p5, p6 = geom.points[0], geom.points[3], geom.points[4], geom.points[5]
    RM, pM = geom.home_rotation, geom.home_translation

    # θ5: angle between w(θ1) and the world axis 6
    u6 = v3.mul(R, geom.w6_tool)
    cr = v3.cross(w1t, u6)
    sin5 = ops.sqrt(v3.dot(cr, cr))
    theta5 = geom.theta5_offset + ops.atan2(sigma5 * sin5, v3.dot(w1t, u6))
    c5, s5 = ops.cos(theta5), ops.sin(theta5)

    # θ6 (subproblem 1): R6(θ6) · [R_Mᵀ Rᵀ w(θ1)] = R5ᵀ w, undetermined when sin θ5 ≈ 0
    x6 = v3.mul(RM, v3.mul_t(R, w1t))
    y6 = _rotate(w5, c5, -s5, w)
    theta6_regular = _subproblem1(w6, x6, y6, ops)
    theta6 = ops.if_else(ops.lt(sin5, WRIST_SINGULAR_TOL), ops.cast(q6_fallback), theta6_regular)
    c6, s6 = ops.cos(theta6), ops.sin(theta6)

    # φ (subproblem 1): R(w, φ) w5 = R1ᵀ R R_Mᵀ R6ᵀ w5
    y = _rotate(w6, c6, -s6, w5)
    y = v3.mul(R, v3.mul_t(RM, y))
    y = _rotate(geom.axes[0], c1, -s1, y)
    phi = _subproblem1(w, w5, y, ops)

    # image of p4 under exp([S2]θ2) exp([S3]θ3) = E1⁻¹ T M⁻¹ E6⁻¹ E5⁻¹ (E4 fixes p4)
    x = _rotate_about_line(w5, p5, c5, -s5, list(p4))
    x = _rotate_about_line(w6, p6, c6, -s6, x)
    x = v3.mul_t(RM, v3.sub(x, pM))
    x = v3.add(v3.mul(R, x), p)
    q4 = _rotate_about_line(geom.axes[0], p1, c1, -s1, x)
    return theta5, theta6, phi, q4


def _elbow_branches(geom: URGeometry, q4, ops: Ops):
    """The two (θ2, θ3) [rad] that bring axis 4's origin to ``q4`` [m], and their validity flag."""
    w2, w3 = geom.axes[1], geom.axes[2]
    p2, p3, p4 = geom.points[1], geom.points[2], geom.points[3]
    forearm = _reject(w3, v3.sub(p4, p3))
    back = _reject(w3, v3.sub(p2, p3))
    reach = _reject(w2, v3.sub(q4, p2))
    # subproblem 3 (|exp([S3]θ3) p4 − p2| = |q4 − p2| in the plane ⟂ w), as subproblem 4
    half_sum = 0.5 * (v3.dot(forearm, forearm) + v3.dot(back, back) - v3.dot(reach, reach))
    t3a, t3b, valid = _subproblem4(w3, back, forearm, half_sum, ops)
    branches = []
    for theta3 in (t3a, t3b):
        elbow = _rotate_about_line(w3, p3, ops.cos(theta3), ops.sin(theta3), list(p4))
        theta2 = _subproblem1(w2, v3.sub(elbow, p2), v3.sub(q4, p2), ops)
        branches.append((theta2, theta3))
    return branches, valid


def _candidates(geom: URGeometry, T, q6_fallback, ops: Ops) -> tuple[list[list], list]:
    """The 8 IK candidates [rad], not wrapped, and their validity flags (see :func:`ik_all`)."""
    R, p = _pose(T, ops)
    w, w1 = geom.w, geom.axes[0]
    p1 = geom.points[0]
    wrist = v3.add(v3.mul(R, geom.p56_tool), p)
    # θ1 (subproblem 4): w · R1ᵀ (P56 − p1) = w · (P56_home − p1)
    t1a, t1b, valid1 = _subproblem4(w1, v3.sub(wrist, p1), w, geom.shoulder_offset, ops)

    solutions, valid = [], []
    for theta1 in (t1a, t1b):
        c1, s1 = ops.cos(theta1), ops.sin(theta1)
        w1t = _rotate(w1, c1, s1, w)
        for sigma5 in (1.0, -1.0):
            theta5, theta6, phi, q4 = _wrist_branch(geom, R, p, c1, s1, w1t, sigma5, q6_fallback, ops)
            branches, valid3 = _elbow_branches(geom, q4, ops)
            for theta2, theta3 in branches:
                theta4 = geom.sign4 * (phi - theta2 - geom.sign3 * theta3)
                solutions.append([theta1, theta2, theta3, theta4, theta5, theta6])
                valid.append(valid1 * valid3)
    return solutions, valid


def ik_all(geom: URGeometry, T, q6_fallback, ops: Ops = NUMPY_OPS) -> tuple[list[list], list]:
    """All closed-form IK candidates of a UR-family arm for the end-effector pose ``T``.

    Args:
        geom: the arm's geometry, from :func:`ur_geometry`.
        T: 4×4 homogeneous pose of the end-effector frame in the world [m]: nested lists,
            a NumPy array, or a CasADi SX 4×4 (with :data:`~mpci_codegen.control.task.CASADI_OPS`).
        q6_fallback: θ6 [rad] to use at the wrist singularity (``|sin θ5| <``
            :data:`WRIST_SINGULAR_TOL`), where axis 6 is parallel to axes 2–4 and θ2..θ4
            absorb any θ6 nearby. A fallback far from a feasible θ6 can put the remaining
            planar arm out of reach; the candidates are then flagged invalid.
        ops: the math backend, :data:`NUMPY_OPS` or :data:`~mpci_codegen.control.task.CASADI_OPS`.

    Returns:
        ``(solutions, valid)``: 8 candidate joint vectors (lists of 6 scalars [rad], wrapped
        to (−π, π]), ordered shoulder × wrist × elbow branch, and 8 flags (1.0 where the
        candidate solves the IK, 0.0 where the pose is out of that branch's reach; such
        candidates are finite but meaningless).

    """
    solutions, valid = _candidates(geom, T, q6_fallback, ops)
    return [[_wrap(angle, ops) for angle in q] for q in solutions], valid


def ik_nearest(geom: URGeometry, T, q_prev, ops: Ops = NUMPY_OPS) -> tuple[list, object]:
    """The valid IK solution nearest to ``q_prev``, for tracking a moving pose on one branch.

    Each candidate of :func:`ik_all` (with ``q6_fallback = q_prev[5]``) is unwrapped to
    within ±π of ``q_prev`` (``q_prev + wrap(q − q_prev)``); the valid one with the least
    squared distance ``Σ (q − q_prev)²`` [rad²] is returned.

    Args:
        geom: the arm's geometry, from :func:`ur_geometry`.
        T: 4×4 end-effector pose [m], as for :func:`ik_all`.
        q_prev: the previous joint vector [rad], 6 entries (list, NumPy array or SX 6×1).
        ops: the math backend.

    Returns:
        ``(q, reached)``: the nearest solution [rad] and 1.0, or ``(q_prev, 0.0)`` when no
        candidate is valid (pose out of reach).

    """
    q_prev = [ops.cast(q_prev[i]) for i in range(_NUM_JOINTS)]
    solutions, valid = _candidates(geom, T, q_prev[5], ops)
    best, best_dist, reached = list(q_prev), _FAR, 0.0
    for q, ok in zip(solutions, valid, strict=True):
        unwrapped = [qp + _wrap(qi - qp, ops) for qi, qp in zip(q, q_prev, strict=True)]
        dist = sum((qi - qp) * (qi - qp) for qi, qp in zip(unwrapped, q_prev, strict=True))
        take = ok * ops.lt(dist, best_dist)
        best = [ops.if_else(take, qi, bi) for qi, bi in zip(unwrapped, best, strict=True)]
        best_dist = ops.if_else(take, dist, best_dist)
        reached = ops.if_else(take, 1.0, reached)
    return best, reached
