"""Every arm of the table: code generation, verify and closed loops, one command.

``python -m mpci_codegen.sim.arms --out results`` (``make arms``) runs, for each arm of
:data:`ARMS` (the UR3, UR5 and UR10, the Panda, xarm7, z1, kinova, so101 from
``example-robot-data``, and MuJoCo Menagerie's Kinova Gen3 MJCF):

1. ``codegen`` and ``verify`` of its configuration (:func:`arm_config`) into a scratch folder;
2. joint-space MPC and MPC-I on the nominal and the mismatch plant along the ``joint``
   scenario of :mod:`.simulate` (a quintic +0.3 rad on every joint over 4 s, 8 s simulated):
   the largest final error over the joints, and whether the simulation diverged;
3. where :mod:`.task_line` is present, the 10 cm task-space line with MPC-I_NIK.

It writes ``results/arms.json``; :func:`table` renders it in ``docs/arms.md``.
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from mpci_codegen.config import ControllerConfig
from mpci_codegen.errors import MpciError, PlantDivergedError
from mpci_codegen.laws import LAW_NAMES, QP_LAW_NAMES
from mpci_codegen.model.robot import robot_for

from .experiments import in_order
from .simulate import simulate

__all__ = ["ARMS", "UR_FAMILY", "GAINS", "arm_config", "run_arm", "run_all", "table", "main"]

ARMS = ("ur3", "ur5", "ur10", "panda", "xarm7", "z1", "kinova", "so101", "gen3")
UR_FAMILY = ("ur3", "ur5", "ur10")
#: Gains other than the paper's, per arm (``[controller]`` values), where the paper's do not suit.
GAINS: dict[str, dict] = {}
#: The targets of the table, on arms with at least 6 joints: MPC-I's final error [deg] and its ratio to MPC's.
TARGET_MPCI_DEG, TARGET_RATIO = 0.05, 10.0


def arm_config(name: str) -> ControllerConfig:
    """The configuration of arm ``name``: the paper's controller (or :data:`GAINS`), every law that applies."""
    laws = tuple(law for law in LAW_NAMES + QP_LAW_NAMES if law != "task_ik" or name in UR_FAMILY)
    return ControllerConfig(robot=name, laws=laws, prefix=f"mpci_{name}", **GAINS.get(name, {}))


def _final(result, law) -> float:
    return float(np.abs(result.metrics[law]["final_error_deg"]).max())


def run_arm(name: str, generated: Path, samples: int = 200, log=print) -> dict:
    """Everything the table says of one arm (see the module docstring)."""
    from mpci_codegen.check.verify import tolerances, verify_folder
    from mpci_codegen.emit.generate import emit

    t0 = time.perf_counter()
    cfg = arm_config(name)
    robot = robot_for(cfg)
    out: dict = {
        "n": robot.n,
        "source": robot.source_format,
        "locked": sorted(robot.locked),
        "continuous": list(robot.continuous),
        "terms": {k: v for k, v in robot.terms.source.items() if v != "none"},
        "gains": "table" if name in GAINS else "paper",
    }
    try:
        emit(cfg, generated)
        worst, _ = verify_folder(cfg, generated, samples=samples)
        bounds = tolerances(cfg.precision)
        pairs = [(err, bounds[law][o]) for law, outs in worst.items() for o, err in outs.items()]
        ratio = max(err / bound if bound > 0 else (0.0 if err == 0 else np.inf) for err, bound in pairs)
        out["verify"] = {
            "passed": bool(all(e <= b for e, b in pairs)),
            "worst_over_bound": float(ratio),
            "laws": len(worst),
        }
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
    out["wall_s"] = time.perf_counter() - t0
    log(f"{name}: {out['wall_s']:.1f} s")
    return out


def run_all(out: str | Path = "results", arms=ARMS, samples: int = 200, log=print) -> dict:
    """:func:`run_arm` for every arm; writes ``arms.json`` into ``out``."""
    t0 = time.perf_counter()
    data: dict = {"arms": {}, "targets": {"mpci_final_deg": TARGET_MPCI_DEG, "ratio": TARGET_RATIO}}
    with tempfile.TemporaryDirectory() as tmp:
        for name in arms:
            data["arms"][name] = run_arm(name, Path(tmp), samples, log)
    data["wall_s"] = time.perf_counter() - t0
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "arms.json").write_text(json.dumps(data, indent=2, sort_keys=True) + "\n", encoding="utf-8")
    return data


def _cell(x) -> str:
    return "—" if x is None else f"{x:.3g}"


def table(data: dict) -> str:
    """The table of ``docs/arms.md``: per arm, verify and the joint-space final errors [deg]."""
    head = (
        "| arm | n | from | verify | nominal: MPC | MPC-I | mismatch: MPC | MPC-I | MPC / MPC-I | MPC-I within target |"
    )
    lines = [head, "|---|---:|---|---|---:|---:|---:|---:|---:|---|"]
    for name in in_order(data["arms"], ARMS):
        a = data["arms"][name]
        v = a.get("verify", {})
        verdict = "pass" if v.get("passed") else "**fail**"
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
        lines.append(
            f"| {name} | {a['n']} | {src} | {verdict} | " + " | ".join(cells) + f" | {_cell(ratio)} | {target} |"
        )
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    """``python -m mpci_codegen.sim.arms [--out results] [--arms ur5,gen3] [--samples N]``."""
    parser = argparse.ArgumentParser(prog="python -m mpci_codegen.sim.arms", description=__doc__.split("\n")[0])
    parser.add_argument("--out", default="results")
    parser.add_argument("--arms", default=",".join(ARMS), help="comma-separated names (default: all)")
    parser.add_argument("--samples", type=int, default=200, help="verify's random inputs per law")
    args = parser.parse_args(argv)
    data = run_all(args.out, tuple(a for a in args.arms.split(",") if a), args.samples)
    print(table(data))
    print(f"{Path(args.out) / 'arms.json'} in {data['wall_s']:.0f} s")
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
