"""The C QP solver (templates/qp.c.in) against DAQP on the constrained plan's problems."""

import ctypes
import subprocess

import daqp
import numpy as np
import pytest

from mpci_codegen.check.constrained import ConstrainedReference
from mpci_codegen.emit.qp import plan_sizes, qp_source

N, P, M = 6, 5, 5
NX, NC = plan_sizes(N, P, M)
STRICT = ["-std=c99", "-O2", "-Wall", "-Wextra", "-Wpedantic", "-Werror", "-fPIC", "-shared"]


class Work(ctypes.Structure):
    _fields_ = [
        ("J", ctypes.c_double * (NX * NX)),
        ("R", ctypes.c_double * (NX * NX)),
        ("u", ctypes.c_double * (NX + 1)),
        ("act", ctypes.c_int * NX),
        ("q", ctypes.c_int),
    ]


@pytest.fixture(scope="module")
def solver(tmp_path_factory):
    folder = tmp_path_factory.mktemp("qp")
    (folder / "qp.c").write_text(qp_source("mpci_ur5", NX, NC))
    for cc in ("cc", "clang"):
        subprocess.run([cc, *STRICT, "-o", str(folder / f"qp_{cc}.so"), str(folder / "qp.c"), "-lm"], check=True)
    lib = ctypes.CDLL(str(folder / "qp_cc.so"))
    lib.mpci_ur5_qp_solve.restype = ctypes.c_int
    return lib.mpci_ur5_qp_solve


def _solve(solver, qp, max_iter=200):
    ptr = ctypes.POINTER(ctypes.c_double)
    linv_t = np.ascontiguousarray(np.linalg.inv(np.linalg.cholesky(qp.H)).T)
    arrays = [np.ascontiguousarray(a, dtype=float) for a in (linv_t, qp.f, qp.C, qp.lower, qp.upper)]
    x, work = np.zeros(qp.H.shape[0]), Work()
    status = solver(
        qp.H.shape[0],
        qp.C.shape[0],
        *[a.ctypes.data_as(ptr) for a in arrays],
        x.ctypes.data_as(ptr),
        ctypes.byref(work),
        max_iter,
    )
    return status, x


def _case(rng, kind):
    q = rng.uniform(-1.5, 1.5, N)
    dq = rng.uniform(-0.5, 0.5, N) * (0.2 if kind != "infeasible" else 2.0)
    preview = q[:, None] + rng.uniform(-0.15, 0.15, (N, P))
    z = rng.uniform(-0.01, 0.01, N)
    lim = np.full((N, 5), np.inf)
    lim[:, 0] = -np.inf
    if kind in ("position", "all"):
        lim[:, 0], lim[:, 1] = q - 0.05, q + 0.02
    if kind in ("velocity", "all", "infeasible"):
        lim[:, 2] = 0.6 if kind != "infeasible" else 0.3
    if kind in ("acceleration", "all", "infeasible"):
        lim[:, 3] = 3.0 if kind != "infeasible" else 2.0
    if kind in ("torque", "all"):
        lim[:, 4] = [40.0, 40.0, 20.0, 5.0, 5.0, 5.0]
    return q, dq, preview, z, lim


@pytest.mark.parametrize("kind", ["none", "position", "velocity", "acceleration", "torque", "all"])
def test_equals_daqp_on_the_plans_problems(ref, solver, kind):
    cref = ConstrainedReference(ref)
    rng = np.random.default_rng(11)
    worst, active, solved = 0.0, 0, 0
    for _ in range(40):
        q, dq, preview, z, lim = _case(rng, kind)
        qp = cref.problem(q, dq, preview, z, lim)
        status, x = _solve(solver, qp)
        want, _, flag, _ = daqp.solve(qp.H, qp.f, qp.C, np.clip(qp.upper, -1e30, 1e30), np.clip(qp.lower, -1e30, 1e30))
        if flag == -1:  # infeasible (some "all" cases): the solver must say so too
            assert status == -1
            continue
        assert flag == 1 and status >= 0
        solved += 1
        worst = max(worst, np.abs(x - want).max() / (1.0 + np.abs(want).max()))
        cx = qp.C @ x
        scale = 1.0 + np.abs(cx)
        assert np.all(cx >= qp.lower - 1e-9 * scale) and np.all(cx <= qp.upper + 1e-9 * scale)
        active += status > 0
    assert solved >= 30 and worst <= 1e-9  # measured 2.5e-16 (none) to 5.4e-13 (all), relative
    assert (active > 0) == (kind != "none")


def test_reports_an_infeasible_problem_as_daqp_does(ref, solver):
    cref = ConstrainedReference(ref)
    rng = np.random.default_rng(12)
    seen = 0
    for _ in range(20):
        qp = cref.problem(*_case(rng, "infeasible"))
        _, _, flag, _ = daqp.solve(qp.H, qp.f, qp.C, np.clip(qp.upper, -1e30, 1e30), np.clip(qp.lower, -1e30, 1e30))
        status, _ = _solve(solver, qp)
        assert (status == -1) == (flag == -1)
        seen += flag == -1
    assert seen >= 10


def test_stops_at_its_iteration_limit(ref, solver):
    cref = ConstrainedReference(ref)
    qp = cref.problem(*_case(np.random.default_rng(13), "all"))
    status, _ = _solve(solver, qp)
    assert status > 1
    assert _solve(solver, qp, max_iter=1)[0] == -2


@pytest.mark.slow
def test_a_closed_loop_with_the_c_solver_is_the_closed_loop_with_daqp(ref, solver, ur5):
    from mpci_codegen.sim import constrained_study as cs
    from mpci_codegen.sim.plant import Plant

    def c_solver(qp):
        status, x = _solve(solver, qp)
        return x, status

    scenario, limits = cs.scenarios()["fast J"], cs._limits(ref)
    runs = {}
    for name, cref in (("daqp", ConstrainedReference(ref)), ("c", ConstrainedReference(ref, c_solver))):
        ctrl = cs.ConstrainedMPCI(cref, limits, "prediction")
        plant = Plant(ur5, cs.HEAVY)
        plant.reset(scenario.start)
        ctrl.reset()
        qs = []
        for k in range(120):  # 3 s: the motion and the limits
            q, dq = plant.measure()
            t = k * ref.cfg.dt
            plant.apply(ctrl.step(q, dq, scenario.at(t), scenario.preview(t, ref.cfg.dt, ref.p)), ref.cfg.dt)
            qs.append(plant.state()[0])
        runs[name] = np.array(qs)
    assert np.abs(runs["c"] - runs["daqp"]).max() <= 1e-12  # measured 1.3e-14 rad
