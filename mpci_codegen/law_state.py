"""The state the constrained laws carry, described once: the integral rule's, the identification's, the plan's size.

Pure description (the standard library alone): :mod:`mpci_codegen.laws` builds the laws'
arguments from it, the emitters the header's documentation and defines, the reference its
state's layout.
"""

from __future__ import annotations

from .limit_kinds import RELAXABLE

__all__ = ["RULE_STATE", "IDENT_STATE", "ident_size", "plan_rows"]


def ident_size(n: int) -> int:
    """The identification's state (:data:`IDENT_STATE`): its ``11 + n`` parameters, their ``P``, the last step."""
    k = 11 + n
    return k + k * k + 3 * n + 1


def plan_rows(n: int, p: int, m: int) -> int:
    """The two-sided rows of the largest constrained plan: ``n(3p + 2m)`` plan, ``n`` torque, ``4n`` slack bounds.

    A joint's plan rows are its ``p`` predicted positions, ``p`` velocities, ``m`` accelerations,
    ``m`` jerks and ``p`` braking rows (unbounded unless ``[limits] braking``); it has one slack
    per relaxable kind of limit (:data:`~mpci_codegen.limit_kinds.RELAXABLE`).
    """
    return n * (3 * p + 2 * m) + n + len(RELAXABLE) * n


#: The integral's rule under limits carries, per joint, these columns of ``rule`` (n × 7, column-major):
#: ``(name, unit, what)``; all zeros is the first step (the rate limits' start among it). The stateless
#: constrained laws take it and return ``rule_next``; the stateful ones keep it in their struct (``docs/c-api.md``).
RULE_STATE: tuple[tuple[str, str, str], ...] = (
    (
        "predicted",
        "rad/s",
        "the last plan's one-step velocity prediction dtheta_hat(k|k-1) = dtheta + dt w_1, without the compensation",
    ),
    ("d_hat", "rad/s^2", "the acceleration disturbance estimate"),
    ("side", "1", "+1 / -1: the joint's torque was at its upper / lower limit at the last step, else 0"),
    ("limited", "1", "1: a position, velocity or acceleration limit shaped the joint's last plan, else 0"),
    ("started", "1", "1 once the joint's prediction and estimate hold a step's values, else 0"),
    (
        "w_last",
        "rad/s^2",
        "the last plan's first acceleration w_1(k-1), where the jerk rows start (0 before the first)",
    ),
    (
        "tau_last",
        "N*m",
        "the last step's torque as returned, where the torque rate's band starts; before the first step "
        "the robot's own: 0 with [output] gravity excluded, g(theta) with it included",
    ),
)

#: The identification of what the model lacks (``docs/design/integral-under-damping.md``), whose
#: torque the constrained laws feed forward: its state ``ident`` by part, in order, ``(name, size in
#: n, unit, what)``; all zeros is the first step (then ``P`` starts at ``control.plan.ident_p0``).
IDENT_STATE: tuple[tuple[str, str, str, str], ...] = (
    (
        "theta",
        "11 + n",
        "kg, kg*m, kg*m^2, 1, N*m*s/rad",
        "the estimate: the last body's 10 inertial parameters' change, the model torque's scale less 1, "
        "each joint's damping",
    ),
    ("P", "(11 + n)^2", "(theta's units)^2", "its covariance, column-major"),
    ("q_prev", "n", "rad", "the last step's measured position"),
    ("dq_prev", "n", "rad/s", "the last step's measured velocity"),
    ("tau_prev", "n", "N*m", "the last step's torque, as returned"),
    ("started", "1", "1", "1 once the last step is held, else 0 (then theta = 0 and P its start)"),
)
