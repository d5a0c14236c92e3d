"""Linear solves written out in CasADi SX: nothing is inverted at run time.

:func:`solve_spd` solves a symmetric positive definite system (6×6 by 3×3 blocks, other
sizes by LDLᵀ); :func:`dls_step` is the damped least-squares step ``J† V`` of (69).
"""

from __future__ import annotations

import casadi as ca

from . import vec3 as v3

__all__ = ["solve_spd", "dls_step"]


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
