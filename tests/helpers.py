"""Helpers of the test suite: paths, random inputs, a copy of a generated folder, small URDF robots."""

import os
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from mpci_codegen.errors import CompileError
from mpci_codegen.runtime.build import compiler, flags

ROOT = Path(__file__).resolve().parent.parent
#: The generated folders the tests load: the committed ones, or $MPCI_TEST_GENERATED (a fresh emission).
GENERATED = Path(os.environ.get("MPCI_TEST_GENERATED", ROOT / "generated"))


def random_inputs(rng, n, p):
    """One random joint-space input set: q in ±π, dq in ±2 rad/s, previews near q."""
    q = rng.uniform(-np.pi, np.pi, n)
    return {
        "q": q,
        "dq": rng.uniform(-2, 2, n),
        "ddq": rng.uniform(-10, 10, n),
        "qd_now": q + rng.uniform(-0.05, 0.05, n),
        "qd_preview": q[:, None] + rng.uniform(-0.1, 0.1, (n, p)),
        "z": rng.uniform(-0.01, 0.01, n),
    }


def cc(*project_flags: str) -> list[str]:
    """The host compiler's command with ``project_flags`` then ``$CFLAGS`` (``$CC``, else ``cc``), as the project's builds."""
    return [*compiler(), *flags(*project_flags)]


def require_sanitizers(tmp_path) -> None:
    """Skip unless the host compiler (:func:`cc`) builds and runs a program with ASan and UBSan."""
    try:
        command = cc("-fsanitize=address,undefined")
    except CompileError as exc:
        pytest.skip(str(exc))
    (tmp_path / "probe.c").write_text("int main(void) { return 0; }\n")
    probe = subprocess.run(
        [*command, str(tmp_path / "probe.c"), "-o", str(tmp_path / "probe")],
        capture_output=True,
        text=True,
    )
    if probe.returncode != 0 or subprocess.run([str(tmp_path / "probe")]).returncode != 0:
        pytest.skip(f"the compiler lacks the sanitizers: {probe.stderr[:200]}")


def copy_generated(dst: Path, name: str = "ur5") -> Path:
    shutil.copytree(GENERATED / name, dst / name)
    return dst / name


#: Revolute and prismatic joints about unaligned axes, with offset, rotated placements.
MIXED_ARM = """<?xml version="1.0"?>
<robot name="mixed">
  <link name="base"/>
  <link name="l1"><inertial><origin xyz="0.01 0.02 0.1" rpy="0.1 0.2 0.3"/><mass value="2.0"/>
    <inertia ixx="0.02" iyy="0.03" izz="0.01" ixy="0.001" ixz="0.002" iyz="0.003"/></inertial></link>
  <link name="l2"><inertial><origin xyz="0.0 0.05 0.2"/><mass value="1.5"/>
    <inertia ixx="0.01" iyy="0.02" izz="0.015" ixy="0" ixz="0.001" iyz="0"/></inertial></link>
  <link name="l3"><inertial><origin xyz="0.03 0 0.05"/><mass value="0.7"/>
    <inertia ixx="0.004" iyy="0.005" izz="0.006" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="l4"><inertial><origin xyz="0 0 0.02"/><mass value="0.3"/>
    <inertia ixx="0.001" iyy="0.001" izz="0.001" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="tip"/>
  <joint name="j1" type="revolute"><parent link="base"/><child link="l1"/><origin xyz="0 0 0.1"/>
    <axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="50" velocity="2"/></joint>
  <joint name="j2" type="revolute"><parent link="l1"/><child link="l2"/><origin xyz="0.05 0 0.3" rpy="0.3 -0.2 0.5"/>
    <axis xyz="0.6 0.0 0.8"/><limit lower="-3" upper="3" effort="50" velocity="2"/></joint>
  <joint name="j3" type="prismatic"><parent link="l2"/><child link="l3"/><origin xyz="0 0.1 0.25" rpy="0 1.0 0"/>
    <axis xyz="0 0.6 0.8"/><limit lower="-0.2" upper="0.2" effort="100" velocity="1"/></joint>
  <joint name="j4" type="prismatic"><parent link="l3"/><child link="l4"/><origin xyz="0 0 0.1"/>
    <axis xyz="1 0 0"/><limit lower="-0.2" upper="0.2" effort="100" velocity="1"/></joint>
  <joint name="tip_joint" type="fixed"><parent link="l4"/><child link="tip"/><origin xyz="0.02 0.03 0.05" rpy="0.4 0 0.1"/></joint>
</robot>
"""


def over_tolerance(worst: dict, precision: str = "double") -> dict:
    """The outputs of a :func:`mpci_codegen.check.verify.compare` result above the registry's tolerances.

    ``{"law.output": (difference, tolerance)}``; empty when every output agrees (NaN counts as over).
    """
    from mpci_codegen.check.verify import tolerances

    tol = tolerances(precision)
    return {
        f"{law}.{out}": (d, tol[law][out])
        for law, outs in worst.items()
        for out, d in outs.items()
        if not d <= tol[law][out]
    }
