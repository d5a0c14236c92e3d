"""The task law's rows and the posture objective of an arm with joints to spare (``[task]``).

An arm with ``n`` joints gets the pose law (6 rows) for ``n ≥ 6`` and the position-only law (3
rows) for 3 to 5 joints (:func:`task_rows`). Where it has more joints than rows, each step of
the NIK chain adds a posture objective ``s0 = k_ns Δt (q_rest − θd)`` in the damped null space
of the task (:func:`nullspace_for`; ``docs/arms.md``).
"""

from __future__ import annotations

import numpy as np

from ..config import ControllerConfig
from ..errors import ConfigError

__all__ = ["NULLSPACE_GAIN", "task_rows", "rest_posture", "range_middle", "nullspace_for"]

#: ``[task] nullspace_gain`` when unset [1/s]: the posture error closes by 2.5 % per 25 ms period.
NULLSPACE_GAIN = 1.0
#: A joint limit this large or larger, or not finite, is no limit for the rest posture [rad or m].
_NO_LIMIT = 1e10


def task_rows(n: int) -> int:
    """The rows of the task-space law of an ``n``-joint arm: 6 (the pose) for n ≥ 6, 3 (the position) below.

    Raises:
        ConfigError: ``n < 3``: no task-space law (not even a position) is built.

    """
    if n < 3:
        raise ConfigError(
            "output.laws",
            f"the robot has {n} joints: a task-space law needs 6 joints (the pose) or 3 to 5 (the position "
            'only), and none is built for fewer; remove "nik_preview", "task_nik" and "task_nik_qp"',
        )
    return 6 if n >= 6 else 3


def rest_posture(cfg: ControllerConfig, robot) -> np.ndarray:
    """``q_rest`` of ``[task] rest_posture`` for ``robot``: its values, or the middle of each joint's range.

    A joint without limits (infinite, or beyond 1e10) rests at 0. ``robot`` needs ``n``,
    ``lower``, ``upper`` and ``joint_names``.

    Raises:
        ConfigError: ``task.rest_posture`` does not have one value per joint.

    """
    n = robot.n
    rest = cfg.task.rest_posture
    if isinstance(rest, tuple):
        if len(rest) != n:
            raise ConfigError(
                "task.rest_posture",
                f"has {len(rest)} values, the robot has {n} joints ({', '.join(robot.joint_names)})",
            )
        return np.array(rest, dtype=float)
    return range_middle(robot)


def range_middle(robot) -> np.ndarray:
    """The middle of each joint's range [rad or m]; 0 for a joint without limits (infinite, or beyond 1e10).

    ``robot`` needs ``lower`` and ``upper``.
    """
    lo, hi = np.asarray(robot.lower, dtype=float), np.asarray(robot.upper, dtype=float)
    limited = np.isfinite(lo) & np.isfinite(hi) & (np.abs(lo) < _NO_LIMIT) & (np.abs(hi) < _NO_LIMIT)
    return np.where(limited, (np.where(limited, lo, 0.0) + np.where(limited, hi, 0.0)) / 2, 0.0)


def nullspace_for(cfg: ControllerConfig, robot) -> tuple[float, np.ndarray] | None:
    """``(k_ns Δt, q_rest)`` of the task law's posture objective for ``robot``, or ``None`` if it has none.

    ``None`` when the arm has no joint to spare (``n ≤`` :func:`task_rows`) or the gain is 0.

    Raises:
        ConfigError: ``task.rest_posture`` does not have one value per joint (checked for any
            arm), or the arm has fewer than 3 joints (:func:`task_rows`).

    """
    q_rest = rest_posture(cfg, robot)
    gain = NULLSPACE_GAIN if cfg.task.nullspace_gain is None else cfg.task.nullspace_gain
    if robot.n <= task_rows(robot.n) or gain == 0.0:
        return None
    return gain * cfg.controller.dt, q_rest
