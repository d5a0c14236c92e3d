"""Controller configuration: a TOML file read into a frozen, validated dataclass.

The file has six tables (see ``mpci_codegen/configs/ur5.toml``, the paper's Section
IV-A values)::

    [robot]       name = "ur5"  (or urdf = "arm.urdf"),  frame = "tool0"
    [controller]  dt, p, m, gamma_theta, gamma_w, k_i, half_step
    [task]        damping = 1e-4, nullspace_gain, rest_posture  (the latter two: arms with a null space)
    [safety]      torque_limit = "urdf", anti_windup = true, joint_limits = "urdf", pose_tolerance
    [limits]      v_max = "urdf", a_max = "none"   (of the constrained plan)
    [output]      prefix = "mpci_ur5",  laws = [...]

Every value is checked when the dataclass is built; a bad one raises
:class:`~mpci_codegen.errors.ConfigError` naming the field (``controller.p``) and what
would be valid. Unknown keys are errors, not ignored.
"""

from __future__ import annotations

import math
import re
import tomllib
from dataclasses import asdict, dataclass, field, replace
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from .errors import ConfigError
from .laws import LAWS, law_names

__all__ = [
    "ControllerConfig",
    "load_config",
    "default_config",
    "DEFAULT_CONFIG",
    "LAW_NAMES",
    "NULLSPACE_GAIN",
    "task_rows",
    "rest_posture",
    "range_middle",
    "nullspace_for",
]

#: The default configuration file shipped with the package (UR5, Section IV-A).
DEFAULT_CONFIG = "ur5.toml"
#: ``output.laws``' default: every built-in law of the registry, in emission order.
LAW_NAMES: tuple[str, ...] = law_names()

_C_IDENT = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")

_SCHEMA: dict[str, dict[str, str]] = {
    "robot": {
        "name": "robot",
        "urdf": "urdf",
        "mjcf": "mjcf",
        "frame": "frame",
        "frame_kind": "frame_kind",
        "locked_joints": "locked_joints",
        "armature": "joint_armature",
        "damping": "joint_damping",
        "friction": "joint_friction",
        "friction_smoothing": "friction_smoothing",
        "friction_compensation": "friction_compensation",
    },
    "controller": {
        "dt": "dt",
        "p": "p",
        "m": "m",
        "gamma_theta": "gamma_theta",
        "gamma_w": "gamma_w",
        "k_i": "k_i",
        "half_step": "half_step",
    },
    "task": {"damping": "damping", "nullspace_gain": "nullspace_gain", "rest_posture": "rest_posture"},
    "safety": {
        "torque_limit": "torque_limit",
        "anti_windup": "anti_windup",
        "joint_limits": "joint_limits",
        "pose_tolerance": "pose_tolerance",
    },
    "limits": {"v_max": "v_max", "a_max": "a_max"},
    "output": {"prefix": "prefix", "laws": "laws", "precision": "precision"},
}

_FIELD_NAME = {attr: f"{table}.{key}" for table, keys in _SCHEMA.items() for key, attr in keys.items()}


@dataclass(frozen=True)
class ControllerConfig:
    """Everything code generation needs, validated.

    Attributes:
        robot: ``example-robot-data`` name (``"ur5"``), or ``None`` with ``urdf`` or ``mjcf``.
        urdf: path of a URDF file, or ``None``.
        mjcf: path of a MuJoCo MJCF file (MuJoCo Menagerie's, say), or ``None``.
        frame: end-effector frame name (a link, body, site or joint); ``None`` takes the
            named robot's default.
        frame_kind: which frame a name means when several different ones carry it
            (``"body"``, ``"joint"``, ``"fixed"``, ``"site"``), or ``None``.
        locked_joints: extra joints fixed at zero position (joints that do not move the
            end-effector frame, a gripper's, are locked without being listed).
        joint_armature, joint_damping, joint_friction: the known joint terms (``[robot]
            armature``, ``damping``, ``friction``): one number or n values >= 0 [kg·m²,
            N·m·s/rad, N·m]; ``None`` keeps the file's (:class:`~mpci_codegen.model.robot.JointTerms`).
        friction_smoothing: ``v_s`` of the smoothed Coulomb friction ``f tanh(θ̇/v_s)`` [rad/s].
        friction_compensation: include the Coulomb friction in the laws' model (default
            ``False``: at a 25 ms period it destabilises light joints; ``docs/arms.md``).
        dt: control period Δt [s].
        p: prediction horizon [steps]; ``m``: control horizon [steps], ``p ≥ m ≥ 1``.
        gamma_theta: Γθ,i, one weight per prediction step (p values, ≥ 0) [1/rad].
        gamma_w: Γw,i, one weight per control step (m values, ≥ 0) [s²/rad].
        k_i: K_I,i of eq (74), one per prediction step (p values, ≥ 0) [1];
            eq (54) divides them by Δt.
        half_step: evaluate M and h at the half-step state (63)-(64).
        damping: λ of the damped least-squares pseudo-inverse ``J_b† = J_bᵀ(J_b J_bᵀ + λ²I)⁻¹``
            of MPC-I_NIK (69), > 0 [same units as J_b's singular values: m and rad mixed].
            Away from singularities it moves a joint step by a relative ``(λ/σ_min)²``;
            at a singularity it bounds the step by ``‖V_b‖/(2λ)``.
        nullspace_gain: ``k_ns`` of the posture objective of an arm with more joints than its
            task law has rows (n > 6; 3 < n < 6 for the position-only law, :func:`task_rows`):
            each step of the chain adds ``s0 = k_ns Δt (q_rest − θd)`` projected on the damped
            null space of the task, ``k_ns Δt`` per control period, ≥ 0 [1/s]; ``0`` turns it
            off; ``None`` (unset): :data:`NULLSPACE_GAIN`. Ignored where there is no null space.
            ``docs/arms.md``.
        rest_posture: ``q_rest`` of that objective: ``None`` or ``"middle"`` (unset: the middle
            of each joint's range, 0 for a joint without limits) or n values [rad or m].
        torque_limit: ``"urdf"`` (the effort limits, default), ``"none"``, or n values > 0
            [N·m]: the stateful step clamps ``|τ_j|`` to it (:mod:`mpci_codegen.runtime.safety`).
        anti_windup: freeze the integral of a saturated joint (conditional integration).
        joint_limits: ``"urdf"`` (default): flag a measured q outside the URDF limits;
            ``"none"``: do not check.
        pose_tolerance: accepted deviation of a desired pose from a rigid transform
            (``None``: 1e-6 for double, 1e-5 for float).
        v_max: the constrained plan's speed limits: ``"urdf"`` (the URDF velocity limits,
            default), ``"none"``, one number for every joint or n values > 0 [rad/s].
        a_max: its acceleration limits: ``"none"`` (default), one number or n values > 0 [rad/s²].
        prefix: C symbol prefix (``mpci_ur5``); defaults to ``mpci_<robot>``.
        laws: the laws to emit, from the registry (:data:`~mpci_codegen.laws.LAWS`; default
            every built-in law).
        precision: ``"double"`` (default) or ``"float"``: the C type of ``casadi_real``;
            a float build goes to the folder ``<robot>_f32`` and computes in float only.

    """

    robot: str | None = "ur5"
    urdf: str | None = None
    mjcf: str | None = None
    frame: str | None = None
    frame_kind: str | None = None
    locked_joints: tuple[str, ...] = ()
    joint_armature: float | tuple[float, ...] | None = None
    joint_damping: float | tuple[float, ...] | None = None
    joint_friction: float | tuple[float, ...] | None = None
    friction_smoothing: float = 0.01
    friction_compensation: bool = False
    dt: float = 0.025
    p: int = 5
    m: int = 5
    gamma_theta: tuple[float, ...] = (150.0, 120.0, 90.0, 60.0, 30.0)
    gamma_w: tuple[float, ...] = (0.5, 0.4, 0.3, 0.2, 0.1)
    k_i: tuple[float, ...] = (0.003,) * 5
    half_step: bool = True
    damping: float = 1e-4
    nullspace_gain: float | None = None
    rest_posture: str | tuple[float, ...] | None = None
    torque_limit: str | tuple[float, ...] = "urdf"
    anti_windup: bool = True
    joint_limits: str = "urdf"
    pose_tolerance: float | None = None
    v_max: str | float | tuple[float, ...] = "urdf"
    a_max: str | float | tuple[float, ...] = "none"
    prefix: str = field(default="")
    laws: tuple[str, ...] = LAW_NAMES
    precision: str = "double"

    def __post_init__(self) -> None:
        f = _FIELD_NAME
        if sum(x is not None for x in (self.robot, self.urdf, self.mjcf)) != 1:
            raise ConfigError(
                "robot",
                "give exactly one of robot.name (a known robot), robot.urdf (a URDF file) "
                "and robot.mjcf (an MJCF file)",
            )
        for attr in ("robot", "urdf", "mjcf", "frame", "frame_kind"):
            val = getattr(self, attr)
            if val is not None and (not isinstance(val, str) or not val):
                raise ConfigError(f[attr], f"must be a non-empty string, got {val!r}")
        if (self.urdf is not None or self.mjcf is not None) and self.frame is None:
            fmt = "URDF" if self.urdf is not None else "MJCF"
            raise ConfigError("robot.frame", f"a robot from a {fmt} file needs its end-effector frame name")
        if self.frame_kind is not None and self.frame_kind not in ("body", "joint", "fixed", "site"):
            raise ConfigError(f["frame_kind"], f'must be "body", "joint", "fixed" or "site", got {self.frame_kind!r}')
        for attr in ("joint_armature", "joint_damping", "joint_friction"):
            val = getattr(self, attr)
            if val is None:
                continue
            vals = list(val) if isinstance(val, (list, tuple)) else [val]
            if not vals or any(
                isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v < 0 for v in vals
            ):
                raise ConfigError(f[attr], f"must be a number >= 0 or a list of them, one per joint; got {val!r}")
            object.__setattr__(
                self, attr, tuple(float(v) for v in vals) if isinstance(val, (list, tuple)) else float(val)
            )
        vs = self.friction_smoothing
        if isinstance(vs, bool) or not isinstance(vs, (int, float)) or not math.isfinite(vs) or vs <= 0:
            raise ConfigError(f["friction_smoothing"], f"must be a finite number > 0 [rad/s], got {vs!r}")
        object.__setattr__(self, "friction_smoothing", float(vs))
        if not isinstance(self.friction_compensation, bool):
            raise ConfigError(f["friction_compensation"], f"must be true or false, got {self.friction_compensation!r}")
        locked = self.locked_joints
        if not isinstance(locked, (list, tuple)) or not all(isinstance(x, str) for x in locked):
            raise ConfigError(f["locked_joints"], f"must be a list of joint names, got {locked!r}")
        object.__setattr__(self, "locked_joints", tuple(locked))

        dt = self.dt
        if isinstance(dt, bool) or not isinstance(dt, (int, float)) or not math.isfinite(dt) or dt <= 0:
            raise ConfigError(f["dt"], f"must be a finite number > 0 [s], got {dt!r}")
        object.__setattr__(self, "dt", float(dt))
        for attr in ("p", "m"):
            val = getattr(self, attr)
            if isinstance(val, bool) or not isinstance(val, int) or val < 1:
                raise ConfigError(f[attr], f"must be an integer >= 1 [steps], got {val!r}")
        if self.p < self.m:
            raise ConfigError(f["p"], f"the prediction horizon p={self.p} must be >= the control horizon m={self.m}")
        for attr, length, what in (("gamma_theta", self.p, "p"), ("gamma_w", self.m, "m"), ("k_i", self.p, "p")):
            object.__setattr__(self, attr, _weights(f[attr], getattr(self, attr), length, what))
        if not any(self.gamma_theta):
            raise ConfigError(f["gamma_theta"], "all weights are zero: the controller would track nothing")
        if not isinstance(self.half_step, bool):
            raise ConfigError(f["half_step"], f"must be true or false, got {self.half_step!r}")
        _check_hessian(self)
        lam = self.damping
        if isinstance(lam, bool) or not isinstance(lam, (int, float)) or not math.isfinite(lam) or lam <= 0:
            raise ConfigError(f["damping"], f"must be a finite number > 0, got {lam!r}")
        object.__setattr__(self, "damping", float(lam))
        self._check_nullspace()
        self._check_safety()
        for attr, words in (("v_max", ("urdf", "none")), ("a_max", ("none",))):
            object.__setattr__(self, attr, _limit(f[attr], getattr(self, attr), words))
        laws, known = self.laws, law_names()
        if not isinstance(laws, (list, tuple)) or not laws or any(law not in known for law in laws):
            raise ConfigError(f["laws"], f"must be a non-empty list from {', '.join(known)}; got {laws!r}")
        if len(set(laws)) != len(laws):
            raise ConfigError(f["laws"], f"lists a function twice: {list(laws)!r}")
        object.__setattr__(self, "laws", tuple(law for law in known if law in laws))
        if self.precision not in ("double", "float"):
            raise ConfigError(f["precision"], f'must be "double" or "float", got {self.precision!r}')
        big = float(np.finfo(np.float32).max)
        if self.precision == "float" and isinstance(self.torque_limit, tuple) and max(self.torque_limit) > big:
            raise ConfigError(
                f["torque_limit"], f'a float build holds limits up to {big:.3g} N·m; use "none" for no limit'
            )

        prefix = self.prefix or (
            f"mpci_{self.robot}" if self.robot else f"mpci_{Path(self.urdf or self.mjcf or '').stem}"
        )
        if not isinstance(prefix, str) or not _C_IDENT.match(prefix):
            raise ConfigError(
                f["prefix"], f"must be a C identifier (letters, digits, '_', not starting with a digit), got {prefix!r}"
            )
        object.__setattr__(self, "prefix", prefix)

    def _check_nullspace(self) -> None:
        f = _FIELD_NAME
        k = self.nullspace_gain
        if k is not None:
            if isinstance(k, bool) or not isinstance(k, (int, float)) or not math.isfinite(k) or k < 0:
                raise ConfigError(f["nullspace_gain"], f"must be a finite number >= 0 [1/s] (0: off), got {k!r}")
            object.__setattr__(self, "nullspace_gain", float(k))
        rest = self.rest_posture
        if rest is None or rest == "middle":
            return
        if isinstance(rest, (list, tuple)) and rest:
            for i, v in enumerate(rest):
                if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                    raise ConfigError(f["rest_posture"], f"value {i + 1} is {v!r}: positions must be finite numbers")
            object.__setattr__(self, "rest_posture", tuple(float(v) for v in rest))
            return
        raise ConfigError(
            f["rest_posture"], f'must be "middle" or a list of one position per joint [rad], got {rest!r}'
        )

    def _check_safety(self) -> None:
        f = _FIELD_NAME
        limit = self.torque_limit
        if isinstance(limit, str):
            if limit not in ("urdf", "none"):
                raise ConfigError(f["torque_limit"], f'must be "urdf", "none" or a list of limits [N·m], got {limit!r}')
        elif isinstance(limit, (list, tuple)) and limit:
            for i, v in enumerate(limit):
                if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v <= 0:
                    raise ConfigError(
                        f["torque_limit"], f'value {i + 1} is {v!r}: limits must be finite numbers > 0 (or "none")'
                    )
            object.__setattr__(self, "torque_limit", tuple(float(v) for v in limit))
        else:
            raise ConfigError(f["torque_limit"], f'must be "urdf", "none" or a list of limits [N·m], got {limit!r}')
        if not isinstance(self.anti_windup, bool):
            raise ConfigError(f["anti_windup"], f"must be true or false, got {self.anti_windup!r}")
        if self.joint_limits not in ("urdf", "none"):
            raise ConfigError(f["joint_limits"], f'must be "urdf" or "none", got {self.joint_limits!r}')
        tol = self.pose_tolerance
        if tol is not None:
            if (
                isinstance(tol, bool)
                or not isinstance(tol, (int, float))
                or not math.isfinite(tol)
                or not 0 < tol < 0.1
            ):
                raise ConfigError(f["pose_tolerance"], f"must be a number in (0, 0.1), got {tol!r}")
            object.__setattr__(self, "pose_tolerance", float(tol))

    @property
    def name(self) -> str:
        """Output folder name: the prefix without ``mpci_``, with ``_f32`` for a float build."""
        base = self.prefix[5:] if self.prefix.startswith("mpci_") and len(self.prefix) > 5 else self.prefix
        return base + ("_f32" if self.precision == "float" else "")

    @property
    def constrained_laws(self) -> tuple[str, ...]:
        """The constrained laws among :attr:`laws` (kind ``"constrained"``), in order."""
        return tuple(law for law in self.laws if LAWS[law].kind == "constrained")

    @property
    def casadi_laws(self) -> tuple[str, ...]:
        """The CasADi functions to emit: :attr:`laws` less the constrained ones, plus those they call."""
        needed = set(self.laws) | {need for law in self.constrained_laws for need in LAWS[law].needs}
        return tuple(law for law in law_names("casadi") if law in needed)

    def replace(self, **changes: Any) -> "ControllerConfig":
        """A validated copy with some fields changed."""
        return replace(self, **changes)

    def to_dict(self) -> dict[str, Any]:
        """Plain values by table, as in the TOML file (``None`` entries dropped)."""
        flat = asdict(self)
        out: dict[str, dict[str, Any]] = {}
        for table, keys in _SCHEMA.items():
            out[table] = {}
            for key, attr in keys.items():
                val = flat[attr]
                if val is None:
                    continue
                out[table][key] = list(val) if isinstance(val, tuple) else val
        return out

    @classmethod
    def from_dict(cls, data: dict[str, Any], where: str = "configuration") -> "ControllerConfig":
        """Build from nested tables as read from TOML; unknown tables or keys are errors."""
        kwargs: dict[str, Any] = {}
        for table, content in data.items():
            if table not in _SCHEMA:
                raise ConfigError(table, f"unknown table in {where}: valid tables are {', '.join(_SCHEMA)}")
            if not isinstance(content, dict):
                raise ConfigError(table, f"must be a table ([{table}]), got {content!r}")
            for key, val in content.items():
                if key not in _SCHEMA[table]:
                    raise ConfigError(
                        f"{table}.{key}", f"unknown key: valid keys of [{table}] are {', '.join(_SCHEMA[table])}"
                    )
                kwargs[_SCHEMA[table][key]] = val
        if ("urdf" in kwargs or "mjcf" in kwargs) and "robot" not in kwargs:
            kwargs["robot"] = None
        return cls(**kwargs)


def _limit(name: str, value: Any, words: tuple[str, ...]) -> str | float | tuple[float, ...]:
    """A limit of ``[limits]``: one of ``words``, a number > 0, or a list of numbers > 0."""
    choices = " or ".join(f'"{w}"' for w in words)
    expected = f"{choices}, a number > 0 or a list of one per joint"

    def number(v, where):
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v <= 0:
            raise ConfigError(name, f"{where}is {v!r}: limits must be finite numbers > 0 ({expected})")
        return float(v)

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
    out = []
    for i, v in enumerate(values):
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v < 0:
            raise ConfigError(name, f"value {i + 1} is {v!r}: weights must be finite numbers >= 0")
        out.append(float(v))
    return tuple(out)


def _prediction_pattern(p: int, m: int) -> np.ndarray:
    """``θ(k+i)`` of a unit double integrator for a unit acceleration at control step ``l`` (column ``l``).

    Stepped one period at a time with the last acceleration held beyond ``m`` (Δt = 1):
    the scalar pattern of ``A`` (15), built here from its definition so that the check does
    not depend on the control stage.
    """
    a = np.zeros((p, m))
    for col in range(m):
        pos = vel = 0.0
        for i in range(p):
            acc = 1.0 if min(i, m - 1) == col else 0.0
            pos, vel = pos + vel + acc / 2, vel + acc
            a[i, col] = pos
    return a


def _check_hessian(cfg: ControllerConfig) -> None:
    """Refuse a singular or nearly singular ``H`` (26): its scalar m × m pattern decides."""
    a = _prediction_pattern(cfg.p, cfg.m) * cfg.dt**2
    h = a.T @ np.diag(np.square(cfg.gamma_theta)) @ a + np.diag(np.square(cfg.gamma_w))
    eig = np.linalg.eigvalsh(h)
    if eig[0] <= 1e-12 * eig[-1]:
        raise ConfigError(
            "controller.gamma_theta, controller.gamma_w",
            f"H = AᵀΓθᵀΓθA + ΓwᵀΓw (eq 26) is singular (eigenvalues {eig[0]:.3g} to {eig[-1]:.3g}): "
            "give every gamma_w a positive weight, or gamma_theta positive weights on the last steps",
        )


#: ``[task] nullspace_gain`` when unset [1/s]: the posture error closes by 2.5 % per 25 ms period.
NULLSPACE_GAIN = 1.0
#: A joint limit this large or larger, or not finite, is no limit for the rest posture [rad or m].
_NO_LIMIT = 1e10


def task_rows(n: int) -> int:
    """The rows of the task-space law of an ``n``-joint arm: 6 (the pose) for n ≥ 6, 3 (the position) below.

    Raises:
        ConfigError: ``n < 3``: no task-space law (not even a position) is built.

    """
    if n < 3:
        raise ConfigError(
            "output.laws",
            f"the robot has {n} joints: a task-space law needs 6 joints (the pose) or 3 to 5 (the position "
            'only), and none is built for fewer; remove "nik_preview", "task_nik" and "task_nik_qp"',
        )
    return 6 if n >= 6 else 3


def rest_posture(cfg: ControllerConfig, robot) -> np.ndarray:
    """``q_rest`` of ``[task] rest_posture`` for ``robot``: its values, or the middle of each joint's range.

    A joint without limits (infinite, or beyond 1e10) rests at 0. ``robot`` needs ``n``,
    ``lower``, ``upper`` and ``joint_names``.

    Raises:
        ConfigError: ``task.rest_posture`` does not have one value per joint.

    """
    n = robot.n
    rest = cfg.rest_posture
    if isinstance(rest, tuple):
        if len(rest) != n:
            raise ConfigError(
                "task.rest_posture",
                f"has {len(rest)} values, the robot has {n} joints ({', '.join(robot.joint_names)})",
            )
        return np.array(rest, dtype=float)
    return range_middle(robot)


def range_middle(robot) -> np.ndarray:
    """The middle of each joint's range [rad or m]; 0 for a joint without limits (infinite, or beyond 1e10).

    ``robot`` needs ``lower`` and ``upper``.
    """
    lo, hi = np.asarray(robot.lower, dtype=float), np.asarray(robot.upper, dtype=float)
    limited = np.isfinite(lo) & np.isfinite(hi) & (np.abs(lo) < _NO_LIMIT) & (np.abs(hi) < _NO_LIMIT)
    return np.where(limited, (np.where(limited, lo, 0.0) + np.where(limited, hi, 0.0)) / 2, 0.0)


def nullspace_for(cfg: ControllerConfig, robot) -> tuple[float, np.ndarray] | None:
    """``(k_ns Δt, q_rest)`` of the task law's posture objective for ``robot``, or ``None`` if it has none.

    ``None`` when the arm has no joint to spare (``n ≤`` :func:`task_rows`) or the gain is 0.

    Raises:
        ConfigError: ``task.rest_posture`` does not have one value per joint (checked for any
            arm), or the arm has fewer than 3 joints (:func:`task_rows`).

    """
    q_rest = rest_posture(cfg, robot)
    gain = NULLSPACE_GAIN if cfg.nullspace_gain is None else cfg.nullspace_gain
    if robot.n <= task_rows(robot.n) or gain == 0.0:
        return None
    return gain * cfg.dt, q_rest


def load_config(path: str | Path) -> ControllerConfig:
    """Read and validate a TOML configuration file.

    A relative ``robot.urdf`` or ``robot.mjcf`` is taken relative to the file's folder.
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
        if isinstance(file, str) and file and not Path(file).is_absolute():
            data["robot"][key] = str((path.parent / file).resolve())
    return ControllerConfig.from_dict(data, where=str(path))


def default_config() -> ControllerConfig:
    """The shipped default: the UR5 with the paper's Section IV-A values."""
    with resources.as_file(resources.files("mpci_codegen") / "configs" / DEFAULT_CONFIG) as path:
        return load_config(path)
