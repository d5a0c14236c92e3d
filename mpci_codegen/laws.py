"""The control laws the compiler emits, each described once.

One :class:`Law` entry per function of the generated C: its arguments with shapes, units
and meaning, the state a controller carries between steps, the warning an output raises,
and how its inputs are drawn for verification. Everything else is derived from it: the
configuration's law names, the CasADi function signature (:mod:`mpci_codegen.control`), the
header documentation, the JSON metadata and the stateful C struct (:mod:`mpci_codegen.emit`),
the struct's ctypes mirror and the input checks (:mod:`mpci_codegen.runtime`), the verify
tolerances and the random inputs of verify and bench (:mod:`mpci_codegen.check`). Adding a
law means adding an entry here and its math in :mod:`mpci_codegen.control.functions`.

Shapes are written in the sizes of the configuration: ``n`` joints, ``p`` prediction
steps and ``m`` control steps; matrices are column-major in C.

The constrained laws (:data:`QP_LAWS`) are described the same way, but their C is a
template (``templates/qp_plan.c.in``) that calls the CasADi functions they ``need``.
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = [
    "Arg",
    "Carry",
    "Law",
    "LAWS",
    "LAW_NAMES",
    "STATEFUL_LAWS",
    "QP_LAWS",
    "QP_LAW_NAMES",
    "UNITS",
    "LIMIT_COLUMNS",
    "law",
]

_POSE = "m (position), 1 (rotation)"


@dataclass(frozen=True)
class Arg:
    """One input or output of a law.

    Attributes:
        name: the argument's name in C, Python and the metadata.
        rows, cols: its shape in terms of ``n``, ``p`` and ``m`` (``"n"``, ``"4"``, ``"1"``;
            ``"1"``, ``"n"``, ``"p"``, ``"m"``, ``"5"``, ``"4"``, ``"4p"``).
        unit: its unit (``rad``, ``N*m``, ``1`` for a count).
        doc: what it is, in a line.
        tol: for an output, the largest accepted |C − reference| of a double build and of
            a float build against the double reference [its unit].
        pose: homogeneous 4×4 poses side by side, each checked to be a rigid transform.

    """

    name: str
    rows: str
    cols: str
    unit: str
    doc: str
    tol: tuple[float, float] | None = None
    pose: bool = False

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
            if dim in ("n", "p", "m"):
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
class Law:
    """One emitted function (see the module docstring).

    Attributes:
        name: the law's name; the C symbol is ``<prefix>_<name>``.
        meaning: what it computes, with the paper's equations, in a line.
        inputs, outputs: its arguments in order.
        carries: state between steps (stateful laws); ``()`` for a stateless one.
        stateful: whether ``<prefix>_ctrl.h`` gets a controller struct for it.
        warns: outputs whose nonzero value raises a status bit (output → status name);
            the struct keeps their last value as an ``int`` field of the same name.
        samples: which random inputs verify and bench draw: ``"joint"`` (independent
            joint states and previews) or ``"task"`` (reachable poses on a smooth path).
        sincos: the form of its emitted sine and cosine (:mod:`mpci_codegen.emit.trig`).
        needs: for a constrained law, the CasADi functions its C calls.

    """

    name: str
    meaning: str
    inputs: tuple[Arg, ...]
    outputs: tuple[Arg, ...]
    carries: tuple[Carry, ...] = ()
    stateful: bool = False
    warns: tuple[tuple[str, str], ...] = ()
    samples: str = "joint"
    sincos: str = "inline"
    needs: tuple[str, ...] = ()

    @property
    def names_in(self) -> tuple[str, ...]:
        """Input names in order."""
        return tuple(a.name for a in self.inputs)

    @property
    def names_out(self) -> tuple[str, ...]:
        """Output names in order."""
        return tuple(a.name for a in self.outputs)

    @property
    def user_inputs(self) -> tuple[Arg, ...]:
        """The inputs a caller of the stateful step passes.

        The others are carried, and a constrained law's controller holds its ``limits``
        (set by ``_set_limits``).
        """
        carried = {c.name for c in self.carries} | {"limits"}
        return tuple(a for a in self.inputs if a.name not in carried)

    def arg(self, name: str) -> Arg:
        """The input or output called ``name``."""
        for a in self.inputs + self.outputs:
            if a.name == name:
                return a
        raise KeyError(f"{self.name} has no argument {name!r}")


def _a(name: str, rows: str, cols: str, unit: str, doc: str, tol: tuple[float, float] | None = None) -> Arg:
    return Arg(name, rows, cols, unit, doc, tol, pose=unit == _POSE)


Q = _a("q", "n", "1", "rad", "measured joint positions theta(k)")
DQ = _a("dq", "n", "1", "rad/s", "measured joint velocities")
Z = _a("z", "n", "1", "rad*s", "integral state z = sum(theta_d - theta) dt before this step")
QD_PREV_NIK = _a("qd_prev", "n", "1", "rad", "last step's theta_d(k+1) (q(0) at the start)")
QD_PREV_IK = _a("qd_prev", "n", "1", "rad", "last step's theta_d(k) (q(0) at the start)")
T_PREVIEW = _a("T_preview", "4", "4p", _POSE, "desired poses T_d(k+1) .. T_d(k+p) side by side, base frame")
QD_PREVIEW = _a("qd_preview", "n", "p", "rad", "joint preview: column i is theta_d(k+i)")
QD_NOW = _a("qd_now", "n", "1", "rad", "desired joint positions theta_d(k)")
#: The columns of a constrained law's ``limits`` (``n × 5``, column-major), in order.
LIMIT_COLUMNS = ("q_min", "q_max", "v_max", "a_max", "tau_max")
LIMITS = _a(
    "limits",
    "n",
    "5",
    "rad, rad, rad/s, rad/s^2, N*m",
    "limits by column: q_min, q_max, v_max, a_max, tau_max (INFINITY: none)",
)


Z_CARRY = Carry("z", "z_next", "integral state z = sum(theta_d - theta) dt")
QD_CARRY = Carry("qd_prev", "qd_next", "previous theta_d", init="qd0")


def _tau(tol):
    return _a("tau", "n", "1", "N*m", "joint torques", tol)


def _z_next(tol):
    return _a("z_next", "n", "1", "rad*s", "integral state after this step", tol)


#: Every law code generation can emit, in the order it emits them.
LAWS: dict[str, Law] = {
    law.name: law
    for law in (
        Law(
            "rnea",
            "inverse dynamics tau = M(q) ddq + h(q, dq) (recursive Newton-Euler)",
            (Q, DQ, _a("ddq", "n", "1", "rad/s^2", "joint accelerations")),
            (_tau((1e-9, 1e-4)),),
        ),
        Law(
            "fk",
            "homogeneous pose T of the end-effector frame in the base frame",
            (Q,),
            (_a("T", "4", "4", _POSE, "end-effector pose in the base frame", (1e-12, 1e-6)),),
        ),
        Law(
            "dynamics",
            "mass matrix M(q) (RNEA's Jacobian in ddq) and bias torques h(q, dq) = RNEA(q, dq, 0)",
            (Q, DQ),
            (
                _a("M", "n", "n", "kg*m^2", "joint-space mass matrix", (1e-9, 1e-4)),
                _a("h", "n", "1", "N*m", "Coriolis, centrifugal and gravity torques", (1e-9, 1e-4)),
            ),
        ),
        Law(
            "nik_preview",
            "MPC-I_NIK's joint preview, Algorithm 2 (68)-(69), from the measured pose",
            (Q, T_PREVIEW),
            (_a("qd_preview", "n", "p", "rad", "joint preview: column i is theta_d(k+i)", (1e-10, 1e-5)),),
            samples="task",
            sincos="compact",
        ),
        Law(
            "joint_mpc",
            "joint-space MPC, eqs (29), (33), (36)",
            (Q, DQ, QD_PREVIEW),
            (_tau((1e-9, 1e-3)),),
            stateful=True,
        ),
        Law(
            "joint_mpci",
            "joint-space MPC-I, Algorithm 1: z_next = z + (qd_now - q) dt, then (53), (62), (61)",
            (Q, DQ, QD_NOW, QD_PREVIEW, Z),
            (_tau((1e-9, 1e-3)), _z_next((1e-12, 1e-7))),
            carries=(Z_CARRY,),
            stateful=True,
        ),
        Law(
            "task_nik",
            "task-space MPC-I_NIK, Algorithm 2: joint preview by (68)-(69) from the measured pose, then MPC-I",
            (Q, DQ, T_PREVIEW, QD_PREV_NIK, Z),
            (
                _tau((1e-8, 1e-3)),
                _z_next((1e-12, 1e-7)),
                _a("qd_next", "n", "1", "rad", "this step's theta_d(k+1), the next step's qd_prev", (1e-10, 1e-5)),
            ),
            carries=(Z_CARRY, QD_CARRY),
            stateful=True,
            samples="task",
            sincos="compact",
        ),
        Law(
            "task_ik",
            "task-space MPC-I_IK, eq (65): joint preview by closed-form UR inverse kinematics, then MPC-I",
            (Q, DQ, _a("T_now", "4", "4", _POSE, "desired pose T_d(k), base frame"), T_PREVIEW, QD_PREV_IK, Z),
            (
                _tau((1e-8, 1e-3)),
                _z_next((1e-12, 1e-7)),
                _a("qd_next", "n", "1", "rad", "this step's theta_d(k), the next step's qd_prev", (1e-10, 1e-5)),
                _a("unreachable", "1", "1", "1", "poses of T_now, T_preview without an IK solution", (0.0, 0.0)),
            ),
            carries=(Z_CARRY, QD_CARRY),
            stateful=True,
            warns=(("unreachable", "WARN_UNREACHABLE"),),
            samples="task",
            sincos="libm",
        ),
    )
}


def _qp_outputs(tol, plan_tol):
    # float: the position rows' bounds are differences of angles up to pi (float's 2.4e-7 rad),
    # divided by A's Δt²/2 = 3e-4 s²: a plan of tens of rad/s² moves by 1e-2 (docs/constrained.md)
    return (
        _tau(tol),
        _z_next((1e-12, 1e-7)),
        _a("w_plan", "n", "m", "rad/s^2", "the plan W: column l is w(k+l-1), l = 1..m", (plan_tol, 5e-2)),
        _a("iterations", "1", "1", "1", "iterations of the QP solver (int)"),
    )


#: The constrained laws (``docs/constrained.md``): the C of ``templates/qp_plan.c.in``.
QP_LAWS: dict[str, Law] = {
    law.name: law
    for law in (
        Law(
            "joint_mpci_qp",
            "constrained joint-space MPC-I: the plan W under position, velocity, acceleration and torque limits",
            (Q, DQ, QD_NOW, QD_PREVIEW, Z, LIMITS),
            _qp_outputs((1e-9, 5e-3), 1e-9),
            carries=(Z_CARRY,),
            stateful=True,
            needs=("rnea", "dynamics"),
        ),
        Law(
            "task_nik_qp",
            "constrained task-space MPC-I_NIK: Algorithm 2's joint preview, then joint_mpci_qp's plan",
            (Q, DQ, T_PREVIEW, QD_PREV_NIK, Z, LIMITS),
            # the plan, like the torque, 10x the joint law's: it is K_W times the NIK preview's
            # error, and the gains rule's stiff K_W (up to 7,400 1/s^2) turns 3e-13 rad into 1e-9
            _qp_outputs((1e-8, 5e-3), 1e-8)[:2]
            + (_a("qd_next", "n", "1", "rad", "this step's theta_d(k+1), the next step's qd_prev", (1e-10, 1e-5)),)
            + _qp_outputs((1e-8, 5e-3), 1e-8)[2:],
            carries=(Z_CARRY, QD_CARRY),
            stateful=True,
            samples="task",
            needs=("rnea", "dynamics", "nik_preview"),
        ),
    )
}
#: The constrained laws' names, in emission order.
QP_LAW_NAMES: tuple[str, ...] = tuple(QP_LAWS)

#: The law names, in emission order.
LAW_NAMES: tuple[str, ...] = tuple(LAWS)
#: The laws that get a stateful controller in ``<prefix>_ctrl.h``.
STATEFUL_LAWS: tuple[str, ...] = tuple(name for name, lw in LAWS.items() if lw.stateful)
#: Units of every argument by name (one name has one unit in every law).
UNITS: dict[str, str] = {a.name: a.unit for lw in (*LAWS.values(), *QP_LAWS.values()) for a in lw.inputs + lw.outputs}


def law(name: str) -> Law:
    """The registry entry of ``name`` (a ``KeyError`` lists the known laws)."""
    if name in QP_LAWS:
        return QP_LAWS[name]
    try:
        return LAWS[name]
    except KeyError:
        known = ", ".join(LAW_NAMES + QP_LAW_NAMES)
        raise KeyError(f"unknown law {name!r}: the laws are {known}") from None
