"""The contact scene: a table, a rigid tool ending in a sphere, and a six-axis force/torque sensor.

:class:`ContactScene` edits the plant's ``MjSpec`` (:class:`~.plant.Plant`'s ``scene``):

* **the tool**: a rigid body fixed to the flange (:func:`~.plant.flange_frame`: at the
  end-effector frame, ``z`` out of the arm), :attr:`Tool.mass` at :attr:`Tool.com` in the flange
  frame, ending in a sphere of :attr:`Tool.radius` whose centre is :attr:`Tool.length` along the
  flange's ``z``. Its inertia is the solid sphere's of the same mass about its centre of mass;
  the controller's model knows none of it (the law compensates the tool's weight itself);
* **the sensor**: a site on the tool at the flange, MuJoCo's ``force`` and ``torque`` sensors on
  it: the wrench that crosses the mount, in the flange frame (the tool's weight and inertia
  included, as a wrist sensor measures it; :meth:`ContactScene.wrench`);
* **the table**: a box whose top face is the plane ``z = Table.height`` of the base frame, and
  one explicit contact pair, tip and table, with friction :attr:`Table.friction`, an elliptic
  cone, and MuJoCo's direct stiffness and damping chosen so that the surface's normal stiffness
  is :attr:`Table.stiffness` [N/m] and its damping :attr:`Table.damping` [N·s/m] (:func:`solref`);
  every other geom collides with nothing.

MuJoCo's soft contact with an impedance ``d`` (here constant and low, :data:`IMPEDANCE`) and direct
reference parameters ``solref = (−s, −c)`` pushes back, at rest, with
``f = (s r + c ṙ) / ((1 − d) A)``: ``r`` the penetration, ``A`` the contact's inverse mass as
MuJoCo approximates it (``efc_diagApprox``, from the bodies' ``body_invweight0``: fixed once the
model is compiled, whatever the arm's posture). :func:`solref` inverts that, so the stiffness
in N/m is the scenario's, measured in ``tests/sim/test_contact_scene.py``.

Units: m, kg, N, N·m, s.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import mujoco
import numpy as np

from mpci_codegen.errors import ConfigError
from mpci_codegen.model.robot import RobotModel

from .plant import _quat, flange_frame

__all__ = ["IMPEDANCE", "Table", "Tool", "ContactScene", "solref"]

#: MuJoCo's contact impedance ``d``, constant over the penetration (``solimp = (d, d, 1 mm, 0.5, 2)``). Low, so that
#: the surface is a spring and a damper in its dynamics too: MuJoCo's contact force is
#: ``(a_ref − a₀) / (A + R)`` with ``R = A (1 − d)/d``, and with its usual ``d`` of 0.9–0.95 it takes up most of
#: the acceleration ``a₀`` pushed into it at once, as a wall would: a 10 N push added for 1 ms raised the contact
#: force by 9.4 N at ``d`` = 0.95, by 1.1 N (the damping's) at 0.01 on 1e4 N/m. A force law tried on the former
#: bounced at half the control rate.
IMPEDANCE = 0.01
_TOOL, _TIP, _TABLE, _SITE = "tool", "tool_tip", "table", "ft_sensor"


def _positive(name: str, value: float, unit: str) -> float:
    if not (isinstance(value, int | float) and np.isfinite(value) and value > 0):
        raise ConfigError(name, f"must be a finite number > 0 [{unit}], got {value!r}")
    return float(value)


@dataclass(frozen=True)
class Table:
    """The surface: the top face of a box at ``z = height`` in the base frame [m].

    Attributes:
        height: the surface's height in the base frame [m].
        stiffness: its normal stiffness [N/m] (the scenario's 1e4 or 1e5).
        damping: its normal damping [N·s/m]; ``None``: critical for a 1 kg effective mass,
            ``2 √(stiffness · 1 kg)``.
        friction: Coulomb friction between tip and table (μ).
        centre: the box's centre in the plane ``(x, y)`` [m]; ``size``: its half extents in ``x``
            and ``y`` [m] (it is 5 cm thick).
    """

    height: float
    stiffness: float = 1e4
    damping: float | None = None
    friction: float = 0.3
    centre: tuple[float, float] = (0.5, 0.0)
    size: tuple[float, float] = (0.5, 0.5)

    def __post_init__(self) -> None:
        if not (isinstance(self.height, int | float) and np.isfinite(self.height)):
            raise ConfigError("table.height", f"must be a finite number [m], got {self.height!r}")
        _positive("table.stiffness", self.stiffness, "N/m")
        if self.damping is not None:
            _positive("table.damping", self.damping, "N*s/m")
        _positive("table.friction", self.friction, "1")

    @property
    def normal_damping(self) -> float:
        """The damping in force [N·s/m]: :attr:`damping`, or critical for a 1 kg effective mass."""
        return float(self.damping) if self.damping is not None else 2.0 * np.sqrt(self.stiffness * 1.0)


@dataclass(frozen=True)
class Tool:
    """A rigid tool on the flange ending in a sphere (the issue's probe: 0.3 kg, a 1 cm sphere).

    Attributes:
        mass: [kg]; com: its centre of mass in the flange frame [m] (default half way to the tip).
        length: from the flange to the sphere's centre along the flange's ``z`` [m].
        radius: the sphere's radius [m].
    """

    mass: float = 0.3
    length: float = 0.1
    radius: float = 0.01
    com: tuple[float, float, float] | None = None

    def __post_init__(self) -> None:
        for name, unit in (("mass", "kg"), ("length", "m"), ("radius", "m")):
            _positive(f"tool.{name}", getattr(self, name), unit)

    @property
    def centre_of_mass(self) -> np.ndarray:
        """:attr:`com`, or half way from the flange to the sphere's centre [m]."""
        return np.array(self.com if self.com is not None else (0.0, 0.0, self.length / 2), dtype=float)


def solref(stiffness: float, damping: float, inverse_mass: float, impedance: float = IMPEDANCE) -> list[float]:
    """MuJoCo's direct ``solref = (−s, −c)`` for a contact of ``stiffness`` [N/m] and ``damping`` [N·s/m].

    ``inverse_mass``: the contact's ``efc_diagApprox`` [1/kg]; ``impedance``: its constant ``d``.
    At rest MuJoCo's contact force is ``(s r + c ṙ) / ((1 − d) A)`` (the module docstring).
    """
    scale = (1.0 - impedance) * inverse_mass
    return [-stiffness * scale, -damping * scale]


@dataclass
class ContactScene:
    """The scene's edits of a plant's spec (:meth:`edit`) and what the plant reads of it (:meth:`bind`)."""

    table: Table
    tool: Tool = field(default_factory=Tool)

    def edit(self, spec: mujoco.MjSpec, robot: RobotModel, flange_body: mujoco.MjsBody) -> None:
        """Add the tool, the sensor, the table and the tip–table pair to ``spec``; contacts on, only that pair."""
        spec.option.disableflags &= ~int(mujoco.mjtDisableBit.mjDSBL_CONTACT)
        spec.option.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
        for geom in spec.geoms:  # the arm's own geoms touch nothing
            geom.contype, geom.conaffinity = 0, 0
        R_fl, p_fl = flange_frame(robot)
        tool = flange_body.add_body()
        tool.name, tool.pos, tool.quat = _TOOL, p_fl, _quat(R_fl)
        site = tool.add_site()  # on the tool, at the flange: its sensors read what crosses the mount
        site.name = _SITE
        t = self.tool
        tool.mass, tool.ipos, tool.iquat = t.mass, t.centre_of_mass, [1.0, 0.0, 0.0, 0.0]
        tool.inertia = [0.4 * t.mass * t.radius**2] * 3
        tool.explicitinertial = True
        tip = tool.add_geom()
        tip.name, tip.type, tip.size = _TIP, mujoco.mjtGeom.mjGEOM_SPHERE, [t.radius, 0.0, 0.0]
        tip.pos, tip.contype, tip.conaffinity, tip.mass, tip.density = [0.0, 0.0, t.length], 0, 0, 0.0, 0.0
        board = spec.worldbody.add_geom()
        board.name, board.type = _TABLE, mujoco.mjtGeom.mjGEOM_BOX
        board.size = [self.table.size[0], self.table.size[1], 0.025]
        board.pos = [self.table.centre[0], self.table.centre[1], self.table.height - 0.025]
        board.contype, board.conaffinity = 0, 0
        for name, kind in (("ft_force", mujoco.mjtSensor.mjSENS_FORCE), ("ft_torque", mujoco.mjtSensor.mjSENS_TORQUE)):
            sensor = spec.add_sensor()
            sensor.name, sensor.type, sensor.objtype, sensor.objname = name, kind, mujoco.mjtObj.mjOBJ_SITE, _SITE
        pair = spec.add_pair()
        pair.name, pair.geomname1, pair.geomname2, pair.condim = "tip_table", _TIP, _TABLE, 3
        pair.friction = [self.table.friction, self.table.friction, 0.0, 0.0, 0.0]
        pair.solimp = [IMPEDANCE, IMPEDANCE, 0.001, 0.5, 2.0]
        pair.solref = [-1.0, -1.0]  # set by bind, once the model's inverse masses are known

    def bind(self, model: mujoco.MjModel) -> None:
        """Set the pair's ``solref`` from the compiled model's inverse mass of the tool (:func:`solref`)."""
        tool = model.body(_TOOL).id
        inverse_mass = float(model.body_invweight0[tool, 0])  # the table is the world's: 0
        pair = model.pair("tip_table").id
        model.pair_solref[pair] = solref(self.table.stiffness, self.table.normal_damping, inverse_mass)
        self._ids = {
            "force": model.sensor("ft_force").adr[0],
            "torque": model.sensor("ft_torque").adr[0],
            "tip": model.geom(_TIP).id,
            "site": model.site(_SITE).id,
        }

    def wrench(self, data: mujoco.MjData) -> np.ndarray:
        """The sensor's reading ``(f, m)`` [N, N·m]: the flange's wrench on the tool, in the flange frame.

        MuJoCo's ``force`` and ``torque`` sensors at a site on the tool at the flange: what the arm
        exerts on the tool through the mount, moments about the flange's origin. At rest in free
        space it holds the tool's weight up; pressed on the table, the table's push is added
        with the opposite sign.
        """
        i, j = self._ids["force"], self._ids["torque"]
        return np.concatenate([data.sensordata[i : i + 3], data.sensordata[j : j + 3]])

    def tip(self, data: mujoco.MjData) -> np.ndarray:
        """The sphere's centre in the base frame [m]."""
        return data.geom_xpos[self._ids["tip"]].copy()

    def penetration(self, data: mujoco.MjData) -> float:
        """How far the sphere is into the table [m] (negative: above it)."""
        return float(self.table.height - (self.tip(data)[2] - self.tool.radius))

    def normal_force(self, model: mujoco.MjModel, data: mujoco.MjData) -> float:
        """The table's push on the tip along the surface normal [N] (0 out of contact)."""
        total, force = 0.0, np.zeros(6)
        for k in range(data.ncon):
            mujoco.mj_contactForce(model, data, k, force)
            total += force[0]
        return total
