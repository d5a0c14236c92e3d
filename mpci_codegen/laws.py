"""Stage 3 of the pipeline: the per-step control laws as CasADi functions.

Joint space, Section III-A. With ``K_mpc = k ⊗ I_n`` (:func:`~mpci_codegen.mpc.k_mpc_row`)
the first optimal acceleration (33) reduces to ``n``-vector algebra on the preview
columns ``θd(k+i)``:

    w* = Σ_i k_i (θd(k+i) − θ − iΔt θ̇)                        (29), (33)
       = Σ_i k_i θd(k+i) − σ₀ θ − σ₁ θ̇,   σ₀ = Σ k_i,  σ₁ = Δt Σ i k_i.

MPC-I (Algorithm 1) adds the integral state ``z = Σ θe Δt`` with ``θe = θd − θ`` (39):
``z ← z + (θd(k) − θ)Δt`` (line 7, before use), ``S_θe = (c ⊗ I) z`` with
``c_i = 2i+1`` (55), and ``E* = E + K_I S_θe`` with ``K_I = diag(K_I,i)/Δt ⊗ I`` (53),
(54), so ``w_I* = w* + κ z`` with ``κ = Σ_i k_i K_I,i (2i+1) / Δt``.

The torque (36)/(61) ``τ = M(θ̃) w + h(θ̃, θ̃̇)`` is one RNEA call with acceleration
``w``, at the half-step state (63)-(64) ``θ̃ = θ + θ̇Δt/2 + w(Δt/2)²/2``,
``θ̃̇ = θ̇ + wΔt/2`` when ``half_step`` is set, else at ``(θ, θ̇)``.

Units: θ in rad, θ̇ in rad/s, z in rad·s, τ in N·m.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import casadi as ca

from .config import LAW_NAMES, ControllerConfig
from .dynamics import forward_kinematics, joint_trig, rnea, shift_trig
from .errors import CodegenError
from .mpc import integral_coefficients, k_mpc_row
from .robot import RobotModel
from .task import ik_chain, nik_chain

__all__ = ["JointGains", "joint_gains", "build_functions", "n_operations", "LAWS"]

#: The functions every generated file contains, in order, with their argument names.
LAWS: dict[str, tuple[tuple[str, ...], tuple[str, ...]]] = {
    "rnea": (("q", "dq", "ddq"), ("tau",)),
    "fk": (("q",), ("T",)),
    "joint_mpc": (("q", "dq", "qd_preview"), ("tau",)),
    "joint_mpci": (("q", "dq", "qd_now", "qd_preview", "z"), ("tau", "z_next")),
    "task_nik": (("q", "dq", "T_preview", "qd_prev", "z"), ("tau", "z_next", "qd_next")),
    "task_ik": (("q", "dq", "T_now", "T_preview", "qd_prev", "z"), ("tau", "z_next", "qd_next", "unreachable")),
}


@dataclass(frozen=True)
class JointGains:
    """Scalar constants of the joint-space laws (all exact functions of the config).

    Attributes:
        k: the row of ``K_mpc = k ⊗ I_n`` (p values) [1/s²].
        sigma0: Σ k_i [1/s²]; ``sigma1``: Δt Σ i k_i [1/s].
        kappa: Σ k_i K_I,i (2i+1) / Δt [1/s³], the integral gain on ``z``.

    """

    k: tuple[float, ...]
    sigma0: float
    sigma1: float
    kappa: float


def joint_gains(cfg: ControllerConfig) -> JointGains:
    """The constants of :class:`JointGains` for a configuration."""
    k = k_mpc_row(cfg.p, cfg.m, cfg.dt, cfg.gamma_theta, cfg.gamma_w)
    c = integral_coefficients(cfg.p)
    return JointGains(
        k=tuple(float(x) for x in k),
        sigma0=math.fsum(k),
        sigma1=cfg.dt * math.fsum((i + 1) * k[i] for i in range(cfg.p)),
        kappa=math.fsum(k[i] * cfg.k_i[i] * c[i] for i in range(cfg.p)) / cfg.dt,
    )


def _torque(robot: RobotModel, cfg: ControllerConfig, q, dq, w, trig=None):
    """RNEA with acceleration ``w``; ``trig`` = (cos, sin) of ``q`` if at hand (task laws)."""
    if cfg.half_step:
        h = cfg.dt / 2
        shift = dq * h + 0.5 * w * h * h
        return rnea(robot, q + shift, dq + w * h, w, None if trig is None else shift_trig(trig, shift))
    return rnea(robot, q, dq, w, trig)


def _acceleration(gains: JointGains, q, dq, qd_preview):
    acc = -gains.sigma0 * q - gains.sigma1 * dq
    for i, ki in enumerate(gains.k):
        acc = acc + ki * qd_preview[:, i]
    return acc


def _mpci(robot: RobotModel, cfg: ControllerConfig, gains: JointGains, q, dq, qd_now, qd_preview, z, trig=None):
    """Algorithm 1 lines 5-12: ``(tau, z_next)`` of MPC-I for an ``n × p`` SX preview."""
    z_next = z + (qd_now - q) * cfg.dt
    w_i = _acceleration(gains, q, dq, qd_preview) + gains.kappa * z_next
    return _torque(robot, cfg, q, dq, w_i, trig), z_next


def build_functions(robot: RobotModel, cfg: ControllerConfig) -> dict[str, ca.Function]:
    """The CasADi functions ``cfg.laws`` of :data:`LAWS`, named ``<prefix>_<law>``.

    Inputs and outputs are dense (``qd_preview`` is ``n × p``, column ``i`` is
    ``θd(k+i)``; ``T_preview`` is ``4 × 4p``, the poses ``T_d(k+1) … T_d(k+p)`` side by
    side; ``T`` and ``T_now`` are 4×4), so the C layout is column-major.

    Raises:
        CodegenError: ``task_ik`` for a robot that is not of the UR family.

    """
    n, p = robot.n, cfg.p
    gains = joint_gains(cfg)
    q, dq, ddq = ca.SX.sym("q", n), ca.SX.sym("dq", n), ca.SX.sym("ddq", n)
    qd_now, qd_prev, z = ca.SX.sym("qd_now", n), ca.SX.sym("qd_prev", n), ca.SX.sym("z", n)
    qd_preview = ca.SX.sym("qd_preview", n, p)
    T_now, T_preview = ca.SX.sym("T_now", 4, 4), ca.SX.sym("T_preview", 4, 4 * p)
    opts = {"cse": True}

    def fn(law, inputs, outputs):
        names_in, names_out = LAWS[law]
        return ca.Function(f"{cfg.prefix}_{law}", inputs, outputs, list(names_in), list(names_out), opts)

    def task_nik():
        trig = joint_trig(robot, q)  # shared by fk(q), J(q) and, shifted, the chain and the half step
        preview = ca.horzcat(*nik_chain(robot, q, T_preview, p, cfg.damping, trig))
        tau, z_next = _mpci(robot, cfg, gains, q, dq, qd_prev, preview, z, trig)  # θd(k) = last step's θd(k+1)
        return fn("task_nik", [q, dq, T_preview, qd_prev, z], [tau, z_next, preview[:, 0]])

    def task_ik():
        from .ur_ik import NotURFamilyError, ur_geometry

        try:
            geometry = ur_geometry(robot)
        except NotURFamilyError as exc:
            raise CodegenError(f'{exc}; remove "task_ik" from output.laws to emit the other functions') from exc
        theta_now, columns, unreachable = ik_chain(geometry, T_now, T_preview, qd_prev, p)
        tau, z_next = _mpci(robot, cfg, gains, q, dq, theta_now, ca.horzcat(*columns), z)
        return fn("task_ik", [q, dq, T_now, T_preview, qd_prev, z], [tau, z_next, theta_now, unreachable])

    builders = {
        "rnea": lambda: fn("rnea", [q, dq, ddq], [rnea(robot, q, dq, ddq)]),
        "fk": lambda: fn("fk", [q], [forward_kinematics(robot, q)]),
        "joint_mpc": lambda: fn(
            "joint_mpc", [q, dq, qd_preview], [_torque(robot, cfg, q, dq, _acceleration(gains, q, dq, qd_preview))]
        ),
        "joint_mpci": lambda: fn(
            "joint_mpci", [q, dq, qd_now, qd_preview, z], list(_mpci(robot, cfg, gains, q, dq, qd_now, qd_preview, z))
        ),
        "task_nik": task_nik,
        "task_ik": task_ik,
    }
    return {law: builders[law]() for law in cfg.laws}


def n_operations(f: ca.Function) -> int:
    """Arithmetic operations of an SX function (instructions less inputs, outputs, constants)."""
    ops = 0
    for k in range(f.n_instructions()):
        op = f.instruction_id(k)
        if op not in (ca.OP_INPUT, ca.OP_OUTPUT, ca.OP_CONST, ca.OP_PARAMETER):
            ops += 1
    return ops


assert tuple(LAWS) == LAW_NAMES
