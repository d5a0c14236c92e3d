"""The C of the constrained laws' QP solver, rendered from ``templates/qp.c.in``.

A dense dual active-set method (Goldfarb–Idnani) for ``min ½xᵀHx + fᵀx`` subject to
``lo ≤ Cx ≤ hi``, sized at generation time: for the constrained plan of
:mod:`mpci_codegen.check.constrained`, ``n·m`` variables and at most ``n(2p + m) + n`` rows
(position and velocity over the horizon, acceleration over the plan, torque). It is verified
against DAQP on those problems (``tests/emit/test_qp.py``); the generated laws do not call it
yet.
"""

from __future__ import annotations

from .c_text import render

__all__ = ["plan_sizes", "qp_source"]


def plan_sizes(n: int, p: int, m: int) -> tuple[int, int]:
    """``(variables, rows)`` of the constrained plan for ``n`` joints, horizons ``p`` and ``m``."""
    return n * m, n * (2 * p + m) + n


def qp_source(prefix: str, nx: int, nc: int) -> str:
    """``<prefix>_qp.c``: the solver for at most ``nx`` variables and ``nc`` rows."""
    return render("qp.c.in", prefix=prefix, PREFIX=prefix.upper(), nx=nx, nc=nc)
