"""The NumPy reference of the control laws: Pinocchio numerics and NumPy linear algebra.

Independent of the generator on purpose, so that agreement means something. It imports
nothing of :mod:`mpci_codegen.control` but the UR inverse kinematics on floats:

* the dynamics are Pinocchio's own ``rnea`` and ``framesForwardKinematics``;
* the prediction matrices ``I_a``, ``I_b`` and ``A`` (10)-(15) are not the generator's
  closed form but built by stepping the prediction itself: each column is the predicted
  ``Θ(k+1|k)`` of a unit input, the acceleration constant over each period and the last
  one held beyond ``m`` (assumptions 2 and 3); the constrained plan's velocity rows ``V``
  (:mod:`.constrained`) are the same stepping's predicted velocities;
* the optimum is the weighted least-squares solution of (21), ``[ΓθA; Γw] W ≈ [Γθ E; 0]``,
  through the SVD pseudo-inverse of the stacked matrix (formed once), not ``H⁻¹AᵀΓθᵀΓθ`` (34);
* the integral term is written as the paper writes it, (53)-(55), (62):

    E* = Θd − I_a θ − I_b θ̇ + K_I S_θe,   S_θe = (c ⊗ I) z_next,   w = first block of W*(E*).

The functions have the same signatures as the generated C (see
:class:`mpci_codegen.runtime.GeneratedLibrary`).
"""

from __future__ import annotations

import functools

import numpy as np
import pinocchio as pin

from ..config import ControllerConfig
from ..control.posture import nullspace_for, task_rows
from ..laws import flight_arg
from ..limits import safety_for
from ..model.robot import RobotModel
from ..runtime.inputs import as_input
from ..runtime.safety import check_poses

__all__ = ["Reference", "stepped_prediction", "stepped_velocity"]


def _stepped(p: int, m: int, dt: float, theta, dtheta, W) -> tuple[np.ndarray, np.ndarray]:
    """The predicted positions and velocities over ``i = 1…p``, stacked, by stepping the prediction.

    Each period ``i = 0…p-1`` applies the acceleration ``w_min(i, m-1)`` (a column of ``W``,
    ``n × m``) for ``dt``: ``θ ← θ + dt θ̇ + dt²/2 w``, ``θ̇ ← θ̇ + dt w`` [rad, rad/s].
    """
    thetas, dthetas = [], []
    for i in range(p):
        w = W[:, min(i, m - 1)]
        theta, dtheta = theta + dt * dtheta + 0.5 * dt * dt * w, dtheta + dt * w
        thetas.append(theta)
        dthetas.append(dtheta)
    return np.concatenate(thetas), np.concatenate(dthetas)


def stepped_prediction(n: int, p: int, m: int, dt: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(I_a, I_b, A)`` of ``Θ(k+1|k) = I_a θ + I_b θ̇ + A W`` by stepping the prediction.

    The stepping is :func:`_stepped`'s. The map is linear, so the matrices are the predictions
    of unit inputs, one column at a time [1, s, s²].
    """

    def predict(theta, dtheta, W):  # W: n × m
        return _stepped(p, m, dt, theta, dtheta, W)[0]

    zero_n, zero_w = np.zeros(n), np.zeros((n, m))
    eye = np.eye(n)
    i_a = np.column_stack([predict(eye[j], zero_n, zero_w) for j in range(n)])
    i_b = np.column_stack([predict(zero_n, eye[j], zero_w) for j in range(n)])
    cols = []
    for col in range(n * m):  # W stacked by control step: w_1, w_2, … (each n)
        W = np.zeros(n * m)
        W[col] = 1.0
        cols.append(predict(zero_n, zero_n, W.reshape(m, n).T))
    return i_a, i_b, np.column_stack(cols)


def stepped_velocity(p: int, m: int, dt: float) -> np.ndarray:
    """``V`` of one joint's ``θ̂̇(k+i) = θ̇ + V W``, ``i = 1…p``, by stepping the prediction (``p × m``) [s].

    Column ``l`` is the predicted velocity of a unit ``w_l`` from rest (:func:`_stepped`).
    """
    zero = np.zeros(1)
    return np.column_stack([_stepped(p, m, dt, zero, zero, np.eye(m)[col : col + 1])[1] for col in range(m)])


class Reference:
    """Reference implementation of ``rnea``, ``fk``, ``joint_mpc`` and ``joint_mpci``.

    Args:
        robot: the loaded robot.
        cfg: the controller configuration (its ``dt``, ``p``, ``m``, weights, ``k_i``,
            ``half_step``).

    """

    def __init__(self, robot: RobotModel, cfg: ControllerConfig):
        self.robot, self.cfg = robot, cfg
        self.n, self.p = robot.n, cfg.controller.p
        self._model = robot.model
        self._data = robot.model.createData()
        n, p = self.n, self.p
        eye = np.eye(n)
        self.I_a, self.I_b, self.A = stepped_prediction(n, p, cfg.controller.m, cfg.controller.dt)
        self.G_theta = np.kron(np.diag(cfg.controller.gamma_theta), eye)  # Γθ (22)
        self.G_w = np.kron(np.diag(cfg.controller.gamma_w), eye)  # Γw (23)
        self.K_I = np.kron(np.diag(cfg.controller.k_i), eye) / cfg.controller.dt  # (54) with (74)'s K_I,i
        self.C = np.kron(np.array([[2.0 * i + 1.0] for i in range(1, p + 1)]), eye)  # Θe(i) = [3θe; 5θe; …] (55)
        stacked = np.vstack([self.G_theta @ self.A, self.G_w])  # [ΓθA; Γw]
        self.W_of_E = np.linalg.pinv(stacked)[:, : n * p] @ self.G_theta  # W* = W_of_E @ E (32), nm × np
        self.K = self.W_of_E[:n]  # its first block row: the gain the law applies (33)

    @functools.cached_property
    def safety(self):
        """The torque, joint and pose limits of the configuration (:mod:`mpci_codegen.limits`)."""
        return safety_for(self.cfg, self.robot)

    # -- dynamics -----------------------------------------------------------------
    def rnea(self, q, dq, ddq) -> np.ndarray:
        """``tau = M(q) ddq + h(q, dq)`` [N·m].

        Pinocchio's ``rnea`` (the armature included) plus the joints' damping and friction
        (:meth:`~mpci_codegen.model.robot.JointTerms.torque`).
        """
        n = self.n
        q, dq, ddq = (as_input(k, v, (n,)) for k, v in (("q", q), ("dq", dq), ("ddq", ddq)))
        return self._rnea(q, dq, ddq)

    def _rnea(self, q, dq, ddq) -> np.ndarray:
        tau = np.array(pin.rnea(self._model, self._data, q, dq, ddq))
        return tau + self.robot.terms.torque(dq) if self.robot.terms is not None else tau

    def ident_terms(self, q, dq, ddq) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(Y, τ, M)``: Pinocchio's regressor's columns of the last body (``n × 10``), :meth:`rnea`, ``M(q)``."""
        n = self.n
        q, dq, ddq = (as_input(k, v, (n,)) for k, v in (("q", q), ("dq", dq), ("ddq", ddq)))
        return self.payload_regressor(q, dq, ddq), self._rnea(q, dq, ddq), self.dynamics(q, dq)[0]

    def payload_regressor(self, q, dq, ddq) -> np.ndarray:
        """``Y`` (``n × 10``): Pinocchio's joint-torque regressor's columns of the last body [N·m per unit]."""
        k = 10 * (self._model.njoints - 2)
        return np.array(pin.computeJointTorqueRegressor(self._model, self._data, q, dq, ddq)[:, k : k + 10])

    def dynamics(self, q, dq) -> tuple[np.ndarray, np.ndarray]:
        """``(M, h)``: the mass matrix [kg·m²] and the bias torque [N·m].

        Pinocchio's ``crba`` (symmetrised, the armature included) and ``nonLinearEffects``
        plus the joints' damping and friction.
        """
        n = self.n
        q, dq = as_input("q", q, (n,)), as_input("dq", dq, (n,))
        mass = pin.crba(self._model, self._data, q)
        mass = np.triu(mass) + np.triu(mass, 1).T
        bias = np.array(pin.nonLinearEffects(self._model, self._data, q, dq))
        if self.robot.terms is not None:
            bias = bias + self.robot.terms.torque(dq)
        return np.array(mass), bias

    def gravity(self, q, dq) -> np.ndarray:
        """What a robot that compensates gravity adds itself [N·m]: Pinocchio's ``g(q)`` and the joints' friction.

        The friction is the model's (:meth:`~mpci_codegen.model.robot.JointTerms.torque`: damping
        and, when compensated, Coulomb friction) at ``dq``.
        """
        n = self.n
        q, dq = as_input("q", q, (n,)), as_input("dq", dq, (n,))
        return self._gravity(q, dq)

    def _gravity(self, q, dq) -> np.ndarray:
        g = np.array(pin.computeGeneralizedGravity(self._model, self._data, q))
        return g + self.robot.terms.torque(dq) if self.robot.terms is not None else g

    @property
    def gravity_excluded(self) -> bool:
        """``[output] gravity = "excluded"``: the laws' torque is a command the robot adds :meth:`gravity` to."""
        return self.cfg.output.gravity == "excluded"

    def command(self, tau, q, dq) -> np.ndarray:
        """The command of the torque ``tau`` the motors produce [N·m].

        ``tau`` less :meth:`gravity` under ``[output] gravity = "excluded"``, else ``tau``.
        """
        return tau - self._gravity(q, dq) if self.gravity_excluded else tau

    def holding_command(self, q) -> np.ndarray:
        """The command that holds the arm at rest at ``q`` [N·m]: 0 where the robot adds gravity, else ``g(q)``.

        ``g(q)`` is :meth:`rnea` at rest: what the constrained laws' torque rate starts from after ``_init``.
        """
        n = self.n
        return np.zeros(n) if self.gravity_excluded else self.rnea(q, np.zeros(n), np.zeros(n))

    def fk(self, q) -> np.ndarray:
        """Pose ``T`` (4×4) of the end-effector frame in the base frame."""
        q = as_input("q", q, (self.n,))
        pin.framesForwardKinematics(self._model, self._data, q)
        return np.array(self._data.oMf[self.robot.frame_id].homogeneous)

    # -- laws ---------------------------------------------------------------------
    def torque_state(self, q, dq, w) -> tuple[np.ndarray, np.ndarray]:
        """Where the laws compute the torque of the command ``w`` [rad/s²]: the half-step state.

        ``θ + θ̇Δt/2 + w(Δt/2)²/2`` and ``θ̇ + wΔt/2``, or the measured state if ``half_step`` is
        off [rad, rad/s].
        """
        if self.cfg.controller.half_step:
            h = self.cfg.controller.dt / 2
            q, dq = q + dq * h + 0.5 * w * h**2, dq + w * h
        return q, dq

    def torque(self, q, dq, w) -> np.ndarray:
        """The torque the laws apply for the command ``w`` [rad/s²]: RNEA at :meth:`torque_state` [N·m]."""
        n = self.n
        q, dq, w = (as_input(k, v, (n,)) for k, v in (("q", q), ("dq", dq), ("w", w)))
        return self._rnea(*self.torque_state(q, dq, w), w)

    def _error(self, q, dq, qd_preview):
        theta_d = qd_preview.reshape(-1, order="F")  # Θd(k+1) of (24): columns stacked
        return theta_d - self.I_a @ q - self.I_b @ dq  # E_θ(k+1|k), eq (29)

    @property
    def delay(self) -> int:
        """``[controller] delay`` [periods]: the predicting laws take ``w_flight`` and return ``w_flight_next``."""
        return self.cfg.controller.delay

    def predicted(self, q, dq, w_flight, z=None) -> tuple[np.ndarray, np.ndarray]:
        """The state when the torque acts [rad, rad/s]: ``(q, dq)`` after the commands in flight.

        Each column of ``w_flight`` (``n × delay``, oldest first) held for a period, plus the
        integral's estimate of the disturbance, the acceleration ``−K K_I C z`` the integral
        adds (``docs/design/delay.md``); ``w_flight`` ``None``: the measured state.
        """
        if w_flight is None:
            return q, dq
        w_flight = self._flight_columns(w_flight)
        estimate = 0.0 if z is None else -(self.K @ self.K_I @ self.C @ z)
        dt = self.cfg.controller.dt
        for j in range(self.delay):
            a = w_flight[:, j] + estimate
            q, dq = q + dq * dt + 0.5 * a * dt**2, dq + a * dt
        return q, dq

    def _flight_columns(self, w_flight) -> np.ndarray:
        """``w_flight`` as ``n × delay`` (one period's may come as an ``n``-vector, as the C's other columns do)."""
        shape = flight_arg(self.delay).array_shape(self.n, self.p)
        return as_input("w_flight", w_flight, shape).reshape(self.n, self.delay, order="F")

    def _flight(self, outputs: tuple, w, w_flight) -> tuple:
        """``outputs``, then ``w_flight_next`` (``w_flight`` shifted, ``w`` last) when a delay is compensated."""
        if w_flight is None:
            return outputs
        after = np.column_stack([self._flight_columns(w_flight)[:, 1:], w])
        return (*outputs, after.reshape(flight_arg(self.delay).array_shape(self.n, self.p), order="F"))

    def joint_mpc(self, q, dq, qd_preview, w_flight=None):
        """Joint-space MPC torque, eqs (29), (33), (36) [N·m] (and ``w_flight_next`` with a delay)."""
        n, p = self.n, self.p
        q, dq = as_input("q", q, (n,)), as_input("dq", dq, (n,))
        qd_preview = as_input("qd_preview", qd_preview, (n, p))
        q, dq = self.predicted(q, dq, w_flight)
        w = self.K @ self._error(q, dq, qd_preview)  # (33)
        tau = self.command(self.torque(q, dq, w), q, dq)
        return tau if w_flight is None else self._flight((tau,), w, w_flight)

    def objective(self, q, dq, qd_preview, z_next=None) -> float:
        """The objective (21) at the law's optimum ``W*`` (32).

        ``J = ‖Γθ(Θ(k+1|k) − Θd)‖² + ‖Γw W*‖²`` with ``Θ(k+1|k) − Θd = AW* − E``; for MPC-I
        pass ``z_next`` and ``E`` is ``E*`` of (53), the error the law minimises.
        """
        n, p = self.n, self.p
        q, dq = as_input("q", q, (n,)), as_input("dq", dq, (n,))
        e = self._error(q, dq, as_input("qd_preview", qd_preview, (n, p)))
        if z_next is not None:
            e = e + self.K_I @ (self.C @ as_input("z", z_next, (n,)))
        w_opt = self.W_of_E @ e
        return float(np.sum((self.G_theta @ (self.A @ w_opt - e)) ** 2) + np.sum((self.G_w @ w_opt) ** 2))

    def joint_mpci(self, q, dq, qd_now, qd_preview, z, w_flight=None) -> tuple[np.ndarray, ...]:
        """Joint-space MPC-I (Algorithm 1): ``(tau [N·m], z_next [rad·s])`` (and ``w_flight_next`` with a delay)."""
        n = self.n
        q, dq = as_input("q", q, (n,)), as_input("dq", dq, (n,))
        z = as_input("z", z, (n,))
        tau, z_next, w = self._mpci(*self.predicted(q, dq, w_flight, z), qd_now, qd_preview, z)
        return self._flight((tau, z_next), w, w_flight)

    def _mpci(self, q, dq, qd_now, qd_preview, z) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Algorithm 1 at the state ``(q, dq)``: ``(tau, z_next, w_I*)``."""
        n, p = self.n, self.p
        qd_now = as_input("qd_now", qd_now, (n,))
        qd_preview = as_input("qd_preview", qd_preview, (n, p))
        z_next = z + (qd_now - q) * self.cfg.controller.dt  # lines 5-7: θe = θd − θ, integrated
        e_star = self._error(q, dq, qd_preview) + self.K_I @ (self.C @ z_next)  # (53)
        w = self.K @ e_star  # (62)
        return self.command(self.torque(q, dq, w), q, dq), z_next, w  # (61), (63)-(64)

    # -- the laws users would pick instead ---------------------------------------
    @functools.cached_property
    def loop_polynomial(self) -> tuple[float, float, float]:
        """``(σ₀ [1/s²], σ₁ [1/s], κ [1/s³])`` of joint 0 from the gain matrices: MPC-I's ``s³ + σ₁s² + σ₀s + κ``."""
        n, dt = self.n, self.cfg.controller.dt
        row = self.K[0, 0::n]  # joint 0's k_i, i = 1..p
        kappa = float((self.K @ self.K_I @ self.C)[0, 0])
        return float(row.sum()), float(dt * np.arange(1, self.p + 1) @ row), kappa

    def _ct(self, q, dq, qd_now, dqd_now, ddqd_now):
        n = self.n
        names = ("q", "dq", "qd_now", "dqd_now", "ddqd_now")
        args = [as_input(k, v, (n,)) for k, v in zip(names, (q, dq, qd_now, dqd_now, ddqd_now), strict=True)]
        s0, s1, _ = self.loop_polynomial
        return args, args[4] + s0 * (args[2] - args[0]) + s1 * (args[3] - args[1])

    def ct_pd(self, q, dq, qd_now, dqd_now, ddqd_now) -> np.ndarray:
        """Computed-torque PD [N·m] (:mod:`mpci_codegen.control.baselines`)."""
        (q, dq, *_), w = self._ct(q, dq, qd_now, dqd_now, ddqd_now)
        return self.command(self._rnea(q, dq, w), q, dq)

    def ct_pid(self, q, dq, qd_now, dqd_now, ddqd_now, z) -> tuple[np.ndarray, np.ndarray]:
        """Computed-torque PID: ``(tau [N·m], z_next [rad·s])``."""
        (q, dq, qd, *_), w = self._ct(q, dq, qd_now, dqd_now, ddqd_now)
        z_next = as_input("z", z, (self.n,)) + (qd - q) * self.cfg.controller.dt
        return self.command(self._rnea(q, dq, w + self.loop_polynomial[2] * z_next), q, dq), z_next

    def joint_impedance(self, q, dq, qd_now, dqd_now) -> np.ndarray:
        """Joint impedance ``K e + D ė + h`` [N·m], with Pinocchio's bias torques (and the model's joint terms)."""
        n = self.n
        q, dq, qd, dqd = (
            as_input(k, v, (n,)) for k, v in (("q", q), ("dq", dq), ("qd_now", qd_now), ("dqd_now", dqd_now))
        )
        k, d = self.impedance_gains
        return self.command(k * (qd - q) + d * (dqd - dq) + self._rnea(q, dq, np.zeros(n)), q, dq)

    @functools.cached_property
    def impedance_gains(self) -> tuple[np.ndarray, np.ndarray]:
        """``(K, D)`` of joint impedance: ``[baselines]``'s, else ``M_jj σ₀``, ``M_jj σ₁`` at the ranges' middle."""
        from ..control.posture import range_middle

        mass = np.diag(pin.crba(self._model, self._model.createData(), range_middle(self.robot)))
        s0, s1, _ = self.loop_polynomial
        b = self.cfg.baselines
        k = mass * s0 if b.stiffness == "auto" else np.array(b.stiffness, dtype=float)
        d = mass * s1 if b.damping == "auto" else np.array(b.damping, dtype=float)
        return k, d

    # -- task space ---------------------------------------------------------------
    def body_jacobian(self, q) -> np.ndarray:
        """Body Jacobian of the end-effector frame, rows ``[ω; v]`` (Pinocchio's LOCAL, reordered)."""
        q = as_input("q", q, (self.n,))
        pin.computeJointJacobians(self._model, self._data, q)
        pin.framesForwardKinematics(self._model, self._data, q)
        jac = pin.getFrameJacobian(self._model, self._data, self.robot.frame_id, pin.LOCAL)
        return np.vstack([jac[3:], jac[:3]])

    def position_jacobian(self, q) -> np.ndarray:
        """The 3×n Jacobian of the end-effector frame's origin in base axes (Pinocchio's LOCAL_WORLD_ALIGNED) [m]."""
        q = as_input("q", q, (self.n,))
        pin.computeJointJacobians(self._model, self._data, q)
        pin.framesForwardKinematics(self._model, self._data, q)
        return np.array(pin.getFrameJacobian(self._model, self._data, self.robot.frame_id, pin.LOCAL_WORLD_ALIGNED)[:3])

    @functools.cached_property
    def task_rows(self) -> int:
        """The rows of the task law: 6 (the pose) for n ≥ 6 joints, 3 (the position only) for 3 to 5."""
        return task_rows(self.n)

    @functools.cached_property
    def posture(self) -> tuple[float, np.ndarray] | None:
        """``(k_ns Δt, q_rest)`` of the null-space posture objective, or ``None`` (no joint to spare)."""
        return nullspace_for(self.cfg, self.robot)

    def _dls(self, jac, twist, s0=None):
        """The damped least-squares step ``J†V``; with ``s0``, ``s0 + J†(V − J s0)``."""
        if s0 is not None:
            return s0 + self._dls(jac, twist - jac @ s0)
        lam2 = self.cfg.task.damping**2
        if jac.shape[1] >= jac.shape[0]:
            return jac.T @ np.linalg.solve(jac @ jac.T + lam2 * np.eye(jac.shape[0]), twist)
        return np.linalg.solve(jac.T @ jac + lam2 * np.eye(jac.shape[1]), jac.T @ twist)

    def nik_preview(self, q, T_preview) -> np.ndarray:
        """``θd(k+1) … θd(k+p)`` (columns of an ``n × p`` array) of Algorithm 2, eqs (68)-(69).

        For fewer than 6 joints the position-only chain: ``J_p(θ)† (p_d(k+i) − p_d(k+i-1))``,
        the rotations ignored. With joints to spare (:attr:`posture`), each step is
        ``s0 + J†(V − J s0)``, ``s0 = k_ns Δt (q_rest − θ)`` (``docs/arms.md``).
        """
        q = as_input("q", q, (self.n,))
        T_preview = as_input("T_preview", T_preview, (4, 4 * self.p))
        check_poses("T_preview", T_preview, self.safety.pose_tolerance)
        rows, posture = self.task_rows, self.posture
        pin.framesForwardKinematics(self._model, self._data, q)
        T_prev = pin.SE3(self._data.oMf[self.robot.frame_id])  # T_d(k) = T_h(k)
        theta, columns = q.copy(), []
        for i in range(self.p):
            T_i = pin.SE3(T_preview[:, 4 * i : 4 * i + 4])
            if rows == 6:
                log = pin.log6(T_prev.inverse() * T_i)  # (68), Pinocchio orders [v; ω]
                jac, task = self.body_jacobian(theta), np.r_[log.angular, log.linear]
            else:  # the position only, in base axes
                jac, task = self.position_jacobian(theta), T_i.translation - T_prev.translation
            s0 = None if posture is None else posture[0] * (posture[1] - theta)
            theta = theta + self._dls(jac, task, s0)  # (69)
            columns.append(theta)
            T_prev = T_i
        return np.column_stack(columns)

    def task_nik(self, q, dq, T_preview, qd_prev, z, w_flight=None):
        """MPC-I_NIK (Algorithm 2): ``(tau [N·m], z_next [rad·s], qd_next [rad])`` (and ``w_flight_next``).

        ``qd_prev`` is last step's ``θd(k+1)`` (``q(0)`` at the start); ``qd_next`` is this
        step's ``θd(k+1)``, to be passed as ``qd_prev`` at the next step. With a delay, the
        chain starts from the predicted state's pose.
        """
        n = self.n
        z = as_input("z", z, (n,))
        q, dq = self.predicted(as_input("q", q, (n,)), as_input("dq", dq, (n,)), w_flight, z)
        preview = self.nik_preview(q, T_preview)
        tau, z_next, w = self._mpci(q, dq, qd_prev, preview, z)
        return self._flight((tau, z_next, preview[:, 0].copy()), w, w_flight)

    @functools.cached_property
    def _ur_geometry(self):
        from ..control.ur_ik import ur_geometry

        return ur_geometry(self.robot)

    def inverse_kinematics(self, T, seed) -> tuple[list[float], float]:
        """The closed-form UR solution for the pose ``T`` nearest ``seed`` [rad]: ``(q, reached)``.

        ``reached`` is 1.0, or 0.0 if ``T`` is out of reach (``q`` is then ``seed``).
        """
        from ..control.ur_ik import NUMPY_OPS, ik_nearest

        return ik_nearest(self._ur_geometry, T, list(seed), NUMPY_OPS)

    def ik_preview(self, T_now, T_preview, qd_prev):
        """``(θd(k), [θd(k+1) … θd(k+p)] as n × p, unreachable count)`` by closed-form UR IK.

        The inverse kinematics is :mod:`mpci_codegen.control.ur_ik` on floats: the same algorithm
        the C runs (its correctness is tested against Pinocchio's forward kinematics).
        """
        T_now = as_input("T_now", T_now, (4, 4))
        T_preview = as_input("T_preview", T_preview, (4, 4 * self.p))
        check_poses("T_now", T_now, self.safety.pose_tolerance)
        check_poses("T_preview", T_preview, self.safety.pose_tolerance)
        prev = list(as_input("qd_prev", qd_prev, (self.n,)))
        thetas, missed = [], 0.0
        for T in [T_now] + [T_preview[:, 4 * i : 4 * i + 4] for i in range(self.p)]:
            q_i, reached = self.inverse_kinematics(T, prev)
            missed += 1.0 - float(reached)
            thetas.append(np.array(q_i, dtype=float))
            prev = list(q_i)
        return thetas[0], np.column_stack(thetas[1:]), missed

    def task_ik(self, q, dq, T_now, T_preview, qd_prev, z, w_flight=None):
        """MPC-I_IK (eq (65)): ``(tau [N·m], z_next [rad·s], qd_next [rad], unreachable [1])`` (and ``w_flight_next``).

        ``qd_prev`` is last step's θd(k) (``q(0)`` at the start); ``qd_next`` is this step's
        θd(k). ``unreachable`` counts the poses of ``T_now, T_preview`` without a solution.
        """
        n = self.n
        z = as_input("z", z, (n,))
        q, dq = self.predicted(as_input("q", q, (n,)), as_input("dq", dq, (n,)), w_flight, z)
        theta_now, preview, missed = self.ik_preview(T_now, T_preview, qd_prev)
        tau, z_next, w = self._mpci(q, dq, theta_now, preview, z)
        return self._flight((tau, z_next, theta_now, np.array([missed])), w, w_flight)
