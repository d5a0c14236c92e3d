"""The stateful C API, the single-precision build, and the firmware example under QEMU."""

import shutil
import subprocess

import numpy as np
import pytest
from helpers import GENERATED, cc, random_inputs

from mpci_codegen.check import firmware
from mpci_codegen.check.verify import sample
from mpci_codegen.emit.qp import plan_sizes
from mpci_codegen.runtime.controllers import JointMPCI, TaskIK, TaskNIK
from mpci_codegen.runtime.stateful import STATUS, StatefulJointMPC, StatefulJointMPCI, StatefulTaskIK, StatefulTaskNIK

STRICT = ["-std=c99", "-Wall", "-Wextra", "-Wpedantic", "-Werror", "-O2", "-c"]
LAWS = ("joint_mpc", "joint_mpci", "task_nik", "task_ik", "ct_pd", "ct_pid", "joint_impedance")
QP = ("joint_mpci_qp", "task_nik_qp")


@pytest.mark.slow  # over a second: the full suite runs it, the one-minute loop does not
def test_stateful_equals_raw_and_reference(lib, ref):
    rng = np.random.default_rng(5)
    c_mpci, r_mpci = StatefulJointMPCI(lib), JointMPCI(ref)
    c_nik, r_nik = StatefulTaskNIK(lib), TaskNIK(ref)
    c_ik, r_ik = StatefulTaskIK(lib), TaskIK(ref)
    mpc = StatefulJointMPC(lib)
    for _ in range(30):
        x = random_inputs(rng, 6, 5)
        assert (
            np.abs(mpc.step(x["q"], x["dq"], x["qd_preview"]) - ref.joint_mpc(x["q"], x["dq"], x["qd_preview"])).max()
            <= 1e-9
        )
        a = c_mpci.step(x["q"], x["dq"], x["qd_now"], x["qd_preview"])
        b = r_mpci.step(x["q"], x["dq"], x["qd_now"], x["qd_preview"])
        assert np.abs(a - b).max() <= 1e-9 and np.abs(c_mpci.z - r_mpci.z).max() <= 1e-12
        q, dq, T_preview, _, _ = sample("task_nik", ref, rng)
        assert np.abs(c_nik.step(q, dq, T_preview) - r_nik.step(q, dq, T_preview)).max() <= 1e-8
        assert np.abs(c_nik.qd_prev - r_nik.qd_prev).max() <= 1e-10
        q, dq, T_now, T_preview, _, _ = sample("task_ik", ref, rng)
        assert np.abs(c_ik.step(q, dq, T_now, T_preview) - r_ik.step(q, dq, T_now, T_preview)).max() <= 1e-8
    c_nik.reset()
    assert c_nik.qd_prev is None and not c_nik.z.any()


def test_nonfinite_input_gives_error_status_zero_torque_and_keeps_state(lib, ref):
    ctrl = StatefulJointMPCI(lib)
    x = random_inputs(np.random.default_rng(1), 6, 5)
    ctrl.step(x["q"], x["dq"], x["qd_now"], x["qd_preview"])
    z_before = ctrl.z.copy()
    for bad in (np.nan, np.inf, -np.inf):
        q = x["q"].copy()
        q[3] = bad
        status, tau = ctrl.c.step_raw(q, x["dq"], x["qd_now"], x["qd_preview"])
        assert status == STATUS["ERR_NONFINITE_INPUT"] and not tau.any()
        assert np.array_equal(ctrl.z, z_before)
    T = np.hstack([ref.fk(x["q"])] * 5)
    T[0, 7] = np.nan
    nik = StatefulTaskNIK(lib)
    status, tau = nik.c.step_raw(x["q"], x["dq"], T)
    assert status == STATUS["ERR_NONFINITE_INPUT"] and not tau.any() and not nik.c.struct.has_qd_prev


def test_unreachable_pose_status(lib, ref):
    q = np.array([0.4, -1.1, 1.3, -0.5, 1.1, -0.3])
    far = ref.fk(q)
    far[0, 3] += 3.0
    ctrl = StatefulTaskIK(lib, on_unreachable="ignore")
    status, tau = ctrl.c.step(q, np.zeros(6), ref.fk(q), np.hstack([ref.fk(q)] * 4 + [far]))
    assert status == STATUS["WARN_UNREACHABLE"] and ctrl.c.struct.unreachable == 1 and np.all(np.isfinite(tau))


def test_two_controllers_interleaved_equal_each_alone(lib):
    rng = np.random.default_rng(8)
    seq_a = [random_inputs(rng, 6, 5) for _ in range(10)]
    seq_b = [random_inputs(rng, 6, 5) for _ in range(10)]

    def alone(seq):
        c = StatefulJointMPCI(lib)
        return [c.step(x["q"], x["dq"], x["qd_now"], x["qd_preview"]) for x in seq]

    a, b = StatefulJointMPCI(lib), StatefulJointMPCI(lib)
    mixed_a, mixed_b = [], []
    for xa, xb in zip(seq_a, seq_b, strict=True):
        mixed_a.append(a.step(xa["q"], xa["dq"], xa["qd_now"], xa["qd_preview"]))
        mixed_b.append(b.step(xb["q"], xb["dq"], xb["qd_now"], xb["qd_preview"]))
    assert all(np.array_equal(u, v) for u, v in zip(mixed_a, alone(seq_a), strict=True))
    assert all(np.array_equal(u, v) for u, v in zip(mixed_b, alone(seq_b), strict=True))


@pytest.mark.slow
def test_closed_loop_runs_on_the_stateful_api(lib):
    from mpci_codegen.experiments.paper import Setup, run
    from mpci_codegen.sim.plant import Plant

    setup = Setup()
    raw = run(TaskNIK(lib), Plant(setup.robot), setup.scenario_f, 0.025, 5, duration=1.0)
    api = run(StatefulTaskNIK(lib), Plant(setup.robot), setup.scenario_f, 0.025, 5, duration=1.0)
    assert np.array_equal(raw.q, api.q) and np.array_equal(raw.qd_next, api.qd_next)


@pytest.mark.slow
@pytest.mark.parametrize("folder", ["ur5", "ur5_f32"])
def test_no_malloc_stdio_or_globals(folder, tmp_path):
    prefix = "mpci_ur5"
    for src in (f"{prefix}.c", f"{prefix}_ctrl.c", f"{prefix}_qp.c"):
        obj = tmp_path / (src + ".o")
        subprocess.run(
            [*cc(*STRICT), f"-I{GENERATED / folder}", str(GENERATED / folder / src), "-o", str(obj)], check=True
        )
        symbols = subprocess.run(["nm", str(obj)], capture_output=True, text=True, check=True).stdout
        undefined = {line.split()[-1] for line in symbols.splitlines() if line.split()[0] == "U"}
        assert not undefined & {"malloc", "calloc", "realloc", "free", "printf", "fprintf", "puts", "putchar"}
        writable = [line for line in symbols.splitlines() if line.split()[-2:-1] and line.split()[-2] in "BbDdCc"]
        assert writable == [], writable  # no mutable globals: reentrant


@pytest.mark.slow
@pytest.mark.parametrize("compiler", ["gcc", "clang"])
@pytest.mark.parametrize("folder", ["ur5", "ur5_f32"])
def test_generated_code_is_pedantic_clean(compiler, folder, tmp_path):
    if shutil.which(compiler) is None:
        pytest.skip(f"{compiler} is not installed")
    extra = ["-Wdouble-promotion", "-Wfloat-conversion"] if folder.endswith("f32") else []
    for src in ("mpci_ur5.c", "mpci_ur5_ctrl.c", "mpci_ur5_qp.c", "example_main.c"):
        proc = subprocess.run(
            [
                compiler,
                *STRICT,
                *extra,
                f"-I{GENERATED / folder}",
                str(GENERATED / folder / src),
                "-o",
                str(tmp_path / "x.o"),
            ],
            capture_output=True,
            text=True,
        )
        assert proc.returncode == 0 and proc.stderr == "", (src, proc.stderr)


def test_makefile_builds_the_constrained_laws_into_the_example(tmp_path):
    """The generated Makefile compiles <prefix>_qp.c into the example when the configuration has constrained laws."""
    if shutil.which("make") is None:
        pytest.skip("make is not installed")
    out = subprocess.run(
        ["make", "-n", "-C", str(GENERATED / "ur5"), "example", "example.elf"], capture_output=True, text=True
    )
    assert out.returncode == 0, out.stderr
    assert "-o example example_main.c mpci_ur5.c mpci_ur5_ctrl.c mpci_ur5_qp.c -lm" in out.stdout
    assert "fw_mpci_ur5_qp.o" in out.stdout
    from mpci_codegen.config import default_config
    from mpci_codegen.emit.generate import emit

    res = emit(default_config().replace(output={"laws": ["rnea", "joint_mpci"]}), tmp_path)  # no constrained law
    assert not (res.folder / "mpci_ur5_qp.c").exists()
    assert (
        "_qp(" not in (res.folder / "example_main.c").read_text()
        and '_qp.h"' not in (res.folder / "example_main.c").read_text()
    )
    out = subprocess.run(["make", "-n", "-C", str(res.folder), "example"], capture_output=True, text=True)
    assert out.returncode == 0 and "_qp" not in out.stdout, out.stdout


def _relative(a, b):
    diff = np.abs(a - b).max()
    return diff / np.abs(b).max() if diff else 0.0  # equal, all zeros too (ident_next with [limits] identify off)


@pytest.fixture(scope="module")
def qemu_runs(tmp_path_factory):
    missing = firmware.tools_missing()
    if missing:
        pytest.skip(f"firmware tools missing: {', '.join(missing)} (.ci/run installs them)")
    work = tmp_path_factory.mktemp("fw")
    out = {}
    for folder in ("ur5", "ur5_f32"):
        built = firmware.build(GENERATED / folder, work)
        out[folder] = (
            firmware.parse_rows(firmware.run_qemu(built)),
            firmware.parse_rows(firmware.run_host(built)),
            built,
        )
    return out


@pytest.mark.qemu
def test_qemu_cortex_m7_double_equals_host(qemu_runs):
    target, host, _ = qemu_runs["ur5"]
    assert {name for name in target if name in LAWS + QP} == set(LAWS + QP)
    for law in LAWS:
        status, tau = target[law]
        assert tau.shape == (8, 6) and not status.any()
        assert _relative(tau, host[law][1]) <= 1e-14, law  # measured 0 (joint laws, task_nik), 1.1e-15 (task_ik)


def _qp_rows(rows, law):
    """The example's lines of a constrained law: ``{name: (status, values)}``."""
    return {name: v for name, v in rows.items() if name == law or name.startswith(law + "_")}


@pytest.mark.qemu
@pytest.mark.parametrize("law", QP)
def test_qemu_cortex_m7_constrained_laws_equal_host(qemu_runs, law, ur5, cfg):
    """The constrained laws on the M7 under limits active on the example's sequence: the host's within 1e-9."""
    from mpci_codegen.emit.example import example_inputs

    target, host, _ = qemu_runs["ur5"]
    rows = _qp_rows(target, law)
    expected = {law, f"{law}_info", f"{law}_raw", f"{law}_raw_z_next", f"{law}_raw_w_plan", f"{law}_raw_info"}
    assert expected <= set(rows) and set(rows) == set(_qp_rows(host, law))
    for name, (status, values) in rows.items():
        assert status.shape == (8,) and np.array_equal(status, host[name][0]), name
        if name.endswith("info"):
            assert np.array_equal(values, host[name][1]), name  # active kinds, iterations, joint bits
        else:
            assert _relative(values, host[name][1]) <= 1e-9, name  # measured 0: the same bits
    # the limits bind: every kind active at some step, relaxed and saturated steps, the torque within tau_max
    tau_max = example_inputs(ur5, cfg.controller.dt, cfg.controller.p)["limits"][0][:, 4]
    active = np.bitwise_or.reduce(rows[f"{law}_info"][1][:, 0].astype(int))
    statuses = np.bitwise_or.reduce(rows[law][0])
    assert active == 15 and statuses & 8 and statuses & 2, (active, statuses)
    for name in (law, f"{law}_raw"):
        assert (np.abs(rows[name][1]) <= tau_max).all(), name
    assert rows[f"{law}_raw_info"][1][:, 1].min() > 0  # the stateless function solved QPs too


@pytest.mark.qemu
def test_qemu_cortex_m4_float_within_documented_bound(qemu_runs):
    """Float on the Cortex-M4F against the double build on the same sequence: ≤ 1e-5 (max |Δτ| / max |τ|)."""
    target, host_float, _ = qemu_runs["ur5_f32"]
    _, host_double, _ = qemu_runs["ur5"]
    for law in LAWS:
        status, tau = target[law]
        assert not status.any()
        assert _relative(tau, host_double[law][1]) <= 1e-5, law  # measured 9.0e-7 to 1.7e-6
        assert _relative(tau, host_float[law][1]) <= 1e-5, law  # measured 5.9e-8 to 8.9e-7
        assert _relative(tau, host_double[law][1]) > 1e-9, law  # it really is float


@pytest.mark.qemu
@pytest.mark.parametrize("law", QP)
def test_qemu_cortex_m4_float_constrained_laws_within_documented_bound(qemu_runs, law):
    """The float constrained laws on the M4F against the double build (docs/firmware.md#under-qemu).

    The torques within 1e-5 relative, as the other laws; the same statuses and active kinds of
    limit; z_next within 1e-3 (a difference of nearby positions: eps_float |q| / |qd - q|); the
    plan's first column (the applied acceleration) within 1e-4 of max |w|. The other columns are
    not bounded: where a joint's limits are relaxed, the exact penalty (1e6 per unit) leaves the
    plan's later steps below float's resolution of the cost.
    """
    target, host_float, _ = qemu_runs["ur5_f32"]
    _, host_double, _ = qemu_runs["ur5"]
    rows = _qp_rows(target, law)
    for name in (law, f"{law}_raw"):
        assert np.array_equal(rows[name][0], host_double[name][0]), name
        assert _relative(rows[name][1], host_double[name][1]) <= 1e-5, name  # measured 7.6e-7 to 6.2e-6
        assert _relative(rows[name][1], host_float[name][1]) <= 1e-5, name  # measured 1.2e-7 to 1.3e-6
        assert _relative(rows[name][1], host_double[name][1]) > 1e-9, name  # it really is float
    for name in (f"{law}_info", f"{law}_raw_info"):
        assert np.array_equal(rows[name][1][:, 0], host_double[name][1][:, 0]), name  # active kinds
    z = f"{law}_raw_z_next"
    assert _relative(rows[z][1], host_double[z][1]) <= 1e-3  # measured 3.2e-5 to 7.0e-5
    w_float, w_double = rows[f"{law}_raw_w_plan"][1], host_double[f"{law}_raw_w_plan"][1]
    first = np.abs(w_float[:, :6] - w_double[:, :6]).max() / np.abs(w_double).max()
    assert first <= 1e-4, first  # measured 7.0e-6 to 1.4e-5


@pytest.mark.qemu
def test_firmware_sizes_are_measured(qemu_runs):
    for folder in ("ur5", "ur5_f32"):
        info = firmware.sizes(qemu_runs[folder][2])
        assert info["objects"]["data"] == 0 and info["objects"]["bss"] == 0  # no globals
        assert set(info["laws"]) == set(LAWS + QP)
        nx, rows = plan_sizes(6, 5, 5)  # the UR5's largest problem's variables and rows
        work = 2 * nx * nx * (4 if folder.endswith("f32") else 8)  # the QP solver's J and R
        for law, v in info["laws"].items():
            assert v["text"] > 1000 and 0 < v["stack"] < 16384 and v["struct"] > 0, (law, v)
            if law in QP:  # the work space (J, R and the problems): in the struct, on the stateless function's stack
                # besides it, the identification's state twice (carried, and its next one in the work
                # space: 2 x 325 reals) and its regressor (6 x 17): measured 52,440 (double)
                ident = (2 * 325 + 6 * 17) * (4 if folder.endswith("f32") else 8)
                # the rest is per row: the two problems' bounds and warm starts, the struct's warm start
                # (measured 65,888 B double with 180 rows: 73 B a row beyond J, R and the identification)
                assert work + ident < v["struct"] < work + ident + 80 * rows, (law, v)
                assert work + ident < v["stack_raw"] < work + ident + 16384, (law, v)
                # the stateful step: measured 5,808 and 6,056 B (double; 6,128 and 6,376 with [limits]
                # identify), 4,656 and 4,896 before the warm start and the identification became state
                assert v["stack"] < 7168, (law, v)
            else:
                assert v["stack_raw"] <= v["stack"] and v["struct"] < 1024, (law, v)


ARM = {"ur5": ["-mcpu=cortex-m7", "-mfpu=fpv5-d16"], "ur5_f32": ["-mcpu=cortex-m4", "-mfpu=fpv4-sp-d16"]}


@pytest.mark.slow
@pytest.mark.parametrize("compiler", ["arm-none-eabi-gcc", "clang"])
@pytest.mark.parametrize("folder", ["ur5", "ur5_f32"])
def test_generated_code_is_pedantic_clean_for_arm(compiler, folder, tmp_path):
    if shutil.which(compiler) is None or shutil.which("arm-none-eabi-gcc") is None:
        pytest.skip(f"{compiler} or the arm-none-eabi toolchain is not installed")
    target = ["--target=arm-none-eabi", "-isystem", "/usr/lib/arm-none-eabi/include"] if compiler == "clang" else []
    extra = ["-Wdouble-promotion", "-Wfloat-conversion"] if folder.endswith("f32") else []
    for src in ("mpci_ur5.c", "mpci_ur5_ctrl.c", "mpci_ur5_qp.c"):
        cmd = [
            compiler,
            *target,
            *ARM[folder],
            "-mthumb",
            "-mfloat-abi=hard",
            *STRICT,
            *extra,
            f"-I{GENERATED / folder}",
            str(GENERATED / folder / src),
            "-o",
            str(tmp_path / "x.o"),
        ]
        proc = subprocess.run(cmd, capture_output=True, text=True)
        assert proc.returncode == 0 and proc.stderr == "", proc.stderr
