"""The constrained laws' timing: the generated C over recorded closed-loop steps, with DAQP and quadprog beside it.

:mod:`mpci_codegen.experiments.constrained_bench` records the closed loops (the :class:`Sequence`
of each, the steps' inputs and what the stateful C controller held before and after) and hands
them to :func:`time_laws`, which:

1. **Times in C.** A harness (``templates/bench/bench_qp.c.in``), compiled with the generated
   folder's sources at ``-O2`` and ``-O3`` (the project's compiler and flags, ``-std=c99``, as
   :mod:`mpci_codegen.check.bench`), replays each recorded sequence: through the stateful
   ``_step`` from ``_init`` and ``_set_limits`` (so the warm start is the one the closed loop
   had), through the stateless law (given the ``z`` that makes its ``z⁺`` the stateful step's:
   the same QP, solved without a warm start), and through the unconstrained law (``joint_mpci``,
   ``task_nik``), the NIK chain (``nik_preview``), ``dynamics`` and ``rnea`` on the same inputs.
   Every call is timed alone with ``clock_gettime(CLOCK_MONOTONIC)``; one untimed pass, then
   :data:`PASSES` passes, in :data:`ROUNDS` rounds of ``-O2``, ``-O3`` and the anchors (2.) so
   that all see the machine's load alike: a ratio of two figures timed minutes apart on a
   shared machine drifts. The whole run is pinned to one CPU (:func:`pin`), the harness's
   process and DAQP's alike. **A step's time is the median over the passes** (the minimum and
   the largest single sample are kept besides). The clock's own cost (an empty interval, about
   20 ns here) is in every figure, not subtracted. The caches are warm: the sequence runs back
   to back, unlike a controller called every 25 ms.
2. **Anchors on the same QPs, in the same run.** Each step's QP is built by
   :meth:`~mpci_codegen.check.plan_reference.ConstrainedReference.problem` from the step's
   inputs, the joint preview the C used (for the task law, the generated ``nik_preview``) and
   the ``z⁺`` the stateful step produced (``ctrl.z`` after it), and timed with
   :func:`~mpci_codegen.check.anchors.time_daqp` (DAQP's C, warm-started over each sequence,
   and cold; :data:`ANCHOR_REPEATS` passes, a share in every round, a step's time the median
   over all of them) and :func:`~mpci_codegen.check.anchors.time_quadprog` (from Python, once).
   The ratio to DAQP is taken against the C's plan: the step less its torque's RNEA call; for
   ``task_nik_qp`` the step of its plan timed alone (the harness's function 7: the joint law's
   step on the NIK chain's preview, which is the computation the task step makes after it).
3. **Phases.** A third build counts the calls of ``<prefix>_dynamics``, which the law makes
   only when the torque rows are violated at the per-joint plan and it solves the coupled
   problem, and of ``<prefix>_rnea`` (two per plan: a step that solved its plan twice makes
   four); whether the per-joint phase ran is read from the QP (the unconstrained optimum
   violates some joint's own rows). Each step is one of: ``unconstrained`` (no phase),
   ``per-joint`` only, ``coupled`` only, ``per-joint + coupled``.

The constrained laws' speed targets are checked on ``-O3`` (:func:`acceptance`). No test asserts a time.
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

import numpy as np

from . import anchors
from .bench import machine
from .qp_harness import FUNCTIONS, PASSES, PHASES, Sequence, build_harness, phases_of, qps_of, replay

__all__ = [
    "PASSES",
    "ROUNDS",
    "ANCHOR_REPEATS",
    "OPTS",
    "FUNCTIONS",
    "PHASES",
    "Sequence",
    "build_harness",
    "replay",
    "qps_of",
    "phases_of",
    "law_figures",
    "time_laws",
    "acceptance",
    "pin",
]

#: The passes are run in this many rounds, each of -O2, -O3, then the DAQP anchors.
ROUNDS = 5
#: DAQP's passes over every sequence, split over the rounds.
ANCHOR_REPEATS = 25
OPTS = ("-O2", "-O3")
#: The speed targets of joint_mpci_qp [ns]; task_nik_qp: the NIK chain's time plus these.
BOUND_MEDIAN_NS, BOUND_ACTIVE_NS, BOUND_MAX_NS, BOUND_DAQP_RATIO = 1000.0, 5000.0, 25000.0, 5.0
#: The largest step's target with the rate limits: 0.4× the 25.3 µs of the bench before them [ns].
BOUND_LARGEST_NS = 0.4 * 25300.0
_DAQP_MODES = {"daqp_warm": {}, "daqp_cold": {"warm": False}, "daqp_warm_O2": {"opt": "-O2"}}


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


def _timed_rounds(folder: Path, sequences: list[Sequence], parts: list, build: Path, passes: int) -> tuple:
    """The C at -O2 and -O3 and DAQP in each of its modes, in :data:`ROUNDS` rounds; quadprog once.

    In each round the C then DAQP on the same QPs, so that the C and its anchor see the machine's
    load alike and their ratio does not drift. Returns ``(runs by -O, DAQP's samples by mode and
    round, quadprog's)``.
    """
    exes = {opt: build_harness(folder, build, opt) for opt in OPTS}
    runs: dict = {}
    samples: dict = {k: [] for k in _DAQP_MODES}
    quadprog = [anchors.time_quadprog(part, repeats=11) for part in parts]
    rounds = min(ROUNDS, passes)
    per_round = [len(x) for x in np.array_split(np.arange(passes), rounds)]
    anchor_round = [len(x) for x in np.array_split(np.arange(ANCHOR_REPEATS), rounds)]
    for count, repeats in zip(per_round, anchor_round, strict=True):
        for opt, exe in exes.items():
            r = replay(exe, sequences, count, build)
            if opt in runs:
                r["ns"] = np.concatenate([runs[opt]["ns"], r["ns"]])
            runs[opt] = r
        for name, kw in _DAQP_MODES.items():
            samples[name].append([anchors.time_daqp(part, repeats=repeats, **kw) for part in parts])
    return runs, samples, quadprog


def _agreement(runs: dict, sequences: list[Sequence], task: bool) -> dict:
    """The harness replays the Python run exactly (the same inputs, the same code); -O2 equals -O3."""
    rec = {k: np.concatenate([s.rows[k] for s in sequences]) for k in sequences[0].rows}
    c = runs["-O3"]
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
    return agreement


def _anchor_times(samples: dict, quadprog: list) -> dict:
    """The anchors' figures per step: DAQP's modes, quadprog, and DAQP's best.

    Per DAQP mode: a step's time over every pass of every round (the median of the pooled
    passes), the minimum, and the last round's iterations, exit flags and solutions.
    """
    anchor: dict = {}
    for name, rounds_of_parts in samples.items():
        per_round = [np.concatenate([t["ns_passes"] for t in timed], axis=-1) for timed in rounds_of_parts]
        passes_ns = np.concatenate(per_round, axis=0)
        last = rounds_of_parts[-1]
        anchor[name] = {
            "ns": np.median(passes_ns, axis=0),
            "ns_min": passes_ns.min(axis=0),
            **{f: np.concatenate([t[f] for t in last]) for f in ("iterations", "exitflag", "x")},
        }
    anchor["quadprog"] = {f: np.concatenate([t[f] for t in quadprog]) for f in ("ns", "ns_min")}
    # the faster of DAQP's two modes at each step (its warm mode skips the unconstrained check)
    anchor["daqp_best"] = {"ns": np.minimum(anchor["daqp_warm"]["ns"], anchor["daqp_cold"]["ns"])}
    return anchor


def _steps(sequences: list[Sequence], c: dict, phase: np.ndarray, plans: np.ndarray) -> dict:
    """The steps' counts (active, coupled, solved twice, relaxed), in all and per sequence."""
    active = c["stateful"]["active"] != 0
    out: dict = {
        "steps": len(phase),
        "active_steps": int(active.sum()),
        "coupled_steps": int((phase >= 2).sum()),
        "solved_twice_steps": int((plans >= 2).sum()),
        "relaxed_steps": int((c["stateful"]["relaxed"] != 0).sum()),
        "sequences": [],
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
    return out


def _timing(runs: dict, masks: dict, task: bool) -> dict:
    """Each function's figures per -O (the task law: also the step less its NIK chain, per step)."""
    names = {"stateful": 0, "stateless": 1, "unconstrained": 2, "dynamics": 4, "rnea": 5, "clock": 6}
    if task:
        names["nik_preview"] = 3
        names["task_plan"] = 7
    timing = {}
    for opt, r in runs.items():
        timing[opt] = {name: _function_figures(r["ns"][:, :, i], masks) for name, i in names.items()}
        if task:
            qp_part = np.median(r["ns"][:, :, 0], axis=0) - np.median(r["ns"][:, :, 3], axis=0)
            timing[opt]["stateful_minus_nik"] = {
                "all": _stats(qp_part),
                **{k: _stats(qp_part, v) for k, v in masks.items()},
            }
    return timing


def _ratios(anchor: dict, runs: dict, active: np.ndarray, task: bool) -> tuple[dict, np.ndarray]:
    """DAQP's times over the C's, over all steps and the active ones; and the C's plan per step [ns].

    The plan alone: the step less the torque's RNEA call timed on the same inputs, against
    DAQP's solve alone. For the task law the step is its plan timed alone (the joint law's step
    on the NIK chain's preview, function 7), not the task step less the chain's time: the
    difference of two medians of a microsecond each would carry both their noises.
    """
    per_step = {opt: np.median(r["ns"][:, :, 0], axis=0) for opt, r in runs.items()}
    ns3 = runs["-O3"]["ns"]
    cold = np.median(ns3[:, :, 1], axis=0)

    def ratio(num, den):
        return {"all": _ratio(num, den), "active": _ratio(num, den, active)}

    warm, best = anchor["daqp_warm"]["ns"], anchor["daqp_best"]["ns"]
    out = {
        "daqp_warm_over_stateful_O3": ratio(warm, per_step["-O3"]),
        "daqp_warm_O2_over_stateful_O2": ratio(anchor["daqp_warm_O2"]["ns"], per_step["-O2"]),
        "daqp_cold_over_stateless_O3": ratio(anchor["daqp_cold"]["ns"], cold),
        "daqp_best_over_stateful_O3": ratio(best, per_step["-O3"]),
    }
    if task:
        c_qp = per_step["-O3"] - np.median(ns3[:, :, 3], axis=0)
        out["daqp_warm_over_stateful_minus_nik_O3"] = ratio(warm, c_qp)
        out["daqp_best_over_stateful_minus_nik_O3"] = ratio(best, c_qp)
    planned = np.median(ns3[:, :, 7], axis=0) if task else per_step["-O3"]
    plan = planned - np.median(ns3[:, :, 5], axis=0)
    out["daqp_warm_over_plan_O3"] = ratio(warm, plan)
    out["daqp_best_over_plan_O3"] = ratio(best, plan)
    return out, plan


def _phases(runs: dict, anchor: dict, phase: np.ndarray, plans: np.ndarray, alone: np.ndarray) -> dict:
    """Per phase of :data:`PHASES`: its steps' times (ours at -O3, DAQP's), iterations and joints alone."""
    c = runs["-O3"]
    stateful, stateless = np.median(c["ns"][:, :, 0], axis=0), np.median(c["ns"][:, :, 1], axis=0)
    out = {}
    for i, name in enumerate(PHASES):
        sel = phase == i
        if not sel.any():
            out[name] = {"steps": 0}
            continue
        out[name] = {
            "steps": int(sel.sum()),
            "solved_twice_steps": int((plans[sel] >= 2).sum()),
            "stateful_O3": _stats(stateful, sel),
            "stateless_O3": _stats(stateless, sel),
            "daqp_warm": _stats(anchor["daqp_warm"]["ns"], sel),
            "daqp_cold": _stats(anchor["daqp_cold"]["ns"], sel),
            "iterations_median": float(np.median(c["stateful"]["iterations"][sel])),
            "iterations_max": int(c["stateful"]["iterations"][sel].max()),
            "stateless_iterations_median": float(np.median(c["stateless"]["iterations"][sel])),
            "joints_alone": _histogram(alone[sel]),
        }
    return out


def law_figures(lib, cref, law: str, sequences: list[Sequence], build: Path, passes: int, log=print) -> dict:
    """Everything measured of one law over ``sequences``: times, anchors, phases, iterations, agreement.

    ``lib``: the generated double build (a :class:`~mpci_codegen.runtime.library.GeneratedLibrary`);
    ``cref``: its :class:`~mpci_codegen.check.plan_reference.ConstrainedReference`, which builds the QPs.
    """
    folder = lib.folder
    task = sequences[0].task
    qps = [qp for s in sequences for qp in qps_of(lib, cref, s)]
    log(f"{law}: {len(qps)} QPs built")
    starts = np.cumsum([0] + [x.steps for x in sequences])[:-1]
    parts = [qps[start : start + s.steps] for s, start in zip(sequences, starts, strict=True)]
    runs, samples, quadprog = _timed_rounds(folder, sequences, parts, build, passes)
    log(f"{law}: C and DAQP timed in {min(ROUNDS, passes)} rounds ({passes} and {ANCHOR_REPEATS} passes)")
    counted = replay(build_harness(folder, build, "-O2", count=True), sequences, 1, build)
    c = runs["-O3"]
    agreement = _agreement(runs, sequences, task)
    anchor = _anchor_times(samples, quadprog)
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
    out = _steps(sequences, c, phase, plans)
    out["agreement"] = agreement
    out["timing"] = _timing(runs, masks, task)
    out["anchors"] = {
        name: {"all": _stats(a["ns"]), **{k: _stats(a["ns"], v) for k, v in masks.items()}}
        for name, a in anchor.items()
    }
    out["ratios"], plan = _ratios(anchor, runs, active, task)
    out["timing"]["-O3"]["plan"] = {"all": _stats(plan), **{k: _stats(plan, v) for k, v in masks.items()}}
    out["iterations_histogram"] = {
        "stateful": _histogram(c["stateful"]["iterations"]),
        "stateless": _histogram(c["stateless"]["iterations"]),
        "daqp_warm": _histogram(anchor["daqp_warm"]["iterations"]),
        "daqp_cold": _histogram(anchor["daqp_cold"]["iterations"]),
    }
    out["phases"] = _phases(runs, anchor, phase, plans, alone)
    return out


# -- the acceptance ---------------------------------------------------------------------------


def acceptance(data: dict) -> list[dict]:
    """The speed targets, on ``-O3``: ``[{law, check, measured, bound, ok}]`` (times in ns).

    ``joint_mpci_qp``: the median over all steps ≤ 1 µs, over the steps with a limit active
    ≤ 5 µs, the maximum ≤ 25 µs and, with the rate limits, ≤ 0.4 × 25.3 µs (the bench's before
    them), DAQP (C, warm) at least 5× slower on the same QPs (the ratio of the medians over all
    steps, over the active steps, and of the largest steps); the torque-bound runs
    (``joint_mpci_qp, torque-bound``) the last two. ``task_nik_qp``: the same bounds
    plus the NIK chain's own time over the same steps (its median, its median over the active
    steps, its maximum). The DAQP ratio is DAQP's solve against the plan's share of the step: the
    step's time less its torque's RNEA call (``task_nik_qp``: and its NIK chain), timed on the same
    inputs; DAQP is given the QP ready-made.
    """
    checks = []
    sets = list(data["laws"].items())
    if "torque_bound" in data:
        sets.append(("joint_mpci_qp, torque-bound", data["torque_bound"]))
    for law, d in sets:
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

        if d is not data.get("torque_bound"):  # the closed loops' own bounds
            add(f"median, all steps [ns] (≤ 1 µs{plus})", s["all"]["median_ns"], BOUND_MEDIAN_NS + extra["all"])
            active = s["active"]["median_ns"] if s["active"] else None
            add(f"median, limit active [ns] (≤ 5 µs{plus})", active, BOUND_ACTIVE_NS + extra["active"])
            add(f"maximum [ns] (≤ 25 µs{plus})", s["all"]["max_ns"], BOUND_MAX_NS + extra["max"])
        add(f"largest step [ns] (≤ 0.4 × 25.3 µs{plus})", s["all"]["max_ns"], BOUND_LARGEST_NS + extra["max"])
        checks.extend(_daqp_checks(law, d, task))
    return checks


def _daqp_checks(law: str, d: dict, task: bool) -> list[dict]:
    """DAQP warm over the C's plan ≥ 5: the medians over all and over the active steps, and the largest steps."""
    plan = d["timing"]["-O3"]["task_plan" if task else "plan"]["all"]["max_ns"]
    largest = d["anchors"]["daqp_warm"]["all"]["max_ns"] / plan
    out = []
    for which in ("all", "active", "largest"):
        if which == "largest":
            measured, what = largest, "the largest step of each"
        else:
            r = d["ratios"]["daqp_warm_over_plan_O3"][which]
            measured, what = (None if r is None else r["of_medians"]), f"median over {which} steps"
        ok = None if measured is None else bool(measured >= BOUND_DAQP_RATIO)
        out.append(
            {"law": law, "check": f"DAQP warm / the C's plan, {what} (≥ 5)", "measured": measured,
             "bound": BOUND_DAQP_RATIO, "ok": ok}
        )  # fmt: skip
    return out


# -- everything -------------------------------------------------------------------------------


def pin() -> int | None:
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


def time_laws(lib, cref, sequences: dict, passes: int = PASSES, log=print) -> dict:
    """:func:`law_figures` of every law's sequences, with the machine and :func:`acceptance`.

    ``sequences``: ``{law: [Sequence]}``; under ``"torque-bound"``, extra runs of ``joint_mpci_qp``
    (the JSON's ``torque_bound``, in the acceptance under ``joint_mpci_qp, torque-bound``).
    """
    data: dict = {
        "machine": machine(),
        "passes": passes,
        "anchor_repeats": ANCHOR_REPEATS,
        "daqp_version": anchors.DAQP_VERSION,
        "method": {
            "per_step": f"median over {passes} passes of each call's clock_gettime interval [ns]",
            "active": "the stateful struct's active bits non-zero after the step",
            "coupled": "the step called <prefix>_dynamics: the coupled problem with the torque rows was solved",
            "p99": "numpy.percentile(per-step times, 99)",
            "max_single_ns": "the largest single sample of any pass (interrupts included)",
        },
        "laws": {},
    }
    with tempfile.TemporaryDirectory() as tmp:
        for law, seqs in sequences.items():
            if law != "torque-bound":
                data["laws"][law] = law_figures(lib, cref, law, seqs, Path(tmp), passes, log)
        if "torque-bound" in sequences:
            bound = sequences["torque-bound"]
            data["torque_bound"] = law_figures(lib, cref, "joint_mpci_qp", bound, Path(tmp), passes, log)
    data["acceptance"] = acceptance(data)
    return data
