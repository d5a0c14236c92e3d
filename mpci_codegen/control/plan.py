"""The constrained plan's constants (``docs/constrained.md``), computed once for the C and the reference.

Per joint the plan is ``W_j = (w_j,1 … w_j,m)`` [rad/s²]; its rows are the predicted
positions ``A W_j`` [s²] and velocities ``V W_j`` [s] over ``i = 1…p`` and the accelerations
themselves. One joint's Hessian of the paper's cost (26) is ``H1 = AᵀΓθ²A + Γw²``; the
unconstrained plan is ``W_j = K_W e_j`` with ``e_j`` the preview less the free response
``θ_j + iΔt θ̇_j`` and ``K_W = H1⁻¹AᵀΓθ²`` (its first row is ``joint_mpc``'s gain ``k``).

``K_W`` is computed in exact rationals and ``L⁻ᵀ`` (``H1 = LLᵀ``) by correctly rounded
float operations in a fixed order, so the generated constants are the same bytes on every
machine. The integral's rule while limited and the penalty of the relaxed problem are
design constants here (:data:`BETA`, :data:`GAMMA`, :data:`PENALTY`, :data:`SLACK_WEIGHT`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from fractions import Fraction

import numpy as np

from ..config import ControllerConfig
from ..limit_kinds import RELAXABLE
from .mpc import _solve_exact, a_scalar

__all__ = [
    "BETA",
    "GAMMA",
    "PENALTY",
    "SLACK_WEIGHT",
    "IDENT_LAMBDA",
    "IDENT_V_ON",
    "IDENT_D_MAX",
    "IDENT_SCALE",
    "IDENT_MASS",
    "BRAKE_MARGIN",
    "ident_p0",
    "KINDS",
    "jerk_rows",
    "PlanMatrices",
    "plan_matrices",
]

#: While a limit shapes joint ``j``'s plan, ``κz`` tracks the disturbance at this rate per period.
BETA = 0.2
#: The disturbance estimate's filter rate per period (its value sets ``κz`` when a limit engages).
GAMMA = 0.2
#: The exact penalty's weight per unit of a relaxed limit (rad, rad/s or rad/s²).
PENALTY = 1e6
#: A quadratic weight on the slacks besides, so that the relaxed problem is strictly convex.
SLACK_WEIGHT = 1e-6
#: The identification fed forward (``docs/design/integral-under-damping.md``): the forgetting factor
#: per period, the speed below which it does not update [rad/s], the damping's, the scale's and the
#: payload mass's bounds [N·m·s/rad, 1, kg].
IDENT_LAMBDA, IDENT_V_ON = 0.995, 0.02
IDENT_D_MAX, IDENT_SCALE, IDENT_MASS = 3.0, 0.3, (-0.5, 5.0)
#: The braking rows' margin on the error to the preview [rad] (0.05°): at rest on the reference
#: they are off their bound.
BRAKE_MARGIN = math.radians(0.05)


def ident_p0(n: int) -> np.ndarray:
    """The start of ``P``'s diagonal (``11 + n``): the ten inertial parameters, the scale, each damping."""
    return np.array([4.0] + [0.05] * 3 + [1e-3] * 6 + [0.04] + [4.0] * n)


#: The kinds of row of one joint, in order, and the relaxed problem's slack per kind.
KINDS = RELAXABLE


def jerk_rows(m: int) -> np.ndarray:
    """The jerk rows of one joint, ``m × m``: ``w_1`` (its bound is about the last step's), then ``w_l − w_l−1``."""
    return np.eye(m) - np.eye(m, k=-1)


@dataclass(frozen=True)
class PlanMatrices:
    """One joint's constant matrices of the plan (every joint has the same).

    Attributes:
        A: predicted positions of a unit ``w_l``, ``p × m`` [s²].
        V: predicted velocities of a unit ``w_l``, ``p × m`` [s].
        ib: the free response's ``iΔt``, ``i = 1…p`` [s].
        H1: one joint's Hessian of (26), ``m × m``.
        KW: the unconstrained plan's gain, ``m × p`` [1/s²].
        L1T: ``L⁻ᵀ`` with ``H1 = LLᵀ``, ``m × m``.

    """

    A: np.ndarray
    V: np.ndarray
    ib: np.ndarray
    H1: np.ndarray
    KW: np.ndarray
    L1T: np.ndarray

    @property
    def rows(self) -> np.ndarray:
        """The ``(2p + 2m) × m`` constant rows of one joint: ``A``, ``V``, ``I``, :func:`jerk_rows`."""
        m = self.A.shape[1]
        return np.vstack([self.A, self.V, np.eye(m), jerk_rows(m)])

    @property
    def all_rows(self) -> np.ndarray:
        """Every row of one joint's sparsity, ``(3p + 2m) × m``: :attr:`rows`, the braking rows' (``|A| + |V|``)."""
        return np.vstack([self.rows, np.abs(self.A) + np.abs(self.V)])


def _velocity(p: int, m: int, dt: float) -> np.ndarray:
    v = np.zeros((p, m))
    for col in range(m):
        vel = 0.0
        for i in range(p):
            vel += dt * (1.0 if min(i, m - 1) == col else 0.0)
            v[i, col] = vel
    return v


def _chol_inv_t(h: list[list[float]]) -> list[list[float]]:
    """``L⁻ᵀ`` of ``h = LLᵀ`` by plain float loops (a fixed order of IEEE operations)."""
    size = len(h)
    low = [[0.0] * size for _ in range(size)]
    for i in range(size):
        for j in range(i + 1):
            acc = h[i][j]
            for k in range(j):
                acc -= low[i][k] * low[j][k]
            low[i][j] = math.sqrt(acc) if i == j else acc / low[j][j]
    inv = [[0.0] * size for _ in range(size)]  # L⁻¹, lower triangular
    for col in range(size):
        for i in range(col, size):
            acc = 1.0 if i == col else 0.0
            for k in range(col, i):
                acc -= low[i][k] * inv[k][col]
            inv[i][col] = acc / low[i][i]
    return [[inv[j][i] for j in range(size)] for i in range(size)]


def plan_matrices(cfg: ControllerConfig) -> PlanMatrices:
    """The :class:`PlanMatrices` of a configuration."""
    p, m, dt = cfg.controller.p, cfg.controller.m, cfg.controller.dt
    a_s = a_scalar(p, m)
    d2 = Fraction(dt) ** 2
    a = [[Fraction(a_s[i, j]) * d2 for j in range(m)] for i in range(p)]
    gt2 = [Fraction(float(g)) ** 2 for g in cfg.controller.gamma_theta]
    gw2 = [Fraction(float(g)) ** 2 for g in cfg.controller.gamma_w]
    at_q = [[a[i][j] * gt2[i] for i in range(p)] for j in range(m)]  # AᵀΓθ², m × p
    h = [[sum(at_q[r][i] * a[i][c] for i in range(p)) + (gw2[r] if r == c else 0) for c in range(m)] for r in range(m)]
    kw = _solve_exact(h, at_q)
    h_float = [[float(x) for x in row] for row in h]
    return PlanMatrices(
        A=np.array([[float(x) for x in row] for row in a]),
        V=_velocity(p, m, dt),
        ib=np.array([float(Fraction(dt) * (i + 1)) for i in range(p)]),
        H1=np.array(h_float),
        KW=np.array([[float(x) for x in row] for row in kw]),
        L1T=np.array(_chol_inv_t(h_float)),
    )
