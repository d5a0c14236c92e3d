"""The braking rows of the constrained plan (``[limits] braking``), in NumPy: the generated C's reference.

The horizon (``pΔt`` = 0.125 s on the UR5) is shorter than the time to brake from ``v_max`` at
``a_max`` (0.15 s at 0.9 rad/s and 6 rad/s²): coming in at ``v_max`` behind a reference that has
stopped, the plan would see too late that it must brake. At every ``i = 1…p``, with
``s = sign(θd(k+p) − θ)``, the error to the preview ``e_i = s(θd(k+i) − θ − iΔtθ̇ − A_iW) + δ``
and the speed relative to the preview's ``r_i = s(θ̇ + V_iW − v̂d_i)`` (``v̂d_i`` its backward
difference, ``v̂d_1 = v̂d_2``), braking at ``a_max`` must not pass the preview, ``r_i² ≤ 2a_max e_i``,
by its chord on ``[0, v_m]``: ``v_m r_i ≤ 2a_max e_i`` (inside the exact set; ``v_m = v_max``, or
``a_max pΔt`` where there is no speed limit). Each bound is at least the row's value at the plan
that slows the joint to rest at ``a_max`` (:func:`rest_plan`), which holds the speed and
acceleration rows too wherever ``|θ̇| ≤ v_max``: so the rows never make a joint's plan infeasible
where it was not already; ``δ`` =
:data:`~mpci_codegen.control.plan.BRAKE_MARGIN`. None where ``a_max`` is infinite or the joint
is at the preview's end. They count as velocity rows (``docs/design/integral-under-damping.md``).
"""

from __future__ import annotations

import numpy as np

from ..control.plan import BRAKE_MARGIN

__all__ = ["braking_rows", "rest_plan"]


def rest_plan(dq: float, a_max: float, m: int, dt: float) -> np.ndarray:
    """The plan ``W`` [rad/s²] that slows a joint at speed ``dq`` [rad/s] to rest at ``a_max`` and holds it.

    ``w_l = −sign(v_l) min(a_max, |v_l|/Δt)`` for ``l < m`` (``v_l`` the speed before step ``l``)
    and ``w_m = 0``, the one held beyond ``m``: the speed's magnitude never grows.
    """
    w, v = np.zeros(m), float(dq)
    for col in range(m - 1):
        w[col] = -np.sign(v) * min(a_max, abs(v) / dt)
        v += dt * w[col]
    return w


def braking_rows(q, dq, theta_d, v_max, a_max, A, V, ib, dt) -> list:
    """One joint's braking rows, ``[(block (1 × m), upper (1))]``: ``block @ W_j ≤ upper``.

    ``q``, ``dq``: the joint's state [rad, rad/s]; ``theta_d``: its preview (``p``) [rad];
    ``v_max``, ``a_max``: its limits [rad/s, rad/s²]; ``A``, ``V``, ``ib``: the plan's predicted
    positions [s²] and velocities [s] of a unit ``w_l`` and the free response's ``iΔt`` [s].
    """
    p, m = A.shape
    s = np.sign(theta_d[-1] - q)
    if not np.isfinite(a_max) or s == 0:
        return []
    vd = np.diff(np.concatenate([[theta_d[0]], theta_d])) / dt
    vd[0] = vd[1] if p > 1 else 0.0  # no θd(k) here: the next difference
    vm = v_max if np.isfinite(v_max) else a_max * p * dt
    rest = rest_plan(dq, a_max, m, dt)
    out = []
    for i in range(p):
        r_c, r_w = s * (dq - vd[i]), s * V[i]
        e_c, e_w = s * (theta_d[i] - q - ib[i] * dq) + BRAKE_MARGIN, -s * A[i]
        block = (vm * r_w - 2.0 * a_max * e_w)[None, :]
        upper = np.array([-vm * r_c + 2.0 * a_max * e_c])
        out.append((block, np.maximum(upper, block @ rest)))
    return out
