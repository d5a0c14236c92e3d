"""The emitted sine and cosine (templates/sincos*.c.in) against libm, and where they are used."""

import ctypes
import math
import re
import subprocess

import numpy as np
import pytest
from helpers import GENERATED, cc

from mpci_codegen.emit import trig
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
void arctan2(const double* y, const double* x, double* out, int n) {
  for (int i = 0; i < n; ++i) out[i] = mpci_atan2(y[i], x[i]);
}
"""


@pytest.fixture(scope="module")
def helpers(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("trig")
    src = tmp / "trig.c"
    src.write_text(HARNESS % trig.helpers())
    so = tmp / "trig.so"
    subprocess.run(
        [
            *cc("-std=c99", "-Wall", "-Wextra", "-Wpedantic", "-Werror", "-O2", "-shared", "-fPIC"),
            str(src),
            "-o",
            str(so),
            "-lm",
        ],
        check=True,
    )
    lib = ctypes.CDLL(str(so))
    ptr = ctypes.POINTER(ctypes.c_double)

    def call(name, x, y=None):
        if y is not None:  # atan2(x, y)
            x, y = np.ascontiguousarray(x, dtype=float), np.ascontiguousarray(y, dtype=float)
            out = np.empty_like(x)
            lib.arctan2(x.ctypes.data_as(ptr), y.ctypes.data_as(ptr), out.ctypes.data_as(ptr), len(x))
            return out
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


def test_atan2_within_2ulp_of_libm_on_its_fast_path_and_libm_elsewhere(helpers):
    rng = np.random.default_rng(8)
    x = 10.0 ** rng.uniform(-8, 8, 200000)
    y = x * rng.uniform(-0.4375, 0.4375, x.size)  # the fast path: x > 0, |y| <= 7/16 x
    y[:1000] = x[:1000] * 1e-9  # tiny angles (consecutive poses)
    got, want = helpers("arctan2", y, x), np.arctan2(y, x)
    assert np.max(np.abs(got - want) / np.spacing(np.abs(want))) <= 2.0
    special = np.array(
        [
            [0.0, 1.0],
            [-0.0, 1.0],
            [1.0, 0.0],
            [1.0, -1.0],
            [-1.0, -1.0],
            [0.5, 1.0],
            [1e-300, 1e300],
            [np.inf, np.inf],
            [1.0, np.inf],
            [np.inf, 1.0],
            [np.nan, 1.0],
            [1.0, np.nan],
            [0.0, 0.0],
        ]
    )
    got = helpers("arctan2", special[:, 0], special[:, 1])
    want = np.arctan2(special[:, 0], special[:, 1])
    assert np.array_equal(got, want, equal_nan=True), (got, want)


def _source(*names: str) -> str:
    """A CasADi-like C file: one kernel per name, each with a sin and a cos, and its wrapper."""
    text = "#include <math.h>\n\n"
    for k, name in enumerate(names):
        text += (
            f"static int casadi_f{k}(const casadi_real** arg, casadi_real** res, casadi_int* iw, casadi_real* w, int mem) {{\n"
            "  casadi_real a0, a1;\n  a1=sin(a0);\n  a1=cos(a1);\n  a1=atan2(a0,a1);\n  return acos(a1) > 0;\n}\n\n"
            f"CASADI_SYMBOL_EXPORT int {name}(const casadi_real** arg, casadi_real** res, casadi_int* iw, casadi_real* w, int mem){{\n"
            f"  return casadi_f{k}(arg, res, iw, w, mem);\n}}\n\n"
        )
    return text


def test_each_law_gets_its_form():
    out = trig.use_own_trig(
        _source("p_rnea", "p_task_nik", "p_task_ik"), {"p_task_nik": "compact", "p_task_ik": "libm"}
    )
    kernels = out.split("static int casadi_f")[1:]
    assert "a1=mpci_sin(a0);" in kernels[0] and "a1=mpci_cos(a1);" in kernels[0]
    assert "a1=mpci_sin_compact(a0);" in kernels[1] and "a1=mpci_cos_compact(a1);" in kernels[1]
    assert "a1=sin(a0);" in kernels[2] and "a1=cos(a1);" in kernels[2] and "a1=atan2(a0,a1);" in kernels[2]
    assert "a1=mpci_atan2(a0,a1);" in kernels[0] and "a1=mpci_atan2(a0,a1);" in kernels[1]
    assert "acos(a1)" in kernels[0]  # other math calls stay
    assert "mpci_sincos_shared" in out


def test_only_the_helpers_in_use_are_emitted():
    out = trig.use_own_trig(_source("p_rnea"), {})
    assert "mpci_sincos(" in out and "mpci_sincos_shared" not in out  # no unused static function
    only_atan2 = _source("p_fk").replace("  a1=sin(a0);\n  a1=cos(a1);\n", "")
    out = trig.use_own_trig(only_atan2, {})
    assert "mpci_atan2(" in out and "mpci_sincos" not in out


def test_without_sites_nothing_changes_and_bad_forms_are_refused():
    src = _source("p_task_ik")
    assert trig.use_own_trig(src, {"p_task_ik": "libm"}) == src
    with pytest.raises(CodegenError, match=r"#include <math\.h>"):
        trig.use_own_trig(src.replace("#include <math.h>\n", ""), {})
    with pytest.raises(
        CodegenError, match=r"unknown sine and cosine form.*'fast'.*expected 'inline', 'compact' or 'libm'"
    ):
        trig.use_own_trig(src, {"p_task_ik": "fast"})


def test_committed_c_calls_no_libm_sine_or_cosine_in_the_laws():
    double = (GENERATED / "ur5" / "mpci_ur5.c").read_text()
    kernels = dict(
        re.findall(r"(?m)^CASADI_SYMBOL_EXPORT int mpci_ur5_(\w+)\(const.*\n  return (casadi_f\d+)\(", double)
    )
    bodies = {k: b.split("\n}\n", 1)[0] for k, b in re.findall(r"(?ms)^static int (casadi_f\d+)\((.*?)^}$", double)}
    for law, kernel in kernels.items():
        form = trig.forms().get(law, "inline")
        libm = re.search(r"(?<![\w.])(sin|cos|atan2)\(", bodies[kernel])
        assert bool(libm) == (form == "libm"), law
        assert (f"mpci_sin{'_compact' if form == 'compact' else ''}(" in bodies[kernel]) == (form != "libm"), law
    single = (GENERATED / "ur5_f32" / "mpci_ur5.c").read_text()
    assert "sinf(" in single and "mpci_sin" not in single
