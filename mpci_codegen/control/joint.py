"""Joint-space MPC and MPC-I (Section III-A) as CasADi expressions.

With ``K_mpc = k ⊗ I_n`` (:func:`~mpci_codegen.control.mpc.k_mpc_row`) the first optimal
acceleration (33) reduces to ``n``-vector algebra on the preview columns ``θd(k+i)``:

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

from ..config import ControllerConfig
from ..model.dynamics import rnea, shift_trig
from ..model.robot import RobotModel
from .mpc import integral_coefficients, k_mpc_row

__all__ = ["JointGains", "joint_gains", "torque", "acceleration", "mpci", "predict"]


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
    k = k_mpc_row(
        cfg.controller.p, cfg.controller.m, cfg.controller.dt, cfg.controller.gamma_theta, cfg.controller.gamma_w
    )
    c = integral_coefficients(cfg.controller.p)
    return JointGains(
        k=tuple(float(x) for x in k),
        sigma0=math.fsum(k),
        sigma1=cfg.controller.dt * math.fsum((i + 1) * k[i] for i in range(cfg.controller.p)),
        kappa=math.fsum(k[i] * cfg.controller.k_i[i] * c[i] for i in range(cfg.controller.p)) / cfg.controller.dt,
    )


def torque(robot: RobotModel, cfg: ControllerConfig, q, dq, w, trig=None):
    """(36)/(61): RNEA with acceleration ``w`` [N·m]; ``trig`` = (cos, sin) of ``q`` if at hand (task laws)."""
    if cfg.controller.half_step:
        h = cfg.controller.dt / 2
        shift = dq * h + 0.5 * w * h * h
        return rnea(robot, q + shift, dq + w * h, w, None if trig is None else shift_trig(trig, shift))
    return rnea(robot, q, dq, w, trig)


def acceleration(gains: JointGains, q, dq, qd_preview):
    """(29), (33): MPC's first optimal acceleration ``w*`` [rad/s²] for an ``n × p`` preview."""
    acc = -gains.sigma0 * q - gains.sigma1 * dq
    for i, ki in enumerate(gains.k):
        acc = acc + ki * qd_preview[:, i]
    return acc


def mpci(robot: RobotModel, cfg: ControllerConfig, gains: JointGains, q, dq, qd_now, qd_preview, z, trig=None):
    """Algorithm 1 lines 5-12 for an ``n × p`` SX preview: ``(tau [N·m], z_next [rad·s], w_I* [rad/s²])``."""
    z_next = z + (qd_now - q) * cfg.controller.dt
    w_i = acceleration(gains, q, dq, qd_preview) + gains.kappa * z_next
    return torque(robot, cfg, q, dq, w_i, trig), z_next, w_i


def predict(dt: float, q, dq, w_flight, estimate):
    """The state when this step's torque acts: ``(θ̂, θ̂̇)`` after the commands in flight [rad, rad/s].

    Each joint a double integrator held over a period (the laws' own model), driven by each
    column of ``w_flight`` (``n × d``, oldest first) plus ``estimate``, the integral's estimate
    of the disturbance, ``−κ z`` [rad/s²] (``docs/design/delay.md``).
    """
    for j in range(w_flight.shape[1]):
        a = w_flight[:, j] + estimate
        q, dq = q + dt * dq + (dt * dt / 2) * a, dq + dt * a
    return q, dq
