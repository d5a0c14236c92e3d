"""The pipeline's layering, read from the imports and proved by importing.

The stages, in order: the core descriptions (errors, config, the law registry, the status
codes, the limits) → model → control → emit → runtime → check → sim; the command line
sits on top. A module may import its own stage and earlier ones only. Read from every
``import`` statement (function-level ones included), and checked again by importing each
stage in a fresh interpreter with the later stages made unimportable. The runtime must
also load and run a generated folder with CasADi and Pinocchio made unimportable.
"""

import ast
import json
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest
from helpers import GENERATED, ROOT

PACKAGE = ROOT / "mpci_codegen"
#: Stages in pipeline order; a module of the package top is in "core" unless listed in "top".
STAGES = ("core", "model", "control", "design", "emit", "runtime", "check", "sim", "experiments")
TOP = {"cli", "__main__", "docs_tables"}
SOURCES = {"sim": ROOT / "sim", "experiments": ROOT / "experiments"}  # installed inside the package


def _modules() -> dict[str, Path]:
    """``{dotted name: file}`` of every module of the package (sim from its top-level folder)."""
    out = {}
    for path in sorted(PACKAGE.rglob("*.py")):
        rel = path.relative_to(PACKAGE).with_suffix("")
        out[".".join(("mpci_codegen", *rel.parts)).removesuffix(".__init__")] = path
    for stage, folder in SOURCES.items():
        for path in sorted(folder.glob("*.py")):
            out[f"mpci_codegen.{stage}.{path.stem}".removesuffix(".__init__")] = path
    return out


def _stage(module: str) -> str:
    parts = module.split(".")
    if len(parts) == 1:
        return "core"
    if parts[1] in STAGES:
        return parts[1]
    return "top" if parts[1] in TOP else "core"


def _imports(module: str, path: Path, modules) -> set[str]:
    """The package modules ``module`` imports, resolved to dotted names (``from . import x`` is ``x``)."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    package = module if path.name == "__init__.py" else module.rpartition(".")[0]
    found = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found |= {a.name for a in node.names if a.name.startswith("mpci_codegen")}
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[: len(base) - node.level + 1]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            if target.startswith("mpci_codegen"):
                for a in node.names:
                    sub = f"{target}.{a.name}"
                    found.add(sub if sub in modules else target)
    return found


MODULES = _modules()
GRAPH = {
    mod: {imp for imp in _imports(mod, path, MODULES) if imp in MODULES and imp != mod} for mod, path in MODULES.items()
}


def test_every_module_is_in_a_stage():
    assert {_stage(m) for m in MODULES} == {*STAGES, "top"}


def test_no_module_imports_a_later_stage():
    order = {s: i for i, s in enumerate(STAGES)}
    wrong = []
    for mod, deps in GRAPH.items():
        own = _stage(mod)
        if own == "top":
            continue
        for dep in deps:
            if _stage(dep) == "top" or order[_stage(dep)] > order[own]:
                wrong.append(f"{mod} ({own}) imports {dep} ({_stage(dep)})")
    assert not wrong, "\n".join(wrong)


def test_no_import_cycle():
    state: dict[str, int] = {}
    cycles = []

    def visit(mod, stack):
        state[mod] = 1
        for dep in sorted(GRAPH[mod]):
            if state.get(dep) == 1:
                cycles.append(" -> ".join([*stack[stack.index(dep) :], dep]))
            elif dep not in state:
                visit(dep, [*stack, dep])
        state[mod] = 2

    for mod in sorted(GRAPH):
        if mod not in state:
            visit(mod, [mod])
    assert not cycles, "\n".join(cycles)


_BLOCKER = """
import importlib.abc, sys
BLOCKED = {blocked!r}
class Blocker(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path=None, target=None):
        if any(name == b or name.startswith(b + ".") for b in BLOCKED):
            raise ImportError(f"blocked by the test: {{name}}")
        return None
sys.meta_path.insert(0, Blocker())
"""


def _run(code: str, blocked: list[str]) -> subprocess.CompletedProcess:
    script = textwrap.dedent(_BLOCKER.format(blocked=blocked)) + textwrap.dedent(code)
    return subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, cwd=ROOT, timeout=300)


@pytest.mark.parametrize("stage", STAGES)
def test_each_stage_imports_with_the_later_ones_unimportable(stage):
    later = STAGES[STAGES.index(stage) + 1 :]
    blocked = [f"mpci_codegen.{s}" for s in later] + ["mpci_codegen.cli"]
    mods = [m for m in MODULES if _stage(m) == stage]
    proc = _run(f"import importlib\nfor m in {mods!r}:\n    importlib.import_module(m)\n", blocked)
    assert proc.returncode == 0, proc.stderr[-3000:]


@pytest.mark.slow  # over a second: the full suite runs it, the one-minute loop does not
def test_runtime_runs_a_generated_folder_without_casadi_or_pinocchio(tmp_path):
    code = f"""
    import os, json, sys
    os.environ["MPCI_CACHE_DIR"] = {str(tmp_path)!r}
    import numpy as np
    from mpci_codegen.runtime import GeneratedLibrary, StatefulJointMPCI, StatefulTaskNIK
    lib = GeneratedLibrary({str(GENERATED / "ur5")!r})
    q = np.array([0.2, -1.2, 1.5, -0.5, 1.2, 0.3])
    tau = lib.rnea(q, np.zeros(6), np.zeros(6))
    ctrl = StatefulJointMPCI(lib)
    step = ctrl.step(q, np.zeros(6), q, np.tile(q[:, None], (1, lib.p)))
    nik = StatefulTaskNIK(lib)
    T = lib.fk(q)
    nik_tau = nik.step(q, np.zeros(6), np.hstack([T] * lib.p))
    heavy = sorted(m for m in sys.modules if m.split(".")[0] in ("casadi", "pinocchio", "mujoco"))
    print(json.dumps({{"tau": tau.tolist(), "step": step.tolist(), "nik": nik_tau.tolist(), "heavy": heavy}}))
    """
    proc = _run(code, ["casadi", "pinocchio", "mujoco"])
    assert proc.returncode == 0, proc.stderr[-3000:]
    out = json.loads(proc.stdout.strip().splitlines()[-1])
    assert out["heavy"] == []
    assert all(np.isfinite(out[k]).all() for k in ("tau", "step", "nik"))
