"""The real-loop experiment's figures (mpci_codegen.experiments.real_loop.metrics) on traces whose answers are known."""

from types import SimpleNamespace

import numpy as np
import pytest
from mpci_codegen.experiments.real_loop import FR3_LIMITS, commanded, metrics
from mpci_codegen.sim.scenarios import JointScenario

from mpci_codegen.runtime.protocol import StepReport

DT = 0.001


def _trace(q, dq, tau):
    return SimpleNamespace(t=np.arange(len(q)) * DT, q=np.asarray(q), dq=np.asarray(dq), tau=np.asarray(tau))


@pytest.fixture
def still():
    scen = JointScenario("x", np.zeros(7), np.zeros(7), 0.5, 1.0)
    steps = 1001
    return scen, np.zeros((steps, 7)), np.zeros((steps, 7)), np.zeros((steps - 1, 7))


def test_an_arm_at_rest_on_its_reference_breaks_nothing(still):
    scen, q, dq, tau = still
    m = metrics(_trace(q, dq, tau), scen, 7, DT)
    assert m["rms_deg"] == 0 and m["final_deg"] == 0 and m["max_torque_rate"] == 0
    assert not any(m["violations"].values())


def test_each_limit_is_counted_where_it_is_broken(still):
    scen, q, dq, tau = still
    q = q.copy()
    q[-600:, 2] = np.radians(0.1)  # 0.1 deg off over the last 0.6 s: the final error
    dq = dq.copy()
    dq[100:103, 0] = FR3_LIMITS["velocity"][0] * 1.01  # 3 steps too fast; its edges: too hard an acceleration
    tau = tau.copy()
    tau[200:, 4] = 12.5  # beyond joint 5's 12 N·m from step 200 on; one jump of 12,500 N·m/s
    m = metrics(_trace(q, dq, tau), scen, 7, DT)
    assert m["final_deg"] == pytest.approx(0.1)
    v = m["violations"]
    assert v["velocity"] == 3 and v["acceleration"] == 2 and v["torque"] == 800 and v["torque rate"] == 1
    assert m["max_torque_rate"] == pytest.approx(12500.0)


def test_the_robots_gravity_counts_in_the_motors_torque(still):
    scen, q, dq, tau = still
    m = metrics(_trace(q, dq, tau), scen, 7, DT, gravity=lambda a, b: np.full(7, 100.0))
    assert m["violations"]["torque"] == len(tau) and m["violations"]["torque rate"] == 0


def _planned(w1, z, dq_given):
    reports = [StepReport(np.zeros(7), plan_acceleration=w) for w in w1]
    return SimpleNamespace(reports=reports, z=np.asarray(z), records=list(dq_given))


def test_the_commanded_motion_is_the_plans_first_step_when_it_acts():
    """Velocity: the given speed moved by the commands in flight less κz, then by w_1; jerk from the start's zero."""
    steps, kappa = 50, 2.0
    w1, z, dq = np.zeros((steps, 7)), np.zeros((steps, 7)), np.zeros((steps, 7))
    w1[:, 1] = 5.0  # 5,000 rad/s³ at the first step: at the limit, not beyond
    w1[10, 0] = 9.0  # one jump up and one down of 9,000 rad/s³
    assert commanded(_planned(w1, z, dq), kappa, 0, DT) == {"velocity": 0, "acceleration": 0, "jerk": 2}
    dq[20, 3] = FR3_LIMITS["velocity"][3] - 1.5 * DT * 5.0  # within the limit as given...
    w1[19:21, 3] = 5.0  # ...beyond it after the command in flight and the plan's own step (edges at the jerk limit)
    assert commanded(_planned(w1, z, dq), kappa, 0, DT)["velocity"] == 0
    assert commanded(_planned(w1, z, dq), kappa, 1, DT)["velocity"] == 1
    z[19, 3] = 1.0  # the integral after step 19: sent as w_1 + κz, then read back less κz at step 20
    assert commanded(_planned(w1, z, dq), kappa, 1, DT)["velocity"] == 1
    z[19, 3] = -1.0  # κz⁺ = −2 in the command sent, and κz = −2 read back: the same acting speed
    assert commanded(_planned(w1, z, dq), kappa, 1, DT)["velocity"] == 1
    w1[30, 5] = 10.5  # beyond a_max, and a jerk each way
    out = commanded(_planned(w1, z, dq), kappa, 0, DT)
    assert out["acceleration"] == 1 and out["jerk"] == 2 + 2  # joint 0's edges and joint 5's
