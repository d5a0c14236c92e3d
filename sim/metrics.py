"""Metrics of a closed-loop trace, as the paper reports them (Section IV).

Joint space: per-joint final and largest error ``θd − θ`` [deg]. Task space: the rotation
and translation errors of eqs (79)-(80), ``E_a = ‖S_ad − S_ac‖²`` and
``E_p = ‖S_pd − S_pc‖²`` with ``S = log(T)`` the exponential coordinates ``[ω; v]`` of the
desired and actual poses in the base frame (squared norms, rad² and m²); the conversion
error of (69), the same two quantities between ``fk(θd)`` and the desired pose it was
converted from; torque maximum and RMS [N·m]; saturated periods; compute time [s].
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from .closed_loop import Trace

__all__ = ["exp_coords", "task_errors", "conversion_errors", "joint_metrics", "task_metrics", "objective_values"]


def exp_coords(T: np.ndarray) -> np.ndarray:
    """``S = [ω; v]`` of a pose (4×4), Section II-B."""
    log = pin.log6(pin.SE3(T))
    return np.r_[log.angular, log.linear]


def _errors(T_a, T_b):
    a, b = np.array([exp_coords(T) for T in T_a]), np.array([exp_coords(T) for T in T_b])
    return np.sum((a[:, :3] - b[:, :3]) ** 2, axis=1), np.sum((a[:, 3:] - b[:, 3:]) ** 2, axis=1)


def task_errors(trace: Trace) -> tuple[np.ndarray, np.ndarray]:
    """``E_a`` [rad²] and ``E_p`` [m²] of (79)-(80) at every sample."""
    return _errors(trace.T_d, trace.T)


def conversion_errors(trace: Trace, fk) -> tuple[np.ndarray, np.ndarray]:
    """The conversion error of the task laws, in the form of (79)-(80).

    NIK: ``fk(θd(k+1))`` (its ``qd_next``) against ``T_d(k+1)``; IK: ``fk(θd(k))`` against
    ``T_d(k)``. ``fk`` maps a joint vector to a 4×4 pose.
    """
    k = len(trace.qd_next)
    if trace.law == "task_nik":
        desired = [trace.previews[i][:, :4] for i in range(k)]
    else:
        desired = list(trace.T_d[:k])
    return _errors(desired, [fk(q) for q in trace.qd_next])


def _stats(x) -> dict:
    return {"max": float(np.max(x)), "rms": float(np.sqrt(np.mean(np.square(x))))}


def _common(trace: Trace) -> dict:
    return {
        "torque_max": np.max(np.abs(trace.tau), axis=0).tolist(),
        "torque_rms": np.sqrt(np.mean(np.square(trace.tau), axis=0)).tolist(),
        "saturated_periods": int(trace.saturated),
        "compute_median_us": float(np.median(trace.compute) * 1e6),
    }


def joint_metrics(trace: Trace, scenario) -> dict:
    """Final (at the end of the run) and largest joint errors [deg], torques, saturation."""
    err = np.degrees(np.array([scenario.at(t) for t in trace.t]) - trace.q)
    return {
        "final_error_deg": err[-1].tolist(),
        "max_error_deg": np.max(np.abs(err), axis=0).tolist(),
        **_common(trace),
    }


def task_metrics(trace: Trace, fk) -> dict:
    """``E_a``, ``E_p`` and conversion error (max and RMS), torques, saturation, IK misses."""
    e_a, e_p = task_errors(trace)
    c_a, c_p = conversion_errors(trace, fk)
    return {
        "E_a": _stats(e_a),
        "E_p": _stats(e_p),
        "conversion_a": _stats(c_a),
        "conversion_p": _stats(c_p),
        "conversion_a_norm_max": float(np.sqrt(np.max(c_a))),
        "conversion_p_norm_max": float(np.sqrt(np.max(c_p))),
        "unreachable": int(trace.unreachable),
        **_common(trace),
    }


def objective_values(trace: Trace, reference) -> np.ndarray:
    """The law's objective (21) at every step (joint laws), from the reference's matrices."""
    mpci = trace.law == "joint_mpci"
    return np.array(
        [
            reference.objective(trace.q[k], trace.dq[k], trace.previews[k], trace.z[k] if mpci else None)
            for k in range(len(trace.tau))
        ]
    )
