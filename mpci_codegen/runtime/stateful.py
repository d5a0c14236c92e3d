"""The stateful C API (``<prefix>_ctrl.h``) from Python, behind the controllers' interface.

:class:`StatefulJointMPC`, :class:`StatefulJointMPCI`, :class:`StatefulTaskNIK` and
:class:`StatefulTaskIK` subclass the controllers of :mod:`mpci_codegen.runtime.controllers`
but keep their state in the C struct and call ``<prefix>_<law>_init`` / ``_step``, so the
closed loop exercises the API a firmware would embed. The struct is mirrored by a
``ctypes.Structure`` built from the field list the generator wrote into the folder's JSON
(the same list it rendered the C struct from), and its size is checked against
``<prefix>_<law>_ctrl_size()``. Status codes and their meanings come from
:mod:`mpci_codegen.status`.
"""

from __future__ import annotations

import ctypes

import numpy as np

from ..errors import CodegenError, InputError
from ..laws import LAWS
from ..limits import Safety
from ..status import CODES, meaning
from .controllers import JointMPC, JointMPCI, TaskIK, TaskNIK, _Limited
from .inputs import as_input
from .library import GeneratedLibrary, real_types, to_c
from .protocol import StepReport
from .safety import check_poses, warn_outside

__all__ = [
    "STATUS",
    "StatefulJointMPC",
    "StatefulJointMPCI",
    "StatefulTaskNIK",
    "StatefulTaskIK",
    "StatefulController",
    "stateful_controller",
]

#: The status codes of ``<prefix>_ctrl.h`` by name (:data:`mpci_codegen.status.STATUS`).
STATUS = CODES


def ctypes_fields(fields: list[dict], c_real) -> list[tuple]:
    """``_fields_`` of a ``ctypes.Structure`` from the JSON field list of a C struct (``emit``'s ``Field``)."""
    types = {
        "real": c_real,
        "int": ctypes.c_int,
        "ulong": ctypes.c_ulong,
        "uchar": ctypes.c_ubyte,
        "casadi_int": ctypes.c_longlong,
    }
    return [(f["name"], types[f["ctype"]] * f["count"] if f["count"] else types[f["ctype"]]) for f in fields]


class _CState:
    """One C controller struct and its init/step functions."""

    def __init__(self, lib: GeneratedLibrary, law: str):
        self.lib, self.law = lib, law
        self.outside: list[int] = []  # the joints warned of at the last step (init clears it)
        c_real, self.dtype = real_types(lib.precision)
        layout = lib.metadata["stateful"].get(law)
        if layout is None:
            raise CodegenError(f"{lib.folder} has no stateful controller for {law!r}: add it to output.laws")
        fields = ctypes_fields(layout["fields"], c_real)
        struct = type(f"{law}_ctrl", (ctypes.Structure,), {"_fields_": fields})
        sym = f"{lib.prefix}_{law}"
        size_fn = getattr(lib._lib, f"{sym}_ctrl_size")
        size_fn.restype = ctypes.c_size_t
        if size_fn() != ctypes.sizeof(struct):  # pragma: no cover - a layout the generator did not write
            raise CodegenError(f"{sym}_ctrl is {size_fn()} bytes in C but {ctypes.sizeof(struct)} in the binding")
        self.struct = struct()
        self.ptr = ctypes.POINTER(c_real)
        self._init = getattr(lib._lib, f"{sym}_init")
        self._step = getattr(lib._lib, f"{sym}_step")
        self._init.restype = self._step.restype = ctypes.c_int
        self.user_inputs = [(a, a.array_shape(lib.n, lib.p)) for a in LAWS[law].user_inputs]
        self.init_args = layout["init_args"]

    def init(self, *initial) -> int:
        """``<prefix>_<law>_init``; ``initial``: a value (or ``None``: NULL) per optional init argument."""
        self.outside = []  # the joints warned of at the last step
        args = [ctypes.byref(self.struct)]
        for name, value in zip(self.init_args, initial or [None] * len(self.init_args), strict=True):
            arr = None if value is None else to_c(as_input(name, value, (self.lib.n,)), self.dtype)
            args.append(None if arr is None else arr.ctypes.data_as(self.ptr))
        return self._init(*args)

    def step_raw(self, *arrays) -> tuple[int, np.ndarray]:
        """Call ``_step`` with arrays as given (no checks): ``(status, tau)``."""
        tau = np.zeros(self.lib.n, dtype=self.dtype)
        keep = [to_c(np.asarray(a, dtype=float), self.dtype) for a in arrays]
        status = self._step(
            ctypes.byref(self.struct), *[a.ctypes.data_as(self.ptr) for a in keep], tau.ctypes.data_as(self.ptr)
        )
        return status, tau.astype(float)

    def step(self, *values) -> tuple[int, np.ndarray]:
        """Check shapes, finiteness and poses in Python, then step; warn on joint limits."""
        arrays = []
        for (arg, shape), value in zip(self.user_inputs, values, strict=True):
            arrays.append(as_input(arg.name, value, shape))
            if arg.pose:
                check_poses(arg.name, arrays[-1], self.lib.safety.pose_tolerance)
        status, tau = self.step_raw(*arrays)
        if status < 0:
            raise InputError(f"{self.lib.prefix}_{self.law}_step returned status {status}: {meaning(status)}")
        joints = self.bits("outside") if status & STATUS["WARN_JOINT_LIMIT"] else []
        what = "the URDF limits: the torque is computed as usual"
        self.outside = warn_outside(joints, self.outside, arrays[0], what, stacklevel=3)
        return status, tau

    def bits(self, name: str) -> list[int]:
        """The joints (0-based) set in the struct's bit mask ``saturated`` or ``outside``."""
        mask = int(getattr(self.struct, name))
        return [j for j in range(self.lib.n) if mask >> j & 1]

    def set_torque_limit(self, tau_max) -> None:
        """``<prefix>_<law>_set_torque_limit``: limits [N·m], each > 0 (``inf``: none)."""
        values = np.asarray(tau_max, dtype=float).reshape(-1)
        if values.shape != (self.lib.n,):
            raise InputError(f"tau_max must have shape ({self.lib.n},), got {np.shape(tau_max)}")
        big = np.finfo(self.dtype).max
        if np.any(np.isfinite(values) & (values > big)):
            raise InputError(f"torque limits above {big:.3g} do not fit the C's {self.lib.precision}: use inf for none")
        arr = to_c(values, self.dtype)
        fn = getattr(self.lib._lib, f"{self.lib.prefix}_{self.law}_set_torque_limit")
        fn.restype = ctypes.c_int
        status = fn(ctypes.byref(self.struct), arr.ctypes.data_as(self.ptr))
        if status != 0:
            raise InputError(f"every torque limit must be a number > 0 [N·m] (inf for none), got {tau_max!r}")

    def field(self, name: str) -> np.ndarray:
        return np.array(getattr(self.struct, name)[:], dtype=float)


def _flags(ctrl, result, qd=None) -> np.ndarray:
    """Copy the struct's safety flags to the controller, record its report (``qd``: θd(k) used); return tau."""
    ctrl.saturated = ctrl.c.bits("saturated")
    ctrl.outside = ctrl.c.bits("outside")
    status, tau = result
    law = LAWS[ctrl.law]
    unreachable = int(ctrl.c.struct.unreachable) if ("unreachable", "WARN_UNREACHABLE") in law.warns else 0
    carried = next((c.name for c in law.carries if c.init), None)  # the θd the struct carries, with its has_ flag
    held = carried is not None and bool(getattr(ctrl.c.struct, f"has_{carried}"))
    ctrl.report = StepReport(
        np.asarray(tau, dtype=float).copy(),
        int(status),
        tuple(ctrl.saturated),
        tuple(ctrl.outside),
        z=_z(ctrl),
        qd=None if qd is None else np.array(qd, dtype=float),
        qd_next=ctrl.c.field(carried) if held and status >= 0 else None,
        unreachable=unreachable,
    )
    return tau


def _z(ctrl) -> np.ndarray | None:
    """The integral state in the struct [rad·s], or ``None`` for a law that carries none (MPC)."""
    return ctrl.c.field("z") if any(c.name == "z" for c in LAWS[ctrl.law].carries) else None


def _cleared(ctrl) -> None:
    """After ``_init``: no flags, and a report of a zero torque."""
    ctrl.saturated, ctrl.outside = [], []
    ctrl.report = StepReport(np.zeros(ctrl.n), z=_z(ctrl))


def _apply_safety(ctrl) -> None:
    """Write the controller's :class:`~mpci_codegen.limits.Safety` into the C struct (after init).

    Only the torque limits and anti-windup are run-time fields of the struct; the joint
    limits and the pose tolerance are compiled into the C, so a ``Safety`` that differs from
    the library's there is refused rather than silently half-applied.
    """
    own, built = ctrl.safety, ctrl.c.lib.safety
    for name in ("q_min", "q_max"):
        if not np.array_equal(getattr(own, name), getattr(built, name)):
            raise InputError(
                f"the stateful C controller has its joint limits compiled in ({name} = {getattr(built, name)}): "
                "change [safety] joint_limits and regenerate, or use the Python controller"
            )
    if own.pose_tolerance != built.pose_tolerance:
        raise InputError(
            f"the stateful C controller has its pose tolerance compiled in ({built.pose_tolerance:g}): "
            "change [safety] pose_tolerance and regenerate, or use the Python controller"
        )
    ctrl.c.set_torque_limit(own.tau_max)
    ctrl.c.struct.anti_windup = int(own.anti_windup)


class StatefulJointMPC(JointMPC):
    """Joint-space MPC through ``<prefix>_joint_mpc_step``."""

    def __init__(self, lib: GeneratedLibrary, safety: Safety | None = None):
        self.c = _CState(lib, "joint_mpc")
        super().__init__(lib, safety)
        self.reset()

    def reset(self) -> None:
        """Re-initialise the C struct; forget the safety flags."""
        self.c.init()
        _apply_safety(self)
        _cleared(self)

    def step(self, q, dq, qd_preview) -> np.ndarray:
        """Torque [N·m], see :meth:`JointMPC.step`."""
        return _flags(self, self.c.step(q, dq, qd_preview))


class StatefulJointMPCI(JointMPCI):
    """Joint-space MPC-I through ``<prefix>_joint_mpci_step``; ``z`` lives in the C struct."""

    def __init__(self, lib: GeneratedLibrary, safety: Safety | None = None):
        self.c = _CState(lib, "joint_mpci")
        super().__init__(lib, safety)
        self.reset()

    @property
    def z(self):
        """The integral state in the C struct [rad·s]."""
        return self.c.field("z")

    @z.setter
    def z(self, value):  # the base class initialises z; the struct is the state
        pass

    def reset(self, z=None) -> None:
        """Re-initialise the C struct (z = 0)."""
        if z is not None:
            raise NotImplementedError("the C controller starts with z = 0")
        self.c.init()
        _apply_safety(self)
        _cleared(self)

    def step(self, q, dq, qd_now, qd_preview) -> np.ndarray:
        """Torque [N·m], see :meth:`JointMPCI.step`."""
        return _flags(self, self.c.step(q, dq, qd_now, qd_preview), qd_now)


class _StatefulTask:
    @property
    def z(self):
        """The integral state in the C struct [rad·s]."""
        return self.c.field("z")

    @z.setter
    def z(self, value):
        pass

    @property
    def qd_prev(self):
        """The previous θd in the C struct [rad], or None before the first step."""
        return self.c.field("qd_prev") if self.c.struct.has_qd_prev else None

    @qd_prev.setter
    def qd_prev(self, value):
        pass

    def reset(self, qd0=None, z=None) -> None:
        """Re-initialise the C struct: z = 0, θd from ``qd0`` or the first measured q."""
        if z is not None:
            raise NotImplementedError("the C controller starts with z = 0")
        self.c.init(qd0)
        _apply_safety(self)
        _cleared(self)


class StatefulTaskNIK(_StatefulTask, TaskNIK):
    """MPC-I_NIK through ``<prefix>_task_nik_step``."""

    def __init__(self, lib: GeneratedLibrary, safety: Safety | None = None):
        self.c = _CState(lib, "task_nik")
        TaskNIK.__init__(self, lib, safety)

    def step(self, q, dq, T_preview) -> np.ndarray:
        """Torque [N·m], see :meth:`TaskNIK.step`."""
        qd_now = self.qd_prev if self.qd_prev is not None else np.asarray(q, dtype=float)
        return _flags(self, self.c.step(q, dq, T_preview), qd_now)


class StatefulTaskIK(_StatefulTask, TaskIK):
    """MPC-I_IK through ``<prefix>_task_ik_step``; a status of 1 is an unreachable pose."""

    def __init__(self, lib: GeneratedLibrary, on_unreachable: str = "warn", safety: Safety | None = None):
        self.c = _CState(lib, "task_ik")
        TaskIK.__init__(self, lib, on_unreachable, safety)

    def step(self, q, dq, T_now, T_preview) -> np.ndarray:
        """Torque [N·m], see :meth:`TaskIK.step`."""
        result = self.c.step(q, dq, T_now, T_preview)
        tau = _flags(self, result, self.qd_prev)  # θd(k) of eq (65): this step's
        self.unreachable = int(self.c.struct.unreachable)
        self._tell(np.shape(T_preview)[1] // 4 + 1)
        return tau


class StatefulController(_Limited):
    """Any stateful law of the registry through its C API, with the inputs its entry names.

    ``step(*inputs)`` takes the law's user inputs in order (``LAWS[law].user_inputs``) and
    returns the torque [N·m]; ``reset(*initial)`` takes one value (or ``None``) per optional
    argument of ``_init``. The law-specific classes above add the names and state
    properties of their Python counterparts; this one serves a law that has none yet.
    """

    def __init__(self, lib: GeneratedLibrary, law: str, safety: Safety | None = None):
        self.c = _CState(lib, law)
        self.law = law
        self._setup(lib, safety)
        self.reset()

    def reset(self, *initial) -> None:
        """Re-initialise the C struct; forget the safety flags."""
        self.c.init(*initial)
        _apply_safety(self)
        _cleared(self)

    def step(self, *inputs) -> np.ndarray:
        """Torque [N·m] for the law's user inputs."""
        return _flags(self, self.c.step(*inputs))


_CLASSES = {
    "joint_mpc": StatefulJointMPC,
    "joint_mpci": StatefulJointMPCI,
    "task_nik": StatefulTaskNIK,
    "task_ik": StatefulTaskIK,
}


def stateful_controller(lib: GeneratedLibrary, law: str, safety: Safety | None = None):
    """The stateful C controller of ``law`` for a generated library (``safety``: its limits)."""
    if law in _CLASSES:
        return _CLASSES[law](lib, safety=safety)
    return StatefulController(lib, law, safety)
