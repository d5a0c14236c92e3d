"""The runtime stage of the pipeline (:mod:`mpci_codegen.runtime`): run the generated C from Python through ctypes.

:class:`GeneratedLibrary` compiles a generated folder (:mod:`.build`), loads it, and
exposes the laws with the same signatures as :class:`mpci_codegen.check.reference.Reference`;
every input is checked for shape and finiteness, and every desired pose for rigidity,
before it reaches C. It reads what it needs from the folder's JSON (:mod:`.metadata`), so
it needs NumPy and a C compiler, not CasADi or Pinocchio.
"""

from __future__ import annotations

import ctypes
import os
from pathlib import Path

import numpy as np

from ..errors import CodegenError, CompileError, InputError
from ..laws import LAWS, law_at
from ..limits import safety_from_metadata
from .build import compile_shared
from .inputs import as_input
from .metadata import load_metadata
from .safety import check_poses

__all__ = ["GeneratedLibrary", "real_types", "to_c"]


def real_types(precision: str):
    """``(ctypes type, NumPy dtype)`` of ``casadi_real`` for a build precision."""
    return (ctypes.c_float, np.float32) if precision == "float" else (ctypes.c_double, np.float64)


def to_c(arr: np.ndarray, dtype) -> np.ndarray:
    """``arr`` in ``dtype`` and C's layout: column-major for a matrix."""
    return np.asfortranarray(arr, dtype=dtype) if arr.ndim == 2 else np.ascontiguousarray(arr, dtype=dtype)


class _CFunction:
    """One CasADi-convention C function with its preallocated argument arrays."""

    def __init__(
        self,
        lib: ctypes.CDLL,
        law: str,
        sig: dict,
        precision: str = "double",
        pose_tolerance: float | None = None,
        delay: int = 0,
    ):
        self.symbol = sig["symbol"]
        self.pose_tolerance = pose_tolerance
        self.inputs = [(x["name"], tuple(x["shape"])) for x in sig["inputs"]]
        self._pose = [law_at(law, delay).arg(name).pose for name, _ in self.inputs]
        self.outputs = [(x["name"], tuple(x["shape"])) for x in sig["outputs"]]
        c_real, self._dtype = real_types(precision)
        self._ptr = ptr = ctypes.POINTER(c_real)
        fn = getattr(lib, self.symbol)
        fn.argtypes = [ctypes.POINTER(ptr), ctypes.POINTER(ptr), ctypes.POINTER(ctypes.c_longlong), ptr, ctypes.c_int]
        fn.restype = ctypes.c_int
        self._fn = fn
        self._iw = (ctypes.c_longlong * max(1, sig["sz_iw"]))()
        self._w = (c_real * max(1, sig["sz_w"]))()
        # Buffers and pointer arrays made once: a call copies the checked inputs in.
        self._in = [np.zeros(shape, order="F", dtype=self._dtype) for _, shape in self.inputs]
        self._out = [np.zeros(shape, order="F", dtype=self._dtype) for _, shape in self.outputs]
        self._arg = (ptr * len(self._in))(*[a.ctypes.data_as(ptr) for a in self._in])
        self._res = (ptr * len(self._out))(*[o.ctypes.data_as(ptr) for o in self._out])
        self._expect = [(shape[0],) if shape[1] == 1 else shape for _, shape in self.inputs]

    def __call__(self, *args):
        if len(args) != len(self.inputs):
            names = ", ".join(n for n, _ in self.inputs)
            raise TypeError(f"{self.symbol} takes {len(self.inputs)} inputs ({names}), got {len(args)}")
        for (name, _), expect, pose, buf, value in zip(
            self.inputs, self._expect, self._pose, self._in, args, strict=True
        ):
            arr = as_input(name, value, expect)
            if pose and self.pose_tolerance is not None:
                check_poses(name, arr, self.pose_tolerance)
            buf.reshape(expect, order="F")[...] = arr
        status = self._fn(self._arg, self._res, self._iw, self._w, 0)
        if status != 0:  # pragma: no cover - CasADi SX functions always return 0
            raise CodegenError(f"{self.symbol} returned status {status}")
        outs = [np.array(o[:, 0], dtype=float) if o.shape[1] == 1 else np.array(o, dtype=float) for o in self._out]
        for (name, _), out in zip(self.outputs, outs, strict=True):
            if not np.isfinite(out).all():
                raise InputError(
                    f"{self.symbol} produced NaN or Inf in {name} from finite inputs: an input is too large "
                    "for the law (rad, rad/s and m of a real arm are fine)"
                )
        return outs[0] if len(outs) == 1 else tuple(outs)


class GeneratedLibrary:
    """The generated C of one folder (``generated/ur5``), compiled and loaded.

    Its methods have the signatures of :class:`~mpci_codegen.check.reference.Reference`:
    ``rnea(q, dq, ddq) -> tau``, ``fk(q) -> T``, ``joint_mpc(q, dq, qd_preview) -> tau``,
    ``joint_mpci(q, dq, qd_now, qd_preview, z) -> (tau, z_next)``, ``task_nik(...)``,
    ``task_ik(...)``, with vectors of shape ``(n,)`` and ``qd_preview`` of shape ``(n, p)``.
    Inputs and outputs are float64 arrays; a float build (``precision = "float"``) rounds
    the inputs to float32. The stateful C API of the folder (``<prefix>_ctrl.c``) is
    compiled in too: see :func:`~mpci_codegen.runtime.stateful.stateful_controller`.
    """

    def __init__(self, folder: str | os.PathLike, cc: str | None = None):
        self.folder = Path(folder)
        self.metadata = load_metadata(self.folder)
        self.prefix = prefix = self.metadata["config"]["output"]["prefix"]
        self.precision = self.metadata["config"]["output"].get("precision", "double")
        self.n = int(self.metadata["robot"]["n"])
        self.p = int(self.metadata["config"]["controller"]["p"])
        self.dt = float(self.metadata["config"]["controller"]["dt"])
        #: ``[output] gravity = "excluded"``: the laws' torque is a command the robot adds ``gravity`` to
        self.gravity_excluded = self.metadata["config"]["output"].get("gravity", "included") == "excluded"
        #: ``[controller] delay`` [periods]: the predicting laws take ``w_flight`` and return ``w_flight_next``
        self.delay = int(self.metadata["config"]["controller"].get("delay", 0))
        sources = [self.folder / f"{prefix}.c"]
        for extra in ("ctrl", "qp"):  # the stateful API, the constrained laws
            if (self.folder / f"{prefix}_{extra}.c").is_file():
                sources.append(self.folder / f"{prefix}_{extra}.c")
        self.library_path = compile_shared(sources, cc=cc)
        try:
            self._lib = ctypes.CDLL(str(self.library_path))
        except OSError as exc:  # pragma: no cover - a compiled library that will not load
            raise CompileError(f"cannot load {self.library_path}: {exc}") from exc
        c_real, _ = real_types(self.precision)
        for probe, want in (
            ("casadi_int_size", ctypes.sizeof(ctypes.c_longlong)),
            ("casadi_real_size", ctypes.sizeof(c_real)),
        ):
            fn = getattr(self._lib, f"{prefix}_{probe}")
            fn.restype = ctypes.c_int
            if fn() != want:
                raise CompileError(f"{prefix}: {probe} is {fn()}, the runtime needs {want}")
        if any(key not in self.metadata for key in ("safety", "stateful", "laws")):
            raise CodegenError(
                f"{self.folder} was generated by an older mpci-codegen (no safety, stateful or laws data): "
                "generate it again ('mpci-codegen codegen --config FILE')"
            )
        sigs = {law: sig for law, sig in self.metadata["laws"].items() if sig["kind"] == "casadi"}
        #: The torque, joint and pose limits of the configuration (:mod:`mpci_codegen.limits`);
        #: ``None`` for a folder without controller laws. A float build's limits are its floats.
        self.safety = None
        tol = None
        if self.metadata["safety"] is not None:
            self.safety = safety_from_metadata(self.metadata["safety"], self.precision)
            tol = self.safety.pose_tolerance
        #: The folder's CasADi functions by law name, in the registry's order.
        order = [law for law in LAWS if law in sigs] + [law for law in sigs if law not in LAWS]
        self.functions = {law: _CFunction(self._lib, law, sigs[law], self.precision, tol, self.delay) for law in order}

    def __getattr__(self, law: str):
        functions = self.__dict__.get("functions", {})
        if law in functions:
            return functions[law]
        raise AttributeError(f"{type(self).__name__} has no function {law!r}; it has {', '.join(functions)}")
