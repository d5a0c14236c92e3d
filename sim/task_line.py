"""A straight line of the end effector, orientation held: MPC-I_NIK on any arm, closed loop.

The scenario (``docs/arms.md``): the arm starts at rest at ``start`` (default its rest posture,
:func:`~mpci_codegen.config.task.rest_posture`); the end effector moves ``length`` (10 cm) along
``direction`` in ``duration`` (4 s, a fifth-order time scaling) with its orientation held, and
the pose is then held until ``horizon`` (8 s). ``legs > 1`` goes back and forth: ``legs``
segments of ``length``, each in ``duration``.

What is measured (:class:`LineResult`):

* the position error ``‖p − p_d‖`` [m] and the rotation error ``‖log(R_dᵀ R)‖`` [rad], largest
  and final;
* the **joint drift**: the largest ``|d_j(t)|`` over the run, where
  ``d(t) = Σ_k N(θ_k)(θ_{k+1} − θ_k)`` is the self-motion accumulated since the start,
  ``N = I − J⁺J`` the projector on the null space of the task law's Jacobian at the measured
  joints (the 6×n body Jacobian, or the 3×n position Jacobian for the position-only law of an
  arm with fewer than 6 joints; ``J⁺`` undamped): the part of the joint motion that moves no
  coordinate of the task. An arm without a null space has ``d = 0``;
* the joint motion while the pose is held (``max |θ(horizon) − θ(end of motion)|``), the largest
  ``|θ − θ_start|`` (task motion and self-motion together), and for ``legs ≥ 4`` the
  non-repeatability: the largest ``|θ − θ_first|`` between the joint vectors at the returns to
  the start position (every second leg), ``θ_first`` the first return's;
* the smallest singular value of the task Jacobian along the run (a line that leaves the arm's
  reach shows it falling to 0) and the smallest distance to a joint limit (negative: past it).

``python -m mpci_codegen.sim.task_line --config arm.toml`` runs it on the nominal plant over the
NumPy reference (``--generated DIR``: over the generated C in ``DIR``) and prints the figures.

Units: s, m, rad.
"""

from __future__ import annotations

import argparse
import json
import sys
from dataclasses import dataclass, field

import numpy as np

from mpci_codegen.check.reference import Reference
from mpci_codegen.config import ControllerConfig, load_config
from mpci_codegen.control.posture import rest_posture
from mpci_codegen.model.robot import RobotModel, robot_for
from mpci_codegen.runtime.controllers import TaskNIK

from .closed_loop import Trace, run
from .plant import Plant
from .scenarios import PoseScenario

__all__ = ["LineResult", "line_scenario", "default_direction", "self_motion", "run_line", "main"]


def default_direction(robot: RobotModel, start) -> np.ndarray:
    """Horizontal, toward the base's vertical axis from the end effector at ``start``: ``(−x, −y, 0)/‖·‖``.

    Drawn in toward the base, a line from a mid-range posture stays within the arm's reach;
    ``(−1, 0, 0)`` if the end effector is on the axis.
    """
    p = robot.pose(start)[:3, 3]
    d = np.array([-p[0], -p[1], 0.0])
    norm = np.linalg.norm(d)
    return d / norm if norm > 1e-9 else np.array([-1.0, 0.0, 0.0])


def line_scenario(
    robot: RobotModel,
    cfg: ControllerConfig,
    start=None,
    direction=None,
    length: float = 0.1,
    duration: float = 4.0,
    horizon: float | None = None,
    legs: int = 1,
) -> PoseScenario:
    """The line (module docstring) as a :class:`~mpci_codegen.sim.scenarios.PoseScenario`.

    Args:
        robot, cfg: the arm and its configuration (its ``[task] rest_posture`` is the default start).
        start: the joint vector the arm starts at, at rest [rad]; its pose is ``T_d(0)``.
        direction: the line's direction in the base frame (normalised); default :func:`default_direction`.
        length: the length of a leg [m]; ``duration``: its time [s]; ``legs``: how many, back and forth.
        horizon: the simulated time [s] (default ``legs · duration + 4``).

    """
    start = rest_posture(cfg, robot) if start is None else np.asarray(start, dtype=float)
    direction = default_direction(robot, start) if direction is None else np.asarray(direction, dtype=float)
    direction = direction / np.linalg.norm(direction)
    T0 = robot.pose(start)
    p0, p1 = T0[:3, 3], T0[:3, 3] + length * direction
    waypoints = np.array([p0 if i % 2 == 0 else p1 for i in range(legs + 1)])
    total = legs * duration
    horizon = total + 4.0 if horizon is None else horizon
    return PoseScenario("line", waypoints, T0[:3, :3], T0[:3, :3], total, horizon, start)


def self_motion(ref: Reference, q: np.ndarray) -> np.ndarray:
    """``d(t)`` of the module docstring for the joint trajectory ``q`` (rows), from 0 [rad]."""
    n = ref.n
    jac = ref.body_jacobian if ref.task_rows == 6 else ref.position_jacobian
    out = [np.zeros(n)]
    for k in range(len(q) - 1):
        J = jac(q[k])
        null = np.eye(n) - np.linalg.pinv(J) @ J
        out.append(out[-1] + null @ (q[k + 1] - q[k]))
    return np.array(out)


def _rotation_error(R_d: np.ndarray, R: np.ndarray) -> float:
    c = np.clip((np.trace(R_d.T @ R) - 1.0) / 2.0, -1.0, 1.0)
    return float(np.arccos(c))


@dataclass
class LineResult:
    """The figures of one line run (module docstring) [m, rad]."""

    trace: Trace = field(repr=False)
    position_error: np.ndarray = field(repr=False)
    rotation_error: np.ndarray = field(repr=False)
    drift_path: np.ndarray = field(repr=False)
    max_position_error: float
    final_position_error: float
    max_rotation_error: float
    final_rotation_error: float
    drift: float
    hold_motion: float
    max_joint_change: float
    repeatability: float | None
    sigma_min: float
    limit_margin: float

    def summary(self) -> dict:
        """The scalar figures, as plain floats."""
        keys = (
            "max_position_error",
            "final_position_error",
            "max_rotation_error",
            "final_rotation_error",
            "drift",
            "hold_motion",
            "max_joint_change",
            "repeatability",
            "sigma_min",
            "limit_margin",
        )
        return {k: (None if getattr(self, k) is None else float(getattr(self, k))) for k in keys}


def run_line(
    robot: RobotModel,
    cfg: ControllerConfig,
    backend=None,
    plant: Plant | None = None,
    reference: Reference | None = None,
    **scenario,
) -> LineResult:
    """Run MPC-I_NIK along the line on ``plant`` (default the nominal ``Plant(robot)``) and measure it.

    Args:
        robot, cfg: the arm and its configuration.
        backend: the laws (a :class:`~mpci_codegen.runtime.GeneratedLibrary` or a
            :class:`~mpci_codegen.check.reference.Reference`); default ``Reference(robot, cfg)``.
        plant: the simulated arm.
        reference: the reference used for the Jacobians of the measures (default a new one).
        **scenario: the arguments of :func:`line_scenario` (``start``, ``direction``, ``length``,
            ``duration``, ``horizon``, ``legs``).

    """
    ref = reference or Reference(robot, cfg)
    backend = ref if backend is None else backend
    sc = line_scenario(robot, cfg, **scenario)
    trace = run(TaskNIK(backend), plant or Plant(robot), sc, cfg.controller.dt, cfg.controller.p)
    T, T_d = trace.T, trace.T_d
    e_p = np.linalg.norm(T[:, :3, 3] - T_d[:, :3, 3], axis=1)
    e_r = np.array([_rotation_error(b[:3, :3], a[:3, :3]) for a, b in zip(T, T_d, strict=True)])
    d = self_motion(ref, trace.q)
    k_end = int(round(sc.duration / cfg.controller.dt))
    jac = ref.body_jacobian if ref.task_rows == 6 else ref.position_jacobian
    sigma = min(float(np.linalg.svd(jac(q), compute_uv=False)[-1]) for q in trace.q[::4])
    legs = len(sc.waypoints) - 1
    repeat = None
    if legs >= 4:
        leg = sc.duration / legs
        returns = [trace.q[int(round(2 * r * leg / cfg.controller.dt))] for r in range(1, legs // 2 + 1)]
        repeat = max(float(np.abs(x - returns[0]).max()) for x in returns)
    return LineResult(
        trace=trace,
        position_error=e_p,
        rotation_error=e_r,
        drift_path=d,
        max_position_error=float(e_p.max()),
        final_position_error=float(e_p[-1]),
        max_rotation_error=float(e_r.max()),
        final_rotation_error=float(e_r[-1]),
        drift=float(np.abs(d).max()),
        hold_motion=float(np.abs(trace.q[-1] - trace.q[min(k_end, len(trace.q) - 1)]).max()),
        max_joint_change=float(np.abs(trace.q - trace.q[0]).max()),
        repeatability=repeat,
        sigma_min=sigma,
        limit_margin=float(np.min(np.minimum(trace.q - robot.lower, robot.upper - trace.q))),
    )


def main(argv=None) -> int:
    """``python -m mpci_codegen.sim.task_line --config arm.toml [--generated DIR] [...]``: print the figures.

    ``--generated DIR`` is run as it is, not generated: a folder whose configuration digest is not
    the configuration's (after ``--nullspace-gain``) is refused with
    :class:`~mpci_codegen.errors.StaleGeneratedError`'s message, exit status 2.
    """
    ap = argparse.ArgumentParser(prog="python -m mpci_codegen.sim.task_line", description=__doc__.splitlines()[0])
    ap.add_argument("--config", required=True, help="the arm's TOML configuration")
    ap.add_argument("--generated", help="a generated folder (its C in the loop); default the NumPy reference")
    ap.add_argument("--start", help="start joint vector, comma-separated [rad] (default the rest posture)")
    ap.add_argument("--direction", help="line direction x,y,z (default toward the base, horizontal)")
    ap.add_argument("--length", type=float, default=0.1, help="leg length [m] (0.1)")
    ap.add_argument("--duration", type=float, default=4.0, help="time of a leg [s] (4)")
    ap.add_argument("--horizon", type=float, help="simulated time [s] (legs x duration + 4)")
    ap.add_argument("--legs", type=int, default=1, help="legs back and forth (1)")
    ap.add_argument("--nullspace-gain", type=float, help="override [task] nullspace_gain [1/s]")
    args = ap.parse_args(argv)
    cfg = load_config(args.config)
    if args.nullspace_gain is not None:
        cfg = cfg.replace(task={"nullspace_gain": args.nullspace_gain})
    robot = robot_for(cfg)
    backend = None
    if args.generated:  # the folder named is run as it is: one of another configuration is refused
        from mpci_codegen.errors import MpciError
        from mpci_codegen.runtime.library import GeneratedLibrary
        from mpci_codegen.runtime.metadata import check_fresh

        try:
            check_fresh(args.generated, cfg)
        except MpciError as exc:
            ap.error(str(exc))
        backend = GeneratedLibrary(args.generated)

    def vec(text):
        return None if text is None else np.array([float(x) for x in text.split(",")])

    res = run_line(
        robot,
        cfg,
        backend,
        start=vec(args.start),
        direction=vec(args.direction),
        length=args.length,
        duration=args.duration,
        horizon=args.horizon,
        legs=args.legs,
    )
    json.dump(res.summary(), sys.stdout, indent=2)
    print()
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
