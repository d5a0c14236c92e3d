"""How the integral of MPC-I should evolve while limits shape the plan: six designs, simulated.

The constrained plan (:mod:`mpci_codegen.check.plan_reference`, NumPy + DAQP) keeps MPC-I's
compensation ``κ z⁺`` outside the plan: the commanded acceleration is ``w_1 + κ z⁺``. With no
limit active the law is MPC-I, ``z⁺ = z + (θd − θ)Δt``. Where a limit shapes joint ``j``'s plan
the reference error ``θd − θ`` no longer says what the model got wrong (the arm is held back on
purpose), so the rules of :data:`DESIGNS` are compared on the plants and scenarios below, and
the prediction rule's rate ``β`` is swept. Each is a rule of
:class:`~mpci_codegen.check.plan_reference.ConstrainedMPCI` (its ``rule`` argument); where joint
``j``'s plan was limited at the last step:

* ``integral``: MPC-I's integral regardless; ``freeze``: ``z⁺_j = z_j``;
* ``prediction``: ``κz⁺_j`` moves at the rate ``β`` toward the opposite of the last period's
  disturbance (:meth:`~mpci_codegen.check.plan_reference.IntegralRule.toward`);
* ``observer``: ``z⁺_j = −d̂_j/κ``, the controller's disturbance estimate;
* ``onset``: ``prediction``, and at the step where a limit engages, ``z⁺_j = −d̂_j/κ`` and the
  plan again (:meth:`~mpci_codegen.check.plan_reference.IntegralRule.at_onset`);
* ``past``: ``onset``, and at once (``β = 1``) where the joint is past a speed or position
  limit: :class:`~mpci_codegen.check.plan_reference.IntegralRule`, the generated C's.

Every design freezes ``z_j`` where the last step's torque was at its limit (the controller does).

``python -m mpci_codegen.experiments.integral_study --out results`` writes
``results/constrained_study.json``; :func:`table` renders it.
"""

from __future__ import annotations

import argparse
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from mpci_codegen.sim import closed_loop
from mpci_codegen.sim.plant import MISMATCH, NOMINAL, Mismatch, Plant
from mpci_codegen.sim.scenarios import JointScenario, scenario_j

from mpci_codegen.check.plan_reference import ConstrainedMPCI, ConstrainedReference, IntegralRule
from mpci_codegen.check.reference import Reference
from mpci_codegen.config import default_config
from mpci_codegen.control.plan import BETA
from mpci_codegen.errors import InputError
from mpci_codegen.limits import PlanLimits, plan_limits
from mpci_codegen.model.robot import robot_for
from mpci_codegen.reports import write_json

from .paper import in_order

__all__ = ["DESIGNS", "BETA", "BETAS", "ConstrainedMPCI", "controller", "run", "study", "table", "beta_table", "main"]


class _OnePlan(IntegralRule):
    """A study's rule that keeps the first plan where a limit engages (its :meth:`before_plan` its own)."""

    def at_onset(self, ctrl, onset, z_next):
        """No second plan."""
        return None


class Prediction(_OnePlan):
    """``prediction``: where limited, :meth:`~IntegralRule.toward` at ``β``."""

    def before_plan(self, ctrl, q, dq, z_ref):
        """``z⁺`` before the plan: toward the opposite of the disturbance where limited, else MPC-I's."""
        return np.where(ctrl.limited, self.toward(ctrl, dq, self.beta), z_ref)


class Onset(Prediction):
    """``onset``: ``prediction``, and the shipped rule's ``z⁺_j = −d̂_j/κ`` where a limit engages."""

    at_onset = IntegralRule.at_onset


class Integral(_OnePlan):
    """``integral``: MPC-I's ``z⁺`` regardless of the limits."""

    def before_plan(self, ctrl, q, dq, z_ref):
        """MPC-I's ``z_ref``."""
        return z_ref


class Freeze(_OnePlan):
    """``freeze``: ``z⁺_j = z_j`` where limited."""

    def before_plan(self, ctrl, q, dq, z_ref):
        """The last ``z`` where limited, else MPC-I's."""
        return np.where(ctrl.limited, ctrl.z, z_ref)


class Observer(_OnePlan):
    """``observer``: ``z⁺_j = −d̂_j/κ`` where limited."""

    def before_plan(self, ctrl, q, dq, z_ref):
        """The opposite of the disturbance estimate where limited, else MPC-I's."""
        return np.where(ctrl.limited, -ctrl.d_hat / ctrl.cref.kappa, z_ref)


#: The rules the study compares, by name, in the tables' order; ``"past"`` is the generated C's.
DESIGNS = {
    "integral": Integral,
    "freeze": Freeze,
    "prediction": Prediction,
    "observer": Observer,
    "onset": Onset,
    "past": IntegralRule,
}


def controller(cref: ConstrainedReference, limits, design: str, beta: float = BETA) -> ConstrainedMPCI:
    """The reference controller with the rule of :data:`DESIGNS` named ``design`` at the rate ``beta``."""
    if design not in DESIGNS:
        raise InputError(f"design must be one of {', '.join(DESIGNS)}, got {design!r}")
    return ConstrainedMPCI(cref, limits, DESIGNS[design](beta), identify=False)  # the rules alone


#: The rates the study sweeps for the prediction design.
BETAS = (0.1, 0.2, 0.5, 1.0)
#: The mismatch plant with the 1 kg payload of the constrained scenarios (else as MISMATCH).
HEAVY = Mismatch(payload_mass=1.0, payload_offset=(0.0, 0.0, 0.05), mass_scale=1.1, damping=0.5)
PLANTS = {"nominal": NOMINAL, "mismatch": MISMATCH, "mismatch 1 kg": HEAVY}
#: How far past a limit a run has diverged rather than overshot [deg]: a quarter turn.
DIVERGED_DEG = 90.0


@dataclass(frozen=True)
class StepScenario:
    """``θd`` jumps by ``jump`` [rad] on every joint at ``at`` [s] from Scenario J's start."""

    name: str
    theta_init: np.ndarray
    jump: float
    at_time: float
    horizon: float

    def at(self, t: float) -> np.ndarray:
        """Desired joint vector at ``t`` [s]."""
        return self.theta_init + (self.jump if t >= self.at_time else 0.0)

    def preview(self, t: float, dt: float, p: int) -> np.ndarray:
        """``θd(t + iΔt)``, ``i = 1…p``."""
        return np.column_stack([self.at(t + (i + 1) * dt) for i in range(p)])

    @property
    def start(self) -> np.ndarray:
        """Where the arm starts, at rest."""
        return self.theta_init


#: The joint stop: wrist 1 (joint 4) limited to 0.3 rad above its start, its reference 0.2 rad beyond.
STOP_JOINT, STOP_MARGIN, STOP_BEYOND = 3, 0.3, 0.2


def scenarios() -> dict:
    """The study's scenarios, 10 s each, from Scenario J's start.

    *fast J*: Scenario J's motion in 1.5 s; *step*: 0.3 rad on every joint at 0.5 s; *joint
    stop*: wrist 1 moved in 1.5 s to :data:`STOP_BEYOND` beyond its ``q_max`` (the others still).
    """
    j = scenario_j()
    stop_end = j.theta_init.copy()
    stop_end[STOP_JOINT] += STOP_MARGIN + STOP_BEYOND
    return {
        "fast J": JointScenario("fast J", j.theta_init, j.theta_end, duration=1.5, horizon=10.0),
        "step": StepScenario("step", j.theta_init, 0.3, 0.5, 10.0),
        "joint stop": JointScenario("joint stop", j.theta_init, stop_end, duration=1.5, horizon=10.0),
    }


def _limits(ref: Reference, scenario: str = "fast J") -> PlanLimits:
    """The limits of a scenario: URDF positions and torques, ``v_max`` 1.0 rad/s, ``a_max`` 8 rad/s².

    From the configuration's ``[limits]`` (:func:`~mpci_codegen.limits.plan_limits`); for the
    joint stop, wrist 1's ``q_max`` is :data:`STOP_MARGIN` above its start.
    """
    lim = plan_limits(ref.cfg.replace(limits={"v_max": 1.0, "a_max": 8.0}), ref.robot)
    if scenario == "joint stop":
        lim = lim.replace(joint=STOP_JOINT, q_max=scenario_j().theta_init[STOP_JOINT] + STOP_MARGIN)
    return lim


def run(ctrl: ConstrainedMPCI, plant: Plant, scenario, duration: float) -> dict:
    """One closed loop (:func:`mpci_codegen.sim.closed_loop.run`): the controller on the plant along the scenario.

    The figures of the study: the final error against the reachable target [deg], the largest
    excursion beyond a position limit [deg] and speed [rad/s] at the control steps, the steps
    with a limited or relaxed plan, the largest ``|τ|/τ_max``, the final ``|κz|``.
    """
    lim = ctrl.limits
    trace = closed_loop.run(ctrl, plant, scenario, ctrl.dt, ctrl.ref.p, duration)
    q_after, dq_after = trace.q[1:], trace.dq[1:]
    beyond = float(np.max(np.maximum(q_after - lim.q_max, lim.q_min - q_after)))
    error = np.degrees(trace.q[-1] - np.clip(scenario.at(duration), lim.q_min, lim.q_max))  # the reachable target
    dq_max = float(np.abs(dq_after).max())
    return {
        "final_error_deg": float(np.abs(error).max()),
        "position_beyond_limit_deg": float(np.degrees(max(beyond, 0.0))),
        "max_velocity": dq_max,
        "velocity_overshoot_pct": 100.0 * (dq_max / float(lim.v_max.max()) - 1.0),
        "limited_steps": sum(bool(r.limited) for r in trace.reports),
        "relaxed_steps": sum(r.relaxed for r in trace.reports),
        "max_torque_ratio": float(np.max(np.abs(trace.tau) / lim.tau_max)),
        "final_abs_kappa_z": float(np.abs(ctrl.cref.kappa * ctrl.z).max()),
    }


def study(log=print) -> dict:
    """Every design on every plant and scenario: ``{scenario: {plant: {design: figures}}}``.

    ``log(line)`` hears each run's wall time [s] and each scenario's ``β`` sweep (progress only).
    """
    cfg = default_config()
    robot = robot_for(cfg)
    ref = Reference(robot, cfg)
    cref = ConstrainedReference(ref)
    out: dict = {"beta": BETA, "limits": {"v_max": 1.0, "a_max": 8.0}, "runs": {}, "beta_sweep": {}}
    for sname, scenario in scenarios().items():
        limits = _limits(ref, sname)
        for pname, mismatch in PLANTS.items():
            for design in DESIGNS:
                t0 = time.perf_counter()
                fig = run(controller(cref, limits, design), Plant(robot, mismatch), scenario, scenario.horizon)
                fig["wall_s"] = time.perf_counter() - t0
                out["runs"].setdefault(sname, {}).setdefault(pname, {})[design] = fig
                log(f"{sname}, {pname} plant, {design}: {fig['wall_s']:.1f} s")
        t0 = time.perf_counter()
        for beta in BETAS:
            ctrl = controller(cref, limits, "prediction", beta)
            out["beta_sweep"].setdefault(sname, {})[repr(beta)] = run(
                ctrl, Plant(robot, HEAVY), scenario, scenario.horizon
            )
        log(f"{sname}, beta sweep ({len(BETAS)} runs): {time.perf_counter() - t0:.1f} s")
    return out


#: The scenarios in the order the tables list them (the JSON keeps its keys sorted).
SCENARIOS = ("fast J", "step", "joint stop")


def table(data: dict) -> str:
    """The study as a Markdown table: per scenario, plant and design, the error 10 s after the start.

    The final error is against the reachable target (the reference clipped to the position
    limits); ``speed over v_max`` is the largest sampled joint speed above ``v_max`` in percent
    of it (negative: it stayed below); ``beyond q_max`` the largest position past a limit. A run
    more than :data:`DIVERGED_DEG` past a limit is marked ``diverged``: it has wound on past the
    stop, and its figures change with the last bit of any rounding (another CPU's BLAS kernel
    moved the final error of the joint stop's nominal ``integral`` from 449° to 445°).
    """
    head = (
        "| scenario | plant | design | final error [deg] | speed over v_max [%] | beyond q_max [deg] | limited steps |"
    )
    lines = [head, "|---|---|---|---:|---:|---:|---:|"]
    for sname in in_order(data["runs"], SCENARIOS):
        plants = data["runs"][sname]
        for pname in in_order(plants, tuple(PLANTS)):
            designs = plants[pname]
            for design in DESIGNS:
                f = designs[design]
                figures = f"{f['final_error_deg']:.3g} | {f['velocity_overshoot_pct']:.2f}"
                figures += f" | {f['position_beyond_limit_deg']:.3f} | {f['limited_steps']}"
                if f["position_beyond_limit_deg"] > DIVERGED_DEG:  # its figures are chaos, not measurements
                    figures = f"diverged | diverged | > {DIVERGED_DEG:g} | {f['limited_steps']}"
                lines.append(f"| {sname} | {pname} | {design} | {figures} |")
    return "\n".join(lines) + "\n"


def beta_table(data: dict) -> str:
    """The prediction design's rate ``β`` against the error and the velocity overshoot, 1 kg mismatch."""
    lines = ["| scenario | β | final error [deg] | speed over v_max [%] |", "|---|---:|---:|---:|"]
    for sname in in_order(data["beta_sweep"], SCENARIOS):
        betas = data["beta_sweep"][sname]
        for beta in sorted(betas, key=float):
            f = betas[beta]
            lines.append(f"| {sname} | {beta} | {f['final_error_deg']:.3g} | {f['velocity_overshoot_pct']:.2f} |")
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    """``python -m mpci_codegen.experiments.integral_study [--out results]``."""
    parser = argparse.ArgumentParser(prog="python -m mpci_codegen.experiments.integral_study")
    parser.add_argument("--out", default="results")
    args = parser.parse_args(argv)
    data = study(log=lambda line: print(line, flush=True))
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    write_json(out / "constrained_study.json", data)
    print(table(data) + "\n" + beta_table(data))
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
