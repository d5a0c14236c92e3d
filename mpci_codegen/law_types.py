"""The parts a law of the registry (:mod:`mpci_codegen.laws`) is made of: its arguments, carries and state.

Pure description (the standard library alone). Shapes are written in the sizes of the
configuration: ``n`` joints, ``p`` prediction steps and ``m`` control steps, ``nc`` the
constrained plan's rows, ``ni`` the identification's state, or a literal count.
"""

from __future__ import annotations

from dataclasses import dataclass

from .law_state import ident_size, plan_rows

__all__ = ["Arg", "Carry", "State"]

_POSE = "m (position), 1 (rotation)"


@dataclass(frozen=True)
class Arg:
    """One input or output of a law.

    Attributes:
        name: the argument's name in C, Python and the metadata.
        rows, cols: its shape in terms of ``n``, ``p`` and ``m`` (``"n"``, ``"4"``, ``"1"``,
            ``"nc"``, ``"ni"``; ``"1"``, ``"n"``, ``"p"``, ``"m"``, ``"5"``, ``"4"``, ``"4p"``, ``"10"``);
            ``"nc"`` is the constrained plan's rows (:func:`plan_rows`), ``"ni"`` the
            identification's state (:func:`ident_size`).
        unit: its unit (``rad``, ``N*m``, ``1`` for a count).
        doc: what it is, in a line.
        tol: for an output, the largest accepted |C − reference| of a double build and of
            a float build against the double reference [its unit].
        pose: homogeneous 4×4 poses side by side, each checked to be a rigid transform.
        ctype: ``"real"`` (``casadi_real``) or ``"int"`` (a count).
        at_most: for a count the reference does not share (the solver's iterations), the
            name of the generated folder's value that bounds it (``max_iter``): verify checks
            it instead of a difference.
        relative: ``tol`` bounds ``|C − reference| / max(1, max |reference|)`` instead (a
            solver's plan, accurate to its magnitude: plans of 1e5 rad/s² on TIAGo's arm).
        path: an output that records the C solver's path, not a result (its warm start): no
            reference shares it, so verify compares none; what it must do, give the stateful
            API's step to the bit, the tests check.

    """

    name: str
    rows: str
    cols: str
    unit: str
    doc: str
    tol: tuple[float, float] | None = None
    pose: bool = False
    ctype: str = "real"
    at_most: str | None = None
    relative: bool = False
    path: bool = False

    def shape(self, n: int, p: int, m: int | None = None) -> tuple[int, int]:
        """``(rows, cols)`` for ``n`` joints, ``p`` prediction and ``m`` control steps."""
        return _size(self.rows, n, p, m), _size(self.cols, n, p, m)

    def array_shape(self, n: int, p: int, m: int | None = None) -> tuple[int, ...]:
        """The NumPy shape a caller passes: ``(n,)`` for a column, else ``(rows, cols)``."""
        rows, cols = self.shape(n, p, m)
        return (rows,) if cols == 1 else (rows, cols)

    def c_size(self, prefix: str) -> str:
        """The element count as a C expression of the header's macros (``MPCI_UR5_N * MPCI_UR5_P``)."""
        factor, macros = 1, []
        for dim in (self.rows, self.cols):
            if dim in ("n", "p", "m", "nc", "ni"):
                macros.append(_macro(dim, prefix))
            elif dim.endswith("p"):
                factor *= int(dim[:-1])
                macros.append(_macro("p", prefix))
            else:
                factor *= int(dim)
        return " * ".join(([str(factor)] if factor != 1 or not macros else []) + macros)

    def c_poses(self, prefix: str) -> str:
        """For a pose argument, the number of 4×4 poses side by side as a C expression."""
        return "1" if self.cols == "4" else _macro(self.cols.removeprefix("4"), prefix)


def _size(dim: str, n: int, p: int, m: int | None = None) -> int:
    if dim == "ni":
        return ident_size(n)
    if dim == "nc":
        if m is None:
            raise ValueError("this argument's size depends on the control horizon m: pass m")
        return plan_rows(n, p, m)
    if dim == "n":
        return n
    if dim == "p":
        return p
    if dim == "m":
        if m is None:
            raise ValueError("this argument's size depends on the control horizon m: pass m")
        return m
    if dim.endswith("p"):
        return int(dim[:-1]) * p
    return int(dim)


def _macro(dim: str, prefix: str) -> str:
    up = prefix.upper()
    if dim == "nc":
        return f"{up}_QP_NC"
    if dim == "ni":
        return f"{up}_QP_NI"
    if dim == "n":
        return f"{up}_N"
    if dim == "p":
        return f"{up}_P"
    if dim == "m":
        return f"{up}_M"
    if dim.endswith("p"):
        return f"{dim[:-1]} * {up}_P"
    return dim


@dataclass(frozen=True)
class Carry:
    """State a stateful controller keeps between steps: input ``name`` ← output ``update``.

    Attributes:
        name: the input the struct holds (``z``); it is also the struct field's name.
        update: the output that replaces it after a successful step (``z_next``).
        doc: what the struct field holds, in a few words.
        init: ``None``: reset to zeros; else the name of ``_init``'s optional argument
            that sets it, which when NULL leaves it unset until the first step, where the
            measured ``q`` stands in (a flag ``has_<name>`` in the struct says which).

    """

    name: str
    update: str
    doc: str
    init: str | None = None


@dataclass(frozen=True)
class State:
    """One field of a constrained law's controller beyond its carries: the state of its plan and rule.

    Attributes:
        name: the struct field's name.
        ctype: ``"real"``, ``"int"`` or ``"ulong"`` (a joint bit mask).
        size: ``"n"`` (one per joint), ``"1"`` (a scalar) or ``"nx"`` (one per plan variable).
        doc: what it holds, with its unit.

    """

    name: str
    ctype: str
    size: str
    doc: str
