"""The constrained laws' QP solver (templates/qp_solver.c.in) alone, against DAQP on random dense QPs.

The solver is rendered standalone, as qp_files renders it into ``<prefix>_qp.c``, inside a small C
file (:data:`HARNESS`) that supplies what the template asks of its includer: the sizes and
tolerances, a problem type and the four hooks. Its problem is dense, unlike the law's
structured rows: row ``r`` is ``C[r, :]`` over every variable, ``slack[r]`` names the variable
that relaxes it (-1: none), and ``J = L⁻ᵀ`` of a dense Hessian starts the cold solve. The harness
exposes the static solver through non-static wrappers, loaded with ctypes.

Each problem is ``min ½ xᵀHx + fᵀx`` subject to ``lo ≤ C x ≤ hi``, with 1 to 60 variables: random
rows around a feasible point, one-sided and equality rows among them, primal-degenerate
vertices (more rows active than variables, with a non-unique multiplier), duplicated and
scaled copies of rows, dependent rows (sums of others), problems made infeasible by a
contradicting row, warm starts (rows preferred, and a solve resumed from the factors of a
subproblem's optimum, as the plan resumes the coupled problem from the joints solved alone),
and problems with slacks (the exact penalty of the relaxed plan). DAQP solves the same QP
(``daqp.solve`` with the reference's primal tolerance, as :mod:`mpci_codegen.check.plan_reference`
calls it); the objectives agree within 1e-9 of ``max(1, |objective|)`` and the feasibility
verdicts are the same. Seeded.
"""

import ctypes
from string import Template

import daqp
import numpy as np
import pytest

from mpci_codegen.check.plan_reference import PRIMAL_TOL
from mpci_codegen.emit.c_text import render
from mpci_codegen.runtime.build import compile_shared

NX, NC = 64, 160  # the harness's largest problem
RHO = 5.0  # the slacks' linear weight here (the law's is control.plan.PENALTY)
TOL = 1e-9  # objectives within TOL max(1, |objective|)
_DAQP_INF = 1e30
_INFEASIBLE, _ITER_LIMIT = -1, -2

HARNESS = r"""
#include <math.h>
#include <stddef.h>
#include <string.h>

typedef double casadi_real;
#define Q_NX ${nx}
#define Q_NC ${nc}
#define Q_NNZ Q_NX
#define Q_EPS 1e-12
#define Q_TINY 1e-14
#define Q_RHO ${rho}

typedef struct {
  int nx, nc, ns;                                 /* ns: slack variables, the last ones */
  casadi_real lo[Q_NC], hi[Q_NC];
  unsigned char prefer[2 * Q_NC];
  casadi_real C[Q_NC * Q_NX];                     /* row r at C + r Q_NX */
  int slack[Q_NC];
  casadi_real L[Q_NX * Q_NX];                     /* L^-T, column-major, leading dimension Q_NX */
} t_qp_problem;

typedef struct {
  casadi_real J[Q_NX * Q_NX], R[Q_NX * Q_NX], u[Q_NX + 1];
  int act[Q_NX];
  int q, used;
} t_qp_work;

${solver}
static void t_qp_get(const t_qp_problem* pr, int r, t_qp_row* row) {
  int l;
  row->nnz = pr->nx;
  row->slack = pr->slack[r];
  for (l = 0; l < pr->nx; ++l) {
    row->idx[l] = l;
    row->val[l] = pr->C[r * Q_NX + l];
  }
}

static casadi_real t_qp_value(const t_qp_problem* pr, int r, const casadi_real* x, casadi_real* slack) {
  int l;
  casadi_real v = 0;
  for (l = 0; l < pr->nx; ++l) v += pr->C[r * Q_NX + l] * x[l];
  *slack = pr->slack[r] >= 0 ? x[pr->slack[r]] : 0;
  return v;
}

static int t_qp_nw(const t_qp_problem* pr) { return pr->nx - pr->ns; }

static void t_qp_cold(const t_qp_problem* pr, t_qp_work* w) {
  memcpy(w->J, pr->L, sizeof w->J);
  w->q = 0;
}

size_t t_problem_size(void) { return sizeof(t_qp_problem); }
size_t t_work_size(void) { return sizeof(t_qp_work); }

void t_load(t_qp_problem* pr, int nx, int nc, int ns, const double* C, const int* slack, const double* lo,
            const double* hi, const double* linvt, const unsigned char* prefer) {
  int r, l;
  memset(pr, 0, sizeof *pr);
  pr->nx = nx;
  pr->nc = nc;
  pr->ns = ns;
  for (r = 0; r < nc; ++r) {
    for (l = 0; l < nx; ++l) pr->C[r * Q_NX + l] = C[r * nx + l];
    pr->slack[r] = slack[r];
    pr->lo[r] = lo[r];
    pr->hi[r] = hi[r];
    pr->prefer[2 * r] = prefer[2 * r];
    pr->prefer[2 * r + 1] = prefer[2 * r + 1];
  }
  for (l = 0; l < nx; ++l)
    for (r = 0; r < nx; ++r) pr->L[r + l * Q_NX] = linvt[r * nx + l];
}

int t_solve(const t_qp_problem* pr, double* x, t_qp_work* w, int resume, int budget) {
  return t_qp_solve(pr, x, w, resume, budget);
}

void t_refresh(const t_qp_problem* pr, const double* x0, double* x, t_qp_work* w) { t_qp_refresh(pr, x0, x, w); }

int t_active(const t_qp_work* w, int* act, double* u, int* used) {
  int k;
  for (k = 0; k < w->q; ++k) {
    act[k] = w->act[k];
    u[k] = w->u[k];
  }
  *used = w->used;
  return w->q;
}
"""


class Solver:
    """The rendered solver through ctypes, on one problem (a dict of :func:`_problem`) at a time."""

    def __init__(self, path):
        self.lib = ctypes.CDLL(str(path))
        dp, ip = ctypes.POINTER(ctypes.c_double), ctypes.POINTER(ctypes.c_int)
        self.lib.t_problem_size.restype = self.lib.t_work_size.restype = ctypes.c_size_t
        self.lib.t_load.argtypes = [ctypes.c_void_p, *[ctypes.c_int] * 3, dp, ip, dp, dp, dp, ctypes.c_char_p]
        self.lib.t_solve.argtypes = [ctypes.c_void_p, dp, ctypes.c_void_p, ctypes.c_int, ctypes.c_int]
        self.lib.t_refresh.argtypes = [ctypes.c_void_p, dp, dp, ctypes.c_void_p]
        self.lib.t_active.argtypes = [ctypes.c_void_p, ip, dp, ip]
        self.problem = ctypes.create_string_buffer(self.lib.t_problem_size())
        self.work = ctypes.create_string_buffer(self.lib.t_work_size())

    def load(self, p, lo=None, hi=None, prefer=None) -> None:
        """Problem ``p`` into the harness, with other bounds or preferred rows (2 r + side) if given."""
        nc, nx = p["C"].shape
        arrays = [p["C"], p["lo"] if lo is None else lo, p["hi"] if hi is None else hi, p["Linvt"]]
        C, lo_, hi_, L = (_ptr(np.ascontiguousarray(a, float)) for a in arrays)
        slack = np.ascontiguousarray(p["slack"], np.int32)
        flags = np.zeros(2 * nc, np.uint8) if prefer is None else np.asarray(prefer, np.uint8)
        slack_ptr = slack.ctypes.data_as(ctypes.POINTER(ctypes.c_int))
        self.lib.t_load(self.problem, nx, nc, p["ns"], C, slack_ptr, lo_, hi_, L, flags.tobytes())

    def solve(self, x, resume=False, budget=100000):
        """From ``x`` (the unconstrained optimum; resumed: the last solve's): ``(status, x, active rows, iterations)``."""
        x = np.array(x, float)
        status = self.lib.t_solve(self.problem, _ptr(x), self.work, int(resume), budget)
        act, u, used = (ctypes.c_int * NX)(), (ctypes.c_double * NX)(), ctypes.c_int()
        q = self.lib.t_active(self.work, act, u, ctypes.byref(used))
        return status, x, list(act[:q]), used.value

    def refresh(self, x0, x):
        """qp_refresh: the last solve's optimum again from fresh factors of its active rows."""
        x = np.array(x, float)
        self.lib.t_refresh(self.problem, _ptr(np.ascontiguousarray(x0, float)), _ptr(x), self.work)
        return x


def _ptr(a: np.ndarray):
    return a.ctypes.data_as(ctypes.POINTER(ctypes.c_double))


@pytest.fixture(scope="module")
def solver(tmp_path_factory):
    src = tmp_path_factory.mktemp("qp_solver") / "qp_solver_test.c"
    text = render("qp_solver.c.in", prefix="t")
    src.write_text(Template(HARNESS).substitute(nx=NX, nc=NC, rho=repr(RHO), solver=text))
    return Solver(compile_shared(src))


# -- the problems -----------------------------------------------------------------------------


def _hessian(rng, nx):
    """A random positive definite H (eigenvalues about 0.5 to 4.5) and ``L⁻ᵀ`` of its Cholesky factor."""
    M = rng.normal(size=(nx, nx))
    H = M @ M.T / nx + 0.5 * np.eye(nx)
    return H, np.linalg.inv(np.linalg.cholesky(H)).T


def _bounds(rng, v):
    """Bounds around the row values ``v`` at a feasible point: two-sided, one-sided, equality rows."""
    lo, hi = v - rng.exponential(1.0, v.size), v + rng.exponential(1.0, v.size)
    kind = rng.random(v.size)
    lo[kind < 0.2] = -np.inf
    hi[(kind >= 0.2) & (kind < 0.4)] = np.inf
    eq = (kind >= 0.4) & (kind < 0.5)
    lo[eq] = hi[eq] = v[eq]
    return lo, hi


def _problem(rng, kind: str) -> dict:
    """One random problem of ``kind`` (see the module docstring), 1 to 60 variables."""
    nx = int(rng.integers(1, 61))
    H, Linvt = _hessian(rng, nx)
    xf = rng.normal(size=nx)  # a feasible point
    nc = int(rng.integers(1, min(2 * nx + 4, NC - 40) + 1))
    C = rng.normal(size=(nc, nx))
    v = C @ xf
    lo, hi = _bounds(rng, v)
    f = -H @ (xf + 3.0 * rng.normal(size=nx))  # the unconstrained optimum away from xf: rows bind
    if kind == "degenerate":  # every row tight at xf, the optimum: more rows active than variables
        C = rng.normal(size=(nx + int(rng.integers(1, nx + 2)), nx))
        lo, hi = C @ xf, np.full(len(C), np.inf)
        lam = rng.exponential(1.0, len(C)) * (rng.random(len(C)) < 0.7)
        f = C.T @ lam - H @ xf
    elif kind in ("duplicated", "dependent", "infeasible"):
        C, lo, hi = _extra_rows(rng, kind, C, lo, hi, xf)
    return {"H": H, "f": f, "C": C, "lo": lo, "hi": hi, "Linvt": Linvt, "slack": np.full(len(C), -1), "ns": 0}


def _extra_rows(rng, kind, C, lo, hi, xf):
    """Rows added to a random problem: copies (exact and scaled), sums of two rows, or a contradiction."""
    k = int(rng.integers(1, min(len(C), 20) + 1))
    pick = rng.integers(0, len(C), k)
    if kind == "duplicated":
        scale = np.where(rng.random(k) < 0.5, 1.0, rng.choice([-2.0, -0.5, 0.5, 3.0], k))[:, None]
        new = C[pick] * scale
        nlo = np.where(scale[:, 0] > 0, lo[pick], hi[pick]) * scale[:, 0]
        nhi = np.where(scale[:, 0] > 0, hi[pick], lo[pick]) * scale[:, 0]
    elif kind == "dependent":
        other = rng.integers(0, len(C), k)
        new = C[pick] + C[other]
        w = new @ xf
        nlo, nhi = w - rng.exponential(0.5, k), w + rng.exponential(0.5, k)
    else:  # a row c x >= b + 1 against c x <= b, or two rows and their sum against both
        c = C[pick[0]] if rng.random() < 0.5 else C[pick[0]] + C[pick[-1]]
        b = c @ xf
        new, nlo, nhi = np.array([c, -c]), np.array([b + 1.0, -b]), np.array([np.inf, np.inf])
    order = rng.permutation(len(C) + len(new))
    return np.vstack([C, new])[order], np.concatenate([lo, nlo])[order], np.concatenate([hi, nhi])[order]


def _with_slacks(rng, p: dict, share: float) -> dict:
    """The problem relaxed by 1 to 3 slacks (the last variables, weight 1, linear weight RHO): a
    ``share`` of the rows relaxed by one of them, the slacks' bounds ``s >= 0`` the last rows; ``H``, ``f``, ``C`` are of the
    whole problem for DAQP (a relaxed row as its two sides, ``C x + s >= lo`` and ``C x - s <= hi``)."""
    nc, nw = p["C"].shape
    ns = int(rng.integers(1, 4))
    nx = nw + ns
    slack = np.where(rng.random(nc) < share, nw + rng.integers(0, ns, nc), -1)
    C = np.vstack([np.hstack([p["C"], np.zeros((nc, ns))]), np.hstack([np.zeros((ns, nw)), np.eye(ns)])])
    Linvt = np.zeros((nx, nx))
    Linvt[:nw, :nw], Linvt[nw:, nw:] = p["Linvt"], np.eye(ns)
    H = np.zeros((nx, nx))
    H[:nw, :nw], H[nw:, nw:] = p["H"], np.eye(ns)
    lo, hi = np.concatenate([p["lo"], np.zeros(ns)]), np.concatenate([p["hi"], np.full(ns, np.inf)])
    rows, rlo, rhi = [C[nc:]], [lo[nc:]], [hi[nc:]]
    for r in range(nc):
        if slack[r] < 0:
            rows.append(C[r : r + 1]), rlo.append(lo[r : r + 1]), rhi.append(hi[r : r + 1])
            continue
        for sign, b, is_lo in ((1.0, lo[r], True), (-1.0, hi[r], False)):
            row = C[r].copy()
            row[slack[r]] = sign
            rows.append(row[None]), rlo.append([b if is_lo else -np.inf]), rhi.append([np.inf if is_lo else b])
    whole = {"H": H, "f": np.concatenate([p["f"], np.full(ns, RHO)]), "C": np.vstack(rows)}
    whole |= {"lo": np.concatenate(rlo), "hi": np.concatenate(rhi)}
    return {
        **p,
        "C": C,
        "lo": lo,
        "hi": hi,
        "Linvt": Linvt,
        "slack": np.concatenate([slack, np.full(ns, -1)]),
        "ns": ns,
        "H": H,
        "f": whole["f"],
        "whole": whole,
    }


def _x0(p: dict) -> np.ndarray:
    """The solver's start: the unconstrained optimum, the slacks 0."""
    nw = len(p["f"]) - p["ns"]
    x = np.zeros(len(p["f"]))
    x[:nw] = np.linalg.solve(p["H"][:nw, :nw], -p["f"][:nw])
    return x


def _objective(p: dict, x: np.ndarray) -> float:
    return float(0.5 * x @ p["H"] @ x + p["f"] @ x)


def _daqp(p: dict):
    """DAQP on the same problem (the whole one if relaxed): ``(exit flag, objective)``."""
    q = p.get("whole", p)
    lo, hi = np.clip(q["lo"], -_DAQP_INF, _DAQP_INF), np.clip(q["hi"], -_DAQP_INF, _DAQP_INF)
    x, _, flag, _ = daqp.solve(q["H"], q["f"], q["C"], hi, lo, primal_tol=PRIMAL_TOL)
    return flag, (_objective(q, np.asarray(x)) if flag == 1 else None)


def _holds(p: dict, x: np.ndarray, tol: float = 1e-9) -> bool:
    """Every row of ``p`` holds at ``x`` within ``tol`` (1 + |bound|)."""
    q = p.get("whole", p)
    v = q["C"] @ x
    with np.errstate(invalid="ignore"):
        low = np.isfinite(q["lo"]) & (v - q["lo"] < -tol * (1 + np.abs(q["lo"])))
        high = np.isfinite(q["hi"]) & (q["hi"] - v < -tol * (1 + np.abs(q["hi"])))
    return not (low.any() or high.any())


def _disagreement(p: dict, status: int, x: np.ndarray) -> str | None:
    """Why the solver's answer differs from DAQP's on ``p``, or None."""
    flag, want = _daqp(p)
    if flag not in (1, -1):
        return f"DAQP's exit flag {flag}"
    if (status >= 0) != (flag == 1):
        return f"the verdict: the solver's status {status}, DAQP's exit flag {flag}"
    if status < 0:
        return None
    if not _holds(p, x):
        return "the solver's x breaks a row"
    got = _objective(p, x)
    if abs(got - want) > TOL * max(1.0, abs(want)):
        return f"the objective {got!r}, DAQP's {want!r}"
    return None


#: Problems per kind (2,000 in all with the warm starts' below).
KINDS = {"random": 500, "degenerate": 250, "duplicated": 250, "dependent": 200, "infeasible": 200, "relaxed": 200}


@pytest.mark.parametrize("kind", KINDS)
def test_the_solver_agrees_with_daqp_on_random_problems(solver, kind):
    rng = np.random.default_rng([7, list(KINDS).index(kind)])
    bad, statuses, active = [], [], []
    for i in range(KINDS[kind]):
        if kind == "relaxed":  # half of them infeasible without their slacks, every row relaxed there
            p = _with_slacks(rng, _problem(rng, "infeasible" if i % 2 else "random"), 1.0 if i % 2 else 0.7)
        else:
            p = _problem(rng, kind)
        solver.load(p)
        status, x, act, _ = solver.solve(_x0(p))
        statuses.append(status)
        active.append(len(act))
        why = _disagreement(p, status, x)
        if why:
            bad.append((i, p["C"].shape, why))
    assert not bad, f"{len(bad)} of {KINDS[kind]} differ from DAQP, the first: {bad[:3]}"
    statuses = np.array(statuses)
    if kind == "infeasible":
        assert np.all(statuses == _INFEASIBLE)
    else:
        assert np.all(statuses >= 0)
        assert np.median(active) >= 1  # the rows bind: the problems exercise the active set
    if kind == "degenerate":  # more rows active than variables at the optimum, yet a unique x
        assert max(active) >= 2


def test_preferred_rows_change_the_path_not_the_optimum(solver):
    rng = np.random.default_rng(11)
    bad = []
    for i in range(200):
        p = _problem(rng, ("random", "degenerate", "duplicated")[i % 3])
        solver.load(p)
        _, x_cold, act, _ = solver.solve(_x0(p))
        prefer = np.zeros(2 * len(p["C"]), np.uint8)
        prefer[act] = 1
        prefer[rng.random(prefer.size) < 0.1] = 1  # and some rows that are not active at the optimum
        solver.load(p, prefer=prefer)
        status, x, _, _ = solver.solve(_x0(p))
        why = _disagreement(p, status, x)
        if why or abs(_objective(p, x) - _objective(p, x_cold)) > TOL * max(1.0, abs(_objective(p, x_cold))):
            bad.append((i, why))
    assert not bad, bad[:3]


def test_a_solve_resumed_from_a_subproblems_optimum_reaches_the_whole_problems(solver):
    """As the plan resumes the coupled problem from the joints solved alone: the factors, active
    rows and optimum of a problem with some rows' bounds lifted, then every bound."""
    rng = np.random.default_rng(13)
    bad, resumed = [], 0
    for i in range(200):
        p = _problem(rng, ("random", "duplicated", "dependent", "infeasible")[i % 4])
        lifted = rng.random(len(p["C"])) < 0.5
        solver.load(p, lo=np.where(lifted, -np.inf, p["lo"]), hi=np.where(lifted, np.inf, p["hi"]))
        status, x_sub, _, _ = solver.solve(_x0(p))
        assert status >= 0 or i % 4 == 3
        if status < 0:
            continue
        solver.load(p)
        status, x, _, _ = solver.solve(x_sub, resume=True)
        resumed += 1
        why = _disagreement(p, status, x)
        if why:
            bad.append((i, why))
    assert not bad, bad[:3]
    assert resumed >= 150


def test_refresh_gives_the_same_optimum_from_fresh_factors(solver):
    rng = np.random.default_rng(17)
    bad = []
    for i in range(200):
        p = _problem(rng, ("random", "degenerate", "duplicated", "dependent")[i % 4])
        solver.load(p)
        x0 = _x0(p)
        status, x, _, _ = solver.solve(x0)
        assert status >= 0
        fresh = solver.refresh(x0, x)
        want = _objective(p, x)
        if not _holds(p, fresh) or abs(_objective(p, fresh) - want) > TOL * max(1.0, abs(want)):
            bad.append(i)
    assert not bad, bad[:5]


def test_the_budget_bounds_the_iterations(solver):
    rng = np.random.default_rng(19)
    for _ in range(20):
        p = _problem(rng, "random")
        solver.load(p)
        status, _, _, used = solver.solve(_x0(p))
        if status >= 2:
            break
    assert status >= 2 and used == status
    limited, _, _, used_limited = solver.solve(_x0(p), budget=status - 1)
    assert limited == _ITER_LIMIT and used_limited == status - 1
    again, _, _, _ = solver.solve(_x0(p), budget=status)
    assert again == status
