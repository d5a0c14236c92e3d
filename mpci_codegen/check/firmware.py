"""Build the generated example for Cortex-M, run it under QEMU, and measure it.

The generated folder's own ``Makefile`` does the building (``make firmware``: the example
program, the controller and the start-up for QEMU's mps2 boards, with
``arm-none-eabi-gcc``, newlib and semihosting); this module drives it from a copy of the
folder, runs ``make run-qemu``, parses the printed torques, and reads code size and stack use
per law from the objects: their sections and relocations (``readelf``; the objects are built
with ``-ffunction-sections -fdata-sections``), ``-fstack-usage``'s frames and ``size``.
The cross compiler is the Makefile's (``$(CROSS)gcc``, ``arm-none-eabi-gcc``, with its
``FW_CFLAGS``): ``$CC`` and ``$CFLAGS`` name the host compiler
(:func:`mpci_codegen.runtime.build.compiler`) and do not reach it; the host example of
:func:`run_host` (``make run``) takes them by make's rules (an environment ``CFLAGS`` replaces
the Makefile's).

    python -m mpci_codegen.check.firmware [--out results] [generated/ur5 generated/ur5_f32]
"""

from __future__ import annotations

import re
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

from ..errors import CompileError
from ..runtime.metadata import load_metadata

__all__ = [
    "tools_missing",
    "build",
    "run_qemu",
    "run_host",
    "parse_rows",
    "sizes",
    "measure",
    "markdown",
    "report",
    "main",
]

TOOLS = ("arm-none-eabi-gcc", "arm-none-eabi-readelf", "arm-none-eabi-size", "qemu-system-arm", "make")


def tools_missing() -> list[str]:
    """The tools of :data:`TOOLS` not on ``PATH``."""
    return [t for t in TOOLS if shutil.which(t) is None]


def _make(folder: Path, *targets: str, timeout: float = 600) -> str:
    proc = subprocess.run(
        ["make", "--no-print-directory", "-C", str(folder), *targets], capture_output=True, text=True, timeout=timeout
    )
    if proc.returncode != 0:
        raise CompileError(f"make {' '.join(targets)} failed in {folder}", (proc.stdout + proc.stderr).strip())
    return proc.stdout


def build(generated: str | Path, workdir: str | Path) -> Path:
    """Copy a generated folder into ``workdir`` and ``make firmware`` there; returns the copy."""
    src = Path(generated)
    dst = Path(workdir) / src.name
    if dst.exists():
        shutil.rmtree(dst)
    shutil.copytree(src, dst)
    _make(dst, "firmware")
    return dst


def run_qemu(folder: Path, timeout: float = 120) -> str:
    """``make run-qemu`` in a built folder: the example's output (semihosting stdout)."""
    out = _make(folder, "run-qemu", timeout=timeout)
    return "\n".join(line for line in out.splitlines() if not line.startswith(("qemu-system-arm", "  -semihosting")))


def run_host(folder: Path) -> str:
    """``make run`` in a folder: the host example's output."""
    out = _make(folder, "run")
    return "\n".join(line for line in out.splitlines() if _ROW.match(line))


def parse_rows(text: str) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """``{name: (status per step, values per step)}`` from the example's output lines.

    Every line ``<name> <step> <status> <values...>``: the stateful laws' torques (``<law>``),
    and for the constrained laws also ``<law>_info`` (active kinds, iterations, limited,
    relaxed and saturated joints), ``<law>_raw`` (the stateless function's torques),
    ``<law>_raw_<output>`` and ``<law>_raw_info`` (its iterations).
    """
    rows: dict[str, tuple[list, list]] = {}
    for line in text.splitlines():
        parts = line.split()
        if len(parts) < 4 or not _ROW.match(line):
            continue
        status, values = rows.setdefault(parts[0], ([], []))
        status.append(int(parts[2]))
        values.append([float(x) for x in parts[3:]])
    return {name: (np.array(s), np.array(v)) for name, (s, v) in rows.items()}


_ROW = re.compile(r"^[a-z][a-z0-9_]* \d+ -?\d+( \S+)+$")
_CALLS = {"R_ARM_THM_CALL", "R_ARM_CALL", "R_ARM_THM_JUMP24", "R_ARM_JUMP24", "R_ARM_THM_JUMP19", "R_ARM_PC24"}
_API = ("", "_init", "_set_limits", "_set_torque_limit", "_step", "_ctrl_size")


def _readelf(obj: Path, flag: str) -> str:
    return subprocess.run(
        ["arm-none-eabi-readelf", flag, "-W", str(obj)], capture_output=True, text=True, check=True
    ).stdout


class _Graph:
    """The sections of some objects (built with ``-ffunction-sections -fdata-sections``) and who refers to whom.

    A node is ``(object, section)``; its edges are the relocations of its code: calls (for the
    stack) and every reference, calls and constants (for the code a firmware keeps). Frames come
    from each object's ``-fstack-usage`` file; functions of libc and libm are not in the objects
    and count 0.
    """

    def __init__(self, objects: list[Path]):
        self.size: dict[tuple[str, str], int] = {}
        self.frame: dict[tuple[str, str], int] = {}
        self.calls: dict[tuple[str, str], set] = {}
        self.refs: dict[tuple[str, str], set] = {}
        self.globals: dict[str, tuple[str, str]] = {}
        local: dict[str, dict[str, tuple[str, str]]] = {}
        funcs: dict[str, list[tuple[str, tuple[str, str]]]] = {}
        for obj in objects:
            o, names = obj.name, {}
            for line in _readelf(obj, "-S").splitlines():
                m = re.match(r"^\s*\[\s*(\d+)\]\s+(\S+)\s+\S+\s+[0-9a-f]+\s+[0-9a-f]+\s+([0-9a-f]+)", line)
                if m and int(m.group(1)) > 0:
                    names[m.group(1)] = m.group(2)
                    if m.group(2).startswith((".text", ".rodata")):
                        self.size[(o, m.group(2))] = int(m.group(3), 16)
            local[o], funcs[o] = {}, []
            for line in _readelf(obj, "-s").splitlines():
                parts = line.split()
                if len(parts) != 8 or not parts[0].endswith(":") or parts[6] not in names:
                    continue
                node = (o, names[parts[6]])
                local[o][parts[7]] = node
                if parts[4] == "GLOBAL":
                    self.globals[parts[7]] = node
                if parts[3] == "FUNC":
                    funcs[o].append((parts[7], node))
            su = obj.with_suffix(".su")
            for line in su.read_text().splitlines() if su.exists() else []:
                where, size, _ = line.split("\t")
                name = where.rsplit(":", 1)[-1]
                for fn, node in funcs[o]:
                    if fn == name or fn.startswith(name + "."):
                        self.frame[node] = max(self.frame.get(node, 0), int(size))
        for obj in objects:
            o, section = obj.name, None
            for line in _readelf(obj, "-r").splitlines():
                m = re.match(r"^Relocation section '\.rela?(\S+)'", line)
                if m:
                    section = (o, m.group(1))
                    continue
                parts = line.split()
                if section is None or len(parts) < 5 or not parts[2].startswith("R_"):
                    continue
                sym = parts[4]
                target = (o, sym) if (o, sym) in self.size else local[o].get(sym) or self.globals.get(sym)
                if target is None or target not in self.size or target == section:
                    continue  # libc, libm
                self.refs.setdefault(section, set()).add(target)
                if parts[2] in _CALLS:
                    self.calls.setdefault(section, set()).add(target)

    def stack(self, function: str) -> int:
        """The worst stack [bytes] of a call of ``function``: the largest sum of frames on a call path."""
        memo: dict = {}

        def worst(node, path):
            if node in path:
                raise CompileError(f"recursion through {node[1]} in the firmware objects: no bound on the stack")
            if node not in memo:
                callees = self.calls.get(node, ())
                memo[node] = self.frame.get(node, 0) + max((worst(c, path | {node}) for c in callees), default=0)
            return memo[node]

        return worst(self.globals[function], frozenset())

    def code(self, functions: list[str]) -> int:
        """The bytes of code and constants reachable from ``functions`` (what ``--gc-sections`` keeps)."""
        seen, todo = set(), [self.globals[f] for f in functions]
        while todo:
            node = todo.pop()
            if node not in seen:
                seen.add(node)
                todo.extend(self.refs.get(node, ()))
        return sum(self.size[node] for node in seen)


def _struct_sizes(folder: Path, prefix: str, laws: list[str]) -> dict[str, int]:
    """``sizeof(<prefix>_<law>_ctrl)`` for the folder's target: the sizes of arrays of that many bytes."""
    makefile = (folder / "Makefile").read_text()
    cpu, fpu = (re.search(rf"^{key} \?= (\S+)", makefile, re.M).group(1) for key in ("CPU", "FPU"))
    headers = [f"{prefix}_ctrl.h"] + ([f"{prefix}_qp.h"] if (folder / f"{prefix}_qp.h").exists() else [])
    probe = folder / "fw_struct_probe.c"
    probe.write_text(
        "".join(f'#include "{h}"\n' for h in headers)
        + "".join(f"char probe_{law}[sizeof({prefix}_{law}_ctrl)];\n" for law in laws)
    )
    obj = probe.with_suffix(".o")
    flags = [f"-mcpu={cpu}", "-mthumb", f"-mfpu={fpu}", "-mfloat-abi=hard", "-std=c99", "-fno-common"]
    subprocess.run(["arm-none-eabi-gcc", *flags, "-c", str(probe), "-o", str(obj)], check=True, capture_output=True)
    out = {}
    for line in _readelf(obj, "-s").splitlines():
        parts = line.split()
        if len(parts) == 8 and parts[7].startswith("probe_"):
            out[parts[7].removeprefix("probe_")] = int(parts[2], 0) if parts[2].startswith("0x") else int(parts[2])
    return out


def sizes(folder: Path) -> dict:
    """Per law: code [bytes] and worst stack [bytes] of the firmware build in ``folder``.

    ``code``: the bytes of code and constants that a firmware calling only the law's public
    functions (its stateless function, ``_init``, ``_step``, ``_set_limits`` or
    ``_set_torque_limit``, ``_ctrl_size``) links with ``--gc-sections``: every section of the
    controller's objects reachable from them through the relocations. ``stack``: the worst stack of
    ``<law>_step``, the largest sum of ``-fstack-usage`` frames on a call path from it (libc and
    libm not counted); ``stack_raw`` the same for the stateless function; ``struct``:
    ``sizeof(<law>_ctrl)`` on the target. Also the whole objects' ``.text``, ``.data`` and ``.bss``
    from ``size``.
    """
    meta = load_metadata(folder)
    prefix = meta["config"]["output"]["prefix"]
    names = [f"{prefix}.o", f"{prefix}_ctrl.o", f"{prefix}_qp.o"]
    objects = [folder / f"fw_{name}" for name in names if (folder / f"fw_{name}").exists()]
    graph = _Graph(objects)
    laws = list(meta["stateful"])  # every stateful law of the folder, the constrained ones last
    structs = _struct_sizes(folder, prefix, laws)
    out = {"laws": {}}
    for law in laws:
        s = f"{prefix}_{law}"
        out["laws"][law] = {
            "text": graph.code([s + f for f in _API if s + f in graph.globals]),
            "stack": graph.stack(f"{s}_step"),
            "stack_raw": graph.stack(s),
            "struct": structs[law],
        }
    proc = subprocess.run(
        ["arm-none-eabi-size", "-B", *map(str, objects)], capture_output=True, text=True, check=True
    ).stdout.splitlines()[1:]
    totals = np.sum([[int(x) for x in line.split()[:3]] for line in proc], axis=0)
    out["objects"] = {"text": int(totals[0]), "data": int(totals[1]), "bss": int(totals[2])}
    return out


def measure(folders: list[str | Path]) -> dict:
    """Code size and stack per law, and the objects' sections, of each folder's firmware build.

    ``{"builds": [{"label": "double, cortex-m7", "laws": {law: {"text", "struct", "stack", "stack_raw"}},
    "objects": {...}}]}``.
    """
    builds = []
    with tempfile.TemporaryDirectory() as tmp:
        for folder in folders:
            built = build(folder, tmp)
            meta = load_metadata(built)
            cpu = re.search(r"^CPU \?= (\S+)", (built / "Makefile").read_text(), re.M).group(1)
            label = f"{meta['config']['output'].get('precision', 'double')}, {cpu}"
            builds.append({"label": label, **sizes(built)})
    return {"builds": builds}


def markdown(data: dict) -> str:
    """The Markdown table of :func:`measure`'s result (``results/firmware.md`` and ``docs/firmware.md``)."""
    lines = [
        "| build | law | code [bytes] | controller struct [bytes] | worst stack of `_step` [bytes] "
        "| of the stateless function [bytes] |",
        "|---|---|---:|---:|---:|---:|",
    ]
    totals = []
    for b in data["builds"]:
        for law, v in b["laws"].items():
            lines.append(f"| {b['label']} | `{law}` | {v['text']} | {v['struct']} | {v['stack']} | {v['stack_raw']} |")
        o = b["objects"]
        totals.append(f"{b['label']}: `.text` {o['text']}, `.data` {o['data']}, `.bss` {o['bss']} bytes")
    return (
        "\n".join(lines)
        + "\n\nWhole controller objects (`<prefix>.o`, `<prefix>_ctrl.o` and `<prefix>_qp.o`, every emitted "
        + "function): "
        + "; ".join(totals)
        + ".\n"
    )


def report(folders: list[str | Path]) -> str:
    """:func:`markdown` of :func:`measure`: the firmware table of some generated folders."""
    return markdown(measure(folders))


def main(argv: list[str] | None = None) -> int:
    """``python -m mpci_codegen.check.firmware [--out results] [folders]``: results/firmware.{json,md}."""
    import argparse
    import json

    parser = argparse.ArgumentParser(prog="python -m mpci_codegen.check.firmware", description=__doc__.splitlines()[0])
    parser.add_argument("folders", nargs="*", default=["generated/ur5", "generated/ur5_f32"])
    parser.add_argument("--out", default="results", help="folder of firmware.json and firmware.md (default results)")
    args = parser.parse_args(argv)
    missing = tools_missing()
    if missing:
        print(f"missing tools: {', '.join(missing)}", file=sys.stderr)
        return 2
    data = measure(args.folders)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    text = json.dumps(data, indent=2, sort_keys=True) + "\n"
    data = json.loads(text)  # the report is rendered from the JSON as written (keys sorted), as make docs does
    (out / "firmware.json").write_text(text, encoding="utf-8")
    (out / "firmware.md").write_text(markdown(data), encoding="utf-8")
    print(markdown(data))
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
