"""The closed loop: any controller on a plant, sampled at the control period.

At every control step ``k`` (time ``t = kΔt``) the loop measures the plant, builds the
controller's inputs from the scenario (joint or pose preview), calls ``step``, times the
call, and holds the torque for ``Δt``. The controllers are those of
:mod:`mpci_codegen.runtime.controllers` over either backend (generated C or NumPy reference).

Units: s, rad, N·m, m.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from mpci_codegen.runtime.controllers import JointMPC, JointMPCI, TaskIK, TaskNIK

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
        saturated: control periods with a clipped torque; ``unreachable``: IK misses.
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


def _law(controller) -> str:
    for cls, name in ((JointMPCI, "joint_mpci"), (JointMPC, "joint_mpc"), (TaskNIK, "task_nik"), (TaskIK, "task_ik")):
        if isinstance(controller, cls):
            return name
    raise TypeError(f"unknown controller {type(controller).__name__}")


def run(controller, plant, scenario, dt: float, p: int, duration: float | None = None, events=None) -> Trace:
    """Run ``controller`` on ``plant`` along ``scenario`` for ``duration`` [s] (default its horizon).

    The plant starts at rest at ``scenario.start``; the controller is reset (integral zero,
    task laws' θd starting at the first measured ``q``). ``events(t, plant)``, if given, is
    called at every control step before the measurement (to hold or release a joint, say).
    """
    law = _law(controller)
    duration = scenario.horizon if duration is None else duration
    steps = int(round(duration / dt))
    n = plant.robot.n
    plant.reset(scenario.start)
    controller.reset()
    rec = {k: [] for k in ("t", "q", "dq", "tau", "tau_applied", "qd", "z", "T", "T_d", "compute", "qd_next", "prev")}
    joint = law.startswith("joint")
    unreachable = 0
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
        preview = scenario.preview(t, dt, p)
        # θd(k): the scenario's for the joint laws, the θd the task laws carry for their integral
        qd_now = scenario.at(t) if joint else (q if controller.qd_prev is None else controller.qd_prev)
        t0 = time.perf_counter()
        if law == "joint_mpc":
            tau = controller.step(q, dq, preview)
        elif law == "joint_mpci":
            tau = controller.step(q, dq, qd_now, preview)
        elif law == "task_nik":
            tau = controller.step(q, dq, preview)
        else:
            tau = controller.step(q, dq, scenario.at(t), preview)
        rec["compute"].append(time.perf_counter() - t0)
        if law == "task_ik":
            unreachable += controller.unreachable
            qd_now = controller.qd_prev  # θd(k) of eq (65), this step's
        rec["tau"].append(np.asarray(tau, dtype=float))
        rec["qd"].append(np.asarray(qd_now, dtype=float))
        rec["z"].append(np.asarray(getattr(controller, "z", np.zeros(n)), dtype=float).copy())
        rec["qd_next"].append(np.asarray(getattr(controller, "qd_prev", None) if not joint else np.zeros(n)))
        rec["prev"].append(preview)
        rec["tau_applied"].append(plant.apply(tau, dt))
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
        saturated=plant.saturated,
        unreachable=unreachable,
    )
