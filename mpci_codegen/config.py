"""Controller configuration: a TOML file read into frozen, validated sections.

The file has seven tables (see ``mpci_codegen/configs/ur5.toml``, the paper's Section IV-A
values), and :class:`ControllerConfig` has one frozen section for each, with the table's keys
as its fields::

    [robot]       name = "ur5"  (or urdf = "arm.urdf"),  frame = "tool0"     cfg.robot.name
    [controller]  dt, p, m, gamma_theta, gamma_w, k_i, half_step, delay        cfg.controller.dt
    [task]        damping = 1e-4, nullspace_gain, rest_posture                 cfg.task.damping
    [safety]      torque_limit = "urdf", anti_windup, joint_limits, pose_tolerance
    [limits]      v_max = "urdf", a_max, j_max, tau_rate_max = "none", max_iter, identify, braking
                  (of the constrained plan)
    [baselines]   stiffness = "auto", damping = "auto"                          (joint impedance's gains)
    [output]      prefix = "mpci_ur5",  laws = [...],  precision, gravity

Every value is checked when its section is built; a bad one raises
:class:`~mpci_codegen.errors.ConfigError` naming the field (``controller.p``) and what would
be valid. Unknown tables and keys are errors, not ignored. A copy with changes is
``cfg.replace(controller={"dt": 0.01}, limits={"v_max": 1.0})``.
"""

from __future__ import annotations

import difflib
import tomllib
from dataclasses import asdict, dataclass, field, fields, replace
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from .config_sections import (
    _C_IDENT,
    MAX_DELAY,
    BaselinesSection,
    ControllerSection,
    RobotSection,
    SafetySection,
    TaskSection,
    _limit,
    _set,
)
from .errors import ConfigError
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
#: ``[output] gravity = "excluded"`` adds (the steps call it); and the laws users would pick
#: instead (``ct_pd``, ``ct_pid``, ``joint_impedance``), for comparison.
NOT_BY_DEFAULT: tuple[str, ...] = ("task_ik", "gravity", "ct_pd", "ct_pid", "joint_impedance")


def default_laws() -> tuple[str, ...]:
    """``output.laws``' default: every law of the registry but :data:`NOT_BY_DEFAULT`, in emission order."""
    return tuple(law for law in law_names() if law not in NOT_BY_DEFAULT)


#: The constrained laws' solver budget when ``[limits] max_iter`` is unset: iterations per step,
#: over all its solves, before it stops with ``MPCI_WARN_ITER_LIMIT`` (a bound on a step's time).
#: Random states with every kind of limit, the integral rule's state drawn too (a limit's onset
#: plans twice), need at most 304 on the UR5 with the paper's gains (``make codegen``'s draws,
#: 2,800 per law); the gains rule's stiffer ones on 7-joint arms more than 1,000 (``make arms``'
#: recipe arms: raise ``max_iter``); the closed loops at most 60.
DEFAULT_MAX_ITER = 500

#: ``[output] gravity``: the laws' torque includes ``g(θ)``, or the robot adds it.
GRAVITY = ("included", "excluded")


@dataclass(frozen=True)
class LimitsSection:
    """``[limits]``: the constrained plan's speed and acceleration limits, and its solver's budget.

    Attributes:
        v_max: ``"urdf"`` (the URDF velocity limits, default), ``"none"``, one number for every
            joint or n values > 0 [rad/s].
        a_max: ``"none"`` (default), one number or n values > 0 [rad/s²].
        j_max: the jerk limit of the plan's accelerations, ``"none"`` (default), one number or n
            values > 0 [rad/s³]: ``|w_1(k) − w_1(k−1)| ≤ j_max Δt`` and the same between the plan's steps.
        tau_rate_max: the torque rate limit, ``"none"`` (default), one number or n values > 0
            [N·m/s]: ``|τ(k) − τ(k−1)| ≤ τ̇_max Δt`` on the torque the law returns (in the
            configuration's ``[output] gravity`` convention, as the robot checks it).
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
    j_max: str | float | tuple[float, ...] = "none"
    tau_rate_max: str | float | tuple[float, ...] = "none"
    max_iter: int | None = None
    identify: bool = False
    braking: bool = False

    def __post_init__(self) -> None:
        _set(self, "v_max", _limit("limits.v_max", self.v_max, ("urdf", "none")))
        for key in ("a_max", "j_max", "tau_rate_max"):
            _set(self, key, _limit(f"limits.{key}", getattr(self, key), ("none",)))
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
            registry's order; default every law but ``task_ik``, which only the UR family has,
            ``gravity``, which ``gravity = "excluded"`` adds, and the baselines ``ct_pd``,
            ``ct_pid`` and ``joint_impedance``, listed to compare (:func:`default_laws`).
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
    "baselines": BaselinesSection,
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
    baselines: BaselinesSection = field(default_factory=BaselinesSection)
    output: OutputSection = field(default_factory=OutputSection)

    def __post_init__(self) -> None:
        for table, cls in SECTIONS.items():
            value = getattr(self, table)
            if isinstance(value, dict):
                _set(self, table, _section(table, cls, value))
            elif not isinstance(value, cls):
                raise ConfigError(table, f"must be a {cls.__name__} or a table of its keys, got {value!r}")
        self._check_delay()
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

    def _check_delay(self) -> None:
        """Refuse what does not compensate ``[controller] delay`` yet: ``task_nik_qp``, the identification."""
        if not self.controller.delay:
            return
        if "task_nik_qp" in self.constrained_laws:
            raise ConfigError(
                "controller.delay",
                "task_nik_qp does not compensate a delay yet (joint_mpci_qp does): "
                "remove it from output.laws, or set delay = 0",
            )
        if self.constrained_laws and self.limits.identify:
            raise ConfigError(
                "limits.identify",
                f"the identification regresses on the torque of the last step, not the one acting with "
                f"delay = {self.controller.delay}: set identify = false, or delay = 0",
            )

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
