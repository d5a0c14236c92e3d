"""Constrained MPC-I with the unmodelled dynamics identified and fed forward (a candidate design, NumPy only).

The integral's rules under limits act on ``z`` alone, and with damping or payload inertia large
against the model they can only shorten the lag of the compensation
(``docs/design/integral-under-damping.md``). This candidate identifies what the model lacks and
feeds it forward as torque, the rule ``past`` kept on top: adaptive computed torque inside the
constrained plan. :class:`Identification` is the estimator, :class:`IdentifiedMPCI` the
controller (:class:`~mpci_codegen.check.plan_reference.ConstrainedMPCI` with the estimate's
torque added to its torque and to its torque rows). The generated C does not implement it.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from mpci_codegen.check.plan_reference import ConstrainedMPCI, ConstrainedReference

__all__ = [
    "Identification",
    "IdentifiedReference",
    "IdentifiedMPCI",
    "Braking",
    "BrakingReference",
    "IdentifiedBrakingReference",
]


class Identification:
    """Recursive least squares of the unmodelled dynamics over the whole arm.

    ``ϑ`` (``11 + n``): the change of the last body's ten inertial parameters (Pinocchio's order
    ``m, mc, I`` about the joint: a payload at the flange) [kg, kg·m, kg·m²], the scale of the
    model's whole inverse dynamics less one [1], and each joint's viscous coefficient ``D_j``
    [N·m·s/rad]. Over the last period, the torque held: ``y = τ_applied − RNEA(θ̄, v̄, ā)`` and
    ``Φ = [Y_last(θ̄, v̄, ā), RNEA(θ̄, v̄, ā), diag(v̄)]`` with ``θ̄`` the mid position, ``v̄ = Δθ/Δt``,
    ``ā = Δθ̇/Δt``, so that ``y = Φϑ``. A row-by-row update with forgetting ``lam`` where
    ``max |v̄| ≥ v_on`` [rad/s]; ``P``'s diagonal kept at most its start (no wind-up); ``D_j`` in
    ``[0, d_max]``, the scale in ±0.3, the payload's mass in [−0.5, 5] kg.
    """

    #: The start of ``P``'s diagonal for the ten inertial parameters and the scale (then 4.0 per ``D_j``).
    P0 = np.array([4.0] + [0.05] * 3 + [1e-3] * 6 + [0.04])

    def __init__(self, ref, lam: float = 0.995, v_on: float = 0.02, d_max: float = 3.0):
        self.model, self.lam, self.v_on, self.d_max = ref._model, lam, v_on, d_max
        self.data = self.model.createData()
        self.n = ref.n
        self.p0 = np.concatenate([self.P0, np.full(self.n, 4.0)])
        self.reset()

    def reset(self) -> None:
        """No estimate (``ϑ = 0``), ``P`` at its start, no last period."""
        self.theta = np.zeros(11 + self.n)
        self.P = np.diag(self.p0)
        self.prev = None  # (θ, θ̇, τ applied) of the last step

    def regressor(self, q, v, a) -> np.ndarray:
        """``Φ(θ, θ̇, θ̈)``, ``n × (11 + n)`` (see the class docstring)."""
        k = 10 * (self.model.njoints - 2)  # the last body's columns
        y = pin.computeJointTorqueRegressor(self.model, self.data, q, v, a)[:, k : k + 10]
        return np.column_stack([y, pin.rnea(self.model, self.data, q, v, a), np.diag(v)])

    def torque(self, q, dq, a) -> np.ndarray:
        """The estimate's torque ``Φ(θ, θ̇, θ̈)ϑ`` [N·m]."""
        return self.regressor(q, dq, a) @ self.theta

    def update(self, q, dq, dt: float) -> np.ndarray:
        """One step on the last period ``[k−1, k]``; returns the change of the ``D_j`` [N·m·s/rad]."""
        if self.prev is None:
            return np.zeros(self.n)
        q0, dq0, tau = self.prev
        vbar = (q - q0) / dt
        if np.max(np.abs(vbar)) < self.v_on:
            return np.zeros(self.n)
        qbar, abar = 0.5 * (q + q0), (dq - dq0) / dt
        phi = self.regressor(qbar, vbar, abar)
        y = tau - pin.rnea(self.model, self.data, qbar, vbar, abar)
        th, P = self.theta.copy(), self.P
        for i in range(self.n):
            pf = P @ phi[i]
            gain = pf / (1.0 + phi[i] @ pf)
            th = th + gain * (y[i] - phi[i] @ th)
            P = P - np.outer(gain, pf)
        P = P / self.lam
        P = 0.5 * (P + P.T)
        scale = np.maximum(np.sqrt(np.maximum(np.diag(P), 1e-300) / self.p0), 1.0)
        self.P = P / np.outer(scale, scale)
        th[11:] = np.clip(th[11:], 0.0, self.d_max)
        th[10] = np.clip(th[10], -0.3, 0.3)
        th[0] = np.clip(th[0], -0.5, 5.0)
        change = th[11:] - self.theta[11:]
        self.theta = th
        return change


class IdentifiedReference(ConstrainedReference):
    """The constrained plan with the estimate's torque in its torque rows (at the rows' state, no acceleration part)."""

    def __init__(self, reference, identification: Identification, solver=None):
        super().__init__(reference, solver)
        self.identification = identification

    def torque_rows(self, q, dq, qd_preview, z_next):
        """``(M, h + Φ(θ_l, θ̇_l, 0)ϑ)`` at :meth:`linearisation`'s state."""
        ql, dql = self.linearisation(q, dq, qd_preview, z_next)
        mass, bias = self.ref.dynamics(ql, dql)
        return mass, bias + self.identification.torque(ql, dql, np.zeros(self.n))


class IdentifiedMPCI(ConstrainedMPCI):
    """Constrained MPC-I, the rule ``past`` on top of the identified dynamics fed forward.

    Per step: :meth:`Identification.update` on the last period; on the joints the last plan
    limited, the change of the damping estimate moved out of the compensation
    (``δ = M⁻¹(ΔD̂ ⊙ θ̇)``: ``z −= δ/κ``, ``d̂ += δ``; the rule had been tracking that term, and
    moved on every joint it empties MPC-I's integral where no limit held); then the step of
    :class:`ConstrainedMPCI` with the torque ``RNEA + Φ(θ_h, θ̇_h, w_1 + κz⁺)ϑ`` at the half-step
    state and the torque rows of :class:`IdentifiedReference` (with ``braking``, and the rows of
    :class:`Braking`).
    """

    def __init__(self, reference, limits, rule=None, law: str = "joint_mpci_qp", braking: bool = False, **options):
        self.identification = Identification(reference, **options)
        plan = IdentifiedBrakingReference if braking else IdentifiedReference
        super().__init__(plan(reference, self.identification), limits, rule, law)

    def reset(self) -> None:
        """:meth:`ConstrainedMPCI.reset`, and no estimate."""
        super().reset()
        self.identification.reset()

    def _torque(self, q, dq, w) -> np.ndarray:
        return super()._torque(q, dq, w) + self.identification.torque(*self.ref.torque_state(q, dq, w), w)

    def _plan_step(self, q, dq, qd_now, preview):
        change = self.identification.update(q, dq, self.dt)
        if np.any(change != 0.0):
            mass, _ = self.ref.dynamics(q, dq)
            moved = np.where(self.limited & self.started, np.linalg.solve(mass, change * dq), 0.0)
            self.z = self.z - moved / self.cref.kappa
            self.d_hat = self.d_hat + moved
        tau, clipped = super()._plan_step(q, dq, qd_now, preview)
        self.identification.prev = (q.copy(), dq.copy(), clipped.copy())
        return tau, clipped


class Braking:
    """Rows that keep the plan from passing the reference where it could not stop in time (a mixin of the reference).

    The horizon (``pΔt`` = 0.125 s) is shorter than the time to brake from ``v_max`` at ``a_max``
    (0.15 s at 0.9 rad/s and 6 rad/s²): coming in at ``v_max`` behind a reference that has
    stopped, the plan sees too late that it must brake. At every ``i = 1…p``, with
    ``s = sign(θd(k+p) − θ)``, the error to the preview ``e_i = s(θd(k+i) − θ − iΔtθ̇ − A_iW) + δ``
    and the speed relative to the preview's ``r_i = s(θ̇ + V_iW − v̂d_i)`` (``v̂d_i`` its backward
    difference), braking at ``a_max`` must not pass the preview, ``r_i² ≤ 2a_max e_i``, by its
    chord on ``[0, v_max]``: ``v_max r_i ≤ 2a_max e_i`` (inside the exact set). Each bound is at
    least what full braking ``W = −s a_max`` gives (the rows never make the plan infeasible);
    ``δ`` = 0.05° keeps the rows off their bound at rest on the reference.
    """

    margin = float(np.radians(0.05))

    def extra_rows(self, q, dq, theta_d, v_max, a_max) -> list:
        """The rows of one joint (see the class docstring)."""
        dt = self.ref.cfg.controller.dt
        s = np.sign(theta_d[-1] - q)
        if not np.isfinite(a_max) or s == 0:
            return []
        vd = np.diff(np.concatenate([[theta_d[0]], theta_d])) / dt
        vd[0] = vd[1] if self.p > 1 else 0.0  # no θd(k) here: the next difference
        vm = v_max if np.isfinite(v_max) else a_max * self.p * dt
        out = []
        for i in range(self.p):
            r_c, r_w = s * (dq - vd[i]), s * self.V[i]
            e_c, e_w = s * (theta_d[i] - q - self.I_b[i] * dq) + self.margin, -s * self.A[i]
            block = (vm * r_w - 2.0 * a_max * e_w)[None, :]
            upper = np.array([-vm * r_c + 2.0 * a_max * e_c])
            out.append((block, np.maximum(upper, block @ np.full(self.m, -s * a_max))))
        return out


class BrakingReference(Braking, ConstrainedReference):
    """The constrained plan with the braking rows of :class:`Braking`."""


class IdentifiedBrakingReference(Braking, IdentifiedReference):
    """The identified design's plan with the braking rows of :class:`Braking`."""
