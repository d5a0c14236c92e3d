"""The figures of a constrained closed loop (:mod:`.constrained_runs`) and the targets they are held to.

Per run (:func:`metrics`): the largest overshoot of each kind of limit (speed at the physics rate,
the measured and the planned acceleration, torque, position in percent of the range), the
steps beyond each limit by more than :data:`VIOLATION_PCT`, the steps with a limit active in
the plan by kind, the relaxed steps, the iterations, the final error; the targets'
checks (:func:`acceptance`).
"""

from __future__ import annotations

import numpy as np
from mpci_codegen.sim.metrics import exp_coords

from mpci_codegen.limit_kinds import LIMIT_KINDS
from mpci_codegen.limits import PlanLimits

from .paper import in_order

__all__ = ["KINDS", "VIOLATION_PCT", "ratios", "exceeded", "metrics", "acceptance"]

#: The kinds of limit these scenarios set, in the order of the figures' rows (of
#: :data:`~mpci_codegen.limit_kinds.LIMIT_KINDS`; the rate limits are the real loop's, ``experiments/real_loop.py``).
KINDS = tuple(k.name for k in LIMIT_KINDS if k.name not in ("jerk", "torque_rate"))
#: An overshoot above this [%] counts as a violation (the target on the nominal plant).
VIOLATION_PCT = 1.0
#: The targets: nominal, every kind ≤ 1 %; mismatch, velocity ≤ 3 %; fast J and step ≤ 0.05°.
ACCEPT_NOMINAL_PCT, ACCEPT_MISMATCH_VELOCITY_PCT, ACCEPT_FINAL_DEG = 1.0, 3.0, 0.05
_AT_LIMIT = 1e-9  # relative: a torque this close to τ_max is at its limit
#: The scenarios and plants of the targets, in order.
SCENARIOS = ("fast J", "step", "joint stop", "fast F")
PLANTS = ("nominal", "mismatch")


# -- the metrics ------------------------------------------------------------------------------


def _pct(ratio: np.ndarray) -> float | None:
    """The largest ``ratio − 1`` in percent; ``None`` where the limit is none (every ratio 0 of inf)."""
    finite = ratio[np.isfinite(ratio)]
    return None if finite.size == 0 else float(100.0 * (finite.max() - 1.0))


def _ratio(x: np.ndarray, limit: np.ndarray) -> np.ndarray:
    """``|x| / limit`` per sample and joint, NaN where the limit is none."""
    with np.errstate(divide="ignore", invalid="ignore"):
        r = np.abs(x) / limit
    return np.where(np.isfinite(limit), r, np.nan)


def ratios(trace: dict, limits: PlanLimits) -> dict[str, np.ndarray]:
    """Per control step and joint, each measured quantity over its limit (1 = at the limit).

    ``velocity``: the peak speed over the period (physics rate); ``acceleration``: measured, the
    plant's velocity differenced at the control rate; ``plan_acceleration``: the plan's ``w_1``;
    ``torque``: the controller's output; ``position``: the excursion beyond the nearer limit
    over the period, in fractions of the range ``q_max − q_min`` (0 = at the limit).
    """
    q_min, q_max, v_max, a_max, tau_max = (getattr(limits, c) for c in ("q_min", "q_max", "v_max", "a_max", "tau_max"))
    measured_acc = np.diff(trace["dq"], axis=0) / trace["dt"]
    beyond = np.maximum(trace["peak_q"] - q_max, q_min - trace["trough_q"])
    span = q_max - q_min
    return {
        "velocity": _ratio(trace["peak_speed"], v_max),
        "acceleration": _ratio(measured_acc, a_max),
        "plan_acceleration": _ratio(trace["plan_acceleration"], a_max),
        "torque": _ratio(trace["tau"], tau_max),
        "position": np.where(np.isfinite(span), beyond / span, np.nan),
        "beyond_rad": beyond,
    }


def _over(r: np.ndarray, threshold: float) -> np.ndarray:
    """Per step: some joint's ratio above ``threshold`` (NaN is never above)."""
    return np.any(np.nan_to_num(r, nan=-np.inf) > threshold, axis=1)


def exceeded(trace: dict, limits: PlanLimits) -> dict[str, np.ndarray]:
    """Per step and kind: exceeded by more than :data:`VIOLATION_PCT` (torque: clipped by the safety rules)."""
    r = ratios(trace, limits)
    over = 1.0 + VIOLATION_PCT / 100.0
    return {
        "position": _over(r["position"], VIOLATION_PCT / 100.0),
        "velocity": _over(r["velocity"], over),
        "acceleration": _over(r["acceleration"], over),
        "torque": _over(r["torque"], over) | trace["clipped"],
    }


def _task_errors(trace: dict) -> dict:
    T, T_d = trace["T"], trace["T_d"]
    pos = 1000.0 * np.linalg.norm(T_d[:, :3, 3] - T[:, :3, 3], axis=1)
    rel = np.einsum("kji,kjl->kil", T_d[:, :3, :3], T[:, :3, :3])  # R_dᵀ R
    rot = np.degrees(np.arccos(np.clip((np.trace(rel, axis1=1, axis2=2) - 1.0) / 2.0, -1.0, 1.0)))
    s_d, s = np.array([exp_coords(x) for x in T_d]), np.array([exp_coords(x) for x in T])
    return {
        "position_error_mm": {"max": float(pos.max()), "final": float(pos[-1])},
        "rotation_error_deg": {"max": float(rot.max()), "final": float(rot[-1])},
        "E_a_max": float(np.max(np.sum((s_d[:, :3] - s[:, :3]) ** 2, axis=1))),
        "E_p_max": float(np.max(np.sum((s_d[:, 3:] - s[:, 3:]) ** 2, axis=1))),
    }


def metrics(trace: dict, limits: PlanLimits, scenario) -> dict:
    """The figures of one run (see the module docstring); JSON values."""
    r = ratios(trace, limits)
    over = exceeded(trace, limits)
    q_min, q_max, tau_max = limits.q_min, limits.q_max, limits.tau_max
    reports = trace["plan"]  # a constrained law: it reports its plan
    beyond = float(np.max(r["beyond_rad"]))
    position = r["position"][np.isfinite(r["position"])]
    out = {
        "overshoot_pct": {
            "velocity": _pct(r["velocity"]),
            "acceleration_measured": _pct(r["acceleration"]),
            "acceleration_plan": _pct(r["plan_acceleration"]) if reports else None,
            "torque": _pct(r["torque"]),
            "position_of_range": float(100.0 * position.max()) if position.size else None,
        },
        "position_beyond_deg": float(np.degrees(beyond)),
        "steps": int(len(trace["tau"])),
        "steps_over_1pct": {k: int(v.sum()) for k, v in over.items()},
        "torque_at_limit_steps": int(np.any(np.abs(trace["tau"]) >= tau_max * (1.0 - _AT_LIMIT), axis=1).sum()),
        "compute_median_us": float(np.median(trace["compute"]) * 1e6),
    }
    if reports:
        active = trace["active"]
        hist = np.bincount(trace["iterations"])
        out.update(
            active_steps=int(np.count_nonzero(active)),
            active_steps_by_kind={k.name: int(np.count_nonzero(active & k.bit)) for k in LIMIT_KINDS},
            limited_steps=int(np.any(trace["limited"], axis=1).sum()),
            relaxed_steps=int(np.sum(trace["relaxed"])),
            iterations_max=int(trace["iterations"].max()),
            iterations_histogram={str(i): int(c) for i, c in enumerate(hist) if c},
        )
    if trace["kind"] == "joint":
        target = np.clip(scenario.at(trace["duration"]), q_min, q_max)  # the reachable target
        err = np.degrees(trace["q"][-1] - target)
        out["final_error_deg"] = err.tolist()
        out["final_error_max_deg"] = float(np.abs(err).max())
    else:
        out.update(_task_errors(trace))
    return out


# -- the targets -----------------------------------------------------------------------------


def acceptance(runs: dict) -> list[dict]:
    """The targets' checks on the constrained law: ``[{check, scenario, plant, measured, bound, ok}]``.

    Nominal plant: no velocity, acceleration (measured), torque or position limit exceeded by
    more than 1 %. Mismatch plant: velocity within 3 %, the other overshoots stated with no
    bound. Fast J and step: within 0.05° of the reachable target on every joint at 10 s.
    """
    checks = []

    def add(check, sname, pname, measured, bound):
        ok = None if bound is None or measured is None else bool(measured <= bound)
        checks.append(
            {"check": check, "scenario": sname, "plant": pname, "measured": measured, "bound": bound, "ok": ok}
        )

    for sname in in_order(runs, SCENARIOS):
        for pname in in_order(runs[sname], PLANTS):
            f = runs[sname][pname]["constrained"]
            o = f["overshoot_pct"]
            nominal = pname == "nominal"
            for key, label in (
                ("velocity", "velocity over v_max [%]"),
                ("acceleration_measured", "measured acceleration over a_max [%]"),
                ("torque", "torque over tau_max [%]"),
                ("position_of_range", "position beyond q limits [% of range]"),
            ):
                if nominal:
                    bound = ACCEPT_NOMINAL_PCT
                else:
                    bound = ACCEPT_MISMATCH_VELOCITY_PCT if key == "velocity" else None
                add(label, sname, pname, o[key], bound)
            if sname in ("fast J", "step"):
                add("final error, every joint [deg]", sname, pname, f["final_error_max_deg"], ACCEPT_FINAL_DEG)
    return checks
