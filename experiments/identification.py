"""The braking rows: a candidate change of the constrained plan (NumPy only), and the study's controllers.

The identification fed forward is the constrained laws' own
(:class:`~mpci_codegen.check.identification.Identification`, in the generated C); the braking rows
of :class:`Braking` are not in the C yet. :func:`controller` builds the laws the study
(``identification_study.py``) compares: the rule alone (``identify=False``), with the braking
rows, the identification, both.
"""

from __future__ import annotations

import numpy as np

from mpci_codegen.check.plan_reference import ConstrainedMPCI, ConstrainedReference

__all__ = ["Braking", "BrakingReference", "controller"]


def controller(ref, limits, identify: bool, braking: bool) -> ConstrainedMPCI:
    """Constrained MPC-I under ``limits``: ``past`` on the identification (``identify``), braking rows (``braking``)."""
    plan = BrakingReference(ref) if braking else ConstrainedReference(ref)
    return ConstrainedMPCI(plan, limits, identify=identify)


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
