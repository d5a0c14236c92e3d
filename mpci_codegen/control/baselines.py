"""The laws a control engineer would pick instead of MPC-I, as CasADi expressions, to be measured beside it.

* **Computed-torque PD** ``τ = M(θ)(θ̈d + K_p e + K_d ė) + h(θ, θ̇)``, ``e = θd − θ``;
* **computed-torque PID**, the same plus ``K_i z``, ``z = Σ e Δt`` (the stateful step's
  conditional integration is its anti-windup, as for MPC-I's ``z``);
* **joint impedance** ``τ = K e + D ė + h(θ, θ̇)``: a PD on each joint plus the Coriolis,
  centrifugal and gravity torques (libfranka's ``joint_impedance_control`` example, whose
  robot adds gravity itself: ``[output] gravity = "excluded"``).

The computed-torque gains are MPC-I's own loop polynomial: each joint of MPC-I closes
``s³ + σ₁s² + σ₀s + κ`` (:mod:`.joint`), so ``K_p = σ₀``, ``K_d = σ₁`` (and ``K_i = κ``) give the
continuous-time loop the same poles, the same bandwidth. Joint impedance's ``K`` and ``D`` are
``[baselines]``'s, by default ``M_jj σ₀`` and ``M_jj σ₁`` with ``M`` at the middle of the ranges.

Units: θ in rad, θ̇ in rad/s, θ̈ in rad/s², z in rad·s, τ in N·m, K in N·m/rad, D in N·m·s/rad.
"""

from __future__ import annotations

import casadi as ca
import numpy as np
import pinocchio as pin

from ..config import ControllerConfig
from ..errors import ConfigError
from ..model.dynamics import rnea
from ..model.robot import RobotModel
from .joint import JointGains
from .posture import range_middle

__all__ = ["impedance_gains", "build_ct_pd", "build_ct_pid", "build_joint_impedance"]


def impedance_gains(robot: RobotModel, cfg: ControllerConfig, gains: JointGains) -> tuple[np.ndarray, np.ndarray]:
    """Joint impedance's ``(K [N·m/rad], D [N·m·s/rad])``: ``[baselines]``'s, or MPC's loop on ``M``'s diagonal.

    Raises:
        ConfigError: a list whose length is not the robot's joint count.
    """
    mass = np.diag(pin.crba(robot.model, robot.model.createData(), range_middle(robot)))
    out = []
    for key, auto in (("stiffness", gains.sigma0), ("damping", gains.sigma1)):
        value = getattr(cfg.baselines, key)
        if value == "auto":
            out.append(mass * auto)
        elif len(value) != robot.n:
            raise ConfigError(f"baselines.{key}", f"has {len(value)} values, needs {robot.n} (one per joint)")
        else:
            out.append(np.array(value, dtype=float))
    return out[0], out[1]


def _pd(gains: JointGains, x):
    """``θ̈d + σ₀ e + σ₁ ė`` [rad/s²]."""
    return x["ddqd_now"] + gains.sigma0 * (x["qd_now"] - x["q"]) + gains.sigma1 * (x["dqd_now"] - x["dq"])


def build_ct_pd(robot, cfg, gains, x):
    """Computed-torque PD's torque [N·m]."""
    return [rnea(robot, x["q"], x["dq"], _pd(gains, x))]


def build_ct_pid(robot, cfg, gains, x):
    """Computed-torque PID's ``(τ [N·m], z_next [rad·s])``: ``z`` integrates ``e`` before use, as MPC-I's does."""
    z_next = x["z"] + (x["qd_now"] - x["q"]) * cfg.controller.dt
    return [rnea(robot, x["q"], x["dq"], _pd(gains, x) + gains.kappa * z_next), z_next]


def build_joint_impedance(robot, cfg, gains, x):
    """Joint impedance's torque ``K e + D ė + h(θ, θ̇)`` [N·m]."""
    k, d = impedance_gains(robot, cfg, gains)
    bias = rnea(robot, x["q"], x["dq"], ca.SX.zeros(robot.n))
    return [ca.DM(k) * (x["qd_now"] - x["q"]) + ca.DM(d) * (x["dqd_now"] - x["dq"]) + bias]
