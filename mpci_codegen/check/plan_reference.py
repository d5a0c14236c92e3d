"""The constrained MPC-I plan, in NumPy and solved by DAQP: the reference of the constrained laws.

Per joint ``j`` the decision is the accelerations ``W_j = (w_j,1 … w_j,m)`` [rad/s²], the last
held beyond ``m`` (as in ``A``). With ``θ, θ̇`` measured, the predictions over ``i = 1…p`` are

    θ̂_j = I_a θ_j + I_b θ̇_j + A W_j,      θ̂̇_j = θ̇_j + V W_j,

``I_a, I_b, A`` from :func:`~mpci_codegen.check.reference.stepped_prediction` and ``V`` the
velocity the same stepping gives (:func:`~mpci_codegen.check.reference.stepped_velocity`). The
plan minimises the paper's cost (26) on the reference,

    Σ_i Γθ,i² (θd_j(k+i) − θ̂_j(k+i))² + Σ_l Γw,l² w_j,l²,

so that with no limit active ``w_j,1`` is ``joint_mpc``'s acceleration, subject to

* ``q_min ≤ θ̂(k+i) ≤ q_max`` and ``|θ̂̇(k+i)| ≤ v_max``, ``i = 1…p``; ``|w_l| ≤ a_max``, ``l = 1…m``;
* ``|M (w_1 + κ z⁺) + h| ≤ τ_max``: the commanded acceleration is the plan's first step plus
  MPC-I's compensation ``κ z⁺``; ``M`` and ``h`` are Pinocchio's mass matrix and bias forces at
  the half-step state of the unconstrained command (:meth:`ConstrainedReference.linearisation`),
  where the unconstrained law computes its torque (the applied torque is RNEA at the half-step
  state of the command, as in the unconstrained laws, clamped to ``τ_max``).

Every limit may be ``inf`` (none). The torque rows are hard; the position, velocity and
acceleration rows are relaxed only when they cannot all hold, by an exact (L1) penalty on
how far each kind of limit of each joint is widened (with a tiny quadratic weight besides,
:data:`~mpci_codegen.control.plan.SLACK_WEIGHT`, that keeps the problem strictly
convex): :meth:`ConstrainedReference.plan` first solves the hard problem
with DAQP, and only if DAQP finds it infeasible solves the penalised one with quadprog, so
the result is the hard optimum whenever one exists.
"""

from __future__ import annotations

import daqp
import numpy as np
import quadprog

# Shared on purpose, not derived here: the rule's rates, the penalty's weights and the names of the
# kinds of row are definitions of the problem (what both must solve), not parts of an algorithm.
from ..control.plan import BETA, GAMMA, KINDS, PENALTY, SLACK_WEIGHT, jerk_rows
from ..errors import InputError
from ..laws import LIMIT_COLUMNS, RULE_STATE, flight_arg
from ..limits import PlanLimits, check_limits
from ..runtime.protocol import StepReport, user_inputs
from ..status import CODES
from .braking import braking_rows
from .identification import Identification
from .plan_problem import QP, VIOLATION_KINDS, Plan, RateStart
from .reference import Reference, stepped_prediction, stepped_velocity

__all__ = [
    "LIMIT_COLUMNS",
    "VIOLATION_KINDS",
    "QP",
    "RateStart",
    "Plan",
    "ConstrainedReference",
    "ConstrainedMPCI",
    "IntegralRule",
    "check_limits",
]

_INF = 1e30  # what DAQP reads as no bound
_INFEASIBLE = -1  # DAQP's exit flag for an infeasible problem
#: DAQP's primal feasibility tolerance in the reference [the rows' units]. Its default, 1e-6,
#: accepts a row violated by 1e-6 with a lower cost than the feasible optimum; the generated
#: solver's rows hold to 1e-12 relative, so the reference must not be the looser of the two.
PRIMAL_TOL = 1e-10


class ConstrainedReference:
    """The constrained plan of a configuration and robot (the unconstrained laws' reference inside).

    Args:
        reference: the :class:`~mpci_codegen.check.reference.Reference` of the same
            configuration (its weights, gains and Pinocchio model).
        solver: the hard problem's solver, ``solver(qp) -> (x, status)`` with status
            ``>= 0`` solved, ``-1`` infeasible; default DAQP (a generated C solver can stand
            in, to compare closed loops). The penalised problem is always quadprog's.
        braking: the braking rows (:func:`~.braking.braking_rows`); ``None`` (default): the
            configuration's ``[limits] braking``.

    """

    def __init__(self, reference: Reference, solver=None, braking: bool | None = None):
        self.ref = ref = reference
        self.solver = solver
        cfg = ref.cfg
        self.braking = cfg.limits.braking if braking is None else braking
        self.n, self.p, self.m = ref.n, cfg.controller.p, cfg.controller.m
        _, i_b, a = stepped_prediction(1, self.p, self.m, cfg.controller.dt)
        self.A, self.I_b = a, i_b[:, 0]
        self.V = stepped_velocity(self.p, self.m, cfg.controller.dt)
        g_theta2 = np.diag(np.square(cfg.controller.gamma_theta))
        self.H1 = a.T @ g_theta2 @ a + np.diag(np.square(cfg.controller.gamma_w))  # one joint's Hessian (26), m × m
        self._grad = -a.T @ g_theta2  # g_j = _grad @ e_j
        k = ref.K[0, :: self.n]  # the scalar row of the reference's gain K = k ⊗ I
        c = np.array([2.0 * i + 1.0 for i in range(1, self.p + 1)])  # (55)
        self.kappa = float(
            np.sum(k * np.asarray(cfg.controller.k_i) * c) / cfg.controller.dt
        )  # κ: w_I = w + κ z⁺ [1/s³]
        self._regressor = Identification(ref)  # for its Φ only

    def linearisation(self, q, dq, qd_preview, z_next) -> tuple[np.ndarray, np.ndarray]:
        """The state the torque rows are linearised at: the half step of the unconstrained command.

        ``a0 = w_1 + κz⁺`` with ``w_1`` the unconstrained plan's (``joint_mpc``'s); the half-step
        state of (63)-(64), ``θ + θ̇Δt/2 + a0(Δt/2)²/2`` and ``θ̇ + a0Δt/2``, where the unconstrained
        law computes its torque (the measured state if ``half_step`` is off) [rad, rad/s].
        """
        q, dq = np.asarray(q, float), np.asarray(dq, float)
        theta_d = np.asarray(qd_preview, float)
        w1 = np.array(
            [-np.linalg.solve(self.H1, self._grad @ (theta_d[j] - q[j] - self.I_b * dq[j]))[0] for j in range(self.n)]
        )
        a0 = w1 + self.kappa * np.asarray(z_next, float)
        h = self.ref.cfg.controller.dt / 2 if self.ref.cfg.controller.half_step else 0.0
        return q + dq * h + 0.5 * a0 * h * h, dq + a0 * h

    def torque_rows(self, q, dq, qd_preview, z_next, theta=None) -> tuple[np.ndarray, np.ndarray]:
        """``(M, h)`` of the torque rows: Pinocchio's, at :meth:`linearisation`'s state.

        ``theta``: the identification's estimate, whose torque at that state (no acceleration part,
        ``Φ(θ_l, θ̇_l, 0)ϑ``) joins ``h``; ``None``: none.
        """
        ql, dql = self.linearisation(q, dq, qd_preview, z_next)
        mass, bias = self.ref.dynamics(ql, dql)
        if theta is not None:
            bias = bias + self._regressor.regressor(ql, dql, np.zeros(self.n)) @ theta
        return mass, bias

    def joint_mpci_qp(self, q, dq, qd_now, qd_preview, z, rule, ident, warm, *flight_limits):
        """The stateless ``<prefix>_joint_mpci_qp``: ``(tau [N·m], z_next [rad·s], rule_next, ident_next, W, plan)``.

        Its last inputs are ``limits``, or with ``[controller] delay`` > 0 ``w_flight, limits``,
        and then ``w_flight_next`` comes before ``plan``.

        One step of :class:`ConstrainedMPCI` from the state ``z`` and ``rule`` (``n × 7``, the
        columns of :data:`~mpci_codegen.laws.RULE_STATE`; zeros: the first step) and ``ident``
        (:data:`~mpci_codegen.laws.IDENT_STATE`): the stateless law is the stateful one with its
        state passed in and out. ``warm``, the C solver's warm
        start, steers its path and not its optimum: DAQP here has no use for it (no
        ``warm_next`` is returned, and verify compares none).
        """
        del warm
        w_flight, limits = flight_limits if len(flight_limits) == 2 else (None, *flight_limits)
        ctrl = ConstrainedMPCI(self, limits)
        ctrl.z = np.array(z, dtype=float)
        ctrl.load_rule(rule)
        if w_flight is not None:
            ctrl.flight = np.asarray(w_flight, float).reshape(self.n, -1, order="F").copy()
        if ctrl.identification is not None:
            ctrl.identification.load(ident)
        q, dq = np.asarray(q, float), np.asarray(dq, float)
        _, tau = ctrl._plan_step(q, dq, np.asarray(qd_now, float), qd_preview)
        tau = ctrl.tau_last = self.ref.command(tau, *ctrl.acting)  # [output] gravity: the motors' torque's command
        ident_next = np.zeros(np.size(ident)) if ctrl.identification is None else ctrl.identification.state()
        out = (tau, ctrl.z.copy(), ctrl.rule_state(), ident_next, ctrl.plan.W)
        return (*out, *(() if w_flight is None else (ctrl.flight.reshape(np.shape(w_flight), order="F"),)), ctrl.plan)

    def acting(self, q, dq, flight, z) -> tuple[np.ndarray, np.ndarray]:
        """The state when the torque acts [rad, rad/s]: the unconstrained laws' prediction, the C's ``qp_acting``.

        ``flight`` (``n × d``, oldest first; ``None``: the measured state) held a period each, less
        the integral's estimate of the disturbance ``−κz``
        (:meth:`~mpci_codegen.check.reference.Reference.predicted`, ``docs/design/delay.md``).
        """
        q, dq = np.asarray(q, float), np.asarray(dq, float)
        if flight is None:
            return q, dq
        shape = flight_arg(self.ref.delay).array_shape(self.n, self.p)  # as the law takes it (one period: a vector)
        return self.ref.predicted(q, dq, np.reshape(flight, shape, order="F"), z)

    def task_nik_qp(self, q, dq, T_preview, qd_prev, z, rule, ident, warm, limits):
        """The stateless ``<prefix>_task_nik_qp``: ``(tau, z_next, qd_next [rad], rule_next, ident_next, W, plan)``."""
        preview = self.ref.nik_preview(q, T_preview)
        tau, z_next, rule_next, ident_next, W, plan = self.joint_mpci_qp(
            q, dq, qd_prev, preview, z, rule, ident, warm, limits
        )
        return tau, z_next, preview[:, 0].copy(), rule_next, ident_next, W, plan

    def rate_start(self, q, dq, limits, started=None, w_last=None, tau_last=None) -> RateStart:
        """The :class:`RateStart` of a step; ``started`` (per joint) ``None``: the first step.

        ``tau_last``: the last command as returned [N·m]. A joint not started starts from the robot's own
        command: 0 when gravity is excluded (the motors then produce :meth:`~.reference.Reference.gravity`),
        ``g(θ)`` (RNEA at rest) when it is included. Where the band misses ``[−τ_max, τ_max]``,
        the limit nearest it, both bounds.
        """
        n = self.n
        lim = PlanLimits.of(limits, n)
        q, dq = np.asarray(q, float), np.asarray(dq, float)
        on = np.zeros(n, bool) if started is None else np.asarray(started, bool)
        w_last = np.zeros(n) if w_last is None else np.asarray(w_last, float)
        tau_last = np.zeros(n) if tau_last is None else np.asarray(tau_last, float)
        own = self.ref.gravity(q, dq) if self.ref.gravity_excluded else np.zeros(n)  # what the robot adds
        centre = own + np.where(on, tau_last, self.ref.holding_command(q))
        step = lim.tau_rate_max * self.ref.cfg.controller.dt
        hi, lo = np.minimum(centre + step, lim.tau_max), np.maximum(centre - step, -lim.tau_max)
        rate = np.where(centre + step < lim.tau_max, 1, 0) | np.where(centre - step > -lim.tau_max, 2, 0)
        apart = lo > hi
        nearest = np.where(centre > 0, lim.tau_max, -lim.tau_max)
        lo, hi = np.where(apart, nearest, lo), np.where(apart, nearest, hi)
        return RateStart(np.where(on, w_last, 0.0), lo, hi, np.where(apart, 0, rate), centre)

    def problem(self, q, dq, qd_preview, z_next, limits, theta=None, start: RateStart | None = None) -> QP:
        """The QP of one step (see :class:`QP`); ``start``: its rate limits' (``None``: a first step's)."""
        n, p, m = self.n, self.p, self.m
        lim = PlanLimits.of(limits, n)
        start = self.rate_start(q, dq, lim) if start is None else start
        q, dq = np.asarray(q, float), np.asarray(dq, float)
        theta_d = np.asarray(qd_preview, float)  # n × p
        H = np.kron(np.eye(n), self.H1)
        f = np.concatenate([self._grad @ (theta_d[j] - q[j] - self.I_b * dq[j]) for j in range(n)])
        rows, lower, upper, kinds, joints = [], [], [], [], []

        def add(block, lo, hi, kind, joint):
            keep = np.isfinite(lo) | np.isfinite(hi)
            rows.append(block[keep])
            lower.append(lo[keep])
            upper.append(hi[keep])
            kinds.extend([kind] * int(keep.sum()))
            joints.extend(np.broadcast_to(joint, keep.shape)[keep].tolist())

        for j in range(n):
            sel = np.zeros((m, n * m))
            sel[:, j * m : (j + 1) * m] = np.eye(m)
            free = q[j] + self.I_b * dq[j]
            add(self.A @ sel, lim.q_min[j] - free, lim.q_max[j] - free, "position", j)
            v_max, a_max = lim.v_max[j], lim.a_max[j]
            add(self.V @ sel, np.full(p, -v_max - dq[j]), np.full(p, v_max - dq[j]), "velocity", j)
            add(sel, np.full(m, -a_max), np.full(m, a_max), "acceleration", j)
            centre = np.zeros(m)
            centre[0] = start.w_last[j]  # |w_1 − w_1(k−1)|, then |w_l − w_l−1|, within j_max Δt
            jd = lim.j_max[j] * self.ref.cfg.controller.dt
            add(jerk_rows(m) @ sel, centre - jd, centre + jd, "jerk", j)
            for block, hi in self.extra_rows(q[j], dq[j], theta_d[j], v_max, a_max):
                add(block @ sel, np.full(len(hi), -np.inf), hi, "velocity", j)
        mass, bias = self.torque_rows(q, dq, theta_d, z_next, theta)
        first = np.zeros((n, n * m))
        first[np.arange(n), np.arange(n) * m] = 1.0  # w_j,1 of every joint
        offset = bias + mass @ (self.kappa * np.asarray(z_next, float))
        add(mass @ first, start.tau_lo - offset, start.tau_hi - offset, "torque", np.arange(n))
        kinds_, joints_ = np.array(kinds, dtype=str), np.array(joints, dtype=int)
        C, lo, hi = np.vstack(rows), np.concatenate(lower), np.concatenate(upper)
        return QP(H, f, C, lo, hi, kinds_, joints_, start)

    def extra_rows(self, q, dq, theta_d, v_max, a_max) -> list:
        """Rows a candidate design adds to a joint's plan, ``[(block (k × m), upper (k))]``: ``block @ W_j ≤ upper``.

        Counted as velocity rows: the braking rows where :attr:`braking` is on, else none (a
        candidate design may add its own). ``q``, ``dq``: the joint's state [rad, rad/s];
        ``theta_d``: its preview (``p``) [rad]; its limits [rad/s, rad/s²].
        """
        if not self.braking:
            return []
        return braking_rows(q, dq, theta_d, v_max, a_max, self.A, self.V, self.I_b, self.ref.cfg.controller.dt)

    def plan(self, q, dq, qd_preview, z_next, limits, theta=None, start: RateStart | None = None) -> Plan:
        """The constrained plan of one step (see the module docstring); ``start`` as :meth:`problem`'s."""
        n, m = self.n, self.m
        qp = self.problem(q, dq, qd_preview, z_next, limits, theta, start)
        if self.solver is None:
            lo, hi = np.clip(qp.lower, -_INF, _INF), np.clip(qp.upper, -_INF, _INF)
            x, _, flag, info = daqp.solve(qp.H, qp.f, qp.C, hi, lo, primal_tol=PRIMAL_TOL)
            iterations, dual = int(info["iterations"]), np.array(info["lam"])
        else:
            x, status = self.solver(qp)
            flag, iterations, dual = (1 if status >= 0 else status), max(status, 0), None
        relaxed = False
        if flag == _INFEASIBLE:
            x, iterations = self._relaxed(qp, iterations)
            relaxed, dual = True, None
        elif flag != 1:
            raise InputError(f"DAQP did not solve the plan (exit flag {flag})")
        x = x[: n * m]
        at_lo, at_hi = qp.at_bounds(x)
        hit = at_lo | at_hi
        torque = qp.kinds == "torque"
        limited = np.zeros(n, bool)
        limited[qp.joints[hit & ~torque]] = True
        side = np.zeros(n)
        side[qp.joints[at_hi & torque]] = 1.0
        side[qp.joints[at_lo & torque]] = -1.0
        W = x.reshape(n, m)
        w = W[:, 0] + self.kappa * np.asarray(z_next, float)
        rate = np.where(torque, qp.start.rate[qp.joints], 0)  # a torque row's bounds: the band's or τ_max
        banded = torque & ((at_hi & ((rate & 1) > 0)) | (at_lo & ((rate & 2) > 0)))
        active = set(qp.kinds[hit & ~banded].tolist()) | ({"torque_rate"} if banded.any() else set())
        return Plan(W, w, relaxed, frozenset(active), iterations, limited, side, dual, qp)

    def _relaxed(self, qp: QP, iterations: int):
        """The penalised problem, one slack ``s ≥ 0`` per joint and kind of limit, solved by quadprog.

        ``min ½ WᵀHW + fᵀW + ρ Σ s + ½ε‖s‖²`` subject to ``lo − s ≤ C W ≤ hi + s`` on the soft
        rows (``s`` the slack of the row's joint and kind: the limit widened by ``s``), the
        torque rows as they are, and ``s ≥ 0`` (``ρ`` = :data:`PENALTY`, ``ε`` =
        :data:`SLACK_WEIGHT`). quadprog's dual method (Goldfarb–Idnani) starts from the
        unconstrained optimum and needs no feasible start.
        """
        H, f, C, lo, hi = qp.H, qp.f, qp.C, qp.lower, qp.upper
        soft = qp.kinds != "torque"
        nk = len(KINDS)
        k = nk * self.n
        nx = H.shape[0]
        S = np.zeros((C.shape[0], k))
        for r in np.flatnonzero(soft):
            S[r, nk * qp.joints[r] + KINDS.index(qp.kinds[r])] = 1.0
        G = np.zeros((nx + k, nx + k))
        G[:nx, :nx] = H
        G[nx:, nx:] = SLACK_WEIGHT * np.eye(k)
        a = -np.concatenate([f, np.full(k, PENALTY)])
        # quadprog: the first meq rows · x = bound, the others >= bound; a torque row whose bounds meet
        # (the rate's band beyond τ_max) is an equality: as two inequalities quadprog finds them inconsistent
        fixed = ~soft & (lo == hi)
        up, down = np.isfinite(hi) & ~fixed, np.isfinite(lo) & ~fixed
        rows = [np.hstack([C, S])[fixed], -np.hstack([C, -S])[up], np.hstack([C, S])[down]]
        rows.append(np.hstack([np.zeros((k, nx)), np.eye(k)]))
        bounds = [lo[fixed], -hi[up], lo[down], np.zeros(k)]
        A, b = np.vstack(rows), np.concatenate(bounds)
        # each row at unit norm, the same feasible set: unscaled, quadprog cycled without end on an
        # xarm7 plan with the gains rule's stiff gains (rows of M next to rows of Δt²/2)
        norm = np.linalg.norm(A, axis=1)
        try:
            x = quadprog.solve_qp(G, a, (A / norm[:, None]).T, b / norm, int(fixed.sum()))[0]
        except ValueError as exc:  # quadprog: "constraints are inconsistent, no solution"
            raise InputError(f"the torque limits cannot hold for this state ({exc})") from exc
        return x[:nx], iterations


class IntegralRule:
    """The integral's rule while limits shape the plan: the generated C's (``docs/constrained.md``).

    With no limit active the rule is MPC-I's, ``z⁺ = z + (θd(k) − θ)Δt``. Where joint ``j``'s plan
    was limited at the last step (a position, velocity or acceleration row active), ``κz⁺_j``
    moves at the rate ``β`` toward the opposite of the last period's acceleration disturbance
    (:meth:`toward`); where joint ``j`` is besides past a speed or position limit, at once
    (``β = 1``). At the step where a limit engages on joint ``j`` (limited in this step's plan,
    not in the last one's), ``z⁺_j = −d̂_j/κ`` and the plan is solved again (:meth:`at_onset`).

    The extension point of the study of other rules (``experiments/integral_study.py``): a rule
    is an object with :meth:`before_plan` and :meth:`at_onset`; it reads the controller's
    ``z``, ``predicted``, ``limited``, ``d_hat``, ``limits``, ``dt`` and ``cref.kappa``.

    Args:
        beta: the rate ``β`` per period, in ``(0, 1]``.

    """

    def __init__(self, beta: float = BETA):
        self.beta = beta

    @staticmethod
    def toward(ctrl: ConstrainedMPCI, dq, beta: float) -> np.ndarray:
        """``z + β/(κΔt)·e`` [rad·s], ``e = θ̂̇(k|k−1) − θ̇(k)`` the last plan's one-step velocity prediction error.

        ``θ̂̇ = θ̇ + Δt w_1`` is without the compensation, so an acceleration disturbance ``d``
        gives ``e = −Δt (κz + d)``: ``κz`` moves by ``β`` of the way to ``−d``. The velocity, not
        the position: a velocity differentiated and filtered lags by a near-constant time, and the
        position's prediction from it reads that lag as a disturbance at every acceleration
        (``docs/design/integral-under-limits.md``).
        """
        return ctrl.z + beta / (ctrl.cref.kappa * ctrl.dt) * (ctrl.predicted - dq)

    @staticmethod
    def past(ctrl: ConstrainedMPCI, q, dq) -> np.ndarray:
        """Joints limited at the last step whose measured state is past a speed or position limit."""
        lim = ctrl.limits
        q_min, q_max, v_max = lim.q_min, lim.q_max, lim.v_max
        return ctrl.limited & ((np.abs(dq) > v_max) | (q > q_max) | (q < q_min))

    def before_plan(self, ctrl: ConstrainedMPCI, q, dq, z_ref) -> np.ndarray:
        """``z⁺`` before the plan, from MPC-I's ``z_ref`` (the controller freezes it at a torque limit after).

        Where the last plan was limited :meth:`toward` at ``β``; where the joint is :meth:`past`
        a limit besides, at ``β = 1``: the compensation's lag is what carried it there, so the
        latest measurement replaces the converging estimate.
        """
        z_next = np.where(ctrl.limited, self.toward(ctrl, dq, self.beta), z_ref)
        return np.where(self.past(ctrl, q, dq), self.toward(ctrl, dq, 1.0), z_next)

    def at_onset(self, ctrl: ConstrainedMPCI, onset, z_next) -> np.ndarray | None:
        """``z⁺`` to solve the plan again with where a limit engages (``onset``), or ``None`` to keep the plan.

        ``−d̂_j/κ``: the compensation starts from the disturbance estimate instead of the integral
        of the tracking lag, which would otherwise push past the limit.
        """
        return np.where(onset, -ctrl.d_hat / ctrl.cref.kappa, z_next)


class ConstrainedMPCI:
    """MPC-I over the constrained plan, stateful, its integral by :class:`IntegralRule` (the generated C's).

    Every step: ``z_ref = z + (θd(k) − θ)Δt`` (MPC-I); the disturbance estimate
    ``d̂ ← (1−γ)d̂ + γ(−e/Δt − κz)`` (``e`` as in :meth:`IntegralRule.toward`, ``γ`` =
    :data:`~mpci_codegen.control.plan.GAMMA`); ``z⁺`` by the rule; the plan; the rule's
    ``z⁺`` at the onset of a limit and the plan again. ``z_j`` is frozen where the last step's
    torque of joint ``j`` was at its limit and the new value would push further. The torque is
    RNEA at the half-step state of the command ``w_1 + κz⁺``, clamped to ``τ_max`` and the
    torque rate's band (:class:`RateStart`).

    ``task_nik_qp``'s controller takes ``(q, dq, T_preview)``: its preview is the reference's
    Algorithm 2 chain from the measured pose, and its ``θd(k)`` last step's ``θd(k+1)`` (the
    first measured ``q``), as :meth:`~mpci_codegen.check.reference.Reference.task_nik`'s.
    A :class:`~mpci_codegen.runtime.protocol.Controller`: ``law``, ``inputs`` and ``report``.

    Args:
        cref: the constrained plan.
        limits: the limits (:class:`~mpci_codegen.limits.PlanLimits`, or an ``n × 7`` array), validated once.
        rule: the integral's rule under limits; default the generated C's, :class:`IntegralRule`.
        law: ``"joint_mpci_qp"`` (default) or ``"task_nik_qp"``.
        identify: the identification fed forward (:class:`~.identification.Identification`, the
            generated C's where ``[limits] identify`` is true); ``None`` (default): the
            configuration's; ``False``: none (the rule alone, as the design studies compare).

    """

    def __init__(
        self,
        cref: ConstrainedReference,
        limits,
        rule: IntegralRule | None = None,
        law: str = "joint_mpci_qp",
        identify: bool | None = None,
    ):
        if law not in ("joint_mpci_qp", "task_nik_qp"):
            raise InputError(f"ConstrainedMPCI runs joint_mpci_qp or task_nik_qp, got {law!r}")
        self.cref, self.limits = cref, PlanLimits.of(limits, cref.n)  # validated once, read every step
        self.rule = IntegralRule() if rule is None else rule
        self.ref = cref.ref
        if identify is None:
            identify = cref.ref.cfg.limits.identify
        self.identification = Identification(cref.ref) if identify else None
        self.dt = self.ref.cfg.controller.dt
        if law == "task_nik_qp" and self.ref.delay:
            raise InputError(
                f"task_nik_qp does not compensate a delay yet: the configuration's delay is {self.ref.delay}"
            )
        #: ``[controller] delay`` compensated [periods]: the closed loop gives the desired inputs of k + delay
        self.delay = self.ref.delay
        self.law = law
        self.inputs = user_inputs(law)
        self.reset()

    def set_limits(self, limits) -> None:
        """New ``n × 7`` limits, in force from the next step (and across :meth:`reset`)."""
        self.limits = PlanLimits.of(limits, self.cref.n)

    def reset(self) -> None:
        """``z = 0``, no previous plan, no disturbance estimate."""
        n = self.cref.n
        self.z = np.zeros(n)
        self.predicted = np.zeros(n)  # θ̂̇(k|k−1) of the last plan's first step [rad/s], where started
        self.started = np.zeros(n, bool)  # the joints whose prediction and estimate hold a step's values
        self.limited = np.zeros(n, bool)  # the joints the last plan limited
        self._side = np.zeros(n)
        self.d_hat = np.zeros(n)  # the acceleration disturbance estimate [rad/s²]
        self.w_last = np.zeros(n)  # the last plan's w_1 [rad/s²]: the jerk rows' start
        self.tau_last = np.zeros(n)  # the last command as returned [N·m]: the torque rate's start
        self._start = None  # this step's RateStart
        #: The commands in flight, ``n × delay`` (oldest first) [rad/s²]; ``None`` without a delay.
        self.flight = np.zeros((n, self.ref.delay)) if self.ref.delay else None
        self.acting = None  # this step's state when its torque acts (q, dq)
        self.plan = None
        self.qd_prev = None  # task_nik_qp: last step's θd(k+1) [rad]
        if self.identification is not None:
            self.identification.reset()
        self.report = StepReport(np.zeros(n), z=self.z.copy())

    def rule_state(self) -> np.ndarray:
        """The integral rule's state, ``n × 7`` by the columns of :data:`~mpci_codegen.laws.RULE_STATE`."""
        cols = [self.predicted, self.d_hat, self._side, self.limited, self.started, self.w_last, self.tau_last]
        return np.column_stack(cols).astype(float)

    def load_rule(self, rule) -> None:
        """Set the integral rule's state from an ``n × 7`` array (:meth:`rule_state`'s columns, the side by sign)."""
        rule = np.asarray(rule, dtype=float)
        rule = rule.reshape(self.cref.n, len(RULE_STATE), order="F") if rule.ndim == 1 else rule  # C's column-major
        self.predicted, self.d_hat = rule[:, 0].copy(), rule[:, 1].copy()
        self._side = np.sign(rule[:, 2])
        self.limited, self.started = rule[:, 3] != 0, rule[:, 4] != 0
        self.w_last, self.tau_last = rule[:, 5].copy(), rule[:, 6].copy()

    def _freeze(self, z_next):
        push = self._side * (z_next - self.z) > 0  # z raises τ through κ and M's positive diagonal
        return np.where(push, self.z, z_next)

    def _z_next(self, qa, q, dq, qd_now) -> np.ndarray:
        """``z⁺``: MPC-I's at the acting position ``qa``, or the rule's from the measured ``q``, ``dq``."""
        z_ref = self.z + (qd_now - qa) * self.dt  # MPC-I, Algorithm 1 line 7
        if not self.started.any():
            return self._freeze(z_ref)
        measured = -(self.predicted - dq) / self.dt - self.cref.kappa * self.z  # d of the last period
        self.d_hat = np.where(self.started, (1.0 - GAMMA) * self.d_hat + GAMMA * measured, self.d_hat)
        return self._freeze(np.where(self.started, self.rule.before_plan(self, q, dq, z_ref), z_ref))

    def step(self, *inputs) -> np.ndarray:
        """Torque [N·m], clamped to ``τ_max``: ``(q, dq, qd_now, qd_preview)``; the task law ``(q, dq, T_preview)``."""
        if len(inputs) != len(self.inputs):
            raise TypeError(f"{self.law} takes {len(self.inputs)} inputs ({', '.join(self.inputs)}), got {len(inputs)}")
        q, dq = np.asarray(inputs[0], float), np.asarray(inputs[1], float)
        if self.law == "joint_mpci_qp":
            qd_now, preview = np.asarray(inputs[2], float), np.asarray(inputs[3], float)
        else:
            preview = self.ref.nik_preview(q, inputs[2])
            qd_now = q if self.qd_prev is None else self.qd_prev
        tau_raw, tau = self._plan_step(q, dq, qd_now, preview)
        tau = self.tau_last = self.ref.command(tau, *self.acting)  # [output] gravity: the motors' torque's command
        if self.law == "task_nik_qp":
            self.qd_prev = preview[:, 0].copy()
        self._record(self.acting[0], qd_now, tau_raw, tau)
        return tau

    def _record(self, q, qd_now, tau_raw, tau) -> None:
        plan, lim, start = self.plan, self.limits, self._start
        clamped = tuple(int(j) for j in np.flatnonzero((tau_raw > start.tau_hi) | (tau_raw < start.tau_lo)))
        outside = tuple(int(j) for j in np.flatnonzero((q < lim.q_min) | (q > lim.q_max)))
        status = (CODES["WARN_SATURATED"] if clamped else 0) | (CODES["WARN_JOINT_LIMIT"] if outside else 0)
        status |= CODES["WARN_RELAXED"] if plan.relaxed else 0
        self.report = StepReport(
            tau.copy(),
            status,
            clamped,
            outside,
            frozenset(plan.active),
            tuple(int(j) for j in np.flatnonzero(plan.limited)),
            bool(plan.relaxed),
            int(plan.iterations),
            z=self.z.copy(),
            qd=np.array(qd_now, dtype=float),
            qd_next=None if self.qd_prev is None else self.qd_prev.copy(),
            plan_acceleration=plan.W[:, 0].copy(),
        )

    def _theta(self):
        return None if self.identification is None else self.identification.theta

    def _torque(self, q, dq, w) -> np.ndarray:
        """The torque of the command ``w`` [rad/s²]: RNEA at the half-step state and the estimate's [N·m]."""
        tau = self.ref.torque(q, dq, w)
        if self.identification is None:
            return tau
        return tau + self.identification.torque(*self.ref.torque_state(q, dq, w), w)

    def _identify(self, q, dq) -> None:
        """The identification's step; on the joints the last plan limited, its new damping moved out of ``z``.

        ``δ = M⁻¹(ΔD̂ ⊙ θ̇)``: ``z −= δ/κ``, ``d̂ += δ`` (the rule had been tracking that term).
        """
        change = self.identification.update(q, dq, self.dt)
        moving = self.limited & self.started
        if np.any(change != 0.0) and moving.any():
            mass, _ = self.ref.dynamics(q, dq)
            moved = np.where(moving, np.linalg.solve(mass, change * dq), 0.0)
            self.z = self.z - moved / self.cref.kappa
            self.d_hat = self.d_hat + moved

    def _plan_step(self, q, dq, qd_now, preview) -> tuple[np.ndarray, np.ndarray]:
        """The step of the joint law: ``(τ before its clamp, τ)`` [N·m]; the state advanced."""
        if self.identification is not None:
            self._identify(q, dq)
        qa, dqa = self.acting = self.cref.acting(q, dq, self.flight, self.z)
        start = self._start = self.cref.rate_start(qa, dqa, self.limits, self.started, self.w_last, self.tau_last)
        z_next = self._z_next(qa, q, dq, qd_now)
        plan = self.cref.plan(qa, dqa, preview, z_next, self.limits, self._theta(), start)
        onset = plan.limited & ~self.limited & self.started
        if onset.any():
            again = self.rule.at_onset(self, onset, z_next)
            if again is not None:
                z_next = self._freeze(again)
                plan = self.cref.plan(qa, dqa, preview, z_next, self.limits, self._theta(), start)
        tau = self._torque(qa, dqa, plan.w)
        lo, hi = start.tau_lo, start.tau_hi  # τ_max and the torque rate's band
        self._side = np.where(tau >= hi, 1.0, np.where(tau <= lo, -1.0, plan.torque_side))
        clipped = np.clip(tau, lo, hi)
        self.w_last = plan.W[:, 0].copy()
        if self.flight is None:
            self.predicted = dq + self.dt * plan.W[:, 0]
        else:  # the oldest command in flight acts over the next period
            self.predicted = dq + self.dt * (self.flight[:, 0] - self.cref.kappa * z_next)
            self.flight = np.column_stack([self.flight[:, 1:], plan.w])
        self.limited = plan.limited
        self.started = np.ones(self.cref.n, bool)
        self.z, self.plan = z_next, plan
        if self.identification is not None:
            self.identification.prev = (q.copy(), dq.copy(), clipped.copy())
        return tau, clipped
