"""A built wheel works outside the source tree.

The wheel is built from the checkout, installed into a fresh virtual environment (its
dependencies taken from the test environment's site-packages, so nothing is downloaded
but the build backend), and ``mpci-codegen codegen`` is run there from an empty folder.
The templates and configurations must come from the installed package: the editable
install's path finder is removed in the fresh environment, so nothing can fall back on
the source tree.
"""

import subprocess
import sys
import sysconfig
import venv
import zipfile

import pytest
from helpers import GENERATED, ROOT

pytestmark = pytest.mark.slow

#: A .pth line of the fresh environment: the test environment's packages (with their own
#: .pth files), but not its editable finder of this project, which maps into the source tree.
_PTH = (
    "import site, sys; site.addsitedir({deps!r}); "
    'sys.meta_path[:] = [f for f in sys.meta_path if "editable" not in repr(f)]\n'
)


@pytest.fixture(scope="module")
def wheel(tmp_path_factory):
    out = tmp_path_factory.mktemp("wheel")
    proc = subprocess.run(
        [sys.executable, "-m", "pip", "wheel", "--no-deps", "--quiet", "-w", str(out), str(ROOT)],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    (path,) = out.glob("mpci_codegen-*.whl")
    return path


def test_wheel_holds_the_package_data_under_the_project_namespace(wheel):
    names = zipfile.ZipFile(wheel).namelist()
    tops = {n.split("/")[0] for n in names if not n.split("/")[0].endswith(".dist-info")}
    assert tops == {"mpci_codegen"}  # no top-level 'sim' or 'templates'
    for required in (
        "mpci_codegen/configs/ur5.toml",
        "mpci_codegen/configs/ur5_f32.toml",
        "mpci_codegen/templates/ctrl.c.in",
        "mpci_codegen/templates/header_doc.h.in",
        "mpci_codegen/templates/firmware/startup.c.in",
        "mpci_codegen/experiments/paper.py",
    ):
        assert required in names, required


def test_installed_wheel_emits_the_committed_c(wheel, tmp_path):
    env_dir = tmp_path / "env"
    venv.EnvBuilder(with_pip=False).create(env_dir)
    py = env_dir / "bin" / "python"
    purelib = subprocess.run(
        [str(py), "-c", "import sysconfig; print(sysconfig.get_path('purelib'))"], capture_output=True, text=True
    ).stdout.strip()
    deps = sysconfig.get_path("purelib")
    with open(f"{purelib}/zz_test_deps.pth", "w", encoding="utf-8") as f:
        f.write(_PTH.format(deps=deps))
    install = subprocess.run(
        [sys.executable, "-m", "pip", "--python", str(py), "install", "--no-deps", "--quiet", str(wheel)],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert install.returncode == 0, install.stderr[-3000:]
    work = tmp_path / "work"
    work.mkdir()
    where = subprocess.run(
        [str(py), "-c", "import mpci_codegen.templates as t, mpci_codegen as m; print(m.__file__); print(t.__file__)"],
        capture_output=True,
        text=True,
        cwd=work,
    )
    assert where.returncode == 0, where.stderr
    assert all(line.startswith(str(env_dir)) for line in where.stdout.split()), where.stdout
    cli = env_dir / "bin" / "mpci-codegen"
    run = subprocess.run([str(cli), "codegen", "--out", "out"], capture_output=True, text=True, cwd=work, timeout=600)
    assert run.returncode == 0, run.stderr[-3000:]
    for path in sorted((GENERATED / "ur5").rglob("*")):
        if path.is_file():
            rel = path.relative_to(GENERATED / "ur5")
            assert (work / "out" / "ur5" / rel).read_bytes() == path.read_bytes(), rel
