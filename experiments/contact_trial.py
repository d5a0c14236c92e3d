"""A first trial of the kept force design in three dimensions: over the FR3's generated MPC-I_NIK, in the contact scene.

``python -m mpci_codegen.experiments.contact_trial`` (about 30 s) runs, before the hybrid law
exists in C, the design ``docs/design/force.md`` keeps, wrapped around the FR3's generated
``task_nik`` (its stateful C, ``configs/fr3.toml``, the loop's delay compensated):

* the FR3 holds the tool (:class:`~mpci_codegen.sim.contact_scene.Tool`) pointing down, its tip
  5 mm above a table (:class:`~mpci_codegen.sim.contact_scene.Table`) of 1e4 or 1e5 N/m;
* **approach**: the tip's desired pose moves down at 2 cm/s; the tool's weight is held
  (``Jᵀ m g`` at its centre of mass);
* **contact** when the measured normal force (the wrist sensor's reading as the loop gives it,
  ``RobotLoop.measure_wrench``: 0.05 N of noise in ``fci``; rotated by the measured pose, the
  tool's weight taken off) passes 2 N: the desired force ramps to 10 N over 0.2 s;
* **force**: the pose preview's normal coordinate becomes ``x + (F_d − F)/k̂`` (the stiffness in
  the prediction, :class:`~mpci_codegen.design.force.StiffnessEstimate` from 3e5 N/m), and the
  desired force is fed forward as ``Jᵀ F_d``; the tangential position and the orientation are
  held as MPC-I_NIK holds them.

Per run (:func:`run_trial`): the mean and standard deviation of the normal force over the last
0.5 s [N], its largest value [N], the overshoot of the ramp's end [%], the 2 % settling time
after the ramp [s], and the tip's largest tangential drift [mm].

Units: m, s, N.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
import tempfile
from importlib import resources
from pathlib import Path

import numpy as np
import pinocchio as pin
from mpci_codegen.sim.contact_scene import ContactScene, Table, Tool
from mpci_codegen.sim.plant import MISMATCH, NOMINAL, Plant, flange_frame
from mpci_codegen.sim.robot_loop import PRESETS, RobotLoop

from mpci_codegen.config import load_config
from mpci_codegen.control.posture import range_middle
from mpci_codegen.design.force import StiffnessEstimate
from mpci_codegen.emit.generate import emit
from mpci_codegen.model.robot import robot_for
from mpci_codegen.runtime.library import GeneratedLibrary
from mpci_codegen.runtime.stateful import StatefulTaskNIK

__all__ = ["run_trial", "main"]

F_HOLD, F_CONTACT, RAMP, V_APPROACH, GAP = 10.0, 2.0, 0.2, 0.02, 0.005  # N, N, s, m/s, m


def _posture(robot, a: np.ndarray, length: float):
    """A posture with the flange pointing down and the tip at (0.45, 0, 0.25) m: ``(q, R)`` (damped least squares)."""
    model, data, fid = robot.model, robot.model.createData(), robot.frame_id
    q = range_middle(robot).copy()
    pin.framesForwardKinematics(model, data, q)
    R0 = data.oMf[fid].rotation
    v = R0 @ a
    axis, c = np.cross(v, [0.0, 0.0, -1.0]), float(v @ [0.0, 0.0, -1.0])
    s = np.linalg.norm(axis)
    R = (pin.exp3(axis / s * np.arctan2(s, c)) if s > 1e-9 else np.eye(3)) @ R0
    target = pin.SE3(R, np.array([0.45, 0.0, 0.25]) - R @ a * length)
    for _ in range(200):
        pin.framesForwardKinematics(model, data, q)
        err = pin.log6(data.oMf[fid].inverse() * target).vector
        J = pin.computeFrameJacobian(model, data, q, fid, pin.LOCAL)
        q = q + J.T @ np.linalg.solve(J @ J.T + 1e-6 * np.eye(6), err)
    return q, R


def _setup(stiffness: float, loop: str, plant: str, folder: Path):
    with resources.as_file(resources.files("mpci_codegen") / "configs" / "fr3.toml") as path:
        cfg = load_config(path)
    delay = PRESETS["fci"].delay if loop == "fci" else 0
    laws = ["rnea", "fk", "dynamics", "nik_preview", "task_nik"]
    cfg = cfg.replace(controller={"delay": delay}, output={"laws": laws, "prefix": f"trial_d{delay}"})
    lib = GeneratedLibrary(emit(cfg, folder).folder)
    robot, tool = robot_for(cfg), Tool()
    R_fl, _ = flange_frame(robot)
    a = np.array(robot.model.frames[robot.frame_id].placement.rotation).T @ R_fl[:, 2]  # flange z, ee frame
    q0, R = _posture(robot, a, tool.length)
    data = robot.model.createData()
    pin.framesForwardKinematics(robot.model, data, q0)
    tip0 = data.oMf[robot.frame_id].translation + R @ a * tool.length
    table = Table(height=tip0[2] - tool.radius - GAP, stiffness=stiffness, centre=(tip0[0], tip0[1]))
    base = Plant(robot, MISMATCH if plant == "mismatch" else NOMINAL, scene=ContactScene(table, tool))
    preset = PRESETS["fci"] if loop == "fci" else dataclasses.replace(PRESETS["ideal"], robot_gravity=True)
    return cfg, lib, robot, tool, a, q0, R, tip0, base, RobotLoop(base, preset, cfg.controller.dt)


def run_trial(stiffness: float = 1e4, loop: str = "fci", plant: str = "nominal", seconds: float = 3.0) -> dict:
    """One run (module docstring); ``loop``: ``ideal`` or ``fci``, ``plant``: ``nominal`` or ``mismatch``."""
    with tempfile.TemporaryDirectory() as tmp:
        cfg, lib, robot, tool, a, q0, R, tip0, base, arm = _setup(stiffness, loop, plant, Path(tmp))
        model, data, fid, L = robot.model, robot.model.createData(), robot.frame_id, tool.length
        dt, p, lead = cfg.controller.dt, cfg.controller.p, cfg.controller.delay * cfg.controller.dt
        scene, est = base.scene, StiffnessEstimate(3e3, 3e5, 1.5)
        R_ee_fl = (
            np.array(model.frames[fid].placement.rotation).T @ flange_frame(robot)[0]
        )  # the flange in the ee frame
        arm.reset(q0)
        ctrl = StatefulTaskNIK(lib)
        ctrl.reset(qd0=q0)
        t_contact, rows = None, []
        for k in range(int(round(seconds / dt))):
            t = k * dt
            q, dq = arm.measure()
            pin.framesForwardKinematics(model, data, q)
            T = data.oMf[fid]
            tip = T.translation + T.rotation @ a * L
            R_w = T.rotation @ R_ee_fl  # the sensor's frame, from the measured state
            f = -(R_w @ arm.measure_wrench()[:3])[2] + tool.mass * 9.81
            if t_contact is None and f > F_CONTACT and k > 20:  # the first periods: the arm settling on its hold
                t_contact = t
            if t_contact is not None:
                est.update(-tip[2], f)

            def desired(ti, t_contact=t_contact, tip=tip, f=f):
                if t_contact is None:
                    return tip0[2] - V_APPROACH * ti, 0.0
                f_d = min(F_HOLD, F_CONTACT + (F_HOLD - F_CONTACT) * (ti - t_contact) / RAMP)
                return tip[2] - (f_d - f) / est.predicted, f_d

            poses = []
            for i in range(1, p + 1):
                z, _ = desired(t + lead + i * dt)
                poses.append(pin.SE3(R, np.array([tip0[0], tip0[1], z]) - R @ a * L).homogeneous)
            tau = ctrl.step(q, dq, np.hstack(poses))
            J = pin.computeFrameJacobian(model, data, q, fid, pin.LOCAL_WORLD_ALIGNED)
            hold = J[:3] - pin.skew(T.rotation @ a * L / 2) @ J[3:]
            tau = tau + hold.T @ np.array([0.0, 0.0, tool.mass * 9.81])  # the tool's weight
            _, f_d = desired(t + lead)
            if f_d:
                at_tip = J[:3] - pin.skew(T.rotation @ a * L) @ J[3:]
                tau = tau + at_tip.T @ np.array([0.0, 0.0, -f_d])  # the desired force, fed forward
            arm.apply(tau, dt)
            drift = np.linalg.norm(scene.tip(base.data)[:2] - tip0[:2])
            rows.append((t, scene.normal_force(base.model, base.data), drift))
    return _figures(np.array(rows), t_contact)


def _figures(rows: np.ndarray, t_contact: float | None) -> dict:
    t, f, drift = rows[:, 0], rows[:, 1], rows[:, 2]
    last = t >= t[-1] - 0.5
    out = {"contact_s": t_contact, "mean_n": float(f[last].mean()), "std_n": float(f[last].std()),
           "max_n": float(f.max()), "drift_mm": float(1000.0 * drift.max())}  # fmt: skip
    if t_contact is not None:
        end = t_contact + RAMP
        after = t >= end
        outside = np.flatnonzero((np.abs(f - F_HOLD) > 0.02 * F_HOLD) & after)
        out["overshoot_pct"] = float(100.0 * (f[after].max() - F_HOLD) / (F_HOLD - F_CONTACT))
        out["settling_s"] = float(t[outside[-1]] - end) if outside.size else 0.0
    return out


def main(argv: list[str] | None = None) -> int:
    """The four runs: 1e4 and 1e5 N/m, nominal and mismatch plant, in the ``fci`` loop."""
    argparse.ArgumentParser(prog="python -m mpci_codegen.experiments.contact_trial", description=__doc__).parse_args(
        argv
    )
    for stiffness in (1e4, 1e5):
        for plant in ("nominal", "mismatch"):
            r = run_trial(stiffness, "fci", plant)
            print(f"{stiffness:.0e} N/m, {plant}: " + ", ".join(f"{k} {v:.4g}" for k, v in r.items() if v is not None))
    return 0


if __name__ == "__main__":
    sys.exit(main())
