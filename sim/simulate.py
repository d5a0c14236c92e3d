"""``mpci-codegen simulate``: a configuration's generated laws in MuJoCo, on a named scenario and plant.

``mpci-codegen simulate --config my_arm.toml --scenario joint --plant mismatch`` generates the
configuration's C if its folder is missing (``--generated``, default ``generated``), builds the
plant from the robot's own file (:class:`~.plant.Plant`), runs the laws (``--law``, default the
scenario's :data:`DEFAULT_LAWS`) in the one closed loop (:func:`~.closed_loop.run`, the
generated C through its Python binding; the constrained laws through
:class:`~mpci_codegen.runtime.constrained.ConstrainedController` under the configuration's
:func:`~mpci_codegen.limits.plan_limits`, ``--v-max`` and ``--a-max`` replacing their speed and
acceleration columns), and writes the metrics (``simulate_<robot>_<scenario>_<plant>.json``)
and a figure (``.png``) into ``--out`` (default ``results/simulate``), then prints a one-screen
summary: per law the final and the largest error, the periods the controller clamped a
torque, those with a joint-limit warning, those the plant clipped, and the largest speed.
Before running it says, as notes, where the scenario asks more than the arm can give: a
static (gravity) torque above a joint's torque limit at the start or end pose, a reference
outside a joint's range.

Scenarios (:data:`SCENARIOS`):

* ``joint``: a quintic move of ``--amplitude`` (default ``+0.3``) rad on every joint over 4 s
  from ``--start`` (default the middle of the joints' ranges, 0 for a joint without limits;
  ``rest``: ``[task] rest_posture``), 8 s simulated; the joint laws;
* ``J``: the paper's Scenario J (the UR family: 6 joints); the joint laws;
* ``F``: the paper's Scenario F (the UR family, with its closed-form inverse kinematics for the
  start); the task laws.

Plants: ``nominal`` (:data:`~.plant.NOMINAL`), ``mismatch`` (:data:`~.plant.MISMATCH`), or a
TOML file whose ``[mismatch]`` table gives :class:`~.plant.Mismatch`'s fields.

The same from Python::

    from mpci_codegen.config import load_config
    from mpci_codegen.sim.simulate import simulate

    result = simulate(load_config("my_arm.toml"), scenario="joint", plant="mismatch", laws=["joint_mpci_qp"])
    print(result.summary())          # the table the command prints
    result.metrics["MPC-I QP"]["final_error_deg"]  # per joint [deg]

Units: s, rad, rad/s, N·m, deg in the metrics where named so, mm for positions.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from mpci_codegen.config import ControllerConfig, load_config
from mpci_codegen.control.posture import range_middle, rest_posture
from mpci_codegen.errors import CommunicationAbortError, ConfigError, MpciError
from mpci_codegen.laws import LAWS
from mpci_codegen.limit_kinds import COLUMNS as LIMIT_COLUMNS
from mpci_codegen.limits import PlanLimits, plan_limits
from mpci_codegen.model.robot import RobotModel, robot_for
from mpci_codegen.reports import write_json
from mpci_codegen.runtime.constrained import ConstrainedController
from mpci_codegen.runtime.controllers import JointMPC, JointMPCI, TaskIK, TaskNIK
from mpci_codegen.runtime.library import GeneratedLibrary
from mpci_codegen.runtime.protocol import user_inputs
from mpci_codegen.runtime.stateful import stateful_controller
from mpci_codegen.status import CODES

from .closed_loop import Trace, run
from .demands import demands
from .plant import PLANTS, Plant, mismatch_from
from .robot_loop import Loop, RobotLoop, loop_from
from .scenarios import JointScenario, scenario_f, scenario_j

__all__ = [
    "SCENARIOS",
    "PLANTS",
    "LABELS",
    "DEFAULT_LAWS",
    "Result",
    "joint_move",
    "joint_start",
    "joint_errors",
    "laws_for",
    "demands",
    "mismatch_from",
    "simulate",
    "main",
]

SCENARIOS = ("joint", "J", "F")
#: The ``joint`` scenario: amplitude [rad], motion [s], simulated [s].
JOINT_MOVE = (0.3, 4.0, 8.0)
#: The laws ``simulate`` runs, by registry name, and how its reports name them.
LABELS = {
    "joint_mpc": "MPC",
    "joint_mpci": "MPC-I",
    "task_nik": "MPC-I_NIK",
    "task_ik": "MPC-I_IK",
    "joint_mpci_qp": "MPC-I QP",
    "task_nik_qp": "MPC-I_NIK QP",
    "ct_pd": "CT-PD",
    "ct_pid": "CT-PID",
    "joint_impedance": "impedance",
}
#: The laws of each scenario when ``--law`` is not given (those the configuration emits).
DEFAULT_LAWS = {"joint": ("joint_mpc", "joint_mpci"), "J": ("joint_mpc", "joint_mpci"), "F": ("task_nik",)}
#: The controllers over the generated C of the CasADi laws (the constrained ones: ConstrainedController).
_CONTROLLERS = {cls.law: cls for cls in (JointMPC, JointMPCI, TaskNIK, TaskIK)}


def joint_move(
    robot: RobotModel,
    amplitude: float = JOINT_MOVE[0],
    duration: float = JOINT_MOVE[1],
    horizon: float = JOINT_MOVE[2],
    start=None,
) -> JointScenario:
    """A quintic move of ``amplitude`` [rad] on every joint over ``duration`` [s], from ``start`` [rad].

    ``start`` defaults to the middle of the ranges (:func:`~mpci_codegen.control.posture.range_middle`).
    A move that leaves a joint's range is built all the same: :func:`demands` says so.
    """
    begin = range_middle(robot) if start is None else np.array(start, dtype=float)
    return JointScenario("joint", begin, begin + amplitude, duration, horizon)


def joint_start(cfg: ControllerConfig, robot: RobotModel, start) -> np.ndarray | None:
    """The joint scenario's start [rad] of ``--start``: ``None``, ``"middle"``, ``"rest"`` or ``n`` values.

    ``None`` and ``"middle"``: the middle of the ranges; ``"rest"``: ``[task] rest_posture``.

    Raises:
        ConfigError: neither a name nor ``n`` numbers (the message names the joints).
    """
    if start is None or start == "middle":
        return range_middle(robot)
    if start == "rest":
        return rest_posture(cfg, robot)
    names = ", ".join(robot.joint_names)
    try:
        values = np.array([float(v) for v in ([start] if isinstance(start, str) else start)], dtype=float)
    except (TypeError, ValueError):
        values = None
    if values is None or values.size != robot.n or not np.all(np.isfinite(values)):
        given = start if isinstance(start, str) else " ".join(map(str, start))
        got = repr(given) if values is None else f"{values.size} values"
        raise ConfigError("start", f'must be "rest", "middle" or {robot.n} joint values [rad] ({names}); got {got}')
    return values


def _task_law(law: str) -> bool:
    """Whether ``law`` follows poses (its inputs name ``T_preview``) rather than joint references."""
    return "T_preview" in user_inputs(law)


def laws_for(cfg: ControllerConfig, scenario: str, names=None) -> tuple[str, ...]:
    """The laws to run on ``scenario``: ``names`` (registry names), else :data:`DEFAULT_LAWS`; in that order.

    Joint laws run on ``joint`` and ``J``, task laws on ``F``, and only the configuration's.

    Raises:
        ConfigError: a name that is not such a law (the message names the valid ones).
    """
    task = scenario == "F"
    valid = [law for law in cfg.output.laws if law in LABELS and _task_law(law) == task]
    kind = "task" if task else "joint"
    if names is None:
        chosen = [law for law in DEFAULT_LAWS[scenario] if law in valid]
        if not chosen:
            raise ConfigError(
                "law", f"{cfg.name} emits none of scenario {scenario}'s {kind} laws; add one to output.laws"
            )
        return tuple(chosen)
    for name in names:
        if name in valid:
            continue
        if name not in LABELS:
            why = "not a controller law" if name in LAWS else "not a law"
        elif name not in cfg.output.laws:
            why = f"not in {cfg.name}'s output.laws"
        else:
            why = f"a {'joint' if task else 'task'} law, and scenario {scenario} runs {kind} laws"
        raise ConfigError("law", f"{name!r} is {why}: give one of {', '.join(valid) or '(none)'}")
    return tuple(dict.fromkeys(names))


@dataclass
class Result:
    """One ``simulate`` run: what ran, its traces and metrics (by :data:`LABELS`), where the files went."""

    robot: str
    scenario: str
    plant: str
    traces: dict[str, Trace]
    metrics: dict
    notes: list[str] = field(default_factory=list)
    files: list[Path] = field(default_factory=list)
    wall_s: float = 0.0
    loop: str = "ideal"

    def summary(self) -> str:
        """The one-screen summary the command prints."""
        lines = [f"{self.robot}, scenario {self.scenario}, plant {self.plant}, loop {self.loop} ({self.wall_s:.1f} s)"]
        lines += [f"  note: {n}" for n in self.notes]
        for law, m in self.metrics.items():
            if "aborted" in m:  # the loop lost abort_after commands in a row: that law's run stopped
                lines.append(f"  {law:12s} aborted: {m['aborted']}")
                continue
            if "final_error_deg" in m:
                final = np.abs(m["final_error_deg"])
                speed = np.asarray(m["max_speed_rad_s"])
                lines.append(
                    f"  {law:12s} final error {final.max():.4g} deg (joint {int(final.argmax()) + 1}); largest during "
                    f"the run {m['max_error_deg']:.4g} deg (joint {m['max_error_joint']}, {m['max_error_t_s']:.2f} s); "
                    f"largest speed {speed.max():.3g} rad/s (joint {int(speed.argmax()) + 1})"
                )
            else:
                lines.append(
                    f"  {law:12s} position error final {m['final_position_error_mm']:.4g} mm, largest "
                    f"{m['max_position_error_mm']:.4g} mm; rotation error final {m['final_rotation_error_deg']:.3g} "
                    f"deg, largest {m['max_rotation_error_deg']:.3g} deg"
                )
            lines.append(f"  {'':12s} {_counts(m)}; step {m['compute_median_us']:.0f} us (median, through Python)")
        lines += [f"  wrote {p}" for p in self.files]
        return "\n".join(lines)


def _counts(m: dict) -> str:
    """The summary's line of what the controller, the joint limits and the plant did, in periods."""

    def joints(key):
        return f" (joint {', '.join(map(str, m[key]))})" if m[key] else ""

    of = f" of {m['periods']} periods"
    text = (
        f"controller clamped {m['clamped_periods']}{of}{joints('clamped_joints')}; "
        f"joint-limit warnings {m['joint_limit_periods']}{joints('outside_joints')}; "
        f"plant clipped {m['plant_clipped_periods']}"
    )
    return text + (f"; plan relaxed {m['relaxed_periods']}" if "relaxed_periods" in m else "")


def joint_errors(trace: Trace, scenario) -> np.ndarray:
    """``θd(t) − θ(t)`` [deg] at every sample of ``trace`` (rows) and joint (columns)."""
    return np.degrees(np.array([scenario.at(t) for t in trace.t]) - trace.q)


def _report_metrics(trace: Trace) -> dict:
    """What the controller's reports and the plant say of a run: clamps, joint-limit warnings, clipping, speed."""
    reports = trace.reports
    warned = [r for r in reports if r.outside or r.status & CODES["WARN_JOINT_LIMIT"]]
    out = {
        "periods": len(reports),
        "clamped_periods": int(trace.clamped),
        "clamped_joints": sorted({j + 1 for r in reports for j in r.saturated}),
        "joint_limit_periods": len(warned),
        "outside_joints": sorted({j + 1 for r in warned for j in r.outside}),
        "plant_clipped_periods": int(trace.saturated),
        "max_speed_rad_s": np.abs(trace.dq).max(axis=0).tolist(),
        "compute_median_us": float(np.median(trace.compute) * 1e6),
    }
    if LAWS[trace.law].kind == "constrained":
        out["relaxed_periods"] = sum(bool(r.relaxed) for r in reports)
        out["max_iterations"] = max((r.iterations for r in reports), default=0)
    return out


def _joint_metrics(trace: Trace, scenario) -> dict:
    err = np.abs(joint_errors(trace, scenario))
    k, j = np.unravel_index(int(err.argmax()), err.shape)
    return {
        "final_error_deg": joint_errors(trace, scenario)[-1].tolist(),
        "max_error_deg": float(err[k, j]),
        "max_error_joint": int(j) + 1,
        "max_error_t_s": float(trace.t[k]),
        **_report_metrics(trace),
    }


def _task_metrics(trace: Trace) -> dict:
    pos = np.linalg.norm(trace.T[:, :3, 3] - trace.T_d[:, :3, 3], axis=1) * 1e3
    rel = np.einsum("kji,kjl->kil", trace.T_d[:, :3, :3], trace.T[:, :3, :3])
    rot = np.degrees(np.arccos(np.clip((np.trace(rel, axis1=1, axis2=2) - 1) / 2, -1, 1)))
    return {
        "max_position_error_mm": float(pos.max()),
        "final_position_error_mm": float(pos[-1]),
        "max_rotation_error_deg": float(rot.max()),
        "final_rotation_error_deg": float(rot[-1]),
        **_report_metrics(trace),
    }


def _figure(result: Result, scenario, path: Path) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    laws = list(result.traces)
    fig, axes = plt.subplots(1, len(laws), figsize=(5 * len(laws), 3.2), squeeze=False, sharey=True)
    for ax, law in zip(axes[0], laws, strict=True):
        tr = result.traces[law]
        if not _task_law(tr.law):
            ax.plot(tr.t, joint_errors(tr, scenario), lw=1)
            ax.set_ylabel("θd − θ [deg]")
        else:
            ax.plot(tr.t, np.linalg.norm(tr.T[:, :3, 3] - tr.T_d[:, :3, 3], axis=1) * 1e3, lw=1)
            ax.set_ylabel("position error [mm]")
        ax.set_title(f"{law}, {result.plant}")
        ax.set_xlabel("t [s]")
        ax.grid(alpha=0.3)
    fig.suptitle(f"{result.robot}: scenario {result.scenario}")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path


def _library(cfg: ControllerConfig, generated: Path, log) -> GeneratedLibrary:
    """The configuration's C under ``generated``, compiled and loaded: never another configuration's.

    The folder is :func:`~mpci_codegen.runtime.metadata.folder_for`'s: ``generated/<cfg.name>``
    if it is missing or holds this configuration (by its digest); if it holds another, it is left
    as it is and this one's C is in ``generated/<cfg.name>-<8 hex digits of its digest>``. Where
    this configuration's C is missing it is generated, and the log line says where and why.
    """
    import shutil
    import tempfile

    from mpci_codegen.emit.generate import emit
    from mpci_codegen.runtime.metadata import folder_for

    folder, fresh, why = folder_for(generated, cfg)
    why = f"{why}: " if why else ""
    if fresh:
        if why:
            log(f"{why}using this configuration's C in {folder}")
        return GeneratedLibrary(folder)
    log(f"{why}generating the C of {cfg.name} into {folder}")
    if folder.name == cfg.name:
        emit(cfg, generated)
    else:
        with tempfile.TemporaryDirectory(dir=generated, prefix=".emit-") as tmp:
            emit(cfg, tmp)
            shutil.rmtree(folder, ignore_errors=True)  # a folder of this digest without its JSON
            Path(tmp, cfg.name).replace(folder)
    return GeneratedLibrary(folder)


def _scenario(cfg: ControllerConfig, robot: RobotModel, scenario: str, start, amplitude):
    """The scenario by name; ``start`` and ``amplitude`` [rad] move the ``joint`` one.

    Raises:
        ConfigError: an unknown scenario, one the robot cannot run, or a move given to a fixed one.
    """
    if scenario not in SCENARIOS:
        raise ConfigError("scenario", f"must be one of {', '.join(SCENARIOS)}; got {scenario!r}")
    if scenario != "joint" and (start is not None or amplitude is not None):
        raise ConfigError("scenario", f"--start and --amplitude move the joint scenario; scenario {scenario} is fixed")
    if scenario in ("J", "F") and robot.n != 6:
        raise ConfigError(
            "scenario", f"scenario {scenario} is the paper's UR5 motion: it needs a UR arm, not {robot.n} joints"
        )
    if scenario == "joint":
        return joint_move(
            robot, JOINT_MOVE[0] if amplitude is None else amplitude, start=joint_start(cfg, robot, start)
        )
    if scenario == "J":
        return scenario_j()
    from mpci_codegen.check.reference import Reference

    try:
        return scenario_f(Reference(robot, cfg).inverse_kinematics)
    except MpciError as exc:
        raise ConfigError("scenario", f"scenario F starts from the UR's closed-form inverse kinematics: {exc}") from exc


def _limits(cfg: ControllerConfig, robot: RobotModel, v_max, a_max) -> PlanLimits:
    """The constrained laws' limits: the configuration's, ``v_max`` [rad/s] and ``a_max`` [rad/s²] replacing theirs."""
    given = {k: v for k, v in (("v_max", v_max), ("a_max", a_max)) if v is not None}
    return plan_limits(cfg, robot).replace(**given)


def controller_for(law: str, lib: GeneratedLibrary, limits: PlanLimits | None):
    """The controller of ``law`` over the generated C (a constrained law under ``limits``)."""
    if LAWS[law].kind == "constrained":
        return ConstrainedController(lib, law, limits)
    return _CONTROLLERS[law](lib) if law in _CONTROLLERS else stateful_controller(lib, law)  # the C's own step


def _json_limits(limits: PlanLimits) -> dict:
    """The plan's limits by column, ``null`` for none."""
    return {c: [float(v) if np.isfinite(v) else None for v in getattr(limits, c)] for c in LIMIT_COLUMNS}


def simulate(
    cfg: ControllerConfig,
    scenario: str = "joint",
    plant: str | Path = "nominal",
    generated: str | Path = "generated",
    out: str | Path | None = "results/simulate",
    duration: float | None = None,
    log=None,
    *,
    laws=None,
    start=None,
    amplitude: float | None = None,
    v_max: float | None = None,
    a_max: float | None = None,
    loop: str | Path = "ideal",
) -> Result:
    """Run ``laws`` (registry names; default :data:`DEFAULT_LAWS`) on ``scenario`` and ``plant`` (module docstring).

    ``start`` (``"rest"``, ``"middle"`` or ``n`` values [rad]) and ``amplitude`` [rad] move the
    ``joint`` scenario; ``v_max`` [rad/s] and ``a_max`` [rad/s²] replace the constrained laws'
    speed and acceleration limits. ``loop`` is the robot's loop between the laws and the plant:
    a preset's name (``ideal``, ``fci``, ``rtde``, ``kortex``) or a TOML file with a ``[loop]`` table
    (:mod:`~.robot_loop`); a law whose run the loop aborts has ``aborted`` in its metrics.
    ``log(message)`` hears progress and the notes found before running (``None``: quiet).
    ``out=None`` writes nothing.

    Raises:
        ConfigError: an unknown scenario, plant, law or start, or a scenario the robot cannot run.
        InputError: a ``v_max`` or ``a_max`` that is not > 0.
        PlantDivergedError: the simulation diverged (the joint, the time and the cause).
    """
    log = log or (lambda message: None)
    t_all = time.perf_counter()
    pname, mismatch = mismatch_from(plant)
    lname, loop_ = _loop_for(cfg, loop)
    robot = robot_for(cfg)
    scen = _scenario(cfg, robot, scenario, start, amplitude)
    names = laws_for(cfg, scenario, laws)
    constrained = any(LAWS[law].kind == "constrained" for law in names)
    limits = _limits(cfg, robot, v_max, a_max) if constrained else None
    notes = [f"locked {j}: {why}" for j, why in robot.locked.items()]
    if not constrained and (v_max is not None or a_max is not None):
        notes.append("--v-max and --a-max limit only the constrained laws (joint_mpci_qp, task_nik_qp): none ran")
    horizon = scen.horizon if duration is None else duration
    plant_ = Plant(robot, mismatch)  # one model for every law: the closed loop resets its state
    if not loop_.ideal:
        plant_ = RobotLoop(plant_, loop_, cfg.controller.dt)
    for note in demands(cfg, robot, scen, horizon, plant_):
        log(f"note: {note}")
        notes.append(note)
    lib = _library(cfg, Path(generated), log)
    notes += plant_.notes
    traces, metrics = _run_all(cfg, lib, plant_, scen, names, limits, duration, log)
    result = Result(robot.name, scenario, pname, traces, metrics, notes, loop=lname)
    if out is not None:
        data = {
            "robot": robot.name,
            "config": lib.folder.name,
            "scenario": scenario,
            "start": np.asarray(scen.start, dtype=float).tolist(),
            "plant": pname,
            "mismatch": dataclasses.asdict(mismatch),
            "loop": {"name": lname, **dataclasses.asdict(loop_)},
            "notes": notes,
            "laws": metrics,
            **({"plan_limits": _json_limits(limits)} if limits is not None else {}),
        }
        stem = f"simulate_{lib.folder.name}_{scenario}_{pname}"  # named by the folder: one per configuration
        stem += "" if lname == "ideal" else f"_{lname}"
        result.files = [write_json(Path(out) / f"{stem}.json", data)]
        result.files += [_figure(result, scen, Path(out) / f"{stem}.png")] if traces else []
    result.wall_s = time.perf_counter() - t_all
    return result


def _loop_for(cfg: ControllerConfig, loop) -> tuple[str, Loop]:
    """The loop's name and :class:`~.robot_loop.Loop`, refused where it does not add what the laws leave out."""
    name, spec = loop_from(loop)
    if spec.robot_gravity != (cfg.output.gravity == "excluded"):  # one convention: the robot adds what the laws do not
        raise ConfigError(
            "loop.robot_gravity",
            f"the loop {name!r} adds the robot's own gravity compensation, and {cfg.name}'s laws' torque includes "
            "gravity: it would count twice; give a loop with robot_gravity = false"
            if spec.robot_gravity
            else f'{cfg.name}\'s laws exclude gravity ([output] gravity = "excluded") and the loop {name!r} does '
            "not add it: give a loop with robot_gravity = true (fci, rtde)",
        )
    return name, spec


def _run_all(cfg, lib, plant, scen, names, limits, duration, log) -> tuple[dict, dict]:
    """Every law in the closed loop on ``plant`` along ``scen``: ``(traces, metrics)`` by label."""
    dt = cfg.controller.dt
    steps = int(round((scen.horizon if duration is None else duration) / dt))
    marks = {int(steps * f) for f in (0.25, 0.5, 0.75)}
    traces, metrics = {}, {}
    for law in names:
        label = LABELS[law]

        def progress(t, _plant, label=label):
            if int(round(t / dt)) in marks:
                log(f"{label}: {t:.1f} s of {steps * dt:.1f} s")

        try:
            tr = run(controller_for(law, lib, limits), plant, scen, dt, cfg.controller.p, duration, events=progress)
        except CommunicationAbortError as exc:  # the robot stopped this law's run: say so, run the next
            metrics[label] = dict(aborted=str(exc), dropped_commands=plant.dropped, longest_drop=plant.longest_drop)
            continue
        traces[label] = tr
        metrics[label] = _task_metrics(tr) if _task_law(law) else _joint_metrics(tr, scen)
        if isinstance(plant, RobotLoop):
            metrics[label] |= {"dropped_commands": plant.dropped, "longest_drop": plant.longest_drop}
    return traces, metrics


def _law_names(values: list[str] | None) -> list[str] | None:
    """``--law`` values, each a name or a comma list, as one list (``None``: not given)."""
    if values is None:
        return None
    return [name.strip() for value in values for name in value.split(",") if name.strip()]


def _start(values: list[str] | None):
    """``--start`` values: ``None``, a name (``rest``, ``middle``), or numbers given apart or as a comma list."""
    if values is None:
        return None
    parts = [v.strip() for value in values for v in value.split(",") if v.strip()]
    return parts[0] if len(parts) == 1 and parts[0] in ("rest", "middle") else parts


def main(argv: list[str] | None = None, prog: str = "python -m mpci_codegen.sim.simulate") -> int:
    """The command line (also ``mpci-codegen simulate``); returns the exit status (2 for a user error)."""
    parser = argparse.ArgumentParser(prog=prog, description=__doc__.split("\n")[0])
    parser.add_argument(  # default: the shipped UR5 file, as codegen's and verify's --config
        "--config",
        default=Path(sys.modules["mpci_codegen"].__file__).parent / "configs" / "ur5.toml",
        help="TOML configuration (default: the shipped UR5 file)",
    )
    parser.add_argument("--scenario", default="joint", help=f"one of {', '.join(SCENARIOS)} (default joint)")
    parser.add_argument("--plant", default="nominal", help="nominal, mismatch, or a TOML file with a [mismatch] table")
    parser.add_argument(
        "--law",
        action="append",
        help=f"a law to run (repeatable, or a comma list): {', '.join(LABELS)} (default: MPC and MPC-I, or MPC-I_NIK)",
    )
    parser.add_argument("--start", nargs="+", help='joint scenario: n joint values [rad], "rest" or "middle" (default)')
    parser.add_argument(
        "--amplitude", type=float, help=f"joint scenario: the move on every joint [rad] (default {JOINT_MOVE[0]})"
    )
    parser.add_argument("--v-max", type=float, help="the constrained laws' speed limit on every joint [rad/s]")
    parser.add_argument("--a-max", type=float, help="the constrained laws' acceleration limit on every joint [rad/s²]")
    parser.add_argument(
        "--loop",
        default="ideal",
        help="the robot's loop: ideal (default), fci, rtde, kortex, or a TOML file with a [loop] table",
    )
    parser.add_argument("--duration", type=float, help="simulated time [s] (default: the scenario's)")
    parser.add_argument("--generated", default="generated", help="generated C root (default: generated)")
    parser.add_argument("--out", default="results/simulate", help="output folder (default: results/simulate)")
    args = parser.parse_args(argv)
    try:
        result = simulate(
            load_config(args.config),
            args.scenario,
            args.plant,
            args.generated,
            args.out,
            args.duration,
            log=lambda message: print(message, file=sys.stderr, flush=True),
            laws=_law_names(args.law),
            start=_start(args.start),
            amplitude=args.amplitude,
            v_max=args.v_max,
            a_max=args.a_max,
            loop=args.loop,
        )
    except MpciError as exc:
        print(f"mpci-codegen: error: {exc}", file=sys.stderr)
        return 2
    print(result.summary())
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
