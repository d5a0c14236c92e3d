"""C emission: committed output equals a fresh regeneration, compiles alone, documents itself."""

import json
import os
import shutil
import subprocess
from pathlib import Path

import pytest
from helpers import GENERATED, ROOT, cc

from mpci_codegen.config import default_config
from mpci_codegen.emit.generate import emit
from mpci_codegen.errors import CodegenError

STRICT = ["-std=c99", "-Wall", "-Wextra", "-Werror", "-O2", "-c"]


@pytest.fixture(scope="module")
def fresh(tmp_path_factory):
    return emit(default_config(), tmp_path_factory.mktemp("gen"))


def _files(folder):
    return sorted(str(p.relative_to(folder)) for p in folder.rglob("*") if p.is_file())


@pytest.mark.parametrize("config", ["ur5.toml", pytest.param("ur5_f32.toml", marks=pytest.mark.slow)])  # 4 s
def test_committed_generated_equals_fresh_regeneration(config, tmp_path):
    from mpci_codegen.config import load_config

    cfg = load_config(ROOT / "mpci_codegen" / "configs" / config)
    res = emit(cfg, tmp_path)
    committed = GENERATED / cfg.name
    assert _files(committed) == _files(res.folder)
    for name in _files(committed):
        assert (committed / name).read_bytes() == (res.folder / name).read_bytes(), (
            f"generated/{cfg.name}/{name} differs from a fresh 'make codegen'"
        )


@pytest.mark.slow  # over a second: the full suite runs it, the one-minute loop does not
def test_emission_is_deterministic(fresh, tmp_path):
    again = emit(default_config(), tmp_path)
    for name in _files(fresh.folder):
        assert (fresh.folder / name).read_bytes() == (again.folder / name).read_bytes()


def test_metadata_digests_match_files(fresh):
    meta = json.loads(fresh.metadata_file.read_text())
    import hashlib

    for name, digest in meta["files"].items():
        assert hashlib.sha256((fresh.folder / name).read_bytes()).hexdigest() == digest
    assert set(meta["laws"]) == {
        "rnea",
        "fk",
        "dynamics",
        "nik_preview",
        "joint_mpc",
        "joint_mpci",
        "task_nik",
        "task_ik",
        "ident_terms",
        "ct_pd",
        "ct_pid",
        "joint_impedance",
        "joint_mpci_qp",
        "task_nik_qp",
    }
    assert {k for k, v in meta["laws"].items() if v["kind"] == "constrained"} == {"joint_mpci_qp", "task_nik_qp"}
    stateful = {"joint_mpc", "joint_mpci", "task_nik", "task_ik", "ct_pd", "ct_pid", "joint_impedance"}
    assert set(meta["stateful"]) == stateful | {"joint_mpci_qp", "task_nik_qp"}
    assert meta["laws"]["joint_mpci"]["inputs"][3] == {"name": "qd_preview", "shape": [6, 5], "unit": "rad"}


@pytest.mark.slow
@pytest.mark.parametrize("compiler", ["cc", "clang"])
def test_c_compiles_alone_warning_free(fresh, tmp_path, compiler):
    if shutil.which(compiler) is None:
        pytest.skip(f"{compiler} is not installed")
    proc = subprocess.run(
        [compiler, *STRICT, str(fresh.source), "-o", str(tmp_path / "x.o")], capture_output=True, text=True
    )
    assert proc.returncode == 0 and proc.stderr == "", proc.stderr
    src = fresh.source.read_text()
    assert "#include <math.h>" in src and "casadi.h" not in src and "malloc" not in src


@pytest.mark.slow
def test_header_compiles_and_documents_api(fresh, tmp_path):
    main = tmp_path / "main.c"
    main.write_text(
        '#include "mpci_ur5.h"\n'
        "int main(void) {\n"
        "  casadi_real q[6] = {0}, dq[6] = {0}, prev[30] = {0}, tau[6];\n"
        "  const casadi_real* arg[3] = {q, dq, prev};\n"
        "  casadi_real* res[1] = {tau};\n"
        "  return mpci_ur5_joint_mpc(arg, res, 0, 0, 0);\n"
        "}\n"
    )
    exe = tmp_path / "main"
    proc = subprocess.run(
        [
            *cc("-std=c99", "-Wall", "-Wextra", "-Werror"),
            f"-I{fresh.folder}",
            str(main),
            str(fresh.source),
            "-lm",
            "-o",
            str(exe),
        ],
        capture_output=True,
        text=True,
    )
    assert proc.returncode == 0, proc.stderr
    assert subprocess.run([str(exe)]).returncode == 0
    header = fresh.header.read_text()
    fence = header.index("/* ---- CasADi's helper functions")
    laws, helpers = header[:fence], header[fence:]
    for law in ("rnea", "fk", "joint_mpc", "joint_mpci", "task_nik", "task_ik"):
        proto = (
            f"int mpci_ur5_{law}(const casadi_real** arg, casadi_real** res, casadi_int* iw, casadi_real* w, int mem)"
        )
        assert proto in laws and f"#define mpci_ur5_{law}_SZ_W" in laws  # the laws before the fence
        assert f"mpci_ur5_{law}_checkout(void);" in helpers and f"mpci_ur5_{law}_checkout" not in laws
    for line in (  # sizes as macros, units, meanings from the registry
        "#define MPCI_UR5_N 6",
        "#define MPCI_UR5_P 5",
        " *   arg[3]  qd_preview  [MPCI_UR5_N * MPCI_UR5_P]  rad    joint preview: column i is theta_d(k+i)",
        " *   arg[2]  T_preview  [16 * MPCI_UR5_P]  m (position), 1 (rotation)",
        "/* mpci_ur5_joint_mpci: joint-space MPC-I, Algorithm 1",
        "#ifndef MPCI_UR5_H",
    ):
        assert line in header, line
    assert header.index("#define MPCI_UR5_N") < header.index("int mpci_ur5_rnea(")
    assert "/" + "root" not in header and "/tmp" not in fresh.metadata_file.read_text()


@pytest.mark.skipif(os.geteuid() == 0, reason="root can write anywhere")
def test_unwritable_output(tmp_path):  # pragma: no cover - CI runs as root
    tmp_path.chmod(0o500)
    with pytest.raises(CodegenError, match="cannot write to the output folder"):
        emit(default_config(), tmp_path)


def test_output_under_a_file_is_refused(tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("")
    with pytest.raises(CodegenError, match=r"^cannot write to the output folder .*file/ur5: "):
        emit(default_config(), blocker)


@pytest.mark.slow
def test_other_robot_emits_and_compiles(tmp_path):
    cfg = default_config().replace(
        robot={"name": "panda", "frame": None}, output={"prefix": "", "laws": ["rnea", "fk", "joint_mpci", "task_nik"]}
    )
    res = emit(cfg, tmp_path)
    assert res.source == Path(tmp_path) / "panda" / "mpci_panda.c"
    proc = subprocess.run([*cc(*STRICT), str(res.source), "-o", str(tmp_path / "p.o")], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr


def test_task_ik_refused_for_a_robot_outside_the_ur_family(tmp_path):
    cfg = default_config().replace(robot={"name": "panda", "frame": None}, output={"prefix": ""})
    with pytest.raises(CodegenError) as exc:
        emit(cfg, tmp_path)
    msg = str(exc.value)
    assert msg.startswith("robot 'panda'") and msg.endswith(
        '; remove "task_ik" from output.laws to emit the other functions'
    )


def test_operation_counts_of_the_default_laws():
    """CasADi operation counts cannot drift with machine load: the speed work's targets."""
    meta = json.loads((GENERATED / "ur5" / "mpci_ur5.json").read_text())
    ops = {law: f["operations"] for law, f in meta["laws"].items() if f["kind"] == "casadi"}
    # 4,417 with the base-aligned Jacobian, 3,808 in the first joint's axes, 3,918 with the
    # 3×3-block solve (110 more operations for a dependency chain a third as long); target 4,500
    assert ops["task_nik"] <= 3950
    assert ops["rnea"] <= 450 and ops["joint_mpci"] <= 600
