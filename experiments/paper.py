"""The paper's Section IV experiments: scenario J (MPC vs MPC-I) and scenario F (NIK vs IK).

``python -m mpci_codegen.experiments.paper [--out results]`` (``make experiments``) runs, with the
generated C through the runtime:

* J with MPC and MPC-I on the nominal and the mismatch plant (Figs 2-5);
* F with MPC-I_NIK and MPC-I_IK on the nominal and the mismatch plant (Figs 7-10);
* the nominal runs again with the NumPy reference, to show both give the same trajectory;

and writes ``metrics.json``, ``summary.md`` (our numbers beside the paper's), the figures
and an animation of the UR5 drawing the F.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np
from mpci_codegen.sim.closed_loop import Trace, run
from mpci_codegen.sim.metrics import (
    conversion_errors,
    exp_coords,
    joint_metrics,
    objective_values,
    task_errors,
    task_metrics,
)
from mpci_codegen.sim.plant import MISMATCH, NOMINAL, Plant
from mpci_codegen.sim.scenarios import scenario_f, scenario_j

from mpci_codegen.check.reference import Reference
from mpci_codegen.config import ControllerConfig, default_config
from mpci_codegen.model.robot import robot_for
from mpci_codegen.reports import write_json
from mpci_codegen.runtime.controllers import JointMPC, JointMPCI, TaskIK, TaskNIK
from mpci_codegen.runtime.library import GeneratedLibrary

__all__ = ["PAPER", "Setup", "run_j", "run_f", "run_experiments", "main"]

#: The paper's figures, for the summary table (Section IV, Figs 4, 8-10).
PAPER = {
    "J_final_error_deg": {
        "MPC": [0.0008, 0.0172, -0.1183, -0.0323, -0.0042, 0.0022],
        "MPC-I": [-0.0003, 0.0002, 0.0009, 0.0011, 0.0002, -0.0005],
    },
    "F_E_order": 1e-6,
    "F_conversion": {"rotation": 1e-5, "translation": 3e-5},
    "F_ik_time_median_ms": {"MPC-I_NIK": 1.4, "MPC-I_IK": 13.2},
}
PLANTS = {"nominal": NOMINAL, "mismatch": MISMATCH}


class Setup:
    """The robot, configuration, generated library and reference the experiments share."""

    def __init__(self, cfg: ControllerConfig | None = None, generated: str | Path = "generated"):
        self.cfg = cfg or default_config()
        self.robot = robot_for(self.cfg)
        self.lib = GeneratedLibrary(Path(generated) / self.cfg.name)
        self.ref = Reference(self.robot, self.cfg)
        self.scenario_j = scenario_j()
        self.scenario_f = scenario_f(self.ref.inverse_kinematics)

    def plant(self, name: str) -> Plant:
        """A fresh plant ("nominal" or "mismatch")."""
        return Plant(self.robot, PLANTS[name])


def _runs(setup: Setup, plant: str, backend: str, duration, scenario, controllers) -> dict[str, Trace]:
    laws = setup.lib if backend == "c" else setup.ref
    cfg = setup.cfg
    return {
        name: run(cls(laws), setup.plant(plant), scenario, cfg.controller.dt, cfg.controller.p, duration)
        for name, cls in controllers
    }


def run_j(setup: Setup, plant: str, backend: str = "c", duration: float | None = None) -> dict[str, Trace]:
    """Scenario J with MPC and MPC-I on one plant (backend "c" or "reference")."""
    return _runs(setup, plant, backend, duration, setup.scenario_j, (("MPC", JointMPC), ("MPC-I", JointMPCI)))


def run_f(setup: Setup, plant: str, backend: str = "c", duration: float | None = None) -> dict[str, Trace]:
    """Scenario F with MPC-I_NIK and MPC-I_IK on one plant (backend "c" or "reference")."""
    return _runs(setup, plant, backend, duration, setup.scenario_f, (("MPC-I_NIK", TaskNIK), ("MPC-I_IK", TaskIK)))


def conversion_times(setup: Setup, traces: dict[str, Trace]) -> dict[str, np.ndarray]:
    """Per-step time [s] of the conversion part alone (task → joint preview), NumPy reference.

    Replayed on the inputs the closed loop recorded; beside them, the whole generated law
    (C through ctypes and Python checks) as the closed loop timed it.
    """
    out = {}
    ref = setup.ref
    nik, ik = traces["MPC-I_NIK"], traces["MPC-I_IK"]
    t_nik, t_ik = [], []
    for k in range(len(nik.tau)):
        t0 = time.perf_counter()
        ref.nik_preview(nik.q[k], nik.previews[k])
        t_nik.append(time.perf_counter() - t0)
    for k in range(len(ik.tau)):
        prev = ik.qd_next[k - 1] if k else ik.q[0]
        t0 = time.perf_counter()
        ref.ik_preview(ik.T_d[k], ik.previews[k], prev)
        t_ik.append(time.perf_counter() - t0)
    out["NIK conversion\n(NumPy ref.)"] = np.array(t_nik)
    out["IK conversion\n(NumPy ref.)"] = np.array(t_ik)
    out["NIK whole law\n(C via ctypes)"] = nik.compute
    out["IK whole law\n(C via ctypes)"] = ik.compute
    return out


def _max_diff(a: dict[str, Trace], b: dict[str, Trace]) -> dict[str, float]:
    return {name: float(np.max(np.abs(a[name].q - b[name].q))) for name in a}


def _fmt(x: float) -> str:
    return f"{x:.2e}" if abs(x) < 1e-3 or abs(x) >= 1e4 else f"{x:.4f}"


def _table(header: list[str], rows: list[list[str]]) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(row) + " |" for row in rows]
    return "\n".join(lines) + "\n"


#: Closed-loop runs in the order the paper presents them (``metrics.json`` keeps keys sorted).
_RUN_ORDER = ("J/MPC", "J/MPC-I", "F/MPC-I_NIK", "F/MPC-I_IK")


def in_order(keys, order) -> list:
    """``keys`` in the order of ``order``, then any others sorted (the JSON keeps its keys sorted)."""
    return [k for k in order if k in keys] + sorted(set(keys) - set(order))


def j_final_table(metrics: dict) -> str:
    """Scenario J: the final joint error [deg] of MPC and MPC-I on both plants, beside the paper's."""
    j = metrics["J"]
    rows = []
    for law in ("MPC", "MPC-I"):
        rows.append([f"{law}, paper", *(_fmt(x) for x in PAPER["J_final_error_deg"][law])])
        for plant in ("nominal", "mismatch"):
            rows.append([f"{law}, ours, {plant}", *(_fmt(x) for x in j[plant][law]["final_error_deg"])])
    return _table(["law, plant", "θ1", "θ2", "θ3", "θ4", "θ5", "θ6"], rows)


def j_max_error_line(metrics: dict) -> str:
    """Scenario J: the largest joint error during the motion [deg], one sentence."""
    j = metrics["J"]
    return (
        "Largest error during the motion [deg]: "
        + ", ".join(
            f"{law} {plant} {max(j[plant][law]['max_error_deg']):.4f}"
            for plant in ("nominal", "mismatch")
            for law in ("MPC", "MPC-I")
        )
        + ".\n"
    )


def f_table(metrics: dict) -> str:
    """Scenario F: ``E_a``, ``E_p`` (79)-(80) and the conversion error of NIK and IK on both plants."""
    f = metrics["F"]

    def row(label, paper, key, sub="max"):
        vals = [
            f[p][law][key][sub] if isinstance(f[p][law][key], dict) else f[p][law][key]
            for p in ("nominal", "mismatch")
            for law in ("MPC-I_NIK", "MPC-I_IK")
        ]
        return [label, paper, *(_fmt(v) for v in vals)]

    rows = [
        row("max E_a [rad²]", "~1e-6", "E_a"),
        row("max E_p [m²]", "~1e-6", "E_p"),
        row("RMS E_a [rad²]", "", "E_a", "rms"),
        row("RMS E_p [m²]", "", "E_p", "rms"),
        row("max conversion error, rotation (squared) [rad²]", "1e-5", "conversion_a"),
        row("max conversion error, translation (squared) [m²]", "3e-5", "conversion_p"),
        row("max conversion error, rotation (norm) [rad]", "", "conversion_a_norm_max"),
        row("max conversion error, translation (norm) [m]", "", "conversion_p_norm_max"),
        row("saturated periods", "", "saturated_periods"),
    ]
    return _table(["quantity", "paper", "NIK nominal", "IK nominal", "NIK mismatch", "IK mismatch"], rows)


def conversion_time_table(metrics: dict) -> str:
    """Scenario F: median per-step time [µs] of the conversion part and of the whole law, beside the paper's."""
    t = metrics["conversion_time_median_us"]
    paper_us = {law: f"{ms * 1000:.0f}" for law, ms in PAPER["F_ik_time_median_ms"].items()}
    rows = [
        ["NIK conversion (NumPy reference)", paper_us["MPC-I_NIK"], f"{t['NIK conversion (NumPy ref.)']:.1f}"],
        ["IK conversion (NumPy reference)", paper_us["MPC-I_IK"], f"{t['IK conversion (NumPy ref.)']:.1f}"],
        ["NIK whole law (generated C via ctypes)", "", f"{t['NIK whole law (C via ctypes)']:.1f}"],
        ["IK whole law (generated C via ctypes)", "", f"{t['IK whole law (C via ctypes)']:.1f}"],
    ]
    return _table(["", "paper", "ours"], rows)


def agreement_line(metrics: dict) -> str:
    """The largest joint difference [rad] between the generated C and the reference in closed loop."""
    a = metrics["agreement_rad"]
    return (
        "Largest joint difference over the whole run [rad]: "
        + ", ".join(f"{k} {a[k]:.1e}" for k in in_order(a, _RUN_ORDER))
        + "\n"
    )


def windup_table(metrics: dict) -> str:
    """Hold and release: overshoot and largest ``|z|`` with and without anti-windup, per hold time."""
    w = metrics["windup"]
    rows = []
    for hold in sorted(w, key=lambda h: float(h.rstrip("s"))):
        a, b = w[hold]["anti_windup"], w[hold]["without"]
        rows.append(
            [hold, _fmt(a["overshoot_rad"]), _fmt(b["overshoot_rad"]), f"{_fmt(a['z_max'])} / {_fmt(b['z_max'])}"]
        )
    header = [
        "hold",
        "overshoot, anti-windup [rad]",
        "overshoot, without [rad]",
        "max abs z, anti-windup / without [rad·s]",
    ]
    return _table(header, rows)


def summary_markdown(metrics: dict) -> str:
    """``summary.md``: our numbers beside the paper's, from the run's metrics (or ``metrics.json`` loaded)."""
    parts = [
        "# Experiments: our numbers beside the paper's\n",
        "## Scenario J, final joint error at t = 12 s [deg] (paper: Fig. 4 / Section V)\n",
        j_final_table(metrics),
        j_max_error_line(metrics),
        "## Scenario F (paper: Figs 8-10)\n",
        f_table(metrics),
        "## Per-step time of the conversion part, median [µs] (paper: MATLAB, Core i5 3.4 GHz)\n",
        conversion_time_table(metrics),
        "## Generated C against the NumPy reference in closed loop (nominal plant)\n",
        agreement_line(metrics),
    ]
    if "windup" in metrics:
        parts += [
            "## Hold and release: wrist 1 held 0.5 rad short against a 5 N·m limit (not in the paper)\n",
            windup_table(metrics),
        ]
    return "\n".join(parts)


def run_experiments(
    out: str | Path = "results",
    generated: str | Path = "generated",
    figures: bool = True,
    animation: bool = True,
    duration_j: float | None = None,
    duration_f: float | None = None,
    log=print,
) -> dict:
    """Run everything, write ``metrics.json``, ``summary.md``, figures and animation into ``out``."""
    from mpci_codegen.sim.figures import joint_figures, task_figures

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    setup = Setup(generated=generated)
    metrics: dict = {"config": setup.cfg.to_dict(), "J": {}, "F": {}, "agreement_rad": {}}
    fk = setup.ref.fk
    kept = {}
    for plant in ("nominal", "mismatch"):
        t0 = time.perf_counter()
        runs = run_j(setup, plant, duration=duration_j)
        metrics["J"][plant] = {name: joint_metrics(tr, setup.scenario_j) for name, tr in runs.items()}
        objective = {name: objective_values(tr, setup.ref) for name, tr in runs.items()}
        if figures:
            joint_figures(runs, setup.scenario_j, objective, out, plant)
        if plant == "nominal":
            log(f"scenario J, {plant} plant: the C's runs in {time.perf_counter() - t0:.1f} s, the reference's next")
            ref_runs = run_j(setup, plant, backend="reference", duration=duration_j)
            metrics["agreement_rad"].update({f"J/{k}": v for k, v in _max_diff(runs, ref_runs).items()})
        log(f"scenario J, {plant} plant: {time.perf_counter() - t0:.1f} s")
    for plant in ("nominal", "mismatch"):
        t0 = time.perf_counter()
        runs = run_f(setup, plant, duration=duration_f)
        metrics["F"][plant] = {name: task_metrics(tr, fk) for name, tr in runs.items()}
        if plant == "nominal":
            log(f"scenario F, {plant} plant: the C's runs in {time.perf_counter() - t0:.1f} s, the reference's next")
            ref_runs = run_f(setup, plant, backend="reference", duration=duration_f)
            metrics["agreement_rad"].update({f"F/{k}": v for k, v in _max_diff(runs, ref_runs).items()})
            times = conversion_times(setup, runs)
            metrics["conversion_time_median_us"] = {
                k.replace("\n", " "): float(np.median(v) * 1e6) for k, v in times.items()
            }
            kept = runs
        else:
            times = conversion_times(setup, runs)
        if figures:
            errors = {name: task_errors(tr) for name, tr in runs.items()}
            conversion = {name: conversion_errors(tr, fk) for name, tr in runs.items()}
            first = next(iter(runs.values()))
            exp_d = np.array([exp_coords(T) for T in first.T_d])
            exp_c = {name: np.array([exp_coords(T) for T in tr.T]) for name, tr in runs.items()}
            task_figures(runs, errors, conversion, times, exp_d, exp_c, out, plant)
        log(f"scenario F, {plant} plant: {time.perf_counter() - t0:.1f} s")
    if figures:
        from .windup import windup_experiment

        t0 = time.perf_counter()
        metrics["windup"] = windup_experiment(setup, out)
        log(f"hold and release (anti-windup): {time.perf_counter() - t0:.1f} s")
    write_json(out / "metrics.json", metrics)
    (out / "summary.md").write_text(summary_markdown(metrics), encoding="utf-8")
    if animation:
        from mpci_codegen.sim.animation import animate_f

        t0 = time.perf_counter()
        path = animate_f(setup, kept["MPC-I_NIK"], out / "ur5_letter_f.gif", log=log)
        log(f"animation {path}: {time.perf_counter() - t0:.1f} s")
    return metrics


def main(argv: list[str] | None = None) -> int:
    """Command line of the experiments."""
    parser = argparse.ArgumentParser(prog="mpci-experiments", description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="results", help="output folder (default: results)")
    parser.add_argument("--generated", default="generated", help="generated C root (default: generated)")
    parser.add_argument("--no-figures", action="store_true", help="metrics only")
    parser.add_argument("--no-animation", action="store_true", help="skip the GIF")
    args = parser.parse_args(argv)
    run_experiments(
        args.out,
        args.generated,
        figures=not args.no_figures,
        animation=not args.no_animation,
        log=lambda line: print(line, flush=True),
    )
    print(
        f"results in {args.out}/: metrics.json, summary.md, fig*.png"
        + ("" if args.no_animation else ", ur5_letter_f.gif")
    )
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
