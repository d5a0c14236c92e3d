"""Timing anchors for the constrained laws: DAQP's C library (warm and cold) and quadprog.

The constrained benchmark times the generated QP solver per step of a closed loop; these
functions time two established solvers on the same sequence of
:class:`~mpci_codegen.check.plan_reference.QP` (consecutive steps of one closed loop):

* :func:`time_daqp`: DAQP's own C, timed in C (``clock_gettime(CLOCK_MONOTONIC)`` around each
  solve, so no Python call overhead is in the figure). Warm-started (default): one workspace
  for the whole sequence, as a controller would keep. The first QP sets it up
  (``setup_daqp_main`` and ``daqp_solve``, timed, allocations included); each later one
  passes what differs from the QP before to ``daqp_update_ldp`` (on the plan's QPs ``f``,
  the bounds and ``A``, whose torque rows move with the state: ``A = C`` changes every step
  and DAQP then recomputes all of ``M = A R⁻¹``; ``H`` is the same, so its factor is kept),
  keeping the constraint states of the previous solve, as ``daqp.Model.update`` does, so that
  DAQP refactors the previous working set and iterates from it (``daqp_solve``). Cold
  (``warm=False``): ``daqp_quadprog`` per QP (set-up, allocations, solve, free: what
  ``daqp.solve`` runs).
* :func:`time_quadprog`: ``quadprog.solve_qp`` called from Python, timed with
  :func:`time.perf_counter_ns`; its figure includes the Python call and quadprog's checks and
  copies of the arrays, so it is an upper bound on the time of its Fortran-derived C.

Each step's data is copied into fixed buffers before it is timed (untimed), as a controller
builds its problem in place. The whole sequence is run ``repeats`` times; a step's time is
the median over these passes (the minimum is returned besides). No test asserts a time.

Where DAQP's C comes from: the ``daqp`` wheel holds only the compiled Cython module, so
:func:`daqp_c_library` fetches the PyPI source distribution of the pinned version (the one
``constraints.txt`` installs) into the build cache on first use, with this interpreter's
``pip download`` (which also installs the sdist's build requirements in a temporary
environment to read its metadata), checks its SHA-256, and extracts ``csrc/`` and
``LICENSE``. DAQP is © 2022 Daniel Arnström, MIT licence (its ``LICENSE``, kept beside the
sources in the cache); nothing of it is committed here.

It is compiled as the benchmark compiles the generated C, ``cc -std=c99 -O3`` (``-O2`` on
request), without ``-march=native``, plus ``-fPIC -shared``. The wheel's build adds
``-fassociative-math -fno-signed-zeros -fno-trapping-math`` and ``-DPROFILING``; these are
left out, so solutions may differ from ``daqp.solve``'s by rounding.
"""

from __future__ import annotations

import ctypes
import functools
import hashlib
import os
import subprocess
import sys
import tarfile
import tempfile
import time
from pathlib import Path

import numpy as np
import quadprog

from ..errors import CompileError, InputError
from ..runtime.build import cache_dir, compiler
from ..runtime.build import flags as cflags
from .plan_reference import QP

__all__ = ["DAQP_VERSION", "daqp_sources", "daqp_c_library", "time_daqp", "time_quadprog", "quadprog_rows"]

#: The DAQP release whose C is timed: the version ``constraints.txt`` pins.
DAQP_VERSION = "0.11.0"
_SDIST = f"daqp-{DAQP_VERSION}.tar.gz"
_SDIST_SHA256 = "2f27baf18d2acca14186498e651b34e0bed455627e777d3fd8ba655e7e40f920"
#: How pip is run to fetch the sdist (a test replaces it to check the offline message).
_PIP = (sys.executable, "-m", "pip")
_CFLAGS = ("-std=c99", "-fPIC", "-shared")
_INF = 1e30  # DAQP's "no bound", as in constrained.py

_HARNESS = r"""
#define _POSIX_C_SOURCE 199309L
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include "api.h"
#include "utils.h"

static double now_ns(void) {
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (double)t.tv_sec * 1e9 + (double)t.tv_nsec;
}

/* Copy m doubles from src to dst (untimed: the controller builds its data in place); whether
 * they differ from what dst held. */
static int load(double *dst, const double *src, size_t m) {
    int changed = memcmp(dst, src, sizeof(double) * m) != 0;
    memcpy(dst, src, sizeof(double) * m);
    return changed;
}

/* Solve count QPs of n variables and mc rows (min 0.5 x'Hx + f'x, bl <= A x <= bu; H, A
 * row-major, QP k at H + k*n*n, ...) in order, passes times. Warm: QP 0 sets a workspace up
 * (setup_daqp_main, timed with its solve; again after a failed set-up), each later QP updates what differs from the one
 * before (daqp_update_ldp, DAQP's constraint states of the previous solve kept, as
 * daqp.Model.update does) and is solved from that working set. Cold: daqp_quadprog per QP.
 * ns[p*count + k]: the time of QP k in pass p [ns]; iters, flags, x, lam: of the last pass.
 * Returns 0, or -2 if a pass took other iterations than the first (not deterministic). */
static int run(int count, int n, int mc, const double *H, const double *f, const double *A,
               const double *bu, const double *bl, int passes, int warm, double *ns, int *iters,
               int *flags, double *x, double *lam, double *Hb, double *fb, double *Ab, double *bub,
               double *blb, int *sense) {
    int pass, k, status = 0;
    DAQPProblem qp = {n, mc, 0, Hb, fb, Ab, bub, blb, sense, NULL, 0, 0};
    DAQPSettings settings;
    daqp_default_settings(&settings);
    for (pass = 0; pass < passes; pass++) {
        DAQPWorkspace work;
        int setup = -100; /* not set up */
        for (k = 0; k < count; k++) {
            DAQPResult res;
            double t0;
            int mask = 0;
            if (load(Hb, H + (size_t)k * n * n, (size_t)n * n)) mask |= DAQP_UPDATE_Rinv;
            if (load(Ab, A + (size_t)k * mc * n, (size_t)mc * n)) mask |= DAQP_UPDATE_M;
            if (load(fb, f + (size_t)k * n, (size_t)n)) mask |= DAQP_UPDATE_v;
            if (load(bub, bu + (size_t)k * mc, (size_t)mc)) mask |= DAQP_UPDATE_d;
            if (load(blb, bl + (size_t)k * mc, (size_t)mc)) mask |= DAQP_UPDATE_d;
            if (mask & (DAQP_UPDATE_Rinv | DAQP_UPDATE_M)) mask |= DAQP_UPDATE_sense; /* as Model.update */
            /* and DAQP's shortcut when the unconstrained optimum is feasible, as daqp_quadprog has
             * (DAQP itself skips it while a warm-start row is active) */
            mask |= DAQP_UPDATE_unconstrained;
            memset(&res, 0, sizeof res);
            res.x = x + (size_t)k * n;
            res.lam = lam + (size_t)k * mc;
            if (!warm || setup < 0) {
                memset(sense, 0, sizeof(int) * mc);
                qp.sense = sense;
            }
            if (warm && setup < 0) memset(&work, 0, sizeof work);
            t0 = now_ns();
            if (!warm) {
                daqp_quadprog(&res, &qp, &settings);
            } else if (setup < 0) { /* the first QP, or the next after a failed set-up */
                setup = setup_daqp_main(&qp, &work, NULL, 0);
                if (setup < 0) res.exitflag = setup;
                else daqp_solve(&res, &work);
            } else {
                int err = daqp_update_ldp(mask, &work, &qp);
                if (err < 0) res.exitflag = err;
                else daqp_solve(&res, &work);
            }
            ns[(size_t)pass * count + k] = now_ns() - t0;
            if (warm && setup >= 0) qp.sense = work.sense; /* then DAQP's own constraint states */
            if (pass > 0 && iters[k] != res.iter) status = -2;
            iters[k] = res.iter;
            flags[k] = res.exitflag;
        }
        if (warm && setup >= 0) {
            free_daqp_workspace(&work);
            free_daqp_ldp(&work);
        }
    }
    return status;
}

int mpci_daqp_time(int count, int n, int mc, const double *H, const double *f, const double *A,
                   const double *bu, const double *bl, int passes, int warm, double *ns, int *iters,
                   int *flags, double *x, double *lam) {
    int status = -1;
    double *Hb = calloc(n * n + 1, sizeof(double)), *fb = calloc(n + 1, sizeof(double));
    double *Ab = calloc(mc * n + 1, sizeof(double));
    double *bub = calloc(mc + 1, sizeof(double)), *blb = calloc(mc + 1, sizeof(double));
    int *sense = malloc(sizeof(int) * (mc + 1));
    if (Hb && fb && Ab && bub && blb && sense)
        status = run(count, n, mc, H, f, A, bu, bl, passes, warm, ns, iters, flags, x, lam, Hb, fb, Ab,
                     bub, blb, sense);
    free(Hb); free(fb); free(Ab); free(bub); free(blb); free(sense);
    return status;
}
"""


def _sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def _fetch_sdist(folder: Path) -> Path:
    """``folder/daqp-<version>.tar.gz``: there already, else fetched with ``pip download``."""
    tarball = folder / _SDIST
    if not tarball.is_file():
        cmd = [*_PIP, "download", f"daqp=={DAQP_VERSION}", "--no-binary", "daqp", "--no-deps", "-d", str(folder)]
        proc = subprocess.run(cmd, capture_output=True, text=True)
        if proc.returncode != 0 or not tarball.is_file():
            tail = "\n".join((proc.stderr or proc.stdout).strip().splitlines()[-5:])
            raise CompileError(
                f"cannot fetch DAQP {DAQP_VERSION}'s C sources (its PyPI sdist) with '{' '.join(cmd)}' "
                f"(exit {proc.returncode}): this needs access to PyPI. Offline, run "
                f"'python -m pip download daqp=={DAQP_VERSION} --no-binary daqp --no-deps -d DIR' where PyPI "
                f"is reachable and copy DIR/{_SDIST} to {tarball}",
                tail,
            )
    if _sha256(tarball) != _SDIST_SHA256:
        raise CompileError(
            f"{tarball} is not DAQP {DAQP_VERSION}'s sdist (SHA-256 {_sha256(tarball)}, "
            f"expected {_SDIST_SHA256}): delete it and run again"
        )
    return tarball


def daqp_sources(cache: str | os.PathLike | None = None) -> Path:
    """The folder of DAQP's C (``csrc/src``, ``csrc/include``, ``LICENSE``), fetched on first use.

    Args:
        cache: the build cache; default :func:`~mpci_codegen.runtime.build.cache_dir`.

    Raises:
        CompileError: the sdist cannot be fetched (offline: the message says what to do), or
            the file in the cache is not the pinned one.

    """
    folder = Path(cache) if cache is not None else cache_dir()
    target = folder / f"daqp-{DAQP_VERSION}"
    if (target / "csrc" / "src" / "daqp.c").is_file():
        return target
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise CompileError(f"cannot create the build cache {folder}: {exc.strerror}; set MPCI_CACHE_DIR") from exc
    tarball = _fetch_sdist(folder)
    root = f"daqp-{DAQP_VERSION}/"
    with tempfile.TemporaryDirectory(dir=folder) as tmp, tarfile.open(tarball) as tar:
        for member in tar.getmembers():
            rel = member.name.removeprefix(root)
            wanted = rel == "LICENSE" or rel.startswith("csrc/")
            if not (member.isfile() and member.name.startswith(root) and wanted) or ".." in Path(rel).parts:
                continue
            out = Path(tmp) / "daqp" / rel
            out.parent.mkdir(parents=True, exist_ok=True)
            out.write_bytes(tar.extractfile(member).read())
        try:
            os.replace(Path(tmp) / "daqp", target)
        except OSError:  # another process extracted it first
            if not (target / "csrc" / "src" / "daqp.c").is_file():
                raise
    return target


def daqp_c_library(cache: str | os.PathLike | None = None, opt: str = "-O3") -> Path:
    """DAQP's C and the timing harness, compiled into a cached shared library; its path.

    Args:
        cache: the build cache; default :func:`~mpci_codegen.runtime.build.cache_dir`.
        opt: ``-O3`` (default, the benchmark's) or ``-O2``.

    The cache key covers DAQP's sources and headers, the harness, the compiler and the flags.

    Raises:
        CompileError: the sources cannot be fetched (see :func:`daqp_sources`), or the
            compiler is missing or fails.

    """
    if opt not in ("-O2", "-O3"):
        raise InputError(f"opt must be '-O2' or '-O3' (the benchmark's levels), got {opt!r}")
    src = daqp_sources(cache)
    sources = sorted((src / "csrc" / "src").glob("*.c"))
    headers = sorted((src / "csrc" / "include").glob("*.h"))
    cc, flags = compiler(), cflags(*_CFLAGS, opt)
    parts = [p.read_bytes() for p in (*sources, *headers)] + [_HARNESS.encode(), " ".join([*cc, *flags]).encode()]
    key = hashlib.sha256(b"\0".join(parts)).hexdigest()[:20]
    folder = src.parent
    target = folder / f"daqp-anchor-{key}.so"
    if target.is_file():
        return target
    with tempfile.TemporaryDirectory(dir=folder) as tmp:
        harness = Path(tmp) / "mpci_daqp_time.c"
        harness.write_text(_HARNESS)
        out = Path(tmp) / "lib.so"
        cmd = [*cc, *flags, f"-I{src / 'csrc' / 'include'}", "-o", str(out), str(harness), *map(str, sources), "-lm"]
        proc = subprocess.run(cmd, capture_output=True, text=True)
        if proc.returncode != 0:
            raise CompileError(f"{' '.join(cc)} failed (exit {proc.returncode}) on DAQP's C", proc.stderr.strip())
        os.replace(out, target)
    return target


@functools.lru_cache(maxsize=None)
def _load(path: str):
    fn = ctypes.CDLL(path).mpci_daqp_time
    dbl, i32 = ctypes.POINTER(ctypes.c_double), ctypes.POINTER(ctypes.c_int)
    fn.argtypes = [ctypes.c_int] * 3 + [dbl] * 5 + [ctypes.c_int] * 2 + [dbl, i32, i32, dbl, dbl]
    fn.restype = ctypes.c_int
    return fn


def _shapes(qps) -> tuple[list[QP], int, int]:
    qps = list(qps)
    if not qps:
        raise InputError("qps is empty: give the QPs of consecutive steps of one closed loop")
    n, mc = qps[0].H.shape[0], qps[0].C.shape[0]
    for k, qp in enumerate(qps):
        if qp.H.shape != (n, n) or qp.C.shape != (mc, n):
            raise InputError(
                f"QP {k} has {qp.C.shape[0]} rows of {qp.H.shape[0]} variables, QP 0 {mc} of {n}: "
                "a warm start carries the states of the rows over, so all QPs need the same rows "
                "(the same finite limits)"
            )
    return qps, n, mc


def time_daqp(qps, repeats: int = 11, warm: bool = True, cache=None, opt: str = "-O3") -> dict:
    """Time DAQP's C on ``qps`` in order, warm-started from the previous solve or cold.

    Args:
        qps: :class:`~mpci_codegen.check.plan_reference.QP` of consecutive steps of one closed
            loop, all with the same rows (``±inf`` bounds are passed as ``±1e30``).
        repeats: passes over the whole sequence (each from a fresh workspace).
        warm: keep one workspace and the previous solve's constraint states (see the module
            docstring); ``False``: ``daqp_quadprog`` per QP.
        cache: the build cache (see :func:`daqp_c_library`).
        opt: ``-O3`` or ``-O2``.

    Returns:
        ``ns``: per QP, the median over the passes of its solve's time [ns] (warm: update of
        the workspace and solve, for QP 0 set-up and solve; cold: set-up, solve and free); ``ns_min``: the minimum [ns];
        ``ns_passes``: every pass's times (repeats × QPs) [ns];
        ``iterations``, ``exitflag`` (DAQP's: 1 optimal, -1 infeasible, ...); ``x`` (one row
        per QP, in the QP's units, rad/s²); ``lam`` (DAQP's multipliers, one row per QP).

    """
    qps, n, mc = _shapes(qps)
    if repeats < 1:
        raise InputError(f"repeats must be >= 1, got {repeats}")
    count = len(qps)

    def stack(get):
        return np.ascontiguousarray(np.stack([get(qp) for qp in qps]), dtype=float)

    H, f, A = stack(lambda q: q.H), stack(lambda q: q.f), stack(lambda q: q.C)
    bu = stack(lambda q: np.clip(q.upper, -_INF, _INF))
    bl = stack(lambda q: np.clip(q.lower, -_INF, _INF))
    ns = np.zeros((repeats, count))
    iters, flags = np.zeros(count, np.intc), np.zeros(count, np.intc)
    x, lam = np.zeros((count, n)), np.zeros((count, max(mc, 1)))
    dbl, i32 = ctypes.POINTER(ctypes.c_double), ctypes.POINTER(ctypes.c_int)
    fn = _load(str(daqp_c_library(cache, opt)))
    status = fn(
        count,
        n,
        mc,
        *(a.ctypes.data_as(dbl) for a in (H, f, A, bu, bl)),
        repeats,
        int(bool(warm)),
        ns.ctypes.data_as(dbl),
        iters.ctypes.data_as(i32),
        flags.ctypes.data_as(i32),
        x.ctypes.data_as(dbl),
        lam.ctypes.data_as(dbl),
    )
    if status == -1:
        raise MemoryError("the DAQP timing harness could not allocate its buffers")
    if status == -2:
        raise RuntimeError("DAQP took other iterations in another pass over the same QPs")
    return {
        "ns": np.median(ns, axis=0),
        "ns_min": ns.min(axis=0),
        "ns_passes": ns,
        "iterations": iters.astype(int),
        "exitflag": flags.astype(int),
        "x": x,
        "lam": lam[:, :mc],
    }


def quadprog_rows(qp: QP) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """``(G, a, C, b)`` of ``quadprog.solve_qp``: ``G = H``, ``a = −f``, columns ``C`` with ``Cᵀx ≥ b``.

    The rows as :meth:`~mpci_codegen.check.plan_reference.ConstrainedReference._relaxed` forms
    them: ``−C x ≥ −upper`` for the finite upper bounds, ``C x ≥ lower`` for the finite lower ones.
    """
    up, down = np.isfinite(qp.upper), np.isfinite(qp.lower)
    rows = np.vstack([-qp.C[up], qp.C[down]])
    return (
        np.array(qp.H, float),
        -np.asarray(qp.f, float),
        np.ascontiguousarray(rows.T),
        np.concatenate([-qp.upper[up], qp.lower[down]]),
    )


def time_quadprog(qps, repeats: int = 11) -> dict:
    """Time ``quadprog.solve_qp`` (from Python, its call's overhead included) on each of ``qps``.

    Args:
        qps: :class:`~mpci_codegen.check.plan_reference.QP` (quadprog keeps no state between them).
        repeats: calls per QP.

    Returns:
        ``ns``: per QP, the median over the calls [ns]; ``ns_min``: the minimum [ns];
        ``iterations`` (quadprog's first count); ``exitflag``: 1 solved, -1 inconsistent
        constraints (quadprog raised; ``x`` is NaN); ``x`` (one row per QP, rad/s²).

    """
    qps = list(qps)
    if not qps or repeats < 1:
        raise InputError(f"give at least one QP and repeats >= 1 (got {len(qps)} QPs, repeats {repeats})")
    ns = np.zeros((len(qps), repeats))
    x = np.full((len(qps), qps[0].H.shape[0]), np.nan)
    iters, flags = np.zeros(len(qps), int), np.ones(len(qps), int)
    for k, qp in enumerate(qps):
        G, a, C, b = quadprog_rows(qp)
        for r in range(repeats):
            t0 = time.perf_counter_ns()
            try:
                out = quadprog.solve_qp(G, a, C, b, 0)
            except ValueError:  # "constraints are inconsistent, no solution"
                out = None
            ns[k, r] = time.perf_counter_ns() - t0
        if out is None:
            flags[k] = -1
        else:
            x[k], iters[k] = out[0], int(out[3][0])
    return {
        "ns": np.median(ns, axis=1),
        "ns_min": ns.min(axis=1),
        "iterations": iters,
        "exitflag": flags,
        "x": x,
    }
