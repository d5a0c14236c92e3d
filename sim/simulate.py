"""``mpci-codegen simulate``: a configuration's generated laws in MuJoCo, on a named scenario and plant.

``mpci-codegen simulate --config my_arm.toml --scenario joint --plant mismatch`` generates the
configuration's C if its folder is missing (``--generated``, default ``generated``), builds the
plant from the robot's own file (:class:`~.plant.Plant`), runs the laws of the scenario in
closed loop (:func:`~.closed_loop.run`, the generated C through its Python binding), and
writes the metrics (``simulate_<robot>_<scenario>_<plant>.json``) and a figure (``.png``) into
``--out`` (default ``results/simulate``), then prints a one-screen summary.

Scenarios (:data:`SCENARIOS`):

* ``joint``: a quintic move of ``+0.3`` rad on every joint over 4 s from the middle of the
  joints' ranges (0 for a joint without limits), 8 s simulated; MPC and MPC-I;
* ``J``: the paper's Scenario J (the UR family: 6 joints); MPC and MPC-I;
* ``F``: the paper's Scenario F, through MPC-I_NIK (the UR family, with its closed-form
  inverse kinematics for the start).

Plants: ``nominal`` (:data:`~.plant.NOMINAL`), ``mismatch`` (:data:`~.plant.MISMATCH`), or a
TOML file whose ``[mismatch]`` table gives :class:`~.plant.Mismatch`'s fields.

The same from Python::

    from mpci_codegen.config import load_config
    from mpci_codegen.sim.simulate import simulate

    result = simulate(load_config("my_arm.toml"), scenario="joint", plant="mismatch")
    print(result.summary())          # the table the command prints
    result.metrics["MPC-I"]["final_error_deg"]  # per joint [deg]

Units: s, rad, deg in the metrics where named so, mm for positions.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
import time
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from mpci_codegen.config import ControllerConfig, load_config
from mpci_codegen.control.posture import range_middle
from mpci_codegen.errors import ConfigError, MpciError
from mpci_codegen.model.robot import RobotModel, robot_for
from mpci_codegen.reports import write_json
from mpci_codegen.runtime.controllers import JointMPC, JointMPCI, TaskNIK
from mpci_codegen.runtime.library import GeneratedLibrary

from .closed_loop import Trace, run
from .plant import MISMATCH, NOMINAL, Mismatch, Plant
from .scenarios import JointScenario, scenario_f, scenario_j

__all__ = ["SCENARIOS", "PLANTS", "Result", "joint_move", "joint_errors", "mismatch_from", "simulate", "main"]

SCENARIOS = ("joint", "J", "F")
PLANTS = {"nominal": NOMINAL, "mismatch": MISMATCH}
#: The ``joint`` scenario: amplitude [rad], motion [s], simulated [s].
JOINT_MOVE = (0.3, 4.0, 8.0)


def joint_move(
    robot: RobotModel, amplitude: float = JOINT_MOVE[0], duration: float = JOINT_MOVE[1], horizon: float = JOINT_MOVE[2]
) -> JointScenario:
    """A quintic move of ``amplitude`` [rad] on every joint over ``duration`` [s], from the middle of the ranges.

    Raises:
        ConfigError: the move would leave a joint's range.
    """
    start = range_middle(robot)
    end = start + amplitude
    over = [robot.joint_names[j] for j in range(robot.n) if end[j] > robot.upper[j]]
    if over:
        raise ConfigError(
            "", f"a move of {amplitude} rad from the middle of the range leaves the range of {', '.join(over)}"
        )
    return JointScenario("joint", start, end, duration, horizon)


def mismatch_from(plant: str | Path) -> tuple[str, Mismatch]:
    """The plant's name and :class:`~.plant.Mismatch` from ``nominal``, ``mismatch`` or a TOML file."""
    if str(plant) in PLANTS:
        return str(plant), PLANTS[str(plant)]
    path = Path(plant)
    if not path.is_file():
        raise ConfigError(
            "plant", f'must be "nominal", "mismatch" or a TOML file with a [mismatch] table; got {plant!r}'
        )
    try:
        table = tomllib.loads(path.read_text(encoding="utf-8")).get("mismatch")
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError("plant", f"{path} is not valid TOML: {exc}") from exc
    known = [f.name for f in dataclasses.fields(Mismatch)]
    if not isinstance(table, dict) or any(k not in known for k in table):
        raise ConfigError("mismatch", f"{path} needs a [mismatch] table with keys among {', '.join(known)}")
    values = {k: tuple(v) if isinstance(v, list) else v for k, v in table.items()}
    return path.stem, Mismatch(**values)


@dataclass
class Result:
    """One ``simulate`` run: what ran, its traces and metrics, where the files went."""

    robot: str
    scenario: str
    plant: str
    traces: dict[str, Trace]
    metrics: dict
    notes: list[str] = field(default_factory=list)
    files: list[Path] = field(default_factory=list)
    wall_s: float = 0.0

    def summary(self) -> str:
        """The one-screen summary the command prints."""
        lines = [f"{self.robot}, scenario {self.scenario}, plant {self.plant} ({self.wall_s:.1f} s)"]
        lines += [f"  note: {n}" for n in self.notes]
        for law, m in self.metrics.items():
            if "final_error_deg" in m:
                final = np.abs(m["final_error_deg"])
                lines.append(
                    f"  {law:10s} final error: largest {final.max():.4g} deg (joint {int(final.argmax()) + 1}); "
                    f"largest during the run {m['max_error_deg']:.4g} deg; saturated periods {m['saturated']}; "
                    f"step {m['compute_median_us']:.0f} us (median, through Python)"
                )
            else:
                lines.append(
                    f"  {law:10s} position error: largest {m['max_position_error_mm']:.4g} mm, final "
                    f"{m['final_position_error_mm']:.4g} mm; rotation final {m['final_rotation_error_deg']:.3g} deg; "
                    f"saturated periods {m['saturated']}"
                )
        lines += [f"  wrote {p}" for p in self.files]
        return "\n".join(lines)


def joint_errors(trace: Trace, scenario) -> np.ndarray:
    """``θd(t) − θ(t)`` [deg] at every sample of ``trace`` (rows) and joint (columns)."""
    return np.degrees(np.array([scenario.at(t) for t in trace.t]) - trace.q)


def _joint_metrics(trace: Trace, scenario) -> dict:
    err = joint_errors(trace, scenario)
    return {
        "final_error_deg": err[-1].tolist(),
        "max_error_deg": float(np.abs(err).max()),
        "saturated": int(trace.saturated),
        "compute_median_us": float(np.median(trace.compute) * 1e6),
    }


def _task_metrics(trace: Trace) -> dict:
    pos = np.linalg.norm(trace.T[:, :3, 3] - trace.T_d[:, :3, 3], axis=1) * 1e3
    rel = np.einsum("kji,kjl->kil", trace.T_d[:, :3, :3], trace.T[:, :3, :3])
    rot = np.degrees(np.arccos(np.clip((np.trace(rel, axis1=1, axis2=2) - 1) / 2, -1, 1)))
    return {
        "max_position_error_mm": float(pos.max()),
        "final_position_error_mm": float(pos[-1]),
        "final_rotation_error_deg": float(rot[-1]),
        "saturated": int(trace.saturated),
        "compute_median_us": float(np.median(trace.compute) * 1e6),
    }


def _figure(result: Result, scenario, path: Path) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    laws = list(result.traces)
    fig, axes = plt.subplots(1, len(laws), figsize=(5 * len(laws), 3.2), squeeze=False, sharey=True)
    for ax, law in zip(axes[0], laws, strict=True):
        tr = result.traces[law]
        if tr.law.startswith("joint"):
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
    folder = generated / cfg.name
    if not any(folder.glob("*.json")):
        from mpci_codegen.emit.generate import emit

        log(f"generating the C of {cfg.name} into {folder}")
        emit(cfg, generated)
    return GeneratedLibrary(folder)


def simulate(
    cfg: ControllerConfig,
    scenario: str = "joint",
    plant: str | Path = "nominal",
    generated: str | Path = "generated",
    out: str | Path | None = "results/simulate",
    duration: float | None = None,
    log=None,
) -> Result:
    """Run ``scenario`` on ``plant`` with the configuration's generated laws (see the module docstring).

    ``log(message)`` receives progress (``None``: quiet). ``out=None`` writes nothing.

    Raises:
        ConfigError: an unknown scenario or plant, or a scenario the robot cannot run.
        PlantDivergedError: the simulation diverged (the joint, the time and the cause).
    """
    log = log or (lambda message: None)
    t_all = time.perf_counter()
    if scenario not in SCENARIOS:
        raise ConfigError("scenario", f"must be one of {', '.join(SCENARIOS)}; got {scenario!r}")
    pname, mismatch = mismatch_from(plant)
    robot = robot_for(cfg)
    notes = [f"locked {j}: {why}" for j, why in robot.locked.items()]
    lib = _library(cfg, Path(generated), log)
    if scenario in ("J", "F") and robot.n != 6:
        raise ConfigError(
            "scenario", f"scenario {scenario} is the paper's UR5 motion: it needs a UR arm, not {robot.n} joints"
        )
    if scenario == "joint":
        scen = joint_move(robot)
        laws = {"MPC": JointMPC, "MPC-I": JointMPCI}
    elif scenario == "J":
        scen = scenario_j()
        laws = {"MPC": JointMPC, "MPC-I": JointMPCI}
    else:
        from mpci_codegen.check.reference import Reference

        try:
            scen = scenario_f(Reference(robot, cfg).inverse_kinematics)
        except MpciError as exc:
            raise ConfigError(
                "scenario", f"scenario F starts from the UR's closed-form inverse kinematics: {exc}"
            ) from exc
        laws = {"MPC-I_NIK": TaskNIK}
    traces, metrics = {}, {}
    plant_ = Plant(robot, mismatch)  # one model for every law: the closed loop resets its state
    notes += plant_.notes
    steps = int(round((scen.horizon if duration is None else duration) / cfg.controller.dt))
    marks = {int(steps * f) for f in (0.25, 0.5, 0.75)}
    for law, cls in laws.items():

        def progress(t, _plant, law=law, marks=marks, steps=steps):
            k = int(round(t / cfg.controller.dt))
            if k in marks:
                log(f"{law}: {t:.1f} s of {steps * cfg.controller.dt:.1f} s")

        traces[law] = run(cls(lib), plant_, scen, cfg.controller.dt, cfg.controller.p, duration, events=progress)
        tr = traces[law]
        metrics[law] = _joint_metrics(tr, scen) if tr.law.startswith("joint") else _task_metrics(tr)
    result = Result(robot.name, scenario, pname, traces, metrics, notes)
    if out is not None:
        out = Path(out)
        stem = f"simulate_{cfg.name}_{scenario}_{pname}"
        data = {
            "robot": robot.name,
            "config": cfg.name,
            "scenario": scenario,
            "plant": pname,
            "mismatch": dataclasses.asdict(mismatch),
            "notes": notes,
            "laws": metrics,
        }
        out.mkdir(parents=True, exist_ok=True)
        write_json(out / f"{stem}.json", data)
        result.files = [out / f"{stem}.json", _figure(result, scen, out / f"{stem}.png")]
    result.wall_s = time.perf_counter() - t_all
    return result


def main(argv: list[str] | None = None, prog: str = "python -m mpci_codegen.sim.simulate") -> int:
    """The command line (also ``mpci-codegen simulate``); returns the exit status (2 for a user error)."""
    parser = argparse.ArgumentParser(prog=prog, description=__doc__.split("\n")[0])
    parser.add_argument("--config", required=True, help="TOML configuration")
    parser.add_argument("--scenario", default="joint", help=f"one of {', '.join(SCENARIOS)} (default joint)")
    parser.add_argument("--plant", default="nominal", help="nominal, mismatch, or a TOML file with a [mismatch] table")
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
        )
    except MpciError as exc:
        print(f"mpci-codegen: error: {exc}", file=sys.stderr)
        return 2
    print(result.summary())
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
