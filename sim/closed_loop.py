"""The closed loop: any controller on a plant, sampled at the control period.

At every control step ``k`` (time ``t = kΔt``) the loop measures the plant, gives the
controller the inputs it names from the measurement and the scenario (joint or pose preview),
calls ``step``, times the call, keeps its report, and holds the torque for ``Δt``. Any
:class:`~mpci_codegen.runtime.protocol.Controller` runs in it: the controllers over the
generated C or the NumPy reference, the stateful C structs, the constrained laws.

Units: s, rad, N·m, m.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from mpci_codegen.errors import InputError
from mpci_codegen.runtime.protocol import Controller, StepReport

__all__ = ["Trace", "run"]


@dataclass
class Trace:
    """What one closed-loop run recorded; arrays have one row per control step.

    Attributes:
        law: ``joint_mpc``, ``joint_mpci``, ``task_nik`` or ``task_ik``.
        t: times [s]; ``q``, ``dq``: true joint state at ``t`` [rad, rad/s] (N+1 rows: the
            last is the state after the final period).
        tau: commanded torque [N·m]; ``tau_applied``: after saturation and delay.
        qd: the desired joint vector θd(k) the law used [rad] (scenario J: θd(t); task
            laws: the θd(k) of their integral term).
        qd_next: the task laws' ``qd_next`` output [rad].
        z: integral state after each step [rad·s].
        T, T_d: actual and desired end-effector poses (4×4) at ``t`` (N+1 rows).
        compute: wall time of each ``step`` call [s].
        saturated: control periods in which the plant clipped a torque at its effort limits;
            ``unreachable``: IK misses.
        reports: the controller's :class:`~mpci_codegen.runtime.protocol.StepReport` of each step.
        held: what the ``hold`` hook returned, stacked by key; ``records``: the ``record`` hook's values.
    """

    law: str
    dt: float
    t: np.ndarray
    q: np.ndarray
    dq: np.ndarray
    tau: np.ndarray
    tau_applied: np.ndarray
    qd: np.ndarray
    z: np.ndarray
    T: np.ndarray
    T_d: np.ndarray
    compute: np.ndarray
    qd_next: np.ndarray | None = None
    previews: np.ndarray | None = field(default=None, repr=False)
    saturated: int = 0
    unreachable: int = 0
    reports: list[StepReport] = field(default_factory=list, repr=False)
    held: dict = field(default_factory=dict, repr=False)
    records: list = field(default_factory=list, repr=False)

    @property
    def clamped(self) -> int:
        """Control periods in which the controller clamped a torque (its own ``tau_max``)."""
        return sum(bool(r.saturated) for r in self.reports)


def _inputs(scenario, t: float, dt: float, p: int, q, dq) -> dict:
    """What the loop can give a controller at time ``t``, by input name: each a function, built when asked.

    The preview (joint or pose, as the scenario gives) is built once a step, for the controller
    and the recording alike.
    """
    built = {}

    def preview():
        if "preview" not in built:
            built["preview"] = scenario.preview(t, dt, p)
        return built["preview"]

    def now():
        return scenario.at(t)

    return {
        "q": lambda: q,
        "dq": lambda: dq,
        "qd_now": now,
        "qd_preview": preview,
        "T_now": now,
        "T_preview": preview,
        "dqd_now": lambda: scenario.velocity(t),  # a joint scenario's (the baselines take them)
        "ddqd_now": lambda: scenario.acceleration(t),
    }


def _step(controller, available: dict) -> tuple[np.ndarray, dict, float]:
    """One ``step`` on the inputs the controller names: ``(tau, those inputs by name, compute time [s])``."""
    try:
        args = {name: available[name]() for name in controller.inputs}
    except KeyError as exc:
        raise InputError(
            f"the closed loop has no input {exc.args[0]!r} for {controller.law}: it gives {', '.join(available)}"
        ) from None
    t0 = time.perf_counter()
    tau = controller.step(*args.values())
    return np.asarray(tau, dtype=float), args, time.perf_counter() - t0


def run(
    controller: Controller,
    plant,
    scenario,
    dt: float,
    p: int,
    duration: float | None = None,
    events=None,
    hold=None,
    record=None,
) -> Trace:
    """Run ``controller`` on ``plant`` along ``scenario`` for ``duration`` [s] (default its horizon).

    The plant starts at rest at ``scenario.start``; the controller is reset (integral zero,
    task laws' θd starting at the first measured ``q``). A controller whose law compensates
    ``[controller] delay = d`` (its ``delay``) is given the desired inputs of ``t + dΔt``. At every
    step the controller gets the inputs it names (:class:`~mpci_codegen.runtime.protocol.Controller`)
    from the measurement and the scenario, and its report is kept (``Trace.reports``). Hooks, each
    optional:

    * ``events(t, plant)``: called at every control step before the measurement (to hold or
      release a joint, say);
    * ``hold(plant, tau, dt)``: applies the torque for the period and returns what it saw
      (a dict of arrays, kept in ``Trace.held``); default ``plant.apply``;
    * ``record(k, t, plant, inputs, report)``: called after every step with the inputs the
      controller was given (by name) and its report, its return value kept in
      ``Trace.records`` (``None`` is kept too).
    """
    law = controller.law
    duration = scenario.horizon if duration is None else duration
    steps = int(round(duration / dt))
    n = plant.robot.n
    plant.reset(scenario.start)
    controller.reset()
    rec = {k: [] for k in ("t", "q", "dq", "tau", "tau_applied", "qd", "z", "T", "T_d", "compute", "qd_next", "prev")}
    reports, held, records = [], [], []
    joint = "T_preview" not in controller.inputs
    lead = getattr(controller, "delay", 0) * dt  # a delay-compensating law is given the desired of k + d
    for k in range(steps + 1):
        t = k * dt
        q_true, dq_true = plant.state()
        rec["t"].append(t)
        rec["q"].append(q_true)
        rec["dq"].append(dq_true)
        rec["T"].append(plant.pose())
        rec["T_d"].append(np.eye(4) if joint else scenario.at(t))
        if k == steps:
            break
        if events is not None:
            events(t, plant)
        q, dq = plant.measure()
        available = _inputs(scenario, t + lead, dt, p, q, dq)
        tau, given, compute = _step(controller, available)
        report = controller.report
        rec["compute"].append(compute)
        rec["tau"].append(tau)
        rec["qd"].append(np.zeros(n) if report.qd is None else report.qd)
        rec["z"].append(np.zeros(n) if report.z is None else report.z)
        rec["qd_next"].append(np.zeros(n) if report.qd_next is None else report.qd_next)
        rec["prev"].append(available["qd_preview"]())
        reports.append(report)
        if record is not None:
            records.append(record(k, t, plant, given, report))
        if hold is None:
            rec["tau_applied"].append(plant.apply(tau, dt))
        else:
            held.append(hold(plant, tau, dt))
            rec["tau_applied"].append(tau)
    return _trace(law, dt, rec, reports, held, records, plant.saturated, joint)


def _trace(law, dt, rec, reports, held, records, saturated: int, joint: bool) -> Trace:
    """The :class:`Trace` of the recorded lists."""
    arr = {k: np.array(v) for k, v in rec.items()}
    return Trace(
        law=law,
        dt=dt,
        t=arr["t"],
        q=arr["q"],
        dq=arr["dq"],
        tau=arr["tau"],
        tau_applied=arr["tau_applied"],
        qd=arr["qd"],
        z=arr["z"],
        T=arr["T"],
        T_d=arr["T_d"],
        compute=arr["compute"],
        qd_next=None if joint else arr["qd_next"],
        previews=arr["prev"],
        saturated=saturated,
        unreachable=sum(r.unreachable for r in reports),
        reports=reports,
        held={key: np.array([h[key] for h in held]) for key in (held[0] if held else {})},
        records=records,
    )
