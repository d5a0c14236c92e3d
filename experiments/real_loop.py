"""The laws in the loop a real arm closes, beside the controllers users would pick instead: one command.

``python -m mpci_codegen.experiments.real_loop --out results`` (``make real-loop``) runs, for the
FR3 at 1 kHz, the UR5 at 500 Hz and the Gen3 at 1 kHz (their shipped configurations), on the
nominal and the mismatch plant, along two moves, in four loops (:data:`LOOPS`: ideal, 1 and 2
periods of delay, the robot's full preset), every law of :data:`LAWS` over its generated C:

* MPC, MPC-I, computed-torque PD and PID, joint impedance: the configuration with no delay
  compensated (the gains of the shipped file);
* MPC-I compensated: the same gains with ``[controller] delay`` equal to the loop's;
* constrained MPC-I with the FR3's documented limits (speed, acceleration, jerk, torque, torque
  rate; on every arm, so that the counts compare), compensating the loop's delay as MPC-I comp. does,
  and the same uncompensated.

The moves: ``joint``, the arms table's +0.3 rad on every joint over 4 s (6 s simulated), and
``fast``, 1.0 rad on every joint over 0.8 s (2.5 s simulated), whose quintic peaks at 2.34 rad/s
and 9.0 rad/s², 90 % of the FR3's speed and acceleration limits on joints 1–4.

Figures per run (:func:`metrics`): RMS joint error during the motion and final error (the
largest joint's mean |e| over the last 0.5 s) [deg]; the largest rate of the commanded torque
[N·m/s]; the control steps that violate each of the FR3's documented limits (:data:`FR3_LIMITS`)
on the motion of the plant and the commanded torque, and for the constrained law on the motion it
commands too (:func:`commanded`); an abort (20 commands lost in a row);
divergence (of the plant, or the law's own error status: a state beyond the numbers). It
writes ``results/real_loop.json``; ``docs/real-loop.md`` renders it (:func:`table`,
:func:`targets_table`).

Units: rad, s, N·m; errors in degrees.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
import tempfile
import time
from concurrent.futures import ProcessPoolExecutor
from importlib import resources
from pathlib import Path

import numpy as np
from mpci_codegen.sim.closed_loop import run
from mpci_codegen.sim.plant import MISMATCH, NOMINAL, Plant
from mpci_codegen.sim.robot_loop import PRESETS, Loop, RobotLoop
from mpci_codegen.sim.scenarios import JointScenario
from mpci_codegen.sim.simulate import controller_for, joint_errors

from mpci_codegen.check.plan_reference import ConstrainedReference
from mpci_codegen.check.reference import Reference
from mpci_codegen.config import load_config
from mpci_codegen.control.posture import range_middle
from mpci_codegen.emit.generate import emit
from mpci_codegen.errors import CommunicationAbortError, InputError, PlantDivergedError
from mpci_codegen.limits import plan_limits
from mpci_codegen.model.robot import robot_for
from mpci_codegen.reports import write_json
from mpci_codegen.runtime.library import GeneratedLibrary

__all__ = [
    "ROBOTS",
    "LAWS",
    "LOOPS",
    "MOVES",
    "FR3_LIMITS",
    "loop_for",
    "tracking",
    "metrics",
    "run_case",
    "run_all",
    "table",
    "main",
]

CONFIGS = resources.files("mpci_codegen") / "configs"
#: The arms: (shipped configuration, the robot's loop preset).
ROBOTS = {
    "fr3": ("fr3.toml", "fci"),
    "ur5_500hz": ("ur5_500hz.toml", "rtde"),
    "gen3_1khz": ("gen3_1khz.toml", "kortex"),
}
#: The laws by label: (registry law, compensated).
LAWS = {
    "MPC": ("joint_mpc", False),
    "MPC-I": ("joint_mpci", False),
    "MPC-I comp.": ("joint_mpci", True),
    "MPC-I QP": ("joint_mpci_qp", True),
    "MPC-I QP uncomp.": ("joint_mpci_qp", False),
    "CT-PD": ("ct_pd", False),
    "CT-PID": ("ct_pid", False),
    "impedance": ("joint_impedance", False),
}
LOOPS = ("ideal", "delay 1", "delay 2", "preset")
#: The moves: (amplitude on every joint [rad], duration [s], simulated [s]).
MOVES = {"joint": (0.3, 4.0, 6.0), "fast": (1.0, 0.8, 2.5)}
#: Franka's documented limits (FR3 datasheet, libfranka's rate limits), per joint where they differ.
FR3_LIMITS = {
    "velocity": np.array([2.62, 2.62, 2.62, 2.62, 5.26, 4.18, 5.26]),  # [rad/s]
    "acceleration": np.full(7, 10.0),  # [rad/s²]
    "jerk": np.full(7, 5000.0),  # [rad/s³]
    "torque": np.array([87.0, 87.0, 87.0, 87.0, 12.0, 12.0, 12.0]),  # [N·m]
    "torque rate": np.full(7, 1000.0),  # [N·m/s]
}
FINAL = 0.5  # [s]


def _limits_for(n: int) -> dict:
    """The FR3's limits on ``n`` joints (the last values repeated or cut), so every arm is counted alike."""
    return {k: np.resize(v, n) if n != 7 else v for k, v in FR3_LIMITS.items()}


def _config(robot_key: str, delay: int, constrained: bool):
    file, _ = ROBOTS[robot_key]
    with resources.as_file(CONFIGS / file) as path:
        cfg = load_config(path)
    laws = [law for law in cfg.output.laws]
    if constrained:
        lim = _limits_for(robot_for(cfg).n)
        laws += ["ident_terms", "joint_mpci_qp"]
        return cfg.replace(
            controller={"delay": delay},
            limits={
                "v_max": tuple(lim["velocity"]),
                "a_max": tuple(lim["acceleration"]),
                "j_max": tuple(lim["jerk"]),
                "tau_rate_max": tuple(lim["torque rate"]),
            },
            safety={"torque_limit": tuple(lim["torque"])},
            output={"laws": laws, "prefix": f"{cfg.output.prefix}_qp_d{delay}"},
        )
    return cfg.replace(controller={"delay": delay}, output={"prefix": f"{cfg.output.prefix}_d{delay}"})


def loop_for(preset: str, name: str, robot_gravity: bool) -> Loop:
    """The loop ``name`` (of :data:`LOOPS`, or ``delay d``): ``preset`` itself, or the ideal loop with ``d`` periods."""
    if name == "preset":
        return PRESETS[preset]
    delay = 0 if name == "ideal" else int(name.split()[1])
    return dataclasses.replace(PRESETS["ideal"], delay=delay, robot_gravity=robot_gravity)


def tracking(tr, scen: JointScenario) -> tuple[np.ndarray, dict]:
    """``|θd − θ|`` [deg] per sample and joint, and its RMS during the motion and final error (module docstring)."""
    t = np.asarray(tr.t)
    err = np.abs(joint_errors(tr, scen))
    return err, {
        "rms_deg": float(np.sqrt(np.mean(err[t <= scen.duration] ** 2))),
        "final_deg": float(np.max(np.mean(err[t >= t[-1] - FINAL], axis=0))),
    }


def metrics(tr, scen: JointScenario, n: int, dt: float, gravity=None) -> dict:
    """The figures of one run (module docstring); ``gravity(q, dq)``: what the robot adds to the command."""
    q, dq, tau = np.asarray(tr.q), np.asarray(tr.dq), np.asarray(tr.tau)
    lim = _limits_for(n)
    acc = np.diff(dq, axis=0) / dt
    jerk = np.diff(acc, axis=0) / dt
    motor = tau + (np.array([gravity(a, b) for a, b in zip(q[:-1], dq[:-1], strict=True)]) if gravity else 0.0)
    rate = np.abs(np.diff(np.vstack([np.zeros(n), tau]), axis=0)) / dt  # from zero: the first command's jump

    def count(values, bound):
        return int(np.sum(np.any(np.abs(values) > bound * (1 + 1e-9), axis=1)))

    return {
        **tracking(tr, scen)[1],
        "max_torque_rate": float(rate.max()),
        "violations": {
            "velocity": count(dq, lim["velocity"]),
            "acceleration": count(acc, lim["acceleration"]),
            "jerk": count(jerk, lim["jerk"]),
            "torque": count(motor, lim["torque"]),
            "torque rate": count(rate, lim["torque rate"]),
        },
    }


def commanded(tr, kappa: float, delay: int, dt: float) -> dict:
    """Steps beyond each of the FR3's limits on the motion a constrained law commands: its plan's first step.

    Acceleration: the plan's ``w_1`` (``StepReport.plan_acceleration``); jerk: its change per period,
    from the zero of the law's start; velocity: the plan's first predicted speed ``θ̇_a + Δt w_1``,
    ``θ̇_a`` the speed the law predicts when the torque acts (the measured one the law was given,
    moved by each command in flight less ``κz``: ``docs/design/delay.md``); torque and torque rate are
    the command's (:func:`metrics`). ``tr.records``: the speed each step was given [rad/s].
    """
    w1 = np.array([r.plan_acceleration for r in tr.reports])
    z_after = np.asarray(tr.z)
    z_before = np.vstack([np.zeros_like(z_after[:1]), z_after[:-1]])
    sent = np.vstack([np.zeros((delay, w1.shape[1])), w1 + kappa * z_after])  # the commands, oldest first
    in_flight = sum(sent[j : j + len(w1)] for j in range(delay)) if delay else 0.0
    dq_acting = np.asarray(tr.records) + dt * (in_flight - delay * kappa * z_before)
    lim = _limits_for(w1.shape[1])
    jerk = np.diff(np.vstack([np.zeros_like(w1[:1]), w1]), axis=0) / dt
    over = {"velocity": dq_acting + dt * w1, "acceleration": w1, "jerk": jerk}
    return {k: int(np.sum(np.any(np.abs(v) > lim[k] * (1 + 1e-9), axis=1))) for k, v in over.items()}


def run_case(args: tuple) -> dict:
    """One closed loop ``(robot, plant, move, loop, label, (key, folder))``: its figures, or its abort or divergence."""
    robot_key, plant, move, loop_name, label, (key, folder) = args
    law, _ = LAWS[label]
    lib = GeneratedLibrary(folder)
    cfg = _config(robot_key, key[1], key[0] == "qp")
    robot = robot_for(cfg)
    excluded = cfg.output.gravity == "excluded"
    loop = loop_for(ROBOTS[robot_key][1], loop_name, excluded)
    amplitude, duration, horizon = MOVES[move]
    begin = range_middle(robot)
    scen = JointScenario(move, begin, begin + amplitude, duration, horizon)
    base = Plant(robot, MISMATCH if plant == "mismatch" else NOMINAL)
    model = RobotLoop(base, loop, cfg.controller.dt) if not loop.ideal else base
    qp = law == "joint_mpci_qp"
    limits = plan_limits(cfg, robot) if qp else None
    given = (lambda k, t, plant, inputs, report: np.array(inputs["dq"], float)) if qp else None
    out = {"robot": robot_key, "plant": plant, "move": move, "loop": loop_name, "law": label}
    t0 = time.perf_counter()
    try:
        ctrl = controller_for(law, lib, limits)
        tr = run(ctrl, model, scen, cfg.controller.dt, cfg.controller.p, horizon, record=given)
    except CommunicationAbortError as exc:
        return {**out, "abort": str(exc), "diverged": None, "wall_s": time.perf_counter() - t0}
    except (PlantDivergedError, InputError) as exc:  # the plant's divergence, or the law's own error status
        return {**out, "abort": None, "diverged": str(exc)[:160], "wall_s": time.perf_counter() - t0}
    gravity = lib.gravity if excluded else None
    figures = metrics(tr, scen, robot.n, cfg.controller.dt, gravity)
    if qp:
        kappa = ConstrainedReference(Reference(robot, cfg)).kappa
        plan = commanded(tr, kappa, cfg.controller.delay, cfg.controller.dt)
        v = figures["violations"]
        figures["commanded"] = {**plan, "torque": v["torque"], "torque rate": v["torque rate"]}
    big = figures["final_deg"] > 90 or not np.isfinite(figures["rms_deg"])
    return {**out, **figures, "abort": None, "diverged": "error above 90 deg" if big else None,
            "wall_s": time.perf_counter() - t0}  # fmt: skip


def _folders(root: Path, robots) -> dict:
    """Emit every configuration the runs need into ``root``: ``{(robot, (kind, delay)): folder}``.

    ``kind``: ``"laws"``, the shipped configuration's laws, or ``"qp"``, the constrained law under
    the FR3's limits; ``delay``: the periods compensated (0, 1, 2).
    """
    out = {}
    for robot_key in robots:
        for key in ((kind, d) for kind in ("laws", "qp") for d in (0, 1, 2)):
            cfg = _config(robot_key, key[1], key[0] == "qp")
            out[(robot_key, key)] = str(emit(cfg, root / f"{key[0]}{key[1]}").folder)
    return out


def _folder_for(folders: dict, robot_key: str, loop_name: str, label: str) -> tuple:
    law, compensated = LAWS[label]
    delay = loop_for(ROBOTS[robot_key][1], loop_name, False).delay if compensated else 0
    key = ("qp" if law == "joint_mpci_qp" else "laws", delay)
    return key, folders[(robot_key, key)]


def run_all(out: Path, robots=tuple(ROBOTS), workers: int = 2, log=print) -> Path:
    """Every run (module docstring), on ``workers`` processes; writes ``out/real_loop.json``."""
    with tempfile.TemporaryDirectory() as tmp:
        folders = _folders(Path(tmp), robots)
        cases = [
            (r, plant, move, loop, label, _folder_for(folders, r, loop, label))
            for r in robots
            for plant in ("nominal", "mismatch")
            for move in MOVES
            for loop in LOOPS
            for label in LAWS
        ]
        results = []
        with ProcessPoolExecutor(max_workers=workers) as pool:
            for res in pool.map(run_case, cases):
                results.append(res)
                log(f"{res['robot']} {res['plant']} {res['move']} {res['loop']} {res['law']}: "
                    f"{res.get('rms_deg', '-')} / {res.get('final_deg', '-')}")  # fmt: skip
    data = {"moves": {k: list(v) for k, v in MOVES.items()}, "limits": {k: v.tolist() for k, v in FR3_LIMITS.items()}}
    return write_json(Path(out) / "real_loop.json", {**data, "runs": results})


def _cell(r: dict) -> str:
    if r.get("abort"):
        return "abort"
    if r.get("diverged"):
        return "diverged"
    v = r["violations"]
    bad = ", ".join(f"{k} {n}" for k, n in v.items() if n)
    return f"{r['rms_deg']:.3g} / {r['final_deg']:.2g} / {r['max_torque_rate']:.3g}" + (f" ({bad})" if bad else "")


def table(data: dict, move: str = "joint") -> str:
    """RMS / final error [deg] / largest torque rate [N·m/s] (violations) per law and loop, for one move."""
    runs = [r for r in data["runs"] if r["move"] == move]
    head = "| arm | plant | law | " + " | ".join(LOOPS) + " |"
    lines = [head, "|---|---|---|" + "---|" * len(LOOPS)]
    rows: dict = {}
    for r in runs:
        rows.setdefault((r["robot"], r["plant"], r["law"]), {})[r["loop"]] = r
    for (robot_key, plant, label), by in rows.items():
        cells = [_cell(by[loop]) if loop in by else "—" for loop in LOOPS]
        lines.append(f"| {robot_key} | {plant} | {label} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def fast_table(data: dict) -> str:
    """:func:`table` of the fast move."""
    return table(data, "fast")


def _ratio(a: float, b: float) -> float:
    """``a / b``, infinite where ``b`` is 0 (an error of exactly zero)."""
    return a / b if b > 0 else (np.inf if a > 0 else 1.0)


def _ok(r: dict | None) -> bool:
    return r is not None and not r.get("abort") and not r.get("diverged")


def _worst(pairs: dict, low: bool = True) -> tuple[float, str]:
    """The smallest (or largest) value of ``{loop: value}`` and its loop."""
    lp = (min if low else max)(pairs, key=pairs.get)
    return pairs[lp], lp


def _ratios(by: dict, loops, label: str, m: dict, key: str = "final_deg", inverse: bool = False) -> dict:
    """``{loop: label's figure / MPC-I comp.'s}`` on the mismatch plant (``inverse``: the other way); lost: inf."""
    out = {}
    for lp in loops:
        b = by.get(("mismatch", lp, label))
        if not _ok(b):
            out[lp] = 0.0 if inverse else np.inf
        else:
            out[lp] = _ratio(m[lp][key], b[key]) if inverse else _ratio(b[key], m[lp][key])
    return out


def _targets(by: dict, loops) -> list[tuple[str, str, bool]]:
    """The issue's targets for one arm and move: ``(target, measured, met)``; ``by[(plant, loop, law)]`` a run."""
    comp = [by.get((p, lp, "MPC-I comp.")) for p in ("nominal", "mismatch") for lp in loops]
    stable = all(_ok(r) for r in comp)
    out = [("MPC-I comp. stable in every loop, both plants", "yes" if stable else "no", stable)]
    m = {lp: by.get(("mismatch", lp, "MPC-I comp.")) for lp in loops}
    if not all(_ok(r) for r in m.values()):
        return out
    for lp, bound in (("delay 1", 0.01), ("delay 2", 0.01), ("preset", 0.02)):
        out.append((f"final error ≤ {bound}° ({lp})", f"{m[lp]['final_deg']:.2g}°", m[lp]["final_deg"] <= bound))
    value, lp = _worst(_ratios(by, loops, "MPC", m))
    out.append(("≥ 10× below MPC's final error, every loop", f"{value:.3g}× ({lp})", value >= 10))
    value, lp = _worst({x: _ratio(m[x]["rms_deg"], m["ideal"]["rms_deg"]) for x in loops}, low=False)
    out.append(("RMS ≤ 1.5× its ideal loop's", f"{value:.3g}× ({lp})", value <= 1.5))
    qp = [by.get((p, lp, "MPC-I QP")) for p in ("nominal", "mismatch") for lp in loops]
    bad = sum(sum(r["commanded"].values()) for r in qp if _ok(r))
    seen = sum(sum(r["violations"].values()) for r in qp if _ok(r))
    lost = sum(not _ok(r) for r in qp)
    out.append(
        (
            "MPC-I QP: no violation on the commanded motion, no abort or divergence",
            f"{bad} steps ({seen} on the measured motion), {lost} runs lost",
            not bad and not lost,
        )
    )
    for label, factor in (("CT-PD", 10.0), ("CT-PID", 1.0), ("impedance", 1.0)):
        value, lp = _worst(_ratios(by, loops, label, m))
        what = f"final error ≥ {factor:g}× below {label}'s" if factor > 1 else f"final error below {label}'s"
        out.append((what + ", every loop", f"{value:.3g}× ({lp})", value >= factor and value > 1.0))
    value, lp = _worst(_ratios(by, loops, "CT-PID", m, "rms_deg", inverse=True), low=False)
    out.append(("RMS no worse than CT-PID's, every loop", f"{value:.3g}× CT-PID's ({lp})", value <= 1.0))
    return out


def targets_table(data: dict) -> str:
    """Each target of the issue per arm and move, with the figure measured and whether it is met."""
    lines = ["| arm | move | target | measured | met |", "|---|---|---|---:|---|"]
    groups: dict = {}
    for r in data["runs"]:
        groups.setdefault((r["robot"], r["move"]), {})[(r["plant"], r["loop"], r["law"])] = r
    for (robot_key, move), by in groups.items():
        for target, measured, met in _targets(by, LOOPS):
            lines.append(f"| {robot_key} | {move} | {target} | {measured} | {'yes' if met else '**no**'} |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    """Run every case (module docstring); 0 on success."""
    parser = argparse.ArgumentParser(prog="python -m mpci_codegen.experiments.real_loop", description=__doc__)
    parser.add_argument("--out", default="results", help="output folder (default: results)")
    parser.add_argument("--robot", action="append", choices=list(ROBOTS), help="only these arms (repeatable)")
    parser.add_argument("--workers", type=int, default=2, help="processes (default 2)")
    args = parser.parse_args(argv)
    path = run_all(Path(args.out), tuple(args.robot) if args.robot else tuple(ROBOTS), args.workers)
    print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
