"""The run-time limits of a configuration (``[safety]``) for its robot: :class:`Safety`.

Derived once from the configuration and the robot model by :func:`safety_for`, compiled
into the stateful C as constants (:mod:`mpci_codegen.emit`), written into the generated
JSON (:func:`safety_metadata`) and read back by the runtime (:func:`safety_from_metadata`),
which applies the same rules in Python (:mod:`mpci_codegen.runtime.safety`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .errors import ConfigError, InputError
from .limit_kinds import COLUMNS as LIMIT_COLUMNS

__all__ = [
    "Safety",
    "safety_for",
    "safety_metadata",
    "safety_from_metadata",
    "PlanLimits",
    "plan_limits",
    "check_limits",
    "POSE_TOLERANCE",
]

#: Default ``safety.pose_tolerance`` by precision.
POSE_TOLERANCE = {"double": 1e-6, "float": 1e-5}


@dataclass(frozen=True)
class Safety:
    """The run-time limits of one configuration and robot.

    Attributes:
        tau_max: ``|τ_j| ≤ tau_max[j]`` [N·m, or N for a prismatic joint]; ``inf``: no limit.
        anti_windup: conditional integration of ``z`` while saturated (MPC-I laws).
        q_min, q_max: joint limits [rad or m] that raise the joint-limit warning
            (``±inf``: none).
        pose_tolerance: accepted deviation of a desired pose from a rigid transform.

    """

    tau_max: np.ndarray
    anti_windup: bool
    q_min: np.ndarray
    q_max: np.ndarray
    pose_tolerance: float

    def __post_init__(self) -> None:
        tau_max = np.array(self.tau_max, dtype=float).reshape(-1)
        q_min = np.array(self.q_min, dtype=float).reshape(-1)
        q_max = np.array(self.q_max, dtype=float).reshape(-1)
        n = tau_max.size
        if q_min.size != n or q_max.size != n:
            raise InputError(
                f"Safety: tau_max, q_min and q_max need one value per joint, got {n}, {q_min.size}, {q_max.size}"
            )
        if not np.all(tau_max > 0):  # NaN fails too
            raise InputError(
                f"Safety.tau_max: every torque limit must be a number > 0 [N·m] (inf for none), got {tau_max}"
            )
        if np.isnan(q_min).any() or np.isnan(q_max).any() or not np.all(q_min <= q_max):
            raise InputError(f"Safety: joint limits need q_min <= q_max (±inf for none), got {q_min} and {q_max}")
        tol = self.pose_tolerance
        if not (isinstance(tol, (int, float)) and 0 < tol < 0.1):
            raise InputError(f"Safety.pose_tolerance must be a number in (0, 0.1), got {tol!r}")
        for name, value in (("tau_max", tau_max), ("q_min", q_min), ("q_max", q_max)):
            value.setflags(write=False)
            object.__setattr__(self, name, value)
        object.__setattr__(self, "anti_windup", bool(self.anti_windup))
        object.__setattr__(self, "pose_tolerance", float(tol))


def _per_joint(name: str, value, robot, urdf: np.ndarray | None, kind: str, give: str) -> np.ndarray:
    """One limit per joint from a configuration value: ``"none"`` (inf), ``"urdf"``, a number or a list.

    ``urdf`` holds the robot file's ``kind`` limits (``inf`` where the file states none, as an
    MJCF's joints have no velocity limit: no limit then); ``give`` says what to write instead
    when one is not a limit (0, negative, NaN: a URDF's ``velocity="0"``, say).
    """
    n = robot.n
    if value == "none":
        return np.full(n, np.inf)
    if value == "urdf":
        bad = [robot.joint_names[j] for j in range(n) if not urdf[j] > 0]
        if bad:
            raise ConfigError(
                name, f'the robot file gives no positive {kind} limit for {", ".join(bad)}: give {give} or "none"'
            )
        return np.array(urdf, dtype=float)
    if isinstance(value, tuple):
        if len(value) != n:
            raise ConfigError(
                name, f"has {len(value)} values, the robot has {n} joints ({', '.join(robot.joint_names)})"
            )
        return np.array(value, dtype=float)
    return np.full(n, float(value))


def safety_for(cfg, robot) -> Safety:
    """The :class:`Safety` of a configuration for its loaded robot.

    Raises:
        ConfigError: ``safety.torque_limit`` has the wrong length, or ``"urdf"`` is asked for
            a robot whose URDF gives no positive effort limit for some joint.

    """
    n = robot.n
    tau_max = _per_joint(
        "safety.torque_limit",
        cfg.safety.torque_limit,
        robot,
        robot.effort_limit,
        "effort",
        f"a list of {n} limits [N·m]",
    )
    if cfg.safety.joint_limits == "urdf":
        q_min, q_max = np.array(robot.lower, dtype=float), np.array(robot.upper, dtype=float)
    else:
        q_min, q_max = np.full(n, -np.inf), np.full(n, np.inf)
    tol = cfg.safety.pose_tolerance if cfg.safety.pose_tolerance is not None else POSE_TOLERANCE[cfg.output.precision]
    return Safety(tau_max, bool(cfg.safety.anti_windup), q_min, q_max, float(tol))


def safety_metadata(safety: Safety) -> dict:
    """The :class:`Safety` as JSON values (``null`` for an infinite limit)."""

    def vec(x):
        return [None if not np.isfinite(v) else float(v) for v in x]

    return {
        "tau_max": vec(safety.tau_max),
        "anti_windup": safety.anti_windup,
        "q_min": vec(safety.q_min),
        "q_max": vec(safety.q_max),
        "pose_tolerance": safety.pose_tolerance,
    }


def safety_from_metadata(data: dict, precision: str = "double") -> Safety:
    """The inverse of :func:`safety_metadata`; a float build's limits rounded to float as in its C."""

    def vec(x, inf):
        out = np.array([inf if v is None else v for v in x], dtype=float)
        return out.astype(np.float32).astype(float) if precision == "float" else out

    return Safety(
        vec(data["tau_max"], np.inf),
        bool(data["anti_windup"]),
        vec(data["q_min"], -np.inf),
        vec(data["q_max"], np.inf),
        float(data["pose_tolerance"]),
    )


@dataclass(frozen=True, eq=False)
class PlanLimits:
    """The limits of a constrained plan, one value per joint for each column of :data:`LIMIT_COLUMNS`.

    Attributes:
        q_min, q_max: position limits [rad or m] (``-inf``, ``inf``: none).
        v_max: speed limits [rad/s], > 0 (``inf``: none).
        a_max: acceleration limits [rad/s²], > 0 (``inf``: none).
        tau_max: torque limits [N·m], > 0 (``inf``: none).
        j_max: jerk limits of the plan [rad/s³], > 0 (``inf``: none, the default).
        tau_rate_max: torque rate limits of the command [N·m/s], > 0 (``inf``: none, the default).

    Validated when built (:class:`~mpci_codegen.errors.InputError` naming the joint and the
    column); it becomes the ``n × 7`` array of the C API only at its boundary (:meth:`as_array`).
    """

    q_min: np.ndarray
    q_max: np.ndarray
    v_max: np.ndarray
    a_max: np.ndarray
    tau_max: np.ndarray
    j_max: np.ndarray | float = np.inf
    tau_rate_max: np.ndarray | float = np.inf

    def __post_init__(self) -> None:
        n = np.size(self.q_min)
        cols = [np.broadcast_to(np.array(getattr(self, c), dtype=float), (n,)).copy() for c in LIMIT_COLUMNS]
        n = cols[0].size
        if any(c.size != n for c in cols):
            sizes = ", ".join(f"{name} {c.size}" for name, c in zip(LIMIT_COLUMNS, cols, strict=True))
            raise InputError(f"PlanLimits: every column needs one value per joint, got {sizes}")
        _check(np.column_stack(cols))
        for name, value in zip(LIMIT_COLUMNS, cols, strict=True):
            value.setflags(write=False)
            object.__setattr__(self, name, value)

    @property
    def n(self) -> int:
        """The number of joints."""
        return self.q_min.size

    @classmethod
    def of(cls, limits, n: int | None = None) -> PlanLimits:
        """``limits`` as :class:`PlanLimits`: itself, or an ``n × 7`` array (columns :data:`LIMIT_COLUMNS`).

        Raises:
            InputError: wrong shape, NaN, ``q_min > q_max``, ``±inf`` on the wrong side, or a
                ``v_max``, ``a_max``, ``tau_max``, ``j_max`` or ``tau_rate_max`` that is not > 0.

        """
        if isinstance(limits, PlanLimits):
            if n is not None and limits.n != n:
                raise InputError(f"limits are for {limits.n} joints, the law has {n}")
            return limits
        arr = np.asarray(limits, dtype=float)
        k = len(LIMIT_COLUMNS)
        if arr.ndim != 2 or arr.shape[1] != k or (n is not None and arr.shape[0] != n):
            rows = "n" if n is None else str(n)
            raise InputError(
                f"limits must have shape ({rows}, {k}) (columns {', '.join(LIMIT_COLUMNS)}), got {arr.shape}"
            )
        return cls(*(arr[:, i] for i in range(k)))

    def as_array(self) -> np.ndarray:
        """The ``n × 7`` array of the C API, columns :data:`LIMIT_COLUMNS` (a new, writable array)."""
        return np.column_stack([getattr(self, c) for c in LIMIT_COLUMNS])

    def replace(self, joint: int | None = None, **columns) -> PlanLimits:
        """A copy with some columns changed: whole columns (arrays or one number), or one ``joint``'s values."""
        unknown = set(columns) - set(LIMIT_COLUMNS)
        if unknown:
            raise InputError(
                f"PlanLimits has no column {sorted(unknown)[0]!r}: the columns are {', '.join(LIMIT_COLUMNS)}"
            )
        new = {c: np.array(getattr(self, c), dtype=float) for c in LIMIT_COLUMNS}
        for c, value in columns.items():
            if joint is None:
                new[c] = np.broadcast_to(np.asarray(value, dtype=float), (self.n,)).copy()
            else:
                new[c][joint] = float(value)
        return PlanLimits(**new)


def plan_limits(cfg, robot) -> PlanLimits:
    """The :class:`PlanLimits` of a configuration for its robot.

    Positions and torques are those of :func:`safety_for` (``[safety] joint_limits`` and
    ``torque_limit``); speeds, accelerations, jerks and torque rates those of ``[limits]``;
    ``inf`` for none.

    Raises:
        ConfigError: a list of the wrong length, or ``"urdf"`` for a joint the URDF gives no
            positive velocity limit.

    """
    safety = safety_for(cfg, robot)
    v_max = _per_joint("limits.v_max", cfg.limits.v_max, robot, robot.velocity_limit, "velocity", "a number, a list")
    a_max = _per_joint("limits.a_max", cfg.limits.a_max, robot, None, "acceleration", "a number, a list")
    j_max = _per_joint("limits.j_max", cfg.limits.j_max, robot, None, "jerk", "a number, a list")
    rate = _per_joint("limits.tau_rate_max", cfg.limits.tau_rate_max, robot, None, "torque rate", "a number, a list")
    return PlanLimits(safety.q_min, safety.q_max, v_max, a_max, safety.tau_max, j_max, rate)


def check_limits(limits, n: int) -> np.ndarray:
    """``limits`` (:class:`PlanLimits` or an ``n × 7`` array) as the validated ``n × 7`` float array.

    Raises:
        InputError: as :meth:`PlanLimits.of`.

    """
    return PlanLimits.of(limits, n).as_array()


def _check(arr: np.ndarray) -> None:
    """Refuse NaN, ``q_min > q_max``, an infinity on the wrong side, a column after the positions not > 0."""
    column = {c: i for i, c in enumerate(LIMIT_COLUMNS)}
    if np.isnan(arr).any():
        j, c = np.argwhere(np.isnan(arr))[0]
        raise InputError(f"limits: {LIMIT_COLUMNS[c]} of joint {j + 1} is NaN: give a number, or inf for no limit")
    for name, wrong, none in (("q_min", np.inf, "-inf"), ("q_max", -np.inf, "inf")):
        bad = np.flatnonzero(arr[:, column[name]] == wrong)
        if bad.size:
            raise InputError(f"limits: {name} of joint {int(bad[0]) + 1} is {wrong:g}: use {none} for no limit")
    lo, hi = arr[:, column["q_min"]], arr[:, column["q_max"]]
    bad = np.flatnonzero(lo > hi)
    if bad.size:
        j = int(bad[0])
        raise InputError(f"limits: joint {j + 1} has q_min {lo[j]:g} > q_max {hi[j]:g} [rad]")
    for name in LIMIT_COLUMNS[column["q_max"] + 1 :]:  # every column after the positions, as the C checks
        col = arr[:, column[name]]
        bad = np.flatnonzero(~(col > 0))
        if bad.size:
            j = int(bad[0])
            raise InputError(f"limits: {name} of joint {j + 1} is {col[j]:g}: it must be > 0 (inf for none)")
