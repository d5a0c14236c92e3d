"""A torque-driven MuJoCo model of the arm, built from the robot's own file with ``MjSpec``.

No hand-written copy of the robot: the URDF or MJCF is read by MuJoCo's own parser (a URDF's
``package://`` mesh prefix pointed at the installed ``example-robot-data``), then the spec
is edited:

* one motor per joint (gear 1, no control or force limits: saturation is ours and is
  counted); an MJCF's own actuators (position servos, in MuJoCo Menagerie) and keyframes go;
* the joints the model locks (:attr:`~mpci_codegen.model.robot.RobotModel.locked`: a gripper's)
  are removed, so their bodies are welded at zero as in the model;
* a body no controlled joint moves (a mobile base, a head, an antenna: welded to the world,
  it does not act on the arm) whose inertia MuJoCo rejects becomes a point mass of the same
  mass at the same centre, with a note in :attr:`Plant.notes`; the arm's own bodies are never
  altered: an inertia MuJoCo rejects there is a :class:`~mpci_codegen.errors.PlantBuildError`
  naming the body and the joint that moves it, as is any other file MuJoCo cannot build;
* the known joint terms of the model (:class:`~mpci_codegen.model.robot.JointTerms`) plus
  the mismatch's: armature, damping, and Coulomb friction as MuJoCo's ``frictionloss`` (dry
  friction, where the model has its ``tanh`` smoothing);
* contacts off (:data:`COLLISIONS`: an arm alone, whose links touch at rest in some files);
  meshes MuJoCo cannot read (``.dae``) are dropped, with a note in :attr:`Plant.notes`;
* the physics step (1 ms), and the integrator: a URDF's is RK4 unless a joint's damping would
  make it unstable (:func:`integrator_for`), an MJCF's own unless one is given;
* a site at the end-effector frame, and the mismatch of :class:`Mismatch`, none of which the
  controller knows.

The control torque is held constant over each control period; torques beyond the effort
limits are clipped and every clipped period is counted (``Plant.saturated``). A simulation
that goes wrong (MuJoCo's bad-acceleration, -position or -velocity warnings, which reset the
state, or a state that is not finite) raises :class:`~mpci_codegen.errors.PlantDivergedError`
naming the joint, the time and the cause: it never carries on from a reset.

Units: s, rad, N·m, kg, m.
"""

from __future__ import annotations

import dataclasses
import re
import tomllib
from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np

from mpci_codegen.errors import ConfigError, PlantBuildError, PlantDivergedError
from mpci_codegen.model.robot import RobotModel, robots_dir

__all__ = [
    "Mismatch",
    "NOMINAL",
    "MISMATCH",
    "COLLISIONS",
    "READABLE_MESHES",
    "RK4_STABILITY",
    "Plant",
    "build_spec",
    "integrator_for",
    "flange_frame",
    "flange_body",
    "PLANTS",
    "mismatch_from",
]

#: Contacts in the plant by default: off (an arm alone; ``Plant(collisions=True)`` turns them on).
COLLISIONS = False
#: Mesh files MuJoCo reads; others (COLLADA ``.dae``, say) are dropped from the plant with a note.
READABLE_MESHES = (".stl", ".obj", ".msh")
#: RK4's stability bound on ``λh`` for a real negative eigenvalue ``-λ`` (2.785); a joint whose
#: ``damping · h / M_jj`` exceeds half of it gets MuJoCo's implicit-in-velocity integrator.
RK4_STABILITY = 2.785
#: The fewest physics steps a control period is integrated in (:meth:`Plant.apply`). A real arm is
#: continuous; one semi-implicit Euler step (MuJoCo's Euler and implicit integrators) moves a joint
#: by ``Δt²·a`` over the period instead of ``Δt²·a/2``, and a law that predicts its next position
#: (the constrained laws' integral under limits) reads the difference as a disturbance. Ten steps
#: leave 10 % of that term; the paper's 25 ms period at the default 1 ms step is unchanged.
MIN_SUBSTEPS = 10

#: MuJoCo's last warning text: captured instead of printed (and written to MUJOCO_LOG.TXT),
#: since a diverging plant raises :class:`~mpci_codegen.errors.PlantDivergedError` with it.
_LAST_WARNING: list[str] = []


def _warned(message: str) -> None:
    _LAST_WARNING[:] = [str(message).strip()]


mujoco.set_mju_user_warning(_warned)


@dataclass(frozen=True)
class Mismatch:
    """Differences between the plant and the controller's model.

    Attributes:
        payload_mass: a point mass [kg] at ``payload_offset`` [m] in the flange frame
            (:func:`flange_frame`: at the end-effector's origin, ``z`` along the last joint's
            axis pointing out of the arm), which means the same on every arm.
        mass_scale: factor on every link's mass and rotational inertia.
        damping: viscous joint damping [N·m·s/rad]; ``friction``: Coulomb friction [N·m];
            ``armature``: rotor inertia added to each joint [kg·m²].
        noise_q, noise_dq: standard deviation of Gaussian measurement noise [rad], [rad/s],
            drawn from a generator seeded with ``seed``.
        delay: apply each torque one control period late (the first period gets the first torque).
    """

    payload_mass: float = 0.0
    payload_offset: tuple[float, float, float] = (0.0, 0.0, 0.0)
    mass_scale: float = 1.0
    damping: float = 0.0
    friction: float = 0.0
    armature: float = 0.0
    noise_q: float = 0.0
    noise_dq: float = 0.0
    seed: int = 0
    delay: bool = False


#: The plant is the controller's model.
NOMINAL = Mismatch()
#: The mismatch plant of ``docs/paper-notes.md``: 0.5 kg 5 cm beyond the flange (the UR5's tool0 z),
#: links ×1.1, 0.5 N·m·s/rad damping.
MISMATCH = Mismatch(payload_mass=0.5, payload_offset=(0.0, 0.0, 0.05), mass_scale=1.1, damping=0.5)


def _quat(R: np.ndarray) -> np.ndarray:
    q = np.zeros(4)
    mujoco.mju_mat2Quat(q, np.ascontiguousarray(R).ravel())
    return q


def flange_frame(robot: RobotModel) -> tuple[np.ndarray, np.ndarray]:
    """``(R, p)``: the flange frame in the end-effector frame's parent joint frame.

    Its origin is the end-effector frame's; its ``z`` is the last joint's axis, pointing from
    that joint toward the end effector (out of the arm; for a joint whose axis is
    perpendicular to that offset, the end-effector frame's own ``z`` side); its ``x`` is the
    end-effector frame's ``x`` made perpendicular to ``z``; where the end-effector frame's own
    ``z`` is that axis already (the UR arms' ``tool0``), it is the end-effector frame.
    """
    model = robot.model
    frame = model.frames[robot.frame_id]
    joint = model.joints[frame.parentJoint]
    kind = joint.shortname()
    if kind[-1] in "XYZ" and not kind.endswith("Unaligned"):
        axis = np.eye(3)["XYZ".index(kind[-1])]
    else:
        axis = np.array(joint.extract().axis, dtype=float)
    p = np.array(frame.placement.translation)
    R_f = np.array(frame.placement.rotation)
    side = axis @ p if abs(axis @ p) > 1e-9 else axis @ R_f[:, 2]
    z = axis * (1.0 if side >= 0 else -1.0)
    if R_f[:, 2] @ z > 1.0 - 1e-9:  # the end-effector frame is a flange frame already (the UR's tool0)
        return R_f, p
    x = R_f[:, 0] - (R_f[:, 0] @ z) * z
    if np.linalg.norm(x) < 1e-9:
        x = R_f[:, 1] - (R_f[:, 1] @ z) * z
    x /= np.linalg.norm(x)
    return np.column_stack([x, np.cross(z, x), z]), p


def integrator_for(robot: RobotModel, damping: np.ndarray, timestep: float) -> tuple[int, str]:
    """The integrator of a URDF plant: RK4, or implicit-in-velocity where RK4 would diverge.

    Viscous damping ``D`` makes the fastest mode decay at the largest eigenvalue ``λ`` of
    ``M⁻¹D`` (the coupled arm's, not a joint's alone: a light wrist between heavier links has
    a smaller mode than any diagonal entry of ``M``). ``M`` is taken at ``q = 0`` and at the
    ends of the joints' ranges (clipped to ±π), a bound good enough for a choice. RK4 is kept
    while ``λh`` stays below half of :data:`RK4_STABILITY`. Returns MuJoCo's integrator and
    the reason.
    """
    import pinocchio as pin

    data = robot.model.createData()
    lo, hi = np.clip(robot.lower, -np.pi, np.pi), np.clip(robot.upper, -np.pi, np.pi)
    worst = 0.0
    for q in (np.zeros(robot.n), lo, hi):
        mass = pin.crba(robot.model, data, q)
        mass = np.triu(mass) + np.triu(mass, 1).T
        worst = max(worst, float(np.max(np.linalg.eigvals(np.linalg.solve(mass, np.diag(damping))).real)))
    ratio = worst * timestep
    if ratio <= RK4_STABILITY / 2:
        return int(mujoco.mjtIntegrator.mjINT_RK4), f"RK4 (the fastest damped mode's λh is {ratio:.3g})"
    return (
        int(mujoco.mjtIntegrator.mjINT_IMPLICITFAST),
        f"implicitfast: the fastest damped mode's λh is {ratio:.3g}, where RK4 is stable below {RK4_STABILITY:g}",
    )


#: Where MuJoCo's compiler names the element it rejects.
_ELEMENT = re.compile(r"Element name '([^']*)'")


def _cause(exc: Exception) -> str:
    """MuJoCo's complaint: its first line, without the ``Error:`` prefix."""
    text = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
    return text.removeprefix("Error: ").strip()


def _moved_by(body: mujoco.MjsBody) -> str:
    """The nearest joint moving ``body`` (its own or an ancestor's), or ``""``: the body is welded to the world."""
    while body.name != "world":
        if body.joints:
            return body.joints[0].name
        body = body.parent
    return ""


def _rejected_inertia(body: mujoco.MjsBody, compiler: mujoco.MjsCompiler) -> str:
    """What MuJoCo says of ``body``'s explicit inertia on a static body of its own (``""``: nothing)."""
    trial = mujoco.MjSpec()
    trial.compiler.balanceinertia = compiler.balanceinertia
    alone = trial.worldbody.add_body()
    alone.mass, alone.explicitinertial = body.mass, True
    alone.inertia[:] = body.inertia
    alone.fullinertia[:] = body.fullinertia
    try:
        trial.compile()
    except ValueError as exc:
        return _cause(exc)
    return ""


def _repair_static_inertias(spec: mujoco.MjSpec, notes: list[str]) -> None:
    """Make each body no controlled joint moves whose inertia MuJoCo rejects a point mass; a note per cause."""
    repaired: dict[str, list[str]] = {}
    for body in spec.bodies:
        if body.name == "world" or not body.explicitinertial or _moved_by(body):
            continue
        why = _rejected_inertia(body, spec.compiler)
        if why:
            repaired.setdefault(why, []).append(body.name)
            body.fullinertia[:] = [np.nan, 0.0, 0.0, 0.0, 0.0, 0.0]  # undefined: the diagonal below is used
            body.inertia[:] = [0.0, 0.0, 0.0]
    for why, names in repaired.items():
        notes.append(
            f"MuJoCo rejects the inertia of {', '.join(names)} ({why}); no controlled joint moves "
            f"{'them' if len(names) > 1 else 'it'} (welded to the world, not acting on the arm), so the plant "
            "has a point mass of the same mass at the same centre there"
        )


def _build_error(robot: RobotModel, spec: mujoco.MjSpec | None, exc: Exception) -> PlantBuildError:
    """MuJoCo's failure to parse or compile the plant as the project's error, naming the element."""
    found = _ELEMENT.search(str(exc))
    element, cause = (found.group(1) if found else ""), _cause(exc)
    body = next((b for b in spec.bodies if b.name == element), None) if spec is not None else None
    joint = _moved_by(body) if body is not None and ("inertia" in cause or "mass" in cause) else ""
    remedy = (
        f"the body is moved by joint {joint!r}, so the plant keeps its inertia as the file gives it: correct "
        f"{element!r}'s inertial in the file (a mass > 0, principal moments > 0, each at most the sum of the "
        "other two)"
        if joint
        else ""
    )
    return PlantBuildError(robot.source, element, cause, remedy)


def _spec_from_file(robot: RobotModel) -> mujoco.MjSpec:
    try:
        return _parse_file(robot)
    except ValueError as exc:
        raise _build_error(robot, None, exc) from exc


def _parse_file(robot: RobotModel) -> mujoco.MjSpec:
    if robot.source_format == "mjcf":
        spec = mujoco.MjSpec.from_file(str(robot.source))
        for actuator in list(spec.actuators):
            spec.delete(actuator)
        for key in list(spec.keys):
            spec.delete(key)
        return spec
    text = robot.source.read_text(encoding="utf-8").replace("package://example-robot-data/robots/", f"{robots_dir()}/")
    return mujoco.MjSpec.from_string(text)


def _drop_meshes(spec: mujoco.MjSpec) -> list[str]:
    """Remove the meshes MuJoCo cannot read, and the geoms that use them; what was dropped."""
    dropped = []
    for mesh in list(spec.meshes):
        if not mesh.file or mesh.file.lower().endswith(READABLE_MESHES):
            continue
        for geom in [g for g in spec.geoms if g.meshname == mesh.name]:
            spec.delete(geom)
        dropped.append(mesh.file.rsplit("/", 1)[-1])
        spec.delete(mesh)
    return dropped


def build_spec(
    robot: RobotModel,
    mismatch: Mismatch = NOMINAL,
    timestep: float = 0.001,
    collisions: bool = COLLISIONS,
    integrator: int | None = None,
    notes: list[str] | None = None,
) -> mujoco.MjSpec:
    """The MuJoCo spec of ``robot`` with motors, an end-effector site and ``mismatch`` (see the module).

    ``notes`` (a list) receives what was changed beyond that: dropped meshes, repaired static
    inertias, the integrator.
    """
    notes = [] if notes is None else notes
    spec = _spec_from_file(robot)
    dropped = _drop_meshes(spec)
    if dropped:
        notes.append(f"meshes MuJoCo cannot read were dropped (visual only here): {', '.join(sorted(set(dropped)))}")
    spec.option.timestep = timestep
    if not collisions:
        spec.option.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_CONTACT)
    joints = {j.name: j for j in spec.joints}
    locked = set(robot.locked) & set(joints)
    for eq in list(spec.equalities):  # a URDF's mimic joints couple locked fingers
        if {eq.name1, eq.name2} & locked:
            spec.delete(eq)
    for name in locked:
        spec.delete(joints.pop(name))
    _repair_static_inertias(spec, notes)
    missing = [name for name in robot.joint_names if name not in joints]
    if missing:  # pragma: no cover - MuJoCo keeps every moving joint of the file
        raise RuntimeError(f"MuJoCo's model of {robot.source} has no joint {missing[0]!r}")
    terms = robot.terms
    damping = np.asarray(terms.damping) + mismatch.damping
    for j, name in enumerate(robot.joint_names):
        joint = joints[name]
        joint.damping = [float(damping[j]), 0.0, 0.0]  # linear coefficient (MuJoCo 4: damping polynomial)
        joint.frictionloss = float(terms.friction[j] + mismatch.friction)
        joint.armature = float(terms.armature[j] + mismatch.armature)
        motor = spec.add_actuator()
        motor.name = f"motor_{name}"
        motor.target = name
        motor.trntype = mujoco.mjtTrn.mjTRN_JOINT
        motor.gear[0] = 1.0
        motor.ctrllimited = 0
        motor.forcelimited = 0
    if integrator is None and robot.source_format == "urdf":
        integrator, why = integrator_for(robot, damping, timestep)
        notes.append(f"integrator: {why}")
    if integrator is not None:
        spec.option.integrator = integrator
    for body in spec.bodies:
        if body.name != "world":
            body.mass *= mismatch.mass_scale
            body.inertia[:] = np.asarray(body.inertia) * mismatch.mass_scale
            body.fullinertia[:] = np.asarray(body.fullinertia) * mismatch.mass_scale
    frame = robot.model.frames[robot.frame_id]
    parent = flange_body(spec, robot)
    site = parent.add_site()
    site.name = f"ee_{robot.frame}"
    site.pos = frame.placement.translation
    site.quat = _quat(frame.placement.rotation)
    if mismatch.payload_mass > 0:
        R_fl, p_fl = flange_frame(robot)
        load = parent.add_body()
        load.name = "payload"
        load.pos = p_fl + R_fl @ np.asarray(mismatch.payload_offset, dtype=float)
        load.mass = mismatch.payload_mass
        load.ipos = [0.0, 0.0, 0.0]  # the point mass sits at the body origin
        load.iquat = [1.0, 0.0, 0.0, 0.0]
        load.inertia = [1e-9, 1e-9, 1e-9]
        load.explicitinertial = True
    return spec


def flange_body(spec: mujoco.MjSpec, robot: RobotModel) -> mujoco.MjsBody:
    """The body of ``spec`` the end-effector frame moves with (the last joint's), where a tool is fixed."""
    joint_name = robot.model.names[robot.model.frames[robot.frame_id].parentJoint]
    parent = next((b for b in spec.bodies if any(j.name == joint_name for j in b.joints)), None)
    if parent is None:  # pragma: no cover - MuJoCo keeps every moving joint
        raise RuntimeError(f"no MuJoCo body moves with joint {joint_name!r}")
    return parent


class Plant:
    """The simulated arm: reset, measure, apply a torque for a control period, read the pose.

    Args:
        robot: the robot (its file, joint names, joint terms, effort limits, end-effector frame).
        mismatch: what differs from the controller's model.
        timestep: physics step [s], the largest: a period shorter than :data:`MIN_SUBSTEPS` of them
            is integrated in that many equal steps (:meth:`apply`).
        saturate: clip torques at the effort limits (and count it).
        collisions: contacts between the geoms (default :data:`COLLISIONS`: off).
        integrator: MuJoCo's ``mjtIntegrator`` to use; ``None``: :func:`integrator_for` for a
            URDF, the file's own for an MJCF.
        scene: what is added around the arm (:class:`~.contact_scene.ContactScene`: a tool, a
            sensor, a table), with its ``edit(spec, robot, flange_body)`` and ``bind(model)``.

    Attributes:
        notes: what the plant changed beyond the module's list (dropped meshes, inertias of
            static bodies MuJoCo rejects, the integrator chosen and why), one sentence each.

    Raises:
        PlantBuildError: MuJoCo cannot build the plant from the robot's file (the element named).
    """

    def __init__(
        self,
        robot: RobotModel,
        mismatch: Mismatch = NOMINAL,
        timestep: float = 0.001,
        saturate: bool = True,
        collisions: bool = COLLISIONS,
        integrator: int | None = None,
        scene=None,
    ):
        self.robot, self.mismatch, self.saturate, self.scene = robot, mismatch, saturate, scene
        self.notes: list[str] = []
        spec = build_spec(robot, mismatch, timestep, collisions, integrator, self.notes)
        if scene is not None:
            scene.edit(spec, robot, flange_body(spec, robot))
        try:
            self.model = spec.compile()
        except ValueError as exc:
            raise _build_error(robot, spec, exc) from exc
        if scene is not None:
            scene.bind(self.model)
        self.data = mujoco.MjData(self.model)
        self.limit = np.asarray(robot.effort_limit, dtype=float)
        self.timestep = float(timestep)
        self._site = self.model.site(f"ee_{robot.frame}").id
        self._dof_joint = [self.model.joint(int(self.model.dof_jntid[i])).name for i in range(self.model.nv)]
        self._damping = self.model.dof_damping.copy()
        self._stiffness = self.model.jnt_stiffness.copy()
        self._spring = self.model.qpos_spring.copy()
        self.reset(np.zeros(robot.n))

    @property
    def time(self) -> float:
        """Simulated time [s]."""
        return float(self.data.time)

    def reset(self, q0, dq0=None) -> None:
        """Start at ``q0`` [rad] with velocity ``dq0`` [rad/s] (default at rest)."""
        self.release()
        mujoco.mj_resetData(self.model, self.data)
        self.data.qpos[:] = q0
        self.data.qvel[:] = 0.0 if dq0 is None else dq0
        mujoco.mj_forward(self.model, self.data)
        self._warnings = self._warning_counts()
        self.saturated = 0
        self._rng = np.random.default_rng(self.mismatch.seed)
        self._pending = None

    def state(self) -> tuple[np.ndarray, np.ndarray]:
        """True joint positions [rad] and velocities [rad/s]."""
        return self.data.qpos.copy(), self.data.qvel.copy()

    def measure(self) -> tuple[np.ndarray, np.ndarray]:
        """Measured joint state: the true one plus the configured noise."""
        q, dq = self.state()
        if self.mismatch.noise_q:
            q = q + self._rng.normal(scale=self.mismatch.noise_q, size=q.shape)
        if self.mismatch.noise_dq:
            dq = dq + self._rng.normal(scale=self.mismatch.noise_dq, size=dq.shape)
        return q, dq

    def measure_wrench(self) -> np.ndarray:
        """The wrist sensor's reading ``(f, m)`` [N, N·m] (:meth:`~.contact_scene.ContactScene.wrench`)."""
        if self.scene is None or not hasattr(self.scene, "wrench"):
            why = "this plant has no wrist sensor to read: build it with scene=ContactScene(...) (sim.contact_scene)"
            raise ConfigError("scene", why)
        return self.scene.wrench(self.data)

    def pose(self) -> np.ndarray:
        """True pose (4×4) of the end-effector frame in the base frame [m]."""
        T = np.eye(4)
        T[:3, :3] = self.data.site_xmat[self._site].reshape(3, 3)
        T[:3, 3] = self.data.site_xpos[self._site]
        return T

    def hold(self, joint: int, position: float, stiffness: float = 1e4, damping: float = 20.0) -> None:
        """Hold ``joint`` (0-based) near ``position`` [rad] by a stiff spring-damper, as a stop.

        ``stiffness`` [N·m/rad] and ``damping`` [N·m·s/rad] act at the physics rate (MuJoCo's
        joint spring), on top of any configured damping, until :meth:`release`.
        """
        self.model.jnt_stiffness[joint] = stiffness
        self.model.qpos_spring[joint] = position
        self.model.dof_damping[joint] = self._damping[joint] + damping

    def release(self) -> None:
        """Remove every :meth:`hold`: the model's own stiffness, spring position and damping."""
        self.model.jnt_stiffness[:] = self._stiffness
        self.model.qpos_spring[:] = self._spring
        self.model.dof_damping[:] = self._damping

    def apply(self, tau, duration: float, min_steps: int = MIN_SUBSTEPS) -> np.ndarray:
        """Hold ``tau`` [N·m] for ``duration`` [s]: whole physics steps, at least ``min_steps`` of them.

        ``duration`` is a multiple of :attr:`timestep`, or shorter than ``min_steps`` of them and then
        integrated in ``min_steps`` equal steps (:data:`MIN_SUBSTEPS`: a 1 kHz period in ten
        0.1 ms steps). Returns the torque actually applied (clipped at the effort limits, delayed
        by one period if configured).
        """
        tau = np.asarray(tau, dtype=float)
        if self.mismatch.delay:
            tau, self._pending = (tau if self._pending is None else self._pending), tau
        if self.saturate and np.any(np.abs(tau) > self.limit):
            self.saturated += 1
            tau = np.clip(tau, -self.limit, self.limit)
        steps = int(round(duration / self.timestep))
        if steps < min_steps:
            steps = min_steps
        elif abs(steps * self.timestep - duration) > 1e-12:
            raise ValueError(f"the control period {duration} s is not a multiple of the physics step {self.timestep} s")
        self.model.opt.timestep = duration / steps
        self.data.ctrl[:] = tau
        start = self.time
        mujoco.mj_step(self.model, self.data, nstep=steps)
        self._check(start, duration)
        return tau

    _WATCHED = ("mjWARN_BADQACC", "mjWARN_BADQVEL", "mjWARN_BADQPOS")

    def _warning_counts(self) -> tuple[int, ...]:
        return tuple(int(self.data.warning[int(getattr(mujoco.mjtWarning, w))].number) for w in self._WATCHED)

    def _check(self, start: float, duration: float) -> None:
        """Raise :class:`~mpci_codegen.errors.PlantDivergedError` on a MuJoCo warning or a non-finite state.

        MuJoCo resets the state (and its clock) when it warns, so the time reported is the
        start of the period ``[start, start + duration]`` it happened in.
        """
        counts = self._warning_counts()
        hint = (
            "a stiffer integrator (Plant(integrator=mujoco.mjtIntegrator.mjINT_IMPLICITFAST)), a smaller "
            "timestep, or smaller gains may hold it"
        )
        for name, now, before in zip(self._WATCHED, counts, self._warnings, strict=True):
            if now > before:
                info = int(self.data.warning[int(getattr(mujoco.mjtWarning, name))].lastinfo)
                joint = self._dof_joint[info] if 0 <= info < len(self._dof_joint) else ""
                said = f" ({_LAST_WARNING[0]})" if _LAST_WARNING else ""
                cause = f"MuJoCo's {name}{said} within the period of {duration:g} s from there (MuJoCo reset the state)"
                raise PlantDivergedError(joint, start, cause, hint)
        for label, x in (("velocity", self.data.qvel), ("position", self.data.qpos)):
            bad = np.flatnonzero(~np.isfinite(x))
            if bad.size:
                joint = self._dof_joint[int(bad[0])]
                raise PlantDivergedError(joint, start, f"the joint {label} is not finite by the period's end", hint)


#: The named plants of ``--plant``.
PLANTS = {"nominal": NOMINAL, "mismatch": MISMATCH}


def mismatch_from(plant: str | Path) -> tuple[str, Mismatch]:
    """The plant's name and :class:`~.plant.Mismatch` from ``nominal``, ``mismatch`` or a TOML file."""
    if str(plant) in PLANTS:
        return str(plant), PLANTS[str(plant)]
    path = Path(plant)
    if not path.is_file():
        raise ConfigError(
            "plant", f'must be "nominal", "mismatch" or a TOML file with a [mismatch] table; got {plant!r}'
        )
    try:
        table = tomllib.loads(path.read_text(encoding="utf-8")).get("mismatch")
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError("plant", f"{path} is not valid TOML: {exc}") from exc
    known = [f.name for f in dataclasses.fields(Mismatch)]
    if not isinstance(table, dict) or any(k not in known for k in table):
        raise ConfigError("mismatch", f"{path} needs a [mismatch] table with keys among {', '.join(known)}")
    values = {k: tuple(v) if isinstance(v, list) else v for k, v in table.items()}
    return path.stem, Mismatch(**values)
