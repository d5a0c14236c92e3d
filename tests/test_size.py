"""The house rules of size: functions of at most 80 lines, Python and C, modules of about 600 at most.

Python: every function and method of ``mpci_codegen/``, ``sim/`` and ``experiments/``, read
from the syntax tree (its decorators and docstring included). C: every function defined in
``templates/`` (from its first line at column 0 to its closing ``}`` at column 0), the
firmware's and the bench harnesses' too. A module of ``mpci_codegen/``, ``sim/`` or
``experiments/`` above 600 lines fails as well.
"""

import ast
import re
from pathlib import Path

import pytest
from helpers import ROOT

FUNCTION_LINES = 80
MODULE_LINES = 600
SOURCES = [ROOT / "mpci_codegen", ROOT / "sim", ROOT / "experiments"]
_C_HEAD = re.compile(r"^(?!typedef|struct|enum|union)[A-Za-z_$][^;=]*\(")  # at column 0, a name then "("


def _python_files() -> list[Path]:
    return sorted(p for folder in SOURCES for p in folder.rglob("*.py"))


def python_functions(path: Path) -> list[tuple[str, int]]:
    """``(qualified name, lines)`` of every function of a Python file."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    out = []

    def visit(node, prefix=""):
        for child in ast.iter_child_nodes(node):
            if isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef)):
                start = min([child.lineno, *(d.lineno for d in child.decorator_list)])
                out.append((prefix + child.name, child.end_lineno - start + 1))
                visit(child, prefix + child.name + ".")
            elif isinstance(child, ast.ClassDef):
                visit(child, prefix + child.name + ".")

    visit(tree)
    return out


def c_functions(text: str) -> list[tuple[str, int]]:
    """``(first line, lines)`` of every C function defined in a template's text."""
    lines = text.split("\n")
    out, start = [], None
    for i, line in enumerate(lines):
        if start is None and _C_HEAD.match(line) and "(" in line:
            j = i
            while j < len(lines) and "{" not in lines[j] and ";" not in lines[j]:
                j += 1
            if j < len(lines) and "{" in lines[j]:
                start = i
        elif start is not None and line.startswith("}"):
            out.append((lines[start].strip(), i - start + 1))
            start = None
    return out


def test_the_c_reader_finds_functions():
    text = "static int f(int a,\n    int b) {\n  return a;\n}\n/* x */\nint g(void) {\n  int x;\n\n  return 0;\n}\n"
    assert c_functions(text) == [("static int f(int a,", 4), ("int g(void) {", 5)]


@pytest.mark.parametrize("path", _python_files(), ids=lambda p: str(p.relative_to(ROOT)))
def test_python_functions_are_short(path):
    long = [f"{name}: {n} lines" for name, n in python_functions(path) if n > FUNCTION_LINES]
    assert not long, f"{path.relative_to(ROOT)}: " + "; ".join(long)


@pytest.mark.parametrize("path", _python_files(), ids=lambda p: str(p.relative_to(ROOT)))
def test_python_modules_are_small(path):
    assert len(path.read_text(encoding="utf-8").splitlines()) <= MODULE_LINES


@pytest.mark.parametrize(
    "path", sorted((ROOT / "templates").rglob("*.in")), ids=lambda p: str(p.relative_to(ROOT / "templates"))
)
def test_c_functions_of_the_templates_are_short(path):
    long = [f"{head} ({n} lines)" for head, n in c_functions(path.read_text(encoding="utf-8")) if n > FUNCTION_LINES]
    assert not long, f"templates/{path.relative_to(ROOT / 'templates')}: " + "; ".join(long)
