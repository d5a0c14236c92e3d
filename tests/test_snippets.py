"""Every code block of the README and docs/ runs in a test, as written: a snippet that fails is a failing test.

The blocks are collected from README.md, docs/**/*.md, sim/README.md and experiments/README.md; each is
its own test, ``page:line`` (the line of its opening fence), by its fence's language:

- ``python``: run as written, the blocks of a page in order in one fresh namespace per page (a later
  block uses the names of earlier ones, like a reader following the page), from the repository root,
  with the committed ``generated/`` folders compiled into a private cache (``MPCI_CACHE_DIR``) and
  MuJoCo offscreen (``MUJOCO_GL=osmesa``). Running one block runs its page's earlier blocks first.
- ``c``: compiled with ``-std=c99 -Wall -Wextra -Werror`` against ``generated/ur5``. A block with a
  function body is a translation unit, compiled as it is; any other is a fragment, completed as a
  function whose parameters are the documented variables it uses (``q``, ``dq``, ``qd_now``,
  ``qd_preview``, ``T_now``, ``T_preview``, ``tau``, ``limits``, ``j``: :data:`C_VARIABLES`), with its own
  ``#include`` lines or else every header of the folder, and ending by reading the variables it
  declares (the code a fragment leaves out would). ``NAME`` in a fragment stands for each raw
  function of ``mpci_ur5.h``: the block declares the calling convention they all have.
- ``toml``: parsed with tomllib; a configuration, or a part of one (its tables merged over the
  shipped ``ur5.toml``'s; a ``[robot]`` that names a model replaces the UR5's), is validated by ``ControllerConfig.from_dict``; a ``[mismatch]`` plant
  file by ``sim.simulate.mismatch_from``; a ``[loop]`` file by ``sim.robot_loop.loop_from``.
- ``sh`` and ``console`` (the ``$`` lines of a transcript): each command is checked, not run (they
  take minutes): a ``make`` target exists in its Makefile, a ``python -m`` module exists and its
  arguments parse with the module's own argparse parser, an ``mpci-codegen`` subcommand and its
  flags parse with the command line's parser (in a usage line with ``[...]``, each flag exists).
- no language: text (output, formulas, file listings), not run; a transcript with ``$`` lines must
  be a ``console`` block, so that its commands are checked.

A block is left out only by a visible marker on the line before its fence,
``<!-- snippet: no-run (the reason) -->``; the test is then skipped with that reason.
"""

from __future__ import annotations

import argparse
import contextlib
import copy
import io
import os
import re
import runpy
import shlex
import subprocess
import sys
import tomllib
from dataclasses import dataclass
from importlib.util import find_spec
from pathlib import Path

import pytest
from helpers import ROOT

from mpci_codegen.config import SECTIONS, ControllerConfig

#: The pages whose blocks a reader runs.
PAGES = [
    ROOT / "README.md",
    *sorted((ROOT / "docs").rglob("*.md")),
    ROOT / "sim" / "README.md",
    ROOT / "experiments" / "README.md",
]
LANGUAGES = ("python", "c", "toml", "sh", "console", "")
FENCE = re.compile(r"^(```+|~~~+)\s*([^\s`]*)\s*$")
MARKER = re.compile(r"^\s*<!--\s*snippet:")
NO_RUN = re.compile(r"^<!--\s*snippet:\s*no-run\s*\((?P<reason>[^()]*\S[^()]*)\)\s*-->$")
#: Blocks over about 2 s, by page and a line of theirs: in the slow suite.
SLOW = {("docs/gains.md", "proposal = propose(GainSpec.for_config("): "the gains rule's search, about 2.3 s"}
#: The C folder the blocks are compiled against, and its raw header (the functions ``NAME`` stands for).
C_FOLDER = ROOT / "generated" / "ur5"
C_FLAGS = ["-std=c99", "-Wall", "-Wextra", "-Werror"]
#: The variables a C fragment may use without declaring them, as the docs describe them.
C_VARIABLES = {
    "q": "const casadi_real q[MPCI_UR5_N]",  # rad
    "dq": "const casadi_real dq[MPCI_UR5_N]",  # rad/s
    "qd_now": "const casadi_real qd_now[MPCI_UR5_N]",  # θd(k) [rad]
    "qd_preview": "const casadi_real qd_preview[MPCI_UR5_N * MPCI_UR5_P]",  # θd(k+1) … θd(k+p) [rad]
    "T_now": "const casadi_real T_now[16]",  # T_d(k), column-major
    "T_preview": "const casadi_real T_preview[16 * MPCI_UR5_P]",  # T_d(k+1) … T_d(k+p)
    "tau": "casadi_real tau[MPCI_UR5_N]",  # N·m
    "limits": "casadi_real limits[7 * MPCI_UR5_N]",  # columns q_min, q_max, v_max, a_max, tau_max, j_max, tau_rate_max
    "j": "int j",  # a joint's index
}
C_KEYWORDS = {"return", "else", "case", "goto"}


@dataclass(frozen=True)
class Block:
    """One fenced code block: its page (relative to the root), the line of its fence, language and text."""

    page: str
    line: int
    lang: str
    text: str
    no_run: str | None = None  # the reason given by the page's marker

    @property
    def id(self) -> str:
        return f"{self.page}:{self.line}"


def page_blocks(path: Path, root: Path = ROOT) -> list[Block]:
    """The fenced blocks of one page, with the no-run marker of each (the line before its fence)."""
    page = path.relative_to(root).as_posix()
    lines = path.read_text(encoding="utf-8").split("\n")
    found, i = [], 0
    while i < len(lines):
        m = FENCE.match(lines[i].strip())
        if not m:
            i += 1
            continue
        end = next(k for k in range(i + 1, len(lines)) if lines[k].strip().startswith(m.group(1)))
        before = next((lines[k].strip() for k in range(i - 1, -1, -1) if lines[k].strip()), "")
        marker = NO_RUN.match(before)
        text = "\n".join(lines[i + 1 : end]) + "\n"
        found.append(Block(page, i + 1, m.group(2), text, marker.group("reason") if marker else None))
        i = end + 1
    return found


BLOCKS = [b for path in PAGES for b in page_blocks(path)]


def _params(lang: str) -> list:
    """The blocks of one language as pytest parameters: id ``page:line``, skipped where marked no-run."""
    params = []
    for b in BLOCKS:
        if b.lang != lang:
            continue
        marks = [pytest.mark.skip(reason=f"no-run in {b.page}: {b.no_run}")] if b.no_run else []
        if any(b.page == page and line in b.text for page, line in SLOW):
            marks.append(pytest.mark.slow)
        params.append(pytest.param(b, id=b.id, marks=marks))
    return params


# --- the pages' blocks and markers ---------------------------------------------------------------


def test_every_block_has_a_language_the_collector_knows():
    unknown = [f"{b.id} ```{b.lang}" for b in BLOCKS if b.lang not in LANGUAGES]
    assert unknown == [], f"blocks of a language no test runs: {unknown}; use one of {LANGUAGES}"


def test_a_transcript_is_a_console_block():
    """A block without a language is text; one with ``$`` command lines must say ``console``."""
    plain = [b.id for b in BLOCKS if b.lang == "" and any(s.startswith("$ ") for s in b.text.split("\n"))]
    assert plain == [], f"transcripts without a language (write ```console, so their commands are checked): {plain}"


def marker_problems(path: Path, root: Path = ROOT) -> list[str]:
    """The ``<!-- snippet: ... -->`` lines of a page without a reason, or not right before a block."""
    page = path.relative_to(root).as_posix()
    fences = {b.line for b in page_blocks(path, root)}
    lines = path.read_text(encoding="utf-8").split("\n")
    bad = []
    for k, line in enumerate(lines):
        if not MARKER.search(line):
            continue
        following = next((n for n in range(k + 1, len(lines)) if lines[n].strip()), None)
        if not NO_RUN.match(line.strip()):
            bad.append(f"{page}:{k + 1}: write <!-- snippet: no-run (the reason) -->")
        elif following is None or following + 1 not in fences:
            bad.append(f"{page}:{k + 1}: the marker must stand right before a code block")
    return bad


def test_every_snippet_marker_gives_a_reason_and_stands_before_a_block():
    assert [problem for path in PAGES for problem in marker_problems(path)] == []


def test_a_no_run_marker_skips_its_block_with_the_reason_and_no_other(tmp_path):
    page = tmp_path / "page.md"
    marked = "<!-- snippet: no-run (takes minutes) -->\n\n```sh\nmake demo\n```\n"
    page.write_text(f"{marked}\n```python\nx = 1\n```\n<!-- snippet: no-run -->\n\n<!-- snippet: no-run (x) -->\n")
    assert [(b.line, b.lang, b.no_run) for b in page_blocks(page, tmp_path)] == [
        (3, "sh", "takes minutes"),
        (7, "python", None),
    ]
    assert marker_problems(page, tmp_path) == [
        "page.md:10: write <!-- snippet: no-run (the reason) -->",
        "page.md:12: the marker must stand right before a code block",
    ]


def test_the_collector_finds_the_pages_blocks():
    langs = {b.lang for b in BLOCKS}
    assert {"python", "c", "toml", "sh", "console"} <= langs
    for page, line in SLOW:
        assert any(b.page == page and line in b.text for b in BLOCKS), f"SLOW names no block: {page}: {line}"


# --- python ----------------------------------------------------------------------------------------

#: Per page: the namespace its blocks share and the ids of the blocks run in it so far.
_NAMESPACES: dict[str, tuple[dict, list[str]]] = {}


def _run_python(block: Block) -> None:
    """Run one block in its page's namespace, its line numbers those of the page."""
    source = "\n" * block.line + block.text
    exec(compile(source, block.page, "exec"), _NAMESPACES[block.page][0])  # noqa: S102


@pytest.mark.parametrize("block", _params("python"))
def test_python_block(block, cache, monkeypatch):
    monkeypatch.chdir(ROOT)
    monkeypatch.setenv("MPCI_CACHE_DIR", str(cache))
    monkeypatch.setenv("MUJOCO_GL", "osmesa")
    namespace, done = _NAMESPACES.setdefault(block.page, ({"__name__": "__snippet__"}, []))
    earlier = [b for b in BLOCKS if b.page == block.page and b.lang == "python" and b.line < block.line]
    for b in earlier:
        if b.id in done or b.no_run:
            continue
        try:
            _run_python(b)
        except Exception as exc:  # noqa: BLE001
            pytest.fail(f"an earlier block of the page, {b.id}, fails: {exc!r}")
        done.append(b.id)
    _run_python(block)
    done.append(block.id)


# --- C ---------------------------------------------------------------------------------------------


def _compile(source: str, tmp_path: Path, defines: tuple[str, ...] = ()) -> None:
    """Compile one C file against the generated folder; the compiler's messages on failure."""
    path = tmp_path / "snippet.c"
    path.write_text(source, encoding="utf-8")
    cc = shlex.split(os.environ.get("CC") or "cc")
    cmd = [*cc, *C_FLAGS, *defines, f"-I{C_FOLDER}", "-c", str(path), "-o", str(tmp_path / "snippet.o")]
    done = subprocess.run(cmd, capture_output=True, text=True)
    assert done.returncode == 0, f"{' '.join(cmd)}\n{source}\n{done.stderr}"


def _declared(code: str) -> list[str]:
    """The variables a fragment declares (``type name`` or ``type name[...]``, then ``=`` or ``;``)."""
    names = re.findall(
        r"^\s*(?:(?:static|const)\s+)*([A-Za-z_]\w*)\s*[\s*]\s*\**([A-Za-z_]\w*)\s*(?:\[[^\]]*\]\s*)*[=;]", code, re.M
    )
    return [name for kind, name in names if kind not in C_KEYWORDS]


def complete_fragment(text: str) -> str:
    """A C fragment as a function: the documented variables it uses as parameters, its declared ones read."""
    includes = [s for s in text.split("\n") if s.startswith("#include")]
    body = "\n".join(s for s in text.split("\n") if not s.startswith("#include"))
    if not includes:
        includes = [f'#include "{h.name}"' for h in sorted(C_FOLDER.glob("mpci_ur5*.h"))]
    declared = _declared(body)
    used = [v for v in C_VARIABLES if v not in declared and re.search(rf"\b{v}\b", body)]
    params = ", ".join(C_VARIABLES[v] for v in used) or "void"
    reads = "".join(f"  (void){name};\n" for name in declared)
    return "\n".join(includes) + f"\n\nvoid snippet({params}) {{\n{body}\n{reads}}}\n"


def raw_functions() -> list[str]:
    """The raw laws of ``mpci_ur5.h``: the functions of CasADi's calling convention."""
    header = (C_FOLDER / "mpci_ur5.h").read_text(encoding="utf-8")
    return re.findall(r"^int (\w+)\(const casadi_real\*\* arg", header, re.M)


@pytest.mark.parametrize("block", _params("c"))
def test_c_block(block, tmp_path):
    if re.search(r"\)\s*\{", block.text):  # a function body: a translation unit
        _compile(block.text, tmp_path)
        return
    source = complete_fragment(block.text)
    if not re.search(r"\bNAME\b", block.text):
        _compile(source, tmp_path)
        return
    names = raw_functions()
    assert len(names) >= 6, names
    for name in names:
        _compile(source, tmp_path, (f"-DNAME={name}",))


# --- TOML ------------------------------------------------------------------------------------------


@pytest.mark.parametrize("block", _params("toml"))
def test_toml_block(block, tmp_path):
    from mpci_codegen.sim.simulate import mismatch_from  # imports MuJoCo: only where a plant is read

    data = tomllib.loads(block.text)
    assert data, f"{block.id}: an empty TOML block"
    if set(data) == {"mismatch"}:  # a plant file of mpci-codegen simulate
        path = tmp_path / "plant.toml"
        path.write_text(block.text, encoding="utf-8")
        name, mismatch = mismatch_from(path)
        assert name == "plant" and all(mismatch.__dict__[k] == pytest.approx(v) for k, v in data["mismatch"].items())
        return
    if set(data) == {"loop"}:  # a robot's loop of mpci-codegen simulate --loop
        from mpci_codegen.sim.robot_loop import loop_from

        path = tmp_path / "loop.toml"
        path.write_text(block.text, encoding="utf-8")
        _, loop = loop_from(path)
        keys = {k: v for k, v in data["loop"].items() if k != "preset"}
        assert all(getattr(loop, k) == pytest.approx(v) for k, v in keys.items())
        return
    assert set(data) <= set(SECTIONS), f"{block.id}: neither a configuration nor a [mismatch] table: {sorted(data)}"
    shipped = tomllib.loads((ROOT / "mpci_codegen" / "configs" / "ur5.toml").read_text(encoding="utf-8"))
    merged = copy.deepcopy(shipped)
    for table, keys in data.items():
        if table == "robot" and {"name", "urdf", "mjcf"} & set(keys):  # another robot: its table whole
            merged[table] = {}
        merged.setdefault(table, {}).update(keys)
    cfg = ControllerConfig.from_dict(merged, where=block.id)
    for table, keys in data.items():  # what the block sets is what the configuration holds
        plain = cfg.to_dict()[table]
        for key, value in keys.items():
            if key == "laws":  # kept in the registry's order
                assert sorted(plain[key]) == sorted(value), f"{block.id}: {table}.{key}"
            else:
                assert plain[key] == value, f"{block.id}: {table}.{key}"


# --- sh and console --------------------------------------------------------------------------------


def commands(block: Block) -> list[list[str]]:
    """The commands of a block: ``sh``'s lines, or the ``$`` lines of a ``console`` transcript, as words.

    Continued lines (``\\``) are joined, comments dropped, and ``&&``, ``;`` and ``|`` split commands.
    """
    lines = block.text.split("\n")
    if block.lang == "console":
        lines = [s[2:] for s in lines if s.startswith("$ ")]
    text = re.sub(r"\\\n\s*", " ", "\n".join(lines))
    found = []
    for line in text.split("\n"):
        words = shlex.split(line, comments=True)
        usage = any(w.startswith("[") for w in words)  # a usage line: its | separates alternatives
        current: list[str] = []
        for word in [*words, ";"]:
            if word in ("&&", ";", "||") or (word == "|" and not usage):
                if current:
                    found.append(current)
                current = []
            else:
                current.append(word)
    return found


def make_targets(makefile: Path) -> list[str]:
    """The rule targets of a Makefile in order (``name other: ...`` lines, not variable assignments)."""
    targets = []
    for line in makefile.read_text(encoding="utf-8").split("\n"):
        m = re.match(r"^([A-Za-z0-9_.$()/%-][^:=#\t]*?)\s*::?(?!=)", line)
        if m:
            targets += [t for t in m.group(1).split() if t not in targets]
    return targets


class _Parsed(Exception):
    """Raised by the patched parser: the parser a command uses, and whether it accepted the arguments."""

    def __init__(self, parser: argparse.ArgumentParser):
        super().__init__(parser.prog)
        self.parser = parser


def _parser(label: str, run, argv: list[str], parse: bool) -> argparse.ArgumentParser:
    """The parser ``run(argv)`` parses its arguments with, stopped there: nothing else runs.

    With ``parse``, the parser parses ``argv`` first, and a refusal fails the test with its message.
    """
    original = argparse.ArgumentParser.parse_args

    def stop(self, args=None, namespace=None):
        if parse:
            original(self, args, namespace)
        raise _Parsed(self)

    err = io.StringIO()
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(argparse.ArgumentParser, "parse_args", stop)
        try:
            with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
                run(argv)
        except _Parsed as parsed:
            return parsed.parser
        except SystemExit as exc:
            pytest.fail(f"{label} {' '.join(argv)}: refused (exit {exc.code}): {err.getvalue()}")
    pytest.fail(f"{label} {' '.join(argv)}: not parsed with argparse, so it cannot be checked without running it")


def _check_arguments(label: str, run, words: list[str]) -> None:
    """The arguments parse with the command's own parser; in a usage line (``[--a A | --b B]``), each flag exists."""
    if not any(w.startswith("[") for w in words):
        _parser(label, run, words, parse=True)
        return
    parser = _parser(label, run, words, parse=False)
    for word in words:  # the subcommand's parser
        sub = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
        if sub and word in sub[0].choices:
            parser = sub[0].choices[word]
    flags = [w.strip("[]|").split("=")[0] for w in words if w.strip("[]|").startswith("-")]
    unknown = [f for f in flags if f not in parser._option_string_actions]
    assert unknown == [], f"{label}: flags the command does not take: {unknown}"


def _check_make(words: list[str]) -> None:
    folder, rest = ROOT, list(words[1:])
    if rest[:1] == ["-C"]:
        folder, rest = ROOT / rest[1], rest[2:]
    targets = make_targets(folder / "Makefile")
    default = [t for t in targets if not t.startswith((".", "$"))][:1]  # make's first target
    wanted = [w for w in rest if not w.startswith("-") and "=" not in w] or default
    missing = [t for t in wanted if t not in targets]
    assert missing == [], f"make {' '.join(words[1:])}: no such target in {folder / 'Makefile'}: {missing}"


def _check_command(words: list[str]) -> None:
    """One command: a make target, a python -m module with its arguments, or mpci-codegen's."""
    program = words[0]
    if program == "make":
        _check_make(words)
    elif program == "mpci-codegen":
        from mpci_codegen.cli import main

        _check_arguments("mpci-codegen", main, words[1:])
    elif re.fullmatch(r"(\S*/)?python3?(\.\d+)?", program) and words[1:2] == ["-m"]:
        module = words[2]
        spec = find_spec(module)
        assert spec is not None, f"python -m {module}: no such module"
        if module == "mpci_codegen":  # the command line
            _check_command(["mpci-codegen", *words[3:]])
            return
        if module in ("pytest", "ruff", "pip"):
            return
        source = Path(spec.origin).read_text(encoding="utf-8")
        assert "ArgumentParser(" in source, (
            f"python -m {module}: no argparse parser, so its arguments cannot be checked"
        )

        def run(argv, module=module):
            with pytest.MonkeyPatch.context() as mp:
                mp.setattr(sys, "argv", [module, *argv])
                runpy.run_module(module, run_name="__main__", alter_sys=True)

        _check_arguments(f"python -m {module}", run, words[3:])
    else:
        pytest.fail(f"{' '.join(words)}: the test knows make, python -m and mpci-codegen commands only")


@pytest.mark.parametrize("block", _params("sh") + _params("console"))
def test_shell_block(block):
    """The block's commands name existing targets, modules, subcommands and flags; they are not run."""
    found = commands(block)
    assert found, f"{block.id}: no command"
    for words in found:
        _check_command(words)


# --- the checks themselves fail where they should --------------------------------------------------


@pytest.mark.parametrize(
    "words",
    [
        ["make", "no-such-target"],
        ["make", "-C", "generated/ur5", "flash"],
        ["mpci-codegen", "gain"],
        ["mpci-codegen", "gains", "--settle", "1"],
        ["mpci-codegen", "gains", "--settling-time", "1", "--bandwidth", "2"],
        ["mpci-codegen", "gains", "[--settling-time", "S", "|", "--bandwith", "HZ]"],
        ["mpci-codegen", "simulate", "--plant"],
        ["python", "-m", "mpci_codegen.sim.no_such_module"],
        ["python", "-m", "mpci_codegen.sim.task_line", "--config", "a.toml", "--legs", "two"],
    ],
    ids=" ".join,
)
def test_a_command_that_would_fail_fails_the_check(words):
    with pytest.raises((AssertionError, pytest.fail.Exception)):
        _check_command(words)


def test_a_fragment_is_completed_with_the_variables_it_uses_and_reads_those_it_declares(tmp_path):
    text = '#include "mpci_ur5.h"\ncasadi_real e = qd_now[j] - q[j];\n'
    source = complete_fragment(text)
    head = "void snippet(const casadi_real q[MPCI_UR5_N], const casadi_real qd_now[MPCI_UR5_N], int j) {"
    assert source.split("\n")[:3] == ['#include "mpci_ur5.h"', "", head]
    assert "  (void)e;\n}" in source
    _compile(source, tmp_path)
    with pytest.raises(AssertionError, match="undeclared"):  # a name the docs do not describe
        _compile(complete_fragment("tau[0] = w[0];\n"), tmp_path)
