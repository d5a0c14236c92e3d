"""The constrained laws (``<prefix>_qp.h``) under AddressSanitizer and UndefinedBehaviorSanitizer.

A C harness, driven by a seed, calls ``joint_mpci_qp`` and ``task_nik_qp`` (the stateless
functions) and their stateful ``_step`` (with ``_set_limits`` every few steps) on random
states, joint previews and desired poses, under random limits: ordinary ones, infeasible ones
(a tiny ``v_max`` with a large ``dq``, ``q`` outside ``[q_min, q_max]``, a tiny ``a_max``), ``±INFINITY``
and huge ones (1e300), and bad ones (NaN, zero, negative, ``q_min > q_max``, ``q_min = INFINITY``).
Inputs mix ordinary values with NaN, ±Inf, huge values (1e300) and denormals, element by element.

The limits include the jerk and torque-rate columns, ordinary, tiny (1e-9), infinite and huge.
The harness asserts, per call: the status is a documented code (``MPCI_OK``, a sum of the warning
bits of the constrained laws, or an error); every torque is finite; ``|tau_j| <= tau_max_j`` when
the status is ≥ 0, and for the stateful steps within the torque rate's band from the last command, and all torques zero when it is negative; bad limits are refused
(``MPCI_ERR_BAD_LIMIT``), and ``_set_limits`` keeps the old ones; the other outputs and the
controllers' state stay finite. Any sanitizer finding aborts the run. A build compensating
``[controller] delay = 2`` is driven too (``joint_mpci_qp`` only, its commands in flight drawn as
the other inputs are).
"""

import os
import subprocess
import time

import pytest
from helpers import GENERATED, cc, require_sanitizers

pytestmark = pytest.mark.sanitizer

#: Calls per build, four a step (two stateless functions, two stateful steps). 1e5 take about 80 s
#: (double) and 90 s (float) under the sanitizers on 2 cores, so the suite runs 25,000 each;
#: ``MPCI_FUZZ_QP_CALLS=100000`` runs the full 1e5 (docs/testing.md).
CALLS = int(os.environ.get("MPCI_FUZZ_QP_CALLS", "25000"))

DRIVER = r"""
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "mpci_ur5_qp.h"

#define N MPCI_UR5_N
#define P MPCI_UR5_P
#define M MPCI_UR5_M
#define LC MPCI_UR5_QP_LIM_COLS  /* the columns of limits */
#define RC MPCI_UR5_QP_RULE_COLS /* the columns of rule */
#define DT 0.025 /* the UR5 configuration's period [s] */
typedef casadi_real real;

static unsigned long long state;
static double uniform(void) {
  state ^= state << 13; state ^= state >> 7; state ^= state << 17;
  return (double)(state >> 11) / 9007199254740992.0;
}
/* A huge value that the precision holds (1e300 in double, 1e37 in float: no overflowing conversion). */
static double huge(void) { return sizeof(real) == sizeof(double) ? 1e300 : 1e37; }
static double value(double scale) {
  double u = uniform();
  if (u < 0.70) return (uniform() - 0.5) * 2.0 * scale;
  if (u < 0.76) return NAN;
  if (u < 0.80) return uniform() < 0.5 ? INFINITY : -INFINITY;
  if (u < 0.88) return uniform() < 0.5 ? huge() : -huge();
  if (u < 0.94) return (sizeof(real) == sizeof(double) ? 1e-310 : 1e-40) * (uniform() - 0.5);
  return 0.0;
}
static void fill(real* x, int n, double scale, double p_bad) {
  int i;
  for (i = 0; i < n; ++i) x[i] = (real)(uniform() < p_bad ? value(scale) : (uniform() - 0.5) * 2.0 * scale);
}
static void poses(real* T, int count, double p_bad) {
  int k, i;
  for (k = 0; k < count; ++k) {
    double a = uniform() * 6.283, b = uniform() * 3.0, c = uniform() * 6.283, R[16];
    real* X = T + 16 * k;
    for (i = 0; i < 16; ++i) R[i] = 0.0;
    R[0] = cos(a) * cos(b); R[1] = sin(a) * cos(b); R[2] = -sin(b);
    R[4] = cos(a) * sin(b) * sin(c) - sin(a) * cos(c); R[5] = sin(a) * sin(b) * sin(c) + cos(a) * cos(c);
    R[6] = cos(b) * sin(c);
    R[8] = cos(a) * sin(b) * cos(c) + sin(a) * sin(c); R[9] = sin(a) * sin(b) * cos(c) - cos(a) * sin(c);
    R[10] = cos(b) * cos(c);
    R[12] = (uniform() - 0.5) * 1.6; R[13] = (uniform() - 0.5) * 1.6; R[14] = uniform(); R[15] = 1.0;
    for (i = 0; i < 16; ++i) X[i] = (real)(uniform() < p_bad ? value(1.0) : R[i]);
  }
}
/* Random limits (n x 7, column-major) around q and dq; *bad: some entry is one the laws refuse.
 * ordinary: wide limits that q satisfies, as in a tracking run; else any of the cases below. */
static void limits(real* L, const real* q, const real* dq, int ordinary, int* bad) {
  int j;
  *bad = 0;
  for (j = 0; j < N; ++j) {
    double u = uniform(), lo, hi, v, a, t, jk, r;
    double qj = isfinite(q[j]) ? (double)q[j] : 0.0, dqj = isfinite(dq[j]) ? fabs((double)dq[j]) : 1.0;
    if (ordinary) {
      L[j] = (real)(qj - 0.5 - 3.0 * u); L[j + N] = (real)(qj + 0.5 + 3.0 * uniform());
      L[j + 2 * N] = (real)(dqj + 0.2 + 3.0 * uniform());
      L[j + 3 * N] = uniform() < 0.5 ? (real)INFINITY : (real)(2.0 + 50.0 * uniform());
      L[j + 4 * N] = uniform() < 0.3 ? (real)INFINITY : (real)(30.0 + 150.0 * uniform());
      L[j + 5 * N] = uniform() < 0.5 ? (real)INFINITY : (real)(50.0 + 5000.0 * uniform());
      L[j + 6 * N] = uniform() < 0.5 ? (real)INFINITY : (real)(100.0 + 5000.0 * uniform());
      continue;
    }
    if (u < 0.4) { lo = qj - uniform() * 2.0; hi = qj + uniform() * 2.0; }            /* q inside */
    else if (u < 0.6) { lo = qj + 0.01 + uniform(); hi = lo + uniform(); }             /* q below q_min */
    else if (u < 0.7) { hi = qj - 0.01 - uniform(); lo = hi - uniform(); }             /* q above q_max */
    else if (u < 0.8) { lo = -INFINITY; hi = INFINITY; }
    else if (u < 0.9) { lo = -huge(); hi = huge(); }
    else { lo = hi = qj; }                                                            /* q_min = q_max */
    u = uniform();
    v = u < 0.3 ? 0.05 + uniform() * 4.0 : u < 0.55 ? 1e-9 + dqj * uniform() * 0.5 : u < 0.7 ? 1e-9
      : u < 0.85 ? INFINITY : huge();                                                   /* 0.55..0.7: below |dq| */
    u = uniform();
    a = u < 0.4 ? 0.1 + uniform() * 50.0 : u < 0.6 ? 1e-9 : u < 0.8 ? INFINITY : huge();
    u = uniform();
    t = u < 0.5 ? 1.0 + uniform() * 200.0 : u < 0.65 ? 1e-3 + uniform() : u < 0.8 ? INFINITY : u < 0.9 ? huge()
      : 1e-30;
    u = uniform();
    jk = u < 0.4 ? 1.0 + uniform() * 5000.0 : u < 0.6 ? 1e-9 : u < 0.8 ? INFINITY : huge();
    u = uniform();
    r = u < 0.4 ? 1.0 + uniform() * 5000.0 : u < 0.6 ? 1e-9 : u < 0.8 ? INFINITY : huge();
    L[j] = (real)lo; L[j + N] = (real)hi; L[j + 2 * N] = (real)v; L[j + 3 * N] = (real)a; L[j + 4 * N] = (real)t;
    L[j + 5 * N] = (real)jk; L[j + 6 * N] = (real)r;
  }
  if (!ordinary && uniform() < 0.15) { /* one bad entry */
    int k = (int)(uniform() * LC), which = (int)(uniform() * 4.0);
    j = (int)(uniform() * N);
    if (k == 0) L[j] = which == 0 ? (real)NAN : which == 1 ? (real)INFINITY : L[j + N] + 1 + fabs(L[j + N]) / 64;
    else if (k == 1) L[j + N] = which == 0 ? (real)NAN : which == 1 ? -(real)INFINITY : L[j] - 1 - fabs(L[j]) / 64;
    else L[j + k * N] = which == 0 ? (real)NAN : which == 1 ? 0 : which == 2 ? -1 : -(real)INFINITY;
    *bad = 1;
  }
}

static long calls, bad, counts[64];
static const char* failure = 0;
static long failure_call = -1;
static void fail(const char* what) {
  ++bad;
  if (!failure) { failure = what; failure_call = calls; }
}
static int all_finite(const real* x, int n) {
  int i;
  for (i = 0; i < n; ++i) if (!isfinite(x[i])) return 0;
  return 1;
}
/* A stateful step's torque within its rate's band from the last command (rule: the state before the
 * step; the UR5's gravity is included, so a joint not started starts from g(q), not checked here). */
static void check_rate(int status, const real* tau, const real* L, const real* rule) {
  int j;
  if (status < 0) return;
  for (j = 0; j < N; ++j) {
    double tm = L[j + 4 * N], step = (double)L[j + 6 * N] * DT, last = rule[j + 6 * N];
    double lo = fmax(-tm, last - step), hi = fmin(tm, last + step), t = tau[j];
    if (rule[j + 4 * N] == 0 || lo > hi || !isfinite(last)) continue;
    if (t > hi + 1e-5 * (1 + fabs(hi)) || t < lo - 1e-5 * (1 + fabs(lo))) fail("tau outside the torque rate's band");
  }
}
/* The checks every call's result passes. */
static void check(int status, const real* tau, const real* L, int limits_bad) {
  int j, zero = 1;
  ++calls;
  if (status >= 0) {
    if (status & ~(MPCI_WARN_SATURATED | MPCI_WARN_JOINT_LIMIT | MPCI_WARN_RELAXED | MPCI_WARN_ITER_LIMIT))
      fail("a warning bit the constrained laws do not return");
    for (j = 0; j < 5; ++j) if (status & (1 << j)) ++counts[j];
    if (status == 0) ++counts[8];
    if (limits_bad) fail("bad limits accepted");
  } else {
    if (status < MPCI_ERR_BAD_LIMIT) fail("an undocumented error code");
    else ++counts[16 - status];
  }
  for (j = 0; j < N; ++j) {
    if (!isfinite(tau[j])) fail("a non-finite torque");
    if (status >= 0 && !(fabs(tau[j]) <= L[j + 4 * N])) fail("|tau| > tau_max");
    zero &= tau[j] == 0;
  }
  if (status < 0 && !zero) fail("an error with a nonzero torque");
}

int main(int argc, char** argv) {
  long steps = argc > 1 ? atol(argv[1]) : 1000, k;
  real q[N], dq[N], qd_now[N], preview[N * P], T[16 * P], z[N], qd_prev[N], L[LC * N], Lc[LC * N];
  real tau[N], z_next[N], qd_next[N], w_plan[N * M], rule[RC * N], rule_next[RC * N], before[RC * N];
  real warm[MPCI_UR5_QP_NC], warm_next[MPCI_UR5_QP_NC], ident[MPCI_UR5_QP_NI], ident_next[MPCI_UR5_QP_NI];
  mpci_ur5_joint_mpci_qp_ctrl a;
#if FUZZ_DELAY /* a build compensating FUZZ_DELAY periods: joint_mpci_qp takes the commands in flight */
  real flight[N * FUZZ_DELAY], flight_next[N * FUZZ_DELAY];
#else
  mpci_ur5_task_nik_qp_ctrl b;
#endif
  int status, iterations, lbad, lbad_a = 0, lbad_b = 0, i;
  state = 0x9E3779B97F4A7C15ULL ^ (argc > 2 ? strtoull(argv[2], 0, 10) * 0xBF58476D1CE4E5B9ULL : 0);
  if (!state) state = 1;
  mpci_ur5_joint_mpci_qp_init(&a);
#if !FUZZ_DELAY
  mpci_ur5_task_nik_qp_init(&b, NULL);
#endif
  for (k = 0; k < steps; ++k) {
    int ordinary = uniform() < 0.5; /* half the steps a tracking run's: moderate states, wide limits */
    double p_bad = (!ordinary && k % 2 == 0) ? 0.04 : 0.0, scale = ordinary ? 1.0 : uniform() < 0.3 ? 30.0 : 3.0;
    fill(q, N, 3.2, p_bad);
    fill(dq, N, scale, p_bad);
    for (i = 0; i < N; ++i) qd_now[i] = (real)(q[i] + (uniform() - 0.5) * 0.2);
    for (i = 0; i < N * P; ++i) preview[i] = (real)(qd_now[i % N] + (uniform() - 0.5) * (uniform() < 0.1 ? 20.0 : 0.2));
    if (p_bad > 0) { fill(qd_now, N, 3.2, p_bad); for (i = 0; i < N * P; ++i) if (uniform() < p_bad) preview[i] = (real)value(3.2); }
    poses(T, P, p_bad);
    fill(z, N, uniform() < 0.1 ? 100.0 : 0.01, p_bad);
    fill(qd_prev, N, 3.2, p_bad);
    fill(rule, RC * N, uniform() < 0.1 ? 100.0 : 1.0, p_bad); /* the integral rule's state, any values */
    fill(warm, MPCI_UR5_QP_NC, uniform() < 0.1 ? 100.0 : 1.0, p_bad); /* the warm start, any values */
    fill(ident, MPCI_UR5_QP_NI, uniform() < 0.1 ? 100.0 : 1.0, p_bad); /* the identification's state, any values */
    limits(L, q, dq, ordinary, &lbad);

    iterations = -1;
#if FUZZ_DELAY
    fill(flight, N * FUZZ_DELAY, uniform() < 0.1 ? 1e4 : 10.0, p_bad); /* the commands in flight, any values */
    status = mpci_ur5_joint_mpci_qp(q, dq, qd_now, preview, z, rule, ident, warm, flight, L, tau, z_next, rule_next,
                                    ident_next, w_plan, warm_next, &iterations, flight_next);
    if (status >= 0 && !all_finite(flight_next, N * FUZZ_DELAY)) fail("non-finite w_flight_next");
#else
    status = mpci_ur5_joint_mpci_qp(q, dq, qd_now, preview, z, rule, ident, warm, L, tau, z_next, rule_next, ident_next,
                                    w_plan, warm_next, &iterations);
#endif
    check(status, tau, L, lbad);
    if (status >= 0 && (!all_finite(z_next, N) || !all_finite(w_plan, N * M) || !all_finite(rule_next, RC * N)))
      fail("non-finite z_next, rule_next or w_plan");
    if (status >= 0 && iterations < 0) fail("iterations not written");
    if (status == MPCI_ERR_BAD_LIMIT && !lbad) fail("good limits refused");
#if !FUZZ_DELAY

    status = mpci_ur5_task_nik_qp(q, dq, T, qd_prev, z, rule, ident, warm, L, tau, z_next, qd_next, rule_next,
                                  ident_next, w_plan, warm_next, &iterations);
    check(status, tau, L, lbad);
    if (status >= 0 && (!all_finite(z_next, N) || !all_finite(qd_next, N) || !all_finite(w_plan, N * M)))
      fail("non-finite z_next, qd_next or w_plan");
    if (status == MPCI_ERR_BAD_LIMIT && !lbad) fail("good limits refused");
#endif

    if (k % 16 == 0) { /* a new run: the random inputs are no tracking run, and they drive z far */
      mpci_ur5_joint_mpci_qp_init(&a);
#if !FUZZ_DELAY
      mpci_ur5_task_nik_qp_init(&b, uniform() < 0.5 || !all_finite(q, N) ? NULL : q); /* _init takes qd0 as is */
#endif
    }
    if (k % 8 == 0) { /* new limits for the controllers; bad ones refused, the old ones kept */
      memcpy(Lc, a.limits, sizeof Lc);
      status = mpci_ur5_joint_mpci_qp_set_limits(&a, L);
      if (lbad ? status != MPCI_ERR_BAD_LIMIT || memcmp(Lc, a.limits, sizeof Lc) : status != MPCI_OK)
        fail("joint_mpci_qp_set_limits");
#if !FUZZ_DELAY
      memcpy(Lc, b.limits, sizeof Lc);
      status = mpci_ur5_task_nik_qp_set_limits(&b, L);
      if (lbad ? status != MPCI_ERR_BAD_LIMIT || memcmp(Lc, b.limits, sizeof Lc) : status != MPCI_OK)
        fail("task_nik_qp_set_limits");
#endif
    }
    if (k % 500 == 0) { /* a controller's bad limits written by hand: the step refuses them */
      a.limits[3 * N] = (real)NAN;
      status = mpci_ur5_joint_mpci_qp_step(&a, q, dq, qd_now, preview, tau);
      check(status, tau, a.limits, 1);
      mpci_ur5_joint_mpci_qp_init(&a);
      lbad_a = 0;
    }
    memcpy(Lc, a.limits, sizeof Lc);
    memcpy(before, a.rule, sizeof before);
    status = mpci_ur5_joint_mpci_qp_step(&a, q, dq, qd_now, preview, tau);
    check(status, tau, Lc, lbad_a);
    check_rate(status, tau, Lc, before);
#if FUZZ_DELAY
    if (!all_finite(a.z, N) || !all_finite(a.w_flight, N * FUZZ_DELAY)) fail("non-finite controller state");
    (void)lbad_b; (void)qd_next; (void)T; (void)qd_prev;
#else
    memcpy(Lc, b.limits, sizeof Lc);
    memcpy(before, b.rule, sizeof before);
    status = mpci_ur5_task_nik_qp_step(&b, q, dq, T, tau);
    check(status, tau, Lc, lbad_b);
    check_rate(status, tau, Lc, before);
    if (!all_finite(a.z, N) || !all_finite(b.z, N) || !all_finite(b.qd_prev, N)) fail("non-finite controller state");
#endif
  }
  printf("calls %ld bad %ld", calls, bad);
  printf(" ok %ld saturated %ld joint_limit %ld relaxed %ld iter_limit %ld unreachable %ld", counts[8], counts[1],
         counts[2], counts[3], counts[4], counts[0]);
  printf(" null %ld nonfinite_input %ld nonfinite_output %ld bad_pose %ld bad_limit %ld\n", counts[17], counts[18],
         counts[19], counts[20], counts[21]);
  if (failure) fprintf(stderr, "first failure at call %ld: %s\n", failure_call, failure);
  return bad != 0;
}
"""

#: ASan and UBSan, and the overflowing float-to-integer conversions that GCC's ``undefined`` leaves out.
FLAGS = [
    "-std=c99",
    "-O1",
    "-g",
    "-fsanitize=address,undefined,float-cast-overflow",
    "-fno-sanitize-recover=all",
    "-fno-omit-frame-pointer",
]


def build(folder, tmp_path, flags=FLAGS, delay: int = 0):
    """The harness against a generated folder's C, built with ``flags``: the executable.

    ``delay``: the folder's ``[controller] delay``; with one, the harness drives ``joint_mpci_qp``
    with the commands in flight, and not ``task_nik_qp``, which such a build has not.
    """
    (tmp_path / "fuzz_qp.c").write_text(DRIVER)
    exe = tmp_path / f"fuzz_qp_{folder.name}"
    sources = [str(folder / f"mpci_ur5{suffix}.c") for suffix in ("", "_qp")]
    proc = subprocess.run(
        [
            *cc(*flags),
            f"-DFUZZ_DELAY={delay}",
            f"-I{folder}",
            str(tmp_path / "fuzz_qp.c"),
            *sources,
            "-lm",
            "-o",
            str(exe),
        ],
        capture_output=True,
        text=True,
    )
    assert proc.returncode == 0, proc.stderr
    return exe


def run(exe, steps: int, seed: int) -> dict:
    """``{name: count}`` of one run of ``steps`` steps (four calls each) from ``seed``."""
    proc = subprocess.run([str(exe), str(steps), str(seed)], capture_output=True, text=True, timeout=900)
    assert proc.returncode == 0 and proc.stderr == "", proc.stderr[-3000:]
    words = proc.stdout.split()
    return {words[i]: int(words[i + 1]) for i in range(0, len(words), 2)}


@pytest.mark.parametrize("folder", ["ur5", "ur5_f32"])
def test_sanitized_fuzz_of_the_constrained_laws(folder, tmp_path):
    """:data:`CALLS` calls per build: no finding, finite torques within tau_max, documented statuses."""
    require_sanitizers(tmp_path)
    exe = build(GENERATED / folder, tmp_path)
    start = time.perf_counter()
    counts = run(exe, -(-CALLS // 4), seed=1 if folder == "ur5" else 2)
    elapsed = time.perf_counter() - start
    assert counts["calls"] >= CALLS and counts["bad"] == 0, counts
    # every path was taken: plain steps, each warning, each error the inputs can cause
    for name in ("ok", "saturated", "joint_limit", "relaxed", "nonfinite_input", "bad_pose", "bad_limit"):
        assert counts[name] > 0, (name, counts)
    assert counts["unreachable"] == 0 and counts["null"] == 0
    print(f"{folder}: {counts['calls']} calls in {elapsed:.1f} s: {counts}")


def test_sanitized_fuzz_of_the_delay_compensating_law(cfg, tmp_path):
    """``joint_mpci_qp`` built with ``[controller] delay = 2``, its commands in flight drawn too: as above."""
    from mpci_codegen.emit.generate import emit

    require_sanitizers(tmp_path)
    dcfg = cfg.replace(controller={"delay": 2}, output={"laws": ["rnea", "dynamics", "ident_terms", "joint_mpci_qp"]})
    folder = emit(dcfg, tmp_path / "gen").folder
    exe = build(folder, tmp_path, delay=2)
    counts = run(exe, -(-CALLS // 4), seed=3)
    assert counts["calls"] >= CALLS // 2 and counts["bad"] == 0, counts  # two calls a step: no task law
    for name in ("ok", "saturated", "joint_limit", "relaxed", "nonfinite_input", "bad_limit"):
        assert counts[name] > 0, (name, counts)
    print(f"delay 2: {counts['calls']} calls: {counts}")
