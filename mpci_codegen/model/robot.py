"""The model stage of the pipeline (:mod:`mpci_codegen.model`): the robot model.

A robot is loaded through Pinocchio, by its ``example-robot-data`` name (:data:`ROBOTS`),
from a URDF file or from a MuJoCo MJCF file, with the end-effector frame given by name (a
link, body, site, joint or operational frame). Pinocchio's model is the numerical authority:
the symbolic dynamics read their joint placements, axes and inertias from it, and the NumPy
reference calls its algorithms.

How users' models are taken:

* a ``continuous`` joint (URDF) is a revolute joint without position limits (``±inf``);
  Pinocchio's two-coordinate unbounded joint is rebuilt as a one-angle one;
* joints that do not move the end-effector frame (a gripper's fingers) are locked at zero
  with the configured ``locked_joints``, and :attr:`RobotModel.locked` says which and why;
* the known joint terms (:class:`JointTerms`): rotor inertia (armature), viscous damping
  and Coulomb friction, from the URDF's ``<dynamics>``, the MJCF's joint attributes, or
  the configuration, which overrides the file. Pinocchio's ``rnea`` and ``crba`` include
  the armature; damping is added by :meth:`JointTerms.torque`, and so is the friction,
  smoothed, when ``friction_compensation`` is asked for (off by default: compensating it
  at a 25 ms period destabilises light joints, ``docs/arms.md``). The friction is the
  robot's all the same, and the simulated plant has it;
* an MJCF's torque limits are its actuators' ``forcerange`` times their gear (Pinocchio's
  MJCF parser leaves the effort limits infinite), read through MuJoCo's compiler.

Units: lengths in m, masses in kg, angles in rad, torques in N·m.
"""

from __future__ import annotations

import contextlib
import io
import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pinocchio as pin

from ..errors import (
    AmbiguousFrameError,
    FrameNotFoundError,
    RobotModelError,
    UnknownRobotError,
    UnsupportedJointError,
)
from ..model_files import resolve_model_file, robots_dir

__all__ = [
    "ROBOTS",
    "FRAME_KINDS",
    "FRICTION_SMOOTHING",
    "JointTerms",
    "RobotModel",
    "RobotSpec",
    "load_robot",
    "robot_for",
    "robots_dir",
    "SUPPORTED_JOINTS",
]


@dataclass(frozen=True)
class RobotSpec:
    """Where a named robot lives in ``example-robot-data`` and how to use it.

    Attributes:
        source: the model file's path below ``example-robot-data``'s ``robots/`` folder (a URDF),
            or below this package's ``configs/models/`` (an MJCF, with ``mjcf``).
        frame: default end-effector frame.
        locked_joints: joints fixed at zero position (a gripper's fingers, say).
        mjcf: the file is an MJCF vendored with this package.

    """

    source: str
    frame: str
    locked_joints: tuple[str, ...] = ()
    mjcf: bool = False

    @property
    def path(self) -> Path:
        """The file."""
        if self.mjcf:
            return Path(__file__).resolve().parent.parent / "configs" / "models" / self.source
        return robots_dir() / self.source


#: Robots known by name: example-robot-data's arms, and MuJoCo Menagerie's Kinova Gen3 (vendored,
#: BSD-3-Clause). The Panda's fingers are locked: the arm has 7 joints; the grippers of z1, kinova
#: and so101 do not move their end-effector frames and are locked too.
ROBOTS: dict[str, RobotSpec] = {
    "ur3": RobotSpec("ur_description/urdf/ur3_robot.urdf", "tool0"),
    "ur5": RobotSpec("ur_description/urdf/ur5_robot.urdf", "tool0"),
    "ur10": RobotSpec("ur_description/urdf/ur10_robot.urdf", "tool0"),
    "panda": RobotSpec(
        "panda_description/urdf/panda.urdf",
        "panda_hand_tcp",
        ("panda_finger_joint1", "panda_finger_joint2"),
    ),
    "xarm7": RobotSpec("xarm_description/urdf/xarm7.urdf", "link_eef"),
    "z1": RobotSpec("z1_description/urdf/z1.urdf", "gripperStator"),
    "kinova": RobotSpec("kinova_description/robots/kinova.urdf", "j2s6s200_end_effector"),
    "so101": RobotSpec("so_arm_description/urdf/so101.urdf", "gripper_frame_link"),
    "gen3": RobotSpec("kinova_gen3/gen3.xml", "pinch_site", mjcf=True),
}

#: Pinocchio's unbounded revolute joints (URDF ``continuous``), rebuilt as bounded ones without limits.
_UNBOUNDED = {
    "JointModelRUBX": "JointModelRX",
    "JointModelRUBY": "JointModelRY",
    "JointModelRUBZ": "JointModelRZ",
    "JointModelRevoluteUnboundedUnaligned": "JointModelRevoluteUnaligned",
}

#: The kinds of frame an end-effector name may denote (``[robot] frame_kind``), by Pinocchio type.
FRAME_KINDS = {"body": pin.FrameType.BODY, "joint": pin.FrameType.JOINT, "fixed": pin.FrameType.FIXED_JOINT}
FRAME_KINDS["site"] = pin.FrameType.OP_FRAME  # an MJCF site, a frame added by hand

#: The default smoothing speed of the Coulomb friction model, ``τ_f = f tanh(θ̇ / v_s)`` [rad/s].
FRICTION_SMOOTHING = 0.01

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


@dataclass(frozen=True, eq=False)
class JointTerms:
    """What the joints add to the rigid-body torque: ``τ = M(q)q̈ + h(q, q̇) + τ_joint``.

    Attributes:
        armature: rotor inertia reflected at each joint [kg·m²] (added to ``M``'s diagonal;
            Pinocchio's model carries it, so ``rnea`` and ``crba`` include it).
        damping: viscous damping [N·m·s/rad]: ``d_j θ̇_j``.
        friction: the joints' Coulomb friction [N·m] (the robot's: the plant has it).
        compensated: whether the laws' model includes the friction, smoothed:
            ``f_j tanh(θ̇_j / v_s)`` (``[robot] friction_compensation``; default ``False``).
        smoothing: ``v_s`` [rad/s], the speed over which the friction reaches 76 % of ``f_j``.
        source: where the values come from, per kind (``"urdf"``, ``"mjcf"``, ``"config"``).
    """

    armature: np.ndarray
    damping: np.ndarray
    friction: np.ndarray
    compensated: bool = False
    smoothing: float = FRICTION_SMOOTHING
    source: dict = field(default_factory=dict)

    @property
    def any(self) -> bool:
        """Whether any term is non-zero."""
        return bool(np.any(self.armature) or np.any(self.damping) or np.any(self.model_friction))

    @property
    def model_friction(self) -> np.ndarray:
        """The friction the laws' model includes [N·m]: :attr:`friction` if compensated, else zeros."""
        return self.friction if self.compensated else np.zeros_like(self.friction)

    def torque(self, dq) -> np.ndarray:
        """The model's damping and (compensated) friction torque at ``dq`` [rad/s] (the armature is in ``M``) [N·m]."""
        dq = np.asarray(dq, dtype=float)
        return self.damping * dq + self.model_friction * np.tanh(dq / self.smoothing)


@dataclass(frozen=True, eq=False)
class RobotModel:
    """A serial arm loaded through Pinocchio, with its end-effector frame.

    Attributes:
        name: short name, used in C symbol prefixes (``ur5``).
        source: the URDF or MJCF file the model was built from; ``source_format``: ``"urdf"``
            or ``"mjcf"``.
        model: Pinocchio model (joints in chain order, ``nq == nv == n``; armature included).
        frame: end-effector frame name; ``frame_id`` its index in ``model.frames``.
        joint_names: the ``n`` actuated joints, in order.
        joint_kinds: Pinocchio joint model names (``JointModelRZ``...), in order.
        effort_limit: effort limits [N·m or N], shape ``(n,)`` (URDF; MJCF: actuators' ``forcerange``).
        velocity_limit: velocity limits [rad/s or m/s], shape ``(n,)`` (``inf`` where none).
        lower, upper: position limits [rad or m], shape ``(n,)`` (``±inf`` for continuous joints).
        terms: the known joint terms (:class:`JointTerms`).
        locked: ``{joint: why}`` of the file's joints fixed at zero (configured, or not
            moving the end-effector frame).
        continuous: the joints without position limits (URDF ``continuous``, MJCF without ``range``).

    """

    name: str
    source: Path
    model: pin.Model
    frame: str
    frame_id: int
    joint_names: tuple[str, ...]
    joint_kinds: tuple[str, ...]
    effort_limit: np.ndarray = field(repr=False)
    velocity_limit: np.ndarray = field(repr=False)
    lower: np.ndarray = field(repr=False)
    upper: np.ndarray = field(repr=False)
    terms: JointTerms = field(repr=False, default=None)  # type: ignore[assignment]
    locked: dict = field(default_factory=dict)
    continuous: tuple[str, ...] = ()
    source_format: str = "urdf"

    @property
    def n(self) -> int:
        """Number of joints."""
        return self.model.nv

    def pose(self, q) -> np.ndarray:
        """The 4×4 pose of the end-effector frame in the base frame at ``q`` [rad or m] (Pinocchio)."""
        data = self.model.createData()
        pin.framesForwardKinematics(self.model, data, np.asarray(q, dtype=float))
        return np.array(data.oMf[self.frame_id].homogeneous)


def _quiet(fn, *args):
    # Pinocchio prints parser warnings on stdout/stderr; keep them out of the user's way.
    sink = io.StringIO()
    with contextlib.redirect_stdout(sink), contextlib.redirect_stderr(sink):
        return fn(*args)


def _parse(path: Path, fmt: str) -> pin.Model:
    label = fmt.upper()
    if not path.is_file():
        raise RobotModelError(f"{label} file not found: {path}")
    build = pin.buildModelFromUrdf if fmt == "urdf" else pin.buildModelFromMJCF
    try:
        return _quiet(build, str(path))
    except Exception as exc:  # noqa: BLE001 - any parser failure is the file's fault
        raise RobotModelError(f"Pinocchio cannot parse the {label} {path}: {exc}") from exc


def _joint_model(kind: str, old) -> pin.JointModel:
    if kind.endswith("Unaligned"):
        axis = np.array(old.extract().axis, dtype=float) if hasattr(old.extract(), "axis") else None
        if axis is None:  # pragma: no cover - every unaligned joint has an axis
            raise UnsupportedJointError("?", kind)
        return getattr(pin, kind)(axis)
    return getattr(pin, kind)()


def _bounded(model: pin.Model) -> tuple[pin.Model, tuple[str, ...]]:
    """The model with every unbounded revolute joint rebuilt as a revolute one without limits."""
    kinds = [model.joints[j].shortname() for j in range(1, model.njoints)]
    if not any(k in _UNBOUNDED for k in kinds):
        return model, ()
    unsupported = [
        (model.names[j + 1], k) for j, k in enumerate(kinds) if k not in _UNBOUNDED and k not in SUPPORTED_JOINTS
    ]
    if unsupported:
        raise UnsupportedJointError(*unsupported[0])
    out = pin.Model()
    out.name = model.name
    out.gravity = model.gravity
    continuous = []
    for jid in range(1, model.njoints):
        kind = kinds[jid - 1]
        old, iv = model.joints[jid], model.joints[jid].idx_v
        if kind in _UNBOUNDED:
            kind = _UNBOUNDED[kind]
            continuous.append(model.names[jid])
            lo, hi = np.array([-np.inf]), np.array([np.inf])
        else:
            iq = old.idx_q
            lo, hi = model.lowerPositionLimit[iq : iq + 1], model.upperPositionLimit[iq : iq + 1]
        new = out.addJoint(
            int(model.parents[jid]),
            _joint_model(kind, old),
            model.jointPlacements[jid],
            model.names[jid],
            model.effortLimit[iv : iv + 1],
            model.velocityLimit[iv : iv + 1],
            lo,
            hi,
        )
        out.appendBodyToJoint(new, model.inertias[jid], pin.SE3.Identity())
    for frame in list(model.frames)[1:]:
        out.addFrame(pin.Frame(frame), False)
    for attr in ("armature", "damping", "friction", "rotorInertia", "rotorGearRatio"):
        if hasattr(model, attr):
            setattr(out, attr, np.array(getattr(model, attr)))
    return out, tuple(continuous)


def _describe(model: pin.Model, fid: int) -> str:
    f = model.frames[fid]
    kind = next((k for k, t in FRAME_KINDS.items() if t == f.type), str(f.type))
    xyz = ", ".join(f"{v:.4g}" for v in f.placement.translation)
    return f"{kind} frame on joint {model.names[f.parentJoint]!r} at ({xyz}) m"


def _find_frame(model: pin.Model, frame: str, kind: str | None, robot: str) -> int:
    """The index of the frame ``frame`` (of ``kind``, if given): one answer or the project's error.

    Several frames may carry one name (a URDF fixed joint named as its child link). If they
    all sit at the same place on the same joint they are one frame, and the first is taken;
    otherwise ``kind`` must say which.
    """
    if kind is not None and kind not in FRAME_KINDS:
        raise RobotModelError(f"[robot] frame_kind must be one of {', '.join(FRAME_KINDS)}, got {kind!r}")
    ids = [i for i, f in enumerate(model.frames) if f.name == frame]
    if kind is not None:
        ids = [i for i in ids if model.frames[i].type == FRAME_KINDS[kind]]
    if not ids:
        raise FrameNotFoundError(frame, robot, [f.name for f in model.frames])
    first = model.frames[ids[0]]
    same = all(
        model.frames[i].parentJoint == first.parentJoint and model.frames[i].placement.isApprox(first.placement, 1e-12)
        for i in ids
    )
    if not same:
        kinds = sorted({k for i in ids for k, t in FRAME_KINDS.items() if model.frames[i].type == t})
        raise AmbiguousFrameError(frame, robot, [_describe(model, i) for i in ids], kinds)
    return ids[0]


def _off_chain(model: pin.Model, frame_id: int) -> list[str]:
    """The joints that do not move frame ``frame_id``: not on the path from the base to it."""
    on, j = set(), model.frames[frame_id].parentJoint
    while j > 0:
        on.add(j)
        j = model.parents[j]
    return [model.names[j] for j in range(1, model.njoints) if j not in on]


def _lock(model: pin.Model, joints: list[str]) -> pin.Model:
    ids = []
    for name in joints:
        if not model.existJointName(name):
            known = ", ".join(model.names[1:])
            raise RobotModelError(f"cannot lock joint {name!r}: the model has no such joint (its joints: {known})")
        ids.append(model.getJointId(name))
    return pin.buildReducedModel(model, ids, pin.neutral(model))


def _mjcf_facts(path: Path, joints: tuple[str, ...]) -> dict[str, np.ndarray]:
    """From MuJoCo's compiler: per joint, the actuators' torque limit (``forcerange`` × gear) [N·m]."""
    import mujoco

    try:
        model = mujoco.MjModel.from_xml_path(str(path))
    except Exception as exc:  # noqa: BLE001 - any MuJoCo failure is the file's fault
        raise RobotModelError(f"MuJoCo cannot compile the MJCF {path}: {exc}") from exc
    effort = np.full(len(joints), np.inf)
    for a in range(model.nu):
        if model.actuator_trntype[a] != mujoco.mjtTrn.mjTRN_JOINT:
            continue
        name = model.joint(int(model.actuator_trnid[a, 0])).name
        if name not in joints or not model.actuator_forcelimited[a]:
            continue
        lo, hi = model.actuator_forcerange[a]
        gear = abs(float(model.actuator_gear[a, 0])) or 1.0
        j = joints.index(name)
        effort[j] = min(effort[j], min(abs(lo), abs(hi)) * gear)
    return {"effort": effort}


def _per_joint(name: str, value, n: int, joints: tuple[str, ...]) -> np.ndarray:
    arr = np.asarray(value, dtype=float)
    if arr.ndim == 0:
        arr = np.full(n, float(arr))
    if arr.shape != (n,) or not np.all(np.isfinite(arr)) or np.any(arr < 0):
        raise RobotModelError(
            f"[robot] {name} must be one number or {n} numbers >= 0 (joints {', '.join(joints)}), got {value!r}"
        )
    return arr


def load_robot(
    robot: str | os.PathLike | None = None,
    *,
    urdf: str | os.PathLike | None = None,
    mjcf: str | os.PathLike | None = None,
    frame: str | None = None,
    frame_kind: str | None = None,
    locked_joints: tuple[str, ...] = (),
    armature=None,
    damping=None,
    friction=None,
    friction_smoothing: float = FRICTION_SMOOTHING,
    friction_compensation: bool = False,
) -> RobotModel:
    """Load a serial arm by name, from a URDF file or from an MJCF file.

    Args:
        robot: a name from :data:`ROBOTS` (``"ur5"``, ``"panda"``, ``"xarm7"``, ``"gen3"``...).
        urdf, mjcf: a file path instead of a name. Mesh references are not needed.
        frame: end-effector frame name (a link, body, site or joint); defaults to the named
            robot's (``tool0``). Required with a file.
        frame_kind: which of several different frames named ``frame`` (:data:`FRAME_KINDS`).
        locked_joints: joints to fix at zero, in addition to the named robot's. Joints that
            do not move ``frame`` are locked too.
        armature, damping, friction: the joint terms (:class:`JointTerms`), one number or one
            per joint [kg·m², N·m·s/rad, N·m]; ``None`` keeps the file's (0 where it has none).
        friction_smoothing: ``v_s`` of the friction model [rad/s], > 0.
        friction_compensation: include the Coulomb friction in the laws' model (off by default).

    Raises:
        UnknownRobotError, FrameNotFoundError, AmbiguousFrameError, UnsupportedJointError,
        RobotModelError.

    """
    name, path, fmt, frame, configured = _which(robot, urdf, mjcf, frame, locked_joints)
    if not (
        isinstance(friction_smoothing, (int, float)) and np.isfinite(friction_smoothing) and friction_smoothing > 0
    ):
        raise RobotModelError(f"[robot] friction_smoothing must be a number > 0 [rad/s], got {friction_smoothing!r}")
    model, fid, locked = _serial_chain(path, fmt, name, frame, frame_kind, configured)
    joint_names = tuple(model.names[1:])
    effort = np.array(model.effortLimit, dtype=float)
    if fmt == "mjcf":
        effort = _mjcf_facts(path, joint_names)["effort"]
    values, source = _terms(model, fmt, joint_names, armature=armature, damping=damping, friction=friction)
    model.armature = values["armature"]  # Pinocchio's rnea and crba add it to M
    terms = JointTerms(
        **values, compensated=bool(friction_compensation), smoothing=float(friction_smoothing), source=source
    )
    lower, upper = np.array(model.lowerPositionLimit, dtype=float), np.array(model.upperPositionLimit, dtype=float)
    return RobotModel(
        name=name,
        source=path,
        model=model,
        frame=frame,
        frame_id=fid,
        joint_names=joint_names,
        joint_kinds=tuple(model.joints[j].shortname() for j in range(1, model.njoints)),
        effort_limit=effort,
        velocity_limit=np.array(model.velocityLimit, dtype=float),
        lower=lower,
        upper=upper,
        terms=terms,
        locked=locked,
        continuous=tuple(
            j for j, lo, hi in zip(joint_names, lower, upper, strict=True) if not (np.isfinite(lo) or np.isfinite(hi))
        ),
        source_format=fmt,
    )


def _which(robot, urdf, mjcf, frame, locked_joints) -> tuple[str, Path, str, str, tuple[str, ...]]:
    """``(name, path, format, frame, joints to lock)`` of a robot name or file."""
    if sum(x is not None for x in (robot, urdf, mjcf)) != 1:
        raise RobotModelError("give one of a robot name, a URDF path or an MJCF path")
    if robot is not None:
        key = str(robot)
        if key not in ROBOTS:
            raise UnknownRobotError(key, sorted(ROBOTS))
        spec = ROBOTS[key]
        return (
            key,
            spec.path,
            ("mjcf" if spec.mjcf else "urdf"),
            frame or spec.frame,
            spec.locked_joints + tuple(locked_joints),
        )
    path, fmt = (urdf, "urdf") if urdf is not None else (mjcf, "mjcf")
    path = resolve_model_file(str(path))  # a path, or a package:// address
    if frame is None:
        raise RobotModelError(f"give the end-effector frame name for the {fmt.upper()} {path}")
    return path.stem, path, fmt, frame, tuple(locked_joints)


def _serial_chain(path: Path, fmt: str, name: str, frame: str, frame_kind, configured) -> tuple:
    """``(model, frame id, locked joints with why)``: the file's serial chain to ``frame``, other joints locked."""
    model, _ = _bounded(_parse(path, fmt))
    for jid in range(1, model.njoints):
        kind = model.joints[jid].shortname()
        if kind not in SUPPORTED_JOINTS:
            raise UnsupportedJointError(model.names[jid], kind)
    fid = _find_frame(model, frame, frame_kind, name)
    locked = {j: "configured" for j in configured}
    for j in _off_chain(model, fid):
        locked.setdefault(j, f"does not move the end-effector frame {frame!r}")
    if locked:  # the reduced model keeps the frames, in order: the same lookup finds the same frame
        model = _lock(model, list(locked))
        fid = _find_frame(model, frame, frame_kind, name)
    if model.njoints < 2:
        raise RobotModelError(f"the model from {path} has no movable joint")
    for jid in range(2, model.njoints):
        if model.parents[jid] != jid - 1:
            raise RobotModelError(
                f"joint {model.names[jid]!r} is not attached to the previous joint: only serial chains are supported"
            )
    return model, fid, locked


def _terms(model, fmt: str, joint_names, **given) -> tuple[dict, dict]:
    """The joint terms (armature, damping, friction) given, else the file's: ``(values, where each came from)``."""
    values, source = {}, {}
    for key, value in given.items():
        if value is None:
            values[key] = np.array(getattr(model, key), dtype=float)
            source[key] = fmt if np.any(values[key]) else "none"
        else:
            values[key] = _per_joint(key, value, model.nv, joint_names)
            source[key] = "config"
    return values, source


def robot_for(cfg) -> RobotModel:
    """Load the robot a :class:`~mpci_codegen.config.ControllerConfig` names (``[robot]``)."""
    return load_robot(
        cfg.robot.name,
        urdf=cfg.robot.urdf,
        mjcf=cfg.robot.mjcf,
        frame=cfg.robot.frame,
        frame_kind=cfg.robot.frame_kind,
        locked_joints=cfg.robot.locked_joints,
        armature=cfg.robot.armature,
        damping=cfg.robot.damping,
        friction=cfg.robot.friction,
        friction_smoothing=cfg.robot.friction_smoothing,
        friction_compensation=cfg.robot.friction_compensation,
    )
