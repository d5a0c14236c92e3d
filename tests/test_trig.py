"""The emitted sine and cosine (templates/sincos*.c.in) against libm, and where they are used."""

import ctypes
import math
import re
import subprocess

import numpy as np
import pytest
from conftest import GENERATED

from mpci_codegen import trig
from mpci_codegen.errors import CodegenError

HARNESS = r"""
#include <math.h>
#include <stdint.h>
#include <string.h>
%s
void both(const double* x, double* s, double* c, int n) {
  for (int i = 0; i < n; ++i) { s[i] = mpci_sin(x[i]); c[i] = mpci_cos(x[i]); }
}
void both_compact(const double* x, double* s, double* c, int n) {
  for (int i = 0; i < n; ++i) { s[i] = mpci_sin_compact(x[i]); c[i] = mpci_cos_compact(x[i]); }
}
"""


@pytest.fixture(scope="module")
def helpers(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("trig")
    src = tmp / "trig.c"
    src.write_text(HARNESS % trig.helpers(compact=True))
    so = tmp / "trig.so"
    subprocess.run(
        [
            "cc",
            "-std=c99",
            "-Wall",
            "-Wextra",
            "-Wpedantic",
            "-Werror",
            "-O2",
            "-shared",
            "-fPIC",
            str(src),
            "-o",
            str(so),
            "-lm",
        ],
        check=True,
    )
    lib = ctypes.CDLL(str(so))
    ptr = ctypes.POINTER(ctypes.c_double)

    def call(name, x):
        x = np.ascontiguousarray(x, dtype=float)
        s, c = np.empty_like(x), np.empty_like(x)
        getattr(lib, name)(x.ctypes.data_as(ptr), s.ctypes.data_as(ptr), c.ctypes.data_as(ptr), len(x))
        return s, c

    return call


def _angles():
    rng = np.random.default_rng(7)
    k = rng.integers(-60000, 60000, 20000)
    return np.concatenate(
        [
            rng.uniform(-np.pi, np.pi, 100000),  # joint angles
            rng.uniform(-1e-3, 1e-3, 50000),  # steps of the NIK chain
            rng.uniform(-1e5, 1e5, 50000),  # the whole reduced range
            k * (np.pi / 2) + rng.uniform(-1e-6, 1e-6, k.size),  # next to multiples of π/2
            np.nextafter(np.pi / 4, [0.0, 4.0]),  # either side of the kernel's edge
            [0.0, 1e-300, 5e-324, np.pi, -np.pi, 99999.99],
        ]
    )


@pytest.mark.parametrize("form", ["both", "both_compact"])
def test_within_1p2e16_of_libm(helpers, form):
    x = _angles()
    s, c = helpers(form, x)
    err_s, err_c = np.max(np.abs(s - np.sin(x))), np.max(np.abs(c - np.cos(x)))
    assert err_s <= 1.2e-16 and err_c <= 1.2e-16, (err_s, err_c)
    assert s[-6] == 0.0 and c[-6] == 1.0  # exact at 0


@pytest.mark.parametrize("form", ["both", "both_compact"])
def test_outside_the_reduced_range_is_libm(helpers, form):
    x = np.array([1e5, -1e5, 3.3e7, 1e300, -1e300])
    s, c = helpers(form, x)
    assert np.array_equal(s, [math.sin(v) for v in x]) and np.array_equal(c, [math.cos(v) for v in x])
    s, c = helpers(form, np.array([np.inf, -np.inf, np.nan]))
    assert np.isnan(s).all() and np.isnan(c).all()


def _source(sites: int) -> str:
    calls = "".join(f"  a{i}=sin(a0);\n" if i % 2 else f"  a{i}=cos(a0);\n" for i in range(sites))
    return (
        "#include <math.h>\n\n"
        "static int casadi_f0(const casadi_real** arg) {\n  casadi_real a0;\n" + calls + "  return 0;\n}\n\n"
        "int f(void) { return acos(1.0) > 0; }\n"
    )


def test_a_small_function_gets_the_inline_form():
    out = trig.use_own_trig(_source(trig.INLINE_SITES))
    assert out.count("mpci_sin(a0)") == trig.INLINE_SITES // 2 and "_compact(a0)" not in out
    assert "mpci_sincos_shared" not in out  # no unused static function: -Wunused-function
    assert "acos(1.0)" in out  # other math calls stay


def test_a_large_function_gets_the_compact_form():
    out = trig.use_own_trig(_source(trig.INLINE_SITES + 2))
    assert not re.search(r"(?<![\w.])(sin|cos)\(a0\)", out)
    assert out.count("mpci_cos_compact(a0)") == trig.INLINE_SITES // 2 + 1 and "mpci_sincos_shared" in out


def test_without_sites_nothing_changes_and_a_missing_include_is_refused():
    src = _source(0)
    assert trig.use_own_trig(src) == src
    with pytest.raises(CodegenError, match=r"#include <math\.h>"):
        trig.use_own_trig(_source(2).replace("#include <math.h>\n", ""))


def test_committed_c_calls_no_libm_sine_or_cosine_in_the_laws():
    double = (GENERATED / "ur5" / "mpci_ur5.c").read_text()
    laws = double.split("static int casadi_f0(", 1)[1]
    assert not re.search(r"(?<![\w.])(sin|cos)\(", laws)
    assert "mpci_sin(" in laws and "mpci_sin_compact(" in laws  # the joint laws inline, the task laws compact
    single = (GENERATED / "ur5_f32" / "mpci_ur5.c").read_text()
    assert "sinf(" in single and "mpci_sin" not in single
