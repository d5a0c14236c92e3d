"""Build the generated example for Cortex-M, run it under QEMU, and measure it.

The generated folder's own ``Makefile`` does the building (``make firmware``: the example
program, the controller and the start-up for QEMU's mps2 boards, with
``arm-none-eabi-gcc``, newlib and semihosting); this module drives it from a copy of the
folder, runs ``make run-qemu``, parses the printed torques, and reads code size (``nm``
symbol sizes, ``size`` sections) and stack use (``-fstack-usage``) per law.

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
from ..laws import LAW_NAMES, STATEFUL_LAWS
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

TOOLS = ("arm-none-eabi-gcc", "arm-none-eabi-nm", "arm-none-eabi-size", "qemu-system-arm", "make")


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
    return "\n".join(line for line in out.splitlines() if re.match(r"^[a-z_]+ \d+ -?\d+ ", line))


def parse_rows(text: str) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """``{law: (status per step, tau per step)}`` from the example's output lines."""
    rows: dict[str, tuple[list, list]] = {}
    for line in text.splitlines():
        parts = line.split()
        if len(parts) < 4 or parts[0] not in STATEFUL_LAWS:
            continue
        status, tau = rows.setdefault(parts[0], ([], []))
        status.append(int(parts[2]))
        tau.append([float(x) for x in parts[3:]])
    return {law: (np.array(s), np.array(t)) for law, (s, t) in rows.items()}


def _nm_sizes(obj: Path) -> dict[str, int]:
    out = subprocess.run(
        ["arm-none-eabi-nm", "-S", "--size-sort", str(obj)], capture_output=True, text=True, check=True
    ).stdout
    sizes = {}
    for line in out.splitlines():
        parts = line.split()
        if len(parts) == 4 and parts[2].lower() in "tr":
            name = parts[3].split(".")[0]  # mpci_ur5_f4.constprop.0: GCC's clone of the kernel
            sizes[name] = sizes.get(name, 0) + int(parts[1], 16)
    return sizes


def _stack(folder: Path) -> dict[str, int]:
    usage = {}
    for su in folder.glob("fw_*.su"):
        for line in su.read_text().splitlines():
            where, size, _ = line.split("\t")
            name = where.rsplit(":", 1)[-1].split(".")[0]
            usage[name] = max(usage.get(name, 0), int(size))
    return usage


def sizes(folder: Path) -> dict:
    """Per law: code [bytes] of its kernel, raw wrapper and stateful API; worst stack [bytes].

    The law's kernel is CasADi's static ``<prefix>_f<i>`` (in the order the laws were
    emitted; GCC may inline it into the wrapper or clone it as ``.constprop``); the worst
    stack is the sum of the frames on the call path
    ``<law>_step → <law> → kernel`` (libm's leaf functions not counted). Also the whole
    objects' ``.text``, ``.data`` and ``.bss`` from ``size``.
    """
    meta = load_metadata(folder)
    prefix = meta["config"]["output"]["prefix"]
    laws = [law for law in LAW_NAMES if law in meta["functions"]]
    text = {**_nm_sizes(folder / f"fw_{prefix}.o"), **_nm_sizes(folder / f"fw_{prefix}_ctrl.o")}
    stack = _stack(folder)
    out = {"laws": {}}
    for i, law in enumerate(laws):
        if law not in STATEFUL_LAWS:
            continue
        kernel = f"{prefix}_f{i}"
        names = [kernel, f"{prefix}_{law}", f"{prefix}_{law}_step", f"{prefix}_{law}_init"]
        out["laws"][law] = {
            "text": sum(text.get(nm, 0) for nm in names),
            "stack": sum(stack.get(nm, 0) for nm in (kernel, f"{prefix}_{law}", f"{prefix}_{law}_step")),
        }
    proc = subprocess.run(
        ["arm-none-eabi-size", "-B", str(folder / f"fw_{prefix}.o"), str(folder / f"fw_{prefix}_ctrl.o")],
        capture_output=True,
        text=True,
        check=True,
    ).stdout.splitlines()[1:]
    totals = np.sum([[int(x) for x in line.split()[:3]] for line in proc], axis=0)
    out["objects"] = {"text": int(totals[0]), "data": int(totals[1]), "bss": int(totals[2])}
    return out


def measure(folders: list[str | Path]) -> dict:
    """Code size and stack per law, and the objects' sections, of each folder's firmware build.

    ``{"builds": [{"label": "double, cortex-m7", "laws": {law: {"text", "stack"}}, "objects": {...}}]}``.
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
    lines = ["| build | law | code [bytes] | worst stack [bytes] |", "|---|---|---|---|"]
    totals = []
    for b in data["builds"]:
        for law, v in b["laws"].items():
            lines.append(f"| {b['label']} | `{law}` | {v['text']} | {v['stack']} |")
        o = b["objects"]
        totals.append(f"{b['label']}: `.text` {o['text']}, `.data` {o['data']}, `.bss` {o['bss']} bytes")
    return (
        "\n".join(lines)
        + "\n\nWhole controller objects (`<prefix>.o` + `<prefix>_ctrl.o`, every emitted function): "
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
    (out / "firmware.json").write_text(json.dumps(data, indent=2, sort_keys=True) + "\n", encoding="utf-8")
    (out / "firmware.md").write_text(markdown(data), encoding="utf-8")
    print(markdown(data))
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
