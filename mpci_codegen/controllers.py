"""Stateful controllers over a law backend: the generated C or the NumPy reference.

A backend is any object with the pure law functions (``joint_mpc``, ``joint_mpci``):
:class:`~mpci_codegen.runtime.GeneratedLibrary` or
:class:`~mpci_codegen.reference.Reference`. The controller keeps the state between
steps (the integral ``z`` for MPC-I), so both backends are driven the same way::

    ctrl = JointMPCI(backend)
    ctrl.reset()                                  # z = 0
    tau = ctrl.step(q, dq, qd_now, qd_preview)    # every Δt
"""

from __future__ import annotations

import numpy as np

from .inputs import as_input

__all__ = ["JointMPC", "JointMPCI"]


class JointMPC:
    """Joint-space MPC, eqs (29), (33), (36): no state."""

    def __init__(self, backend):
        self.backend = backend
        self.n = backend.n

    def reset(self) -> None:
        """Nothing to reset; present for a uniform interface."""

    def step(self, q, dq, qd_preview) -> np.ndarray:
        """Torque [N·m] for joint state ``q`` [rad], ``dq`` [rad/s] and preview ``(n, p)`` [rad]."""
        return self.backend.joint_mpc(q, dq, qd_preview)


class JointMPCI:
    """Joint-space MPC-I, Algorithm 1, with its integral state ``z`` [rad·s] kept inside."""

    def __init__(self, backend):
        self.backend = backend
        self.n = backend.n
        self.z = np.zeros(self.n)

    def reset(self, z=None) -> None:
        """Set the integral state (default zero, Algorithm 1 line 1)."""
        self.z = np.zeros(self.n) if z is None else as_input("z", z, (self.n,)).copy()

    def step(self, q, dq, qd_now, qd_preview) -> np.ndarray:
        """Torque [N·m]; ``qd_now`` is θd(k) [rad], ``qd_preview`` the ``(n, p)`` preview [rad]."""
        tau, self.z = self.backend.joint_mpci(q, dq, qd_now, qd_preview, self.z)
        return tau
