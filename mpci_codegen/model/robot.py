"""Stage 1 of the pipeline (:mod:`mpci_codegen.model`): the robot model.

A robot is loaded through Pinocchio, either by its ``example-robot-data`` name
(:data:`ROBOTS`) or from a URDF file, with the end-effector frame given by name.
Pinocchio's model is the numerical authority: the symbolic dynamics read their joint
placements, axes and inertias from it, and the NumPy reference calls its algorithms.

Units: lengths in m, masses in kg, angles in rad, torques in N·m.
"""

from __future__ import annotations

import contextlib
import io
import os
from dataclasses import dataclass, field
from importlib import metadata
from pathlib import Path

import numpy as np
import pinocchio as pin

from ..errors import FrameNotFoundError, RobotModelError, UnknownRobotError, UnsupportedJointError

__all__ = ["ROBOTS", "RobotModel", "RobotSpec", "load_robot", "robot_for", "robots_dir", "SUPPORTED_JOINTS"]


@dataclass(frozen=True)
class RobotSpec:
    """Where a named robot lives in ``example-robot-data`` and how to use it.

    Attributes:
        urdf: path of the URDF below the package's ``robots/`` folder.
        frame: default end-effector frame.
        locked_joints: joints fixed at zero position (a gripper's fingers, say).

    """

    urdf: str
    frame: str
    locked_joints: tuple[str, ...] = ()


#: Robots known by name. The Panda's fingers are locked: the arm has 7 joints.
ROBOTS: dict[str, RobotSpec] = {
    "ur3": RobotSpec("ur_description/urdf/ur3_robot.urdf", "tool0"),
    "ur5": RobotSpec("ur_description/urdf/ur5_robot.urdf", "tool0"),
    "ur10": RobotSpec("ur_description/urdf/ur10_robot.urdf", "tool0"),
    "panda": RobotSpec(
        "panda_description/urdf/panda.urdf",
        "panda_hand_tcp",
        ("panda_finger_joint1", "panda_finger_joint2"),
    ),
}

#: Pinocchio joint models the symbolic dynamics support (one degree of freedom each).
SUPPORTED_JOINTS = (
    "JointModelRX",
    "JointModelRY",
    "JointModelRZ",
    "JointModelRevoluteUnaligned",
    "JointModelPX",
    "JointModelPY",
    "JointModelPZ",
    "JointModelPrismaticUnaligned",
)


def robots_dir() -> Path:
    """The ``robots/`` folder of the installed ``example-robot-data`` package."""
    try:
        dist = metadata.distribution("example-robot-data")
    except metadata.PackageNotFoundError as exc:  # pragma: no cover - install problem
        raise RobotModelError(
            "the package example-robot-data is not installed: pip install example-robot-data"
        ) from exc
    path = Path(str(dist.locate_file("cmeel.prefix/share/example-robot-data/robots")))
    if not path.is_dir():  # pragma: no cover - install problem
        raise RobotModelError(f"example-robot-data is installed but has no robots folder at {path}")
    return path


@dataclass(frozen=True, eq=False)
class RobotModel:
    """A serial arm loaded through Pinocchio, with its end-effector frame.

    Attributes:
        name: short name, used in C symbol prefixes (``ur5``).
        urdf: the URDF file the model was built from.
        model: Pinocchio model (joints in chain order, ``nq == nv == n``).
        frame: end-effector frame name; ``frame_id`` its index in ``model.frames``.
        joint_names: the ``n`` actuated joints, in order.
        joint_kinds: Pinocchio joint model names (``JointModelRZ``...), in order.
        effort_limit: URDF effort limits [N·m or N], shape ``(n,)``.
        velocity_limit: URDF velocity limits [rad/s or m/s], shape ``(n,)``.
        lower, upper: URDF position limits [rad or m], shape ``(n,)``.

    """

    name: str
    urdf: Path
    model: pin.Model
    frame: str
    frame_id: int
    joint_names: tuple[str, ...]
    joint_kinds: tuple[str, ...]
    effort_limit: np.ndarray = field(repr=False)
    velocity_limit: np.ndarray = field(repr=False)
    lower: np.ndarray = field(repr=False)
    upper: np.ndarray = field(repr=False)

    @property
    def n(self) -> int:
        """Number of joints."""
        return self.model.nv

    def pose(self, q) -> np.ndarray:
        """The 4×4 pose of the end-effector frame in the base frame at ``q`` [rad or m] (Pinocchio)."""
        data = self.model.createData()
        pin.framesForwardKinematics(self.model, data, np.asarray(q, dtype=float))
        return np.array(data.oMf[self.frame_id].homogeneous)


def _parse_urdf(path: Path) -> pin.Model:
    if not path.is_file():
        raise RobotModelError(f"URDF file not found: {path}")
    # Pinocchio prints parser warnings on stdout/stderr and raises ValueError or
    # RuntimeError on malformed files; keep both out of the user's way.
    sink = io.StringIO()
    try:
        with contextlib.redirect_stdout(sink), contextlib.redirect_stderr(sink):
            return pin.buildModelFromUrdf(str(path))
    except Exception as exc:  # noqa: BLE001 - any parser failure is the file's fault
        raise RobotModelError(f"Pinocchio cannot parse the URDF {path}: {exc}") from exc


def _lock(model: pin.Model, joints: tuple[str, ...]) -> pin.Model:
    ids = []
    for name in joints:
        if not model.existJointName(name):
            raise RobotModelError(f"cannot lock joint {name!r}: the model has no such joint")
        ids.append(model.getJointId(name))
    return pin.buildReducedModel(model, ids, pin.neutral(model))


def load_robot(
    robot: str | os.PathLike | None = None,
    *,
    urdf: str | os.PathLike | None = None,
    frame: str | None = None,
    locked_joints: tuple[str, ...] = (),
) -> RobotModel:
    """Load a serial arm by name or from a URDF file.

    Args:
        robot: a name from :data:`ROBOTS` (``"ur5"``, ``"ur3"``, ``"ur10"``, ``"panda"``).
        urdf: a URDF path instead of a name. Mesh references are not needed.
        frame: end-effector frame name; defaults to the named robot's (``tool0``).
            Required with ``urdf``.
        locked_joints: joints to fix at zero, in addition to the named robot's.

    Raises:
        UnknownRobotError, FrameNotFoundError, UnsupportedJointError, RobotModelError.

    """
    if (robot is None) == (urdf is None):
        raise RobotModelError("give either a robot name or a URDF path, not both or neither")
    if robot is not None:
        key = str(robot)
        if key not in ROBOTS:
            raise UnknownRobotError(key, sorted(ROBOTS))
        spec = ROBOTS[key]
        path = robots_dir() / spec.urdf
        frame = frame or spec.frame
        locked = spec.locked_joints + tuple(locked_joints)
        name = key
    else:
        path = Path(urdf)  # type: ignore[arg-type]
        if frame is None:
            raise RobotModelError(f"give the end-effector frame name for the URDF {path}")
        locked = tuple(locked_joints)
        name = path.stem

    model = _parse_urdf(path)
    if locked:
        model = _lock(model, locked)

    kinds = []
    for jid in range(1, model.njoints):
        kind = model.joints[jid].shortname()
        if kind not in SUPPORTED_JOINTS:
            raise UnsupportedJointError(model.names[jid], kind)
        kinds.append(kind)
    if model.njoints < 2:
        raise RobotModelError(f"the model from {path} has no movable joint")
    for jid in range(2, model.njoints):
        if model.parents[jid] != jid - 1:
            raise RobotModelError(
                f"joint {model.names[jid]!r} is not attached to the previous joint: only serial chains are supported"
            )

    frames = [f.name for f in model.frames]
    if frame not in frames:
        raise FrameNotFoundError(frame, name, frames)
    return RobotModel(
        name=name,
        urdf=path,
        model=model,
        frame=frame,
        frame_id=model.getFrameId(frame),
        joint_names=tuple(model.names[1:]),
        joint_kinds=tuple(kinds),
        effort_limit=np.array(model.effortLimit, dtype=float),
        velocity_limit=np.array(model.velocityLimit, dtype=float),
        lower=np.array(model.lowerPositionLimit, dtype=float),
        upper=np.array(model.upperPositionLimit, dtype=float),
    )


def robot_for(cfg) -> RobotModel:
    """Load the robot a :class:`~mpci_codegen.config.ControllerConfig` names (``[robot]``)."""
    if cfg.robot is not None:
        return load_robot(cfg.robot, frame=cfg.frame, locked_joints=cfg.locked_joints)
    return load_robot(urdf=cfg.urdf, frame=cfg.frame, locked_joints=cfg.locked_joints)
