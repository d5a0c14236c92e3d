"""Stage 5 of the pipeline: run the generated C from Python through ctypes.

:func:`compile_shared` builds the generated ``.c`` into a shared library, cached by a
digest of the source, the compiler and its flags (so it is rebuilt exactly when the C
changes). :class:`GeneratedLibrary` loads it and exposes the laws with the same
signatures as :class:`mpci_codegen.reference.Reference`; every input is checked for
shape and finiteness before it reaches C.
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
from .errors import CodegenError, CompileError
from .inputs import as_input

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


def compile_shared(source: str | os.PathLike, cc: str | None = None, cache: str | os.PathLike | None = None) -> Path:
    """Compile ``source`` into a cached shared library and return its path.

    Args:
        source: a generated ``.c`` file.
        cc: the C compiler; default ``$CC`` or ``cc``.
        cache: cache folder; default :func:`cache_dir`.

    Raises:
        CompileError: the compiler is missing or fails (its stderr is in the message).

    """
    source = Path(source)
    try:
        code = source.read_bytes()
    except OSError as exc:
        raise CodegenError(f"cannot read the generated source {source}: {exc.strerror}; run 'make codegen'") from exc
    cc = cc or os.environ.get("CC") or "cc"
    if shutil.which(cc) is None:
        raise CompileError(f"C compiler {cc!r} not found: install one (gcc or clang) or set CC to its name")
    key = hashlib.sha256(b"\0".join([code, cc.encode(), " ".join(CFLAGS).encode()])).hexdigest()[:20]
    folder = Path(cache) if cache is not None else cache_dir()
    target = folder / f"{source.stem}-{key}.so"
    if target.is_file():
        return target
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise CompileError(f"cannot create the build cache {folder}: {exc.strerror}; set MPCI_CACHE_DIR") from exc
    fd, tmp = tempfile.mkstemp(suffix=".so", dir=folder)
    os.close(fd)
    try:
        proc = subprocess.run([cc, *CFLAGS, "-o", tmp, str(source), "-lm"], capture_output=True, text=True)
        if proc.returncode != 0:
            raise CompileError(f"{cc} failed (exit {proc.returncode}) on {source}", proc.stderr.strip())
        os.replace(tmp, target)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)
    return target


class _CFunction:
    """One CasADi-convention C function with its preallocated argument arrays."""

    def __init__(self, lib: ctypes.CDLL, sig: dict):
        self.symbol = sig["symbol"]
        self.inputs = [(x["name"], tuple(x["shape"])) for x in sig["inputs"]]
        self.outputs = [(x["name"], tuple(x["shape"])) for x in sig["outputs"]]
        fn = getattr(lib, self.symbol)
        fn.argtypes = [ctypes.POINTER(_DP), ctypes.POINTER(_DP), ctypes.POINTER(ctypes.c_longlong), _DP, ctypes.c_int]
        fn.restype = ctypes.c_int
        self._fn = fn
        self._iw = (ctypes.c_longlong * max(1, sig["sz_iw"]))()
        self._w = (ctypes.c_double * max(1, sig["sz_w"]))()

    def __call__(self, *args):
        if len(args) != len(self.inputs):
            names = ", ".join(n for n, _ in self.inputs)
            raise TypeError(f"{self.symbol} takes {len(self.inputs)} inputs ({names}), got {len(args)}")
        arrays = []
        for (name, shape), value in zip(self.inputs, args, strict=True):
            expect = (shape[0],) if shape[1] == 1 else shape
            arr = as_input(name, value, expect)
            arrays.append(np.asfortranarray(arr) if arr.ndim == 2 else arr)
        outs = [np.zeros(shape, order="F") for _, shape in self.outputs]
        arg = (_DP * len(arrays))(*[a.ctypes.data_as(_DP) for a in arrays])
        res = (_DP * len(outs))(*[o.ctypes.data_as(_DP) for o in outs])
        status = self._fn(arg, res, self._iw, self._w, 0)
        if status != 0:  # pragma: no cover - CasADi SX functions always return 0
            raise CodegenError(f"{self.symbol} returned status {status}")
        outs = [o[:, 0].copy() if o.shape[1] == 1 else np.ascontiguousarray(o) for o in outs]
        return outs[0] if len(outs) == 1 else tuple(outs)


class GeneratedLibrary:
    """The generated C of one folder (``generated/ur5``), compiled and loaded.

    Its methods have the signatures of :class:`~mpci_codegen.reference.Reference`:
    ``rnea(q, dq, ddq) -> tau``, ``fk(q) -> T``, ``joint_mpc(q, dq, qd_preview) -> tau``,
    ``joint_mpci(q, dq, qd_now, qd_preview, z) -> (tau, z_next)``, with vectors of
    shape ``(n,)`` and ``qd_preview`` of shape ``(n, p)``.
    """

    def __init__(self, folder: str | os.PathLike, cc: str | None = None):
        self.folder = Path(folder)
        self.metadata = load_metadata(self.folder)
        prefix = self.metadata["config"]["output"]["prefix"]
        self.n = int(self.metadata["robot"]["n"])
        self.p = int(self.metadata["config"]["controller"]["p"])
        self.dt = float(self.metadata["config"]["controller"]["dt"])
        self.library_path = compile_shared(self.folder / f"{prefix}.c", cc=cc)
        try:
            self._lib = ctypes.CDLL(str(self.library_path))
        except OSError as exc:  # pragma: no cover - a compiled library that will not load
            raise CompileError(f"cannot load {self.library_path}: {exc}") from exc
        for probe, want in (("casadi_int_size", ctypes.sizeof(ctypes.c_longlong)), ("casadi_real_size", 8)):
            fn = getattr(self._lib, f"{prefix}_{probe}")
            fn.restype = ctypes.c_int
            if fn() != want:
                raise CompileError(f"{prefix}: {probe} is {fn()}, the runtime needs {want}")
        sigs = self.metadata["functions"]
        self.functions = {law: _CFunction(self._lib, sigs[law]) for law in LAW_NAMES if law in sigs}

    def __getattr__(self, law: str):
        functions = self.__dict__.get("functions", {})
        if law in functions:
            return functions[law]
        raise AttributeError(f"{type(self).__name__} has no function {law!r}; it has {', '.join(functions)}")
