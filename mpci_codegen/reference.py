"""The NumPy reference of the control laws: Pinocchio numerics and NumPy linear algebra.

Independent of the CasADi path on purpose, so that agreement means something:
the dynamics are Pinocchio's own ``rnea`` and ``framesForwardKinematics``, and the
gains are the full Kronecker matrices of :mod:`mpci_codegen.mpc` solved with
``numpy.linalg.solve``, applied as the paper writes them (29), (33), (53)-(55), (62):

    E* = Θd − I_a θ − I_b θ̇ + K_I S_θe,   S_θe = (c ⊗ I) z_next,   w = K_mpc E*.

The functions have the same signatures as the generated C (see
:class:`mpci_codegen.runtime.GeneratedLibrary`).
"""

from __future__ import annotations

import functools

import numpy as np
import pinocchio as pin

from .config import ControllerConfig
from .inputs import as_input
from .mpc import hessian, integral_coefficients, k_mpc, prediction_matrices, weight_matrices
from .robot import RobotModel
from .safety import check_poses, safety_for

__all__ = ["Reference"]


class Reference:
    """Reference implementation of ``rnea``, ``fk``, ``joint_mpc`` and ``joint_mpci``.

    Args:
        robot: the loaded robot.
        cfg: the controller configuration (its ``dt``, ``p``, ``m``, weights, ``k_i``,
            ``half_step``).

    """

    def __init__(self, robot: RobotModel, cfg: ControllerConfig):
        self.robot, self.cfg = robot, cfg
        self.n, self.p = robot.n, cfg.p
        self._model = robot.model
        self._data = robot.model.createData()
        n, p = self.n, self.p
        self.I_a, self.I_b, self.A = prediction_matrices(n, p, cfg.m, cfg.dt)
        self.K_mpc = k_mpc(n, p, cfg.m, cfg.dt, cfg.gamma_theta, cfg.gamma_w)
        self.K_I = np.kron(np.diag(cfg.k_i), np.eye(n)) / cfg.dt
        self.C = np.kron(integral_coefficients(p).reshape(p, 1), np.eye(n))
        self.G_theta, self.G_w = weight_matrices(n, cfg.gamma_theta, cfg.gamma_w)
        self.H = hessian(self.A, self.G_theta, self.G_w)

    @functools.cached_property
    def safety(self):
        """The torque, joint and pose limits of the configuration (:mod:`mpci_codegen.safety`)."""
        return safety_for(self.cfg, self.robot)

    # -- dynamics -----------------------------------------------------------------
    def rnea(self, q, dq, ddq) -> np.ndarray:
        """``tau = M(q) ddq + h(q, dq)`` [N·m] from Pinocchio's ``rnea``."""
        n = self.n
        q, dq, ddq = (as_input(k, v, (n,)) for k, v in (("q", q), ("dq", dq), ("ddq", ddq)))
        return np.array(pin.rnea(self._model, self._data, q, dq, ddq))

    def fk(self, q) -> np.ndarray:
        """Pose ``T`` (4×4) of the end-effector frame in the base frame."""
        q = as_input("q", q, (self.n,))
        pin.framesForwardKinematics(self._model, self._data, q)
        return np.array(self._data.oMf[self.robot.frame_id].homogeneous)

    # -- laws ---------------------------------------------------------------------
    def _torque(self, q, dq, w):
        if self.cfg.half_step:
            h = self.cfg.dt / 2
            q, dq = q + dq * h + 0.5 * w * h**2, dq + w * h
        return np.array(pin.rnea(self._model, self._data, q, dq, w))

    def _error(self, q, dq, qd_preview):
        theta_d = qd_preview.reshape(-1, order="F")  # Θd(k+1) of (24): columns stacked
        return theta_d - self.I_a @ q - self.I_b @ dq  # E_θ(k+1|k), eq (29)

    def joint_mpc(self, q, dq, qd_preview) -> np.ndarray:
        """Joint-space MPC torque, eqs (29), (33), (36) [N·m]."""
        n, p = self.n, self.p
        q, dq = as_input("q", q, (n,)), as_input("dq", dq, (n,))
        qd_preview = as_input("qd_preview", qd_preview, (n, p))
        w = self.K_mpc @ self._error(q, dq, qd_preview)
        return self._torque(q, dq, w)

    def objective(self, q, dq, qd_preview, z_next=None) -> float:
        """The objective (21) at the law's optimum ``W* = H⁻¹AᵀΓθᵀΓθE`` (32).

        ``J = ‖Γθ(Θ(k+1|k) − Θd)‖² + ‖Γw W*‖²`` with ``Θ(k+1|k) − Θd = AW* − E``; for MPC-I
        pass ``z_next`` and ``E`` is ``E*`` of (53), the error the law minimises.
        """
        n, p = self.n, self.p
        q, dq = as_input("q", q, (n,)), as_input("dq", dq, (n,))
        e = self._error(q, dq, as_input("qd_preview", qd_preview, (n, p)))
        if z_next is not None:
            e = e + self.K_I @ (self.C @ as_input("z", z_next, (n,)))
        q_t = self.G_theta.T @ self.G_theta
        w_opt = np.linalg.solve(self.H, self.A.T @ q_t @ e)
        return float(np.sum((self.G_theta @ (self.A @ w_opt - e)) ** 2) + np.sum((self.G_w @ w_opt) ** 2))

    def joint_mpci(self, q, dq, qd_now, qd_preview, z) -> tuple[np.ndarray, np.ndarray]:
        """Joint-space MPC-I (Algorithm 1): returns ``(tau [N·m], z_next [rad·s])``."""
        n, p = self.n, self.p
        q, dq = as_input("q", q, (n,)), as_input("dq", dq, (n,))
        qd_now = as_input("qd_now", qd_now, (n,))
        qd_preview = as_input("qd_preview", qd_preview, (n, p))
        z = as_input("z", z, (n,))
        z_next = z + (qd_now - q) * self.cfg.dt  # lines 5-7: θe = θd − θ, integrated
        e_star = self._error(q, dq, qd_preview) + self.K_I @ (self.C @ z_next)  # (53)
        w = self.K_mpc @ e_star  # (62)
        return self._torque(q, dq, w), z_next  # (61), (63)-(64)

    # -- task space ---------------------------------------------------------------
    def body_jacobian(self, q) -> np.ndarray:
        """Body Jacobian of the end-effector frame, rows ``[ω; v]`` (Pinocchio's LOCAL, reordered)."""
        q = as_input("q", q, (self.n,))
        pin.computeJointJacobians(self._model, self._data, q)
        pin.framesForwardKinematics(self._model, self._data, q)
        jac = pin.getFrameJacobian(self._model, self._data, self.robot.frame_id, pin.LOCAL)
        return np.vstack([jac[3:], jac[:3]])

    def _dls(self, jac, twist):
        lam2 = self.cfg.damping**2
        if jac.shape[1] >= jac.shape[0]:
            return jac.T @ np.linalg.solve(jac @ jac.T + lam2 * np.eye(jac.shape[0]), twist)
        return np.linalg.solve(jac.T @ jac + lam2 * np.eye(jac.shape[1]), jac.T @ twist)

    def nik_preview(self, q, T_preview) -> np.ndarray:
        """``θd(k+1) … θd(k+p)`` (columns of an ``n × p`` array) of Algorithm 2, eqs (68)-(69)."""
        q = as_input("q", q, (self.n,))
        T_preview = as_input("T_preview", T_preview, (4, 4 * self.p))
        check_poses("T_preview", T_preview, self.safety.pose_tolerance)
        pin.framesForwardKinematics(self._model, self._data, q)
        T_prev = pin.SE3(self._data.oMf[self.robot.frame_id])  # T_d(k) = T_h(k)
        theta, columns = q.copy(), []
        for i in range(self.p):
            T_i = pin.SE3(T_preview[:, 4 * i : 4 * i + 4])
            log = pin.log6(T_prev.inverse() * T_i)  # (68), Pinocchio orders [v; ω]
            theta = theta + self._dls(self.body_jacobian(theta), np.r_[log.angular, log.linear])  # (69)
            columns.append(theta)
            T_prev = T_i
        return np.column_stack(columns)

    def task_nik(self, q, dq, T_preview, qd_prev, z):
        """MPC-I_NIK (Algorithm 2): ``(tau [N·m], z_next [rad·s], qd_next [rad])``.

        ``qd_prev`` is last step's ``θd(k+1)`` (``q(0)`` at the start); ``qd_next`` is this
        step's ``θd(k+1)``, to be passed as ``qd_prev`` at the next step.
        """
        preview = self.nik_preview(q, T_preview)
        tau, z_next = self.joint_mpci(q, dq, qd_prev, preview, z)
        return tau, z_next, preview[:, 0].copy()

    def ik_preview(self, T_now, T_preview, qd_prev):
        """``(θd(k), [θd(k+1) … θd(k+p)] as n × p, unreachable count)`` by closed-form UR IK.

        The inverse kinematics is :mod:`mpci_codegen.ur_ik` on floats: the same algorithm
        the C runs (its correctness is tested against Pinocchio's forward kinematics).
        """
        from .ur_ik import NUMPY_OPS, ik_nearest, ur_geometry

        if not hasattr(self, "_ur_geometry"):
            self._ur_geometry = ur_geometry(self.robot)
        T_now = as_input("T_now", T_now, (4, 4))
        T_preview = as_input("T_preview", T_preview, (4, 4 * self.p))
        check_poses("T_now", T_now, self.safety.pose_tolerance)
        check_poses("T_preview", T_preview, self.safety.pose_tolerance)
        prev = list(as_input("qd_prev", qd_prev, (self.n,)))
        thetas, missed = [], 0.0
        for T in [T_now] + [T_preview[:, 4 * i : 4 * i + 4] for i in range(self.p)]:
            q_i, reached = ik_nearest(self._ur_geometry, T, prev, NUMPY_OPS)
            missed += 1.0 - float(reached)
            thetas.append(np.array(q_i, dtype=float))
            prev = list(q_i)
        return thetas[0], np.column_stack(thetas[1:]), missed

    def task_ik(self, q, dq, T_now, T_preview, qd_prev, z):
        """MPC-I_IK (eq (65)): ``(tau [N·m], z_next [rad·s], qd_next [rad], unreachable [1])``.

        ``qd_prev`` is last step's θd(k) (``q(0)`` at the start); ``qd_next`` is this step's
        θd(k). ``unreachable`` counts the poses of ``T_now, T_preview`` without a solution.
        """
        theta_now, preview, missed = self.ik_preview(T_now, T_preview, qd_prev)
        tau, z_next = self.joint_mpci(q, dq, theta_now, preview, z)
        return tau, z_next, theta_now, np.array([missed])
