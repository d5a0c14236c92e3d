"""A torque-driven MuJoCo model of the arm, built from the robot's URDF with ``MjSpec``.

No hand-written copy of the robot: the URDF is read by MuJoCo's own parser (its
``package://`` mesh prefix pointed at the installed ``example-robot-data``), then the
spec is edited: one motor per joint (gear 1, no control limits: saturation is ours and
is counted), RK4 at 1 ms, a site at the end-effector frame, and the mismatch of
:class:`Mismatch`, none of which the controller knows.

The control torque is held constant over each control period; torques beyond the URDF
effort limits are clipped and every clipped period is counted (``Plant.saturated``).

Units: s, rad, N·m, kg, m.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from mpci_codegen.model.robot import RobotModel, robots_dir

__all__ = ["Mismatch", "NOMINAL", "MISMATCH", "Plant"]


@dataclass(frozen=True)
class Mismatch:
    """Differences between the plant and the controller's model.

    Attributes:
        payload_mass: a point mass [kg] at ``payload_offset`` [m] in the end-effector frame.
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
#: The mismatch plant of ``docs/paper-notes.md``: 0.5 kg 5 cm along tool0's z, links ×1.1, 0.5 N·m·s/rad damping.
MISMATCH = Mismatch(payload_mass=0.5, payload_offset=(0.0, 0.0, 0.05), mass_scale=1.1, damping=0.5)


def _quat(R: np.ndarray) -> np.ndarray:
    q = np.zeros(4)
    mujoco.mju_mat2Quat(q, np.ascontiguousarray(R).ravel())
    return q


def build_spec(robot: RobotModel, mismatch: Mismatch = NOMINAL, timestep: float = 0.001) -> mujoco.MjSpec:
    """The MuJoCo spec of ``robot`` with motors, an end-effector site and ``mismatch``."""
    text = robot.urdf.read_text(encoding="utf-8").replace("package://example-robot-data/robots/", f"{robots_dir()}/")
    spec = mujoco.MjSpec.from_string(text)
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_RK4
    spec.option.timestep = timestep
    joints = {j.name: j for j in spec.joints}
    for name in robot.joint_names:
        joint = joints[name]
        joint.damping = [mismatch.damping, 0.0, 0.0]  # linear coefficient (MuJoCo 4: damping polynomial)
        joint.frictionloss = mismatch.friction
        joint.armature = mismatch.armature
        motor = spec.add_actuator()
        motor.name = f"motor_{name}"
        motor.target = name
        motor.trntype = mujoco.mjtTrn.mjTRN_JOINT
        motor.gear[0] = 1.0
        motor.ctrllimited = 0
    for body in spec.bodies:
        if body.name != "world":
            body.mass *= mismatch.mass_scale
            body.inertia[:] = np.asarray(body.inertia) * mismatch.mass_scale
            body.fullinertia[:] = np.asarray(body.fullinertia) * mismatch.mass_scale
    frame = robot.model.frames[robot.frame_id]
    joint_name = robot.model.names[frame.parentJoint]
    parent = next((b for b in spec.bodies if any(j.name == joint_name for j in b.joints)), None)
    if parent is None:  # pragma: no cover - MuJoCo keeps every moving joint
        raise RuntimeError(f"no MuJoCo body moves with joint {joint_name!r}")
    site = parent.add_site()
    site.name = robot.frame
    site.pos = frame.placement.translation
    site.quat = _quat(frame.placement.rotation)
    if mismatch.payload_mass > 0:
        load = parent.add_body()
        load.name = "payload"
        load.pos = frame.placement.act(np.asarray(mismatch.payload_offset, dtype=float))
        load.mass = mismatch.payload_mass
        load.ipos = [0.0, 0.0, 0.0]  # the point mass sits at the body origin
        load.iquat = [1.0, 0.0, 0.0, 0.0]
        load.inertia = [1e-9, 1e-9, 1e-9]
        load.explicitinertial = True
    return spec


class Plant:
    """The simulated arm: reset, measure, apply a torque for a control period, read the pose.

    Args:
        robot: the robot (its URDF, joint names, effort limits, end-effector frame).
        mismatch: what differs from the controller's model.
        timestep: physics step [s] (RK4).
        saturate: clip torques at the URDF effort limits (and count it).
    """

    def __init__(self, robot: RobotModel, mismatch: Mismatch = NOMINAL, timestep: float = 0.001, saturate: bool = True):
        self.robot, self.mismatch, self.saturate = robot, mismatch, saturate
        self.model = build_spec(robot, mismatch, timestep).compile()
        self.data = mujoco.MjData(self.model)
        self.limit = np.asarray(robot.effort_limit, dtype=float)
        self._site = self.model.site(robot.frame).id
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

    def apply(self, tau, duration: float) -> np.ndarray:
        """Hold ``tau`` [N·m] for ``duration`` [s] (a whole number of physics steps).

        Returns the torque actually applied (clipped at the effort limits, delayed by one
        period if configured).
        """
        tau = np.asarray(tau, dtype=float)
        if self.mismatch.delay:
            tau, self._pending = (tau if self._pending is None else self._pending), tau
        if self.saturate and np.any(np.abs(tau) > self.limit):
            self.saturated += 1
            tau = np.clip(tau, -self.limit, self.limit)
        steps = int(round(duration / self.model.opt.timestep))
        if abs(steps * self.model.opt.timestep - duration) > 1e-12:
            raise ValueError(f"the control period {duration} s is not a multiple of the physics step")
        self.data.ctrl[:] = tau
        mujoco.mj_step(self.model, self.data, nstep=steps)
        return tau
