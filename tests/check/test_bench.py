"""Instruction counts of the committed default C under callgrind: the speed targets that
cannot drift with machine load (x86-64 with glibc; times are measured by ``make bench``)."""

import platform
import shutil

import pytest
from helpers import GENERATED

from mpci_codegen.check.bench import count_instructions
from mpci_codegen.config import default_config

pytestmark = [
    pytest.mark.valgrind,
    pytest.mark.skipif(
        shutil.which("valgrind") is None or platform.machine() != "x86_64", reason="needs valgrind on x86-64"
    ),
]


@pytest.mark.parametrize(("law", "limit"), [("task_nik", 12_000), ("joint_mpci", 2_000)])
def test_instructions_per_step_at_O3(law, limit, tmp_path):
    count = count_instructions(GENERATED / "ur5", default_config(), law, tmp_path)
    assert count <= limit, f"{law}: {count:.0f} instructions per call (limit {limit})"
