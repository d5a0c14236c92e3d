"""Controller configuration: a TOML file read into frozen, validated sections.

The file has six tables (see ``mpci_codegen/configs/ur5.toml``, the paper's Section IV-A
values), and :class:`ControllerConfig` has one frozen section for each, with the table's keys
as its fields::

    [robot]       name = "ur5"  (or urdf = "arm.urdf"),  frame = "tool0"     cfg.robot.name
    [controller]  dt, p, m, gamma_theta, gamma_w, k_i, half_step               cfg.controller.dt
    [task]        damping = 1e-4, nullspace_gain, rest_posture                 cfg.task.damping
    [safety]      torque_limit = "urdf", anti_windup, joint_limits, pose_tolerance
    [limits]      v_max = "urdf", a_max = "none", max_iter, identify, braking   (of the constrained plan)
    [output]      prefix = "mpci_ur5",  laws = [...],  precision, gravity

Every value is checked when its section is built; a bad one raises
:class:`~mpci_codegen.errors.ConfigError` naming the field (``controller.p``) and what would
be valid. Unknown tables and keys are errors, not ignored. A copy with changes is
``cfg.replace(controller={"dt": 0.01}, limits={"v_max": 1.0})``.
"""

from __future__ import annotations

import difflib
import math
import re
import tomllib
from dataclasses import asdict, dataclass, field, fields, replace
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from .errors import ConfigError, positive_number
from .laws import LAWS, law_names

__all__ = [
    "ControllerConfig",
    "RobotSection",
    "ControllerSection",
    "TaskSection",
    "SafetySection",
    "LimitsSection",
    "OutputSection",
    "SECTIONS",
    "load_config",
    "default_config",
    "DEFAULT_CONFIG",
    "DEFAULT_MAX_ITER",
    "GRAVITY",
    "MAX_DELAY",
    "NOT_BY_DEFAULT",
    "default_laws",
]

#: The default configuration file shipped with the package (UR5, Section IV-A).
DEFAULT_CONFIG = "ur5.toml"
#: Laws left out of ``output.laws``' default: ``task_ik``, the UR family's closed-form inverse
#: kinematics, which only some robots can have (the shipped UR files list it); ``gravity``, which
#: ``[output] gravity = "excluded"`` adds (the steps call it).
NOT_BY_DEFAULT: tuple[str, ...] = ("task_ik", "gravity")


def default_laws() -> tuple[str, ...]:
    """``output.laws``' default: every law of the registry but :data:`NOT_BY_DEFAULT`, in emission order."""
    return tuple(law for law in law_names() if law not in NOT_BY_DEFAULT)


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
        delay: the robot's actuation delay the laws compensate, whole periods, 0 to
            :data:`MAX_DELAY`: the torque computed from the state measured at ``k`` acts from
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


#: The constrained laws' solver budget when ``[limits] max_iter`` is unset: iterations per step,
#: over all its solves, before it stops with ``MPCI_WARN_ITER_LIMIT`` (a bound on a step's time).
#: Random states with every kind of limit, the integral rule's state drawn too (a limit's onset
#: plans twice), need at most 304 on the UR5 with the paper's gains (``make codegen``'s draws,
#: 2,800 per law); the gains rule's stiffer ones on 7-joint arms more than 1,000 (``make arms``'
#: recipe arms: raise ``max_iter``); the closed loops at most 60.
DEFAULT_MAX_ITER = 500
#: The longest actuation delay ``[controller] delay`` compensates [periods].
MAX_DELAY = 3

#: ``[output] gravity``: the laws' torque includes ``g(θ)``, or the robot adds it.
GRAVITY = ("included", "excluded")


@dataclass(frozen=True)
class LimitsSection:
    """``[limits]``: the constrained plan's speed and acceleration limits, and its solver's budget.

    Attributes:
        v_max: ``"urdf"`` (the URDF velocity limits, default), ``"none"``, one number for every
            joint or n values > 0 [rad/s].
        a_max: ``"none"`` (default), one number or n values > 0 [rad/s²].
        max_iter: the solver's iterations per step, over all its solves (both plans where a limit
            engages), an integer >= 1 [iterations]; a step that needs more stops with
            ``MPCI_WARN_ITER_LIMIT``; ``None`` (unset): :data:`DEFAULT_MAX_ITER` (500). The value in
            force is :attr:`budget`.
        identify: whether the constrained laws identify what the model lacks (a payload, a
            scale, each joint's damping) and feed it forward (``docs/constrained.md``): ``false``
            (default) or ``true``. Measured on the UR5's family of damped and loaded plants; on
            TIAGo's arm with the rule's stiff gains it destabilised the loop, so it is a choice.
        braking: whether the plan keeps, at each predicted step, the speed from which braking at
            ``a_max`` stops it at the reference (``docs/constrained.md``): ``false`` (default) or
            ``true``. Designed with ``identify`` (``docs/design/integral-under-damping.md``); alone
            it settles later on the damped plants.

    """

    v_max: str | float | tuple[float, ...] = "urdf"
    a_max: str | float | tuple[float, ...] = "none"
    max_iter: int | None = None
    identify: bool = False
    braking: bool = False

    def __post_init__(self) -> None:
        _set(self, "v_max", _limit("limits.v_max", self.v_max, ("urdf", "none")))
        _set(self, "a_max", _limit("limits.a_max", self.a_max, ("none",)))
        val = self.max_iter
        if val is not None and (isinstance(val, bool) or not isinstance(val, int) or val < 1):
            raise ConfigError("limits.max_iter", f"must be an integer >= 1 [iterations], got {val!r}")
        for key in ("identify", "braking"):
            if not isinstance(getattr(self, key), bool):
                raise ConfigError(f"limits.{key}", f"must be true or false, got {getattr(self, key)!r}")

    @property
    def budget(self) -> int:
        """The solver's iterations per step in force: ``max_iter``, or :data:`DEFAULT_MAX_ITER` when unset."""
        return DEFAULT_MAX_ITER if self.max_iter is None else self.max_iter


@dataclass(frozen=True)
class OutputSection:
    """``[output]``: what the generated folder holds.

    Attributes:
        prefix: C symbol prefix (``mpci_ur5``); ``""``: ``mpci_<robot>`` (set by the configuration).
        laws: the laws to emit, from the registry (:data:`~mpci_codegen.laws.LAWS`), kept in the
            registry's order; default every law but ``task_ik``, which only the UR family has, and
            ``gravity``, which ``gravity = "excluded"`` adds (:func:`default_laws`).
        precision: ``"double"`` (default) or ``"float"``: the C type of ``casadi_real``; a float
            build goes to the folder ``<robot>_f32`` and computes in float only.
        gravity: the torque convention of the laws (:data:`GRAVITY`): ``"included"`` (default:
            the torque the motors must produce) or ``"excluded"`` (the robot compensates gravity
            itself, as Franka's FCI and UR's ``direct_torque()`` do: every law emits its torque
            less ``g(θ)`` and less the friction the model compensates, the ``gravity`` function;
            the torque limits still bound the torque the motors produce).

    """

    prefix: str = ""
    laws: tuple[str, ...] = field(default_factory=default_laws)
    precision: str = "double"
    gravity: str = "included"

    def __post_init__(self) -> None:
        if self.gravity not in GRAVITY:
            raise ConfigError("output.gravity", f'must be "included" or "excluded", got {self.gravity!r}')
        laws, known = self.laws, law_names()
        if not isinstance(laws, (list, tuple)) or not laws:
            raise ConfigError("output.laws", f"must be a non-empty list from {', '.join(known)}; got {laws!r}")
        for law in laws:
            if law not in known:
                close = difflib.get_close_matches(str(law), known, n=1)
                hint = f" (did you mean {close[0]!r}?)" if close else ""
                raise ConfigError("output.laws", f"{law!r} is not a law{hint}: the laws are {', '.join(known)}")
        if len(set(laws)) != len(laws):
            raise ConfigError("output.laws", f"lists a function twice: {list(laws)!r}")
        _set(self, "laws", tuple(law for law in known if law in laws))
        if self.precision not in ("double", "float"):
            raise ConfigError("output.precision", f'must be "double" or "float", got {self.precision!r}')
        if self.prefix and (not isinstance(self.prefix, str) or not _C_IDENT.match(self.prefix)):
            raise ConfigError(
                "output.prefix",
                f"must be a C identifier (letters, digits, '_', not starting with a digit), got {self.prefix!r}",
            )


#: The tables of the file and their sections, in order.
SECTIONS: dict[str, type] = {
    "robot": RobotSection,
    "controller": ControllerSection,
    "task": TaskSection,
    "safety": SafetySection,
    "limits": LimitsSection,
    "output": OutputSection,
}


@dataclass(frozen=True)
class ControllerConfig:
    """Everything code generation needs, validated: one section per table of the file.

    Each field is a section (:data:`SECTIONS`); a ``dict`` of a section's keys is accepted in
    its place and validated. Checks across sections: a float build's torque limits fit a
    float, and ``output.prefix`` defaults to ``mpci_<robot>``.
    """

    robot: RobotSection = field(default_factory=RobotSection)
    controller: ControllerSection = field(default_factory=ControllerSection)
    task: TaskSection = field(default_factory=TaskSection)
    safety: SafetySection = field(default_factory=SafetySection)
    limits: LimitsSection = field(default_factory=LimitsSection)
    output: OutputSection = field(default_factory=OutputSection)

    def __post_init__(self) -> None:
        for table, cls in SECTIONS.items():
            value = getattr(self, table)
            if isinstance(value, dict):
                _set(self, table, _section(table, cls, value))
            elif not isinstance(value, cls):
                raise ConfigError(table, f"must be a {cls.__name__} or a table of its keys, got {value!r}")
        if self.controller.delay and self.constrained_laws:
            raise ConfigError(
                "controller.delay",
                f"the constrained laws ({', '.join(self.constrained_laws)}) do not compensate a delay yet: "
                "remove them from output.laws, or set delay = 0",
            )
        big = float(np.finfo(np.float32).max)
        limit = self.safety.torque_limit
        if self.output.precision == "float" and isinstance(limit, tuple) and max(limit) > big:
            raise ConfigError(
                "safety.torque_limit", f'a float build holds limits up to {big:.3g} N·m; use "none" for no limit'
            )
        if not self.output.prefix:
            r = self.robot
            stem = r.name if r.name else Path(r.urdf or r.mjcf or "").stem
            prefix = f"mpci_{stem}"
            if not _C_IDENT.match(prefix):
                raise ConfigError(
                    "output.prefix",
                    f"must be a C identifier (letters, digits, '_', not starting with a digit), got {prefix!r}",
                )
            _set(self, "output", replace(self.output, prefix=prefix))

    @property
    def name(self) -> str:
        """Output folder name: the prefix without ``mpci_``, with ``_f32`` for a float build."""
        prefix = self.output.prefix
        base = prefix[5:] if prefix.startswith("mpci_") and len(prefix) > 5 else prefix
        return base + ("_f32" if self.output.precision == "float" else "")

    @property
    def constrained_laws(self) -> tuple[str, ...]:
        """The constrained laws among ``output.laws`` (kind ``"constrained"``), in order."""
        return tuple(law for law in self.output.laws if LAWS[law].kind == "constrained")

    @property
    def casadi_laws(self) -> tuple[str, ...]:
        """The CasADi functions to emit: ``output.laws`` less the constrained ones, plus those they call."""
        needed = set(self.output.laws) | {need for law in self.constrained_laws for need in LAWS[law].needs}
        if self.output.gravity == "excluded":  # the stateful steps and the constrained laws call it
            needed.add("gravity")
        return tuple(law for law in law_names("casadi") if law in needed)

    def replace(self, **changes: dict[str, Any]) -> ControllerConfig:
        """A validated copy with some keys changed, by table: ``replace(limits={"v_max": 1.0})``.

        Raises:
            ConfigError: an unknown table or key, or a value its section refuses.

        """
        new = {}
        for table, keys in changes.items():
            if table not in SECTIONS:
                owner = [t for t, cls in SECTIONS.items() if table in {f.name for f in fields(cls)}]
                hint = f": write replace({owner[0]}={{{table!r}: ...}})" if owner else ""
                raise ConfigError(table, f"unknown table: valid tables are {', '.join(SECTIONS)}{hint}")
            if not isinstance(keys, dict):
                keys = asdict(keys) if isinstance(keys, SECTIONS[table]) else keys
            if not isinstance(keys, dict):
                raise ConfigError(table, f"give a table of [{table}]'s keys, got {keys!r}")
            new[table] = _section(table, SECTIONS[table], {**asdict(getattr(self, table)), **keys})
        return replace(self, **new)

    def to_dict(self) -> dict[str, Any]:
        """Plain values by table, as in the TOML file (``None`` entries dropped)."""
        out: dict[str, dict[str, Any]] = {}
        for table in SECTIONS:
            out[table] = {k: list(v) if isinstance(v, tuple) else v for k, v in asdict(getattr(self, table)).items()}
            out[table] = {k: v for k, v in out[table].items() if v is not None}
        return out

    @classmethod
    def from_dict(cls, data: dict[str, Any], where: str = "configuration") -> ControllerConfig:
        """Build from nested tables as read from TOML; unknown tables or keys are errors."""
        sections = {}
        for table, content in data.items():
            if table not in SECTIONS:
                raise ConfigError(table, f"unknown table in {where}: valid tables are {', '.join(SECTIONS)}")
            if not isinstance(content, dict):
                raise ConfigError(table, f"must be a table ([{table}]), got {content!r}")
            keys = dict(content)
            if table == "robot" and ("urdf" in keys or "mjcf" in keys) and "name" not in keys:
                keys["name"] = None
            sections[table] = _section(table, SECTIONS[table], keys)
        return cls(**sections)


def _section(table: str, cls: type, keys: dict[str, Any]):
    """``cls(**keys)``, an unknown key refused with the table's valid keys."""
    valid = [f.name for f in fields(cls)]
    for key in keys:
        if key not in valid:
            raise ConfigError(f"{table}.{key}", f"unknown key: valid keys of [{table}] are {', '.join(valid)}")
    return cls(**keys)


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


def load_config(path: str | Path) -> ControllerConfig:
    """Read and validate a TOML configuration file.

    A relative ``robot.urdf`` or ``robot.mjcf`` is taken relative to the file's folder; a
    ``package://`` address is kept as it is (:mod:`mpci_codegen.model_files`).
    """
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise ConfigError("", f"cannot read the configuration file {path}: {exc.strerror}") from exc
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError("", f"{path} is not valid TOML: {exc}") from exc
    for key in ("urdf", "mjcf"):
        file = data.get("robot", {}).get(key) if isinstance(data.get("robot"), dict) else None
        if isinstance(file, str) and file and not Path(file).is_absolute() and not file.startswith("package://"):
            data["robot"][key] = str((path.parent / file).resolve())
    return ControllerConfig.from_dict(data, where=str(path))


def default_config() -> ControllerConfig:
    """The shipped default: the UR5 with the paper's Section IV-A values."""
    with resources.as_file(resources.files("mpci_codegen") / "configs" / DEFAULT_CONFIG) as path:
        return load_config(path)
