"""Stage 5 of the pipeline: run the generated C from Python through ctypes.

:func:`compile_shared` builds the generated ``.c`` into a shared library, cached by a
digest of the source, the compiler and its flags (so it is rebuilt exactly when the C
changes). :class:`GeneratedLibrary` loads it and exposes the laws with the same
signatures as :class:`mpci_codegen.reference.Reference`; every input is checked for
shape and finiteness, and every desired pose for rigidity, before it reaches C.
"""

from __future__ import annotations

import ctypes
import hashlib
import os
import shutil
import subprocess
import tempfile
from pathlib import Path

import numpy as np

from .config import LAW_NAMES
from .emit import load_metadata
from .errors import CodegenError, CompileError, InputError
from .inputs import as_input
from .safety import check_poses, safety_from_metadata

__all__ = ["compile_shared", "cache_dir", "GeneratedLibrary", "CFLAGS"]

#: Flags of the runtime's shared build (warnings are errors: the C must be clean).
CFLAGS = ("-std=c99", "-O2", "-fPIC", "-shared", "-Wall", "-Wextra", "-Werror")

_DP = ctypes.POINTER(ctypes.c_double)


def cache_dir() -> Path:
    """``$MPCI_CACHE_DIR``, else ``$XDG_CACHE_HOME/mpci-codegen``, else ``~/.cache/mpci-codegen``."""
    if os.environ.get("MPCI_CACHE_DIR"):
        return Path(os.environ["MPCI_CACHE_DIR"])
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "mpci-codegen"


def compile_shared(
    source: str | os.PathLike | list, cc: str | None = None, cache: str | os.PathLike | None = None
) -> Path:
    """Compile generated C into a cached shared library and return its path.

    Args:
        source: a generated ``.c`` file, or several (linked into one library).
        cc: the C compiler; default ``$CC`` or ``cc``.
        cache: cache folder; default :func:`cache_dir`.

    The cache key covers the sources, the headers beside them, the compiler and its flags.

    Raises:
        CompileError: the compiler is missing or fails (its stderr is in the message).
    """
    sources = [Path(x) for x in (source if isinstance(source, (list, tuple)) else [source])]
    parts = []
    try:
        for src in sources:
            parts.append(src.read_bytes())
        for header in sorted({h for src in sources for h in src.parent.glob("*.h")}):
            parts.append(header.read_bytes())
    except OSError as exc:
        raise CodegenError(
            f"cannot read the generated source {exc.filename}: {exc.strerror}; run 'make codegen'"
        ) from exc
    cc = cc or os.environ.get("CC") or "cc"
    if shutil.which(cc) is None:
        raise CompileError(f"C compiler {cc!r} not found: install one (gcc or clang) or set CC to its name")
    key = hashlib.sha256(b"\0".join([*parts, cc.encode(), " ".join(CFLAGS).encode()])).hexdigest()[:20]
    folder = Path(cache) if cache is not None else cache_dir()
    target = folder / f"{sources[0].stem}-{key}.so"
    if target.is_file():
        return target
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise CompileError(f"cannot create the build cache {folder}: {exc.strerror}; set MPCI_CACHE_DIR") from exc
    fd, tmp = tempfile.mkstemp(suffix=".so", dir=folder)
    os.close(fd)
    try:
        cmd = [cc, *CFLAGS, "-o", tmp, *map(str, sources), "-lm"]
        proc = subprocess.run(cmd, capture_output=True, text=True)
        if proc.returncode != 0:
            names = ", ".join(map(str, sources))
            raise CompileError(f"{cc} failed (exit {proc.returncode}) on {names}", proc.stderr.strip())
        os.replace(tmp, target)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)
    return target


def _real(precision: str):
    """``(ctypes type, NumPy dtype)`` of ``casadi_real`` for a build precision."""
    return (ctypes.c_float, np.float32) if precision == "float" else (ctypes.c_double, np.float64)


def _to_c(arr: np.ndarray, dtype) -> np.ndarray:
    return np.asfortranarray(arr, dtype=dtype) if arr.ndim == 2 else np.ascontiguousarray(arr, dtype=dtype)


class _CFunction:
    """One CasADi-convention C function with its preallocated argument arrays."""

    def __init__(self, lib: ctypes.CDLL, sig: dict, precision: str = "double", pose_tolerance: float | None = None):
        self.symbol = sig["symbol"]
        self.pose_tolerance = pose_tolerance
        self.inputs = [(x["name"], tuple(x["shape"])) for x in sig["inputs"]]
        self.outputs = [(x["name"], tuple(x["shape"])) for x in sig["outputs"]]
        c_real, self._dtype = _real(precision)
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
        for (name, _), expect, buf, value in zip(self.inputs, self._expect, self._in, args, strict=True):
            arr = as_input(name, value, expect)
            if name.startswith("T_") and self.pose_tolerance is not None:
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

    Its methods have the signatures of :class:`~mpci_codegen.reference.Reference`:
    ``rnea(q, dq, ddq) -> tau``, ``fk(q) -> T``, ``joint_mpc(q, dq, qd_preview) -> tau``,
    ``joint_mpci(q, dq, qd_now, qd_preview, z) -> (tau, z_next)``, ``task_nik(...)``,
    ``task_ik(...)``, with vectors of shape ``(n,)`` and ``qd_preview`` of shape ``(n, p)``.
    Inputs and outputs are float64 arrays; a float build (``precision = "float"``) rounds
    the inputs to float32. The stateful C API of the folder (``<prefix>_ctrl.c``) is
    compiled in too: see :func:`stateful_controller`.
    """

    def __init__(self, folder: str | os.PathLike, cc: str | None = None):
        self.folder = Path(folder)
        self.metadata = load_metadata(self.folder)
        self.prefix = prefix = self.metadata["config"]["output"]["prefix"]
        self.precision = self.metadata["config"]["output"].get("precision", "double")
        self.n = int(self.metadata["robot"]["n"])
        self.p = int(self.metadata["config"]["controller"]["p"])
        self.dt = float(self.metadata["config"]["controller"]["dt"])
        sources = [self.folder / f"{prefix}.c"]
        if (self.folder / f"{prefix}_ctrl.c").is_file():
            sources.append(self.folder / f"{prefix}_ctrl.c")
        self.library_path = compile_shared(sources, cc=cc)
        try:
            self._lib = ctypes.CDLL(str(self.library_path))
        except OSError as exc:  # pragma: no cover - a compiled library that will not load
            raise CompileError(f"cannot load {self.library_path}: {exc}") from exc
        c_real, _ = _real(self.precision)
        for probe, want in (
            ("casadi_int_size", ctypes.sizeof(ctypes.c_longlong)),
            ("casadi_real_size", ctypes.sizeof(c_real)),
        ):
            fn = getattr(self._lib, f"{prefix}_{probe}")
            fn.restype = ctypes.c_int
            if fn() != want:
                raise CompileError(f"{prefix}: {probe} is {fn()}, the runtime needs {want}")
        sigs = self.metadata["functions"]
        if "safety" not in self.metadata:
            raise CodegenError(
                f"{self.folder} was generated by an older mpci-codegen (no [safety] data): run 'make codegen'"
            )
        #: The torque, joint and pose limits of the configuration (:mod:`mpci_codegen.safety`);
        #: ``None`` for a folder without controller laws. A float build's limits are its floats.
        self.safety = None
        tol = None
        if self.metadata["safety"] is not None:
            self.safety = safety_from_metadata(self.metadata["safety"], self.precision)
            tol = self.safety.pose_tolerance
        self.functions = {
            law: _CFunction(self._lib, sigs[law], self.precision, tol) for law in LAW_NAMES if law in sigs
        }

    def __getattr__(self, law: str):
        functions = self.__dict__.get("functions", {})
        if law in functions:
            return functions[law]
        raise AttributeError(f"{type(self).__name__} has no function {law!r}; it has {', '.join(functions)}")
