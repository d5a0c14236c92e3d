"""The sections of a configuration that stand alone: ``[robot]``, ``[controller]``, ``[task]``, ``[safety]``.

Each a frozen dataclass whose fields are its table's keys, validated on construction, with the
value checks the other sections share. :mod:`mpci_codegen.config` puts them together (and holds
``[limits]`` and ``[output]``, which depend on the law registry) and reads the file.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from typing import Any

from .errors import ConfigError, positive_number

#: The longest actuation delay ``[controller] delay`` compensates [periods].
MAX_DELAY = 3

_C_IDENT = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")


def _set(section, name: str, value) -> None:
    object.__setattr__(section, name, value)


def _boolean(where: str, value) -> bool:
    if not isinstance(value, bool):
        raise ConfigError(where, f"must be true or false, got {value!r}")
    return value


def _text(where: str, value) -> str | None:
    if value is not None and (not isinstance(value, str) or not value):
        raise ConfigError(where, f"must be a non-empty string, got {value!r}")
    return value


def _per_joint_terms(where: str, value):
    """A joint term: ``None``, one number >= 0, or a list of them (one per joint)."""
    if value is None:
        return None
    vals = list(value) if isinstance(value, (list, tuple)) else [value]
    message = f"must be a number >= 0 or a list of them, one per joint; got {value!r}"
    if not vals:
        raise ConfigError(where, message)
    out = [positive_number(where, v, zero=True, error=lambda f, _m: ConfigError(f, message)) for v in vals]
    return tuple(out) if isinstance(value, (list, tuple)) else out[0]


@dataclass(frozen=True)
class RobotSection:
    """``[robot]``: which arm, its end-effector frame, the joints to lock, its known joint terms.

    Attributes:
        name: ``example-robot-data`` or shipped name (``"ur5"``), or ``None`` with ``urdf`` or ``mjcf``.
        urdf, mjcf: the path of a URDF or MuJoCo MJCF file, or a ROS ``package://PACKAGE/PATH``
            address (:mod:`mpci_codegen.model_files`), or ``None``.
        frame: end-effector frame name (a link, body, site or joint); ``None``: the named robot's.
        frame_kind: which frame a name means when several carry it (``"body"``, ``"joint"``,
            ``"fixed"``, ``"site"``), or ``None``.
        locked_joints: extra joints fixed at zero position (joints that do not move the frame,
            a gripper's, are locked without being listed).
        armature, damping, friction: the known joint terms, one number or n values >= 0
            [kg·m², N·m·s/rad, N·m]; ``None`` keeps the file's
            (:class:`~mpci_codegen.model.robot.JointTerms`).
        friction_smoothing: ``v_s`` of the smoothed Coulomb friction ``f tanh(θ̇/v_s)`` [rad/s].
        friction_compensation: include the Coulomb friction in the laws' model (default
            ``False``: at a 25 ms period it destabilises light joints; ``docs/arms.md``).

    """

    name: str | None = "ur5"
    urdf: str | None = None
    mjcf: str | None = None
    frame: str | None = None
    frame_kind: str | None = None
    locked_joints: tuple[str, ...] = ()
    armature: float | tuple[float, ...] | None = None
    damping: float | tuple[float, ...] | None = None
    friction: float | tuple[float, ...] | None = None
    friction_smoothing: float = 0.01
    friction_compensation: bool = False

    def __post_init__(self) -> None:
        if sum(x is not None for x in (self.name, self.urdf, self.mjcf)) != 1:
            raise ConfigError(
                "robot",
                "give exactly one of robot.name (a known robot), robot.urdf (a URDF file) "
                "and robot.mjcf (an MJCF file)",
            )
        for key in ("name", "urdf", "mjcf", "frame", "frame_kind"):
            _text(f"robot.{key}", getattr(self, key))
        if (self.urdf is not None or self.mjcf is not None) and self.frame is None:
            fmt = "URDF" if self.urdf is not None else "MJCF"
            raise ConfigError("robot.frame", f"a robot from a {fmt} file needs its end-effector frame name")
        if self.frame_kind is not None and self.frame_kind not in ("body", "joint", "fixed", "site"):
            raise ConfigError(
                "robot.frame_kind", f'must be "body", "joint", "fixed" or "site", got {self.frame_kind!r}'
            )
        for key in ("armature", "damping", "friction"):
            _set(self, key, _per_joint_terms(f"robot.{key}", getattr(self, key)))
        _set(
            self, "friction_smoothing", positive_number("robot.friction_smoothing", self.friction_smoothing, "[rad/s]")
        )
        _boolean("robot.friction_compensation", self.friction_compensation)
        locked = self.locked_joints
        if not isinstance(locked, (list, tuple)) or not all(isinstance(x, str) for x in locked):
            raise ConfigError("robot.locked_joints", f"must be a list of joint names, got {locked!r}")
        _set(self, "locked_joints", tuple(locked))


@dataclass(frozen=True)
class ControllerSection:
    """``[controller]``: the MPC-I law's period, horizons and weights.

    Attributes:
        dt: control period Δt [s].
        p, m: the prediction and control horizons [steps], ``p ≥ m ≥ 1``.
        gamma_theta: Γθ,i, one weight per prediction step (p values, ≥ 0) [1/rad].
        gamma_w: Γw,i, one weight per control step (m values, ≥ 0) [s²/rad].
        k_i: K_I,i of eq (74), one per prediction step (p values, ≥ 0) [1]; eq (54) divides
            them by Δt.
        half_step: evaluate M and h at the half-step state (63)-(64).
        delay: the robot's actuation delay the laws compensate, whole periods, 0 to 3
            (:data:`MAX_DELAY`): the torque computed from the state measured at ``k`` acts from
            ``k + delay``, and the laws that predict (:func:`mpci_codegen.laws.at_delay`) run on
            the state they predict for then (``docs/design/delay.md``).

    The Hessian ``H`` (26) these give is checked where it is built
    (:func:`mpci_codegen.control.mpc.check_hessian`).
    """

    dt: float = 0.025
    p: int = 5
    m: int = 5
    gamma_theta: tuple[float, ...] = (150.0, 120.0, 90.0, 60.0, 30.0)
    gamma_w: tuple[float, ...] = (0.5, 0.4, 0.3, 0.2, 0.1)
    k_i: tuple[float, ...] = (0.003,) * 5
    half_step: bool = True
    delay: int = 0

    def __post_init__(self) -> None:
        _set(self, "dt", positive_number("controller.dt", self.dt, "[s]"))
        d = self.delay
        if isinstance(d, bool) or not isinstance(d, int) or not 0 <= d <= MAX_DELAY:
            raise ConfigError("controller.delay", f"must be a whole number of periods from 0 to {MAX_DELAY}, got {d!r}")
        for key in ("p", "m"):
            val = getattr(self, key)
            if isinstance(val, bool) or not isinstance(val, int) or val < 1:
                raise ConfigError(f"controller.{key}", f"must be an integer >= 1 [steps], got {val!r}")
        if self.p < self.m:
            raise ConfigError(
                "controller.p", f"the prediction horizon p={self.p} must be >= the control horizon m={self.m}"
            )
        for key, length, what in (("gamma_theta", self.p, "p"), ("gamma_w", self.m, "m"), ("k_i", self.p, "p")):
            _set(self, key, _weights(f"controller.{key}", getattr(self, key), length, what))
        if not any(self.gamma_theta):
            raise ConfigError("controller.gamma_theta", "all weights are zero: the controller would track nothing")
        _boolean("controller.half_step", self.half_step)


@dataclass(frozen=True)
class TaskSection:
    """``[task]``: MPC-I_NIK's damped pseudo-inverse and the posture objective of a redundant arm.

    Attributes:
        damping: λ of ``J_b† = J_bᵀ(J_b J_bᵀ + λ²I)⁻¹`` (69), > 0 [the units of J_b's singular
            values]. Away from singularities it moves a joint step by a relative ``(λ/σ_min)²``;
            at a singularity it bounds the step by ``‖V_b‖/(2λ)``.
        nullspace_gain: ``k_ns`` of the posture objective of an arm with joints to spare
            (:func:`mpci_codegen.control.posture.task_rows`), ≥ 0 [1/s]; ``0`` turns it off;
            ``None`` (unset): :data:`~mpci_codegen.control.posture.NULLSPACE_GAIN`.
        rest_posture: ``q_rest`` of that objective: ``None`` or ``"middle"`` (the middle of each
            joint's range, 0 without limits) or n values [rad or m].

    """

    damping: float = 1e-4
    nullspace_gain: float | None = None
    rest_posture: str | tuple[float, ...] | None = None

    def __post_init__(self) -> None:
        _set(self, "damping", positive_number("task.damping", self.damping))
        if self.nullspace_gain is not None:
            _set(
                self,
                "nullspace_gain",
                positive_number("task.nullspace_gain", self.nullspace_gain, "[1/s] (0: off)", zero=True),
            )
        rest = self.rest_posture
        if rest is None or rest == "middle":
            return
        if isinstance(rest, (list, tuple)) and rest:
            for i, v in enumerate(rest):
                if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                    raise ConfigError("task.rest_posture", f"value {i + 1} is {v!r}: positions must be finite numbers")
            _set(self, "rest_posture", tuple(float(v) for v in rest))
            return
        raise ConfigError(
            "task.rest_posture", f'must be "middle" or a list of one position per joint [rad], got {rest!r}'
        )


@dataclass(frozen=True)
class SafetySection:
    """``[safety]``: the run-time rules of every stateful step (:mod:`mpci_codegen.limits`).

    Attributes:
        torque_limit: ``"urdf"`` (the effort limits, default), ``"none"``, or n values > 0
            [N·m]: the step clamps ``|τ_j|`` to it (:mod:`mpci_codegen.runtime.safety`).
        anti_windup: freeze the integral of a saturated joint (conditional integration).
        joint_limits: ``"urdf"`` (default): flag a measured q outside the URDF limits;
            ``"none"``: do not check.
        pose_tolerance: accepted deviation of a desired pose from a rigid transform
            (``None``: 1e-6 for double, 1e-5 for float).

    """

    torque_limit: str | tuple[float, ...] = "urdf"
    anti_windup: bool = True
    joint_limits: str = "urdf"
    pose_tolerance: float | None = None

    def __post_init__(self) -> None:
        limit, where = self.torque_limit, "safety.torque_limit"
        if isinstance(limit, str):
            if limit not in ("urdf", "none"):
                raise ConfigError(where, f'must be "urdf", "none" or a list of limits [N·m], got {limit!r}')
        elif isinstance(limit, (list, tuple)) and limit:
            for i, v in enumerate(limit):
                positive_number(
                    where,
                    v,
                    error=lambda f, _m, i=i, v=v: ConfigError(
                        f, f'value {i + 1} is {v!r}: limits must be finite numbers > 0 (or "none")'
                    ),
                )
            _set(self, "torque_limit", tuple(float(v) for v in limit))
        else:
            raise ConfigError(where, f'must be "urdf", "none" or a list of limits [N·m], got {limit!r}')
        _boolean("safety.anti_windup", self.anti_windup)
        if self.joint_limits not in ("urdf", "none"):
            raise ConfigError("safety.joint_limits", f'must be "urdf" or "none", got {self.joint_limits!r}')
        tol = self.pose_tolerance
        if tol is not None:
            wrong = ConfigError("safety.pose_tolerance", f"must be a number in (0, 0.1), got {tol!r}")
            if positive_number("safety.pose_tolerance", tol, error=lambda f, m: wrong) >= 0.1:
                raise wrong
            _set(self, "pose_tolerance", float(tol))


def _limit(name: str, value: Any, words: tuple[str, ...]) -> str | float | tuple[float, ...]:
    """A limit of ``[limits]``: one of ``words``, a number > 0, or a list of numbers > 0."""
    choices = " or ".join(f'"{w}"' for w in words)
    expected = f"{choices}, a number > 0 or a list of one per joint"

    def number(v, where):
        return positive_number(
            name,
            v,
            error=lambda f, _m: ConfigError(f, f"{where}is {v!r}: limits must be finite numbers > 0 ({expected})"),
        )

    if isinstance(value, str):
        if value not in words:
            raise ConfigError(name, f"must be {expected}, got {value!r}")
        return value
    if isinstance(value, (list, tuple)):
        if not value:
            raise ConfigError(name, f"must be {expected}, got an empty list")
        return tuple(number(v, f"value {i + 1} ") for i, v in enumerate(value))
    return number(value, "")


def _weights(name: str, values: Any, length: int, what: str) -> tuple[float, ...]:
    if not isinstance(values, (list, tuple)):
        raise ConfigError(name, f"must be a list of {length} numbers (one per step, {what}={length}), got {values!r}")
    if len(values) != length:
        raise ConfigError(name, f"has {len(values)} values, needs {length} (one per step, {what}={length})")
    message = "weights must be finite numbers >= 0"
    return tuple(
        positive_number(
            name, v, zero=True, error=lambda f, _m, i=i, v=v: ConfigError(f, f"value {i + 1} is {v!r}: {message}")
        )
        for i, v in enumerate(values)
    )


@dataclass(frozen=True)
class BaselinesSection:
    """``[baselines]``: the gains of the laws users would pick instead (``docs/baselines.md``).

    Computed-torque PD and PID take MPC-I's own loop polynomial (``K_p = σ₀``, ``K_d = σ₁``,
    ``K_i = κ``): the same closed-loop bandwidth. Joint impedance takes these gains.

    Attributes:
        stiffness: joint impedance's ``K`` [N·m/rad]: ``"auto"`` (default: the diagonal of
            ``M`` at the middle of the ranges times ``σ₀``, MPC's bandwidth) or n values ≥ 0.
        damping: joint impedance's ``D`` [N·m·s/rad]: ``"auto"`` (``M_jj σ₁``) or n values ≥ 0.
    """

    stiffness: str | tuple[float, ...] = "auto"
    damping: str | tuple[float, ...] = "auto"

    def __post_init__(self) -> None:
        for key, unit in (("stiffness", "N·m/rad"), ("damping", "N·m·s/rad")):
            value, where = getattr(self, key), f"baselines.{key}"
            if isinstance(value, str):
                if value != "auto":
                    raise ConfigError(where, f'must be "auto" or a list of one value >= 0 per joint [{unit}]')
                continue
            if not isinstance(value, (list, tuple)) or not value:
                raise ConfigError(
                    where, f'must be "auto" or a list of one value >= 0 per joint [{unit}], got {value!r}'
                )
            _set(
                self,
                key,
                tuple(
                    positive_number(
                        where,
                        v,
                        zero=True,
                        error=lambda f, _m, i=i, v=v: ConfigError(f, f"value {i + 1} is {v!r}: must be a number >= 0"),
                    )
                    for i, v in enumerate(value)
                ),
            )
