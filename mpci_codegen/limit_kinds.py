"""The kinds of limit a constrained law honours, described once: :data:`LIMIT_KINDS`.

Each kind has its columns in a law's ``limits`` argument (``n × 7``, column-major in C), the
bit it sets in a controller's ``active`` field when one of its limits shapes the plan, its
unit and what it bounds. The C header's ``<PREFIX>_ACTIVE_*`` lines (:func:`c_defines`), the
registry's ``limits`` argument (:mod:`mpci_codegen.laws`), the validated
:class:`~mpci_codegen.limits.PlanLimits`, the runtime's names of the active kinds and the
docs' table (:func:`markdown_table`) all follow from it. Adding a kind is adding an entry
here and its rows in the plan (``templates/qp_plan*.c.in``, ``check/plan_reference.py``).
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = [
    "LimitKind",
    "LIMIT_KINDS",
    "COLUMNS",
    "RELAXABLE",
    "column",
    "kind",
    "c_defines",
    "c_columns",
    "active_names",
    "markdown_table",
]


@dataclass(frozen=True)
class LimitKind:
    """One kind of limit.

    Attributes:
        name: the kind's name (``position``), also the ``<PREFIX>_ACTIVE_<NAME>`` macro's suffix.
        columns: its columns of ``limits``, in order (``q_min``, ``q_max``).
        bit: its bit in a controller's ``active`` field.
        unit: the unit of its values.
        bounds: what it bounds, in a few words.
        relaxable: whether the plan relaxes it (by the exact penalty) when the limits cannot all
            hold; the torque limits never are.

    """

    name: str
    columns: tuple[str, ...]
    bit: int
    unit: str
    bounds: str
    relaxable: bool = True

    @property
    def macro_suffix(self) -> str:
        """``ACTIVE_POSITION``."""
        return f"ACTIVE_{self.name.upper()}"


#: Every kind of limit, in the order of its columns in ``limits``.
LIMIT_KINDS: tuple[LimitKind, ...] = (
    LimitKind("position", ("q_min", "q_max"), 1, "rad", "the predicted joint positions theta(k+i), i = 1..p"),
    LimitKind("velocity", ("v_max",), 2, "rad/s", "|predicted joint speed|, i = 1..p"),
    LimitKind("acceleration", ("a_max",), 4, "rad/s^2", "|planned acceleration w(k+l-1)|, l = 1..m"),
    LimitKind("torque", ("tau_max",), 8, "N*m", "|first step's torque tau(k)|", relaxable=False),
    LimitKind(
        "jerk",
        ("j_max",),
        16,
        "rad/s^3",
        "|w(k+l-1) - w(k+l-2)| / dt, l = 1..m; w(k-1) the last step's first planned acceleration",
    ),
    LimitKind(
        "torque_rate",
        ("tau_rate_max",),
        32,
        "N*m/s",
        "|tau(k) - tau(k-1)| / dt of the command as returned; from the robot's own torque after _init",
        relaxable=False,
    ),
)
#: The columns of ``limits`` in order: ``q_min, q_max, v_max, a_max, tau_max, j_max, tau_rate_max``.
COLUMNS: tuple[str, ...] = tuple(c for k in LIMIT_KINDS for c in k.columns)
_BY_COLUMN = {c: i for i, c in enumerate(COLUMNS)}
_BY_NAME = {k.name: k for k in LIMIT_KINDS}


def column(name: str) -> int:
    """The index of column ``name`` (``"v_max"`` → 2) in ``limits``."""
    try:
        return _BY_COLUMN[name]
    except KeyError:
        raise KeyError(f"no limit column {name!r}: the columns are {', '.join(COLUMNS)}") from None


def kind(name: str) -> LimitKind:
    """The kind called ``name``."""
    try:
        return _BY_NAME[name]
    except KeyError:
        raise KeyError(f"no limit kind {name!r}: the kinds are {', '.join(_BY_NAME)}") from None


def unit_of(col: str) -> str:
    """The unit of column ``col``."""
    return next(k.unit for k in LIMIT_KINDS if col in k.columns)


def c_defines(prefix: str) -> str:
    """The ``#define <PREFIX>_ACTIVE_*`` lines of ``<prefix>_qp.h``."""
    up = prefix.upper()
    return "".join(f"#define {up}_{k.macro_suffix} {k.bit}\n" for k in LIMIT_KINDS)


def c_columns() -> str:
    """The ``#define Q_LIM_<COLUMN> <index>`` lines of ``<prefix>_qp.c``: where each column of ``limits`` starts."""
    return "".join(f"#define Q_LIM_{c.upper()} {i} /* [{unit_of(c)}] */\n" for i, c in enumerate(COLUMNS))


#: The kinds the plan relaxes (each joint has one slack per kind), in order.
RELAXABLE: tuple[str, ...] = tuple(k.name for k in LIMIT_KINDS if k.relaxable)


def active_names(bits: int) -> tuple[str, ...]:
    """The kinds whose bit is set in ``bits`` (a controller's ``active`` field), in order."""
    return tuple(k.name for k in LIMIT_KINDS if bits & k.bit)


def markdown_table() -> str:
    """The kinds of limit as a Markdown table (``docs/constrained.md``)."""
    head = "| kind | columns of `limits` | unit | bounds | `active` bit | relaxed when infeasible |"
    rows = [head, "|---|---|---|---|---:|---|"]
    for k in LIMIT_KINDS:
        cols = ", ".join(f"`{c}`" for c in k.columns)
        bounds = k.bounds.replace("|", "\\|")
        rows.append(f"| {k.name} | {cols} | {k.unit} | {bounds} | {k.bit} | {'yes' if k.relaxable else 'never'} |")
    return "\n".join(rows) + "\n"
