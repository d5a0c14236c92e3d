"""The identified design beside the integral's rules on the damped family, on two limited moves.

``python -m mpci_codegen.experiments.identification_study --out results`` runs, in MuJoCo on the
UR5 with the paper's gains and the NumPy plan in the loop, every plant of
:func:`~mpci_codegen.experiments.damping_study.plants` (34: unmodelled damping 0–2 N·m·s/rad ×
payload 0–1.5 kg along or across the flange × link masses ×0.9/×1.1, and four named plants) on
each move of :data:`MOVES` with the laws of :data:`LAWS`, and writes
``results/identification_study.json``; :func:`grid_table` and :func:`failures_table` render it in
``docs/design/integral-under-damping.md``.

The moves: issue 23's (:data:`~mpci_codegen.experiments.damping_study.MOVE`, a quintic over 1.2 s,
``v_max`` 0.9 rad/s, ``a_max`` 6 rad/s²) and *fast J* (Scenario J's motion in 1.5 s, ``v_max`` 1.0
rad/s, ``a_max`` 8 rad/s², as in the constrained experiments), each 20 s simulated. The targets are
those of :func:`~mpci_codegen.experiments.damping_study.criteria`, against unconstrained MPC-I on
the same plant and move.
"""

from __future__ import annotations

import argparse
import sys
import time
import warnings
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np
from mpci_codegen.experiments.damping_study import DURATION as MOVE_DURATION
from mpci_codegen.experiments.damping_study import HORIZON, START, _metrics, criteria, plants
from mpci_codegen.experiments.damping_study import MOVE as ISSUE_MOVE
from mpci_codegen.experiments.identification import controller
from mpci_codegen.sim.closed_loop import run
from mpci_codegen.sim.plant import Plant
from mpci_codegen.sim.scenarios import JointScenario, scenario_j

from mpci_codegen.check.reference import Reference
from mpci_codegen.config import default_config
from mpci_codegen.errors import JointLimitWarning
from mpci_codegen.limits import plan_limits
from mpci_codegen.model.robot import robot_for
from mpci_codegen.reports import write_json
from mpci_codegen.runtime.controllers import JointMPCI

__all__ = ["MOVES", "LAWS", "TARGETS", "run_one", "run_all", "grid_table", "failures_table"]


def _moves() -> dict[str, dict]:
    j = scenario_j()
    return {
        "limited move": dict(start=START, move=ISSUE_MOVE, duration=MOVE_DURATION, v_max=0.9, a_max=6.0),
        "fast J": dict(start=j.theta_init, move=j.theta_end - j.theta_init, duration=1.5, v_max=1.0, a_max=8.0),
    }


#: The moves by name: start and move [rad], duration [s], ``v_max`` [rad/s], ``a_max`` [rad/s²].
MOVES = _moves()
#: The laws compared: unconstrained MPC-I, the generated C's rule without and with the braking rows, the
#: identified design without and with them.
LAWS = ("joint_mpci", "past", "past, braking rows", "identified", "identified, braking rows")
#: The issue's targets (overshoot is recorded beside them).
TARGETS = ("settle", "after", "speed", "torque")


def _context():
    cfg = default_config()
    robot = robot_for(cfg)
    ref = Reference(robot, cfg)
    return cfg, robot, ref


def _controller(law: str, ref, limits):
    if law == "joint_mpci":
        return JointMPCI(ref)
    return controller(ref, limits, identify=law.startswith("identified"), braking=law.endswith("braking rows"))


def run_one(context, law: str, mismatch, move: str) -> dict:
    """One closed loop of ``law`` (a name of :data:`LAWS`) on a plant and a move of :data:`MOVES`."""
    cfg, robot, ref = context
    mv = MOVES[move]
    limits = plan_limits(cfg.replace(limits={"v_max": mv["v_max"], "a_max": mv["a_max"]}), robot)
    scenario = JointScenario(move, mv["start"], mv["start"] + mv["move"], duration=mv["duration"], horizon=HORIZON)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", JointLimitWarning)
        trace = run(
            _controller(law, ref, limits),
            Plant(robot, mismatch),
            scenario,
            cfg.controller.dt,
            cfg.controller.p,
            HORIZON,
        )
    return _metrics(trace, limits, mv["start"], mv["move"], mv["duration"], mv["v_max"])


_CONTEXT: list = []


def _plant_runs(task: tuple[str, str]) -> tuple[str, str, dict]:
    """Every law on one ``(move, plant)``, in a worker process (its context built once)."""
    if not _CONTEXT:
        _CONTEXT.append(_context())
    move, name = task
    return move, name, {law: run_one(_CONTEXT[0], law, plants()[name], move) for law in LAWS}


def run_all(out: str | Path = "results", log=print, workers: int = 2) -> dict:
    """Every law on every plant and move, ``workers`` processes; writes ``identification_study.json`` into ``out``."""
    t0 = time.perf_counter()
    data: dict = {"laws": list(LAWS), "moves": {move: {} for move in MOVES}}
    tasks = [(move, name) for move in MOVES for name in plants()]
    with ProcessPoolExecutor(workers) as pool:
        for move, name, runs in pool.map(_plant_runs, tasks):
            data["moves"][move][name] = runs
            log(f"{move}, {name}: {time.perf_counter() - t0:.0f} s")
    data["wall_s"] = time.perf_counter() - t0
    Path(out).mkdir(parents=True, exist_ok=True)
    write_json(Path(out) / "identification_study.json", data)
    return data


def _verdicts(data: dict, move: str, law: str) -> dict[str, dict[str, bool]]:
    runs = data["moves"][move]
    return {p: criteria(r["joint_mpci"], r[law], p == "nominal") for p, r in runs.items()}


def grid_table(data: dict) -> str:
    """Per move and constrained law: on how many plants each target holds, and all of the issue's together."""
    lines = [
        "| move | law | settle | after | speed | torque | all four | overshoot |",
        "|---|---|---:|---:|---:|---:|---:|---:|",
    ]
    for move in data["moves"]:
        for law in data["laws"][1:]:
            verdicts = _verdicts(data, move, law).values()
            total = len(verdicts)
            counts = [sum(v[k] for v in verdicts) for k in TARGETS]
            every = sum(all(v[k] for k in TARGETS) for v in verdicts)
            over = sum(v["overshoot"] for v in verdicts)
            cells = " | ".join(f"{c} of {total}" for c in [*counts, every, over])
            lines.append(f"| {move} | {law} | {cells} |")
    return "\n".join(lines) + "\n"


def failures_table(data: dict, law: str = "identified, braking rows") -> str:
    """The plants where ``law`` misses one of the issue's targets: what it measured beside ``joint_mpci``."""
    lines = [
        "| move | plant | missed | settled at [s], joint_mpci / this | largest error after [deg] "
        "| its error at the reference's end [deg] | overshoot [deg] | speed over v_max [%], joint_mpci / this |",
        "|---|---|---|---:|---:|---:|---:|---:|",
    ]
    for move in data["moves"]:
        for plant, verdict in _verdicts(data, move, law).items():
            missed = [k for k in TARGETS if not verdict[k]]
            if not missed:
                continue
            base, m = data["moves"][move][plant]["joint_mpci"], data["moves"][move][plant][law]
            lines.append(
                f"| {move} | {plant} | {', '.join(missed)} | {_s(base['settled'])} / {_s(m['settled'])} | "
                f"{base['max_after']:.3g} / {m['max_after']:.3g} | {m['e_end']:.3g} | {m['overshoot']:.2g} | "
                f"{base['speed_pct']:.0f} / {m['speed_pct']:.2f} |"
            )
    return "\n".join(lines) + "\n"


def _s(x: float) -> str:
    return "> 20" if not np.isfinite(x) else f"{x:.2f}"


def main(argv: list[str] | None = None) -> int:
    """``python -m mpci_codegen.experiments.identification_study [--out results]``."""
    parser = argparse.ArgumentParser(
        prog="python -m mpci_codegen.experiments.identification_study", description=__doc__.split("\n")[0]
    )
    parser.add_argument("--out", default="results")
    args = parser.parse_args(argv)
    data = run_all(args.out)
    print(grid_table(data) + "\n" + failures_table(data))
    print(f"{Path(args.out) / 'identification_study.json'} in {data['wall_s']:.0f} s")
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
