"""The control laws the compiler emits, each described once.

One :class:`Law` entry per function of the generated C: its arguments with shapes, units
and meaning, the state a controller carries between steps, the warning an output raises,
and how its inputs are drawn for verification. Everything else is derived from it: the
configuration's law names, the CasADi function signature (:mod:`mpci_codegen.control`), the
header documentation, the JSON metadata and the stateful C struct (:mod:`mpci_codegen.emit`),
the struct's ctypes mirror and the input checks (:mod:`mpci_codegen.runtime`), the verify
tolerances and the random inputs of verify and bench (:mod:`mpci_codegen.check`). Adding a
law means adding an entry here, its math (``Law.math``) and its reference (``Law.reference``);
:func:`registered` adds one for a while, as a user's script or a test does.

Shapes are written in the sizes of the configuration: ``n`` joints, ``p`` prediction
steps and ``m`` control steps; matrices are column-major in C.

Laws are of two kinds (:data:`KINDS`): ``"casadi"``, one CasADi function in ``<prefix>.c``
whose math is a builder of SX expressions, and ``"constrained"``, a constrained MPC-I law in
``<prefix>_qp.c`` whose C comes from templates (``templates/qp_*.c.in``) and calls the CasADi
functions it ``needs``. Both are entries of the one table :data:`LAWS`.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass, replace
from importlib import import_module

from .errors import RegistryError
from .law_state import IDENT_STATE, RULE_STATE, ident_size, plan_rows
from .law_types import _POSE, Arg, Carry, State
from .limit_kinds import COLUMNS as LIMIT_COLUMNS
from .limit_kinds import LIMIT_KINDS

__all__ = [
    "Arg",
    "Carry",
    "Law",
    "State",
    "CONSTRAINED_STATE",
    "RULE_STATE",
    "IDENT_STATE",
    "ident_size",
    "plan_rows",
    "KINDS",
    "LAWS",
    "LIMIT_COLUMNS",
    "law",
    "law_at",
    "at_delay",
    "flight_arg",
    "law_names",
    "stateful_laws",
    "units",
    "resolve",
    "registered",
]

#: The kinds of law: how its C is made (see the module docstring).
KINDS = ("casadi", "constrained")

_PI = "N*m/kg, N*m/(kg*m), N*m/(kg*m^2)"
_FUNCTIONS = "mpci_codegen.control.functions"
_BASELINES = "mpci_codegen.control.baselines"


#: The state of every constrained law's controller after its carries, in the struct's order; the
#: solver's work space follows it (``templates/qp_plan.h.in``).
CONSTRAINED_STATE: tuple[State, ...] = (
    State("limits", "real", "limits", "limits, n x 7 column-major; see _set_limits"),
    State("limited", "ulong", "1", "bit j: a position, velocity or acceleration limit shaped joint j's plan"),
    State("relaxed", "ulong", "1", "bit j: joint j's limits were relaxed at the last step"),
    State("active", "int", "1", "{PREFIX}_ACTIVE_* bits: the kinds of limit active at the last step"),
    State("iterations", "int", "1", "QP iterations of the last step"),
    State("saturated", "ulong", "1", "bit j: tau_j was clamped by the last step (0 after an error)"),
    State("outside", "ulong", "1", "bit j: q_j outside [q_min, q_max] at the last step (0 after an error)"),
)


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
        kind: ``"casadi"`` or ``"constrained"`` (:data:`KINDS`).
        needs: for a constrained law, the CasADi functions its C calls.
        math: for a CasADi law, its builder ``(robot, cfg, gains, inputs by name) -> outputs``
            in the registry's order, or its ``"module:name"``.
        predicts: the law runs on the state predicted for when its torque acts, with
            ``[controller] delay`` > 0 (:func:`at_delay`): its builder returns, after its
            outputs, the acceleration ``w`` [rad/s²] it commands.
        reference: the NumPy reference ``(reference, *inputs) -> outputs``, or its
            ``"module:name"``; ``None``: the method of the law's name of
            :class:`~mpci_codegen.check.reference.Reference` (of
            :class:`~mpci_codegen.check.plan_reference.ConstrainedReference` for a constrained law).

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
    kind: str = "casadi"
    needs: tuple[str, ...] = ()
    math: Callable | str | None = None
    reference: Callable | str | None = None
    predicts: bool = False

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise RegistryError(f"law {self.name!r}: kind must be one of {', '.join(KINDS)}, got {self.kind!r}")
        if self.kind == "casadi" and self.math is None:
            raise RegistryError(f"law {self.name!r}: a CasADi law needs its math (a builder or 'module:name')")
        for a in self.outputs:
            if a.tol is None and a.at_most is None and not a.path:
                raise RegistryError(f"law {self.name!r}: output {a.name!r} needs a verify bound (tol or at_most)")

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
DDQ = _a("ddq", "n", "1", "rad/s^2", "joint accelerations")
Z = _a("z", "n", "1", "rad*s", "integral state z = sum(theta_d - theta) dt before this step")
QD_PREV_NIK = _a("qd_prev", "n", "1", "rad", "last step's theta_d(k+1) (q(0) at the start)")
QD_PREV_IK = _a("qd_prev", "n", "1", "rad", "last step's theta_d(k) (q(0) at the start)")
T_PREVIEW = _a("T_preview", "4", "4p", _POSE, "desired poses T_d(k+1) .. T_d(k+p) side by side, base frame")
QD_PREVIEW = _a("qd_preview", "n", "p", "rad", "joint preview: column i is theta_d(k+i)")
QD_NOW = _a("qd_now", "n", "1", "rad", "desired joint positions theta_d(k)")
DQD_NOW = _a("dqd_now", "n", "1", "rad/s", "desired joint velocities d(theta_d)/dt at k")
DDQD_NOW = _a("ddqd_now", "n", "1", "rad/s^2", "desired joint accelerations at k")
LIMITS = _a(
    "limits",
    "n",
    str(len(LIMIT_COLUMNS)),
    ", ".join(k.unit for k in LIMIT_KINDS for _ in k.columns),
    f"limits by column: {', '.join(LIMIT_COLUMNS)} (INFINITY: none)",
)


RULE = _a(
    "rule",
    "n",
    str(len(RULE_STATE)),
    ", ".join(unit for _, unit, _ in RULE_STATE),
    "the integral rule's state by column: " + ", ".join(name for name, _, _ in RULE_STATE) + " (zeros: first step)",
)
Z_CARRY = Carry("z", "z_next", "integral state z = sum(theta_d - theta) dt")
RULE_CARRY = Carry("rule", "rule_next", "the integral rule's state (" + ", ".join(n for n, _, _ in RULE_STATE) + ")")
QD_CARRY = Carry("qd_prev", "qd_next", "previous theta_d", init="qd0")
IDENT = _a(
    "ident",
    "ni",
    "1",
    "1",
    "the identification's state by part: " + ", ".join(name for name, *_ in IDENT_STATE) + " (zeros: first step)",
)
IDENT_CARRY = Carry("ident", "ident_next", "the identification's state (" + ", ".join(n for n, *_ in IDENT_STATE) + ")")
#: The solver's warm start, explicit: the stateless constrained laws take ``warm`` and return
#: ``warm_next``, so that the stateful step (which carries it) is the stateless law plus its struct.
WARM = _a(
    "warm",
    "nc",
    "1",
    "1",
    "the solver's warm start by plan row (see above): +1 / -1 upper / lower bound active at the last step, "
    "else 0 (zeros: none)",
)
WARM_CARRY = Carry("warm", "warm_next", "the solver's warm start: the rows active at the last step")


def _tau(tol):
    return _a("tau", "n", "1", "N*m", "joint torques", tol)


def _z_next(tol):
    return _a("z_next", "n", "1", "rad*s", "integral state after this step", tol)


def _casadi(*args, **kwargs) -> Law:
    """A CasADi law whose math is :mod:`mpci_codegen.control.functions`' builder of its name."""
    return Law(*args, math=f"{_FUNCTIONS}:build_{args[0]}", **kwargs)


def _qp_outputs(tol, plan_tol):
    # float: the position rows' bounds are differences of angles up to pi (float's 2.4e-7 rad),
    # divided by A's Δt²/2 = 3e-4 s²: a plan of tens of rad/s² moves by 1e-2 (docs/constrained.md),
    # 5e-3 of max(1, |W|) where |W| is 2 rad/s² or more (the plan is compared relative to it)
    # float z_next: the rule's z + gain (predicted - q) differences angles up to pi (float's 7.5e-7
    # rad) times the gain 2/(kappa dt^2), 33.5 s with the paper's gains where beta = 1: 2.5e-5 rad*s
    return (
        _tau(tol),
        _z_next((1e-12, 3e-5)),
        Arg(
            "rule_next",
            "n",
            str(len(RULE_STATE)),
            RULE.unit,
            "the integral rule's state after this step (as rule)",
            (plan_tol, 5e-3),
            relative=True,
        ),
        # the estimate and its P after six rank-one updates: float's 6e-8 per operation over ~300 of
        # them on entries up to 4 (P's start), relative to the largest
        Arg(
            "ident_next",
            "ni",
            "1",
            "1",
            "the identification's state after this step (as ident)",
            (1e-9, 1e-3),
            relative=True,
        ),
        Arg(
            "w_plan",
            "n",
            "m",
            "rad/s^2",
            "the plan W: column l is w(k+l-1), l = 1..m",
            (plan_tol, 5e-3),
            relative=True,
        ),
        Arg("warm_next", "nc", "1", "1", "the rows active at this step (as warm), the next call's warm", path=True),
        Arg("iterations", "1", "1", "1", "iterations of the QP solver", ctype="int", at_most="max_iter"),
    )


#: Every law code generation can emit, in the order it emits them: the CasADi laws, then the
#: constrained laws (``docs/constrained.md``).
LAWS: dict[str, Law] = {
    law.name: law
    for law in (
        _casadi(
            "rnea",
            "inverse dynamics tau = M(q) ddq + h(q, dq) (recursive Newton-Euler)",
            (Q, DQ, DDQ),
            (_tau((1e-9, 1e-4)),),
        ),
        _casadi(
            "fk",
            "homogeneous pose T of the end-effector frame in the base frame",
            (Q,),
            (_a("T", "4", "4", _POSE, "end-effector pose in the base frame", (1e-12, 1e-6)),),
        ),
        _casadi(
            "dynamics",
            "mass matrix M(q) (RNEA's Jacobian in ddq) and bias torques h(q, dq) = RNEA(q, dq, 0)",
            (Q, DQ),
            (
                _a("M", "n", "n", "kg*m^2", "joint-space mass matrix", (1e-9, 1e-4)),
                _a("h", "n", "1", "N*m", "Coriolis, centrifugal and gravity torques", (1e-9, 1e-4)),
            ),
        ),
        _casadi(
            "gravity",
            "what a robot that compensates gravity adds itself: g(q) = RNEA(q, 0, 0) and the joints' friction "
            '(the torque [output] gravity = "excluded" leaves out of every law\'s command)',
            (Q, DQ),
            (_tau((1e-9, 1e-4)),),
        ),
        _casadi(
            "nik_preview",
            "MPC-I_NIK's joint preview, Algorithm 2 (68)-(69), from the measured pose",
            (Q, T_PREVIEW),
            (_a("qd_preview", "n", "p", "rad", "joint preview: column i is theta_d(k+i)", (1e-10, 1e-5)),),
            samples="task",
            sincos="compact",
        ),
        _casadi(
            "joint_mpc",
            "joint-space MPC, eqs (29), (33), (36)",
            (Q, DQ, QD_PREVIEW),
            (_tau((1e-9, 1e-3)),),
            stateful=True,
            predicts=True,
        ),
        _casadi(
            "joint_mpci",
            "joint-space MPC-I, Algorithm 1: z_next = z + (qd_now - q) dt, then (53), (62), (61)",
            (Q, DQ, QD_NOW, QD_PREVIEW, Z),
            (_tau((1e-9, 1e-3)), _z_next((1e-12, 1e-7))),
            carries=(Z_CARRY,),
            stateful=True,
            predicts=True,
        ),
        _casadi(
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
            predicts=True,
            samples="task",
            sincos="compact",
        ),
        _casadi(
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
            predicts=True,
            warns=(("unreachable", "WARN_UNREACHABLE"),),
            samples="task",
            sincos="libm",
        ),
        _casadi(
            "ident_terms",
            "the identification's terms: the regressor Y of a change pi of the last body's inertial "
            "parameters (a payload: tau += Y pi), RNEA and M(q)",
            (Q, DQ, DDQ),
            (
                _a(
                    "Y", "n", "10", _PI, "columns m, mc_x, mc_y, mc_z, I_xx, I_xy, I_yy, I_xz, I_yz, I_zz", (1e-9, 1e-4)
                ),
                _tau((1e-9, 1e-4)),
                _a("M", "n", "n", "kg*m^2", "joint-space mass matrix", (1e-9, 1e-4)),
            ),
        ),
        Law(
            "ct_pd",
            "computed-torque PD: tau = M(q) (ddqd + Kp e + Kd de) + h(q, dq), Kp, Kd MPC's own sigma0, sigma1",
            (Q, DQ, QD_NOW, DQD_NOW, DDQD_NOW),
            (_tau((1e-9, 1e-3)),),
            stateful=True,
            math=f"{_BASELINES}:build_ct_pd",
        ),
        Law(
            "ct_pid",
            "computed-torque PID: ct_pd plus Ki z, z_next = z + e dt, Ki MPC-I's kappa (anti-windup: the step's)",
            (Q, DQ, QD_NOW, DQD_NOW, DDQD_NOW, Z),
            (_tau((1e-9, 1e-3)), _z_next((1e-12, 1e-7))),
            carries=(Z_CARRY,),
            stateful=True,
            math=f"{_BASELINES}:build_ct_pid",
        ),
        Law(
            "joint_impedance",
            "joint impedance: tau = K e + D de + h(q, dq), K and D of [baselines] (libfranka's example's form)",
            (Q, DQ, QD_NOW, DQD_NOW),
            (_tau((1e-9, 1e-3)),),
            stateful=True,
            math=f"{_BASELINES}:build_joint_impedance",
        ),
        Law(
            "joint_mpci_qp",
            "constrained joint-space MPC-I: the plan W under position, velocity, acceleration and torque limits",
            (Q, DQ, QD_NOW, QD_PREVIEW, Z, RULE, IDENT, WARM, LIMITS),
            _qp_outputs((1e-9, 5e-3), 1e-9),
            carries=(Z_CARRY, RULE_CARRY, IDENT_CARRY, WARM_CARRY),
            stateful=True,
            kind="constrained",
            predicts=True,
            needs=("rnea", "dynamics", "ident_terms"),
        ),
        Law(
            "task_nik_qp",
            "constrained task-space MPC-I_NIK: Algorithm 2's joint preview, then joint_mpci_qp's plan",
            (Q, DQ, T_PREVIEW, QD_PREV_NIK, Z, RULE, IDENT, WARM, LIMITS),
            # the plan, like the torque, 10x the joint law's: it is K_W times the NIK preview's
            # error, and the gains rule's stiff K_W (up to 7,400 1/s^2) turns 3e-13 rad into 1e-9
            _qp_outputs((1e-8, 5e-3), 1e-8)[:2]
            + (_a("qd_next", "n", "1", "rad", "this step's theta_d(k+1), the next step's qd_prev", (1e-10, 1e-5)),)
            + _qp_outputs((1e-8, 5e-3), 1e-8)[2:],
            carries=(Z_CARRY, QD_CARRY, RULE_CARRY, IDENT_CARRY, WARM_CARRY),
            stateful=True,
            samples="task",
            kind="constrained",
            needs=("rnea", "dynamics", "ident_terms", "nik_preview"),
        ),
    )
}


def law(name: str) -> Law:
    """The registry entry of ``name`` (a ``KeyError`` lists the known laws)."""
    try:
        return LAWS[name]
    except KeyError:
        raise KeyError(f"unknown law {name!r}: the laws are {', '.join(LAWS)}") from None


#: The desired inputs, which with ``[controller] delay = d`` are those of the time the torque acts.
_DESIRED = ("qd_now", "qd_preview", "T_now", "T_preview", "qd_prev")


def flight_arg(delay: int) -> Arg:
    """A predicting law's input ``w_flight`` at ``[controller] delay = delay``: ``n × delay`` (one period: a vector)."""
    return Arg("w_flight", "n", str(delay), "rad/s^2", "the commands in flight: column j is w(k-d+j), oldest first")


def at_delay(entry: Law, delay: int) -> Law:
    """``entry`` as emitted with ``[controller] delay = delay`` [periods]: itself if 0 or if it does not predict.

    A predicting law (``Law.predicts``) gains the input ``w_flight`` (``n × d``, the accelerations
    commanded at the last ``d`` steps, oldest first: the commands in flight), the output
    ``w_flight_next`` and their carry, and its desired inputs are those of step ``k + d``
    (``docs/simulate.md``).
    """
    if delay == 0 or not entry.predicts:
        return entry
    d = str(delay)
    late = f" -- with delay {delay}: at step k+{delay}, when this torque acts"
    flight = flight_arg(delay)
    # relative: w is the gains times the preview's error, and 1 kHz gains reach 1e5 1/s^2
    # float: the task laws inherit the NIK preview's float error (1e-5 rad) times gains of up to 1e4 1/s^2
    after = Arg("w_flight_next", "n", d, "rad/s^2", "w_flight after this step", (1e-9, 1e-3), relative=True)
    inputs = tuple(replace(a, doc=a.doc + late) if a.name in _DESIRED else a for a in entry.inputs)
    carry = Carry("w_flight", "w_flight_next", "the accelerations in flight, oldest first")
    k = len(inputs) - (inputs[-1].name == "limits")  # a constrained law's limits stay last
    inputs = inputs[:k] + (flight,) + inputs[k:]
    return replace(entry, inputs=inputs, outputs=entry.outputs + (after,), carries=entry.carries + (carry,))


def law_at(name: str, delay: int = 0) -> Law:
    """The registry entry of ``name`` as emitted with ``[controller] delay`` (:func:`at_delay`)."""
    return at_delay(law(name), delay)


def law_names(kind: str | None = None) -> tuple[str, ...]:
    """The registered laws' names in emission order; of one :data:`KINDS` only if given."""
    return tuple(name for name, lw in LAWS.items() if kind is None or lw.kind == kind)


def stateful_laws() -> tuple[str, ...]:
    """The laws that get a stateful controller (a struct with ``_init`` and ``_step``), in order."""
    return tuple(name for name, lw in LAWS.items() if lw.stateful)


def units() -> dict[str, str]:
    """The unit of every argument by name (one name has one unit in every law)."""
    return {a.name: a.unit for lw in LAWS.values() for a in lw.inputs + lw.outputs}


def resolve(target: Callable | str) -> Callable:
    """A law's ``math`` or ``reference``: the callable itself, or the one ``"module:name"`` names."""
    if callable(target):
        return target
    module, _, attr = target.partition(":")
    try:
        return getattr(import_module(module), attr)
    except (ImportError, AttributeError) as exc:
        raise RegistryError(f"cannot find {target!r} (give 'package.module:function'): {exc}") from exc


@contextmanager
def registered(*laws: Law) -> Iterator[None]:
    """Add ``laws`` to :data:`LAWS` for the duration of a ``with`` block (after the built-in ones).

    Every stage reads the registry when it runs, so a law added here is emitted, wrapped,
    loaded and verified like the built-in ones.

    Raises:
        RegistryError: a name already registered, or an argument whose name has another
            unit or shape in another law.

    """
    added = []
    try:
        for lw in laws:
            if lw.name in LAWS:
                raise RegistryError(f"a law named {lw.name!r} is already registered: choose another name")
            _check_arguments(lw)
            LAWS[lw.name] = lw
            added.append(lw.name)
        yield
    finally:
        for name in added:
            LAWS.pop(name, None)


def _check_arguments(new: Law) -> None:
    seen = {a.name: (a.unit, a.rows, a.cols) for lw in LAWS.values() for a in lw.inputs + lw.outputs}
    for a in new.inputs + new.outputs:
        if seen.get(a.name, (a.unit, a.rows, a.cols)) != (a.unit, a.rows, a.cols):
            unit, rows, cols = seen[a.name]
            raise RegistryError(
                f"law {new.name!r}: argument {a.name!r} is {a.unit} ({a.rows} x {a.cols}) but {unit} ({rows} x {cols}) "
                "in the registered laws: one name has one unit and shape"
            )
