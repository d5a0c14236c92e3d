"""SE(3) in CasADi SX: inverse, relative pose and the matrix logarithm (Section II-B).

Poses are 4×4 homogeneous transforms ``T = [[R, p], [0, 1]]``; exponential coordinates
are ``S = [ω; v]`` (rotation first, as the paper and Lynch & Park order them) with
``T = exp([S])``. The logarithm is written to stay accurate where the textbook formula
divides zero by zero:

* the angle is ``θ = atan2(‖vee(R − Rᵀ)‖/2, (tr R − 1)/2)``, accurate at tiny angles and
  near π, unlike ``acos``;
* ``ω = θ/(2 sin θ) · vee(R − Rᵀ)`` with the series ``½(1 + θ²/6 + 7θ⁴/360)`` below
  ``θ = 1e-4`` (consecutive desired poses differ by micro-radians);
* above ``θ = 3`` rad the axis is taken from the symmetric part ``(R + Rᵀ)/2 − cos θ I =
  (1 − cos θ) ω̂ω̂ᵀ`` (its largest column), with the sign of ``vee(R − Rᵀ)``;
* ``v = (I − ½[ω] + β[ω]²) p`` with ``β = (1 − (θ/2) cot(θ/2))/θ²`` and its series
  ``1/12 + θ²/720 + θ⁴/30240`` below ``θ = 1e-2``.

Units: θ and ω in rad, p and v in m.
"""

from __future__ import annotations

import casadi as ca

from . import vec3 as v3

__all__ = ["split", "inverse", "relative", "log6", "log3", "pose_of"]

SMALL_OMEGA = 1e-4  # rad: below, θ/(2 sin θ) by its series
SMALL_BETA = 1e-2  # rad: below, β(θ) by its series
NEAR_PI = 3.0  # rad: above, the rotation axis from the symmetric part


def split(T):
    """``(R, p)`` of a 4×4 SX (or nested list) pose, as lists of scalars."""
    return [[T[r, c] if hasattr(T, "shape") else T[r][c] for c in range(3)] for r in range(3)], [
        T[r, 3] if hasattr(T, "shape") else T[r][3] for r in range(3)
    ]


def pose_of(R, p) -> ca.SX:
    """The 4×4 SX pose of a rotation and a position."""
    rows = [R[r] + [p[r]] for r in range(3)] + [[0.0, 0.0, 0.0, 1.0]]
    return ca.vertcat(*[ca.horzcat(*row) for row in rows])


def inverse(R, p):
    """``T⁻¹ = [[Rᵀ, −Rᵀp], [0, 1]]`` without a general matrix inverse."""
    return v3.transpose(R), v3.scale(-1.0, v3.mul_t(R, p))


def relative(Ra, pa, Rb, pb):
    """``T_a⁻¹ T_b = [[R_aᵀ R_b, R_aᵀ (p_b − p_a)], [0, 1]]``."""
    return v3.matmul_t(Ra, Rb), v3.mul_t(Ra, v3.sub(pb, pa))


def log3(R):
    """Rotation logarithm: ``(ω, θ)`` with ``ω = θ ω̂`` [rad] and ``θ = ‖ω‖`` in [0, π]."""
    vee = [R[2][1] - R[1][2], R[0][2] - R[2][0], R[1][0] - R[0][1]]  # 2 sin θ ω̂
    c = 0.5 * (R[0][0] + R[1][1] + R[2][2] - 1.0)
    s = 0.5 * ca.sqrt(v3.dot(vee, vee))
    theta = ca.atan2(s, c)
    t2 = theta * theta
    alpha = ca.if_else(theta < SMALL_OMEGA, 0.5 + t2 / 12.0 + 7.0 * t2 * t2 / 720.0, theta / (2.0 * s))
    omega_general = v3.scale(alpha, vee)

    # Near π: (R + Rᵀ)/2 − c I = (1 − c) ω̂ ω̂ᵀ; take its column with the largest diagonal.
    one_c = 1.0 - c
    b = [[0.5 * (R[i][j] + R[j][i]) - (c if i == j else 0.0) for j in range(3)] for i in range(3)]
    cols = []
    for k in range(3):
        norm = ca.sqrt(ca.fmax(b[k][k] * one_c, 1e-30))  # a guard representable in float too
        cols.append([b[i][k] / norm for i in range(3)])
    pick01 = ca.if_else(b[0][0] >= b[1][1], 1.0, 0.0)
    best01 = [ca.if_else(pick01, cols[0][i], cols[1][i]) for i in range(3)]
    d01 = ca.if_else(pick01, b[0][0], b[1][1])
    axis = [ca.if_else(d01 >= b[2][2], best01[i], cols[2][i]) for i in range(3)]
    sign = ca.if_else(v3.dot(axis, vee) < 0.0, -1.0, 1.0)
    omega_pi = v3.scale(sign * theta, axis)

    near_pi = theta > NEAR_PI
    omega = [ca.if_else(near_pi, omega_pi[i], omega_general[i]) for i in range(3)]
    return omega, theta


def log6(R, p):
    """SE(3) logarithm: exponential coordinates ``[ω; v]`` (6×1 SX) of the pose ``(R, p)``."""
    omega, theta = log3(R)
    t2 = theta * theta
    half = 0.5 * theta
    beta_exact = (1.0 - half * ca.cos(half) / ca.sin(half)) / ca.fmax(t2, 1e-30)
    beta = ca.if_else(theta < SMALL_BETA, 1.0 / 12.0 + t2 / 720.0 + t2 * t2 / 30240.0, beta_exact)
    w_p = v3.cross(omega, p)
    v = v3.add(v3.sub(p, v3.scale(0.5, w_p)), v3.scale(beta, v3.cross(omega, w_p)))
    return ca.vertcat(*omega, *v)
