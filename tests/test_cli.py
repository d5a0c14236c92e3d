import subprocess
import sys

import pytest
from helpers import ROOT

from mpci_codegen.cli import main
from mpci_codegen.config import default_config


@pytest.mark.slow
def test_codegen_and_verify(tmp_path, capsys, monkeypatch):
    monkeypatch.setenv("MPCI_CACHE_DIR", str(tmp_path / "cache"))
    assert main(["codegen", "--out", str(tmp_path)]) == 0
    assert "operations (CasADi laws): rnea" in capsys.readouterr().out
    assert main(["verify", "--out", str(tmp_path), "--samples", "20"]) == 0
    out = capsys.readouterr().out
    cfg = default_config()  # the default laws, of which CasADi's
    every, casadi = len(cfg.casadi_laws) + len(cfg.constrained_laws), len(cfg.casadi_laws)
    assert f"all {every} functions (double) agree with the reference on 20 random inputs each" in out
    assert "relaxed: joint_mpci_qp" in out  # the constrained laws, per kind of limit
    lines = out.splitlines()
    assert lines[0] == f"verify rnea (1 of {casadi}): 20 inputs"  # progress, law by law, before the table
    table = [line for line in lines if "max |C - reference|" in line]
    assert table[0].startswith("rnea          max |C - reference|: tau ") and len(table) == every


def test_bad_config_is_a_message_not_a_traceback(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("[controller]\np = 2\nm = 3\n")
    proc = subprocess.run(
        [sys.executable, "-m", "mpci_codegen", "codegen", "--config", str(bad), "--out", str(tmp_path)],
        capture_output=True,
        text=True,
        cwd=ROOT,
    )
    assert proc.returncode == 2
    assert (
        proc.stderr
        == "mpci-codegen: error: controller.p: the prediction horizon p=2 must be >= the control horizon m=3\n"
    )


def test_verify_without_codegen_says_what_to_do(tmp_path, capsys):
    assert main(["verify", "--out", str(tmp_path)]) == 2
    assert "run 'mpci-codegen codegen --config FILE --out " in capsys.readouterr().err
