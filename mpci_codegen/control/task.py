"""Task space to joint space (Section III-B): the desired-pose preview as a joint preview.

MPC-I_NIK (Algorithm 2, eqs (68)-(69)), read as ``docs/paper-notes.md`` fixes: the chain starts
at the measured pose, ``T_d(k) = fk(θ(k))`` and ``θd(k) = θ(k)``, then for
``i = 1…p``

    V_b(k+i-1) = log(T_d(k+i-1)⁻¹ T_d(k+i))                       (68)
    θd(k+i)    = θd(k+i-1) + J_b(θd(k+i-1))† V_b(k+i-1)            (69)

with the damped least-squares pseudo-inverse ``J† = (JᵀJ + λ²I)⁻¹Jᵀ`` for ``n ≤ r``
(for the UR's parallel axes the columns share terms that CSE finds in ``JᵀJ``) and the
equal ``Jᵀ(JJᵀ + λ²I)⁻¹`` for ``n > r`` (the smaller system; ``r`` rows, 6 or 3 below), written out in SX
(:mod:`mpci_codegen.model.linalg`: a 6×6 system by 3×3 blocks, other sizes by LDLᵀ):
nothing is inverted. ``J_b† V_b`` is computed as
``J_1† (diag(R, R) V_b)`` with ``J_1 = diag(R, R) J_b`` the Jacobian in the axes of the
first joint's moving frame (:func:`~mpci_codegen.model.dynamics.local_jacobian`, ``R`` the
end-effector's rotation in that frame): the rotation is orthogonal, so the damped
solution is the same, and in those axes the Jacobian has many exact zeros (for the UR5,
12 of 36 entries, and 4 more are ±1), for fewer operations (4,417 → 3,808 for the
default ``task_nik``).

**Redundant and short arms** (``docs/arms.md``). The task law has ``r = 6`` rows (the pose)
for ``n ≥ 6`` joints and ``r = 3`` (the position only) for ``3 ≤ n < 6``
(:func:`~mpci_codegen.config.task_rows`; fewer joints are refused): a short arm cannot
follow a pose, so its chain follows the preview's positions and ignores their rotations,

    θd(k+i) = θd(k+i-1) + J_p(θd(k+i-1))† (p_d(k+i) − p_d(k+i-1))

with ``J_p`` the 3×n Jacobian of the frame's origin (base axes; solved in the first joint's
axes, ``R_01ᵀ = R_1f R_0fᵀ``, as above) and ``p_d(k) = p(θ(k))``. An arm with joints to
spare (``n > r``) also gets a posture objective in the null space of its task: the step is

    s = s0 + J†(V − J s0),   s0 = k_ns Δt (q_rest − θd(k+i-1))

the task's damped step plus ``(I − J†J) s0`` for one damped solve of the same size as
``J†V`` (:func:`~mpci_codegen.model.linalg.dls_step`), with ``k_ns`` and ``q_rest`` of
``[task]`` (:func:`~mpci_codegen.config.nullspace_for`). Arms with ``n = r`` (the UR5) have
no null space, and their chain is exactly (69) as above.

MPC-I_IK (eq (65)): every ``θd`` is a closed-form UR inverse kinematics solution
(:mod:`mpci_codegen.control.ur_ik`), the one nearest the previous ``θd`` in the chain.

Units: θ in rad, poses in m, V_b in rad and m (per control period).
"""

from __future__ import annotations

import casadi as ca

from ..model import se3
from ..model import vec3 as v3
from ..model.dynamics import forward_kinematics, joint_trig, local_jacobian, shift_trig
from ..model.linalg import dls_step
from ..model.robot import RobotModel
from .posture import task_rows
from .ur_ik import Ops, ik_nearest

__all__ = ["nik_chain", "ik_chain", "preview_pose", "NEAR_PI_BRANCH", "CASADI_OPS"]

#: Whether (68)'s logarithm keeps its near-π branch. Consecutive desired poses are one
#: control period apart, so their relative rotation is far from π (π rad in 25 ms is
#: 126 rad/s); without the branch the logarithm stays within 1e-12 up to π − 1e-3 rad.
NEAR_PI_BRANCH = False

#: The inverse kinematics of :mod:`.ur_ik` on CasADi SX scalars (the generated C).
CASADI_OPS = Ops(
    name="casadi",
    cos=ca.cos,
    sin=ca.sin,
    atan2=ca.atan2,
    sqrt=ca.sqrt,
    acos=ca.acos,
    fabs=ca.fabs,
    fmin=ca.fmin,
    fmax=ca.fmax,
    if_else=ca.if_else,
    lt=lambda a, b: a < b,
    le=lambda a, b: a <= b,
    gt=lambda a, b: a > b,
    ceil=ca.ceil,
    cast=lambda x: x,
)


def preview_pose(T_preview: ca.SX, i: int):
    """``(R, p)`` of the ``i``-th pose (0-based) of a 4×4p preview, poses side by side."""
    return se3.split(T_preview[:, 4 * i : 4 * i + 4])


def nik_chain(
    robot: RobotModel, q: ca.SX, T_preview: ca.SX, p: int, damping: float, trig=None, posture=None
) -> list[ca.SX]:
    """``θd(k+1) … θd(k+p)`` of Algorithm 2 lines 4-11, starting at the measured ``q``.

    ``trig``: ``(cos, sin)`` of ``q`` (:func:`~mpci_codegen.dynamics.joint_trig`); those of
    each ``θd`` follow by angle addition from the previous ones and the step.
    ``posture``: ``(k_ns Δt, q_rest)`` of the null-space objective
    (:func:`~mpci_codegen.config.nullspace_for`), or ``None``. A robot with fewer than 6
    joints gets the position-only chain (module docstring).
    """
    rows = task_rows(robot.n)
    trig = trig or joint_trig(robot, q)
    R_prev, p_prev = se3.split(forward_kinematics(robot, q, trig))  # T_d(k) = T_h(k)
    R_theta = R_prev  # the rotation of fk(θd), for the position-only chain
    theta = q
    out = []
    for i in range(p):
        R_i, p_i = preview_pose(T_preview, i)
        if rows == 6:
            twist = se3.log6(*se3.relative(R_prev, p_prev, R_i, p_i), near_pi=NEAR_PI_BRANCH)  # (68), V_b
            jac, R_f = local_jacobian(robot, theta, trig)  # diag(R_1f, R_1f) J_b: the same damped solution
            w_b, v_b = [twist[k] for k in range(3)], [twist[k] for k in range(3, 6)]
            v_a = ca.vertcat(*v3.mul(R_f, w_b), *v3.mul(R_f, v_b))
        else:  # the position only: the displacement in the first joint's axes, R_1f R_0fᵀ Δp
            if i > 0:
                R_theta = se3.split(forward_kinematics(robot, theta, trig))[0]
            jac, R_f = local_jacobian(robot, theta, trig)
            v_a = ca.vertcat(*v3.mul(R_f, v3.mul_t(R_theta, v3.sub(p_i, p_prev))))
            jac = jac[3:, :]  # the rows of the origin's velocity
        if posture is None:
            step = dls_step(jac, v_a, damping)
        else:  # s0 + J†(V − J s0): the task step and s0 on the damped null space
            gain, rest = posture
            s0 = ca.vertcat(*[gain * (float(rest[j]) - theta[j]) for j in range(robot.n)])
            step = s0 + dls_step(jac, v_a - ca.mtimes(jac, s0), damping)
        theta = theta + step  # (69)
        if i + 1 < p:
            trig = shift_trig(trig, step)
        out.append(theta)
        R_prev, p_prev = R_i, p_i
    return out


def ik_chain(geometry, T_now: ca.SX, T_preview: ca.SX, qd_prev: ca.SX, p: int):
    """``θd(k)`` and ``θd(k+1) … θd(k+p)`` by closed-form IK, each nearest the previous.

    Returns ``(theta_now, preview_columns, unreachable)`` where ``unreachable`` counts
    the poses (of the ``p + 1``) with no solution; such a pose keeps the previous ``θd``.
    """
    n = qd_prev.numel()
    prev = [qd_prev[j] for j in range(n)]
    missed = 0.0
    poses = [T_now] + [T_preview[:, 4 * i : 4 * i + 4] for i in range(p)]
    thetas = []
    for T in poses:
        q_i, reached = ik_nearest(geometry, T, prev, CASADI_OPS)
        missed = missed + (1.0 - reached)
        thetas.append(ca.vertcat(*q_i))
        prev = list(q_i)
    return thetas[0], thetas[1:], missed
