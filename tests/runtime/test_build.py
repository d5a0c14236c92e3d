"""The host compiler (runtime/build.py): every host compile runs ``$CC`` with ``$CFLAGS`` after the project's flags.

``CC`` is a wrapper script that logs its arguments and runs ``cc``; each path through which the
project compiles (the runtime's shared library, the benchmark's harness, the constrained bench's
compile, the tests' helper) must reach it, with ``CFLAGS`` passed through.
"""

import ctypes
import shutil
import subprocess

import pytest
from helpers import cc

from mpci_codegen.check import bench, qp_harness
from mpci_codegen.errors import CompileError
from mpci_codegen.runtime.build import CFLAGS, compile_shared, compiler, flags

#: A source that compiles only when the test's CFLAGS reached the compiler.
SOURCE = """#ifndef MPCI_WRAPPED
#error CFLAGS did not reach the compiler
#endif
#include "tiny.h"
int tiny_twice(const double** arg, double** res, long long* iw, double* w, int mem) {
  (void)iw; (void)w; (void)mem;
  res[0][0] = 2 * arg[0][0];
  return 0;
}
"""
HEADER = "int tiny_twice(const double** arg, double** res, long long* iw, double* w, int mem);\n"


@pytest.fixture
def wrapped(tmp_path, monkeypatch):
    """``CC`` = a logging wrapper around ``cc`` (called with one argument of its own), ``CFLAGS`` set: the log."""
    if shutil.which("cc") is None:
        pytest.skip("no C compiler")
    log = tmp_path / "cc.log"
    wrapper = tmp_path / "logcc"
    wrapper.write_text(f'#!/bin/sh\nprintf "%s\\n" "$*" >> "{log}"\nshift\nexec cc "$@"\n')
    wrapper.chmod(0o755)
    monkeypatch.setenv("CC", f"{wrapper} --own-arg")
    monkeypatch.setenv("CFLAGS", "-DMPCI_WRAPPED=1 -Wno-unused-parameter")
    (tmp_path / "tiny.c").write_text(SOURCE)
    (tmp_path / "tiny.h").write_text(HEADER)
    return log


def _calls(log) -> list[list[str]]:
    return [line.split() for line in log.read_text().splitlines()] if log.exists() else []


def test_compiler_and_flags_follow_the_environment(monkeypatch):
    monkeypatch.setenv("CC", "sh -c 'exit 0'")
    monkeypatch.setenv("CFLAGS", "-O0 '-DNAME=a b'")
    assert compiler() == ["sh", "-c", "exit 0"]
    assert flags("-std=c99", "-O2") == ["-std=c99", "-O2", "-O0", "-DNAME=a b"]  # the caller's last: they win
    assert compiler("sh") == ["sh"]  # an explicit compiler before $CC
    monkeypatch.delenv("CC")
    monkeypatch.delenv("CFLAGS")
    assert flags("-O3") == ["-O3"]
    if shutil.which("cc"):
        assert compiler() == ["cc"]


def test_a_missing_compiler_is_named(monkeypatch):
    monkeypatch.setenv("CC", "no-such-cc-4711 -x")
    with pytest.raises(CompileError, match="C compiler 'no-such-cc-4711 -x' not found"):
        compiler()
    monkeypatch.setenv("CC", "'unbalanced")
    with pytest.raises(CompileError, match="fix CC's quotes"):
        compiler()


def test_shared_library_uses_cc_and_cflags(wrapped, tmp_path):
    lib = compile_shared(tmp_path / "tiny.c", cache=tmp_path / "cache")
    (call,) = _calls(wrapped)
    assert call[0] == "--own-arg" and call[1 : 1 + len(CFLAGS)] == list(CFLAGS)
    assert call[1 + len(CFLAGS) : 3 + len(CFLAGS)] == ["-DMPCI_WRAPPED=1", "-Wno-unused-parameter"]
    fn = ctypes.CDLL(str(lib)).tiny_twice
    x, y = ctypes.c_double(1.5), ctypes.c_double(0)
    arg, res = (ctypes.POINTER(ctypes.c_double) * 1)(ctypes.pointer(x)), (ctypes.POINTER(ctypes.c_double) * 1)()
    res[0] = ctypes.pointer(y)
    fn(arg, res, None, None, 0)
    assert y.value == 3.0
    assert compile_shared(tmp_path / "tiny.c", cache=tmp_path / "cache") == lib and len(_calls(wrapped)) == 1


def test_shared_library_cache_keys_on_cflags(wrapped, tmp_path, monkeypatch):
    first = compile_shared(tmp_path / "tiny.c", cache=tmp_path / "cache")
    monkeypatch.setenv("CFLAGS", "-DMPCI_WRAPPED=2")
    assert compile_shared(tmp_path / "tiny.c", cache=tmp_path / "cache") != first and len(_calls(wrapped)) == 2


def test_bench_harness_uses_cc_and_cflags(wrapped, tmp_path):
    sig = {"inputs": [{"shape": [1, 1]}], "outputs": [{"shape": [1, 1]}]}
    exe = bench._harness(tmp_path, tmp_path / "tiny.h", "tiny_twice", sig, "twice", "-O1")
    (call,) = _calls(wrapped)
    assert call[:5] == ["--own-arg", "-std=c99", "-O1", "-DMPCI_WRAPPED=1", "-Wno-unused-parameter"]
    assert exe.is_file()
    assert bench.machine()["cc"] and len(_calls(wrapped)) == 2  # the compiler's version: the same command


def test_constrained_bench_compile_uses_cc_and_cflags(wrapped, tmp_path):
    qp_harness._cc("-O1", "-c", tmp_path / "tiny.c", "-o", tmp_path / "tiny.o")
    (call,) = _calls(wrapped)
    assert call[:3] == ["--own-arg", "-std=c99", "-O1"] and "-DMPCI_WRAPPED=1" in call
    assert (tmp_path / "tiny.o").is_file()


def test_the_tests_helper_uses_cc_and_cflags(wrapped, tmp_path):
    proc = subprocess.run([*cc("-std=c99"), "-c", str(tmp_path / "tiny.c"), "-o", str(tmp_path / "t.o")])
    assert proc.returncode == 0
    assert _calls(wrapped)[0][:3] == ["--own-arg", "-std=c99", "-DMPCI_WRAPPED=1"]
