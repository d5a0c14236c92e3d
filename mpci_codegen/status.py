"""The status codes of the stateful C API, defined once.

``<prefix>_ctrl.h`` gets its ``#define MPCI_*`` lines and their documentation from
:data:`STATUS`; the Python runtime reads the same table to name a code it receives, and
``docs/c-api.md`` renders it. A step returns ``MPCI_OK``, a sum of warning bits (the torque
was written and the state advanced), or one negative error (the torque was set to zero
unless its pointer is NULL, and the state is unchanged).
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["Status", "STATUS", "CODES", "meaning", "c_defines", "c_doc", "markdown_table"]


@dataclass(frozen=True)
class Status:
    """One status code: ``MPCI_<name>`` = ``code``, with what it means to the caller."""

    name: str
    code: int
    meaning: str

    @property
    def macro(self) -> str:
        """The C macro name (``MPCI_WARN_SATURATED``)."""
        return f"MPCI_{self.name}"


#: Every status a stateful function returns.
STATUS: tuple[Status, ...] = (
    Status("OK", 0, "tau written, state advanced"),
    Status(
        "WARN_UNREACHABLE",
        1,
        "task_ik only: some desired poses had no IK solution and kept the previous theta_d",
    ),
    Status(
        "WARN_SATURATED",
        2,
        "some |tau_j| exceeded tau_max[j] (constrained laws: or left the torque rate's band) and was clamped "
        "to it (bits of c->saturated); with "
        "c->anti_windup, z_j kept its value where its increment pushed tau_j further into the "
        "limit (conditional integration)",
    ),
    Status(
        "WARN_JOINT_LIMIT",
        4,
        "some measured q_j outside the URDF limits (bits of c->outside); tau computed as usual",
    ),
    Status(
        "WARN_RELAXED",
        8,
        "constrained laws only: the position, velocity and acceleration limits of some joints (bits of "
        "c->relaxed) could not all hold and were relaxed by the exact penalty; the torque limits held",
    ),
    Status(
        "WARN_ITER_LIMIT",
        16,
        "constrained laws only: the QP solver reached its iteration limit; the last iterate was used and "
        "the torque clamped to tau_max and the torque rate's band",
    ),
    Status("ERR_NULL", -1, "a NULL pointer among the arguments; nothing written"),
    Status("ERR_NONFINITE_INPUT", -2, "NaN or Inf in an input"),
    Status("ERR_NONFINITE_OUTPUT", -3, "the law produced NaN or Inf"),
    Status(
        "ERR_BAD_POSE",
        -4,
        "a desired pose is not a rigid transform: max |R^T R - I| or |bottom row - [0 0 0 1]| "
        "above the pose tolerance, or det R <= 0",
    ),
    Status(
        "ERR_BAD_LIMIT",
        -5,
        "a tau_max[j] that is not > 0 (NaN, 0, negative); for the constrained laws also a NaN limit, "
        "q_min > q_max, or a v_max or a_max that is not > 0",
    ),
)

#: ``{"OK": 0, "WARN_SATURATED": 2, ...}``: the codes by name.
CODES: dict[str, int] = {s.name: s.code for s in STATUS}
_BY_CODE = {s.code: s for s in STATUS}


def meaning(code: int) -> str:
    """What a returned status means: the error's text, or the warnings' texts joined."""
    if code in _BY_CODE:
        return _BY_CODE[code].meaning
    if code > 0:
        bits = [s for s in STATUS if s.code > 0 and code & s.code]
        if bits and sum(s.code for s in bits) == code:
            return "; ".join(s.meaning for s in bits)
    return f"an unknown status {code}"


def c_defines() -> str:
    """The ``#define`` lines of ``<prefix>_ctrl.h`` (negative codes in parentheses)."""
    return "".join(f"#define {s.macro} {s.code if s.code >= 0 else f'({s.code})'}\n" for s in STATUS)


def c_doc(width: int = 94) -> str:
    """The status list of ``<prefix>_ctrl.h``'s header comment, one wrapped entry per code."""
    import textwrap

    label = max(len(f"{s.macro} ({s.code})") for s in STATUS) + 2
    lines = []
    for s in STATUS:
        head = f"{s.macro} ({s.code})".ljust(label)
        body = textwrap.wrap(s.meaning, width - label - 5) or [""]
        lines.append(f" *   {head}{body[0]}")
        lines.extend(f" *   {' ' * label}{rest}" for rest in body[1:])
    return "\n".join(lines)


def markdown_table() -> str:
    """The status codes as a Markdown table (``docs/c-api.md``)."""
    rows = ["| code | macro | meaning |", "|---:|---|---|"]
    rows += [f"| {s.code} | `{s.macro}` | {s.meaning.replace('|', chr(92) + '|')} |" for s in STATUS]
    return "\n".join(rows) + "\n"
