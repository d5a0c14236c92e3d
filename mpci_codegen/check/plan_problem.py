"""The constrained plan's problem and solution as the reference states them: QP, RateStart, Plan.

:mod:`~mpci_codegen.check.plan_reference` builds and solves them (``docs/constrained.md``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..control.plan import KINDS, PENALTY, SLACK_WEIGHT

__all__ = ["VIOLATION_KINDS", "QP", "RateStart", "Plan"]

#: The kinds of limit of :meth:`QP.violation`: the relaxed ones, then the hard torque rows (their
#: bounds are ``τ_max`` and the torque rate's band together, :class:`RateStart`).
VIOLATION_KINDS = (*KINDS, "torque")


@dataclass(frozen=True)
class QP:
    """One step's problem: minimise ``½ xᵀHx + fᵀx`` subject to ``lower ≤ C x ≤ upper``, ``x = vec(W)``.

    ``x`` is joint-major (``x[j*m + l] = w_j,l+1``). ``kinds`` names each row (``"position"``,
    ``"velocity"``, ``"acceleration"``, ``"jerk"``, ``"torque"``) and ``joints`` the joint it
    limits (for a torque row, the joint whose torque it is); ``start``: the step's
    :class:`RateStart`, whose ``rate`` says which torque rows' bounds are the torque rate's band.
    """

    H: np.ndarray
    f: np.ndarray
    C: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    kinds: np.ndarray
    joints: np.ndarray
    start: RateStart

    def cost(self, x: np.ndarray) -> float:
        """The paper's cost (26) of ``x`` less its constant: ``½ xᵀHx + fᵀx``."""
        return float(0.5 * x @ self.H @ x + self.f @ x)

    def penalised(self, x: np.ndarray, n: int) -> float:
        """The relaxed problem's objective at ``x``: ``cost + ρ Σ s + ½ε‖s‖²``, ``s`` the slacks ``x`` needs.

        ``s`` is :meth:`violation` of the kinds a slack widens (not the torque rows); ``ρ`` =
        :data:`PENALTY`, ``ε`` = :data:`SLACK_WEIGHT` (:meth:`ConstrainedReference._relaxed`).
        """
        s = self.violation(x, n)[:, : len(KINDS)]
        return self.cost(x) + PENALTY * float(s.sum()) + 0.5 * SLACK_WEIGHT * float((s * s).sum())

    def violation(self, x: np.ndarray, n: int) -> np.ndarray:
        """How far ``x`` is beyond each joint's limits of each kind, ``n × 5`` in :data:`VIOLATION_KINDS`' order.

        Per joint and kind the largest ``lower − Cx`` or ``Cx − upper`` over its rows, 0 where
        they hold [rad, rad/s, rad/s², rad/s², N·m]: what a relaxed plan's slacks are at the optimum.
        """
        cx = self.C @ x
        over = np.maximum(np.maximum(self.lower - cx, cx - self.upper), 0.0)
        out = np.zeros((n, len(VIOLATION_KINDS)))
        for kind_index, kind in enumerate(VIOLATION_KINDS):
            rows = self.kinds == kind
            np.maximum.at(out[:, kind_index], self.joints[rows], over[rows])
        return out

    def at_bounds(self, x: np.ndarray, rel: float = 1e-9) -> tuple[np.ndarray, np.ndarray]:
        """Rows at their lower and at their upper bound at ``x`` (within ``rel`` relative)."""
        cx = self.C @ x
        tol = rel * (1.0 + np.abs(cx))
        return cx <= self.lower + tol, cx >= self.upper - tol


@dataclass(frozen=True)
class RateStart:
    """Where one step's rate limits start (``docs/constrained.md``), the C's ``qp_start``.

    Attributes:
        w_last: each joint's last first planned acceleration ``w_1(k−1)``, 0 before its first step
            [rad/s²]: the first jerk row is ``|w_1 − w_last| ≤ j_max Δt``.
        tau_lo, tau_hi: the torque rows' bounds on the torque the motors produce: ``±τ_max``
            and the band ``robot(θ, θ̇) + τ_last ± τ̇_max Δt`` of the command [N·m].
        rate: bit 0 (1) where ``tau_hi`` (``tau_lo``) is the band's.
        centre: the band's centre, ``robot(θ, θ̇) + τ_last`` [N·m].

    """

    w_last: np.ndarray
    tau_lo: np.ndarray
    tau_hi: np.ndarray
    rate: np.ndarray
    centre: np.ndarray


@dataclass(frozen=True)
class Plan:
    """The solution of one constrained plan.

    Attributes:
        W: the optimal accelerations, ``n × m`` (column ``l`` = step ``l``) [rad/s²].
        w: the commanded acceleration ``W[:, 0] + κ z⁺`` [rad/s²].
        relaxed: the position, velocity or acceleration rows could not all hold.
        active: which kinds of limit are active at the optimum, of :data:`~mpci_codegen.limit_kinds.LIMIT_KINDS`'
            names (``"torque_rate"`` where a torque row is at the rate's band).
        iterations: the solver's iterations on the hard problem.
        limited: per joint, whether one of its position, velocity or acceleration rows is active.
        torque_side: per joint, +1 (-1) where its torque is at the upper (lower) limit, else 0.
        dual: the multipliers of the rows of :meth:`ConstrainedReference.problem` (negative at
            an active lower bound, positive at an active upper bound); ``None`` when relaxed
            or from another solver than DAQP.
        qp: the problem this plan solves (:meth:`ConstrainedReference.problem`).

    """

    W: np.ndarray
    w: np.ndarray
    relaxed: bool
    active: frozenset
    iterations: int
    limited: np.ndarray
    torque_side: np.ndarray
    dual: np.ndarray | None
    qp: QP
