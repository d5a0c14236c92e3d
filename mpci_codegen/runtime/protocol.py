"""What every controller is to the loop that drives it: :class:`Controller` and its :class:`StepReport`.

A controller is the law's state between steps: the Python-state controllers over the
generated C or the NumPy reference (:mod:`.controllers`), the stateful C structs
(:mod:`.stateful`, :mod:`.constrained`) and the constrained reference
(:class:`~mpci_codegen.check.plan_reference.ConstrainedMPCI`). Each names its law and the inputs
its ``step`` takes (the law's user inputs in the registry, :mod:`mpci_codegen.laws`), is
``reset`` to its initial state, and after every ``step`` holds a :class:`StepReport` of what
happened in ``report``. A closed loop (:func:`mpci_codegen.sim.closed_loop.run`) passes each
controller the inputs it names, by name, and records the reports: it needs nothing else.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Protocol, runtime_checkable

import numpy as np

from ..laws import LAWS

__all__ = ["StepReport", "Controller", "user_inputs"]


@dataclass(frozen=True)
class StepReport:
    """What one control step did.

    Attributes:
        tau: the torque commanded [N·m], after the controller's own clamp.
        status: the C API's status (``MPCI_OK``, warning bits; :mod:`mpci_codegen.status`),
            the same bits for a controller in Python.
        saturated: the joints whose torque the controller clamped to ``tau_max``.
        outside: the joints measured outside their position limits.
        active: the kinds of limit active in a constrained law's plan
            (:data:`~mpci_codegen.limit_kinds.LIMIT_KINDS` names).
        limited: the joints whose plan a position, velocity or acceleration limit shaped.
        relaxed: whether the plan's limits were relaxed (they could not all hold).
        iterations: the QP solver's iterations (0 for a law without a QP).
        z: the integral state after the step [rad·s] (``None`` for MPC).
        qd: the θd(k) the integral used [rad] (``None`` for MPC).
        qd_next: a task law's ``qd_next`` output, the θd the next step carries [rad]
            (MPC-I_NIK: θd(k+1); MPC-I_IK: this step's θd(k)); ``None`` for the joint laws.
        plan_acceleration: the plan's first acceleration ``w(k)`` [rad/s²], where reported.
        unreachable: desired poses without an IK solution (MPC-I_IK).

    """

    tau: np.ndarray
    status: int = 0
    saturated: tuple[int, ...] = ()
    outside: tuple[int, ...] = ()
    active: frozenset = frozenset()
    limited: tuple[int, ...] = ()
    relaxed: bool = False
    iterations: int = 0
    z: np.ndarray | None = None
    qd: np.ndarray | None = None
    qd_next: np.ndarray | None = None
    plan_acceleration: np.ndarray | None = field(default=None, repr=False)
    unreachable: int = 0


@runtime_checkable
class Controller(Protocol):
    """A law's state between steps (see the module docstring).

    Attributes:
        law: the law's registry name (``joint_mpci``, ``task_nik_qp``, ...).
        inputs: the names of ``step``'s inputs, in order.
        report: what the last step did (after ``reset``: a zero torque and no flags).

    """

    law: str
    inputs: tuple[str, ...]
    report: StepReport

    def reset(self) -> None:
        """Back to the initial state: zero integral, no previous plan, no flags."""

    def step(self, *inputs) -> np.ndarray:
        """The torque [N·m] for the law's inputs (``inputs``, positional or by name)."""


def user_inputs(law: str) -> tuple[str, ...]:
    """The names of a law's stateful step inputs, from the registry."""
    return tuple(a.name for a in LAWS[law].user_inputs)
