"""A physical sanity check of the laws before the MuJoCo plant: a Pinocchio ABA plant.

The plant is the UR5 with every link's mass and inertia ×1.1 and 0.5 N·m·s/rad viscous
damping (unknown to the controller), integrated with RK4 at 1 ms, torque held over each
25 ms control period. Holding θ_init of Scenario J against gravity, MPC keeps a steady
error and MPC-I's integral removes it (the paper's Section IV-A claim).
"""

import numpy as np
import pinocchio as pin
import pytest

from mpci_codegen.runtime.controllers import JointMPC, JointMPCI

THETA_INIT = np.array([0, -np.pi / 2, np.pi / 2, -np.pi / 2, -np.pi / 2, 0])


def _plant(model):
    plant = model.copy()
    for i in range(1, plant.njoints):
        inertia = plant.inertias[i]
        plant.inertias[i] = pin.Inertia(inertia.mass * 1.1, inertia.lever, inertia.inertia * 1.1)
    return plant, plant.createData()


def _hold(ctrl, model, seconds, dt=0.025, h=0.001):
    plant, data = _plant(model)
    q, v = THETA_INIT.copy(), np.zeros(6)
    preview = np.repeat(THETA_INIT[:, None], 5, axis=1)
    ctrl.reset()

    def f(q, v, tau):
        return v, pin.aba(plant, data, q, v, tau - 0.5 * v)

    for _ in range(int(round(seconds / dt))):
        tau = ctrl.step(q, v, THETA_INIT, preview) if isinstance(ctrl, JointMPCI) else ctrl.step(q, v, preview)
        for _ in range(int(round(dt / h))):
            k1 = f(q, v, tau)
            k2 = f(q + h / 2 * k1[0], v + h / 2 * k1[1], tau)
            k3 = f(q + h / 2 * k2[0], v + h / 2 * k2[1], tau)
            k4 = f(q + h * k3[0], v + h * k3[1], tau)
            q = q + h / 6 * (k1[0] + 2 * k2[0] + 2 * k3[0] + k4[0])
            v = v + h / 6 * (k1[1] + 2 * k2[1] + 2 * k3[1] + k4[1])
    return np.degrees(np.abs(THETA_INIT - q))


@pytest.mark.slow
@pytest.mark.parametrize("backend", ["lib", "ref"])
def test_integral_removes_steady_error(backend, request, ur5):
    laws = request.getfixturevalue(backend)
    mpc = _hold(JointMPC(laws), ur5.model, 8.0)
    mpci = _hold(JointMPCI(laws), ur5.model, 8.0)
    assert mpc.max() > 0.1  # degrees: MPC alone does not reject the model error; measured 1.17
    assert mpci.max() <= 0.01  # degrees; measured 0.0027
    assert mpci.max() * 50 <= mpc.max()  # measured 426×
