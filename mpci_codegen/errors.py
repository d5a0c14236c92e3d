"""The project's exceptions: one root, one subclass per kind of mistake.

Errors from Pinocchio, CasADi, the C compiler or ctypes are caught at the boundary
and re-raised as one of these, so that a user reads what is wrong and what would be
right, not a backend traceback.
"""

from __future__ import annotations

import math
from typing import Callable

__all__ = [
    "MpciError",
    "ConfigError",
    "GainsError",
    "InfeasibleGainsError",
    "positive_number",
    "RobotModelError",
    "UnknownRobotError",
    "FrameNotFoundError",
    "AmbiguousFrameError",
    "UnsupportedJointError",
    "CodegenError",
    "CompileError",
    "InputError",
    "UnreachablePoseError",
    "UnreachablePoseWarning",
    "JointLimitWarning",
    "PlantDivergedError",
    "CommunicationAbortError",
    "regenerate_advice",
    "PlantBuildError",
]


class MpciError(Exception):
    """Root of every error mpci-codegen raises on purpose."""


class ConfigError(MpciError, ValueError):
    """A configuration value is missing, of the wrong type or out of range.

    Attributes:
        field: dotted name of the offending field (``controller.p``), or ``""``.

    """

    def __init__(self, field: str, message: str):
        self.field = field
        super().__init__(f"{field}: {message}" if field else message)


class GainsError(MpciError, ValueError):
    """A gain specification that is out of range, or a configuration the analysis cannot use.

    Attributes:
        field: the offending input (``settling_time``, ``alpha_min``), or ``""``.

    """

    def __init__(self, field: str, message: str):
        self.field = field
        super().__init__(f"{field}: {message}" if field else message)


class InfeasibleGainsError(GainsError):
    """No gains of the paper's shapes meet the specification; the message says what would.

    Attributes:
        reachable: the fastest settling time [s] (or widest bandwidth [Hz]) the rule reaches
            for the same range, if any (``None``).

    """

    def __init__(self, field: str, message: str, reachable: float | None = None):
        super().__init__(field, message)
        self.reachable = reachable


def positive_number(
    field: str,
    value: object,
    unit: str = "",
    *,
    zero: bool = False,
    error: Callable[[str, str], MpciError] = ConfigError,
) -> float:
    """``value`` as a float if it is a finite number > 0 (>= 0 with ``zero``), else raise ``error(field, message)``.

    ``unit`` follows the bound in the message: a unit (``"[s]"``), a description in
    parentheses, or both (``"[1/s] (0: off)"``); ``""`` for none. A bool is not a number here.
    """
    bound = ">= 0" if zero else "> 0"
    if (
        isinstance(value, bool)
        or not isinstance(value, (int, float))
        or not math.isfinite(value)
        or (value < 0 if zero else value <= 0)
    ):
        raise error(field, f"must be a finite number {bound}" + (f" {unit}" if unit else "") + f", got {value!r}")
    return float(value)


class RobotModelError(MpciError):
    """The robot model cannot be loaded or used."""


class UnknownRobotError(RobotModelError):
    """A robot name that is not in the registry of known robots."""

    def __init__(self, name: str, known: list[str]):
        self.name = name
        self.known = known
        super().__init__(
            f"unknown robot {name!r}: known robots are {', '.join(known)}; or give the path of a URDF file instead"
        )


class FrameNotFoundError(RobotModelError):
    """An end-effector frame name that the model does not have.

    Attributes:
        frame: the name asked for.
        frames: every frame name of the model, in order.
        nearest: up to 5 of them closest to ``frame`` (:func:`difflib.get_close_matches`); the
            message names these, or every frame when none is close.

    """

    def __init__(self, frame: str, robot: str, frames: list[str]):
        import difflib

        self.frame = frame
        self.frames = frames
        self.nearest = difflib.get_close_matches(frame, frames, n=5)
        if self.nearest:
            near = ", ".join(repr(f) for f in self.nearest)
            text = f"the nearest of its {len(frames)} frames: {near}"
        else:
            text = f"its frames are: {', '.join(frames)}"
        super().__init__(f"robot {robot!r} has no frame {frame!r}; {text}")


class AmbiguousFrameError(RobotModelError):
    """A frame name that several different frames of the model carry."""

    def __init__(self, frame: str, robot: str, candidates: list[str], kinds: list[str]):
        self.frame = frame
        self.candidates = candidates
        super().__init__(
            f"robot {robot!r} has {len(candidates)} different frames named {frame!r}: {'; '.join(candidates)}; "
            f"say which one with [robot] frame_kind = one of {', '.join(repr(k) for k in kinds)}"
        )


class UnsupportedJointError(RobotModelError):
    """A joint whose type the symbolic dynamics cannot represent."""

    def __init__(self, joint: str, kind: str):
        self.joint = joint
        self.kind = kind
        super().__init__(
            f"joint {joint!r} is of type {kind}, which mpci-codegen does not support: "
            "only single-axis revolute joints (URDF 'revolute' and 'continuous', MJCF 'hinge') and "
            "prismatic joints (URDF 'prismatic', MJCF 'slide') are; other joints can be locked "
            "([robot] locked_joints) to fix them"
        )


class CodegenError(MpciError):
    """C emission failed or its output folder cannot be written."""


class CompileError(MpciError):
    """The C compiler is missing or rejected the generated code.

    Attributes:
        stderr: what the compiler printed on its standard error, if it ran.

    """

    def __init__(self, message: str, stderr: str = ""):
        self.stderr = stderr
        super().__init__(message + (f"\ncompiler output:\n{stderr}" if stderr else ""))


class InputError(MpciError, ValueError):
    """A run-time input of the wrong shape, containing NaN or Inf, or a pose that is not rigid."""


class UnreachablePoseError(MpciError):
    """A desired pose has no inverse kinematics solution (MPC-I_IK kept the previous θd)."""


class UnreachablePoseWarning(UserWarning):
    """Warning form of :class:`UnreachablePoseError`."""


class JointLimitWarning(UserWarning):
    """A measured joint position outside the URDF limits (the torque is still computed)."""


class PlantDivergedError(MpciError):
    """The simulated plant's state is no longer meaningful (MuJoCo's warnings, or not finite).

    Attributes:
        joint: the joint whose state failed first (its name), or ``""`` if none is known.
        time: simulated time [s] of the failure.
        cause: what MuJoCo reported (``mjWARN_BADQACC`` ...) or what was not finite.

    """

    def __init__(self, joint: str, time: float, cause: str, hint: str = ""):
        self.joint, self.time, self.cause = joint, time, cause
        where = f"at joint {joint!r} " if joint else ""
        super().__init__(f"the simulation diverged {where}at t = {time:.4f} s: {cause}" + (f"; {hint}" if hint else ""))


class CommunicationAbortError(MpciError):
    """The simulated robot stopped the motion: too many consecutive commands were dropped.

    As Franka's FCI does (``communication_constraints_violation``) after 20 missed commands in
    a row.

    Attributes:
        time: simulated time [s] of the command that made the run too long.
        dropped: the consecutive dropped commands at that time.

    """

    def __init__(self, time: float, dropped: int, limit: int):
        self.time, self.dropped = time, dropped
        super().__init__(
            f"the robot aborted the motion at t = {time:.4f} s: {dropped} consecutive commands dropped "
            f"(the loop aborts at {limit}); a lower [loop] drop_rate or a larger abort_after runs longer"
        )


class RegistryError(MpciError):
    """A law entry that the registry cannot take: a duplicate name, a missing math or bound."""


class PlantBuildError(MpciError):
    """MuJoCo cannot build the simulated plant from the robot's file (nothing was simulated).

    Attributes:
        source: the robot's URDF or MJCF file.
        element: the element MuJoCo names (a body, a geom, a mesh), or ``""`` if it names none.
        cause: what MuJoCo reported.

    """

    def __init__(self, source, element: str, cause: str, remedy: str = ""):
        self.source, self.element, self.cause = source, element, cause
        where = f" at {element!r}" if element else ""
        super().__init__(
            f"MuJoCo cannot build the plant of {source}{where}: {cause}" + (f"; {remedy}" if remedy else "")
        )


class StaleGeneratedError(MpciError):
    """A generated folder made from another configuration, or by another generator, than the one given.

    Attributes:
        folder: the generated folder.
        cause: how it differs (``from another configuration (controller.k_i differs)``).
        changes: the keys (``table.key``) whose values differ between its configuration and the given one.
        generated_by: the folder's generator if it is not this one (``current``), else ``""``.

    """

    def __init__(self, folder, out, changes: list[str], generated_by: str = "", current: str = ""):
        self.folder, self.changes, self.generated_by = folder, list(changes), generated_by
        if changes:
            also = f"; and by {generated_by}" if generated_by else ""
            cause = f"from another configuration ({', '.join(changes)} differ{'s' if len(changes) == 1 else ''}{also})"
        elif generated_by:
            cause = f"by another generator ({generated_by}; this is {current})"
        else:
            cause = "from another configuration (its config_digest does not match its config)"
        self.cause = cause
        super().__init__(
            f"{folder} was generated {cause}: generate it again from this configuration "
            f"('mpci-codegen codegen --config FILE --out {out}'), or give the configuration it was generated from"
        )


def regenerate_advice(folder) -> str:
    """What to run when a generated folder is missing or unreadable: the command that writes it."""
    from pathlib import Path

    return f"run 'mpci-codegen codegen --config FILE --out {Path(folder).parent}' (make codegen in a checkout)"
