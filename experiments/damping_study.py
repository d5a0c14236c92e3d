"""The integral's rule under limits on plants with large unmodelled damping and payloads (the family of issue 23).

``python -m mpci_codegen.experiments.damping_study --out results`` runs, in MuJoCo on the UR5 with
the paper's gains and the NumPy plan in the loop (:class:`~mpci_codegen.check.plan_reference.ConstrainedMPCI`),
the limited joint move below on every plant of :func:`plants` with unconstrained MPC-I
(``joint_mpci``) and constrained MPC-I under each rule of :data:`RULES`, and writes
``results/damping_study.json``; :func:`table` and :func:`grid_table` render it in
``docs/design/integral-under-damping.md``.

The move: from :data:`START` by :data:`MOVE` rad, a quintic over 1.2 s, 20 s simulated, with
``v_max`` = 0.9 rad/s, ``a_max`` = 6 rad/s² and the UR5's torque limits. Error = the largest
joint's ``|θ_end − θ|`` [deg]; *settled* = the first time after which it stays below 0.05°.

The plants: the nominal one, the standard mismatch, and unmodelled viscous damping {0, 1, 2}
N·m·s/rad on every joint × a payload {0, 0.75, 1.5} kg 10 cm along (z) or across (x) the flange ×
link masses and inertias {×0.9, ×1.1}, and two plants of the issue's table: 34 plants.
"""

from __future__ import annotations

import argparse
import sys
import time
import warnings
from pathlib import Path

import numpy as np
from mpci_codegen.sim.closed_loop import run
from mpci_codegen.sim.plant import MISMATCH, NOMINAL, Mismatch, Plant
from mpci_codegen.sim.scenarios import JointScenario

from mpci_codegen.check.plan_reference import ConstrainedMPCI, ConstrainedReference, IntegralRule
from mpci_codegen.check.reference import Reference
from mpci_codegen.config import default_config
from mpci_codegen.errors import JointLimitWarning
from mpci_codegen.limits import plan_limits
from mpci_codegen.model.robot import robot_for
from mpci_codegen.reports import write_json
from mpci_codegen.runtime.controllers import JointMPCI

__all__ = ["START", "MOVE", "RULES", "ISSUE_PLANTS", "plants", "run_one", "run_all", "criteria", "table", "grid_table"]

START = np.array([0.3, -1.8, 1.9, -1.2, -1.4, 0.5])  # rad
MOVE = np.array([-0.8, 0.6, -0.9, 0.7, -0.6, -0.8])  # rad
DURATION, HORIZON = 1.2, 20.0  # s
V_MAX, A_MAX = 0.9, 6.0  # rad/s, rad/s²
SETTLED_DEG = 0.05
#: The plants of the issue's table, by the names of :func:`plants`.
ISSUE_PLANTS = ("standard mismatch", "d1 m1.5 z s0.9", "d2 m0 - s1", "d1 m1 x s1")


class Scheduled(IntegralRule):
    """The rate scheduled on the disturbance estimate: ``β_j = min(1, β (1 + k |d̂_j| / a_max,j))`` while limited."""

    def __init__(self, beta: float = 0.2, k: float = 1.0):
        super().__init__(beta)
        self.k = k

    def before_plan(self, ctrl, q, dq, z_ref):
        rate = np.minimum(1.0, self.beta * (1.0 + self.k * np.abs(ctrl.d_hat) / ctrl.limits.a_max))
        z_next = np.where(ctrl.limited, self.toward(ctrl, dq, rate), z_ref)
        return np.where(self.past(ctrl, q, dq), self.toward(ctrl, dq, 1.0), z_next)


class NoOnset(IntegralRule):
    """The kept rule without its onset reset."""

    def at_onset(self, ctrl, onset, z_next):
        return None


class Plain(IntegralRule):
    """MPC-I's integral whatever the limits do, no onset reset."""

    def before_plan(self, ctrl, q, dq, z_ref):
        return z_ref

    def at_onset(self, ctrl, onset, z_next):
        return None


#: The rules compared, by name (``past`` is the generated C's).
RULES = {
    "past": lambda: IntegralRule(),
    "past, β = 1": lambda: IntegralRule(1.0),
    "past, no onset reset": NoOnset,
    "plain integral": Plain,
    "β scheduled, k = 0.5": lambda: Scheduled(k=0.5),
    "β scheduled, k = 1": lambda: Scheduled(k=1.0),
    "β scheduled, k = 2": lambda: Scheduled(k=2.0),
}


def plants() -> dict[str, Mismatch]:
    """The 34 plants by name: ``d<damping> m<payload kg> <z|x|-> s<mass scale>``, ``nominal``, ``standard mismatch``."""
    out = {"nominal": NOMINAL, "standard mismatch": MISMATCH}
    for d in (0.0, 1.0, 2.0):
        for m in (0.0, 0.75, 1.5):
            for side, offset in (("z", (0, 0, 0.1)), ("x", (0.1, 0, 0))) if m else (("-", (0, 0, 0)),):
                for s in (0.9, 1.1):
                    name = f"d{d:g} m{m:g} {side} s{s:g}"
                    out[name] = Mismatch(payload_mass=m, payload_offset=offset, mass_scale=s, damping=d)
    out["d2 m0 - s1"] = Mismatch(damping=2.0)  # the issue's "damping 2.0"
    out["d1 m1 x s1"] = Mismatch(payload_mass=1.0, payload_offset=(0.1, 0, 0), damping=1.0)
    return out


def _context():
    cfg = default_config()
    robot = robot_for(cfg)
    ref = Reference(robot, cfg)
    limits = plan_limits(cfg.replace(limits={"v_max": V_MAX, "a_max": A_MAX}), robot)
    return cfg, robot, ref, ConstrainedReference(ref), limits


def _metrics(trace, limits, start=START, move=MOVE, duration=DURATION, v_max=V_MAX) -> dict:
    """The figures of one run of a move from ``start`` by ``move`` [rad] over ``duration`` [s] (module docstring).

    In deg, s, % of ``v_max`` [rad/s] and the torque's ratio to its limit.
    """
    err = np.degrees(np.abs(trace.q - (start + move))).max(axis=1)
    t = trace.t
    above = np.flatnonzero(err > SETTLED_DEG)
    settled = 0.0 if not above.size else (float(t[above[-1] + 1]) if above[-1] + 1 < len(t) else np.inf)
    after = t >= duration
    past = np.sign(move) * np.degrees(trace.q[after] - (start + move))  # > 0: beyond the target
    return {
        "e4": float(err[int(round(4.0 / trace.dt))]),
        "e10": float(err[int(round(10.0 / trace.dt))]),
        "settled": settled,
        "max_after": float(err[after].max()),
        "e_end": float(err[after][0]),  # at the reference's end: the lag behind it
        "overshoot": float(np.maximum(past, 0.0).max()),
        "speed_pct": float(100.0 * (np.abs(trace.dq[1:]).max() / v_max - 1.0)),
        "tau_ratio": float(np.max(np.abs(trace.tau) / limits.tau_max)),
    }


def run_one(context, law: str, mismatch: Mismatch) -> dict:
    """One closed loop: ``law`` ``"joint_mpci"`` or a name of :data:`RULES`."""
    cfg, robot, ref, cref, limits = context
    ctrl = JointMPCI(ref) if law == "joint_mpci" else ConstrainedMPCI(cref, limits, rule=RULES[law](), identify=False)
    scenario = JointScenario("limited move", START, START + MOVE, duration=DURATION, horizon=HORIZON)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", JointLimitWarning)
        trace = run(ctrl, Plant(robot, mismatch), scenario, cfg.controller.dt, cfg.controller.p, HORIZON)
    return _metrics(trace, limits)


def run_all(out: str | Path = "results", log=print) -> dict:
    """Every law on every plant; writes ``damping_study.json`` into ``out``."""
    t0 = time.perf_counter()
    context = _context()
    data: dict = {"plants": {}, "rules": list(RULES), "v_max": V_MAX, "a_max": A_MAX}
    for name, mismatch in plants().items():
        data["plants"][name] = {law: run_one(context, law, mismatch) for law in ("joint_mpci", *RULES)}
        log(f"{name}: {time.perf_counter() - t0:.0f} s")
    data["wall_s"] = time.perf_counter() - t0
    Path(out).mkdir(parents=True, exist_ok=True)
    write_json(Path(out) / "damping_study.json", data)
    return data


def criteria(base: dict, m: dict, nominal: bool) -> dict[str, bool]:
    """The issue's targets of a constrained run ``m`` against ``joint_mpci``'s ``base`` on the same plant.

    settle: settled no later than ``joint_mpci`` + 0.5 s; after: its largest error after the
    reference ended within ``joint_mpci``'s + 10 %; overshoot: its largest excursion beyond the
    target within ``joint_mpci``'s + 10 % (+0.05°); speed: within 1 % of ``v_max`` on the
    nominal plant, 3 % on the others; torque: never above its limit.
    """
    return {
        "settle": m["settled"] <= base["settled"] + 0.5,
        "after": m["max_after"] <= 1.1 * base["max_after"],
        "overshoot": m["overshoot"] <= 1.1 * base["overshoot"] + 0.05,
        "speed": m["speed_pct"] <= (1.0 if nominal else 3.0),
        "torque": m["tau_ratio"] <= 1.0 + 1e-9,
    }


def grid_table(data: dict) -> str:
    """Per rule: on how many plants each target holds, and the worst speed and settling delay."""
    names = list(data["plants"])
    lines = [
        "| rule | settle | after | overshoot | speed | torque | worst speed over v_max [%] "
        "| worst settling delay [s] |",
        "|---|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for rule in data["rules"]:
        ok = dict.fromkeys(("settle", "after", "overshoot", "speed", "torque"), 0)
        speed, delay = (-np.inf, ""), (-np.inf, "")
        for p in names:
            base, m = data["plants"][p]["joint_mpci"], data["plants"][p][rule]
            for k, v in criteria(base, m, p == "nominal").items():
                ok[k] += v
            speed = max(speed, (m["speed_pct"], p))
            late = 0.0 if m["settled"] == base["settled"] else m["settled"] - base["settled"]  # inf - inf
            delay = max(delay, (late, p))
        cells = " | ".join(f"{v} of {len(names)}" for v in ok.values())
        lines.append(f"| {rule} | {cells} | {speed[0]:.2f} ({speed[1]}) | {delay[0]:+.2f} ({delay[1]}) |")
    return "\n".join(lines) + "\n"


def _settled(x: float) -> str:
    return "> 20" if not np.isfinite(x) else f"{x:.2f}"


def table(data: dict) -> str:
    """The issue's four plants: ``joint_mpci``, the kept rule and the scheduled one."""
    lines = [
        "| plant | law | error at 4 s [deg] | at 10 s | settled at [s] | overshoot [deg] | speed over v_max [%] |",
        "|---|---|---:|---:|---:|---:|---:|",
    ]
    for p in ISSUE_PLANTS:
        for law in ("joint_mpci", "past", "β scheduled, k = 1"):
            m = data["plants"][p][law]
            lines.append(
                f"| {p if law == 'joint_mpci' else ''} | {law} | {m['e4']:.3g} | {m['e10']:.2g} | "
                f"{_settled(m['settled'])} | {m['overshoot']:.3g} | {m['speed_pct']:.2f} |"
            )
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    """``python -m mpci_codegen.experiments.damping_study [--out results]``."""
    parser = argparse.ArgumentParser(
        prog="python -m mpci_codegen.experiments.damping_study", description=__doc__.split("\n")[0]
    )
    parser.add_argument("--out", default="results")
    args = parser.parse_args(argv)
    data = run_all(args.out)
    print(table(data) + "\n" + grid_table(data))
    print(f"{Path(args.out) / 'damping_study.json'} in {data['wall_s']:.0f} s")
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
