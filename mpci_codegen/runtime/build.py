"""The host C compiler, and a generated folder's C compiled into a cached shared library.

Every host compile of the project (the runtime's shared library, the benchmarks' harnesses,
DAQP's anchor, the tests) runs :func:`compiler` with the project's flags followed by
:func:`flags`: ``$CC`` picks the compiler (``CC=clang make test`` uses clang everywhere) and
``$CFLAGS`` adds flags after the project's own. The firmware's cross compiler
(``arm-none-eabi-gcc`` through the generated Makefile) is not a host compile.

:func:`compile_shared` builds the generated ``.c`` files into a shared library, cached by
a digest of the sources, the headers beside them, the compiler and its flags (so it is
rebuilt exactly when the C changes).
"""

from __future__ import annotations

import hashlib
import os
import shlex
import shutil
import subprocess
import tempfile
from pathlib import Path

from ..errors import CodegenError, CompileError, regenerate_advice

__all__ = ["compile_shared", "cache_dir", "compiler", "flags", "CFLAGS"]

#: Flags of the runtime's shared build (warnings are errors: the C must be clean).
CFLAGS = ("-std=c99", "-O2", "-fPIC", "-shared", "-Wall", "-Wextra", "-Werror")


def compiler(cc: str | None = None) -> list[str]:
    """The host C compiler's command: ``cc``, else ``$CC``, else ``cc``, split shell-like (``ccache gcc``).

    Raises:
        CompileError: its program is not on ``PATH`` (the message names it).
    """
    text = cc or os.environ.get("CC") or "cc"
    try:
        cmd = shlex.split(text)
    except ValueError as exc:
        raise CompileError(f"C compiler {text!r} cannot be split into words ({exc}): fix CC's quotes") from exc
    if not cmd or shutil.which(cmd[0]) is None:
        raise CompileError(f"C compiler {text!r} not found: install one (gcc or clang) or set CC to its name")
    return cmd


def flags(*project: str) -> list[str]:
    """``project``'s flags followed by ``$CFLAGS`` split shell-like (so the caller's flags win)."""
    text = os.environ.get("CFLAGS", "")
    try:
        extra = shlex.split(text)
    except ValueError as exc:
        raise CompileError(f"CFLAGS {text!r} cannot be split into words ({exc}): fix its quotes") from exc
    return [*project, *extra]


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
        cc: the C compiler; default ``$CC`` or ``cc`` (:func:`compiler`).
        cache: cache folder; default :func:`cache_dir`.

    The flags are :data:`CFLAGS` then ``$CFLAGS`` (:func:`flags`). The cache key covers the
    sources, the headers beside them, the compiler and its flags.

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
            f"cannot read the generated source {exc.filename}: {exc.strerror}; {regenerate_advice(sources[0].parent)}"
        ) from exc
    cmd, opts = compiler(cc), flags(*CFLAGS)
    key = hashlib.sha256(b"\0".join([*parts, " ".join(cmd).encode(), " ".join(opts).encode()])).hexdigest()[:20]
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
        proc = subprocess.run([*cmd, *opts, "-o", tmp, *map(str, sources), "-lm"], capture_output=True, text=True)
        if proc.returncode != 0:
            names = ", ".join(map(str, sources))
            raise CompileError(f"{' '.join(cmd)} failed (exit {proc.returncode}) on {names}", proc.stderr.strip())
        os.replace(tmp, target)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)
    return target
