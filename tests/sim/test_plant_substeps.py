"""A control period shorter than ten physics steps is integrated in ten (sim.plant.MIN_SUBSTEPS).

A real arm is continuous: under a torque held for a period ``Δt`` a joint moves by
``Δt θ̇ + Δt²/2 θ̈``. One semi-implicit Euler step moves it by ``Δt θ̇ + Δt² θ̈``, which the
constrained laws' one-step prediction read as half the acceleration missing.
"""

import numpy as np
import pytest
from mpci_codegen.sim.plant import MIN_SUBSTEPS, Plant


def _advance(plant, dt, min_steps=MIN_SUBSTEPS):
    """The first joint's position change over one period from rest, over ``Δt²/2 θ̈`` (1 for a continuous arm)."""
    q0 = np.zeros(plant.robot.n)
    plant.reset(q0)
    tau = np.zeros(plant.robot.n)
    tau[0] = 5.0  # the base joint: its axis is vertical, so gravity does not act on it
    plant.apply(tau, dt, min_steps)
    q1, dq1 = plant.state()
    acc = dq1[0] / dt  # the period's mean acceleration
    return (q1[0] - q0[0]) / (0.5 * dt * dt * acc)


def test_a_1khz_period_moves_a_joint_as_a_continuous_arm_would(ur5):
    plant = Plant(ur5, integrator=0)  # MuJoCo's semi-implicit Euler, the integrator the MJCF arms bring
    assert _advance(plant, 0.001) == pytest.approx(1.0 + 1.0 / MIN_SUBSTEPS, abs=1e-3)  # ten steps: (N+1)/N
    assert _advance(plant, 0.001, min_steps=1) == pytest.approx(2.0, abs=1e-3)  # one step: twice as far
    assert plant.model.opt.timestep == 0.001  # a period of a whole number of steps keeps the step


def test_the_paper_period_keeps_the_one_millisecond_step(ur5):
    plant = Plant(ur5, integrator=0)
    _advance(plant, 0.025)
    assert plant.model.opt.timestep == 0.001
