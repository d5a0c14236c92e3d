"""Stateful controllers over a law backend: the generated C or the NumPy reference.

A backend is any object with the pure law functions (``joint_mpc``, ``joint_mpci``):
:class:`~mpci_codegen.runtime.GeneratedLibrary` or
:class:`~mpci_codegen.check.reference.Reference`. The controller keeps the state between
steps (the integral ``z`` for MPC-I), so both backends are driven the same way::

    ctrl = JointMPCI(backend)
    ctrl.reset()                                  # z = 0
    tau = ctrl.step(q, dq, qd_now, qd_preview)    # every Δt

    nik = TaskNIK(backend)
    nik.reset()                                   # z = 0, θd(k) = q at the first step
    tau = nik.step(q, dq, T_preview)              # T_preview: (4, 4p), T_d(k+1)…T_d(k+p)

Every controller applies the run-time rules of :mod:`mpci_codegen.runtime.safety`, as the
generated C step functions do: the torque is clamped to ``safety.tau_max`` (the joints
clamped at the last step are in ``saturated``), the integral is frozen by conditional
integration where that pushes further into the limit, and a measured ``q`` outside the
URDF limits gives a :class:`~mpci_codegen.errors.JointLimitWarning`. The rules come from
``backend.safety`` unless a :class:`~mpci_codegen.limits.Safety` is given.

Each is a :class:`~mpci_codegen.runtime.protocol.Controller`: it names its ``law`` and the
``inputs`` of its ``step``, and keeps the last step's :class:`~.protocol.StepReport` in
``report``.
"""

from __future__ import annotations

import warnings

import numpy as np

from ..errors import InputError, UnreachablePoseError, UnreachablePoseWarning
from ..laws import LAWS, flight_arg
from ..limits import Safety
from ..status import CODES
from .inputs import as_input
from .protocol import StepReport, user_inputs
from .safety import outside_limits, saturate, warn_outside

__all__ = ["JointMPC", "JointMPCI", "TaskNIK", "TaskIK"]


class _Limited:
    """The safety rules and the report shared by the controllers (see the module docstring)."""

    law = ""

    @property
    def inputs(self) -> tuple[str, ...]:
        """The names of :meth:`step`'s inputs, in order (the law's user inputs)."""
        return user_inputs(self.law)

    def _report(self, tau, qd=None, unreachable: int = 0, qd_next=None) -> None:
        """Record the last step's :class:`StepReport` (``tau`` [N·m]; ``qd``: θd(k) of the integral)."""
        status = (CODES["WARN_SATURATED"] if self.saturated else 0) | (CODES["WARN_JOINT_LIMIT"] if self.outside else 0)
        status |= CODES["WARN_UNREACHABLE"] if unreachable else 0
        carries_z = any(c.name == "z" for c in LAWS[self.law].carries)  # MPC-I's laws, not MPC
        self.report = StepReport(
            np.asarray(tau, dtype=float).copy(),
            status,
            tuple(self.saturated),
            tuple(self.outside),
            z=np.array(self.z, dtype=float) if carries_z else None,
            qd=None if qd is None else np.array(qd, dtype=float),
            qd_next=None if qd_next is None else np.array(qd_next, dtype=float),
            unreachable=unreachable,
        )

    def _setup(self, backend, safety: Safety | None) -> None:
        self.backend = backend
        self.n = backend.n
        self.safety = backend.safety if safety is None else safety
        if not isinstance(self.safety, Safety):
            raise InputError(
                f"{type(self).__name__} needs a mpci_codegen.limits.Safety (the backend has none: "
                "generate a controller law, not only rnea/fk)"
                if self.safety is None
                else f"safety must be a mpci_codegen.limits.Safety, got {type(self.safety).__name__}"
            )
        self.saturated: list[int] = []  # joints whose torque was clamped at the last step
        self.outside: list[int] = []  # joints outside the URDF limits at the last step
        self.report = StepReport(np.zeros(self.n))
        #: ``[controller] delay`` of the backend [periods]; ``flight``: the accelerations in flight (n × delay)
        self.delay = int(getattr(backend, "delay", 0)) if LAWS[self.law].predicts else 0
        self._forget()

    def _call(self, *args) -> tuple:
        """The backend's law on ``args`` (and the commands in flight): ``(its outputs, w_flight_next or None)``."""
        if not self.delay:
            out = getattr(self.backend, self.law)(*args)
            return (out if isinstance(out, tuple) else (out,)), None
        out = getattr(self.backend, self.law)(*args, self.flight)
        return tuple(out[:-1]), np.array(out[-1], dtype=float)

    def _land(self, flight) -> None:
        """Keep this step's commands in flight (after the step succeeded)."""
        if flight is not None:
            self.flight = flight

    def _forget(self) -> None:
        """Reset the safety flags and the commands in flight (zero: no command sent yet)."""
        self.saturated, self.outside = [], []
        self.flight = np.zeros(flight_arg(self.delay).array_shape(self.n, 1))

    def _limit(self, q, dq, tau, z=None, z_next=None, *more, flight=None):
        """Refuse a non-finite result, clamp τ, freeze z where needed, warn on joint limits: ``(τ, z_next)``.

        ``more``: further outputs of the law (``qd_next``) that must be finite too, and ``flight``
        its ``w_flight_next``. As the C step's ``MPCI_ERR_NONFINITE_OUTPUT``, a NaN or Inf raises
        before any state changes.
        """
        named = (("tau", tau), ("z_next", z_next), *(("qd_next", x) for x in more), ("w_flight_next", flight))
        for name, value in named:
            if value is not None and not np.all(np.isfinite(value)):
                raise InputError(f"the law produced NaN or Inf in {name} ({np.asarray(value)}): nothing was changed")
        outside = outside_limits(np.asarray(q, dtype=float), self.safety)
        what = "the URDF limits: the torque is computed as usual"
        self.outside = warn_outside(outside, self.outside, q, what, stacklevel=3)
        robot = self.backend.gravity(q, dq) if self.backend.gravity_excluded else None  # on the motors' torque
        tau, z_next, self.saturated = saturate(tau, z, z_next, self.safety, robot)
        return tau, z_next


class JointMPC(_Limited):
    """Joint-space MPC, eqs (29), (33), (36): no state besides the safety flags."""

    law = "joint_mpc"

    def __init__(self, backend, safety: Safety | None = None):
        self._setup(backend, safety)

    def reset(self) -> None:
        """Forget the last step's safety flags (the law has no state but the commands in flight)."""
        self._forget()
        self.report = StepReport(np.zeros(self.n))

    def step(self, q, dq, qd_preview) -> np.ndarray:
        """Torque [N·m] for joint state ``q`` [rad], ``dq`` [rad/s] and preview ``(n, p)`` [rad]."""
        (tau,), flight = self._call(q, dq, qd_preview)
        tau = self._limit(q, dq, tau, flight=flight)[0]
        self._land(flight)
        self._report(tau)
        return tau


class JointMPCI(_Limited):
    """Joint-space MPC-I, Algorithm 1, with its integral state ``z`` [rad·s] kept inside."""

    law = "joint_mpci"

    def __init__(self, backend, safety: Safety | None = None):
        self._setup(backend, safety)
        self.z = np.zeros(self.n)

    def reset(self, z=None) -> None:
        """Set the integral state (default zero, Algorithm 1 line 1); forget the safety flags."""
        self.z = np.zeros(self.n) if z is None else as_input("z", z, (self.n,)).copy()
        self._forget()
        self.report = StepReport(np.zeros(self.n), z=self.z.copy())

    def step(self, q, dq, qd_now, qd_preview) -> np.ndarray:
        """Torque [N·m]; ``qd_now`` is θd(k) [rad], ``qd_preview`` the ``(n, p)`` preview [rad]."""
        (tau, z_next), flight = self._call(q, dq, qd_now, qd_preview, self.z)
        tau, self.z = self._limit(q, dq, tau, self.z, z_next, flight=flight)
        self._land(flight)
        self._report(tau, qd_now)
        return tau


class _TaskController(_Limited):
    """Shared state of the task-space controllers: ``z`` [rad·s] and the previous θd [rad]."""

    def __init__(self, backend, safety: Safety | None = None):
        self._setup(backend, safety)
        self.reset()

    def reset(self, qd0=None, z=None) -> None:
        """Zero the integral; ``qd0`` is the initial θd (default: the first measured ``q``); forget the flags."""
        self.z = np.zeros(self.n) if z is None else as_input("z", z, (self.n,)).copy()
        self._forget()
        self.qd_prev = None if qd0 is None else as_input("qd0", qd0, (self.n,)).copy()
        self.report = StepReport(np.zeros(self.n), z=self.z.copy())

    def _prev(self, q):
        return as_input("q", q, (self.n,)) if self.qd_prev is None else self.qd_prev


class TaskNIK(_TaskController):
    """MPC-I_NIK, Algorithm 2: the preview by the Jacobian chain (68)-(69), then MPC-I.

    The θd(k) of the integral is last step's θd(k+1) (eqs (70)-(71)), kept inside.
    """

    law = "task_nik"

    def step(self, q, dq, T_preview) -> np.ndarray:
        """Torque [N·m] for ``q`` [rad], ``dq`` [rad/s] and ``T_preview`` (4 × 4p, poses side by side)."""
        qd_now = self._prev(q)
        (tau, z_next, qd_next), flight = self._call(q, dq, T_preview, qd_now, self.z)
        tau, self.z = self._limit(q, dq, tau, self.z, z_next, qd_next, flight=flight)
        self._land(flight)
        self.qd_prev = qd_next
        self._report(tau, qd_now, qd_next=qd_next)
        return tau


class TaskIK(_TaskController):
    """MPC-I_IK, eq (65): the preview by closed-form inverse kinematics, then MPC-I.

    Args:
        backend: the law backend.
        on_unreachable: what a desired pose without an IK solution does: ``"warn"``
            (default, :class:`UnreachablePoseWarning`), ``"raise"``
            (:class:`UnreachablePoseError`) or ``"ignore"``. In every case the law has
            kept the previous θd for that pose, so the torque is defined.
    """

    law = "task_ik"

    def __init__(self, backend, on_unreachable: str = "warn", safety: Safety | None = None):
        if on_unreachable not in ("warn", "raise", "ignore"):
            raise InputError(f"on_unreachable must be 'warn', 'raise' or 'ignore', got {on_unreachable!r}")
        self.on_unreachable = on_unreachable
        self.unreachable = 0
        super().__init__(backend, safety)

    def step(self, q, dq, T_now, T_preview) -> np.ndarray:
        """Torque [N·m]; ``T_now`` is T_d(k) (4×4), ``T_preview`` T_d(k+1)…T_d(k+p) (4 × 4p)."""
        (tau, z, qd, missed), flight = self._call(q, dq, T_now, T_preview, self._prev(q), self.z)
        tau, self.z = self._limit(q, dq, tau, self.z, z, qd, flight=flight)
        self._land(flight)
        self.qd_prev = qd
        self.unreachable = int(round(float(np.asarray(missed).ravel()[0])))
        self._report(tau, qd, self.unreachable, qd)  # θd(k) of eq (65): this step's
        self._tell(np.shape(T_preview)[1] // 4 + 1)
        return tau

    def _tell(self, poses: int) -> None:
        if self.unreachable and self.on_unreachable != "ignore":
            msg = f"{self.unreachable} of the {poses} desired poses are out of reach: their θd is the previous one"
            if self.on_unreachable == "raise":
                raise UnreachablePoseError(msg)
            warnings.warn(msg, UnreachablePoseWarning, stacklevel=3)
