"""The constrained laws' benchmark: per-step time over the closed loops, with DAQP and quadprog beside them.

``python -m mpci_codegen.experiments.constrained_bench --out results`` (part of ``make bench``):

1. **Record.** The closed loops of :mod:`.constrained_experiments` (fast J, step and joint stop
   for ``joint_mpci_qp``; fast F for ``task_nik_qp``; each on the nominal and the mismatch
   plant, 10 s, 400 control steps) are run with the generated C's stateful controller
   (:class:`~mpci_codegen.runtime.constrained.ConstrainedController`) driving MuJoCo's plant,
   and every step's inputs (``q, dq, qd_now, qd_preview`` or ``q, dq, T_preview``) are recorded
   with what the struct held before and after it.
2. **Time in C.** A harness (``templates/bench_qp.c.in``), compiled with the generated
   folder's sources at ``-O2`` and ``-O3`` (``cc -std=c99``, as :mod:`mpci_codegen.check.bench`),
   replays each recorded sequence: through the stateful ``_step`` from ``_init`` and
   ``_set_limits`` (so the warm start is the one the closed loop had), through the stateless
   law (given the ``z`` that makes its ``z⁺`` the stateful step's: the same QP, solved without
   a warm start), and through the unconstrained law (``joint_mpci``, ``task_nik``), the NIK
   chain (``nik_preview``), ``dynamics`` and ``rnea`` on the same inputs. Every call is timed
   alone with ``clock_gettime(CLOCK_MONOTONIC)``; one untimed pass, then :data:`PASSES` passes,
   in :data:`ROUNDS` rounds of ``-O2``, ``-O3`` and the anchors (3.) so that all see the
   machine's load alike: a ratio of two figures timed minutes apart on a shared machine drifts.
   The whole run is pinned to one CPU (:func:`_pin`), the harness's process and DAQP's alike.
   **A step's time is the median over the passes** (the minimum and the largest single
   sample are kept besides). The clock's own cost (an empty interval, about 20 ns here) is in
   every figure, not subtracted. The caches are warm: the sequence runs back to back, unlike a
   controller called every 25 ms.
3. **Anchors on the same QPs, in the same run.** Each step's QP is built by
   :meth:`~mpci_codegen.check.constrained.ConstrainedReference.problem` from the step's
   inputs, the joint preview the C used (for the task law, the generated ``nik_preview``) and
   the ``z⁺`` the stateful step produced (``ctrl.z`` after it), and timed with
   :func:`~mpci_codegen.check.anchors.time_daqp` (DAQP's C, warm-started over each sequence,
   and cold; :data:`ANCHOR_REPEATS` passes, a share in every round, a step's time the median
   over all of them) and :func:`~mpci_codegen.check.anchors.time_quadprog` (from Python, once).
   The ratio to DAQP is taken against the C's plan: the step less its torque's RNEA call; for
   ``task_nik_qp`` the step of its plan timed alone (the harness's function 7: the joint law's
   step on the NIK chain's preview, which is the computation the task step makes after it).
4. **Phases.** A third build counts the calls of ``<prefix>_dynamics``, which the law makes
   only when the torque rows are violated at the per-joint plan and it solves the coupled
   problem, and of ``<prefix>_rnea`` (two per plan: a step that solved its plan twice makes
   four); whether the per-joint phase ran is read from the QP (the unconstrained optimum
   violates some joint's own rows). Each step is one of: ``unconstrained`` (no phase),
   ``per-joint`` only, ``coupled`` only, ``per-joint + coupled``. The torque limits never
   bind in the closed loops above, so :data:`TORQUE_BOUND` adds runs of the step with
   ``τ_max`` scaled down (``torque_bound`` in the JSON, not in the acceptance).

Writes ``results/constrained_bench.json`` (with the SHA-256 of the generated sources timed);
:func:`table` renders it in docs/performance.md.
The constrained laws' speed targets are checked on ``-O3`` (:func:`acceptance`). No test asserts a time.
"""

from __future__ import annotations

import argparse
import hashlib
import os
import subprocess
import sys
import tempfile
import time
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from mpci_codegen import __version__
from mpci_codegen.check import anchors
from mpci_codegen.check.bench import _machine
from mpci_codegen.emit.c_text import render
from mpci_codegen.errors import InputError, JointLimitWarning
from mpci_codegen.limits import plan_limits
from mpci_codegen.reports import write_json
from mpci_codegen.runtime.build import compiler, flags
from mpci_codegen.runtime.constrained import ConstrainedController
from mpci_codegen.runtime.metadata import load_metadata

from . import constrained_runs as ce
from mpci_codegen.sim.plant import Plant

__all__ = [
    "LAWS",
    "PASSES",
    "FUNCTIONS",
    "PHASES",
    "Sequence",
    "record",
    "record_all",
    "build_harness",
    "replay",
    "qps_of",
    "phases_of",
    "run_bench",
    "acceptance",
    "table",
    "main",
]

#: The constrained laws and the scenarios of :mod:`.constrained_experiments` each runs.
LAWS = {"joint_mpci_qp": ("joint", ("fast J", "step", "joint stop")), "task_nik_qp": ("task", ("fast F",))}
PLANTS = tuple(ce.PLANTS)
#: Timed passes over every sequence (after one untimed pass).
PASSES = 51
#: The passes are run in this many rounds, each of -O2, -O3, then the DAQP anchors.
ROUNDS = 5
#: DAQP's passes over every sequence, split over the rounds.
ANCHOR_REPEATS = 25
OPTS = ("-O2", "-O3")
#: What the harness times, in its order (``templates/bench_qp.c.in``).
FUNCTIONS = ("stateful", "stateless", "unconstrained", "nik_preview", "dynamics", "rnea", "clock", "task_plan")
#: The phases of a step (see the module docstring).
PHASES = ("unconstrained", "per-joint", "coupled", "per-joint + coupled")
#: Extra runs of joint_mpci_qp (not in the acceptance) where the torque limits bind, so that the
#: coupled phase is timed: the step with ``τ_max`` scaled, with the step's limits (``False``) or
#: the URDF's alone (``True``: ``v_max`` from the URDF, no ``a_max``; at 0.3 the mismatch plant
#: cannot hold its own weight), ``{label: (urdf, scale)}``.
TORQUE_BOUND = {"step, τ_max × 0.3": (False, 0.3), "step, URDF v_max, no a_max, τ_max × 0.35": (True, 0.35)}
#: The speed targets of joint_mpci_qp [ns]; task_nik_qp: the NIK chain's time plus these.
BOUND_MEDIAN_NS, BOUND_ACTIVE_NS, BOUND_MAX_NS, BOUND_DAQP_RATIO = 1000.0, 5000.0, 25000.0, 5.0
_VIOLATED = 1e-12  # the C's test of a violated row: beyond 1e-12 (1 + |bound|)


# -- recording the closed loops ---------------------------------------------------------------


@dataclass
class Sequence:
    """The control steps of one closed loop, as the stateful C controller received them.

    Per step ``k`` (arrays of ``steps`` rows): ``q``, ``dq``; the joint law's ``qd_now`` and
    ``preview`` (n × p), or the task law's ``T_preview`` (4 × 4p) and ``qd_prev`` (θd(k) of its
    integral: the struct's ``qd_prev``, ``q`` at the first step); the struct's ``z`` before
    and after the step (``z_after`` is the step's ``z⁺``); ``tau``; the struct's ``active``,
    ``iterations``, ``limited`` and ``relaxed`` (bit masks) after it; ``status``.
    """

    law: str
    scenario: str
    plant: str
    limits: np.ndarray
    dt: float
    rows: dict = field(default_factory=dict)

    @property
    def task(self) -> bool:
        """Whether this is ``task_nik_qp``'s."""
        return self.law == "task_nik_qp"

    @property
    def steps(self) -> int:
        """Control steps."""
        return len(self.rows["q"])

    def __getattr__(self, name: str):
        rows = self.__dict__.get("rows", {})
        if name in rows:
            return rows[name]
        raise AttributeError(name)

    def z_in(self) -> np.ndarray:
        """The stateless law's ``z``: its ``z + (θd(k) − q) Δt`` is the stateful step's ``z⁺``."""
        now = self.qd_prev if self.task else self.qd_now
        return self.z_after - (now - self.q) * self.dt

    def harness_rows(self) -> np.ndarray:
        """One row per step, the harness's layout (see ``templates/bench_qp.c.in``), column-major blocks."""
        k = self.steps
        if self.task:
            parts = [self.q, self.dq, self.T_preview.transpose(0, 2, 1).reshape(k, -1), self.qd_prev, self.z_in()]
        else:
            parts = [self.q, self.dq, self.qd_now, self.preview.transpose(0, 2, 1).reshape(k, -1), self.z_in()]
        return np.hstack(parts)


class _Recorder:
    """The stateful C controller behind :func:`~.constrained_experiments.run`'s interface, recording each step."""

    def __init__(self, ctrl: ConstrainedController, task: bool):
        self.ctrl, self.task, self.n = ctrl, task, ctrl.n
        self.reset()

    def reset(self) -> None:
        self.ctrl.reset()
        self.log: dict[str, list] = {}
        self.active, self.iterations, self.relaxed = 0, 0, False
        self.limited = np.zeros(self.n, bool)

    def _add(self, **values) -> None:
        for key, value in values.items():
            self.log.setdefault(key, []).append(np.array(value, dtype=float, copy=True))

    def step(self, *inputs) -> np.ndarray:
        s = self.ctrl.struct
        before = self.ctrl.z
        if self.task:
            q, dq, T_preview = inputs
            qd_prev = np.array(s.qd_prev[:]) if s.has_qd_prev else np.asarray(q, float)
            self._add(q=q, dq=dq, T_preview=T_preview, qd_prev=qd_prev)
        else:
            q, dq, qd_now, preview = inputs
            self._add(q=q, dq=dq, qd_now=qd_now, preview=preview)
        tau = self.ctrl.step(*inputs)
        self.active, self.iterations = int(s.active), int(s.iterations)
        self.limited = np.array([j in self.ctrl.limited for j in range(self.n)])
        self.relaxed = bool(self.ctrl.relaxed)
        self._add(
            z_before=before,
            z_after=self.ctrl.z,
            tau=tau,
            active=s.active,
            iterations=s.iterations,
            limited=s.limited,
            relaxed=s.relaxed,
            status=self.ctrl.status,
        )
        return tau


def record(
    ctx: ce.Context,
    law: str,
    scenario: str,
    plant: str,
    duration: float | None = None,
    limits: np.ndarray | None = None,
    label: str | None = None,
) -> Sequence:
    """One closed loop of ``law`` on ``scenario`` and ``plant`` (names of :mod:`.constrained_experiments`).

    ``limits``: other limits than the scenario's (n × 5); ``label``: the sequence's name then.
    """
    kind, _ = LAWS[law]
    if ctx.lib.precision != "double":
        raise InputError("the constrained benchmark's harness is for a double build (generated/ur5)")
    all_scenarios = ce.scenarios(ctx)
    if scenario not in all_scenarios or all_scenarios[scenario][0] != kind:
        raise InputError(f"{law} does not run the scenario {scenario!r}: it runs {', '.join(LAWS[law][1])}")
    limits = ce.limits_for(ctx, scenario) if limits is None else np.array(limits, float)
    rec = _Recorder(ConstrainedController(ctx.lib, law, limits), kind == "task")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", JointLimitWarning)
        ce.run(
            rec, Plant(ctx.robot, ce.PLANTS[plant]), kind, all_scenarios[scenario][1], ctx.cfg.dt, ctx.cfg.p, duration
        )
    rows = {k: np.array(v) for k, v in rec.log.items()}
    for key in ("active", "iterations", "limited", "relaxed", "status"):
        rows[key] = rows[key].astype(int)
    return Sequence(law, label or scenario, plant, limits, ctx.cfg.dt, rows)


def torque_bound_limits(ctx: ce.Context, urdf: bool, scale: float) -> np.ndarray:
    """The limits of :data:`TORQUE_BOUND`: the step's (``urdf``: the URDF's alone), ``τ_max`` × ``scale``."""
    lim = plan_limits(ctx.cfg, ctx.robot) if urdf else ce.limits_for(ctx, "step")
    lim[:, 4] *= scale
    return lim


def record_all(ctx: ce.Context, duration: float | None = None, log=print) -> dict[str, list[Sequence]]:
    """Every law's sequences (its scenarios on every plant of :data:`PLANTS`), and ``"torque-bound"``'s."""
    out: dict[str, list[Sequence]] = {}

    def one(key, law, sname, pname, **kw):
        t0 = time.perf_counter()
        out.setdefault(key, []).append(record(ctx, law, sname, pname, duration, **kw))
        log(f"recorded {law}, {out[key][-1].scenario}, {pname}: {time.perf_counter() - t0:.1f} s")

    for law, (_, names) in LAWS.items():
        for sname in names:
            for pname in PLANTS:
                one(law, law, sname, pname)
    for label, (urdf, scale) in TORQUE_BOUND.items():
        for pname in PLANTS:
            lim = torque_bound_limits(ctx, urdf, scale)
            one("torque-bound", "joint_mpci_qp", "step", pname, limits=lim, label=label)
    return out


# -- the C harness ----------------------------------------------------------------------------


def _cc(*args) -> None:
    cmd = [*compiler(), *flags("-std=c99", *map(str, args))]
    proc = subprocess.run(cmd, capture_output=True, text=True)
    if proc.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd)} failed:\n{proc.stderr}")


def build_harness(folder: Path, build: Path, opt: str = "-O3", count: bool = False) -> Path:
    """The harness compiled with ``folder``'s ``<prefix>.c`` and ``<prefix>_qp.c`` at ``opt``.

    ``count``: the build that counts the calls of ``<prefix>_dynamics`` and ``<prefix>_rnea``
    (``-DMPCI_BENCH_COUNT``; the generated functions renamed so that the harness's counting
    ones are called).
    """
    folder, build = Path(folder), Path(build)
    build.mkdir(parents=True, exist_ok=True)
    prefix = load_metadata(folder)["config"]["output"]["prefix"]
    src = build / "bench_qp.c"
    src.write_text(render("bench_qp.c.in", prefix=prefix, PREFIX=prefix.upper(), version=__version__))
    tag = f"{opt.lstrip('-')}{'_count' if count else ''}"
    core = build / f"{prefix}_{tag}.o"
    if not core.is_file():
        rename = [f"-D{prefix}_{f}={prefix}_{f}_impl" for f in ("dynamics", "rnea")] if count else []
        _cc(opt, *rename, f"-I{folder}", "-c", folder / f"{prefix}.c", "-o", core)
    exe = build / f"bench_qp_{tag}"
    defines = ["-DMPCI_BENCH_COUNT"] if count else []
    _cc(opt, *defines, f"-I{folder}", src, folder / f"{prefix}_qp.c", core, "-lm", "-o", exe)
    return exe


def replay(exe: Path, sequences: list[Sequence], passes: int = PASSES, build: Path | None = None) -> dict:
    """Run the harness on ``sequences`` (one law's): times and what the C returned, per step.

    Returns ``ns`` (passes × steps × :data:`FUNCTIONS`) [ns] and, per step (all sequences in
    order): ``stateful`` (``tau``, ``z``, ``active``, ``iterations``, ``limited``, ``relaxed``,
    ``saturated``, ``status``), ``stateless`` (``tau``, ``z_next``, ``w_plan`` n × m,
    ``qd_next``, ``iterations``, ``status``), ``task_plan`` (``tau``: the joint law's step on
    the NIK chain's preview, the task law only; else zeros), and the stateful step's
    ``dynamics_calls`` and ``rnea_calls`` (-1 unless a count build).
    """
    if not sequences or len({s.law for s in sequences}) != 1:
        raise InputError("give the sequences of one law")
    first = sequences[0]
    n = first.q.shape[1]
    blocks = []
    width = None
    for s in sequences:
        rows = s.harness_rows()
        width = rows.shape[1]
        blocks.append(np.concatenate([[s.steps], np.asarray(s.limits, float).reshape(-1, order="F"), rows.ravel()]))
    data = np.concatenate([[1.0 if first.task else 0.0, len(sequences), width], *blocks])
    total = sum(s.steps for s in sequences)
    with tempfile.TemporaryDirectory(dir=build) as tmp:
        inp, out = Path(tmp) / "inputs.bin", Path(tmp) / "out.bin"
        data.tofile(inp)
        proc = subprocess.run([str(exe), str(inp), str(out), str(passes)], capture_output=True, text=True)
        if proc.returncode != 0:
            raise RuntimeError(f"{exe} exited with {proc.returncode}: {proc.stderr}")
        raw = np.fromfile(out)
    k_t = len(FUNCTIONS)
    ns = raw[: passes * total * k_t].reshape(passes, total, k_t)
    check = raw[passes * total * k_t :]
    width_check = check.size // total
    m = (width_check - 6 * n - 9) // n  # the folder's m, from the size of what the harness wrote
    if m * n + 6 * n + 9 != width_check:
        raise RuntimeError(f"the harness wrote {check.size} check values for {total} steps")
    check = check.reshape(total, width_check)
    calls = check[:, -1].astype(int)
    o = 2 * n + 6
    return {
        "ns": ns,
        "stateful": {
            "tau": check[:, :n],
            "z": check[:, n : 2 * n],
            "active": check[:, 2 * n].astype(int),
            "iterations": check[:, 2 * n + 1].astype(int),
            "limited": check[:, 2 * n + 2].astype(int),
            "relaxed": check[:, 2 * n + 3].astype(int),
            "saturated": check[:, 2 * n + 4].astype(int),
            "status": check[:, 2 * n + 5].astype(int),
        },
        "stateless": {
            "tau": check[:, o : o + n],
            "z_next": check[:, o + n : o + 2 * n],
            "w_plan": check[:, o + 2 * n : o + 2 * n + n * m].reshape(total, m, n).transpose(0, 2, 1),
            "qd_next": check[:, o + 2 * n + n * m : o + 3 * n + n * m],
            "iterations": check[:, o + 3 * n + n * m].astype(int),
            "status": check[:, o + 3 * n + n * m + 1].astype(int),
        },
        "task_plan": {"tau": check[:, o + 3 * n + n * m + 2 : o + 4 * n + n * m + 2]},
        "dynamics_calls": np.where(calls >= 0, calls % 1000, -1),
        "rnea_calls": np.where(calls >= 0, calls // 1000, -1),
    }


# -- the anchors' QPs and the phases ----------------------------------------------------------


def qps_of(ctx: ce.Context, seq: Sequence) -> list:
    """Each step's QP, as the C solved it: its inputs, the C's joint preview, the stateful step's ``z⁺``."""
    out = []
    for k in range(seq.steps):
        preview = ctx.lib.nik_preview(seq.q[k], seq.T_preview[k]) if seq.task else seq.preview[k]
        out.append(ctx.cref.problem(seq.q[k], seq.dq[k], preview, seq.z_after[k], seq.limits))
    return out


def _violated_joints(qp) -> np.ndarray:
    """Per joint: its own rows violated at the unconstrained optimum (the C's test)."""
    x0 = np.linalg.solve(qp.H, -qp.f)
    soft = qp.kinds != "torque"
    v = qp.C[soft] @ x0
    lo, hi = qp.lower[soft], qp.upper[soft]
    with np.errstate(invalid="ignore"):
        bad = (v - lo < -_VIOLATED * (1 + np.abs(lo))) | (hi - v < -_VIOLATED * (1 + np.abs(hi)))
    n = int(qp.joints.max()) + 1
    out = np.zeros(n, bool)
    out[qp.joints[soft][bad]] = True
    return out


def phases_of(qps: list, dynamics_calls: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per step: the index in :data:`PHASES` and how many joints were solved alone."""
    alone = np.array([_violated_joints(qp).sum() for qp in qps])
    coupled = np.asarray(dynamics_calls) > 0
    return np.where(alone > 0, 1, 0) + np.where(coupled, 2, 0), alone


# -- the figures ------------------------------------------------------------------------------


def _stats(ns: np.ndarray, mask: np.ndarray | None = None) -> dict | None:
    """Median, 99th percentile and maximum over the steps of ``ns`` (``mask`` selects some) [ns]."""
    x = ns if mask is None else ns[mask]
    if x.size == 0:
        return None
    return {
        "steps": int(x.size),
        "median_ns": float(np.median(x)),
        "p99_ns": float(np.percentile(x, 99)),
        "max_ns": float(x.max()),
    }


def _histogram(iterations: np.ndarray) -> dict:
    values, counts = np.unique(np.asarray(iterations, int), return_counts=True)
    return {str(int(v)): int(c) for v, c in zip(values, counts, strict=True)}


def _function_figures(ns_passes: np.ndarray, masks: dict) -> dict:
    """One function's per-step times (median over passes): over all steps and each mask."""
    per_step = np.median(ns_passes, axis=0)
    out = {"all": _stats(per_step), "min_over_passes": _stats(ns_passes.min(axis=0))}
    out["all"]["max_single_ns"] = float(ns_passes.max())  # the largest sample of any pass
    for name, mask in masks.items():
        out[name] = _stats(per_step, mask)
    return out


def _ratio(num: np.ndarray, den: np.ndarray, mask: np.ndarray | None = None) -> dict | None:
    a, b = (num, den) if mask is None else (num[mask], den[mask])
    if a.size == 0:
        return None
    return {"of_medians": float(np.median(a) / np.median(b)), "median_per_step": float(np.median(a / b))}


def _law_figures(ctx: ce.Context, law: str, sequences: list[Sequence], build: Path, passes: int, log) -> dict:
    """Everything measured of one law over ``sequences``: times, anchors, phases, iterations, agreement."""
    folder = ctx.lib.folder
    task = LAWS[law][0] == "task"
    exes = {opt: build_harness(folder, build, opt) for opt in OPTS}
    qps = [qp for s in sequences for qp in qps_of(ctx, s)]
    log(f"{law}: {len(qps)} QPs built")
    starts = np.cumsum([0] + [x.steps for x in sequences])[:-1]
    parts = [qps[start : start + s.steps] for s, start in zip(sequences, starts, strict=True)]
    daqp_modes = {"daqp_warm": {}, "daqp_cold": {"warm": False}, "daqp_warm_O2": {"opt": "-O2"}}
    runs: dict = {}
    samples: dict = {k: [] for k in daqp_modes}
    quadprog = [anchors.time_quadprog(part, repeats=11) for part in parts]
    rounds = min(ROUNDS, passes)
    per_round = [len(x) for x in np.array_split(np.arange(passes), rounds)]
    anchor_round = [len(x) for x in np.array_split(np.arange(ANCHOR_REPEATS), rounds)]
    # In each round: the C at -O2 and -O3, then DAQP in each of its modes on the same QPs, so
    # that the C and its anchor see the machine's load alike and their ratio does not drift.
    for count, repeats in zip(per_round, anchor_round, strict=True):
        for opt, exe in exes.items():
            r = replay(exe, sequences, count, build)
            if opt in runs:
                r["ns"] = np.concatenate([runs[opt]["ns"], r["ns"]])
            runs[opt] = r
        for name, kw in daqp_modes.items():
            timed = [anchors.time_daqp(part, repeats=repeats, **kw) for part in parts]
            samples[name].append(timed)
    log(f"{law}: C and DAQP timed in {rounds} rounds ({passes} and {ANCHOR_REPEATS} passes)")
    counted = replay(build_harness(folder, build, "-O2", count=True), sequences, 1, build)
    rec = {k: np.concatenate([s.rows[k] for s in sequences]) for k in sequences[0].rows}
    c = runs["-O3"]
    # The harness replays the Python run exactly: the same inputs, the same code.
    agreement = {
        "replay_tau_max_abs": float(np.abs(c["stateful"]["tau"] - rec["tau"]).max()),
        "replay_z_max_abs": float(np.abs(c["stateful"]["z"] - rec["z_after"]).max()),
        "replay_same_active_and_iterations": bool(
            np.array_equal(c["stateful"]["active"], rec["active"])
            and np.array_equal(c["stateful"]["iterations"], rec["iterations"])
        ),
        "O2_equals_O3": bool(
            all(np.array_equal(runs["-O2"][part][k], c[part][k]) for part in ("stateful", "stateless") for k in c[part])
        ),
        "stateless_vs_stateful_tau_max_abs": float(np.abs(c["stateless"]["tau"] - c["stateful"]["tau"]).max()),
    }
    if task:  # the task law's plan timed alone is the same computation as the task step's
        plan_tau = c["task_plan"]["tau"]
        agreement["task_plan_vs_stateful_tau_max_abs"] = float(np.abs(plan_tau - c["stateful"]["tau"]).max())

    def pooled(rounds_of_parts, field):
        # per step, over every pass of every round (the median of the pooled passes)
        per_round = [np.concatenate([t[field] for t in timed], axis=-1) for timed in rounds_of_parts]
        return np.concatenate(per_round, axis=0)

    anchor: dict = {}
    for name, rounds_of_parts in samples.items():
        passes_ns = pooled(rounds_of_parts, "ns_passes")
        last = rounds_of_parts[-1]
        anchor[name] = {
            "ns": np.median(passes_ns, axis=0),
            "ns_min": passes_ns.min(axis=0),
            **{f: np.concatenate([t[f] for t in last]) for f in ("iterations", "exitflag", "x")},
        }
    anchor["quadprog"] = {f: np.concatenate([t[f] for t in quadprog]) for f in ("ns", "ns_min")}
    # the faster of DAQP's two modes at each step (its warm mode skips the unconstrained check)
    anchor["daqp_best"] = {"ns": np.minimum(anchor["daqp_warm"]["ns"], anchor["daqp_cold"]["ns"])}
    log(f"{law}: anchors timed")
    solved = anchor["daqp_warm"]["exitflag"] == 1
    w_c = c["stateless"]["w_plan"].reshape(len(qps), -1)  # joint-major as the QP's x
    x_daqp = anchor["daqp_warm"]["x"]
    scale = 1.0 + np.abs(x_daqp).max(axis=1, keepdims=True)
    agreement["c_vs_daqp_w_max_rel"] = float((np.abs(w_c - x_daqp) / scale)[solved].max()) if solved.any() else None
    agreement["daqp_exitflags"] = _histogram(anchor["daqp_warm"]["exitflag"])

    phase, alone = phases_of(qps, counted["dynamics_calls"])
    # rnea calls: one for an unconstrained plan (its torque check is the torque), two for a plan
    # that solved a joint (the check at the plan, then the torque); a third or fourth: a second plan
    plans = np.where(counted["rnea_calls"] <= 2, 1, 2)
    active = c["stateful"]["active"] != 0
    masks = {"active": active, "coupled": phase >= 2}
    out: dict = {
        "steps": len(qps),
        "active_steps": int(active.sum()),
        "coupled_steps": int((phase >= 2).sum()),
        "solved_twice_steps": int((plans >= 2).sum()),
        "relaxed_steps": int((c["stateful"]["relaxed"] != 0).sum()),
        "sequences": [],
        "agreement": agreement,
    }
    start = 0
    for s in sequences:
        sl = slice(start, start + s.steps)
        out["sequences"].append(
            {
                "scenario": s.scenario,
                "plant": s.plant,
                "steps": s.steps,
                "active_steps": int(active[sl].sum()),
                "coupled_steps": int((phase[sl] >= 2).sum()),
                "solved_twice_steps": int((plans[sl] >= 2).sum()),
                "relaxed_steps": int((s.relaxed != 0).sum()),
                "iterations_max": int(s.iterations.max()),
                "stateful_O3_median_ns": float(np.median(np.median(c["ns"][:, sl, 0], axis=0))),
                "stateful_O3_max_ns": float(np.median(c["ns"][:, sl, 0], axis=0).max()),
            }
        )
        start += s.steps
    names = {"stateful": 0, "stateless": 1, "unconstrained": 2, "dynamics": 4, "rnea": 5, "clock": 6}
    if task:
        names["nik_preview"] = 3
        names["task_plan"] = 7
    timing = {}
    for opt, r in runs.items():
        timing[opt] = {name: _function_figures(r["ns"][:, :, i], masks) for name, i in names.items()}
        if task:  # the law without its NIK chain, per step
            qp_part = np.median(r["ns"][:, :, 0], axis=0) - np.median(r["ns"][:, :, 3], axis=0)
            timing[opt]["stateful_minus_nik"] = {
                "all": _stats(qp_part),
                **{k: _stats(qp_part, v) for k, v in masks.items()},
            }
    out["timing"] = timing
    per_step = {opt: np.median(r["ns"][:, :, 0], axis=0) for opt, r in runs.items()}
    cold = {opt: np.median(r["ns"][:, :, 1], axis=0) for opt, r in runs.items()}
    out["anchors"] = {
        name: {"all": _stats(a["ns"]), **{k: _stats(a["ns"], v) for k, v in masks.items()}}
        for name, a in anchor.items()
    }
    c_qp = per_step["-O3"] - np.median(runs["-O3"]["ns"][:, :, 3], axis=0) if task else per_step["-O3"]

    def ratio(num, den):
        return {"all": _ratio(num, den), "active": _ratio(num, den, active)}

    out["ratios"] = {
        "daqp_warm_over_stateful_O3": ratio(anchor["daqp_warm"]["ns"], per_step["-O3"]),
        "daqp_warm_O2_over_stateful_O2": ratio(anchor["daqp_warm_O2"]["ns"], per_step["-O2"]),
        "daqp_cold_over_stateless_O3": ratio(anchor["daqp_cold"]["ns"], cold["-O3"]),
        "daqp_best_over_stateful_O3": ratio(anchor["daqp_best"]["ns"], per_step["-O3"]),
    }
    if task:
        out["ratios"]["daqp_warm_over_stateful_minus_nik_O3"] = ratio(anchor["daqp_warm"]["ns"], c_qp)
        out["ratios"]["daqp_best_over_stateful_minus_nik_O3"] = ratio(anchor["daqp_best"]["ns"], c_qp)
    # The plan alone: the step less the torque's RNEA call timed on the same inputs, against
    # DAQP's solve alone. For the task law the step is its plan timed alone (the joint law's
    # step on the NIK chain's preview, function 7), not the task step less the chain's time:
    # the difference of two medians of a microsecond each would carry both their noises.
    ns3 = runs["-O3"]["ns"]
    planned = np.median(ns3[:, :, 7], axis=0) if task else per_step["-O3"]
    plan = planned - np.median(ns3[:, :, 5], axis=0)
    out["ratios"]["daqp_warm_over_plan_O3"] = ratio(anchor["daqp_warm"]["ns"], plan)
    out["ratios"]["daqp_best_over_plan_O3"] = ratio(anchor["daqp_best"]["ns"], plan)
    timing["-O3"]["plan"] = {"all": _stats(plan), **{k: _stats(plan, v) for k, v in masks.items()}}
    out["iterations_histogram"] = {
        "stateful": _histogram(c["stateful"]["iterations"]),
        "stateless": _histogram(c["stateless"]["iterations"]),
        "daqp_warm": _histogram(anchor["daqp_warm"]["iterations"]),
        "daqp_cold": _histogram(anchor["daqp_cold"]["iterations"]),
    }
    out["phases"] = {}
    for i, name in enumerate(PHASES):
        sel = phase == i
        if not sel.any():
            out["phases"][name] = {"steps": 0}
            continue
        out["phases"][name] = {
            "steps": int(sel.sum()),
            "solved_twice_steps": int((plans[sel] >= 2).sum()),
            "stateful_O3": _stats(per_step["-O3"], sel),
            "stateless_O3": _stats(cold["-O3"], sel),
            "daqp_warm": _stats(anchor["daqp_warm"]["ns"], sel),
            "daqp_cold": _stats(anchor["daqp_cold"]["ns"], sel),
            "iterations_median": float(np.median(c["stateful"]["iterations"][sel])),
            "iterations_max": int(c["stateful"]["iterations"][sel].max()),
            "stateless_iterations_median": float(np.median(c["stateless"]["iterations"][sel])),
            "joints_alone": _histogram(alone[sel]),
        }
    return out


# -- the acceptance ---------------------------------------------------------------------------


def acceptance(data: dict) -> list[dict]:
    """The speed targets, on ``-O3``: ``[{law, check, measured, bound, ok}]`` (times in ns).

    ``joint_mpci_qp``: the median over all steps ≤ 1 µs, over the steps with a limit active
    ≤ 5 µs, the maximum ≤ 25 µs, DAQP (C, warm) at least 5× slower on the same QPs (the ratio
    of the medians over all steps, and over the active steps). ``task_nik_qp``: the same bounds
    plus the NIK chain's own time over the same steps (its median, its median over the active
    steps, its maximum). The DAQP ratio is DAQP's solve against the plan's share of the step: the
    step's time less its torque's RNEA call (``task_nik_qp``: and its NIK chain), timed on the same
    inputs; DAQP is given the QP ready-made.
    """
    checks = []
    for law, d in data["laws"].items():
        t = d["timing"]["-O3"]
        task = "nik_preview" in t
        nik = t.get("nik_preview")
        extra = (
            {"all": nik["all"]["median_ns"], "active": nik["active"]["median_ns"], "max": nik["all"]["max_ns"]}
            if task
            else {"all": 0.0, "active": 0.0, "max": 0.0}
        )
        plus = " + the NIK chain's" if task else ""
        s = t["stateful"]

        def add(check, measured, bound, law=law):
            checks.append(
                {
                    "law": law,
                    "check": check,
                    "measured": measured,
                    "bound": bound,
                    "ok": None if measured is None else bool(measured <= bound),
                }
            )

        add(f"median, all steps [ns] (≤ 1 µs{plus})", s["all"]["median_ns"], BOUND_MEDIAN_NS + extra["all"])
        active = s["active"]["median_ns"] if s["active"] else None
        add(f"median, limit active [ns] (≤ 5 µs{plus})", active, BOUND_ACTIVE_NS + extra["active"])
        add(f"maximum [ns] (≤ 25 µs{plus})", s["all"]["max_ns"], BOUND_MAX_NS + extra["max"])
        key = "daqp_warm_over_plan_O3"
        for which in ("all", "active"):
            r = d["ratios"][key][which]
            measured = None if r is None else r["of_medians"]
            checks.append(
                {
                    "law": law,
                    "check": f"DAQP warm / the C's plan, median over {which} steps (≥ 5)",
                    "measured": measured,
                    "bound": BOUND_DAQP_RATIO,
                    "ok": None if measured is None else bool(measured >= BOUND_DAQP_RATIO),
                }
            )
    return checks


# -- everything -------------------------------------------------------------------------------


def _pin() -> int | None:
    """Run this process, and the harnesses it starts, on one CPU (the last this process may use).

    The C harness is a process of its own and DAQP runs in this one; on a machine shared with
    others, two CPUs can be loaded differently, and a ratio of two timings taken on different
    CPUs then measures that. Returns the CPU, or ``None`` where affinity cannot be set.
    """
    try:
        cpu = max(os.sched_getaffinity(0))
        os.sched_setaffinity(0, {cpu})
    except (AttributeError, OSError):
        return None
    return cpu


def run_bench(
    out: str | Path = "results",
    generated: str | Path = "generated",
    passes: int = PASSES,
    duration: float | None = None,
    log=print,
) -> dict:
    """Record, time and compare (see the module docstring); writes ``constrained_bench.json`` into ``out``."""
    t_all = time.perf_counter()
    cpu = _pin()
    ctx = ce.Context.build(generated)
    sequences = record_all(ctx, duration, log)
    data: dict = {
        "machine": _machine(),
        "passes": passes,
        "anchor_repeats": ANCHOR_REPEATS,
        "cpu": cpu,
        "daqp_version": anchors.DAQP_VERSION,
        "method": {
            "per_step": f"median over {passes} passes of each call's clock_gettime interval [ns]",
            "active": "the stateful struct's active bits non-zero after the step",
            "coupled": "the step called <prefix>_dynamics: the coupled problem with the torque rows was solved",
            "p99": "numpy.percentile(per-step times, 99)",
            "max_single_ns": "the largest single sample of any pass (interrupts included)",
        },
        "generated": {
            p.name: hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(Path(ctx.lib.folder).glob(f"{ctx.cfg.prefix}*.[ch]"))
        },
        "laws": {},
    }
    with tempfile.TemporaryDirectory() as tmp:
        for law in LAWS:
            data["laws"][law] = _law_figures(ctx, law, sequences[law], Path(tmp), passes, log)
        data["torque_bound"] = _law_figures(ctx, "joint_mpci_qp", sequences["torque-bound"], Path(tmp), passes, log)
    data["acceptance"] = acceptance(data)
    data["wall_s"] = time.perf_counter() - t_all
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    write_json(out / "constrained_bench.json", data)
    return data


# -- the docs table ---------------------------------------------------------------------------


def _ns(x: dict | None, key: str = "median_ns") -> str:
    return "—" if x is None else f"{x[key]:,.0f}"


_LABELS = {
    "joint_mpci_qp": {
        "stateful": "`joint_mpci_qp_step` (warm)",
        "stateless": "`joint_mpci_qp` (cold)",
        "unconstrained": "`joint_mpci`",
        "dynamics": "`dynamics` (M, h)",
        "rnea": "`rnea`",
    },
    "task_nik_qp": {
        "stateful": "`task_nik_qp_step` (warm)",
        "stateless": "`task_nik_qp` (cold)",
        "stateful_minus_nik": "`task_nik_qp_step` − NIK chain",
        "task_plan": "its plan alone: `joint_mpci_qp_step` on the NIK chain's preview",
        "unconstrained": "`task_nik`",
        "nik_preview": "NIK chain (`nik_preview`)",
    },
}
_BINS = ((0, 0), (1, 1), (2, 2), (3, 4), (5, 8), (9, 16), (17, 32), (33, 10**9))


def _binned(hist: dict) -> list[int]:
    return [sum(c for k, c in hist.items() if lo <= int(k) <= hi) for lo, hi in _BINS]


def _verdict(c: dict) -> str:
    if c["measured"] is None:
        return "no such steps"
    return "met" if c["ok"] else "**not met**"


def _ratios_cell(r: dict) -> str:
    return ", ".join("—" if r[w] is None else f"{r[w]['of_medians']:.1f}×" for w in ("all", "active"))


def table(data: dict) -> str:
    """The benchmark as Markdown: per-step times, anchors, phases, iterations, the acceptance."""
    m = data["machine"]
    laws = data["laws"]
    clock = laws["joint_mpci_qp"]["timing"]["-O3"]["clock"]["all"]["median_ns"]
    lines = [
        f"Machine: {m['cpu']}, {m['cores']} cores, {m['cc']}. A step's time is the median over {data['passes']} "
        f"passes; the clock's own cost (an empty interval, {clock:.0f} ns) is in every figure.",
        "",
        "Per-step time in C [ns] over the closed-loop steps:",
        "",
        "| law | function | -O | steps | median | p99 | max | median, limit active |",
        "|---|---|---|---:|---:|---:|---:|---:|",
    ]
    for law, d in laws.items():
        for key, label in _LABELS[law].items():
            for opt in OPTS if key in ("stateful", "stateless") else ("-O3",):
                f = d["timing"][opt][key]
                lines.append(
                    f"| `{law}` | {label} | {opt} | {f['all']['steps']} | {_ns(f['all'])} | "
                    f"{_ns(f['all'], 'p99_ns')} | {_ns(f['all'], 'max_ns')} | {_ns(f['active'])} |"
                )
    single = ", ".join(
        f"`{law}` {d['timing']['-O3']['stateful']['all']['max_single_ns'] / 1000:,.0f} µs" for law, d in laws.items()
    )
    lines += [
        "",
        f"The largest single sample of any pass (the stateful step at -O3, interrupts included): {single}.",
        "",
        "Anchors on the same QPs in the same run [ns] (DAQP's C at -O3, warm-started over each closed loop or "
        "cold; quadprog from Python). The ratios are of the medians over all steps and over the active steps: "
        "DAQP over the whole stateful law at -O3 (`task_nik_qp`: less its NIK chain, per step), and DAQP over "
        "the C's *plan*, the step (for `task_nik_qp`: its plan alone) less its torque's RNEA call, timed on "
        "the same inputs (DAQP is handed its QP ready-made); *best*: the faster of DAQP's two modes at each "
        "step. The C and DAQP are timed in the same rounds:",
        "",
        "| law | steps (active) | DAQP warm | DAQP warm, active | DAQP cold | DAQP cold, active | quadprog "
        "| DAQP warm / C | DAQP warm / C's plan | DAQP best / C's plan |",
        "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for law, d in laws.items():
        a = d["anchors"]
        suffix = "_minus_nik_O3" if law == "task_nik_qp" else "_O3"
        lines.append(
            f"| `{law}` | {d['steps']} ({d['active_steps']}) | {_ns(a['daqp_warm']['all'])} | "
            f"{_ns(a['daqp_warm']['active'])} | {_ns(a['daqp_cold']['all'])} | {_ns(a['daqp_cold']['active'])} | "
            f"{_ns(a['quadprog']['all'])} | {_ratios_cell(d['ratios']['daqp_warm_over_stateful' + suffix])} | "
            f"{_ratios_cell(d['ratios']['daqp_warm_over_plan_O3'])} | "
            f"{_ratios_cell(d['ratios']['daqp_best_over_plan_O3'])} |"
        )
    sets = [(f"`{law}`", d) for law, d in laws.items()]
    if "torque_bound" in data:
        sets.append(("`joint_mpci_qp`, torque-bound step (extra)", data["torque_bound"]))
    lines += [
        "",
        "Where the time goes, by the phases a step ran (-O3, warm) [ns]: *per-joint*, a joint's own rows were "
        "violated by the unconstrained plan and it was solved alone; *coupled*, the torque rows were then "
        "violated and every joint was solved together:",
        "",
        "| runs | phase | steps | median | max | iterations, median (max) | solved twice | DAQP warm, median |",
        "|---|---|---:|---:|---:|---|---:|---:|",
    ]
    for label, d in sets:
        for name in PHASES:
            ph = d["phases"][name]
            if not ph["steps"]:
                continue
            lines.append(
                f"| {label} | {name} | {ph['steps']} | {_ns(ph['stateful_O3'])} | {_ns(ph['stateful_O3'], 'max_ns')} "
                f"| {ph['iterations_median']:g} ({ph['iterations_max']}) | {ph['solved_twice_steps']} | "
                f"{_ns(ph['daqp_warm'])} |"
            )
    heads = " | ".join(f"{lo}" if lo == hi else (f"{lo}–{hi}" if hi < 10**9 else f"≥ {lo}") for lo, hi in _BINS)
    lines += [
        "",
        "Iterations per step (number of steps):",
        "",
        f"| runs | solver | {heads} |",
        "|---|---|" + "---:|" * len(_BINS),
    ]
    for label, d in sets:
        for key, solver in (
            ("stateful", "ours, warm"),
            ("stateless", "ours, cold"),
            ("daqp_warm", "DAQP, warm"),
            ("daqp_cold", "DAQP, cold"),
        ):
            counts = " | ".join(str(c) for c in _binned(d["iterations_histogram"][key]))
            lines.append(f"| {label} | {solver} | {counts} |")
    lines += ["", "The speed targets (-O3, the closed loops only):", ""]
    for c in data["acceptance"]:
        measured = "—" if c["measured"] is None else f"{c['measured']:,.1f}"
        lines.append(f"- `{c['law']}`, {c['check']}: {measured} against {c['bound']:,.1f}: {_verdict(c)}")
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    """``python -m mpci_codegen.experiments.constrained_bench [--out results] [--generated generated]``."""
    parser = argparse.ArgumentParser(
        prog="python -m mpci_codegen.experiments.constrained_bench", description=__doc__.split("\n")[0]
    )
    parser.add_argument("--out", default="results", help="output folder (default: results)")
    parser.add_argument("--generated", default="generated", help="generated C root (default: generated)")
    parser.add_argument("--passes", type=int, default=PASSES, help=f"timed passes (default: {PASSES})")
    args = parser.parse_args(argv)
    data = run_bench(args.out, args.generated, args.passes)
    print(table(data))
    print(f"{Path(args.out) / 'constrained_bench.json'} in {data['wall_s']:.1f} s")
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
