"""The identification the constrained laws feed forward, their braking rows (check/braking.py), the study's tables."""

import warnings

import numpy as np
import pytest
from mpci_codegen.experiments import identification_study as study
from mpci_codegen.experiments.damping_study import MOVE, START, plants
from mpci_codegen.sim.closed_loop import run
from mpci_codegen.sim.plant import Plant
from mpci_codegen.sim.scenarios import JointScenario

from mpci_codegen.check.plan_reference import ConstrainedMPCI, ConstrainedReference
from mpci_codegen.errors import JointLimitWarning
from mpci_codegen.limits import plan_limits


@pytest.fixture(scope="module")
def limits(cfg, ur5):
    return plan_limits(cfg.replace(limits={"v_max": 0.9, "a_max": 6.0}), ur5)


def test_the_braking_rows_brake_where_the_horizon_cannot_see_the_stop_and_rest_where_it_tracks(ref, limits):
    plain, braking = ConstrainedReference(ref, braking=False), ConstrainedReference(ref, braking=True)
    q = START.copy()
    held = np.repeat(q[:, None], ref.p, axis=1)
    near = held + np.radians(0.01)  # at rest just short of a reference that has stopped: nothing to brake for
    assert not braking.plan(q, np.zeros(6), near, np.zeros(6), limits).limited.any()
    assert braking.extra_rows(q[0], 0.0, near[0], 0.9, 6.0)  # the rows are there, inactive
    assert plain.extra_rows(q[0], 0.0, near[0], 0.9, 6.0) == []  # none where [limits] braking is off
    dq = np.zeros(6)
    dq[2] = 0.9  # at v_max, 2 degrees short of a stopped reference: braking takes 3.9 degrees
    target = held.copy()
    target[2] += np.radians(2.0)
    w_plain = plain.plan(q, dq, target, np.zeros(6), limits).W[2, 0]
    w_brake = braking.plan(q, dq, target, np.zeros(6), limits).W[2, 0]
    assert w_brake == pytest.approx(-6.0) and w_plain > -6.0  # full braking now; the plain plan brakes later


def test_the_identification_finds_the_payload_and_the_damping_the_model_lacks(ref, ur5, limits, cfg):
    ctrl = ConstrainedMPCI(ConstrainedReference(ref), limits, identify=True)  # the laws' [limits] identify
    plant = plants()["d1 m1.5 z s0.9"]  # 1.5 kg 10 cm along the flange, links x0.9, 1 N·m·s/rad per joint
    scenario = JointScenario("limited move", START, START + MOVE, duration=1.2, horizon=6.0)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", JointLimitWarning)
        trace = run(ctrl, Plant(ur5, plant), scenario, cfg.controller.dt, cfg.controller.p, 6.0)
    theta = ctrl.identification.theta
    assert theta[0] == pytest.approx(1.5, rel=0.05)  # the payload's mass [kg]; measured 1.47 at 20 s
    np.testing.assert_allclose(theta[11:], 1.0, atol=0.1)  # the damping per joint [N·m·s/rad]
    assert np.degrees(np.abs(trace.q[-1] - (START + MOVE))).max() < 0.05  # settled by 6 s
    assert np.abs(trace.dq[1:]).max() <= 1.03 * 0.9


def _run(settled, max_after, speed, e_end=None):
    return {
        "settled": settled,
        "max_after": max_after,
        "overshoot": 0.1,
        "speed_pct": speed,
        "tau_ratio": 0.5,
        "e_end": max_after if e_end is None else e_end,
    }


def test_the_tables_count_the_issue_targets_and_list_the_misses():
    runs = {"joint_mpci": _run(6.0, 4.0, 70.0), **{law: _run(5.0, 3.0, 1.0) for law in study.LAWS[1:]}}
    late = dict(runs, **{"identified, braking rows": _run(7.0, 3.0, 5.0)})
    data = {"laws": list(study.LAWS), "moves": {"fast J": {"a": runs, "b": late}}}
    grid = study.grid_table(data)
    assert "| fast J | identified, braking rows | 1 of 2 | 2 of 2 | 1 of 2 | 2 of 2 | 1 of 2 | 2 of 2 |" in grid
    misses = study.failures_table(data)
    assert "| fast J | b | settle, speed | 6.00 / 7.00 |" in misses and "| fast J | a |" not in misses
