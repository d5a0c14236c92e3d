"""The limits verify draws for the constrained laws, by kind (:data:`DRAWS`).

The single kinds and ``all`` are drawn around the state; the feasible kinds
(:func:`_feasible_limits`) around a plan that holds them, so that every kind is active and the
problem needs no relaxation.
"""

from __future__ import annotations

import numpy as np

from .. import limit_kinds
from ..limit_kinds import COLUMNS as LIMIT_COLUMNS
from ..limits import PlanLimits

__all__ = ["DRAWS", "FEASIBLE", "FEASIBLE_PAST", "draw_limits"]

#: Limits of every kind drawn so that they can all hold, the state within them (:func:`_feasible_limits`).
FEASIBLE = "all feasible"
#: The same around the plan only: the measured state is mostly past them (a joint pushed beyond
#: a limit, whose plan brings it back), the regime where float plans were furthest off.
FEASIBLE_PAST = "all feasible from past"
#: The kinds of limit the constrained laws are verified with, alone and together: ``all`` draws
#: each kind as the single kinds do, and its limits can seldom all hold (most are relaxed);
#: :data:`FEASIBLE` and :data:`FEASIBLE_PAST` compare the problem with every kind active and no
#: relaxation. ``all`` is the four kinds of position to torque; the feasible kinds include the jerk
#: and the torque rate.
DRAWS = ("position", "velocity", "acceleration", "torque", "jerk", "torque_rate", "all", FEASIBLE, FEASIBLE_PAST)


def draw_limits(kind: str, ref, pool: dict, rng, probe=None) -> np.ndarray:
    """One draw of limits of ``kind`` (:data:`DRAWS`) around the state of ``pool``.

    ``probe(limits)``, the reference law at this state (its outputs, the :class:`Plan` last),
    is needed for the feasible kinds only (:func:`_feasible_limits`).
    """
    if kind in (FEASIBLE, FEASIBLE_PAST):
        return _feasible_limits(ref, pool, probe, rng, inside=kind == FEASIBLE)
    n = ref.n
    lim = _none(n)
    q = pool["q"]
    if kind in ("position", "all"):
        lim["q_min"], lim["q_max"] = q - rng.uniform(0.02, 0.2, n), q + rng.uniform(0.01, 0.1, n)
    if kind in ("velocity", "all"):
        lim["v_max"] = rng.uniform(0.5, 2.5, n)
    if kind in ("acceleration", "all"):
        lim["a_max"] = rng.uniform(2.0, 10.0, n)
    if kind in ("torque", "all"):
        lim["tau_max"] = ref.robot.effort_limit * rng.uniform(0.2, 0.8, n)
    dt = ref.cfg.controller.dt
    # the rate kinds are not among "all": with them too, relaxed plans with every row infeasible at once
    # needed more than 1000 iterations (1 in 1800 draws, double) and float's ended 51 N·m from double's
    if kind == "jerk":  # a change of the plan's acceleration of 0.5 to 10 rad/s² per step
        lim["j_max"] = rng.uniform(0.5, 10.0, n) / dt
    if kind == "torque_rate":  # a change of the torque of 0.2 to 10 % of its effort limit per step
        lim["tau_rate_max"] = ref.robot.effort_limit * rng.uniform(0.002, 0.1, n) / dt
    return PlanLimits(**lim).as_array()


def _none(n: int) -> dict[str, np.ndarray]:
    """No limit of any kind, by column of ``limits``."""
    inf = np.full(n, np.inf)
    return {c: -inf if c == "q_min" else inf.copy() for c in LIMIT_COLUMNS}


#: The column of ``limits`` that bounds each kind of row from above (the last of its columns).
_UPPER = {k.name: k.columns[-1] for k in limit_kinds.LIMIT_KINDS}


def _feasible_limits(ref, pool: dict, probe, rng, inside: bool = True) -> np.ndarray:
    """Limits of every kind that a plan holds with a margin and the unconstrained plan does not.

    The unconstrained plan ``W*`` is the plan under limits too wide to touch (``q ± 100`` rad,
    1e3 rad/s, 1e4 rad/s², 1e6 N·m). ``W₀ = λW*`` (``λ`` in [0.3, 0.8]) is read off the QP's
    rows: its predicted positions, speeds, accelerations and first torques. Each joint's limits
    are those of ``W₀``, and if ``inside`` of the measured state too (``q`` within the positions,
    ``|θ̇|`` within the speeds), widened by a margin (0.01–1 mrad; 1–10 % and 1e-3 for the
    others). So the problem is feasible (``W₀`` holds every row: they are the predictions, not
    the state), and a limit is active (the joint whose acceleration is the largest has
    ``|W*| = |W₀|/λ`` beyond its ``a_max``). Without ``inside`` the state is mostly past them.
    """
    if probe is None:
        raise ValueError("the feasible kinds of limit need probe, the reference law at this state")
    n, q, dq = ref.n, np.asarray(pool["q"], float), np.asarray(pool["dq"], float)
    wide = PlanLimits(q - 100.0, q + 100.0, np.full(n, 1e3), np.full(n, 1e4), np.full(n, 1e6))
    plan = probe(wide.as_array())[-1]
    qp = plan.qp
    x0 = rng.uniform(0.3, 0.8) * plan.W.reshape(-1)
    upper = np.array([getattr(wide, _UPPER[k])[j] for k, j in zip(qp.kinds, qp.joints, strict=True)])
    value = qp.C @ x0 + upper - qp.upper  # each row's position, speed, acceleration or torque
    limit_row = np.isfinite(qp.lower)  # not the braking rows ([limits] braking): one-sided, not a limit's value
    lim = _none(n)
    rates = _rates(ref, qp, x0, value)
    for j in range(n):
        for kind, col in _UPPER.items():
            if kind in rates:
                lim[col][j] = rates[kind][j] * (1.0 + rng.uniform(0.01, 0.1)) + 1e-3
                continue
            v = value[(qp.joints == j) & (qp.kinds == kind) & limit_row]
            if kind == "position":
                v = np.append(v, q[j]) if inside else v
                lim["q_min"][j], lim["q_max"][j] = v.min() - rng.uniform(1e-5, 1e-3), v.max() + rng.uniform(1e-5, 1e-3)
            else:
                v = np.append(v, dq[j]) if kind == "velocity" and inside else v
                lim[col][j] = np.abs(v).max() * (1.0 + rng.uniform(0.01, 0.1)) + 1e-3
    if any(qp.upper[~limit_row] < np.inf):  # the braking rows: the positions of a plan that holds them
        _positions_held(lim, q, probe, rng, inside)
    return PlanLimits(**lim).as_array()


def _rates(ref, qp, x0: np.ndarray, value: np.ndarray) -> dict[str, np.ndarray]:
    """The jerk [rad/s³] and torque rate [N·m/s] of the plan ``x0`` per joint, from the problem's start.

    The wide problem has no jerk or rate rows: the jerk is ``|w_1 − w_1(k−1)|`` and ``|w_l − w_l−1|``
    of ``x0``, the rate ``|τ − centre|`` of its torque rows' values (``value``) from the band's centre.
    """
    n, dt = ref.n, ref.cfg.controller.dt
    W = x0.reshape(n, -1)
    steps = np.abs(np.diff(np.column_stack([qp.start.w_last, W]), axis=1)).max(axis=1)
    tau = np.zeros(n)
    torque = qp.kinds == "torque"
    tau[qp.joints[torque]] = value[torque]
    return {"jerk": steps / dt, "torque_rate": np.abs(tau - qp.start.centre) / dt}


def _positions_held(lim: dict, q: np.ndarray, probe, rng, inside: bool) -> None:
    """Position limits (in ``lim``) around the predictions of the plan under ``lim``'s other limits.

    The braking rows (``[limits] braking``) are no limit's value and can forbid ``W₀``: the plan
    ``W₁`` under the speed, acceleration and torque limits drawn, with the braking rows and no
    position limit, holds them, and the positions are read off ``W₁`` as they were off ``W₀``.
    """
    free = dict(lim, q_min=q - 100.0, q_max=q + 100.0)
    plan = probe(PlanLimits(**free).as_array())[-1]
    qp = plan.qp
    value = qp.C @ plan.W.reshape(-1) - qp.upper + (q + 100.0)[qp.joints]  # a position row's prediction
    for j in range(len(q)):
        v = value[(qp.joints == j) & (qp.kinds == "position")]  # the predicted positions
        v = np.append(v, q[j]) if inside else v
        lim["q_min"][j], lim["q_max"][j] = v.min() - rng.uniform(1e-5, 1e-3), v.max() + rng.uniform(1e-5, 1e-3)
