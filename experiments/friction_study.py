"""How the laws should meet a joint's known damping and Coulomb friction: the variants, simulated.

``python -m mpci_codegen.experiments.friction_study --out results`` runs the ``joint`` scenario of
:mod:`.simulate` (a quintic +0.3 rad on every joint over 4 s, 8 s simulated) on the xarm7
(its URDF gives damping of 2–10 N·m·s/rad and friction of 1 N·m on every joint) with MPC and
MPC-I over the NumPy reference (the paper's gains, and for two rows the gains :mod:`.arms`
gives the arm), whose torque is varied:

* ``terms``: which known terms the model and the plant both carry (none, damping, friction,
  or both as the URDF gives them);
* ``torque at``: the joint terms evaluated at the half-step velocity ``θ̇ + wΔt/2`` (the
  generated laws'), at the measured state (``half_step = false``), or, for the friction
  alone, at the reference's velocity ``(θd(k+1) − θd(k))/Δt`` (a feedforward), or not at all;
* ``v_s``: the friction's smoothing [rad/s].

It writes ``results/friction_study.json``; :func:`table` renders it in ``docs/arms.md``.
"""

from __future__ import annotations

import sys

import numpy as np
import pinocchio as pin
from mpci_codegen.sim.closed_loop import run
from mpci_codegen.sim.plant import MISMATCH, NOMINAL, Plant
from mpci_codegen.sim.simulate import joint_errors, joint_move

from mpci_codegen.check.reference import Reference
from mpci_codegen.config import ControllerConfig
from mpci_codegen.model.robot import robot_for
from mpci_codegen.reports import markdown_table, study_main
from mpci_codegen.runtime.controllers import JointMPC, JointMPCI

__all__ = ["VARIANTS", "FrictionReference", "study", "table", "main"]

ROBOT = "xarm7"
#: ``(label, terms kept, torque at, v_s)``.
VARIANTS = (
    ("none", "none", "half step", 0.01),
    ("damping", "damping", "half step", 0.01),
    ("damping", "damping", "measured state", 0.01),
    ("friction", "friction", "half step", 0.01),
    ("friction", "friction", "half step", 0.1),
    ("friction", "friction", "half step", 10.0),
    ("friction", "friction", "not compensated", 0.1),
    ("friction", "friction", "reference velocity", 0.1),
    ("both", "both", "half step", 0.01),
    ("both", "both", "half step", 0.1),
    ("both", "both", "not compensated", 0.1),
    ("both", "both", "reference velocity", 0.01),
    ("both", "both", "reference velocity", 0.1),
    ("both, the rule's gains", "both", "half step", 0.01),
    ("both, the rule's gains", "both", "not compensated", 0.01),
)


class FrictionReference(Reference):
    """The reference with its friction torque evaluated where ``mode`` says (see the module)."""

    def __init__(self, robot, cfg, mode: str):
        super().__init__(robot, cfg)
        self.mode = mode

    def _friction_torque(self, q, dq, w, v_ref):
        q, dq = self.torque_state(q, dq, w)
        terms = self.robot.terms
        tau = np.array(pin.rnea(self._model, self._data, q, dq, w)) + terms.damping * dq
        v = {"half step": dq, "measured state": dq, "reference velocity": v_ref}.get(self.mode)
        return tau if v is None else tau + terms.friction * np.tanh(v / terms.smoothing)

    def joint_mpc(self, q, dq, qd_preview):
        """MPC's torque, its friction from the preview's first velocity ``(θd(k+2) − θd(k+1))/Δt``."""
        w = self.K @ self._error(q, dq, qd_preview)
        return self._friction_torque(q, dq, w, (qd_preview[:, 1] - qd_preview[:, 0]) / self.cfg.controller.dt)

    def joint_mpci(self, q, dq, qd_now, qd_preview, z):
        """MPC-I's torque and ``z_next``, its friction from ``(θd(k+1) − θd(k))/Δt``."""
        z_next = z + (qd_now - q) * self.cfg.controller.dt
        w = self.K @ (self._error(q, dq, qd_preview) + self.K_I @ (self.C @ z_next))
        return self._friction_torque(q, dq, w, (qd_preview[:, 0] - qd_now) / self.cfg.controller.dt), z_next


def _config(terms: str, mode: str, vs: float, gains: dict | None = None) -> ControllerConfig:
    keep = {"none": {"damping": 0.0, "friction": 0.0}, "damping": {"friction": 0.0}, "friction": {"damping": 0.0}}
    keep["both"] = {}  # the URDF's damping and friction
    return ControllerConfig.from_dict(
        {
            "robot": {"name": ROBOT, "friction_smoothing": vs, **keep[terms]},
            "controller": {"half_step": mode != "measured state", **(gains or {})},
        }
    )


def _rule_gains() -> dict:
    """The gains :mod:`.arms` gives the arm (the gains rule on its measured α range)."""
    from .arms import arm_config, rule_gains

    return rule_gains(arm_config(ROBOT), robot_for(arm_config(ROBOT)))["weights"]


def study(log=print) -> dict:
    """Every variant on the nominal and the mismatch plant: final and largest errors [deg]."""
    out: dict = {"robot": ROBOT, "scenario": "joint", "runs": []}
    rule = None
    for label, terms, mode, vs in VARIANTS:
        if "rule" in label and rule is None:
            rule = _rule_gains()
        cfg = _config(terms, mode, vs, rule if "rule" in label else None)
        robot = robot_for(cfg)
        ref = FrictionReference(robot, cfg, mode)
        scenario = joint_move(robot)
        row = {
            "label": label,
            "terms": terms,
            "torque_at": mode,
            "v_s": vs,
            "gains": "rule" if "rule" in label else "paper",
        }
        for pname, mismatch in (("nominal", NOMINAL), ("mismatch", MISMATCH)):
            plant = Plant(robot, mismatch)  # the closed loop resets it for each law
            for law, cls in (("MPC", JointMPC), ("MPC-I", JointMPCI)):
                err = joint_errors(run(cls(ref), plant, scenario, cfg.controller.dt, cfg.controller.p), scenario)
                final, largest = float(np.abs(err[-1]).max()), float(np.abs(err).max())
                row[f"{pname} {law}"] = {"final_deg": final, "max_deg": largest}
        log(f"{label}, {mode}, v_s {vs}: done")
        out["runs"].append(row)
    return out


def table(data: dict) -> str:
    """The study as Markdown: the largest final error over the joints [deg] per variant and plant."""
    columns = ("terms", "torque at", "v_s [rad/s]", "gains", "nominal: MPC", "MPC-I", "mismatch: MPC", "MPC-I")
    keys = ("nominal MPC", "nominal MPC-I", "mismatch MPC", "mismatch MPC-I")
    rows = [
        (
            r["terms"],
            r["torque_at"],
            f"{r['v_s']:g}" if r["terms"] in ("friction", "both") else "—",
            r.get("gains", "paper"),
            *(f"{r[k]['final_deg']:.3g}" for k in keys),
        )
        for r in data["runs"]
    ]
    return markdown_table(columns, rows, "llrlrrrr")


def main(argv: list[str] | None = None) -> int:
    """``python -m mpci_codegen.experiments.friction_study [--out results]``."""
    return study_main(argv, "mpci_codegen.experiments.friction_study", study, table)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
