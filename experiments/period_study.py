"""How the z1's dry friction is met: the control period against the integral gain, simulated.

``python -m mpci_codegen.experiments.period_study --out results`` (part of ``make arms``) runs the
``joint`` scenario of :mod:`.simulate` (a quintic +0.3 rad on every joint over 4 s, 8 s
simulated) on the z1, whose URDF gives every joint a Coulomb friction of 1–2 N·m that the
plant has (MuJoCo's ``frictionloss``) and the laws do not. MPC and MPC-I run over the NumPy
reference with the gains rule's weights (:func:`.arms.rule_gains`: the fastest settling time
the rule reaches) at two control periods, the default 25 ms (the paper's) and :data:`.arms.PERIODS`' 10 ms,
and with the rule's ``k_i`` scaled by :data:`K_I_SCALES`.

It writes ``results/period_study.json``; :func:`table` renders it in ``docs/arms.md``.
"""

from __future__ import annotations

import sys

import numpy as np
from mpci_codegen.sim.closed_loop import run
from mpci_codegen.sim.plant import MISMATCH, NOMINAL, Plant
from mpci_codegen.sim.simulate import joint_errors, joint_move

from mpci_codegen.check.reference import Reference
from mpci_codegen.model.robot import robot_for
from mpci_codegen.reports import markdown_table, study_main
from mpci_codegen.runtime.controllers import JointMPC, JointMPCI

from .arms import DEFAULT_DT, arm_config, rule_gains
from .arms import PERIODS as ARM_PERIODS

__all__ = ["ROBOT", "DTS", "K_I_SCALES", "study", "table", "main"]

ROBOT = "z1"
#: The control periods compared [s]: the default and the one :data:`.arms.PERIODS` gives the z1.
DTS = (DEFAULT_DT, ARM_PERIODS[ROBOT])
#: The factors on the rule's integral gain ``k_i``.
K_I_SCALES = (1.0, 1.25, 1.5, 2.0)


def study(log=print) -> dict:
    """Every period and ``k_i`` factor on the nominal and the mismatch plant: final errors [deg]."""
    out: dict = {"robot": ROBOT, "scenario": "joint", "runs": []}
    for dt in DTS:
        base = arm_config(ROBOT).replace(controller={"dt": dt})
        robot = robot_for(base)
        chosen = rule_gains(base, robot)
        scenario = joint_move(robot)
        for scale in K_I_SCALES:
            weights = dict(chosen["weights"], k_i=tuple(scale * k for k in chosen["weights"]["k_i"]))
            cfg = base.replace(controller=weights)
            ref = Reference(robot, cfg)
            row = {"dt": dt, "settling_time": chosen["settling_time"], "k_i_scale": scale}
            for pname, mismatch in (("nominal", NOMINAL), ("mismatch", MISMATCH)):
                plant = Plant(robot, mismatch)  # the closed loop resets it for each law
                for law, cls in (("MPC", JointMPC), ("MPC-I", JointMPCI)):
                    err = joint_errors(run(cls(ref), plant, scenario, cfg.controller.dt, cfg.controller.p), scenario)
                    row[f"{pname} {law}"] = float(np.abs(err[-1]).max())
            log(f"dt {dt:g} s, k_i x{scale:g}: done")
            out["runs"].append(row)
    return out


def table(data: dict) -> str:
    """The study as Markdown: the largest final error over the joints [deg], and MPC's over MPC-I's."""
    columns = ("Δt [ms]", "rule's settling [s]", "`k_i` ×", "nominal: MPC", "MPC-I", "mismatch: MPC", "MPC-I")
    keys = ("nominal MPC", "nominal MPC-I", "mismatch MPC", "mismatch MPC-I")
    rows = [
        (
            f"{r['dt'] * 1e3:g}",
            f"{r['settling_time']:g}",
            f"{r['k_i_scale']:g}",
            *(f"{r[k]:.3g}" for k in keys),
            f"{r['mismatch MPC'] / max(r['mismatch MPC-I'], 1e-12):.3g}",
        )
        for r in data["runs"]
    ]
    return markdown_table((*columns, "MPC / MPC-I"), rows, "r" * 8)


def main(argv: list[str] | None = None) -> int:
    """``python -m mpci_codegen.experiments.period_study [--out results]``."""
    return study_main(argv, "mpci_codegen.experiments.period_study", study, table)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
