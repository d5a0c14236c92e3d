"""The stateful C API under AddressSanitizer and UndefinedBehaviorSanitizer, fed 1e5 random inputs.

Inputs mix ordinary values with extremes (±1e300), NaN, ±Inf, denormals (1e-310) and zeros,
element by element. Every step must return a defined result: a status ≥ 0 with finite
torques, or an error status with the torques set to zero. Any sanitizer finding aborts.
"""

import subprocess

import pytest
from helpers import GENERATED, cc, require_sanitizers

pytestmark = pytest.mark.sanitizer


DRIVER = r"""
#include <math.h>
#include <stdio.h>
#include "mpci_ur5_ctrl.h"

static unsigned long long state = 0x9E3779B97F4A7C15ULL;
static double uniform(void) {
  state ^= state << 13; state ^= state >> 7; state ^= state << 17;
  return (double)(state >> 11) / 9007199254740992.0;
}
static double value(double scale) {
  double u = uniform();
  if (u < 0.80) return (uniform() - 0.5) * 2.0 * scale;
  if (u < 0.84) return NAN;
  if (u < 0.86) return uniform() < 0.5 ? INFINITY : -INFINITY;
  if (u < 0.90) return uniform() < 0.5 ? 1e300 : -1e300;
  if (u < 0.95) return 1e-310 * (uniform() - 0.5);
  return 0.0;
}
static void fill(double* x, int n, double scale, double p_bad) {
  int i;
  for (i = 0; i < n; ++i) x[i] = uniform() < p_bad ? value(scale) : (uniform() - 0.5) * 2.0 * scale;
}
static int check(int status, const double* tau, long* bad) {
  int j, finite = 1, zero = 1;
  for (j = 0; j < MPCI_UR5_N; ++j) { finite &= isfinite(tau[j]) != 0; zero &= tau[j] == 0.0; }
  if ((status >= 0 && !finite) || (status < 0 && !zero)) ++*bad;
  return status;
}
static double pose_noise(double* T, int poses, double p_bad) {
  int k, i;
  for (k = 0; k < poses; ++k) {
    double a = uniform() * 6.283, b = uniform() * 3.0, c = uniform() * 6.283;
    double* M = T + 16 * k;
    for (i = 0; i < 16; ++i) M[i] = 0.0;
    /* a rotation from three angles, then a position, column-major */
    M[0] = cos(a) * cos(b); M[1] = sin(a) * cos(b); M[2] = -sin(b);
    M[4] = cos(a) * sin(b) * sin(c) - sin(a) * cos(c); M[5] = sin(a) * sin(b) * sin(c) + cos(a) * cos(c);
    M[6] = cos(b) * sin(c);
    M[8] = cos(a) * sin(b) * cos(c) + sin(a) * sin(c); M[9] = sin(a) * sin(b) * cos(c) - cos(a) * sin(c);
    M[10] = cos(b) * cos(c);
    M[12] = (uniform() - 0.5) * 1.6; M[13] = (uniform() - 0.5) * 1.6; M[14] = uniform() * 1.0; M[15] = 1.0;
    for (i = 0; i < 16; ++i) if (uniform() < p_bad) M[i] = value(1.0);
  }
  return 0.0;
}
int main(int argc, char** argv) {
  long steps = argc > 1 ? atol(argv[1]) : 25000, k, bad = 0, errors = 0;
  double q[MPCI_UR5_N], dq[MPCI_UR5_N], qd[MPCI_UR5_N], prev[MPCI_UR5_N * MPCI_UR5_P], tau[MPCI_UR5_N];
  double T_now[16], T_prev[16 * MPCI_UR5_P];
  mpci_ur5_joint_mpc_ctrl a; mpci_ur5_joint_mpci_ctrl b; mpci_ur5_task_nik_ctrl c; mpci_ur5_task_ik_ctrl d;
  mpci_ur5_joint_mpc_init(&a); mpci_ur5_joint_mpci_init(&b); mpci_ur5_task_nik_init(&c, NULL);
  mpci_ur5_task_ik_init(&d, NULL);
  for (k = 0; k < steps; ++k) {
    double p_bad = (k % 4 == 0) ? 0.05 : 0.0;
    fill(q, MPCI_UR5_N, 3.2, p_bad); fill(dq, MPCI_UR5_N, 3.0, p_bad); fill(qd, MPCI_UR5_N, 3.2, p_bad);
    fill(prev, MPCI_UR5_N * MPCI_UR5_P, 3.2, p_bad);
    pose_noise(T_now, 1, p_bad); pose_noise(T_prev, MPCI_UR5_P, p_bad);
    errors += check(mpci_ur5_joint_mpc_step(&a, q, dq, prev, tau), tau, &bad) < 0;
    errors += check(mpci_ur5_joint_mpci_step(&b, q, dq, qd, prev, tau), tau, &bad) < 0;
    errors += check(mpci_ur5_task_nik_step(&c, q, dq, T_prev, tau), tau, &bad) < 0;
    errors += check(mpci_ur5_task_ik_step(&d, q, dq, T_now, T_prev, tau), tau, &bad) < 0;
    if (!isfinite(b.z[0]) || !isfinite(c.z[0]) || !isfinite(d.qd_prev[0])) ++bad;
  }
  printf("%ld %ld %ld\n", 4 * steps, errors, bad);
  return bad != 0;
}
"""


def test_sanitized_fuzz_of_the_stateful_api(tmp_path):
    require_sanitizers(tmp_path)
    folder = GENERATED / "ur5"
    (tmp_path / "fuzz.c").write_text(DRIVER.replace("#include <stdio.h>", "#include <stdio.h>\n#include <stdlib.h>"))
    exe = tmp_path / "fuzz"
    flags = [
        "-std=c99",
        "-O1",
        "-g",
        "-fsanitize=address,undefined",
        "-fno-sanitize-recover=all",
        "-fno-omit-frame-pointer",
    ]
    build = subprocess.run(
        [
            *cc(*flags),
            f"-I{folder}",
            str(tmp_path / "fuzz.c"),
            str(folder / "mpci_ur5.c"),
            str(folder / "mpci_ur5_ctrl.c"),
            "-lm",
            "-o",
            str(exe),
        ],
        capture_output=True,
        text=True,
    )
    assert build.returncode == 0, build.stderr
    run = subprocess.run([str(exe), "25000"], capture_output=True, text=True, timeout=600)
    assert run.returncode == 0 and run.stderr == "", run.stderr[-2000:]
    calls, errors, bad = (int(x) for x in run.stdout.split())
    assert calls == 100000 and bad == 0
    assert 0 < errors < calls  # NaN/Inf inputs were refused, ordinary ones were not


def _raw_driver(meta) -> str:
    """A C driver calling every raw function with mixed inputs; counts non-finite outputs of ordinary inputs."""
    lines = [
        "#include <math.h>",
        "#include <stdio.h>",
        "#include <stdlib.h>",
        '#include "mpci_ur5.h"',
        DRIVER[DRIVER.index("static unsigned long long state") : DRIVER.index("static int check(")],
        DRIVER[DRIVER.index("static double pose_noise(") : DRIVER.index("int main(int argc")],
        "int main(int argc, char** argv) {",
        "  long steps = argc > 1 ? atol(argv[1]) : 20000, k, calls = 0, bad = 0;",
        "  static double in[8][256], out[8][256];",
        "  const double* arg[8]; double* res[8];",
        "  int i, j, ordinary;",
        "  for (i = 0; i < 8; ++i) { arg[i] = in[i]; res[i] = out[i]; }",
        "  for (k = 0; k < steps; ++k) {",
        "    double p_bad = (k % 3 == 0) ? 0.05 : 0.0;",
        "    ordinary = p_bad == 0.0;",
    ]
    for sig in (s for s in meta["laws"].values() if s["kind"] == "casadi"):
        sizes = [x["shape"][0] * x["shape"][1] for x in sig["inputs"]]
        outs = [x["shape"][0] * x["shape"][1] for x in sig["outputs"]]
        for i, (x, size) in enumerate(zip(sig["inputs"], sizes, strict=True)):
            if x["name"].startswith("T"):
                lines.append(f"    pose_noise(in[{i}], {size // 16}, p_bad);")
            else:
                lines.append(f"    fill(in[{i}], {size}, 3.0, p_bad);")
        lines.append(f"    {sig['symbol']}(arg, res, 0, 0, 0); ++calls;")
        checks = " ".join(f"for (j = 0; j < {n}; ++j) if (!isfinite(out[{o}][j])) ++bad;" for o, n in enumerate(outs))
        lines.append(f"    if (ordinary) {{ {checks} }}")
    lines += ["  }", '  printf("%ld %ld\\n", calls, bad);', "  return 0;", "}"]
    return "\n".join(lines) + "\n"


def test_sanitized_fuzz_of_the_raw_functions(tmp_path):
    """Every raw function, 1e5 calls in all: no sanitizer finding; ordinary inputs give finite outputs."""
    import json

    require_sanitizers(tmp_path)
    folder = GENERATED / "ur5"
    meta = json.loads((folder / "mpci_ur5.json").read_text())
    (tmp_path / "raw.c").write_text(_raw_driver(meta))
    exe = tmp_path / "raw"
    flags = ["-std=c99", "-O1", "-g", "-fsanitize=address,undefined", "-fno-sanitize-recover=all"]
    build = subprocess.run(
        [*cc(*flags), f"-I{folder}", str(tmp_path / "raw.c"), str(folder / "mpci_ur5.c"), "-lm", "-o", str(exe)],
        capture_output=True,
        text=True,
    )
    assert build.returncode == 0, build.stderr
    steps = 100000 // sum(s["kind"] == "casadi" for s in meta["laws"].values()) + 1
    run = subprocess.run([str(exe), str(steps)], capture_output=True, text=True, timeout=600)
    assert run.returncode == 0 and run.stderr == "", run.stderr[-2000:]
    calls, bad = (int(x) for x in run.stdout.split())
    assert calls >= 100000 and bad == 0
