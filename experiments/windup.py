"""Hold and release: integral windup with and without anti-windup, on the MuJoCo UR5.

The arm starts at rest at Scenario J's start pose, except one joint ``offset`` rad short
of it; the desired joint vector is the start pose, constant. For ``hold`` seconds that
joint is held where it starts by a stiff spring (a stop, :meth:`sim.plant.Plant.hold`),
then released. The controller is joint-space MPC-I with a torque limit ``limit`` on the
held joint, so the torque saturates during the hold. Without anti-windup the integral
grows with the hold and drives the joint past its target after release; with conditional
integration (:mod:`mpci_codegen.runtime.safety`) it is frozen while saturated, and the overshoot
does not depend on how long the joint was held.

Units: s, rad, N·m.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np
from mpci_codegen.sim.closed_loop import Trace, run
from mpci_codegen.sim.plant import NOMINAL, Plant
from mpci_codegen.sim.scenarios import JointScenario, scenario_j

from mpci_codegen.runtime.controllers import JointMPCI

__all__ = ["HoldResult", "hold_and_release", "windup_experiment"]


@dataclass(frozen=True)
class HoldResult:
    """One hold-and-release run.

    Attributes:
        trace: the closed-loop record.
        overshoot: largest ``q_j − θd_j`` after the release [rad] (the joint starts below).
        z_max: largest ``|z_j|`` of the held joint [rad·s].
        saturated_steps: control steps with the held joint's torque at its limit.
    """

    trace: Trace
    overshoot: float
    z_max: float
    saturated_steps: int


def hold_and_release(
    backend,
    robot,
    dt: float,
    p: int,
    hold: float,
    anti_windup: bool,
    joint: int = 3,
    offset: float = 0.5,
    limit: float = 5.0,
    after: float = 4.0,
    controller_class=JointMPCI,
) -> HoldResult:
    """Run the hold-and-release experiment once (``joint`` 0-based; ``hold``, ``after`` in s)."""
    target = scenario_j().theta_init.copy()
    start = target.copy()
    start[joint] -= offset
    tau_max = np.array(backend.safety.tau_max, dtype=float)
    tau_max[joint] = limit
    safety = dataclasses.replace(backend.safety, tau_max=tau_max, anti_windup=anti_windup)
    controller = controller_class(backend, safety=safety)
    scenario = JointScenario("hold", target, target, 1.0, hold + after, start_at=start)

    def events(t, plant):
        if t < hold:
            plant.hold(joint, start[joint])
        else:
            plant.release()

    trace = run(controller, Plant(robot, NOMINAL), scenario, dt, p, events=events)
    released = trace.t[:-1] >= hold
    overshoot = float(np.max(trace.q[:-1][released, joint] - target[joint]))
    saturated = int(np.sum(np.abs(trace.tau[:, joint]) >= limit))
    return HoldResult(trace, overshoot, float(np.abs(trace.z[:, joint]).max()), saturated)


def windup_experiment(setup, out, holds=(1.0, 3.0)) -> dict:
    """Hold 1 s and 3 s, with and without anti-windup, on the stateful C: ``windup.png`` and figures.

    Returns ``{"1s": {"anti_windup": {"overshoot_rad": …, "z_max": …, …}, "without": {…}}, …}``.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from mpci_codegen.runtime.stateful import StatefulJointMPCI

    cfg = setup.cfg
    results, metrics = {}, {}
    for hold in holds:
        for aw in (True, False):
            res = hold_and_release(
                setup.lib,
                setup.robot,
                cfg.controller.dt,
                cfg.controller.p,
                hold,
                aw,
                controller_class=StatefulJointMPCI,
            )
            results[hold, aw] = res
            metrics.setdefault(f"{hold:g}s", {})["anti_windup" if aw else "without"] = {
                "overshoot_rad": res.overshoot,
                "z_max": res.z_max,
                "saturated_steps": res.saturated_steps,
            }
    fig, axes = plt.subplots(2, 1, figsize=(7, 5.5), sharex=True)
    colours = {True: "tab:blue", False: "tab:red"}
    for (hold, aw), res in results.items():
        tr = res.trace
        style = "-" if hold == max(holds) else ":"
        label = f"held {hold:g} s, {'anti-windup' if aw else 'no anti-windup'}"
        axes[0].plot(tr.t, tr.q[:, 3] - tr.qd[-1, 3], style, color=colours[aw], label=label, lw=1.2)
        axes[1].plot(tr.t[:-1], tr.z[:, 3], style, color=colours[aw], lw=1.2)
    axes[0].axhline(0.0, color="k", lw=0.6)
    axes[0].set_ylabel("θ4 − θd4 [rad]")
    axes[1].set_ylabel("z4 [rad·s]")
    axes[1].set_xlabel("t [s] (the joint is released at the end of its hold)")
    axes[0].legend(fontsize=8, loc="upper right")
    axes[0].set_title("Wrist 1 held against a 5 N·m limit, then released (MPC-I, stateful C)")
    for ax in axes:
        ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(out / "windup.png", dpi=110)
    plt.close(fig)
    return metrics
