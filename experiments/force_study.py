"""How force enters MPC-I's prediction: the designs of :mod:`mpci_codegen.design.force` on the normal axis.

``python -m mpci_codegen.experiments.force_study --out results`` (``make force-study``, under a
minute) steps the desired force from 2 to 10 N at 1 s, the tip resting on the surface, with the
FR3's MPC-I gains at 1 kHz (``configs/fr3.toml``), one period of delay and 0.05 N of sensor
noise, on surfaces of 1e4 and 1e5 N/m and three plants (:data:`PLANTS`: the model exact; a
heavier arm whose payload the model lacks; a lighter one), for each design of :data:`VARIANTS`.
For the kept design it also sweeps the error of the stiffness its prediction holds
(:data:`RATIOS`). Figures per run (:func:`step_metrics`): overshoot of the step [%], 2 % settling
time [s], static error (mean over the last 0.5 s) [N], the force's standard deviation there
[N]. It writes ``results/force_study.json``; ``docs/design/force.md`` renders it (:func:`table`,
:func:`ratio_table`).

Units: N, s, m.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
from importlib import resources
from pathlib import Path

import numpy as np

from mpci_codegen.config import load_config
from mpci_codegen.design.force import Axis, Design, simulate
from mpci_codegen.design.loop import LoopGains
from mpci_codegen.reports import write_json

__all__ = [
    "VARIANTS",
    "TUNING",
    "PLANTS",
    "STIFFNESSES",
    "RATIOS",
    "step_metrics",
    "run_all",
    "table",
    "ratio_table",
    "tuning_table",
    "main",
]

#: The designs compared, by label, with their constants (``k_hat`` 0: the prediction holds the true stiffness;
#: the baselines': of :data:`TUNING`, those settling within 0.3 s on both surfaces with the least worst overshoot).
VARIANTS = {
    "stiffness in the prediction, F_d forward": Design("stiffness, F_d forward", k_hat=0.0),
    "the same, its stiffness estimated (from 3e5 N/m, margin 1.5)": Design(
        "stiffness, F_d forward", k_hat=1.0, estimate=(3e3, 3e5), margin=1.5
    ),
    "stiffness in the prediction, measured F forward": Design("stiffness", k_hat=0.0),
    "admittance around MPC-I (M_a 1 kg, D_a 600 N·s/m)": Design("admittance", m_a=1.0, d_a=600.0),
    "parallel force PI (K_P 0.2, K_I 20 1/s)": Design("force PI", k_p=0.2, k_i=20.0),
}
#: The baselines' constants tried (:func:`tuning_table`): the admittance's damping [N·s/m], the PI's (K_P, K_I [1/s]).
TUNING = {
    "admittance": [Design("admittance", m_a=1.0, d_a=d_a) for d_a in (300.0, 600.0, 1000.0, 2000.0, 4000.0)],
    "force PI": [
        Design("force PI", k_p=kp, k_i=ki) for kp, ki in ((0.2, 20.0), (0.5, 50.0), (1.0, 50.0), (0.5, 100.0))
    ],
}
#: The kept design, swept over the stiffness its prediction holds.
KEPT = "stiffness in the prediction, F_d forward"
#: The plants: (mass error factor α, disturbance d [m/s²] along the normal, into the surface).
PLANTS = {"exact": (1.0, 0.0), "heavier (payload)": (0.7, 1.6), "lighter": (1.4, -1.6)}
STIFFNESSES = (1e4, 1e5)  # [N/m]
#: True stiffness over the one the prediction holds.
RATIOS = (0.33, 0.5, 1.0, 2.0, 3.0)
F_START, F_STEP, T_STEP, T_END = 2.0, 10.0, 1.0, 2.5  # [N], [N], [s], [s]
STATIC = 0.5  # [s]


def _gains() -> LoopGains:
    with resources.as_file(resources.files("mpci_codegen") / "configs" / "fr3.toml") as path:
        return LoopGains.from_config(load_config(path))


def step_metrics(t: np.ndarray, f: np.ndarray) -> dict:
    """The step's figures (module docstring); ``diverged`` where the force left the numbers or 1 kN."""
    if not np.all(np.isfinite(f)) or np.max(np.abs(f)) > 1e3:
        return {"diverged": True}
    after, last = t >= T_STEP, t >= t[-1] - STATIC
    outside = np.flatnonzero((np.abs(f - F_STEP) > 0.02 * F_STEP) & after)
    return {
        "diverged": False,
        "overshoot_pct": float(100.0 * (f[after].max() - F_STEP) / (F_STEP - F_START)),
        "settling_s": float(t[outside[-1]] - T_STEP) if outside.size else 0.0,
        "static_error_n": float(np.mean(f[last]) - F_STEP),
        "std_n": float(np.std(f[last])),
    }


def _run(g: LoopGains, design: Design, k: float, plant: str) -> dict:
    alpha, d = PLANTS[plant]
    res = simulate(g, design, Axis(k=k, alpha=alpha, d=d), lambda t: F_START if t < T_STEP else F_STEP, T_END,
                   x0=F_START / k)  # fmt: skip
    return step_metrics(res["t"], res["f"])


def run_all(out: Path) -> Path:
    """Every run; writes ``out/force_study.json``."""
    g = _gains()
    runs = []
    for label, design in VARIANTS.items():
        for k in STIFFNESSES:
            for plant in PLANTS:
                d = design if design.k_hat else dataclasses.replace(design, k_hat=k)
                runs.append({"design": label, "k": k, "plant": plant, **_run(g, d, k, plant)})
    sweep = []
    for k in STIFFNESSES:
        for ratio in RATIOS:
            for plant in PLANTS:
                d = Design(VARIANTS[KEPT].name, k_hat=k / ratio)
                sweep.append({"k": k, "ratio": ratio, "plant": plant, **_run(g, d, k, plant)})
    tuning = [
        {"design": d.name, "d_a": d.d_a, "k_p": d.k_p, "k_i": d.k_i, "k": k, "plant": plant, **_run(g, d, k, plant)}
        for designs in TUNING.values()
        for d in designs
        for k in STIFFNESSES
        for plant in PLANTS
    ]
    data = {
        "gains": {"sigma0": g.sigma0, "sigma1": g.sigma1, "kappa": g.kappa},
        "runs": runs,
        "ratios": sweep,
        "tuning": tuning,
    }
    return write_json(Path(out) / "force_study.json", data)


def _cell(r: dict) -> str:
    if r["diverged"]:
        return "diverged"
    return f"{r['overshoot_pct']:.1f} % / {r['settling_s']:.3f} s / {r['static_error_n']:+.3f} N"


def table(data: dict) -> str:
    """Overshoot / 2 % settling / static error per design, surface and plant."""
    cols = [(k, p) for k in STIFFNESSES for p in PLANTS]
    lines = ["| design | " + " | ".join(f"{k:.0e} N/m, {p}" for k, p in cols) + " |", "|---|" + "---|" * len(cols)]
    for label in VARIANTS:
        by = {(r["k"], r["plant"]): r for r in data["runs"] if r["design"] == label}
        lines.append(f"| {label} | " + " | ".join(_cell(by[c]) for c in cols) + " |")
    return "\n".join(lines)


def ratio_table(data: dict) -> str:
    """The kept design against the error of its stiffness: the worst plant's overshoot and settling."""
    lines = [
        "| true / predicted stiffness | " + " | ".join(f"{k:.0e} N/m" for k in STIFFNESSES) + " |",
        "|---|---|---|",
    ]
    for ratio in RATIOS:
        cells = []
        for k in STIFFNESSES:
            rs = [r for r in data["ratios"] if r["k"] == k and r["ratio"] == ratio]
            if any(r["diverged"] for r in rs):
                cells.append("diverged")
                continue
            cells.append(f"{max(r['overshoot_pct'] for r in rs):.1f} % / {max(r['settling_s'] for r in rs):.3f} s")
        lines.append(f"| {ratio:g} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def tuning_table(data: dict) -> str:
    """The baselines' constants tried: the worst plant's overshoot / settling time on each surface."""
    head = "| design | constants | " + " | ".join(f"{k:.0e} N/m" for k in STIFFNESSES) + " |"
    lines = [head, "|---|---|" + "---|" * len(STIFFNESSES)]
    groups: dict = {}
    for r in data["tuning"]:
        what = f"D_a {r['d_a']:g} N·s/m" if r["design"] == "admittance" else f"K_P {r['k_p']:g}, K_I {r['k_i']:g} 1/s"
        groups.setdefault((r["design"], what), []).append(r)
    for (name, what), rs in groups.items():
        cells = []
        for k in STIFFNESSES:
            on = [r for r in rs if r["k"] == k]
            if any(r["diverged"] for r in on):
                cells.append("diverged")
            else:
                cells.append(f"{max(r['overshoot_pct'] for r in on):.1f} % / {max(r['settling_s'] for r in on):.3f} s")
        lines.append(f"| {name} | {what} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    """Run the study (module docstring); 0 on success."""
    parser = argparse.ArgumentParser(prog="python -m mpci_codegen.experiments.force_study", description=__doc__)
    parser.add_argument("--out", default="results", help="output folder (default: results)")
    path = run_all(Path(parser.parse_args(argv).out))
    print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
