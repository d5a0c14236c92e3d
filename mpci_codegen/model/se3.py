"""SE(3) in CasADi SX: inverse, relative pose and the matrix logarithm (Section II-B).

Poses are 4×4 homogeneous transforms ``T = [[R, p], [0, 1]]``; exponential coordinates
are ``S = [ω; v]`` (rotation first, as the paper and Lynch & Park order them) with
``T = exp([S])``. The logarithm is written to stay accurate where the textbook formula
divides zero by zero:

* the angle is ``θ = atan2(‖vee(R − Rᵀ)‖/2, (tr R − 1)/2)``, accurate at tiny angles and
  near π, unlike ``acos``;
* ``ω = θ/(2 sin θ) · vee(R − Rᵀ)``, which with ``θ = atan2(sin θ, cos θ)`` loses nothing
  at tiny angles (consecutive desired poses differ by micro-radians; only θ = 0 needs a
  guard);
* above ``θ = 3`` rad the axis is taken from the symmetric part ``(R + Rᵀ)/2 − cos θ I =
  (1 − cos θ) ω̂ω̂ᵀ`` (its largest column), with the sign of ``vee(R − Rᵀ)``;
* ``v = (I − ½[ω] + β[ω]²) p`` with ``β = (1 − (θ/2) cot(θ/2))/θ²``, the cotangent as
  ``(1 + cos θ)/sin θ`` below π/2 and ``sin θ/(1 − cos θ)`` above, from the values at
  hand (no trigonometric call), and its series
  ``1/12 + θ²/720 + θ⁴/30240`` below ``θ = 1e-2``.

Units: θ and ω in rad, p and v in m.
"""

from __future__ import annotations

import casadi as ca

from . import vec3 as v3

__all__ = ["split", "inverse", "relative", "log6", "pose_of"]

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


def _log3(R, near_pi: bool = True):
    """Rotation logarithm: ``(ω, θ, sin θ, cos θ)`` with ``ω = θ ω̂`` [rad] and ``θ = ‖ω‖`` in [0, π]."""
    vee = [R[2][1] - R[1][2], R[0][2] - R[2][0], R[1][0] - R[0][1]]  # 2 sin θ ω̂
    c = 0.5 * (R[0][0] + R[1][1] + R[2][2] - 1.0)
    s = 0.5 * ca.sqrt(v3.dot(vee, vee))
    theta = ca.atan2(s, c)
    # θ/(2 sin θ) with θ = atan2(s, c) has no cancellation at small angles: only s = 0
    # exactly needs the guard (then vee = 0 and ω = 0).
    omega_general = v3.scale(theta / (2.0 * ca.fmax(s, 1e-30)), vee)
    if not near_pi:
        return omega_general, theta, s, c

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

    use_pi = theta > NEAR_PI
    omega = [ca.if_else(use_pi, omega_pi[i], omega_general[i]) for i in range(3)]
    return omega, theta, s, c


def log6(R, p, near_pi: bool = True):
    """SE(3) logarithm: exponential coordinates ``[ω; v]`` (6×1 SX) of the pose ``(R, p)``.

    ``near_pi=False`` drops the axis-from-symmetric-part branch: the general formula is
    then accurate to about ``1e-16/sin θ`` relative (1e-12 up to ``π − 1e-3`` rad, 1e-9 at
    ``π − 1e-6``), and gives a finite but wrong ω at exactly π. For relative poses that are known to rotate
    little (consecutive desired poses one control period apart).
    """
    omega, theta, s, c = _log3(R, near_pi)
    t2 = theta * theta
    # cot(θ/2) = (1 + cos θ)/sin θ = sin θ/(1 − cos θ): no trigonometric call; each form where
    # its denominator's cancellation cannot hurt (θ ≥ 1e-2 in this branch).
    cot_half = ca.if_else(c > 0.0, (1.0 + c) / ca.fmax(s, 1e-30), s / (1.0 - c))
    beta_exact = (1.0 - 0.5 * theta * cot_half) / ca.fmax(t2, 1e-30)
    beta = ca.if_else(theta < SMALL_BETA, 1.0 / 12.0 + t2 / 720.0 + t2 * t2 / 30240.0, beta_exact)
    w_p = v3.cross(omega, p)
    v = v3.add(v3.sub(p, v3.scale(0.5, w_p)), v3.scale(beta, v3.cross(omega, w_p)))
    return ca.vertcat(*omega, *v)
