"""The contact scene (sim/contact_scene.py): the table's stiffness in N/m is the scenario's, the sensor reads the mount.

The FR3 holds its tip on the table with gravity compensated by the plant's own bias forces
and a known push ``Jᵀ F`` down, and damping on the joints, until it is at rest.
"""

import copy
from importlib import resources

import mujoco
import numpy as np
import pytest
from mpci_codegen.sim.contact_scene import ContactScene, Table, Tool
from mpci_codegen.sim.plant import Plant

from mpci_codegen.config import load_config
from mpci_codegen.control.posture import range_middle
from mpci_codegen.errors import ConfigError
from mpci_codegen.model.robot import robot_for

PUSH = 10.0  # [N], down


@pytest.fixture(scope="module")
def fr3():
    with resources.as_file(resources.files("mpci_codegen") / "configs" / "fr3.toml") as path:
        return robot_for(load_config(path))


_PRESSED: dict = {}


def _pressed(robot, stiffness: float, seconds: float = 4.0):
    """The plant at rest with its tip pushed down by PUSH onto a table 2 mm under the tip of the range middle.

    Built once per stiffness (the tests read it, or step a copy of its data).
    """
    if stiffness not in _PRESSED:
        _PRESSED[stiffness] = _press(robot, stiffness, seconds)
    return _PRESSED[stiffness]


def _press(robot, stiffness: float, seconds: float):
    q0 = range_middle(robot)
    probe = Plant(robot, scene=ContactScene(Table(height=-5.0)))
    probe.reset(q0)
    tip = probe.scene.tip(probe.data)
    table = Table(height=tip[2] - Tool().radius - 0.002, stiffness=stiffness, centre=(tip[0], tip[1]))
    plant = Plant(robot, scene=ContactScene(table))
    plant.reset(q0)
    m, d, scene = plant.model, plant.data, plant.scene
    jac = np.zeros((3, m.nv))
    for _ in range(int(seconds / 0.001)):
        mujoco.mj_jacGeom(m, d, jac, None, scene._ids["tip"])
        plant.apply(d.qfrc_bias - jac.T @ np.array([0.0, 0.0, PUSH]) - 5.0 * d.qvel, 0.001)
    return plant


@pytest.mark.parametrize("stiffness", [1e4, 1e5])
def test_the_tables_stiffness_is_the_scenarios(fr3, stiffness):
    plant = _pressed(fr3, stiffness)
    scene, m, d = plant.scene, plant.model, plant.data
    assert np.linalg.norm(d.qvel) < 1e-4  # at rest
    force, depth = scene.normal_force(m, d), scene.penetration(d)
    assert force == pytest.approx(PUSH, rel=1e-3)
    assert force / depth == pytest.approx(stiffness, rel=2e-3)


@pytest.mark.parametrize("stiffness", [1e4, 1e5])
def test_the_table_is_a_spring_and_a_damper_not_a_wall(fr3, stiffness):
    """10 N more push for one 1 ms period: the spring and the damper take it up over time, not at once.

    A wall (MuJoCo's usual impedance, 0.95) passes 94 % of it to the contact force within the period.
    """
    plant = _pressed(fr3, stiffness)
    m, scene = plant.model, plant.scene
    d = copy.copy(plant.data)  # the pressed plant stays as it is for the other tests
    jac = np.zeros((3, m.nv))
    mujoco.mj_jacGeom(m, d, jac, None, scene._ids["tip"])
    before = scene.normal_force(m, d)
    d.ctrl[:] = d.qfrc_bias - jac.T @ np.array([0.0, 0.0, PUSH + 10.0])
    mujoco.mj_step(m, d, nstep=round(0.001 / m.opt.timestep))  # one 1 ms period at the plant's step
    mujoco.mj_forward(m, d)
    assert scene.normal_force(m, d) - before < 0.5 * 10.0


def test_the_sensor_reads_what_crosses_the_mount(fr3):
    """At rest: the flange's force on the tool balances the table's push and the tool's weight."""
    plant = _pressed(fr3, 1e5)
    scene, d = plant.scene, plant.data
    R = d.site_xmat[scene._ids["site"]].reshape(3, 3)
    weight = scene.tool.mass * 9.81
    expected = np.array([0.0, 0.0, weight - scene.normal_force(plant.model, d)])
    np.testing.assert_allclose(R @ scene.wrench(d)[:3], expected, atol=2e-3)


class _LinkGeom(ContactScene):
    """The scene with a 20 cm box on the flange's link, as a file with collision geoms would have."""

    def edit(self, spec, robot, flange_body):
        box = flange_body.add_geom()
        box.name, box.type, box.size = "link_box", mujoco.mjtGeom.mjGEOM_BOX, [0.1, 0.1, 0.1]
        super().edit(spec, robot, flange_body)


def test_only_the_tip_touches_the_table(fr3):
    """A table through the tool and the flange's link (its 5 cm slab 2 cm above the tip): only the tip is in contact."""
    q0 = range_middle(fr3)
    probe = Plant(fr3, scene=ContactScene(Table(height=-5.0)))
    probe.reset(q0)
    high = Table(height=probe.scene.tip(probe.data)[2] + 0.02, centre=(0.0, 0.0), size=(2.0, 2.0))
    plant = Plant(fr3, scene=_LinkGeom(high))
    plant.reset(q0)
    m, d = plant.model, plant.data
    table, box, tip = m.geom("table").id, m.geom("link_box").id, plant.scene._ids["tip"]
    assert mujoco.mj_geomDistance(m, d, box, table, 0.1, None) < 0  # the link's box is in the table too
    assert d.ncon >= 1 and all(tip in (c.geom1, c.geom2) for c in d.contact[: d.ncon])


@pytest.mark.parametrize(
    ("make", "field"),
    [
        (lambda: Table(height=0.1, stiffness=-1.0), "table.stiffness"),
        (lambda: Table(height=float("nan")), "table.height"),
        (lambda: Table(height=0.1, friction=0.0), "table.friction"),
        (lambda: Tool(mass=0.0), "tool.mass"),
        (lambda: Tool(radius=float("inf")), "tool.radius"),
    ],
)
def test_a_bad_scene_is_refused_naming_the_field(make, field):
    with pytest.raises(ConfigError, match=field.replace(".", r"\.")):
        make()


def test_the_loop_adds_its_sensor_noise_seeded(fr3):
    """fci's wrist sensor: 0.05 N and 0.002 N·m of white noise, the same after a reset; none without a sensor."""
    from mpci_codegen.sim.robot_loop import PRESETS, RobotLoop

    plant = Plant(fr3, scene=ContactScene(Table(height=-5.0)))
    arm = RobotLoop(plant, PRESETS["fci"], 0.001)
    arm.reset(range_middle(fr3))
    exact = plant.measure_wrench()
    noise = np.array([arm.measure_wrench() - exact for _ in range(4000)])
    np.testing.assert_allclose(noise.std(axis=0), [0.05] * 3 + [0.002] * 3, rtol=0.05)
    gain = arm.gain.copy()
    arm.reset(range_middle(fr3))
    np.testing.assert_array_equal(arm.measure_wrench() - exact, noise[0])  # reproducible
    np.testing.assert_array_equal(arm.gain, gain)
    with pytest.raises(ConfigError, match="scene: this plant has no wrist sensor"):
        Plant(fr3).measure_wrench()
