"""What a scenario asks of an arm beyond what it can give, said before it runs (``simulate``'s notes).

:func:`demands` compares the static (gravity) torque at a scenario's start and end with the
torque limits, on the model and on the plant that runs, and a joint reference with the joints'
ranges. Units: rad, N·m.
"""

from __future__ import annotations

import numpy as np

from mpci_codegen.config import ControllerConfig
from mpci_codegen.model.robot import RobotModel

from .scenarios import JointScenario

__all__ = ["demands"]


def demands(cfg: ControllerConfig, robot: RobotModel, scenario, duration: float, plant=None) -> list[str]:
    """What ``scenario`` asks beyond the arm, as notes: static torques above a limit, a reference outside a range.

    The static torque is the gravity torque at the start and, for a joint motion, the end pose,
    against ``[safety] torque_limit``: the model's, ``τ = rnea(q, 0, 0)`` [N·m], and, with a
    :class:`~.plant.Plant` given, the plant's (MuJoCo's bias force at rest: its payload and link
    masses), which the note names where they differ. The reference is a joint motion's ``θd(t)``
    [rad] over ``duration`` [s] against the robot's joint ranges.
    """
    from mpci_codegen.check.reference import Reference

    ref = Reference(robot, cfg)
    tau_max = ref.safety.tau_max
    joint = isinstance(scenario, JointScenario)
    poses = {"start": scenario.start, **({"end": scenario.at(scenario.duration)} if joint else {})}
    zero = np.zeros(robot.n)
    model = {pose: np.abs(ref.rnea(q, zero, zero)) for pose, q in poses.items()}
    real = {pose: _plant_static(plant, q) for pose, q in poses.items()} if plant is not None else model
    notes = []
    for j, name in enumerate(robot.joint_names):
        over = []
        for pose in poses:
            a, b = model[pose][j], real[pose][j]
            if max(a, b) > tau_max[j]:
                on_plant = "" if plant is None or abs(a - b) <= 1e-6 * max(1.0, a) else f" ({b:.4g} N·m on this plant)"
                over.append(f"{a:.4g} N·m at the {pose}{on_plant}")
        if over:
            notes.append(
                f"the static torque of joint {j + 1} ({name}) is {' and '.join(over)}, above its torque limit "
                f"{tau_max[j]:.4g} N·m: the controller will clamp it and the arm cannot hold the pose"
            )
    if joint:
        ts = np.linspace(0.0, max(duration, 0.0), max(int(round(duration / cfg.controller.dt)), 1) + 1)
        qd = np.array([scenario.at(t) for t in ts])
        for j, name in enumerate(robot.joint_names):
            lo, hi = qd[:, j].min(), qd[:, j].max()
            if lo < robot.lower[j] or hi > robot.upper[j]:
                notes.append(
                    f"the reference of joint {j + 1} ({name}) spans [{lo:.4g}, {hi:.4g}] rad, outside its range "
                    f"[{robot.lower[j]:.4g}, {robot.upper[j]:.4g}] rad: expect joint-limit warnings"
                )
    return notes


def _plant_static(plant, q) -> np.ndarray:
    """``|τ|`` [N·m] the plant needs to hold ``q`` at rest: MuJoCo's bias force there (its gravity)."""
    plant.reset(q)
    return np.abs(np.array(plant.data.qfrc_bias, dtype=float))
