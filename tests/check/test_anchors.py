"""The timing anchors (DAQP's C, warm and cold, and quadprog) solve the plan's QPs as daqp.solve does.

The QPs are the steps of a short closed loop of the constrained plan (the arm integrating the
plan's acceleration exactly, a 0.3 rad step on every joint, limits on speed, acceleration,
torque and one joint's position), so that consecutive QPs are alike and a warm start has
something to keep. Building DAQP's C fetches its sdist from PyPI (with pip) into the private
build cache: offline, the slow tests fail with the message that says what to do.
"""

import dataclasses
import sys

import daqp
import numpy as np
import pytest

from mpci_codegen.check import anchors
from mpci_codegen.check.anchors import time_daqp, time_quadprog
from mpci_codegen.check.plan_reference import ConstrainedReference
from mpci_codegen.errors import CompileError, InputError

N, STEPS = 6, 40


@pytest.fixture(scope="module")
def loop(ref):
    """The QPs of STEPS consecutive steps, and the kinds of limit active in them."""
    cref = ConstrainedReference(ref)
    dt, p = ref.cfg.controller.dt, ref.cfg.controller.p
    q, dq = np.array([0.2, -1.2, 1.5, -0.5, 1.2, 0.3]), np.zeros(N)
    preview = np.repeat((q + 0.3)[:, None], p, axis=1)
    lim = np.tile([-np.inf, np.inf, 0.6, 3.0, np.inf, np.inf, np.inf], (N, 1))
    lim[:, 4] = [150.0, 150.0, 150.0, 28.0, 28.0, 28.0]
    lim[0, 1] = q[0] + 0.2  # joint 1 stops short of the reference
    qps, active = [], set()
    for _ in range(STEPS):
        z = np.zeros(N)
        qps.append(cref.problem(q, dq, preview, z, lim))
        plan = cref.plan(q, dq, preview, z, lim)
        active |= plan.active
        q, dq = q + dt * dq + dt**2 / 2 * plan.w, dq + dt * plan.w
    return qps, active


def _daqp_python(qp):
    x, _, flag, _ = daqp.solve(qp.H, qp.f, qp.C, np.clip(qp.upper, -1e30, 1e30), np.clip(qp.lower, -1e30, 1e30))
    return x, flag


def _check(result, want, flags):
    solved = np.flatnonzero(flags == 1)
    for k in solved:
        scale = 1.0 + np.abs(want[k]).max()
        assert np.abs(result["x"][k] - want[k]).max() <= 1e-9 * scale, f"QP {k}"
    assert np.all(np.isfinite(result["ns"])) and np.all(result["ns"] > 0)
    assert np.all(np.isfinite(result["ns_min"])) and np.all(result["ns_min"] > 0)
    assert np.all(result["ns_min"] <= result["ns"])


@pytest.mark.slow
def test_daqp_c_and_quadprog_solve_the_loops_qps_as_daqp_solve(loop, cache):
    qps, active = loop
    assert {"position", "velocity", "acceleration"} <= active
    want = [_daqp_python(qp) for qp in qps]
    x_want, flags = np.array([w[0] for w in want]), np.array([w[1] for w in want])
    assert (flags == 1).sum() >= STEPS // 2  # mostly solvable, some infeasible (the position row)
    warm = time_daqp(qps, repeats=3, cache=cache)
    cold = time_daqp(qps, repeats=3, warm=False, cache=cache)
    quad = time_quadprog(qps, repeats=3)
    for result in (warm, cold, quad):
        assert np.array_equal(result["exitflag"], flags)
        _check(result, x_want, flags)
    # the warm start keeps the working set: fewer iterations than from scratch (deterministic)
    assert warm["iterations"].sum() < cold["iterations"].sum()
    assert np.all(warm["iterations"] >= 1) and np.all(cold["iterations"] >= 1)


@pytest.mark.slow
def test_the_library_is_cached_and_unequal_qps_are_refused(loop, cache):
    qps, _ = loop
    assert anchors.daqp_c_library(cache) == anchors.daqp_c_library(cache)
    assert (anchors.daqp_sources(cache) / "LICENSE").read_text().startswith("MIT License")
    other = dataclasses.replace(qps[1], C=qps[1].C[:-1], lower=qps[1].lower[:-1], upper=qps[1].upper[:-1])
    with pytest.raises(InputError, match="same rows"):
        time_daqp([qps[0], other], cache=cache)


def test_without_pypi_the_error_says_how_to_get_the_sources(tmp_path, monkeypatch):
    monkeypatch.setattr(anchors, "_PIP", (sys.executable, "-c", "import sys; sys.exit('no network')"))
    with pytest.raises(CompileError) as err:
        anchors.daqp_sources(tmp_path)
    text = str(err.value)
    assert "needs access to PyPI" in text and "pip download daqp==0.11.0 --no-binary daqp --no-deps" in text
    assert str(tmp_path / "daqp-0.11.0.tar.gz") in text


def test_a_tarball_that_is_not_the_pinned_one_is_refused(tmp_path):
    (tmp_path / "daqp-0.11.0.tar.gz").write_bytes(b"not it")
    with pytest.raises(CompileError, match="is not DAQP 0.11.0's sdist"):
        anchors.daqp_sources(tmp_path)
