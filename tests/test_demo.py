"""``make demo`` writes its reports into the untracked demo/, never into the committed results/.

Read from ``make -n demo`` (the commands make would run, none of them run): every ``--out`` and
``--results`` of its commands names demo/ (or generated/ for the C), and no docs are re-rendered.
"""

from __future__ import annotations

import re
import shutil
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

pytestmark = pytest.mark.skipif(shutil.which("make") is None, reason="needs make")


def _dry_run(*args: str) -> str:
    done = subprocess.run(["make", "-n", *args], cwd=ROOT, capture_output=True, text=True, check=True)
    return done.stdout


def _folders(text: str) -> dict[str, set[str]]:
    """``{option: folders}`` of the ``--out`` and ``--results`` options in ``text``."""
    found: dict[str, set[str]] = {"--out": set(), "--results": set()}
    for option, folder in re.findall(r"(--out|--results) (\S+)", text):
        found[option].add(folder)
    return found


def test_demo_writes_nowhere_under_results():
    text = _dry_run("demo")
    folders = _folders(text)
    assert folders == {"--out": {"generated", "demo"}, "--results": {"demo"}}
    for module in ("paper", "integral_study", "constrained_runs"):
        assert f"mpci_codegen.experiments.{module} --out demo" in text
    assert "docs_tables" not in text
    assert not re.search(r"(^|\s)results/", text.replace("results: demo/", ""))


def test_experiments_still_refresh_results_and_docs():
    text = _dry_run("experiments")
    assert _folders(text)["--out"] == {"results"}
    assert 'if [ "results" = results ]; then make --no-print-directory docs; fi' in text.replace("$(MAKE)", "make")


def test_demo_folder_is_ignored():
    assert "demo/" in (ROOT / ".gitignore").read_text(encoding="utf-8").splitlines()
