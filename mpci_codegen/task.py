"""Task space to joint space (Section III-B): the desired-pose preview as a joint preview.

MPC-I_NIK (Algorithm 2, eqs (68)-(69)), read as PAPER-NOTES fixes: the chain starts
at the measured pose, ``T_d(k) = fk(θ(k))`` and ``θd(k) = θ(k)``, then for
``i = 1…p``

    V_b(k+i-1) = log(T_d(k+i-1)⁻¹ T_d(k+i))                       (68)
    θd(k+i)    = θd(k+i-1) + J_b(θd(k+i-1))† V_b(k+i-1)            (69)

with the damped least-squares pseudo-inverse ``J† = (JᵀJ + λ²I)⁻¹Jᵀ`` for ``n ≤ 6``
(for the UR's parallel axes the columns share terms that CSE finds in ``JᵀJ``) and the
equal ``Jᵀ(JJᵀ + λ²I)⁻¹`` for ``n > 6`` (the smaller system), solved by an LDLᵀ
factorisation written out in SX: nothing is inverted. ``J_b† V_b`` is computed as
``J_1† (diag(R, R) V_b)`` with ``J_1 = diag(R, R) J_b`` the Jacobian in the axes of the
first joint's moving frame (:func:`~mpci_codegen.dynamics.local_jacobian`, ``R`` the
end-effector's rotation in that frame): the rotation is orthogonal, so the damped
solution is the same, and in those axes the Jacobian has many exact zeros (for the UR5,
12 of 36 entries, and 4 more are ±1), for fewer operations (4,417 → 3,808 for the
default ``task_nik``).

MPC-I_IK (eq (65)): every ``θd`` is a closed-form UR inverse kinematics solution
(:mod:`mpci_codegen.ur_ik`), the one nearest the previous ``θd`` in the chain.

Units: θ in rad, poses in m, V_b in rad and m (per control period).
"""

from __future__ import annotations

import casadi as ca

from . import se3
from . import vec3 as v3
from .dynamics import forward_kinematics, joint_trig, local_jacobian, shift_trig
from .robot import RobotModel

__all__ = ["solve_spd", "dls_step", "nik_chain", "ik_chain", "preview_pose", "NEAR_PI_BRANCH"]

#: Whether (68)'s logarithm keeps its near-π branch. Consecutive desired poses are one
#: control period apart, so their relative rotation is far from π (π rad in 25 ms is
#: 126 rad/s); without the branch the logarithm stays within 1e-12 up to π − 1e-3 rad.
NEAR_PI_BRANCH = False


def _adjugate3(a):
    """Adjugate and determinant of a symmetric 3×3 (lists of SX)."""
    c00 = a[1][1] * a[2][2] - a[1][2] * a[1][2]
    c01 = a[0][2] * a[1][2] - a[0][1] * a[2][2]
    c02 = a[0][1] * a[1][2] - a[0][2] * a[1][1]
    c11 = a[0][0] * a[2][2] - a[0][2] * a[0][2]
    c12 = a[0][1] * a[0][2] - a[0][0] * a[1][2]
    c22 = a[0][0] * a[1][1] - a[0][1] * a[0][1]
    return [[c00, c01, c02], [c01, c11, c12], [c02, c12, c22]], a[0][0] * c00 + a[0][1] * c01 + a[0][2] * c02


def _solve_spd6(a, b):
    """``a x = b`` for a 6×6 SPD ``a`` by 3×3 blocks: ``P = a[:3, :3]`` and its Schur complement.

    Both blocks are SPD, with eigenvalues within those of ``a`` (Cauchy interlacing), and
    each is solved by its adjugate and determinant: two divisions, and a dependency chain
    some three times shorter than LDLᵀ's six pivots one after another.
    """
    P = [row[:3] for row in a[:3]]
    Q = [row[3:] for row in a[:3]]
    adj_p, det_p = _adjugate3(P)
    r_p = 1.0 / det_p
    X = [v3.scale(r_p, row) for row in v3.matmul(adj_p, Q)]  # P⁻¹Q
    QtX = v3.matmul_t(Q, X)
    S = [[a[3 + i][3 + j] - QtX[i][j] for j in range(3)] for i in range(3)]
    S = [[S[min(i, j)][max(i, j)] for j in range(3)] for i in range(3)]  # symmetric: one triangle
    u = v3.scale(r_p, v3.mul(adj_p, b[:3]))  # P⁻¹b₁
    b2 = v3.sub(b[3:], v3.mul_t(Q, u))
    adj_s, det_s = _adjugate3(S)
    x2 = v3.scale(1.0 / det_s, v3.mul(adj_s, b2))
    return v3.sub(u, v3.mul(X, x2)) + x2


def solve_spd(a, b):
    """Solve ``a x = b`` for a symmetric positive definite ``a`` (lists of SX).

    6×6 by 3×3 blocks (:func:`_solve_spd6`), any other size by LDLᵀ.
    """
    n = len(b)
    if n == 6:
        return _solve_spd6(a, b)
    low = [[0.0] * n for _ in range(n)]
    diag = [0.0] * n
    for j in range(n):
        diag[j] = a[j][j] - sum(low[j][k] * low[j][k] * diag[k] for k in range(j))
        for i in range(j + 1, n):
            low[i][j] = (a[i][j] - sum(low[i][k] * low[j][k] * diag[k] for k in range(j))) / diag[j]
    y = [0.0] * n
    for i in range(n):
        y[i] = b[i] - sum(low[i][k] * y[k] for k in range(i))
    x = [0.0] * n
    for i in reversed(range(n)):
        x[i] = y[i] / diag[i] - sum(low[k][i] * x[k] for k in range(i + 1, n))
    return x


def dls_step(jac: ca.SX, twist: ca.SX, damping: float) -> ca.SX:
    """``J† V`` with the damped pseudo-inverse of a 6×n Jacobian (n×1 SX) [rad]."""
    rows, n = jac.shape
    lam2 = damping * damping
    J = [[jac[r, c] for c in range(n)] for r in range(rows)]
    V = [twist[r] for r in range(rows)]
    if n > rows:  # J† V = Jᵀ (J Jᵀ + λ² I)⁻¹ V, the smaller system for a redundant arm
        a = [
            [sum(J[r][k] * J[c][k] for k in range(n)) + (lam2 if r == c else 0.0) for c in range(rows)]
            for r in range(rows)
        ]
        y = solve_spd(a, V)
        return ca.vertcat(*[sum(J[r][c] * y[r] for r in range(rows)) for c in range(n)])
    a = [[sum(J[k][r] * J[k][c] for k in range(rows)) + (lam2 if r == c else 0.0) for c in range(n)] for r in range(n)]
    jt_v = [sum(J[k][c] * V[k] for k in range(rows)) for c in range(n)]
    return ca.vertcat(*solve_spd(a, jt_v))


def preview_pose(T_preview: ca.SX, i: int):
    """``(R, p)`` of the ``i``-th pose (0-based) of a 4×4p preview, poses side by side."""
    return se3.split(T_preview[:, 4 * i : 4 * i + 4])


def nik_chain(robot: RobotModel, q: ca.SX, T_preview: ca.SX, p: int, damping: float, trig=None) -> list[ca.SX]:
    """``θd(k+1) … θd(k+p)`` of Algorithm 2 lines 4-11, starting at the measured ``q``.

    ``trig``: ``(cos, sin)`` of ``q`` (:func:`~mpci_codegen.dynamics.joint_trig`); those of
    each ``θd`` follow by angle addition from the previous ones and the step.
    """
    trig = trig or joint_trig(robot, q)
    R_prev, p_prev = se3.split(forward_kinematics(robot, q, trig))  # T_d(k) = T_h(k)
    theta = q
    out = []
    for i in range(p):
        R_i, p_i = preview_pose(T_preview, i)
        twist = se3.log6(*se3.relative(R_prev, p_prev, R_i, p_i), near_pi=NEAR_PI_BRANCH)  # (68), V_b
        jac, R_f = local_jacobian(robot, theta, trig)  # diag(R_1f, R_1f) J_b: the same damped solution
        v_a = ca.vertcat(*v3.mul(R_f, [twist[k] for k in range(3)]), *v3.mul(R_f, [twist[k] for k in range(3, 6)]))
        step = dls_step(jac, v_a, damping)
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
    from .ur_ik import CASADI_OPS, ik_nearest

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
