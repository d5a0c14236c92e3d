"""The constrained laws' benchmark: the closed loops recorded, then timed in C with DAQP and quadprog beside them.

``python -m mpci_codegen.experiments.constrained_bench --out results`` (part of ``make bench``):

1. **Record.** The closed loops of :mod:`.constrained_runs` (fast J, step and joint stop
   for ``joint_mpci_qp``; fast F for ``task_nik_qp``; each on the nominal and the mismatch
   plant, 10 s, 400 control steps) are run with the generated C's stateful controller
   (:class:`~mpci_codegen.runtime.constrained.ConstrainedController`) driving MuJoCo's plant,
   and every step's inputs (``q, dq, qd_now, qd_preview`` or ``q, dq, T_preview``) are recorded
   with what the struct held before and after it (a :class:`~mpci_codegen.check.qp_bench.Sequence`).
   The torque limits never bind in these closed loops, so :data:`TORQUE_BOUND` adds runs of the
   step with ``τ_max`` scaled down (``torque_bound`` in the JSON, its targets apart in the acceptance).
2. **Time.** :func:`mpci_codegen.check.qp_bench.time_laws` replays them through a C harness
   at ``-O2`` and ``-O3``, times DAQP and quadprog on the same QPs in the same rounds, splits
   the steps by the phases they ran and checks the speed targets (its docstring has the method).

Writes ``results/constrained_bench.json`` (with the SHA-256 of the generated sources timed);
:func:`table` renders it in docs/performance.md. No test asserts a time.
"""

from __future__ import annotations

import argparse
import hashlib
import sys
import time
import warnings
from collections.abc import Callable
from pathlib import Path

import numpy as np
from mpci_codegen.sim.plant import Plant

from mpci_codegen.check.qp_bench import OPTS, PASSES, PHASES, Sequence, pin, time_laws
from mpci_codegen.errors import InputError, JointLimitWarning
from mpci_codegen.limits import PlanLimits, plan_limits
from mpci_codegen.reports import write_json
from mpci_codegen.runtime.constrained import ConstrainedController

from . import constrained_runs as ce

__all__ = [
    "LAWS",
    "TORQUE_BOUND",
    "record",
    "record_all",
    "torque_bound_limits",
    "run_bench",
    "table",
    "main",
]

#: The constrained laws and the scenarios of :mod:`.constrained_runs` each runs.
LAWS = {"joint_mpci_qp": ("joint", ("fast J", "step", "joint stop")), "task_nik_qp": ("task", ("fast F",))}
PLANTS = tuple(ce.PLANTS)
#: Extra runs of joint_mpci_qp (their targets apart in the acceptance) where the torque limits bind, so that the
#: coupled phase is timed: the step with ``τ_max`` scaled, with the step's limits (``False``) or
#: the URDF's alone (``True``: ``v_max`` from the URDF, no ``a_max``; at 0.3 the mismatch plant
#: cannot hold its own weight), ``{label: (urdf, scale)}``.
TORQUE_BOUND = {"step, τ_max × 0.3": (False, 0.3), "step, URDF v_max, no a_max, τ_max × 0.35": (True, 0.35)}


# -- recording the closed loops ---------------------------------------------------------------


def _recording(ctrl: ConstrainedController, log: dict) -> Callable:
    """A ``record`` hook of the closed loop: each step's inputs and the C struct before and after, into ``log``.

    The rows are the harness's (:class:`~mpci_codegen.check.qp_harness.Sequence`): the inputs
    (``preview`` for ``qd_preview``; the task law's ``qd_prev``, the θd(k) its integral used),
    ``z_before`` and ``z_after`` [rad·s], ``ident_before`` (the struct's identification), ``tau``
    [N·m], and the struct's ``active``,
    ``iterations``, ``limited``, ``relaxed`` and the step's status.
    """
    last = {"z": np.zeros(ctrl.n), "ident": ctrl.ident}  # the state before the first step: reset's

    def add(**values) -> None:
        for key, value in values.items():
            log.setdefault(key, []).append(np.array(value, dtype=float, copy=True))

    def hook(k, t, plant, inputs, report) -> None:
        rows = {("preview" if name == "qd_preview" else name): value for name, value in inputs.items()}
        if "T_preview" in inputs:
            rows["qd_prev"] = report.qd
        s = ctrl.struct
        add(**rows, z_before=last["z"], z_after=report.z, tau=report.tau, active=s.active)
        add(iterations=s.iterations, limited=s.limited, relaxed=s.relaxed, status=report.status)
        add(ident_before=last["ident"])
        last["z"], last["ident"] = report.z, ctrl.ident

    return hook


def record(
    ctx: ce.Context,
    law: str,
    scenario: str,
    plant: str,
    duration: float | None = None,
    limits: PlanLimits | np.ndarray | None = None,
    label: str | None = None,
) -> Sequence:
    """One closed loop of ``law`` on ``scenario`` and ``plant`` (names of :mod:`.constrained_runs`).

    ``limits``: other limits than the scenario's (:class:`~mpci_codegen.limits.PlanLimits` or
    n × 7); ``label``: the sequence's name then.
    """
    kind, _ = LAWS[law]
    if ctx.lib.precision != "double":
        raise InputError("the constrained benchmark's harness is for a double build (generated/ur5)")
    all_scenarios = ce.scenarios(ctx)
    if scenario not in all_scenarios or all_scenarios[scenario][0] != kind:
        raise InputError(f"{law} does not run the scenario {scenario!r}: it runs {', '.join(LAWS[law][1])}")
    limits = ce.limits_for(ctx, scenario) if limits is None else PlanLimits.of(limits)
    ctrl, log = ConstrainedController(ctx.lib, law, limits), {}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", JointLimitWarning)
        ce.run(
            ctrl,
            Plant(ctx.robot, ce.PLANTS[plant]),
            kind,
            all_scenarios[scenario][1],
            ctx.cfg.controller.dt,
            ctx.cfg.controller.p,
            duration,
            record=_recording(ctrl, log),
        )
    rows = {k: np.array(v) for k, v in log.items()}
    for key in ("active", "iterations", "limited", "relaxed", "status"):
        rows[key] = rows[key].astype(int)
    return Sequence(law, label or scenario, plant, limits.as_array(), ctx.cfg.controller.dt, rows)


def torque_bound_limits(ctx: ce.Context, urdf: bool, scale: float) -> PlanLimits:
    """The limits of :data:`TORQUE_BOUND`: the step's (``urdf``: the URDF's alone), ``τ_max`` × ``scale``."""
    lim = plan_limits(ctx.cfg, ctx.robot) if urdf else ce.limits_for(ctx, "step")
    return lim.replace(tau_max=lim.tau_max * scale)


def record_all(ctx: ce.Context, duration: float | None = None, log=print) -> dict[str, list[Sequence]]:
    """Every law's sequences (its scenarios on every plant of :data:`PLANTS`), and ``"torque-bound"``'s."""
    out: dict[str, list[Sequence]] = {}

    def one(key, law, sname, pname, **kw):
        t0 = time.perf_counter()
        out.setdefault(key, []).append(record(ctx, law, sname, pname, duration, **kw))
        log(f"recorded {law}, {out[key][-1].scenario}, {pname}: {time.perf_counter() - t0:.1f} s")

    for law, (_, names) in LAWS.items():
        for sname in names:
            for pname in PLANTS:
                one(law, law, sname, pname)
    for label, (urdf, scale) in TORQUE_BOUND.items():
        for pname in PLANTS:
            lim = torque_bound_limits(ctx, urdf, scale)
            one("torque-bound", "joint_mpci_qp", "step", pname, limits=lim, label=label)
    return out


# -- everything -------------------------------------------------------------------------------


def run_bench(
    out: str | Path = "results",
    generated: str | Path = "generated",
    passes: int = PASSES,
    duration: float | None = None,
    log=print,
) -> dict:
    """Record, time and compare (see the module docstring); writes ``constrained_bench.json`` into ``out``."""
    t_all = time.perf_counter()
    cpu = pin()
    ctx = ce.Context.build(generated)
    sequences = record_all(ctx, duration, log)
    data = time_laws(ctx.lib, ctx.cref, sequences, passes, log)
    data["cpu"] = cpu
    data["generated"] = {
        p.name: hashlib.sha256(p.read_bytes()).hexdigest()
        for p in sorted(Path(ctx.lib.folder).glob(f"{ctx.cfg.output.prefix}*.[ch]"))
    }
    data["wall_s"] = time.perf_counter() - t_all
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    write_json(out / "constrained_bench.json", data)
    return data


# -- the docs table ---------------------------------------------------------------------------


def _ns(x: dict | None, key: str = "median_ns") -> str:
    return "—" if x is None else f"{x[key]:,.0f}"


_LABELS = {
    "joint_mpci_qp": {
        "stateful": "`joint_mpci_qp_step` (warm)",
        "stateless": "`joint_mpci_qp` (cold)",
        "unconstrained": "`joint_mpci`",
        "dynamics": "`dynamics` (M, h)",
        "rnea": "`rnea`",
    },
    "task_nik_qp": {
        "stateful": "`task_nik_qp_step` (warm)",
        "stateless": "`task_nik_qp` (cold)",
        "stateful_minus_nik": "`task_nik_qp_step` − NIK chain",
        "task_plan": "its plan alone: `joint_mpci_qp_step` on the NIK chain's preview",
        "unconstrained": "`task_nik`",
        "nik_preview": "NIK chain (`nik_preview`)",
    },
}
_BINS = ((0, 0), (1, 1), (2, 2), (3, 4), (5, 8), (9, 16), (17, 32), (33, 10**9))


def _binned(hist: dict) -> list[int]:
    return [sum(c for k, c in hist.items() if lo <= int(k) <= hi) for lo, hi in _BINS]


def _verdict(c: dict) -> str:
    if c["measured"] is None:
        return "no such steps"
    return "met" if c["ok"] else "**not met**"


def _ratios_cell(r: dict) -> str:
    return ", ".join("—" if r[w] is None else f"{r[w]['of_medians']:.1f}×" for w in ("all", "active"))


def _timing_lines(data: dict) -> list[str]:
    m = data["machine"]
    laws = data["laws"]
    clock = laws["joint_mpci_qp"]["timing"]["-O3"]["clock"]["all"]["median_ns"]
    lines = [
        f"Machine: {m['cpu']}, {m['cores']} cores, {m['cc']}. A step's time is the median over {data['passes']} "
        f"passes; the clock's own cost (an empty interval, {clock:.0f} ns) is in every figure.",
        "",
        "Per-step time in C [ns] over the closed-loop steps:",
        "",
        "| law | function | -O | steps | median | p99 | max | median, limit active |",
        "|---|---|---|---:|---:|---:|---:|---:|",
    ]
    for law, d in laws.items():
        for key, label in _LABELS[law].items():
            for opt in OPTS if key in ("stateful", "stateless") else ("-O3",):
                f = d["timing"][opt][key]
                lines.append(
                    f"| `{law}` | {label} | {opt} | {f['all']['steps']} | {_ns(f['all'])} | "
                    f"{_ns(f['all'], 'p99_ns')} | {_ns(f['all'], 'max_ns')} | {_ns(f['active'])} |"
                )
    single = ", ".join(
        f"`{law}` {d['timing']['-O3']['stateful']['all']['max_single_ns'] / 1000:,.0f} µs" for law, d in laws.items()
    )
    return lines + [
        "",
        f"The largest single sample of any pass (the stateful step at -O3, interrupts included): {single}.",
    ]


def _anchor_lines(laws: dict) -> list[str]:
    lines = [
        "",
        "Anchors on the same QPs in the same run [ns] (DAQP's C at -O3, warm-started over each closed loop or "
        "cold; quadprog from Python). The ratios are of the medians over all steps and over the active steps: "
        "DAQP over the whole stateful law at -O3 (`task_nik_qp`: less its NIK chain, per step), and DAQP over "
        "the C's *plan*, the step (for `task_nik_qp`: its plan alone) less its torque's RNEA call, timed on "
        "the same inputs (DAQP is handed its QP ready-made); *best*: the faster of DAQP's two modes at each "
        "step. The C and DAQP are timed in the same rounds:",
        "",
        "| law | steps (active) | DAQP warm | DAQP warm, active | DAQP cold | DAQP cold, active | quadprog "
        "| DAQP warm / C | DAQP warm / C's plan | DAQP best / C's plan |",
        "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for law, d in laws.items():
        a = d["anchors"]
        suffix = "_minus_nik_O3" if law == "task_nik_qp" else "_O3"
        lines.append(
            f"| `{law}` | {d['steps']} ({d['active_steps']}) | {_ns(a['daqp_warm']['all'])} | "
            f"{_ns(a['daqp_warm']['active'])} | {_ns(a['daqp_cold']['all'])} | {_ns(a['daqp_cold']['active'])} | "
            f"{_ns(a['quadprog']['all'])} | {_ratios_cell(d['ratios']['daqp_warm_over_stateful' + suffix])} | "
            f"{_ratios_cell(d['ratios']['daqp_warm_over_plan_O3'])} | "
            f"{_ratios_cell(d['ratios']['daqp_best_over_plan_O3'])} |"
        )
    return lines


def _phase_lines(sets: list) -> list[str]:
    lines = [
        "",
        "Where the time goes, by the phases a step ran (-O3, warm) [ns]: *per-joint*, a joint's own rows were "
        "violated by the unconstrained plan and it was solved alone; *coupled*, the torque rows were then "
        "violated and every joint was solved together:",
        "",
        "| runs | phase | steps | median | max | iterations, median (max) | solved twice | DAQP warm, median |",
        "|---|---|---:|---:|---:|---|---:|---:|",
    ]
    for label, d in sets:
        for name in PHASES:
            ph = d["phases"][name]
            if not ph["steps"]:
                continue
            lines.append(
                f"| {label} | {name} | {ph['steps']} | {_ns(ph['stateful_O3'])} | {_ns(ph['stateful_O3'], 'max_ns')} "
                f"| {ph['iterations_median']:g} ({ph['iterations_max']}) | {ph['solved_twice_steps']} | "
                f"{_ns(ph['daqp_warm'])} |"
            )
    return lines


def _iteration_lines(sets: list) -> list[str]:
    heads = " | ".join(f"{lo}" if lo == hi else (f"{lo}–{hi}" if hi < 10**9 else f"≥ {lo}") for lo, hi in _BINS)
    lines = [
        "",
        "Iterations per step (number of steps):",
        "",
        f"| runs | solver | {heads} |",
        "|---|---|" + "---:|" * len(_BINS),
    ]
    for label, d in sets:
        for key, solver in (
            ("stateful", "ours, warm"),
            ("stateless", "ours, cold"),
            ("daqp_warm", "DAQP, warm"),
            ("daqp_cold", "DAQP, cold"),
        ):
            counts = " | ".join(str(c) for c in _binned(d["iterations_histogram"][key]))
            lines.append(f"| {label} | {solver} | {counts} |")
    return lines


def table(data: dict) -> str:
    """The benchmark as Markdown: per-step times, anchors, phases, iterations, the acceptance."""
    sets = [(f"`{law}`", d) for law, d in data["laws"].items()]
    if "torque_bound" in data:
        sets.append(("`joint_mpci_qp`, torque-bound step (extra)", data["torque_bound"]))
    lines = _timing_lines(data) + _anchor_lines(data["laws"]) + _phase_lines(sets) + _iteration_lines(sets)
    lines += ["", "The speed targets (-O3; the torque-bound runs apart):", ""]
    for c in data["acceptance"]:
        measured = "—" if c["measured"] is None else f"{c['measured']:,.1f}"
        lines.append(f"- `{c['law']}`, {c['check']}: {measured} against {c['bound']:,.1f}: {_verdict(c)}")
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    """``python -m mpci_codegen.experiments.constrained_bench [--out results] [--generated generated]``."""
    parser = argparse.ArgumentParser(
        prog="python -m mpci_codegen.experiments.constrained_bench", description=__doc__.split("\n")[0]
    )
    parser.add_argument("--out", default="results", help="output folder (default: results)")
    parser.add_argument("--generated", default="generated", help="generated C root (default: generated)")
    parser.add_argument("--passes", type=int, default=PASSES, help=f"timed passes (default: {PASSES})")
    args = parser.parse_args(argv)
    data = run_bench(args.out, args.generated, args.passes)
    print(table(data))
    print(f"{Path(args.out) / 'constrained_bench.json'} in {data['wall_s']:.1f} s")
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
