"""The project's exceptions: one root, one subclass per kind of mistake.

Errors from Pinocchio, CasADi, the C compiler or ctypes are caught at the boundary
and re-raised as one of these, so that a user reads what is wrong and what would be
right, not a backend traceback.
"""

from __future__ import annotations

__all__ = [
    "MpciError",
    "ConfigError",
    "RobotModelError",
    "UnknownRobotError",
    "FrameNotFoundError",
    "UnsupportedJointError",
    "CodegenError",
    "CompileError",
    "InputError",
    "UnreachablePoseError",
    "UnreachablePoseWarning",
    "JointLimitWarning",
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
    """An end-effector frame name that the model does not have."""

    def __init__(self, frame: str, robot: str, frames: list[str]):
        self.frame = frame
        self.frames = frames
        super().__init__(f"robot {robot!r} has no frame {frame!r}; its frames are: {', '.join(frames)}")


class UnsupportedJointError(RobotModelError):
    """A joint whose type the symbolic dynamics cannot represent."""

    def __init__(self, joint: str, kind: str):
        self.joint = joint
        self.kind = kind
        super().__init__(
            f"joint {joint!r} is of type {kind}, which mpci-codegen does not support: "
            "only single-axis revolute joints (URDF 'revolute') and prismatic joints "
            "(URDF 'prismatic') are; a URDF 'continuous' joint can be written as "
            "'revolute' with limits, and joints can be locked (fixed) before loading"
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
