"""``make bench``: the per-step cost of every law, measured side by side.

For ``rnea``, ``joint_mpc``, ``joint_mpci``, ``task_nik`` and ``task_ik`` of the default
configuration:

* a C harness (``templates/bench/bench_main.c.in``) calls the generated function over 64 input
  sets in turn (read from a file: nothing can be constant-folded): 10,000 warm-up calls,
  then 21 batches of 5,000; the median, quartiles and minimum of the batches' ns per call,
  at ``-O2`` and ``-O3``;
* instructions per call from ``valgrind --tool=callgrind`` (``--toggle-collect`` on the
  function, libm's calls included), which do not depend on the machine's load;
* the same law through the Python runtime (ctypes and the input checks) and the NumPy
  reference;
* CasADi operations, C file size, code generation time, C compile time;
* the conversion part alone (task → joint preview) of NIK and IK, as bench-only C;
* scaling: ``task_nik`` and ``joint_mpci`` for ``p = 1, 2, 5, 10, 20`` and for the 7-joint
  Panda beside the UR5.

Writes ``results/bench.json``, ``results/bench.md`` and ``results/bench_scaling.png``.
Medians and ratios are of one run on this machine; no test asserts a time.
"""

from __future__ import annotations

import argparse
import os
import platform
import re
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
import timeit
from pathlib import Path

import casadi as ca
import numpy as np

from .. import __version__
from ..config import ControllerConfig, default_config
from ..control.functions import n_operations
from ..emit import trig
from ..emit.c_text import render
from ..emit.generate import emit
from ..laws import LAWS as REGISTRY
from ..laws import law_names
from ..model.robot import robot_for
from ..reports import markdown_table, write_json
from ..runtime.build import compiler, flags
from ..runtime.library import GeneratedLibrary
from ..runtime.metadata import load_metadata
from .reference import Reference
from .verify import sample

__all__ = [
    "run_bench",
    "machine",
    "count_instructions",
    "markdown",
    "machine_markdown",
    "laws_table",
    "conversion_table",
    "scaling_table",
    "main",
]

#: The laws timed: every CasADi function of the registry but the pose alone (``fk``), of those the
#: configuration emits; the constrained laws have their own bench (``experiments/constrained_bench.py``).
LAWS = tuple(name for name in law_names("casadi") if name != "fk")
SETS = 64


def machine() -> dict:
    """The CPU, its cores, the C compiler's version and the platform, for a benchmark's report."""
    cpu = "unknown"
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:  # pragma: no cover
        pass
    cc = subprocess.run([*compiler(), "--version"], capture_output=True, text=True).stdout.splitlines()[0]
    return {
        "cpu": cpu,
        "cores": os.cpu_count(),
        "system": platform.platform(),
        "cc": cc,
        "python": platform.python_version(),
        "casadi": ca.__version__,
    }


def _input_file(path: Path, law: str, ref, rng, pick=None) -> int:
    """Write SETS samples of ``law``'s inputs (``pick`` selects some of them) as raw doubles."""
    rows = []
    for _ in range(SETS):
        args = sample(law, ref, rng)
        args = pick(args) if pick else args
        rows.append(np.concatenate([np.asarray(a, dtype=float).reshape(-1, order="F") for a in args]))
    data = np.array(rows)
    data.tofile(path)
    return data.shape[1]


def _harness(build: Path, header: Path, symbol: str, sig: dict, law: str, opt: str) -> Path:
    sizes_in = [x["shape"][0] * x["shape"][1] for x in sig["inputs"]]
    sizes_out = [x["shape"][0] * x["shape"][1] for x in sig["outputs"]]
    values = {
        "prefix": symbol.rsplit("_", 1)[0],
        "law": law,
        "version": __version__,
        "header": header.name,
        "sets": SETS,
        "width": sum(sizes_in),
        "symbol": symbol,
        "n_in": len(sizes_in),
        "n_out": len(sizes_out),
        "n_out_total": sum(sizes_out),
        "offsets": ", ".join(str(x) for x in np.concatenate([[0], np.cumsum(sizes_in)[:-1]]).astype(int)),
        "out_offsets": ", ".join(str(x) for x in np.concatenate([[0], np.cumsum(sizes_out)[:-1]]).astype(int)),
    }
    src = build / f"bench_{symbol}.c"
    src.write_text(render("bench/bench_main.c.in", **values))
    exe = build / f"bench_{symbol}{opt}"
    subprocess.run(
        [*compiler(), *flags("-std=c99", opt), f"-I{header.parent}", str(src), str(header.with_suffix(".c")), "-lm"]
        + ["-o", str(exe)],
        check=True,
        capture_output=True,
    )
    return exe


def _time_c(exe: Path, inputs: Path) -> dict:
    out = subprocess.run([str(exe), str(inputs), "time"], capture_output=True, text=True, check=True).stdout.split()
    median, q1, q3, best, calls = (float(x) for x in out)
    return {"median_ns": median, "q1_ns": q1, "q3_ns": q3, "min_ns": best, "calls": int(calls)}


def _instructions(exe: Path, inputs: Path, symbol: str, calls: int = 1000) -> float | None:
    if shutil.which("valgrind") is None:
        return None
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "cg.out"
        subprocess.run(
            [
                "valgrind",
                "--tool=callgrind",
                f"--callgrind-out-file={out}",
                f"--toggle-collect={symbol}",
                str(exe),
                str(inputs),
                "count",
                str(calls),
            ],
            capture_output=True,
            text=True,
            check=True,
        )
        text = out.read_text()
    total = re.search(r"^summary:\s+(\d+)", text, re.M) or re.search(r"^totals:\s+(\d+)", text, re.M)
    return int(total.group(1)) / calls


def count_instructions(folder: Path, cfg: ControllerConfig, law: str, build: Path, opt: str = "-O3") -> float | None:
    """Instructions per call of ``law`` of a generated folder under callgrind (None without valgrind)."""
    meta = load_metadata(folder)
    sig = meta["laws"][law]
    inputs = build / f"inputs_{cfg.name}_{law}.bin"
    _input_file(inputs, law, Reference(robot_for(cfg), cfg), np.random.default_rng(0))
    exe = _harness(build, folder / f"{cfg.output.prefix}.h", sig["symbol"], sig, law, opt)
    return _instructions(exe, inputs, sig["symbol"])


def _time_python(fn, args, number: int) -> float:
    """Median ns per call over 5 repeats of ``number`` calls."""
    times = timeit.repeat(lambda: fn(*args), number=number, repeat=5)
    return statistics.median(times) / number * 1e9


def _conversion_functions(cfg: ControllerConfig, build: Path) -> tuple[Path, dict]:
    """Bench-only C of the conversion parts: the NIK chain and the IK chain alone."""
    from ..control.task import ik_chain, nik_chain
    from ..control.ur_ik import ur_geometry

    robot = robot_for(cfg)
    n, p = robot.n, cfg.controller.p
    q, qd_prev = ca.SX.sym("q", n), ca.SX.sym("qd_prev", n)
    T_now, T_preview = ca.SX.sym("T_now", 4, 4), ca.SX.sym("T_preview", 4, 4 * p)
    nik = ca.Function(
        "conv_nik",
        [q, T_preview],
        [ca.horzcat(*nik_chain(robot, q, T_preview, p, cfg.task.damping))],
        ["q", "T_preview"],
        ["preview"],
        {"cse": True},
    )
    now, cols, missed = ik_chain(ur_geometry(robot), T_now, T_preview, qd_prev, p)
    ik = ca.Function(
        "conv_ik",
        [T_now, T_preview, qd_prev],
        [now, ca.horzcat(*cols), missed],
        ["T_now", "T_preview", "qd_prev"],
        ["theta_now", "preview", "unreachable"],
        {"cse": True},
    )
    gen = ca.CodeGenerator("conversion.c", {"with_header": True})
    gen.add(nik)
    gen.add(ik)
    gen.generate(str(build) + os.sep)
    source = build / "conversion.c"
    forms = {"conv_nik": trig.forms()["task_nik"], "conv_ik": trig.forms()["task_ik"]}  # as in the emitted laws
    source.write_text(trig.use_own_trig(source.read_text(), forms))
    sigs = {}
    for f in (nik, ik):
        sigs[f.name()] = {
            "inputs": [{"shape": [f.sparsity_in(i).size1(), f.sparsity_in(i).size2()]} for i in range(f.n_in())],
            "outputs": [{"shape": [f.sparsity_out(i).size1(), f.sparsity_out(i).size2()]} for i in range(f.n_out())],
            "operations": n_operations(f),
        }
    return build / "conversion.h", sigs


def _bench_folder(
    folder: Path, cfg: ControllerConfig, laws, build: Path, opts=("-O2", "-O3"), python: bool = True
) -> dict:
    lib = GeneratedLibrary(folder) if python else None
    ref = Reference(robot_for(cfg), cfg)
    meta = load_metadata(folder)
    header = folder / f"{cfg.output.prefix}.h"
    rng = np.random.default_rng(0)
    out = {}
    for law in laws:
        sig = meta["laws"][law]
        symbol = sig["symbol"]
        inputs = build / f"inputs_{cfg.name}_{law}.bin"
        _input_file(inputs, law, ref, rng)
        row = {"operations": sig["operations"]}
        for opt in opts:
            exe = _harness(build, header, symbol, sig, law, opt)
            row[f"c{opt}"] = _time_c(exe, inputs)
            if opt == opts[-1]:
                row["instructions"] = _instructions(exe, inputs, symbol)
        if python:
            args = sample(law, ref, np.random.default_rng(1))
            row["python_runtime_ns"] = _time_python(getattr(lib, law), args, 2000)
            row["numpy_reference_ns"] = _time_python(getattr(ref, law), args, 50 if law.startswith("task") else 500)
        out[law] = row
    return out


#: The 7-joint arms of the scaling table (their task law holds a posture in the null space).
SEVEN_JOINTS = ("panda", "xarm7", "gen3")


def _scaling_config(cfg: ControllerConfig, p: int, robot: str | None = None) -> ControllerConfig:
    m = min(cfg.controller.m, p)
    controller = {
        "p": p,
        "m": m,
        "gamma_theta": list(np.linspace(150.0, 30.0, p)) if p > 1 else [150.0],
        "gamma_w": list(np.linspace(0.5, 0.1, m)) if m > 1 else [0.5],
        "k_i": [0.003] * p,
    }
    output = {"laws": ["joint_mpci", "task_nik"], "prefix": f"mpci_{robot or 'ur5'}_p{p}"}
    changes = {"robot": {"name": robot, "frame": None}} if robot else {}
    return cfg.replace(controller=controller, output=output, **changes)


def run_bench(
    out: str | Path = "results", generated: str | Path = "generated", scaling: bool = True, log=print
) -> dict:
    """Run the benchmark; write ``bench.json``, ``bench.md`` (and ``bench_scaling.png``) into ``out``."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    cfg = default_config()
    results: dict = {"machine": machine(), "config": cfg.to_dict()}
    with tempfile.TemporaryDirectory() as tmp:
        build = Path(tmp)
        t0 = time.perf_counter()
        emitted = emit(cfg, build / "gen")
        results["codegen_s"] = time.perf_counter() - t0
        src = emitted.source
        results["c_file_bytes"] = src.stat().st_size
        for opt in ("-O2", "-O3"):
            t0 = time.perf_counter()
            subprocess.run([*compiler(), *flags("-std=c99", opt), "-c", str(src), "-o", str(build / "x.o")], check=True)
            results[f"compile{opt}_s"] = time.perf_counter() - t0
        log(f"codegen {results['codegen_s']:.2f} s, compile -O2 {results['compile-O2_s']:.1f} s")
        timed = [law for law in LAWS if law in cfg.casadi_laws]  # what the configuration emits
        results["laws"] = _bench_folder(Path(generated) / cfg.name, cfg, timed, build)
        log("laws done")
        header, sigs = _conversion_functions(cfg, build)
        ref = Reference(robot_for(cfg), cfg)
        conv = {}
        picks = {"conv_nik": lambda a: (a[0], a[2]), "conv_ik": lambda a: (a[2], a[3], a[4])}  # (q, T) / (T, T, qd)
        for name, law in (("conv_nik", "task_nik"), ("conv_ik", "task_ik")):
            pick = picks[name]
            inputs = build / f"inputs_{name}.bin"
            _input_file(inputs, law, ref, np.random.default_rng(2), pick)
            exe = _harness(build, header, name, sigs[name], law, "-O3")
            conv[name] = {
                "operations": sigs[name]["operations"],
                **_time_c(exe, inputs),
                "instructions": _instructions(exe, inputs, name),
            }
            args = pick(sample(law, ref, np.random.default_rng(3)))
            fn, number = (ref.nik_preview, 50) if name == "conv_nik" else (ref.ik_preview, 20)
            conv[name]["numpy_reference_ns"] = _time_python(fn, args, number)
        results["conversion"] = conv
        log("conversion done")
        if scaling:
            rows = []
            for robot, p in [(None, 1), (None, 2), (None, 5), (None, 10), (None, 20)] + [(r, 5) for r in SEVEN_JOINTS]:
                scfg = _scaling_config(cfg, p, robot)
                res = emit(scfg, build / "scaling")
                data = _bench_folder(res.folder, scfg, ("joint_mpci", "task_nik"), build, opts=("-O3",), python=False)
                rows.append({"robot": robot or "ur5", "p": p, **{law: data[law] for law in data}})
                log(f"scaling {robot or 'ur5'} p={p} done")
            results["scaling"] = rows
    write_json(out / "bench.json", results)
    (out / "bench.md").write_text(markdown(results))
    if scaling:
        _plot(results, out / "bench_scaling.png")
    return results


def _f(x, digits=0):
    return "—" if x is None else f"{x:,.{digits}f}"


def _law_order(names) -> list[str]:
    """Laws in the registry's order (JSON keeps them sorted by name), unknown names last."""
    known = [law for law in REGISTRY if law in names]
    return known + sorted(set(names) - set(known))


def machine_markdown(r: dict) -> str:
    """The machine, tool versions, code generation and compile times of a run (two lines)."""
    m = r["machine"]
    return (
        f"Machine: {m['cpu']}, {m['cores']} cores, {m['cc']}, Python {m['python']}, CasADi {m['casadi']}.\n"
        f"Code generation {r['codegen_s']:.2f} s; C file {r['c_file_bytes']:,} bytes; compile "
        f"{r['compile-O2_s']:.1f} s at -O2, {r['compile-O3_s']:.1f} s at -O3.\n"
    )


def laws_table(r: dict) -> str:
    """Per law: operations, C time at -O2 and -O3, instructions, Python runtime, NumPy reference."""
    lines = [
        "| law | CasADi ops | C -O2 median [ns] (IQR) | C -O3 median [ns] (IQR) | instructions (-O3) | "
        "Python runtime [ns] | NumPy reference [ns] | reference / C -O3 |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for law in _law_order(r["laws"]):
        v = r["laws"][law]
        o2, o3 = v["c-O2"], v["c-O3"]
        lines.append(
            f"| `{law}` | {v['operations']:,} | {o2['median_ns']:.0f} ({o2['q1_ns']:.0f}–{o2['q3_ns']:.0f}) | "
            f"{o3['median_ns']:.0f} ({o3['q1_ns']:.0f}–{o3['q3_ns']:.0f}) | {_f(v['instructions'])} | "
            f"{v['python_runtime_ns']:,.0f} | {v['numpy_reference_ns']:,.0f} | "
            f"{v['numpy_reference_ns'] / o3['median_ns']:,.0f}× |"
        )
    return "\n".join(lines) + "\n"


def conversion_table(r: dict) -> str:
    """The conversion part alone (task → joint preview) of NIK and IK: C at -O3 and the NumPy reference."""
    rows = [
        (
            label,
            f"{v['operations']:,}",
            f"{v['median_ns']:.0f}",
            _f(v["instructions"]),
            f"{v['numpy_reference_ns']:,.0f}",
        )
        for name, label in (("conv_nik", "NIK chain (68)-(69)"), ("conv_ik", "IK chain, eq (65)"))
        for v in (r["conversion"][name],)
    ]
    return markdown_table(("part", "CasADi ops", "C median [ns]", "instructions", "NumPy reference [ns]"), rows)


def scaling_table(r: dict) -> str:
    """``joint_mpci`` and ``task_nik`` against the prediction horizon and the robot, C at -O3."""

    def law(v):
        return f"{v['operations']:,}", _f(v["instructions"]), f"{v['c-O3']['median_ns']:.0f}"

    columns = ("robot", "p", "`joint_mpci` ops", "instructions", "ns", "`task_nik` ops", "instructions", "ns")
    rows = [(row["robot"], row["p"], *law(row["joint_mpci"]), *law(row["task_nik"])) for row in r["scaling"]]
    return markdown_table(columns, rows)


def markdown(r: dict) -> str:
    """``bench.md``: the machine and every table, from the run's results (or ``bench.json`` loaded)."""
    text = (
        machine_markdown(r)
        + "\n"
        + laws_table(r)
        + "\nConversion part only (task → joint preview), C at -O3 beside the NumPy reference:\n\n"
        + conversion_table(r)
    )
    if "scaling" in r:
        text += "\nScaling (C at -O3):\n\n" + scaling_table(r)
    return text


def _plot(r: dict, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = [row for row in r["scaling"] if row["robot"] == "ur5"]
    ps = [row["p"] for row in rows]
    fig, axes = plt.subplots(1, 3, figsize=(12, 3.6))
    for law, color in (("joint_mpci", "tab:blue"), ("task_nik", "tab:red")):
        axes[0].plot(ps, [row[law]["operations"] for row in rows], "o-", color=color, label=law)
        axes[1].plot(ps, [row[law]["instructions"] or np.nan for row in rows], "o-", color=color, label=law)
        axes[2].plot(ps, [row[law]["c-O3"]["median_ns"] for row in rows], "o-", color=color, label=law)
        for row, marker in zip([row for row in r["scaling"] if row["robot"] != "ur5"], "sD^v", strict=False):
            axes[0].plot([5], [row[law]["operations"]], marker, color=color, mfc="none")
            axes[1].plot([5], [row[law]["instructions"] or np.nan], marker, color=color, mfc="none")
            axes[2].plot([5], [row[law]["c-O3"]["median_ns"]], marker, color=color, mfc="none")
    for ax, label in zip(axes, ("CasADi operations", "instructions per step", "ns per step (-O3)"), strict=True):
        ax.set_xlabel("prediction horizon p")
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    axes[0].legend(title="UR5 (circles); p=5: Panda (squares), xarm7 (diamonds), Gen3 (triangles)", fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=90, metadata={"Software": None})
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    """Command line of the benchmark."""
    parser = argparse.ArgumentParser(prog="mpci-bench", description="Per-step cost of every law.")
    parser.add_argument("--out", default="results")
    parser.add_argument("--generated", default="generated")
    parser.add_argument("--no-scaling", action="store_true")
    args = parser.parse_args(argv)
    r = run_bench(args.out, args.generated, scaling=not args.no_scaling)
    print(markdown(r))
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
