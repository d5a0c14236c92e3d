"""The closed-loop experiments of constrained MPC-I: the constrained law beside today's clamp.

``python -m mpci_codegen.experiments.constrained_runs --out results`` runs four scenarios on the
nominal and the mismatch plant (:data:`~.plant.NOMINAL`, :data:`~.plant.MISMATCH`), each with
two controllers side by side:

* ``clamp``: today's unconstrained law (:class:`~mpci_codegen.runtime.JointMPCI` or
  :class:`~mpci_codegen.runtime.TaskNIK` over the generated C), its torque clamped to the URDF
  effort limits by the safety rules; the other limits are not honoured by it, only counted;
* ``constrained``: the generated constrained law, ``<prefix>_joint_mpci_qp`` or
  ``<prefix>_task_nik_qp`` through its stateful C API
  (:class:`~mpci_codegen.runtime.constrained.ConstrainedController`), from
  :func:`constrained_controller`; its NumPy reference
  (:class:`~mpci_codegen.check.plan_reference.ConstrainedMPCI`, solved by DAQP) is the other
  backend there, and moves the arm the same (``tests/sim/test_constrained_c.py``).

The scenarios (:func:`scenarios`), all 10 s simulated:

* *fast J*: Scenario J's motion in 1.5 s, ``v_max`` = 1.0 rad/s, ``a_max`` = 8 rad/s²;
* *step*: the reference jumps 0.3 rad on every joint at 0.5 s (the same limits);
* *joint stop*: wrist 1 sent in 1.5 s to 0.2 rad beyond a ``q_max`` set 0.3 rad above its
  start (the same limits besides);
* *fast F*: Scenario F's letter in 5 s instead of 20, then 5 s of hold at its last pose,
  ``v_max`` = 0.8 rad/s, ``a_max`` as configured (none); through MPC-I_NIK's joint preview
  (Algorithm 2) then the same constrained plan.

Positions and torques are limited as the URDF says (:func:`~mpci_codegen.limits.plan_limits`).

What is measured (:func:`metrics`), per run:

* velocity: ``|q̇_j|/v_max − 1``, its largest value over every physics step (1 ms): the torque is
  held over a control period one physics step at a time so that no peak between two control
  steps is missed;
* acceleration: the *measured* one, ``(q̇(k+1) − q̇(k))/Δt`` of the plant at the control rate,
  against ``a_max``; beside it the *plan's* first acceleration ``w_1`` (what the limit rows
  bound; the applied ``w_1 + κz⁺`` adds the integral's compensation), for the constrained law;
* torque: ``|τ|/τ_max − 1`` of the controller's output; the steps with a torque at its limit;
* position: the largest excursion beyond ``[q_min, q_max]`` over every physics step, in degrees
  and in percent of the range ``q_max − q_min`` (negative: the smallest margin);
* the steps that exceeded each limit by more than 1 % (the acceptance threshold), the steps
  with a limit active in the plan (by kind), the relaxed steps, the solver's iterations;
* the final error 10 s after the start, against the reachable target (the reference clipped to
  the position limits), in degrees per joint; for fast F the task-space position error [mm] and
  rotation error [deg], largest and final, and the largest ``E_a``, ``E_p`` of (79)-(80).

``results/constrained_experiments.json`` holds the figures and the acceptance checks of the
issue; ``results/constrained_<scenario>.png`` the figures; :func:`table` renders the docs table.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
import time
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from mpci_codegen.sim import closed_loop
from mpci_codegen.sim.plant import MISMATCH, NOMINAL, Plant
from mpci_codegen.sim.scenarios import JointScenario, scenario_f, scenario_j

from mpci_codegen.check.plan_reference import ConstrainedMPCI, ConstrainedReference
from mpci_codegen.check.reference import Reference
from mpci_codegen.config import ControllerConfig, default_config
from mpci_codegen.errors import JointLimitWarning
from mpci_codegen.laws import LAWS
from mpci_codegen.limit_kinds import COLUMNS as LIMIT_COLUMNS
from mpci_codegen.limit_kinds import LIMIT_KINDS
from mpci_codegen.limit_kinds import kind as limit_kind
from mpci_codegen.limits import PlanLimits, plan_limits
from mpci_codegen.model.robot import robot_for
from mpci_codegen.reports import markdown_table, write_json
from mpci_codegen.runtime.constrained import ConstrainedController
from mpci_codegen.runtime.controllers import JointMPCI, TaskNIK
from mpci_codegen.runtime.library import GeneratedLibrary

from .constrained_metrics import KINDS, SCENARIOS, acceptance, exceeded, metrics, ratios
from .integral_study import STOP_BEYOND, STOP_JOINT, STOP_MARGIN, StepScenario
from .paper import in_order

__all__ = [
    "KINDS",
    "CONTROLLERS",
    "SCENARIOS",
    "PLANTS",
    "Context",
    "constrained_controller",
    "clamp_controller",
    "scenarios",
    "limits_for",
    "run",
    "metrics",
    "acceptance",
    "experiments",
    "figures",
    "table",
    "summary_table",
    "acceptance_table",
    "main",
]

CONTROLLERS = ("clamp", "constrained")
PLANTS = {"nominal": NOMINAL, "mismatch": MISMATCH}
#: The simulated time of every scenario [s]; fast F: 5 s of motion, then 5 s of hold.
HORIZON = 10.0
FAST_J_DURATION, FAST_F_DURATION = 1.5, 5.0
#: The limits besides the URDF's: ``[limits]`` values given to :func:`~mpci_codegen.limits.plan_limits`.
JOINT_LIMITS = {"v_max": 1.0, "a_max": 8.0}
TASK_LIMITS = {"v_max": 0.8}


# -- the controllers --------------------------------------------------------------------------


@dataclass
class Context:
    """What every run shares: configuration, robot, the NumPy reference and the generated library."""

    cfg: ControllerConfig
    robot: object
    ref: Reference
    cref: ConstrainedReference
    lib: GeneratedLibrary

    @classmethod
    def build(cls, generated: str | Path = "generated", lib: GeneratedLibrary | None = None) -> Context:
        """The default configuration's context; ``lib`` if given, else ``generated/<name>`` compiled."""
        cfg = default_config()
        robot = robot_for(cfg)
        ref = Reference(robot, cfg)
        lib = GeneratedLibrary(Path(generated) / cfg.name) if lib is None else lib
        return cls(cfg, robot, ref, ConstrainedReference(ref), lib)


def constrained_controller(kind: str, limits, ctx: Context, backend: str = "c"):
    """The constrained law of ``kind`` (``"joint"`` or ``"task"``) under ``limits`` (n × 7).

    ``backend``: ``"c"``, the generated law's stateful C API (``ctx.lib``), or
    ``"reference"``, its NumPy reference (:class:`~mpci_codegen.check.plan_reference.ConstrainedMPCI`,
    the generated C's integral rule). Either is a
    :class:`~mpci_codegen.runtime.protocol.Controller`: its report after each step holds the
    kinds of limit active, the limited joints, whether the plan was relaxed, the iterations.
    """
    if kind not in ("joint", "task"):
        raise ValueError(f"kind must be 'joint' or 'task', got {kind!r}")
    law = "joint_mpci_qp" if kind == "joint" else "task_nik_qp"
    if backend == "c":
        return ConstrainedController(ctx.lib, law, limits)
    if backend == "reference":
        return ConstrainedMPCI(ctx.cref, limits, law=law)
    raise ValueError(f"backend must be 'c' or 'reference', got {backend!r}")


def clamp_controller(kind: str, ctx: Context):
    """Today's unconstrained MPC-I over the generated C: torque clamped by the safety rules only."""
    return JointMPCI(ctx.lib) if kind == "joint" else TaskNIK(ctx.lib)


def _bits(active) -> int:
    """The kinds of limit named in ``active`` as their ``active`` bits (:mod:`mpci_codegen.limit_kinds`)."""
    return sum(limit_kind(k).bit for k in active)


# -- the scenarios ----------------------------------------------------------------------------


def scenarios(ctx: Context) -> dict:
    """``{name: (law kind, scenario)}`` of :data:`SCENARIOS` (see the module docstring)."""
    j = scenario_j()
    stop_end = j.theta_init.copy()
    stop_end[STOP_JOINT] += STOP_MARGIN + STOP_BEYOND
    f = scenario_f(ctx.ref.inverse_kinematics)
    return {
        "fast J": ("joint", JointScenario("fast J", j.theta_init, j.theta_end, FAST_J_DURATION, HORIZON)),
        "step": ("joint", StepScenario("step", j.theta_init, 0.3, 0.5, HORIZON)),
        "joint stop": ("joint", JointScenario("joint stop", j.theta_init, stop_end, FAST_J_DURATION, HORIZON)),
        "fast F": ("task", dataclasses.replace(f, name="fast F", duration=FAST_F_DURATION, horizon=HORIZON)),
    }


def limits_for(ctx: Context, scenario: str) -> PlanLimits:
    """A scenario's limits: the configuration's with the ``[limits]`` of :data:`JOINT_LIMITS` or :data:`TASK_LIMITS`."""
    given = TASK_LIMITS if scenario == "fast F" else JOINT_LIMITS
    lim = plan_limits(ctx.cfg.replace(limits=given), ctx.robot)
    if scenario == "joint stop":
        lim = lim.replace(joint=STOP_JOINT, q_max=scenario_j().theta_init[STOP_JOINT] + STOP_MARGIN)
    return lim


# -- one run ----------------------------------------------------------------------------------


def _hold(plant: Plant, tau, dt: float) -> dict[str, np.ndarray]:
    """Hold ``tau`` for ``dt``, one physics step at a time: the peaks ``|q̇|``, ``max q``, ``min q`` in it."""
    h = plant.timestep
    steps = int(round(dt / h))
    speed = np.zeros(plant.robot.n)
    hi, lo = np.full(plant.robot.n, -np.inf), np.full(plant.robot.n, np.inf)
    for _ in range(steps):
        plant.apply(tau, h, min_steps=1)
        q, dq = plant.state()
        speed, hi, lo = np.maximum(speed, np.abs(dq)), np.maximum(hi, q), np.minimum(lo, q)
    return {"peak_speed": speed, "peak_q": hi, "trough_q": lo}


def run(ctrl, plant: Plant, kind: str, scenario, dt: float, p: int, duration: float | None = None, record=None) -> dict:
    """One closed loop of ``ctrl`` (joint or task ``kind``) on ``plant``: the recorded arrays.

    The loop is :func:`mpci_codegen.sim.closed_loop.run`, its torque held one physics step at a
    time (:func:`_hold`). Per control step ``k``: ``q``, ``dq`` at ``t = kΔt`` (one more row:
    the state at the end), ``tau``, the peaks over the period at the physics rate
    (``peak_speed``, ``peak_q``, ``trough_q``), from the controller's report ``active`` (bits of
    :data:`KINDS`), ``relaxed``, ``iterations``, ``limited`` (n), ``plan_acceleration`` (NaN if
    not reported), ``clipped`` (the controller clamped τ), ``compute`` [s]; for the task law
    also the actual and desired poses ``T``, ``T_d`` (N+1 each). ``record``: the closed loop's
    hook of that name (:func:`mpci_codegen.sim.closed_loop.run`).
    """
    if plant.mismatch.delay:
        raise ValueError("the physics-rate sampling holds the torque step by step: a delayed plant is not supported")
    duration = scenario.horizon if duration is None else duration
    trace = closed_loop.run(ctrl, plant, scenario, dt, p, duration, hold=_hold, record=record)
    n, reps = plant.robot.n, trace.reports
    out = {"t": trace.t, "q": trace.q, "dq": trace.dq, "tau": trace.tau, "compute": trace.compute}
    out.update({key: trace.held[key] for key in ("peak_speed", "peak_q", "trough_q")})
    out["active"] = np.array([_bits(r.active) for r in reps])
    out["relaxed"] = np.array([r.relaxed for r in reps])
    out["iterations"] = np.array([r.iterations for r in reps])
    out["limited"] = np.array([np.isin(np.arange(n), r.limited) for r in reps])
    none = np.full(n, np.nan)
    out["plan_acceleration"] = np.array([none if r.plan_acceleration is None else r.plan_acceleration for r in reps])
    out["clipped"] = np.array([bool(r.saturated) for r in reps])
    if kind == "task":
        out.update(T=trace.T, T_d=trace.T_d)
    out.update(kind=kind, dt=dt, duration=duration, plan=LAWS[ctrl.law].kind == "constrained")
    return out


# -- everything -------------------------------------------------------------------------------


def _vec(x) -> list:
    return [None if not np.isfinite(v) else float(v) for v in x]


def experiments(
    ctx: Context, duration: float | None = None, names=SCENARIOS, plants=tuple(PLANTS), log=print
) -> tuple[dict, dict]:
    """Every scenario × plant × controller: ``(results JSON, {scenario: {plant: {controller: trace}}})``."""
    dt, p = ctx.cfg.controller.dt, ctx.cfg.controller.p
    all_scenarios = scenarios(ctx)
    data: dict = {
        "controller": {
            "clamp": "JointMPCI / TaskNIK over the generated C, torque clamped to the URDF effort limits",
            "constrained": (
                "the generated joint_mpci_qp / task_nik_qp through their stateful C API (the past rule of the integral)"
            ),
        },
        "dt": dt,
        "plant_timestep": 0.001,
        "horizon_s": HORIZON if duration is None else duration,
        "measured": {
            "velocity": "|dq|/v_max - 1 [%], the largest over every physics step (1 ms)",
            "acceleration_measured": "|dq(k+1) - dq(k)|/dt / a_max - 1 [%], the plant's velocity at the control rate",
            "acceleration_plan": "|w_1|/a_max - 1 [%], the plan's first acceleration (without kappa z)",
            "torque": "|tau|/tau_max - 1 [%], the controller's output",
            "position_of_range": "largest excursion beyond [q_min, q_max] over every physics step, % of q_max - q_min",
            "steps_over_1pct": "control steps where a joint exceeded the limit by more than 1 % (torque: or clipped)",
            "final_error_deg": "q - clip(reference, q_min, q_max) at the end of the run",
            "position_error_mm": "|p_d - p| of the end-effector at the control steps",
        },
        "scenarios": {},
        "runs": {},
    }
    traces: dict = {}
    t_all = time.perf_counter()
    for sname in names:
        kind, scenario = all_scenarios[sname]
        limits = limits_for(ctx, sname)
        data["scenarios"][sname] = {
            "law": kind,
            "limits": {c: _vec(getattr(limits, c)) for c in LIMIT_COLUMNS},
            "motion_s": getattr(scenario, "duration", None),
        }
        for pname in plants:
            for cname in CONTROLLERS:
                ctrl = (
                    constrained_controller(kind, limits, ctx) if cname == "constrained" else clamp_controller(kind, ctx)
                )
                plant = Plant(ctx.robot, PLANTS[pname])
                t0 = time.perf_counter()
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore", JointLimitWarning)
                    trace = run(ctrl, plant, kind, scenario, dt, p, duration)
                fig = metrics(trace, limits, scenario)
                fig["wall_s"] = time.perf_counter() - t0
                data["runs"].setdefault(sname, {}).setdefault(pname, {})[cname] = fig
                traces.setdefault(sname, {}).setdefault(pname, {})[cname] = (trace, limits)
                log(f"{sname}, {pname}, {cname}: {fig['wall_s']:.1f} s")
    data["wall_s"] = time.perf_counter() - t_all
    data["acceptance"] = acceptance(data["runs"])
    return data, traces


# -- figures ----------------------------------------------------------------------------------

_COLORS = {"clamp": "tab:orange", "constrained": "tab:blue"}


def _slug(name: str) -> str:
    return name.lower().replace(" ", "_")


#: The time each scenario's figure shows [s] (the runs are 10 s; nothing moves after this).
FIGURE_WINDOW = {"fast J": 4.0, "step": 4.0, "joint stop": 4.0, "fast F": 7.0}


def figures(traces: dict, out: Path) -> list[Path]:
    """One PNG per scenario, ``constrained_<scenario>.png``: a column per plant.

    Rows: the largest speed over ``v_max`` (physics rate), the measured acceleration over
    ``a_max`` (in rad/s² where there is none), the torque over ``τ_max`` (each the largest over
    the joints), wrist 1 against its ``q_max`` for the joint stop, and the raster of which kinds
    of limit the constrained plan had active (blue) and which the clamp controller exceeded by
    more than 1 % or had its torque clipped (orange), per step.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    paths = []
    for sname, plants in traces.items():
        stop = sname == "joint stop"
        rows = ["velocity", "acceleration", "torque", *(["position"] if stop else []), "active"]
        fig, axes = plt.subplots(len(rows), len(plants), figsize=(5.5 * len(plants), 2.1 * len(rows)), squeeze=False)
        first = next(iter(next(iter(plants.values())).values()))[0]
        window = min(FIGURE_WINDOW.get(sname, first["duration"]), first["duration"])
        fig.suptitle(f"Constrained MPC-I beside the clamp: {sname} (first {window:g} s of {first['duration']:g} s)")
        for col, (pname, ctrls) in enumerate(plants.items()):
            ax = {name: axes[r, col] for r, name in enumerate(rows)}
            raster, peaks = [], []
            for cname, (trace, limits) in ctrls.items():
                raster += _plot_run(ax, cname, trace, limits, stop, peaks)
            _decorate(ax, rows, peaks, stop, window)
            axes[0, col].set_title(f"{pname} plant")
            _raster(ax["active"], raster, [f"{c}: {k}" for c in ctrls for k in KINDS], first["t"][-1], window)
        fig.tight_layout()
        path = out / f"constrained_{_slug(sname)}.png"
        fig.savefig(path, dpi=80, metadata={"Software": None})
        plt.close(fig)
        paths.append(path)
    return paths


def _plot_run(ax: dict, cname: str, trace: dict, limits: PlanLimits, stop: bool, peaks: list) -> list:
    """One controller's curves on a plant's column; its rows of the active-limit raster."""
    t = trace["t"][:-1]
    r = ratios(trace, limits)
    color = _COLORS[cname]
    speed = np.nanmax(r["velocity"], axis=1)
    ax["velocity"].plot(t, speed, color=color, lw=1)
    peaks.append(f"{cname} {100.0 * (speed.max() - 1.0):+.2f} %")
    if np.isfinite(r["acceleration"]).any():
        ax["acceleration"].plot(t, np.nanmax(r["acceleration"], axis=1), color=color, lw=1)
        ax["acceleration"].set_ylabel("|q̈|/a_max (measured)")
    else:
        acc = np.abs(np.diff(trace["dq"], axis=0)).max(axis=1) / trace["dt"]
        ax["acceleration"].plot(t, acc, color=color, lw=1)
        ax["acceleration"].set_ylabel("|q̈| [rad/s²], no a_max")
    ax["torque"].plot(t, np.nanmax(r["torque"], axis=1), color=color, lw=1, label=cname)
    if stop:
        ax["position"].plot(trace["t"], np.degrees(trace["q"][:, STOP_JOINT] - limits.q_max[STOP_JOINT]), color=color)
    if cname == "constrained":
        return [np.where(trace["active"] & k.bit, 1, 0) for k in LIMIT_KINDS]
    over = exceeded(trace, limits)
    return [np.where(over[k], 2, 0) for k in KINDS]


def _decorate(ax: dict, rows: list, peaks: list, stop: bool, window: float) -> None:
    """Labels, the limit lines, the peaks' note, the window of a plant's column."""
    ax["velocity"].set_ylabel("|q̇|/v_max")
    ax["velocity"].text(
        0.98,
        0.95,
        "peak: " + ", ".join(peaks),
        transform=ax["velocity"].transAxes,
        ha="right",
        va="top",
        fontsize=7,
        bbox={"facecolor": "white", "edgecolor": "none", "alpha": 0.8},
    )
    ax["torque"].set_ylabel("|τ|/τ_max")
    for key in ("velocity", "acceleration", "torque"):
        if key != "acceleration" or ax[key].get_ylabel().startswith("|q̈|/"):
            ax[key].axhline(1.0, color="k", lw=0.8, ls="--")
    if stop:
        ax["position"].axhline(0.0, color="k", lw=0.8, ls="--")
        ax["position"].set_ylabel("θ4 − q_max [deg]")
    for key in rows:
        ax[key].set_xlim(0.0, window)
        if key != "active":
            ax[key].grid(alpha=0.3)
    ax["torque"].legend(fontsize=8, loc="upper right")


def _raster(ax, raster: list, names: list[str], t_end: float, window: float) -> None:
    """The raster of the kinds of limit active in the plan (blue) or exceeded by the clamp (orange)."""
    from matplotlib.colors import ListedColormap

    ax.imshow(
        np.array(raster),
        aspect="auto",
        interpolation="nearest",
        cmap=ListedColormap(["white", _COLORS["constrained"], _COLORS["clamp"]]),
        vmin=0,
        vmax=2,
        extent=(0.0, t_end, len(names) - 0.5, -0.5),
    )
    ax.set_xlim(0.0, window)
    ax.set_yticks(range(len(names)), names, fontsize=7)
    ax.set_xlabel("t [s]")
    ax.set_title("blue: active in the plan; orange: exceeded by > 1 % (τ: clipped)", fontsize=8)


# -- the docs table ---------------------------------------------------------------------------


def _num(x, fmt: str = ".2f") -> str:
    return "—" if x is None else format(x, fmt)


def table(data: dict) -> str:
    """The experiments as a Markdown table: per scenario, plant and controller, overshoots and errors.

    Overshoots are the largest over every sample in percent of the limit (negative: it stayed
    below): speed at the physics rate, acceleration measured at the control rate, torque as
    commanded. ``beyond q`` is the largest excursion past a position limit (negative: the
    smallest margin). The final error is at 10 s against the reachable target, the largest over
    the joints [deg]; for fast F the task-space position error, final and (largest) [mm].
    ``over 1 %`` counts the steps with a speed, acceleration or position limit exceeded by
    more than 1 % or the torque clipped; ``active`` the steps with a limit active in the plan.
    """
    head = (
        "| scenario | plant | controller | speed over v_max [%] | accel. over a_max [%] | torque over τ_max [%] "
        "| beyond q [deg] | final error | steps over 1 % (v, a, q, τ) | active steps | relaxed | max iterations |"
    )
    lines = [head, "|---|---|---|---:|---:|---:|---:|---:|---|---:|---:|---:|"]
    for sname in in_order(data["runs"], SCENARIOS):
        for pname in in_order(data["runs"][sname], tuple(PLANTS)):
            for cname in in_order(data["runs"][sname][pname], CONTROLLERS):
                f = data["runs"][sname][pname][cname]
                o, s = f["overshoot_pct"], f["steps_over_1pct"]
                if "final_error_max_deg" in f:
                    final = f"{f['final_error_max_deg']:.3g}°"
                else:
                    e = f["position_error_mm"]
                    final = f"{e['final']:.3g} mm ({e['max']:.3g})"
                counts = f"{s['velocity']}, {s['acceleration']}, {s['position']}, {s['torque']}"
                cells = [
                    sname,
                    pname,
                    cname,
                    _num(o["velocity"]),
                    _num(o["acceleration_measured"]),
                    _num(o["torque"]),
                    f"{f['position_beyond_deg']:.3f}",
                    final,
                    counts,
                    str(f.get("active_steps", "—")),
                    str(f.get("relaxed_steps", "—")),
                    str(f.get("iterations_max", "—")),
                ]
                lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def summary_table(data: dict) -> str:
    """The README's table: per scenario and plant, the clamp beside the constrained law.

    Their speed over ``v_max`` [%] and position past a limit [deg] (negative: within), and the
    constrained law's final error (the largest joint, or the F's position) 10 s after the start.
    """
    columns = ("scenario", "plant", "speed over v_max [%]: clamp", "constrained", "past a joint limit [deg]: clamp")
    rows = []
    for sname in in_order(data["runs"], SCENARIOS):
        for pname in in_order(data["runs"][sname], tuple(PLANTS)):
            runs = data["runs"][sname][pname]
            c = runs["constrained"]
            if "final_error_max_deg" in c:
                final = f"{c['final_error_max_deg']:.2g}°"
            else:
                final = f"{c['position_error_mm']['final']:.2g} mm"
            cells = [_num(runs[k]["overshoot_pct"]["velocity"]) for k in ("clamp", "constrained")]
            cells += [f"{runs[k]['position_beyond_deg']:.3f}" for k in ("clamp", "constrained")]
            rows.append((sname, pname, *cells, final))
    return markdown_table((*columns, "constrained", "final error, constrained"), rows, "llrrrrr")


def acceptance_table(data: dict) -> str:
    """The targets as a Markdown table: per plant and check, the largest measured over the scenarios.

    Checks without a bound (the mismatch plant's overshoots other than the speed's) are stated
    too; a limit no scenario sets (``a_max`` in fast F) is left out of its row.
    """
    rows: dict = {}
    lines = []
    for c in data["acceptance"]:
        if c["measured"] is not None:
            rows.setdefault((c["plant"], c["check"]), []).append(c)
    for (pname, check), cs in rows.items():
        worst = max(cs, key=lambda c: c["measured"])
        bound = "—" if worst["bound"] is None else f"≤ {worst['bound']:g}"
        oks = [c["ok"] for c in cs if c["ok"] is not None]
        met = "—" if not oks else ("yes" if all(oks) else "**no**")
        where = ", ".join(sorted({c["scenario"] for c in cs if c["measured"] == worst["measured"]}))
        lines.append((pname, check, _num(worst["measured"], ".3g"), where, bound, met))
    return markdown_table(("plant", "check", "largest", "in", "target", "met"), lines, "llrlrl")


def acceptance_lines(data: dict) -> str:
    """The acceptance checks as a Markdown list (for the command's report)."""
    out = []
    for c in data["acceptance"]:
        if c["measured"] is None:
            verdict = "no such limit"
        else:
            verdict = "no bound" if c["ok"] is None else ("ok" if c["ok"] else "FAILS")
        measured = _num(c["measured"], ".4g")
        bound = "" if c["bound"] is None else f" (bound {c['bound']:g})"
        out.append(f"- {c['scenario']}, {c['plant']}: {c['check']} {measured}{bound}: {verdict}")
    return "\n".join(out) + "\n"


def main(argv: list[str] | None = None) -> int:
    """``python -m mpci_codegen.experiments.constrained_runs [--out results] [--generated generated]``."""
    parser = argparse.ArgumentParser(prog="python -m mpci_codegen.experiments.constrained_runs")
    parser.add_argument("--out", default="results", help="output folder (default: results)")
    parser.add_argument("--generated", default="generated", help="generated C root (default: generated)")
    parser.add_argument("--no-figures", action="store_true", help="the JSON only")
    args = parser.parse_args(argv)
    t0 = time.perf_counter()
    ctx = Context.build(args.generated)
    data, traces = experiments(ctx, log=lambda line: print(line, flush=True))
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    path = out / "constrained_experiments.json"
    write_json(path, data)
    if not args.no_figures:
        figures(traces, out)
    print(table(data) + "\n" + acceptance_lines(data))
    print(f"{path} and figures in {time.perf_counter() - t0:.1f} s")
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
