"""Gains checked in simulation: a configuration's MPC-I on the MuJoCo plant, beside the one-joint analysis.

:func:`check_gains` runs joint-space MPC-I (:class:`~mpci_codegen.runtime.controllers.JointMPCI`
over the NumPy reference, or over a generated library if given) on the plant of
:mod:`.plant` (the mismatch plant by default) twice:

* the ``joint`` move of ``mpci-codegen simulate``: a quintic of +0.3 rad on every joint over
  4 s from the middle of the joints' ranges, 8 s simulated (:func:`.simulate.joint_move`):
  the final and the largest error;
* a set-point step of 0.05 rad on every joint from the same posture, 8 s: each joint's 2 %
  settling time, sampled at the control period as
  :func:`~mpci_codegen.design.settling_time` samples it.

Beside them stands the analysis of :mod:`mpci_codegen.design`: the settling time at
α = 1 and at each joint's own α, the ratio of the controller's inertia to the plant's at the
start (``M_model[j, j] / M_plant[j, j]``, MuJoCo's ``qM``). The arm is not one joint: the
joints are coupled, gravity and damping act as the disturbance ``d``, and torques saturate;
the comparison shows how far the one-joint figures carry over.

The robot is a parameter (a :class:`~mpci_codegen.model.robot.RobotModel`, by default the
configuration's); only the UR5 is exercised today.

Run ``python -m mpci_codegen.experiments.gains_check [--config FILE] [--propose]``: the
configuration's gains, or (``--propose``) the rule's for the same settling time.

Units: s, rad, N·m.
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import dataclass, field

import mujoco
import numpy as np
from mpci_codegen.sim.closed_loop import Trace, run
from mpci_codegen.sim.plant import MISMATCH, Mismatch, Plant
from mpci_codegen.sim.scenarios import JointScenario
from mpci_codegen.sim.simulate import JOINT_MOVE, joint_move

from mpci_codegen.config import ControllerConfig, default_config, load_config
from mpci_codegen.design import SETTLING_BAND, Analysis, LoopGains, analyse, settling_time
from mpci_codegen.errors import MpciError
from mpci_codegen.model.robot import RobotModel, robot_for
from mpci_codegen.runtime.controllers import JointMPCI

__all__ = ["GainsCheck", "check_gains", "plant_alpha", "joint_settling", "main"]

#: The set-point step of the check [rad] and its simulated time [s].
STEP = (0.05, 8.0)


def plant_alpha(robot: RobotModel, plant: Plant, q: np.ndarray) -> np.ndarray:
    """Each joint's mass error factor at ``q``: ``M_model[j, j] / M_plant[j, j]`` [1]."""
    import pinocchio as pin

    data = robot.model.createData()
    m_model = np.array(pin.crba(robot.model, data, np.asarray(q, dtype=float)))
    plant.reset(q)
    full = np.zeros((plant.model.nv, plant.model.nv))
    mujoco.mj_fullM(plant.model, plant.data, full)  # MuJoCo 4: (model, data, dst)
    return np.diag(m_model) / np.diag(full)[: robot.n]


def joint_settling(trace: Trace, target: np.ndarray, band: float) -> np.ndarray:
    """Per joint: the time [s] after which ``|θd − θ|`` stays within ``band`` [rad]; ``inf`` if it ends outside."""
    err = np.abs(target[None, :] - trace.q) if target.ndim == 1 else np.abs(target - trace.q)
    out = np.zeros(err.shape[1])
    for j in range(err.shape[1]):
        outside = np.nonzero(err[:, j] > band)[0]
        if outside.size and outside[-1] == err.shape[0] - 1:
            out[j] = np.inf
        elif outside.size:
            out[j] = trace.t[outside[-1] + 1]
    return out


@dataclass
class GainsCheck:
    """What :func:`check_gains` measured and predicted.

    Attributes:
        robot: the robot's name; ``plant``: the plant's name; ``cfg``: the configuration run.
        analysis: the one-joint analysis of the gains (α = 1, and at ``alpha.min()``, ``alpha.max()``).
        alpha: each joint's mass error factor on the plant at the start [1].
        predicted: the analysis' settling time at each joint's ``alpha`` [s].
        move_final: error ``θd − θ`` at the end of the move's run, per joint [rad];
        move_max: its largest magnitude over the run [rad]; ``move_settling``: the time each
            joint's error stays within 2 % of the move's amplitude [s].
        step_settling: each joint's 2 % settling time of the step [s]; ``step_final``: its
            final error [rad].
        saturated: control periods with a clipped torque (move, step).

    """

    robot: str
    plant: str
    cfg: ControllerConfig
    analysis: Analysis
    alpha: np.ndarray
    predicted: np.ndarray
    move_final: np.ndarray
    move_max: float
    move_settling: np.ndarray
    step_settling: np.ndarray
    step_final: np.ndarray
    saturated: tuple[int, int]
    traces: dict[str, Trace] = field(default_factory=dict, repr=False)

    def lines(self) -> list[str]:
        """A short report for a terminal."""

        def row(values, fmt):
            return " ".join(fmt.format(v) for v in values)

        a = self.analysis
        amp, dur, horizon = JOINT_MOVE
        return [
            f"{self.robot} on the {self.plant} plant, MPC-I with gamma_w {list(self.cfg.controller.gamma_w)}, "
            f"k_i {list(self.cfg.controller.k_i)}",
            f"  analysis: settling (2 %) {a.settling_time:.3g} s at alpha = 1, stable for alpha in "
            f"[{a.alpha_range[0]:.3g}, {a.alpha_range[1]:.3g}]"
            if a.alpha_range
            else "  analysis: unstable",
            f"  plant's alpha per joint:        {row(self.alpha, '{:8.3f}')}",
            f"  step {STEP[0]} rad, settling [s]:  {row(self.step_settling, '{:8.3f}')}  (saturated periods "
            f"{self.saturated[1]})",
            f"  analysis at that alpha [s]:     {row(self.predicted, '{:8.3f}')}",
            f"  move +{amp} rad in {dur} s, {horizon} s: final error [rad] {row(self.move_final, '{:9.2e}')}",
            f"    largest error {self.move_max:.3g} rad, within 2 % of the move after "
            f"{np.max(self.move_settling):.3g} s (saturated periods {self.saturated[0]})",
        ]


def check_gains(
    cfg: ControllerConfig,
    robot: RobotModel | None = None,
    mismatch: Mismatch = MISMATCH,
    plant_name: str = "mismatch",
    backend=None,
) -> GainsCheck:
    """Run ``cfg``'s MPC-I on the plant (see the module docstring) and compare with the analysis.

    ``backend``: the laws to run (a :class:`~mpci_codegen.runtime.GeneratedLibrary` of ``cfg``);
    default the NumPy reference of ``cfg`` on ``robot``.
    """
    from mpci_codegen.check.reference import Reference

    robot = robot_for(cfg) if robot is None else robot
    backend = Reference(robot, cfg) if backend is None else backend
    move = joint_move(robot)
    plant = Plant(robot, mismatch)
    alpha = plant_alpha(robot, plant, move.start)
    gains = LoopGains.from_config(cfg)
    analysis = analyse(gains, (float(alpha.min()), float(alpha.max())))
    predicted = np.array([settling_time(gains, float(a)) for a in alpha])

    ctrl = JointMPCI(backend)
    move_trace = run(ctrl, plant, move, cfg.controller.dt, cfg.controller.p)
    move_sat = plant.saturated
    target = np.array([move.at(t) for t in move_trace.t])
    err = target - move_trace.q
    amp = JOINT_MOVE[0]

    step = JointScenario("step", move.start + STEP[0], move.start + STEP[0], 1.0, STEP[1], start_at=move.start)
    step_trace = run(ctrl, plant, step, cfg.controller.dt, cfg.controller.p)
    end = move.start + STEP[0]
    return GainsCheck(
        robot=robot.name,
        plant=plant_name,
        cfg=cfg,
        analysis=analysis,
        alpha=alpha,
        predicted=predicted,
        move_final=err[-1],
        move_max=float(np.abs(err).max()),
        move_settling=joint_settling(move_trace, target, SETTLING_BAND * amp),
        step_settling=joint_settling(step_trace, end, SETTLING_BAND * STEP[0]),
        step_final=end - step_trace.q[-1],
        saturated=(move_sat, plant.saturated),
        traces={"move": move_trace, "step": step_trace},
    )


def main(argv: list[str] | None = None) -> int:
    """``python -m mpci_codegen.experiments.gains_check``: print the check of a configuration's gains."""
    parser = argparse.ArgumentParser(
        prog="python -m mpci_codegen.experiments.gains_check", description=__doc__.split("\n")[0]
    )
    parser.add_argument("--config", help="TOML configuration (default: the shipped UR5 file)")
    parser.add_argument("--propose", action="store_true", help="check the rule's gains for the same settling time")
    args = parser.parse_args(argv)
    try:
        cfg = load_config(args.config) if args.config else default_config()
        if args.propose:
            from mpci_codegen.design import GainSpec, propose

            spec = GainSpec.for_config(cfg, settling_time=settling_time(LoopGains.from_config(cfg)))
            cfg = propose(spec).config(cfg)
        print("\n".join(check_gains(cfg).lines()))
    except MpciError as exc:
        print(f"gains_check: error: {exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
