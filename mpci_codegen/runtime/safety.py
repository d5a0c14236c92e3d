"""Run-time safety of the stateful controllers: torque saturation, anti-windup, input checks.

The generated step functions (``templates/ctrl.c.in`` via :mod:`mpci_codegen.emit.stateful`)
and the Python controllers (:mod:`mpci_codegen.runtime.controllers`) apply the same rules, written
twice (C and NumPy) so that one checks the other:

* **Saturation.** After the law, ``τ_j`` is clamped to ``[−τmax_j, τmax_j]`` [N·m]
  (``safety.torque_limit``: the URDF effort limits by default, a list, or ``"none"``).
* **Anti-windup by conditional integration** (MPC-I laws, ``safety.anti_windup``, on
  by default). Where joint ``j`` was clamped and the step's increment of the integral
  pushes the torque further into the limit, ``(z_next_j − z_j) τ_j > 0`` (``z`` raises
  ``τ`` through ``w_I = w + κ z`` and the positive diagonal of ``M``), the integral keeps
  its value: ``z_next_j = z_j``. The step's torque is the clamped one either way.
* **Joint limits.** A measured ``q`` outside the URDF ``[lower, upper]``
  (``safety.joint_limits = "urdf"``) is reported (status bit ``MPCI_WARN_JOINT_LIMIT``,
  :class:`~mpci_codegen.errors.JointLimitWarning`, once as the joints leave their limits
  rather than at every step: :func:`warn_outside`); the torque is computed as usual: the arm
  is where it is, and refusing to control it would be worse.
* **Poses.** Every desired pose must be a rigid transform: ``max |RᵀR − I|`` and ``max
  |bottom row − [0 0 0 1]|`` at most ``safety.pose_tolerance`` (default 1e-6 for double,
  1e-5 for float) and ``det R > 0``. Otherwise the step is refused (``MPCI_ERR_BAD_POSE``,
  :class:`~mpci_codegen.errors.InputError`): zero torques, state unchanged.
"""

from __future__ import annotations

import warnings

import numpy as np

from ..errors import InputError, JointLimitWarning
from ..limits import Safety

__all__ = ["check_poses", "saturate", "outside_limits", "warn_outside"]


def _all_rigid(T: np.ndarray, tol: float) -> bool:
    """The test of :func:`check_poses` on plain floats (a third of NumPy's time for a few poses)."""
    r0, r1, r2, r3 = T.tolist()
    for c in range(0, len(r0), 4):
        a0, a1, a2 = r0[c], r1[c], r2[c]  # the columns a, b, c of R
        b0, b1, b2 = r0[c + 1], r1[c + 1], r2[c + 1]
        c0, c1, c2 = r0[c + 2], r1[c + 2], r2[c + 2]
        err = max(
            abs(a0 * a0 + a1 * a1 + a2 * a2 - 1.0),
            abs(b0 * b0 + b1 * b1 + b2 * b2 - 1.0),
            abs(c0 * c0 + c1 * c1 + c2 * c2 - 1.0),
            abs(a0 * b0 + a1 * b1 + a2 * b2),
            abs(a0 * c0 + a1 * c1 + a2 * c2),
            abs(b0 * c0 + b1 * c1 + b2 * c2),
            abs(r3[c]),
            abs(r3[c + 1]),
            abs(r3[c + 2]),
            abs(r3[c + 3] - 1.0),
        )
        det = a0 * (b1 * c2 - b2 * c1) + a1 * (b2 * c0 - b0 * c2) + a2 * (b0 * c1 - b1 * c0)
        if not (err <= tol and det > 0.0):
            return False
    return True


def check_poses(name: str, T: np.ndarray, tol: float) -> None:
    """Raise :class:`InputError` unless every 4×4 block of ``T`` (4 × 4k, finite) is a rigid transform."""
    if _all_rigid(T, tol):
        return
    k = T.shape[1] // 4
    blocks = T.reshape(4, k, 4).transpose(1, 0, 2)  # (k, 4, 4)
    R = blocks[:, :3, :3]
    gram = np.matmul(R.transpose(0, 2, 1), R) - np.eye(3)  # only on the error path: name the pose
    det = np.linalg.det(R)
    bottom = T[3] - np.tile([0.0, 0.0, 0.0, 1.0], k)
    for i in range(k):  # the first offending pose, named
        which = name if k == 1 else f"{name} pose {i + 1}"
        err = max(np.abs(gram[i]).max(), np.abs(bottom[4 * i : 4 * i + 4]).max())
        if not err <= tol:
            raise InputError(
                f"{which} is not a rigid transform: max |RᵀR − I| or |bottom row − [0 0 0 1]| is {err:.3g}, "
                f"the tolerance is {tol:g} (safety.pose_tolerance)"
            )
        if not det[i] > 0:
            raise InputError(f"{which} has det R = {det[i]:.3g}: a reflection, not a rotation")
    worst = max(np.abs(gram).max(), np.abs(bottom).max())  # at the tolerance, rounded either side
    raise InputError(
        f"{name} is not a rigid transform: max |RᵀR − I| or |bottom row − [0 0 0 1]| is {worst:.3g}, "
        f"at the tolerance {tol:g} (safety.pose_tolerance)"
    )


def outside_limits(q: np.ndarray, safety: Safety) -> list[int]:
    """The joints whose measured position is outside ``[q_min, q_max]``."""
    return np.flatnonzero(~((safety.q_min <= q) & (q <= safety.q_max))).tolist()


def saturate(tau: np.ndarray, z: np.ndarray | None, z_next: np.ndarray | None, safety: Safety, robot=None):
    """Clamp ``τ`` and apply conditional integration: ``(τ, z_next, saturated joints)``.

    ``robot``: what the robot adds to the command itself (``[output] gravity = "excluded"``) [N·m]:
    the clamp is on ``τ + robot``, the torque the motors produce; ``None``: none.
    """
    raw = np.asarray(tau, dtype=float)
    extra = 0.0 if robot is None else np.asarray(robot, dtype=float)
    raw = raw + extra
    hit = (raw > safety.tau_max) | (raw < -safety.tau_max)
    if not hit.any():
        return raw - extra, z_next, []
    tau = np.clip(raw, -safety.tau_max, safety.tau_max) - extra
    if z_next is not None and safety.anti_windup:
        z_next = np.where(hit & ((z_next - z) * raw > 0), z, z_next)
    return tau, z_next, np.flatnonzero(hit).tolist()


def warn_outside(joints: list[int], before: list[int], q, what: str, stacklevel: int) -> list[int]:
    """A :class:`~mpci_codegen.errors.JointLimitWarning` when the set of joints (0-based) outside changes.

    Warned as joints leave their limits (or the set outside changes), not at every step it
    stays the same: a long run beyond a limit would print one line per period. The message
    names the joints, their ``q`` [rad] and ends with ``what`` (the limits, and what the law
    does there); it is built only when warned. Returns ``joints``, the next step's ``before``.
    """
    if joints and joints != before:
        names = ", ".join(str(j + 1) for j in joints)
        warnings.warn(
            f"joint(s) {names} outside {what} (q = {np.asarray(q, dtype=float)[joints]} rad; "
            "not repeated while the same joints stay outside)",
            JointLimitWarning,
            stacklevel=stacklevel + 1,
        )
    return joints
