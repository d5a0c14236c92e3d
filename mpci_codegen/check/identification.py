"""The NumPy reference of the constrained laws' identification: what the model lacks, fed forward as torque.

Recursive least squares over the whole arm (``docs/design/integral-under-damping.md``). ``ϑ``
(``11 + n``): the change of the last body's ten inertial parameters (Pinocchio's order ``m, mc,
I`` about the joint: a payload at the flange) [kg, kg·m, kg·m²], the scale of the model's whole
inverse dynamics less one [1], and each joint's viscous coefficient ``D_j`` [N·m·s/rad]. Over
the last period, the torque held: ``y = τ_applied − RNEA(θ̄, v̄, ā)`` and
``Φ = [Y_last(θ̄, v̄, ā), RNEA(θ̄, v̄, ā), diag(v̄)]`` (``θ̄`` the mid position, ``v̄ = Δθ/Δt``,
``ā = Δθ̇/Δt``), so that ``y = Φϑ``. A row-by-row update with forgetting
:data:`~mpci_codegen.control.plan.IDENT_LAMBDA` where ``max |v̄| ≥``
:data:`~mpci_codegen.control.plan.IDENT_V_ON`; ``P``'s diagonal kept at most its start
(:func:`~mpci_codegen.control.plan.ident_p0`: no wind-up); ``D_j``, the scale and the mass
clamped to their bounds. The state is :data:`~mpci_codegen.laws.IDENT_STATE`'s, the generated
C's ``ident``.
"""

from __future__ import annotations

import numpy as np

from ..control.plan import IDENT_D_MAX, IDENT_LAMBDA, IDENT_MASS, IDENT_SCALE, IDENT_V_ON, ident_p0

__all__ = ["Identification"]


class Identification:
    """The estimator over a :class:`~mpci_codegen.check.reference.Reference` (see the module docstring)."""

    def __init__(self, ref):
        self.ref, self.n = ref, ref.n
        self.k = 11 + ref.n
        self.p0 = ident_p0(ref.n)
        self.reset()

    def reset(self) -> None:
        """No estimate (``ϑ = 0``), ``P`` at its start, no last step."""
        self.theta = np.zeros(self.k)
        self.P = np.diag(self.p0)
        self.prev = None  # (θ, θ̇, τ applied) of the last step

    def state(self) -> np.ndarray:
        """The flat state (``ident``): ``ϑ``, ``P`` column-major, the last step's θ, θ̇, τ, started."""
        prev = self.prev if self.prev is not None else (np.zeros(self.n),) * 3
        flag = [0.0 if self.prev is None else 1.0]
        return np.concatenate([self.theta, self.P.ravel(order="F"), *prev, flag])

    def load(self, state) -> None:
        """Set the state from a flat ``ident`` (zeros, or ``started`` 0: the first step)."""
        s = np.asarray(state, dtype=float).ravel()
        k, n = self.k, self.n
        if s[-1] == 0:
            self.reset()
            return
        self.theta = s[:k].copy()
        self.P = s[k : k + k * k].reshape(k, k, order="F").copy()
        base = k + k * k
        self.prev = (
            s[base : base + n].copy(),
            s[base + n : base + 2 * n].copy(),
            s[base + 2 * n : base + 3 * n].copy(),
        )

    def regressor(self, q, v, a) -> np.ndarray:
        """``Φ(θ, θ̇, θ̈)``, ``n × (11 + n)``: the last body's columns, the model's torque, ``diag(θ̇)``."""
        y, tau, _ = self.ref.ident_terms(q, v, a)
        return np.column_stack([y, tau, np.diag(v)])

    def torque(self, q, dq, a) -> np.ndarray:
        """The estimate's torque ``Φ(θ, θ̇, θ̈)ϑ`` [N·m]."""
        return self.regressor(q, dq, a) @ self.theta

    def update(self, q, dq, dt: float) -> np.ndarray:
        """One step on the last period ``[k−1, k]``; returns the change of the ``D_j`` [N·m·s/rad]."""
        if self.prev is None:
            return np.zeros(self.n)
        q0, dq0, tau = self.prev
        vbar = (q - q0) / dt
        if not np.max(np.abs(vbar)) >= IDENT_V_ON:
            return np.zeros(self.n)
        qbar, abar = 0.5 * (q + q0), (dq - dq0) / dt
        phi = self.regressor(qbar, vbar, abar)
        y = tau - self.ref._rnea(qbar, vbar, abar)
        th, P = self.theta.copy(), self.P.copy()
        for i in range(self.n):
            pf = P @ phi[i]
            gain = pf / (1.0 + phi[i] @ pf)
            th = th + gain * (y[i] - phi[i] @ th)
            P = P - np.outer(gain, pf)
        P = P / IDENT_LAMBDA
        P = 0.5 * (P + P.T)
        scale = np.maximum(np.sqrt(np.maximum(np.diag(P), 1e-300) / self.p0), 1.0)
        self.P = P / np.outer(scale, scale)
        th[11:] = np.clip(th[11:], 0.0, IDENT_D_MAX)
        th[10] = np.clip(th[10], -IDENT_SCALE, IDENT_SCALE)
        th[0] = np.clip(th[0], *IDENT_MASS)
        change = th[11:] - self.theta[11:]
        self.theta = th
        return change
