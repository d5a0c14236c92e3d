"""The constrained laws (``<prefix>_qp.h``) from Python: the stateless functions and the controllers.

:class:`ConstrainedLaw` calls ``<prefix>_joint_mpci_qp`` or ``<prefix>_task_nik_qp`` with
checked inputs and returns a :class:`QPResult`; :class:`ConstrainedController` drives the
stateful API (``_init``, ``_set_limits``, ``_step``) of the same law, keeping its state in the
C struct, mirrored by ctypes from the field list of the folder's JSON (``constrained``
section)::

    lib = GeneratedLibrary("generated/ur5")
    ctrl = ConstrainedController(lib, "joint_mpci_qp")
    ctrl.set_limits(limits)                      # n × 7: q_min, q_max, v_max, a_max, tau_max, j_max, tau_rate_max
    tau = ctrl.step(q, dq, qd_now, qd_preview)   # every Δt; ctrl.active, ctrl.limited, ...

Limits are validated in Python first (:func:`~mpci_codegen.limits.check_limits`), so a bad
one raises :class:`~mpci_codegen.errors.InputError` naming the entry; the C refuses the same
ones with ``MPCI_ERR_BAD_LIMIT``.
"""

from __future__ import annotations

import ctypes
from dataclasses import dataclass

import numpy as np

from ..errors import CodegenError, InputError
from ..laws import RULE_STATE, law_at, law_names
from ..limit_kinds import COLUMNS as LIMIT_COLUMNS
from ..limit_kinds import active_names
from ..limits import PlanLimits, check_limits
from ..status import CODES, meaning
from .inputs import as_input
from .library import GeneratedLibrary, real_types, to_c
from .protocol import StepReport, user_inputs
from .safety import check_poses, warn_outside
from .stateful import ctypes_fields

__all__ = ["QPResult", "ConstrainedLaw", "ConstrainedController", "kinds"]


def kinds(bits: int) -> frozenset:
    """The kinds of limit (``"position"``, …) set in an ``active`` bit mask."""
    return frozenset(active_names(bits))


@dataclass(frozen=True)
class QPResult:
    """One call of a constrained law.

    Attributes:
        tau: joint torques [N·m], within ``tau_max``.
        z_next: the integral after the step [rad·s].
        w_plan: the plan ``W``, ``n × m`` (column ``l`` = step ``l``) [rad/s²].
        iterations: QP iterations.
        status: ``MPCI_OK`` or warning bits (:mod:`mpci_codegen.status`).
        qd_next: ``task_nik_qp``'s θd(k+1) [rad] (``None`` for ``joint_mpci_qp``).
        rule_next: the integral rule's state after the step, ``n × 7``
            (:data:`~mpci_codegen.laws.RULE_STATE`'s columns): the next call's ``rule``.
        warm_next: the solver's active rows at the step (``nc``; +1 / −1 upper / lower,
            0 not): the next call's ``warm``.
        ident_next: the identification's state after the step
            (:data:`~mpci_codegen.laws.IDENT_STATE`): the next call's ``ident``.
        w_flight_next: with ``[controller] delay`` > 0, the commands in flight after the step
            (``n × delay``, this step's ``w_1 + κz⁺`` last) [rad/s²]: the next call's ``w_flight``.

    """

    tau: np.ndarray
    z_next: np.ndarray
    w_plan: np.ndarray
    iterations: int
    status: int
    qd_next: np.ndarray | None = None
    rule_next: np.ndarray | None = None
    warm_next: np.ndarray | None = None
    ident_next: np.ndarray | None = None
    w_flight_next: np.ndarray | None = None


def _section(lib: GeneratedLibrary, law: str) -> dict:
    """The law's signature and struct from the folder's metadata (``laws`` and ``stateful``)."""
    sig = lib.metadata["laws"].get(law)
    if sig is None:
        raise CodegenError(f"{lib.folder} has no constrained law {law!r}: add it to output.laws and run codegen")
    return {**sig, **lib.metadata["stateful"][law]}


def _error(symbol: str, status: int) -> InputError:
    return InputError(f"{symbol} returned status {status}: {meaning(status)}")


#: The rule state's column of the plan's first acceleration ``w_1`` (:data:`~mpci_codegen.laws.RULE_STATE`).
_W_LAST = [name for name, _, _ in RULE_STATE].index("w_last")


class _Base:
    def _setup(self, lib: GeneratedLibrary, law: str) -> None:
        known = law_names("constrained")
        if law not in known:
            raise InputError(f"{law!r} is not a constrained law: they are {', '.join(known)}")
        self.lib, self.law, self.entry = lib, law, law_at(law, lib.delay)
        #: ``[controller] delay`` compensated [periods] (the closed loop gives the desired inputs of k + delay)
        self.delay = lib.delay if self.entry.predicts else 0
        self.meta = _section(lib, law)
        self.n, self.p = lib.n, lib.p
        self.m = int(lib.metadata["constrained"]["m"])
        c_real, self.dtype = real_types(lib.precision)
        self.ptr = ctypes.POINTER(c_real)
        self.symbol = self.meta["symbol"]
        #: The configuration's limits (:class:`~mpci_codegen.limits.PlanLimits`).
        self.default_limits = PlanLimits.of(np.array(lib.metadata["constrained"]["limits"], dtype=float), self.n)

    def _checked(self, arg, value) -> np.ndarray:
        arr = as_input(arg.name, value, arg.array_shape(self.n, self.p, self.m))
        if arg.pose:
            check_poses(arg.name, arr, self.lib.safety.pose_tolerance)
        return arr

    def _limits(self, limits) -> np.ndarray:
        arr = check_limits(limits, self.n)
        big = float(np.finfo(self.dtype).max)
        if np.any(np.isfinite(arr) & (np.abs(arr) > big)):
            raise InputError(f"limits above {big:.3g} do not fit the C's {self.lib.precision}: use inf for none")
        return arr


class ConstrainedLaw(_Base):
    """The stateless ``<prefix>_<law>`` (``joint_mpci_qp`` or ``task_nik_qp``).

    ``law(*inputs)`` takes the registry's inputs in order (``limits`` last, ``n × 7``) and
    returns a :class:`QPResult`; a negative status raises :class:`InputError`.
    """

    def __init__(self, lib: GeneratedLibrary, law: str):
        self._setup(lib, law)
        fn = getattr(lib._lib, self.symbol)
        fn.restype = ctypes.c_int
        self._fn = fn

    def call_raw(self, *arrays) -> tuple[int, dict]:
        """Call the C with arrays as given (no checks): ``(status, outputs by name)``."""
        keep = [to_c(np.asarray(a, dtype=float), self.dtype) for a in arrays]
        outs, ptrs = {}, []
        count = ctypes.c_int(-1)
        for a in self.entry.outputs:
            if a.name == "iterations":
                ptrs.append(ctypes.byref(count))
                continue
            outs[a.name] = np.zeros(a.shape(self.n, self.p, self.m), order="F", dtype=self.dtype)
            ptrs.append(outs[a.name].ctypes.data_as(self.ptr))
        status = self._fn(*[k.ctypes.data_as(self.ptr) for k in keep], *ptrs)
        result = {k: (v[:, 0] if v.shape[1] == 1 else v).astype(float) for k, v in outs.items()}
        result["iterations"] = count.value
        return status, result

    def __call__(self, *inputs) -> QPResult:
        """The law for its inputs in the registry's order (see the class docstring)."""
        if len(inputs) != len(self.entry.inputs):
            names = ", ".join(self.entry.names_in)
            raise TypeError(f"{self.symbol} takes {len(self.entry.inputs)} inputs ({names}), got {len(inputs)}")
        arrays = [
            self._limits(v) if a.name == "limits" else self._checked(a, v)
            for a, v in zip(self.entry.inputs, inputs, strict=True)
        ]
        status, out = self.call_raw(*arrays)
        if status < 0:
            raise _error(self.symbol, status)
        return QPResult(
            out["tau"],
            out["z_next"],
            out["w_plan"],
            out["iterations"],
            status,
            out.get("qd_next"),
            out["rule_next"],
            out["warm_next"],
            out["ident_next"],
            out.get("w_flight_next"),
        )


class ConstrainedController(_Base):
    """The stateful C API of a constrained law (see the module docstring).

    After each :meth:`step`: ``status``, ``active`` (kinds of limit), ``limited`` (joints whose
    plan a position, velocity or acceleration limit shaped), ``relaxed`` (joints whose limits
    were relaxed), ``saturated`` (joints whose torque was clamped), ``iterations``; ``z`` is the
    integral [rad·s] and ``limits`` the limits in force.
    """

    def __init__(self, lib: GeneratedLibrary, law: str, limits=None):
        self._setup(lib, law)
        real = ctypes.c_float if self.dtype == np.float32 else ctypes.c_double
        fields = ctypes_fields([f for f in self.meta["fields"] if f["ctype"] != "opaque"], real)
        size_fn = getattr(lib._lib, f"{self.symbol}_ctrl_size")
        size_fn.restype = ctypes.c_size_t
        size = size_fn()
        head = type("head", (ctypes.Structure,), {"_fields_": fields})
        start = -(-ctypes.sizeof(head) // ctypes.sizeof(real)) * ctypes.sizeof(real)  # aligned as its reals
        # the opaque tail (the solver's work space), as reals of the struct's alignment
        fields += [
            (f["name"], real * ((size - start) // ctypes.sizeof(real)))
            for f in self.meta["fields"]
            if f["ctype"] == "opaque"
        ]
        self._struct_type = type(f"{law}_ctrl", (ctypes.Structure,), {"_fields_": fields})
        if size != ctypes.sizeof(self._struct_type):  # pragma: no cover - a layout the generator did not write
            raise CodegenError(f"{self.symbol}_ctrl is {size} bytes in C, {ctypes.sizeof(self._struct_type)} here")
        self.struct = self._struct_type()
        for name in ("init", "step", "set_limits"):
            getattr(lib._lib, f"{self.symbol}_{name}").restype = ctypes.c_int
        self.user_inputs = list(self.entry.user_inputs)
        self._initial_limits = None if limits is None else self._limits(limits)
        self.reset()

    def reset(self, qd0=None) -> None:
        """``_init``: ``z = 0``; the limits last set (or given to the constructor), else the configuration's."""
        args = [ctypes.byref(self.struct)]
        if self.meta["init_args"]:
            arr = None if qd0 is None else to_c(as_input("qd0", qd0, (self.n,)), self.dtype)
            self._qd0 = arr
            args.append(None if arr is None else arr.ctypes.data_as(self.ptr))
        getattr(self.lib._lib, f"{self.symbol}_init")(*args)
        if self._initial_limits is not None:
            self.set_limits(self._initial_limits)
        self.status = 0
        self._outside: list[int] = []  # the joints warned of at the last step
        self._record()

    def set_limits(self, limits) -> None:
        """``_set_limits``: an ``n × 7`` array (columns :data:`~mpci_codegen.limit_kinds.COLUMNS`; ``inf``: none).

        The limits stay in force across :meth:`reset` (the C's ``_init`` restores the
        configuration's, so ``reset`` sets them again).
        """
        checked = self._limits(limits)
        self._initial_limits = checked
        arr = to_c(np.asfortranarray(checked), self.dtype)
        status = getattr(self.lib._lib, f"{self.symbol}_set_limits")(
            ctypes.byref(self.struct), arr.ctypes.data_as(self.ptr)
        )
        if status != 0:  # pragma: no cover - check_limits refuses what the C refuses
            raise _error(f"{self.symbol}_set_limits", status)

    @property
    def limits(self) -> PlanLimits:
        """The limits in force (read back from the C struct, column-major ``n × 7``)."""
        return PlanLimits.of(np.array(self.struct.limits[:], dtype=float).reshape(len(LIMIT_COLUMNS), self.n).T)

    @property
    def z(self) -> np.ndarray:
        """The integral state [rad·s]."""
        return np.array(self.struct.z[:], dtype=float)

    @property
    def rule(self) -> np.ndarray:
        """The integral rule's state, ``n × 7``: the stateless law's ``rule`` (:data:`~.laws.RULE_STATE`)."""
        return np.array(self.struct.rule[:], dtype=float).reshape(-1, self.n).T

    @property
    def ident(self) -> np.ndarray:
        """The identification's state the struct carries: the stateless law's ``ident`` (:data:`~.laws.IDENT_STATE`)."""
        return np.array(self.struct.ident[:], dtype=float)

    @property
    def warm(self) -> np.ndarray:
        """The solver's warm start the struct carries (``nc``): the stateless law's ``warm``."""
        return np.array(self.struct.warm[:], dtype=float)

    def _bits(self, name: str) -> list[int]:
        mask = int(getattr(self.struct, name))
        return [j for j in range(self.n) if mask >> j & 1]

    @property
    def inputs(self) -> tuple[str, ...]:
        """The names of :meth:`step`'s inputs, in order (the law's user inputs)."""
        return user_inputs(self.law)

    def _record(self, tau=None, qd=None) -> None:
        self.active = kinds(int(self.struct.active))
        self.limited = self._bits("limited")
        self.relaxed = self._bits("relaxed")
        self.saturated = self._bits("saturated")
        self.iterations = int(self.struct.iterations)
        self.report = StepReport(
            np.zeros(self.n) if tau is None else np.asarray(tau, dtype=float).copy(),
            int(self.status),
            tuple(self.saturated),
            tuple(self._bits("outside")),
            self.active,
            tuple(self.limited),
            bool(self.relaxed),
            self.iterations,
            z=self.z,
            qd=None if qd is None else np.array(qd, dtype=float),
            qd_next=self._held() if tau is not None else None,
            plan_acceleration=None if tau is None else self.rule[:, _W_LAST].copy(),
        )

    def _held(self) -> np.ndarray | None:
        """The θd the struct carries to the next step (a task law after its first step), else ``None``."""
        if self.meta["init_args"] and self.struct.has_qd_prev:
            return np.array(self.struct.qd_prev[:], dtype=float)
        return None

    def step_raw(self, *arrays) -> tuple[int, np.ndarray]:
        """``_step`` with arrays as given (no checks): ``(status, tau)``."""
        tau = np.zeros(self.n, dtype=self.dtype)
        keep = [to_c(np.asarray(a, dtype=float), self.dtype) for a in arrays]
        qd = self._qd_now(arrays)
        status = getattr(self.lib._lib, f"{self.symbol}_step")(
            ctypes.byref(self.struct), *[k.ctypes.data_as(self.ptr) for k in keep], tau.ctypes.data_as(self.ptr)
        )
        self.status = status
        self._record(tau.astype(float), qd)
        return status, tau.astype(float)

    def _qd_now(self, arrays) -> np.ndarray | None:
        """The θd(k) the integral uses at this step: ``qd_now``, or the carried θd (the first ``q``)."""
        names = [a.name for a in self.user_inputs]
        if "qd_now" in names:
            return np.asarray(arrays[names.index("qd_now")], dtype=float)
        if self.meta["init_args"]:
            held = self._held()
            return np.asarray(arrays[0], dtype=float) if held is None else held  # the first step: q
        return None

    def step(self, *inputs) -> np.ndarray:
        """Torque [N·m] for the law's user inputs (``q, dq, qd_now, qd_preview`` or ``q, dq, T_preview``)."""
        if len(inputs) != len(self.user_inputs):
            names = ", ".join(a.name for a in self.user_inputs)
            raise TypeError(f"{self.symbol}_step takes {len(self.user_inputs)} inputs ({names}), got {len(inputs)}")
        arrays = [self._checked(a, v) for a, v in zip(self.user_inputs, inputs, strict=True)]
        status, tau = self.step_raw(*arrays)
        if status < 0:
            raise _error(f"{self.symbol}_step", status)
        joints = self._bits("outside") if status & CODES["WARN_JOINT_LIMIT"] else []
        self._outside = warn_outside(
            joints, self._outside, arrays[0], "[q_min, q_max]: the plan starts there", stacklevel=2
        )
        return tau
