"""How a known delay is compensated: the alternatives in the closed loop, on three arms at their robots' rates.

``python -m mpci_codegen.experiments.delay_study --out results`` (``make delay-study``) runs MPC-I
(over its NumPy reference, so that the alternatives plug in) on the shipped FR3 (1 kHz), UR5
(500 Hz) and Gen3 (1 kHz) configurations, along the arms table's joint move, on the nominal and the
mismatch plant, in loops of 1, 2 and 3 periods of delay (otherwise ideal) and the robot's full
preset, with each compensation of :data:`VARIANTS`:

* ``none``: the same gains on the measured state (``[controller] delay = 0``);
* ``model``: the state predicted by the law's double integrator from the commands in flight;
* ``model+integral``: the same plus the integral's estimate of the disturbance, ``−κ z`` (the
  generated C's).

It writes ``results/delay_study.json`` (RMS joint error during the motion, final error, divergence);
``docs/design/delay.md`` renders it (:func:`table`).

Units: errors in degrees, times in s.
"""

from __future__ import annotations

import argparse
import sys
import time
from importlib import resources
from pathlib import Path

import numpy as np
from mpci_codegen.sim.closed_loop import run
from mpci_codegen.sim.plant import MISMATCH, NOMINAL, Plant
from mpci_codegen.sim.robot_loop import RobotLoop
from mpci_codegen.sim.simulate import joint_move

from mpci_codegen.check.reference import Reference
from mpci_codegen.config import load_config
from mpci_codegen.errors import PlantDivergedError
from mpci_codegen.model.robot import robot_for
from mpci_codegen.reports import write_json
from mpci_codegen.runtime.controllers import JointMPCI

from .real_loop import CONFIGS, FINAL, loop_for, tracking

__all__ = ["ROBOTS", "VARIANTS", "LOOPS", "run_case", "run_all", "table", "main"]

#: The arms and their robots' presets: (configuration file, preset, changes to its [controller]).
ROBOTS = {
    "fr3": ("fr3.toml", "fci", {}),
    "ur5_500hz": ("ur5_500hz.toml", "rtde", {}),
    "gen3_1khz": ("gen3_1khz.toml", "kortex", {}),
    # the FR3 with a 5 ms horizon: the rule's gains for 0.3 s (mpci-codegen gains --settling-time 0.3 at p = 5)
    "fr3_p5": (
        "fr3.toml",
        "fci",
        {
            "p": 5,
            "m": 5,
            "gamma_theta": (150.0, 120.0, 90.0, 60.0, 30.0),
            "gamma_w": (0.002, 0.0016, 0.0012, 0.0008, 0.0004),
            "k_i": (0.00172,) * 5,
        },
    ),
}
VARIANTS = ("none", "model", "model+integral")
#: The loops: delay 1, 2, 3 (else ideal) and the robot's preset.
LOOPS = ("delay 1", "delay 2", "delay 3", "preset")
DURATION = 6.0  # [s]: the 4 s move and 2 s at rest


class _ModelOnly(Reference):
    """The prediction without the integral's estimate (``model``)."""

    def predicted(self, q, dq, w_flight, z=None):
        return super().predicted(q, dq, w_flight, None)


def run_case(robot_key: str, plant: str, loop_name: str, variant: str) -> dict:
    """One closed loop: ``{"rms_deg", "final_deg", "diverged", "wall_s"}``."""
    file, preset, changes = ROBOTS[robot_key]
    with resources.as_file(CONFIGS / file) as path:
        cfg = load_config(path)
    cfg = cfg.replace(controller=changes) if changes else cfg
    excluded = cfg.output.gravity == "excluded"
    loop = loop_for(preset, loop_name, excluded)
    law_delay = 0 if variant == "none" else loop.delay
    cfg = cfg.replace(controller={"delay": law_delay})
    robot = robot_for(cfg)
    ref = (_ModelOnly if variant == "model" else Reference)(robot, cfg)
    scen = joint_move(robot)
    model = RobotLoop(Plant(robot, MISMATCH if plant == "mismatch" else NOMINAL), loop, cfg.controller.dt)
    t0 = time.perf_counter()
    try:
        tr = run(JointMPCI(ref), model, scen, cfg.controller.dt, cfg.controller.p, DURATION)
    except PlantDivergedError as exc:
        return {"rms_deg": None, "final_deg": None, "diverged": f"{exc}"[:120], "wall_s": time.perf_counter() - t0}
    err, figures = tracking(tr, scen)
    big = bool(np.max(err) > 90.0)
    return {
        **figures,
        "diverged": "error above 90 deg" if big else None,
        "wall_s": time.perf_counter() - t0,
    }


def run_all(out: Path, robots=tuple(ROBOTS), log=print) -> Path:
    """Every case of the study; writes ``out/delay_study.json``."""
    cases = []
    for robot_key in robots:
        for plant in ("nominal", "mismatch"):
            for loop_name in LOOPS:
                for variant in VARIANTS:
                    res = run_case(robot_key, plant, loop_name, variant)
                    cases.append({"robot": robot_key, "plant": plant, "loop": loop_name, "variant": variant, **res})
                    log(f"{robot_key} {plant} {loop_name} {variant}: {res}")
    return write_json(Path(out) / "delay_study.json", {"duration_s": DURATION, "final_s": FINAL, "cases": cases})


def _fmt(case: dict, key: str) -> str:
    if case["diverged"]:
        return "diverged"
    return f"{case[key]:.3g}"


def table(data: dict) -> str:
    """The study's table in Markdown: RMS during the motion / final error [deg] per variant."""
    lines = [
        "| arm | plant | loop | " + " | ".join(f"{v}: RMS / final [deg]" for v in VARIANTS) + " |",
        "|---|---|---|" + "---:|" * len(VARIANTS),
    ]
    rows: dict[tuple, dict] = {}
    for c in data["cases"]:
        rows.setdefault((c["robot"], c["plant"], c["loop"]), {})[c["variant"]] = c
    for (robot_key, plant, loop_name), by in rows.items():
        loop_label = ROBOTS[robot_key][1] if loop_name == "preset" else loop_name
        cells = [f"{_fmt(by[v], 'rms_deg')} / {_fmt(by[v], 'final_deg')}" if v in by else "—" for v in VARIANTS]
        lines.append(f"| {robot_key} | {plant} | {loop_label} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    """Run the study (module docstring); 0 on success."""
    parser = argparse.ArgumentParser(prog="python -m mpci_codegen.experiments.delay_study", description=__doc__)
    parser.add_argument("--out", default="results", help="output folder (default: results)")
    parser.add_argument("--robot", action="append", choices=list(ROBOTS), help="only these arms (repeatable)")
    args = parser.parse_args(argv)
    path = run_all(Path(args.out), tuple(args.robot) if args.robot else tuple(ROBOTS))
    print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
