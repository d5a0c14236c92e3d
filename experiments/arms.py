"""Every arm of the table: code generation, verify and closed loops, one command.

``python -m mpci_codegen.experiments.arms --out results`` (``make arms``) runs, for each arm of
:data:`ARMS` (the UR3, UR5 and UR10, the Panda, xarm7, z1, kinova, so101 from
``example-robot-data``, and MuJoCo Menagerie's Kinova Gen3 MJCF):

1. ``codegen`` and ``verify`` of its configuration (:func:`arm_config`) into a scratch folder;
2. joint-space MPC and MPC-I on the nominal and the mismatch plant along the ``joint``
   scenario of :mod:`.simulate` (a quintic +0.3 rad on every joint over 4 s, 8 s simulated):
   the largest final error over the joints, and whether the simulation diverged;
3. the 10 cm task-space line of :mod:`.task_line` with MPC-I_NIK (position-only below 6
   joints), on both plants: the largest and final position error, and the joint drift (the
   self-motion accumulated in the null space of the task) on the arms with joints to spare.

It writes ``results/arms.json``; :func:`table` renders it in ``docs/arms.md``.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from mpci_codegen.sim.alpha import alpha_range
from mpci_codegen.sim.plant import MISMATCH, NOMINAL, Plant
from mpci_codegen.sim.simulate import simulate

from mpci_codegen.config import ControllerConfig
from mpci_codegen.control.posture import range_middle
from mpci_codegen.errors import MpciError, PlantBuildError, PlantDivergedError
from mpci_codegen.laws import law_names
from mpci_codegen.model.robot import robot_for
from mpci_codegen.reports import write_json

from .paper import in_order

__all__ = [
    "ARMS",
    "UR_FAMILY",
    "PAPER_GAINS",
    "GAINS",
    "RULE_MAX_ITER",
    "alpha_range",
    "rule_gains",
    "arm_config",
    "verify_record",
    "run_arm",
    "run_arms",
    "run_all",
    "table",
    "line_table",
    "main",
]

ARMS = ("ur3", "ur5", "ur10", "panda", "xarm7", "z1", "kinova", "so101", "gen3")
UR_FAMILY = ("ur3", "ur5", "ur10")
#: The arms that keep the paper's gains (its own arm); the others get :func:`rule_gains`.
PAPER_GAINS = ("ur5",)
#: The settling times asked of the gains rule, fastest first [s]: the first it reaches is taken.
SETTLING_TIMES = (0.1, 0.125, 0.15, 0.175, 0.2, 0.25, 0.3, 0.35, 0.4, 0.5, 0.55, 0.6, 0.7, 0.8, 1.0, 1.25, 1.525)
#: The rule's margin on the α range: the range is measured on the plant the gains are for, so
#: less than the rule's default 2 (which, asked of the same arms, leaves the kinova 0.13°, the
#: Gen3 0.34° and the UR10 1.3° off at its fastest, 0.55 s).
MARGIN = 1.25
#: Where the task-space line starts, where the arm's makers give a posture [rad]: the UR arms at the
#: paper's Scenario J start; the Panda at Franka's "ready" posture; the Gen3 at its MJCF's "home"
#: keyframe. The others start at the best-conditioned of :func:`line_start`'s candidates.
HOME = {
    **{ur: (0.0, -np.pi / 2, np.pi / 2, -np.pi / 2, -np.pi / 2, 0.0) for ur in ("ur3", "ur5", "ur10")},
    "panda": (0.0, -np.pi / 4, 0.0, -3 * np.pi / 4, 0.0, np.pi / 2, np.pi / 4),
    "gen3": (0.0, 0.26179939, 3.14159265, -2.26892803, 0.0, 0.95993109, 1.57079633),
}
#: A start whose Jacobian's smallest singular value is below this is not taken (near a singularity).
SIGMA_MIN = 0.05
#: Control periods other than the configuration's default (the paper's 25 ms) [s], per arm. The
#: z1's joints are light against their dry friction (1–2 N·m); the slow mode that friction leaves
#: decays no faster than the loop's stiffness allows (``docs/arms.md``), which needs a shorter period.
PERIODS: dict[str, float] = {"z1": 0.01}
DEFAULT_DT = ControllerConfig().controller.dt
#: Gains given by hand, per arm (``[controller]`` values), over the rule's.
GAINS: dict[str, dict] = {}
#: The targets of the table, on arms with at least 6 joints: MPC-I's final error [deg] and its ratio to MPC's.
TARGET_MPCI_DEG, TARGET_RATIO = 0.05, 10.0


def rule_gains(cfg: ControllerConfig, robot) -> dict:
    """The gains rule's weights for an arm (:mod:`mpci_codegen.design`), and what was asked.

    The α range is the standard mismatch's (:func:`alpha_range`), the margin :data:`MARGIN`;
    the settling time the fastest of :data:`SETTLING_TIMES` the rule reaches for it. The paper's 1.525 s leaves
    the joints whose α is far below 1 poorly damped (see ``docs/arms.md``).
    """
    from mpci_codegen.design import GainSpec, propose
    from mpci_codegen.errors import InfeasibleGainsError

    lo, hi = alpha_range(robot)
    for ts in SETTLING_TIMES:
        try:
            prop = propose(GainSpec.for_config(cfg, settling_time=ts, alpha_min=lo, alpha_max=hi, margin=MARGIN))
        except InfeasibleGainsError:
            continue
        weights = {"gamma_theta": prop.gamma_theta, "gamma_w": prop.gamma_w, "k_i": prop.k_i}
        return {"weights": weights, "settling_time": ts, "alpha": [lo, hi], "margin": MARGIN}
    raise InfeasibleGainsError(
        "settling_time", f"no settling time of {SETTLING_TIMES} is reached for alpha in [{lo:.3g}, {hi:.3g}]"
    )


def line_start(name: str, cfg: ControllerConfig, robot) -> tuple[np.ndarray, float]:
    """The task-space line's start, away from singularities.

    :data:`HOME`'s posture, else the middle of the ranges, whichever first has a smallest
    singular value of the task Jacobian of at least :data:`SIGMA_MIN`; else the best conditioned
    of 200 seeded postures within the ranges (±π where a joint has none). At the middle of its
    ranges the UR is stretched out and singular, and so are the kinova and the Gen3. Returns
    the posture and that singular value.
    """
    from mpci_codegen.check.reference import Reference

    ref = Reference(robot, cfg)
    jac = ref.body_jacobian if ref.task_rows == 6 else ref.position_jacobian

    def sigma(q):
        return float(np.linalg.svd(jac(q), compute_uv=False)[-1])

    for q in ([np.array(HOME[name])] if name in HOME else []) + [range_middle(robot)]:
        if sigma(q) >= SIGMA_MIN:
            return q, sigma(q)
    lo = np.where(np.isfinite(robot.lower), robot.lower, -np.pi)
    hi = np.where(np.isfinite(robot.upper), robot.upper, np.pi)
    rng = np.random.default_rng(0)
    samples = rng.uniform(lo + 0.1 * (hi - lo), hi - 0.1 * (hi - lo), size=(200, robot.n))
    best = max(samples, key=sigma)
    return best, sigma(best)


#: The solver's budget with the gains rule's stiff gains, as verify asks for it (``[limits] max_iter``):
#: with every kind of limit, the two plans of a step where a limit engages need up to about 900
#: iterations on the 7-joint arms, more than the default 500 (the recipe's arms too, docs/new-arm.md).
RULE_MAX_ITER = 2000


def arm_config(name: str, gains: dict | None = None) -> ControllerConfig:
    """The configuration of arm ``name``: every law that applies, with ``gains`` (``[controller]`` values).

    With gains given (the rule's), the solver's budget is :data:`RULE_MAX_ITER`.
    """
    laws = tuple(law for law in law_names() if law != "task_ik" or name in UR_FAMILY)
    period = {"dt": PERIODS[name]} if name in PERIODS else {}
    return ControllerConfig.from_dict(
        {
            "robot": {"name": name},
            "controller": {**period, **(gains or {})},
            "limits": {"max_iter": RULE_MAX_ITER} if gains else {},
            "output": {"laws": laws, "prefix": f"mpci_{name}"},
        }
    )


def _final(result, law) -> float:
    return float(np.abs(result.metrics[law]["final_error_deg"]).max())


def verify_record(cfg: ControllerConfig, generated: Path, samples: int = 200) -> dict:
    """Verify of ``generated/<cfg.name>``, as the tables record it.

    ``passed``, the measures ``failed`` (``law.output``), the worst ratio of a measure to its
    bound, the number of laws, and the most solver iterations of a step (0 without a constrained
    law); the iterations are bounded by the configuration's own budget.
    """
    from mpci_codegen.check.verify import tolerances, verify_folder

    worst, _ = verify_folder(cfg, generated, samples=samples)
    bounds = tolerances(cfg.output.precision, {"max_iter": cfg.limits.budget})
    pairs = [(err, bounds[law][o], f"{law}.{o}") for law, outs in worst.items() for o, err in outs.items()]
    ratio = max(err / bound if bound > 0 else (0.0 if err == 0 else np.inf) for err, bound, _ in pairs)
    failed = [name for err, bound, name in pairs if err > bound]
    iterations = max((float(outs["iterations"]) for outs in worst.values() if "iterations" in outs), default=0.0)
    return {
        "passed": not failed,
        "failed": failed,
        "worst_over_bound": float(ratio),
        "laws": len(worst),
        "iterations": iterations,
    }


def run_arm(name: str, generated: Path, samples: int = 200, log=print) -> dict:
    """Everything the table says of one arm (see the module docstring)."""
    from mpci_codegen.emit.generate import emit

    t0 = time.perf_counter()
    cfg = arm_config(name)
    robot = robot_for(cfg)
    chosen = None
    if name in GAINS:
        cfg, source = arm_config(name, GAINS[name]), "by hand"
    elif name not in PAPER_GAINS:
        chosen = rule_gains(cfg, robot)
        cfg, source = arm_config(name, chosen["weights"]), "rule"
    else:
        source = "paper"
    out: dict = {
        "n": robot.n,
        "source": robot.source_format,
        "locked": sorted(robot.locked),
        "continuous": list(robot.continuous),
        "terms": {k: v for k, v in robot.terms.source.items() if v != "none"},
        "gains": source,
        "dt": cfg.controller.dt,
        "controller": {
            "gamma_theta": list(cfg.controller.gamma_theta),
            "gamma_w": list(cfg.controller.gamma_w),
            "k_i": list(cfg.controller.k_i),
        },
    }
    if chosen is not None:
        out["rule"] = {"settling_time": chosen["settling_time"], "alpha": chosen["alpha"]}
    try:
        emit(cfg, generated)
        out["verify"] = verify_record(cfg, generated, samples)
    except MpciError as exc:
        out["verify"] = {"passed": False, "error": str(exc)}
        log(f"{name}: {exc}")
        return out
    out["joint"] = {}
    for plant in ("nominal", "mismatch"):
        try:
            res = simulate(cfg, "joint", plant, generated=generated, out=None)
            out["joint"][plant] = {law: _final(res, law) for law in res.metrics}
            out["joint"][plant]["notes"] = [n for n in res.notes if n.startswith("integrator")]
        except PlantDivergedError as exc:
            out["joint"][plant] = {"diverged": str(exc)}
        except PlantBuildError as exc:  # MuJoCo refuses the arm's own model: recorded, the table goes on
            out["joint"][plant] = {"error": str(exc)}
    if "task_nik" in cfg.output.laws:
        out["line_start"], out["line"] = _line(name, cfg, robot, generated)
    else:
        out["line"] = {}
    out["wall_s"] = time.perf_counter() - t0
    log(f"{name}: {out['wall_s']:.1f} s")
    return out


def _line(name: str, cfg: ControllerConfig, robot, generated: Path) -> tuple[dict, dict]:
    """The task line of an arm on both plants: ``(its start, {plant: errors and drift})``."""
    from mpci_codegen.sim.task_line import run_line

    from mpci_codegen.emit.generate import emit
    from mpci_codegen.runtime.library import GeneratedLibrary

    start, sigma = line_start(name, cfg, robot)
    # the posture objective rests where the line starts, so that it does not pull the arm away
    line_cfg = cfg
    if robot.n > 6:  # a folder of its own with the task law alone, resting at the start
        rest = tuple(float(x) for x in start)
        laws = ("rnea", "fk", "nik_preview", "task_nik")
        line_cfg = cfg.replace(
            task={"rest_posture": rest}, output={"laws": laws, "prefix": f"{cfg.output.prefix}_line"}
        )
        emit(line_cfg, generated)
    lib = GeneratedLibrary(generated / line_cfg.name)
    line = {}
    for plant, mismatch in (("nominal", NOMINAL), ("mismatch", MISMATCH)):
        try:
            res = run_line(robot, line_cfg, lib, Plant(robot, mismatch), start=start)
            line[plant] = {
                "max_mm": res.max_position_error * 1e3,
                "final_mm": res.final_position_error * 1e3,
                "drift_rad": res.drift,
                "sigma_min": res.sigma_min,
            }
        except PlantDivergedError as exc:
            line[plant] = {"diverged": str(exc)}
        except MpciError as exc:
            line[plant] = {"error": str(exc)}
    return {"q": start.tolist(), "sigma_min": sigma}, line


def run_arms(run, arms, out: str | Path, file: str, samples: int = 200, log=print) -> dict:
    """``run(name, scratch folder, samples, log)`` for every arm, in one scratch folder; writes ``out/file``."""
    t0 = time.perf_counter()
    data: dict = {"arms": {}, "targets": {"mpci_final_deg": TARGET_MPCI_DEG, "ratio": TARGET_RATIO}}
    with tempfile.TemporaryDirectory() as tmp:
        for name in arms:
            data["arms"][name] = run(name, Path(tmp), samples, log)
    data["wall_s"] = time.perf_counter() - t0
    write_json(Path(out) / file, data)  # its folder made if missing
    return data


def run_all(out: str | Path = "results", arms=ARMS, samples: int = 200, log=print) -> dict:
    """:func:`run_arm` for every arm; writes ``arms.json`` into ``out``."""
    return run_arms(run_arm, arms, out, "arms.json", samples, log)


def _cell(x) -> str:
    return "—" if x is None else f"{x:.3g}"


def line_table(data: dict) -> str:
    """The task-space line per arm and plant: largest and final position error [mm], drift [rad]."""
    lines = [
        "| arm | n | law | nominal: largest | final | drift | mismatch: largest | final | drift |",
        "|---|---:|---|---:|---:|---:|---:|---:|---:|",
    ]
    for name in in_order(data["arms"], ARMS):
        a = data["arms"][name]
        cells = []
        for plant in ("nominal", "mismatch"):
            r = a.get("line", {}).get(plant)
            if r is None:
                cells += ["—"] * 3
            elif "max_mm" not in r:
                cells += ["diverged" if "diverged" in r else "error", "", ""]
            else:
                drift = _cell(r["drift_rad"]) if a["n"] > (6 if a["n"] >= 6 else 3) else "—"
                cells += [_cell(r["max_mm"]), _cell(r["final_mm"]), drift]
        law = "pose" if a["n"] >= 6 else "position only"
        lines.append(f"| {name} | {a['n']} | {law} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def table(data: dict) -> str:
    """The table of ``docs/arms.md``: per arm, verify and the joint-space final errors [deg]."""
    head = (
        "| arm | n | from | gains | verify | nominal: MPC | MPC-I | mismatch: MPC | MPC-I | MPC / MPC-I "
        "| MPC-I within target |"
    )
    lines = [head, "|---|---:|---|---|---|---:|---:|---:|---:|---:|---|"]
    for name in in_order(data["arms"], ARMS):
        a = data["arms"][name]
        v = a.get("verify", {})
        verdict = "pass" if v.get("passed") else "**fail**: " + ", ".join(f"`{f}`" for f in v.get("failed", []))
        cells = []
        ok = None
        for plant in ("nominal", "mismatch"):
            j = a.get("joint", {}).get(plant, {})
            if "diverged" in j:
                cells += ["diverged", "diverged"]
                ok = False
                continue
            cells += [_cell(j.get("MPC")), _cell(j.get("MPC-I"))]
        mm = a.get("joint", {}).get("mismatch", {})
        ratio = mm["MPC"] / max(mm["MPC-I"], 1e-12) if "MPC" in mm and "MPC-I" in mm else None
        if ok is None and ratio is not None:
            mpci = max(a["joint"][p]["MPC-I"] for p in ("nominal", "mismatch"))
            ok = mpci < TARGET_MPCI_DEG and ratio >= TARGET_RATIO
        target = "—" if a["n"] < 6 else ("yes" if ok else "**no**")
        src = a["source"].upper() + (f", locked {', '.join(a['locked'])}" if a["locked"] else "")
        gains = a.get("gains", "paper")
        if "rule" in a:
            lo, hi = a["rule"]["alpha"]
            gains = f"rule: {a['rule']['settling_time']:g} s, α {lo:.2f}–{hi:.2f}"
        if a.get("dt", DEFAULT_DT) != DEFAULT_DT:
            gains += f", Δt {a['dt'] * 1e3:g} ms"
        lines.append(
            f"| {name} | {a['n']} | {src} | {gains} | {verdict} | "
            + " | ".join(cells)
            + f" | {_cell(ratio)} | {target} |"
        )
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    """``python -m mpci_codegen.experiments.arms [--out results] [--arms ur5,gen3] [--samples N]``."""
    parser = argparse.ArgumentParser(prog="python -m mpci_codegen.experiments.arms", description=__doc__.split("\n")[0])
    parser.add_argument("--out", default="results")
    parser.add_argument("--arms", default=",".join(ARMS), help="comma-separated names (default: all)")
    parser.add_argument("--samples", type=int, default=200, help="verify's random inputs per law")
    args = parser.parse_args(argv)
    data = run_all(args.out, tuple(a for a in args.arms.split(",") if a), args.samples)
    print(table(data) + "\n" + line_table(data))
    print(f"{Path(args.out) / 'arms.json'} in {data['wall_s']:.0f} s")
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
