"""The constrained laws' worst step: a search over adversarial draws, its worst counted on the target.

For each constrained law of a generated folder, :func:`search` calls the C's stateless law on
``draws`` random states and limits and keeps the iterations of each: verify's draws of every
kind (:data:`~.limit_draws.DRAWS`, the state near its limits or past them) and, in equal share,
:data:`ADVERSARIAL` ones (:func:`adversarial_limits`): every kind of limit at once, tight, with
the state pushed past them, the draws that take the solver longest. The worst draws (most
iterations, and among those the longest on the host) keep their inputs;
:func:`~.cycles.count_calls` counts their instructions (and the target's own iterations) under
QEMU on the folder's Cortex-M build; the budget's figure (``[limits] max_iter``) is :mod:`.cycles`'
fit. ``python -m mpci_codegen.check.worst_case`` (part of ``make
firmware-report``) writes ``results/worst_case.json``; ``docs/firmware.md`` renders it.

    python -m mpci_codegen.check.worst_case [--draws 10000] [--out results] [--generated generated] [CONFIG ...]

(default the committed builds' configurations, ``ur5.toml`` and ``ur5_f32.toml``).

Units: rad, rad/s, rad/s², N·m; instructions; iterations.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from functools import partial
from pathlib import Path

import numpy as np

from ..config import load_config
from ..reports import write_json
from .cycles import ASSUMED, count_calls, microseconds
from .limit_draws import DRAWS, FEASIBLE, FEASIBLE_PAST, draw_limits

__all__ = ["ADVERSARIAL", "adversarial_limits", "search", "run", "markdown", "main"]

#: The search's own kind of draw, beside verify's.
ADVERSARIAL = "adversarial"
#: How many of the worst draws of each law are kept and counted on the target: ties at the budget
#: are common, and the host's time that breaks them is noisy, so several are counted.
KEPT = 10
#: The shipped configurations.
CONFIGS = Path(__file__).resolve().parents[1] / "configs"


def adversarial_limits(ref, pool: dict, rng) -> np.ndarray:
    """Every kind of limit, tight, around a state mostly past them: the relaxed plans that iterate longest.

    Positions within 1–50 mrad of ``q`` on either side (``q`` outside them for a third of the
    joints), speeds 0.05–0.5 rad/s, accelerations 0.1–2 rad/s², torques 5–50 % of the effort
    limit, a jerk of 0.1–2 rad/s² per step and a torque rate of 0.1–2 % of the effort limit per step.
    """
    n, dt, q = ref.n, ref.cfg.controller.dt, pool["q"]
    below = rng.random(n) < 1 / 3
    lo = np.where(below, q + rng.uniform(0.001, 0.05, n), q - rng.uniform(0.001, 0.05, n))
    hi = lo + rng.uniform(0.002, 0.1, n)
    effort = ref.robot.effort_limit
    return np.column_stack(
        [
            lo,
            hi,
            rng.uniform(0.05, 0.5, n),
            rng.uniform(0.1, 2.0, n),
            effort * rng.uniform(0.05, 0.5, n),
            rng.uniform(0.1, 2.0, n) / dt,
            effort * rng.uniform(0.001, 0.02, n) / dt,
        ]
    )


def _draw(kind: str, law: str, ref, cref, rng) -> tuple[tuple, np.ndarray]:
    """One draw of ``kind``: ``(the law's inputs but its limits, the limits)``."""
    from .verify import constrained_sample

    pool, args = constrained_sample(law, ref, rng, kind if kind != ADVERSARIAL else "all")
    if kind == ADVERSARIAL:
        pool["dq"] *= 5.0  # speeds well past the drawn limits: args holds the same array
        return args, adversarial_limits(ref, pool, rng)
    probe = partial(getattr(cref, law), *args) if kind in (FEASIBLE, FEASIBLE_PAST) else None
    return args, draw_limits(kind, ref, pool, rng, probe)


def search(lib, ref, law: str, draws: int = 10_000, seed: int = 0, log=None) -> dict:
    """``draws`` calls of the C's ``law`` (kinds in turn: :data:`DRAWS`, then :data:`ADVERSARIAL` as often).

    Returns the iterations' summary (median, 99th percentile, largest, draws at the budget) per
    kind and over all, and the :data:`KEPT` worst draws: kind, index, iterations, status, and
    their inputs (lists, column-major as the C reads them).
    """
    import time

    from ..runtime.constrained import ConstrainedLaw
    from .plan_reference import ConstrainedReference

    c_law, cref = ConstrainedLaw(lib, law), ConstrainedReference(ref)
    kinds = (*DRAWS, *(ADVERSARIAL,) * len(DRAWS))
    rng = np.random.default_rng(seed)
    its: dict[str, list[int]] = {k: [] for k in dict.fromkeys(kinds)}
    worst: list[dict] = []
    for index in range(draws):
        kind = kinds[index % len(kinds)]
        args, lim = _draw(kind, law, ref, cref, rng)
        t0 = time.perf_counter()
        got = c_law(*args, lim)
        rank = (int(got.iterations), time.perf_counter() - t0)  # the host's time through ctypes: a tie-break only
        its[kind].append(rank[0])
        if len(worst) < KEPT or rank > worst[-1]["rank"]:
            inputs = [np.asarray(a, float).ravel(order="F").tolist() for a in (*args, lim)]
            worst.append({"kind": kind, "index": index, "iterations": rank[0], "status": int(got.status)})
            worst[-1] |= {"rank": rank, "inputs": inputs}
            worst = sorted(worst, key=lambda w: w["rank"], reverse=True)[:KEPT]
        if log is not None and (index + 1) % 2000 == 0:
            log(f"worst case {law}: {index + 1} of {draws} draws, most iterations {worst[0]['iterations']}")
    for w in worst:
        w["host_s"] = w.pop("rank")[1]
    budget = lib.metadata["constrained"]["max_iter"]
    every = [i for v in its.values() for i in v]
    return {
        "draws": draws,
        "seed": seed,
        "budget": budget,
        "all": _summary(every, budget),
        "kinds": {k: _summary(v, budget) for k, v in its.items()},
        "worst": worst,
    }


def _summary(its: list[int], budget: int) -> dict:
    a = np.asarray(its, dtype=float)
    return {
        "draws": int(a.size),
        "median": float(np.median(a)),
        "p99": float(np.percentile(a, 99)),
        "largest": int(a.max()),
        "at_budget": int(np.sum(a >= budget)),
    }


def run(cfg, generated: str | Path = "generated", draws: int = 10_000, seed: int = 0, log=print) -> dict:
    """:func:`search` for each constrained law of ``generated/<cfg.name>``, its worst draws counted under QEMU.

    Raises:
        ConfigError: the folder is not ``cfg``'s (:func:`~mpci_codegen.runtime.metadata.check_fresh`).
        CompileError: the Cortex-M tools are missing, or the counting program fails (:mod:`.cycles`).
    """
    from ..model.robot import robot_for
    from ..runtime.library import GeneratedLibrary
    from ..runtime.metadata import check_fresh
    from .reference import Reference

    folder = Path(generated) / cfg.name
    check_fresh(folder, cfg)
    lib = GeneratedLibrary(folder)
    ref = Reference(robot_for(cfg), cfg)
    laws = [law for law, sig in lib.metadata["laws"].items() if sig["kind"] == "constrained"]
    out = {"folder": folder.name, "precision": lib.precision, "laws": {}}
    with tempfile.TemporaryDirectory() as tmp:
        for law in laws:
            found = search(lib, ref, law, draws, seed, log)
            counted = count_calls(folder, law, [w["inputs"] for w in found["worst"]], tmp)
            for w, (instructions, iterations) in zip(found["worst"], counted, strict=True):
                w["instructions"], w["target_iterations"] = instructions, iterations
            found["worst"].sort(key=lambda w: w["instructions"], reverse=True)  # the most counted first
            out["laws"][law] = found
    return out


def markdown(data: dict) -> str:
    """The search's table: per build and law, the iterations over the draws, the worst counted on the target."""
    lines = [
        "| build | law | draws | iterations: median / 99 % / largest | draws at the budget | "
        f"most counted of the worst {KEPT}: instructions | {ASSUMED} |",
        "|---|---|---:|---:|---:|---:|---:|",
    ]
    for run_ in data["runs"]:
        for law, f in run_["laws"].items():
            a, w = f["all"], f["worst"][0]
            lines.append(
                f"| {run_['folder']} ({run_['precision']}) | `{law}` | {f['draws']:,} | "
                f"{a['median']:.0f} / {a['p99']:.0f} / {a['largest']} | {a['at_budget']:,} (budget {f['budget']}) | "
                f"{w['instructions']:,.0f} ({w['kind']}, {w['iterations']} iterations) | "
                f"{microseconds(w['instructions']):,.0f} |"
            )
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    """Search every folder given (default the committed builds); write ``OUT/worst_case.json``."""
    parser = argparse.ArgumentParser(prog="python -m mpci_codegen.check.worst_case", description=__doc__)
    parser.add_argument("configs", nargs="*", default=[str(CONFIGS / "ur5.toml"), str(CONFIGS / "ur5_f32.toml")])
    parser.add_argument("--draws", type=int, default=10_000, help="draws per law (default 10000)")
    parser.add_argument("--generated", default="generated", help="the generated folders' parent (default: generated)")
    parser.add_argument("--out", default="results", help="output folder (default: results)")
    args = parser.parse_args(argv)
    runs = [run(load_config(c), args.generated, args.draws) for c in args.configs]
    data = {"draws": args.draws, "runs": runs}
    path = write_json(Path(args.out) / "worst_case.json", data)
    print(markdown(data))
    print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
