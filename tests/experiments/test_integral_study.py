"""The integral designs of the constrained plan, on the plant (the design study of experiments/integral_study.py)."""

import numpy as np
import pytest
from mpci_codegen.experiments import integral_study as cs
from mpci_codegen.sim.plant import Plant

from mpci_codegen.check.plan_reference import ConstrainedReference, IntegralRule
from mpci_codegen.errors import InputError
from mpci_codegen.limits import PlanLimits
from mpci_codegen.runtime.controllers import JointMPCI


@pytest.fixture(scope="module")
def cref(ref):
    return ConstrainedReference(ref)


def _no_limits(n):
    inf = np.full(n, np.inf)
    return PlanLimits(-inf, inf, inf, inf, inf)


@pytest.mark.parametrize("design", cs.DESIGNS)
def test_with_no_limit_every_design_is_mpci(ref, cref, design):
    rng = np.random.default_rng(3)
    ctrl, mpci = cs.controller(cref, _no_limits(ref.n), design), JointMPCI(ref)
    ctrl.reset()
    mpci.reset()
    for _ in range(10):
        q = rng.uniform(-1, 1, ref.n)
        dq, qd_now = rng.uniform(-0.5, 0.5, ref.n), q + rng.uniform(-0.02, 0.02, ref.n)
        preview = q[:, None] + rng.uniform(-0.1, 0.1, (ref.n, ref.p))
        assert np.abs(ctrl.step(q, dq, qd_now, preview) - mpci.step(q, dq, qd_now, preview)).max() <= 1e-12
        assert np.abs(ctrl.z - mpci.z).max() <= 1e-15


@pytest.mark.slow
def test_step_on_the_heavy_plant_prediction_is_offset_free_and_freeze_deadlocks(ref, cref, ur5):
    scenario = cs.scenarios()["step"]
    limits = cs._limits(ref)
    got = {
        design: cs.run(cs.controller(cref, limits, design), Plant(ur5, cs.HEAVY), scenario, 10.0)
        for design in ("freeze", "prediction")
    }
    assert got["prediction"]["final_error_deg"] <= 0.01  # measured 0.0012
    assert got["prediction"]["velocity_overshoot_pct"] <= 6.0  # measured 4.6
    assert got["freeze"]["final_error_deg"] >= 1.0  # measured 8.95: the plan stays at its limit
    assert got["freeze"]["limited_steps"] > 300  # measured 395 of 400


@pytest.mark.slow
def test_joint_stop_integral_diverges_and_prediction_stops_at_the_limit(ref, cref, ur5):
    scenario = cs.scenarios()["joint stop"]
    limits = cs._limits(ref, "joint stop")
    assert limits.q_max[cs.STOP_JOINT] == pytest.approx(scenario.start[cs.STOP_JOINT] + cs.STOP_MARGIN)
    got = {
        design: cs.run(cs.controller(cref, limits, design), Plant(ur5, cs.NOMINAL), scenario, 10.0)
        for design in ("integral", "prediction")
    }
    assert got["prediction"]["final_error_deg"] <= 0.01  # measured 2.6e-8, against the stop
    assert got["prediction"]["position_beyond_limit_deg"] <= 0.05  # measured 0.001
    assert got["integral"]["position_beyond_limit_deg"] >= 10.0  # measured 450: wound up past the stop


def test_past_is_the_references_own_rule_and_an_unknown_design_is_refused(ref, cref):
    """The study's ``past`` is the reference's default rule (the generated C's); a misspelt design names the six."""
    lim = _no_limits(ref.n)
    assert type(cs.controller(cref, lim, "past").rule) is type(cs.ConstrainedMPCI(cref, lim).rule) is IntegralRule
    assert cs.controller(cref, lim, "prediction", 0.5).rule.beta == 0.5
    with pytest.raises(
        InputError, match=r"^design must be one of integral, freeze, prediction, observer, onset, past, got 'pst'$"
    ):
        cs.controller(cref, lim, "pst")


def test_the_table_marks_a_run_wound_past_its_stop_as_diverged():
    row = {"final_error_deg": 449.0, "velocity_overshoot_pct": 8729.5, "limited_steps": 371}
    runs = {"joint stop": {"nominal": {d: dict(row, position_beyond_limit_deg=0.001) for d in cs.DESIGNS}}}
    runs["joint stop"]["nominal"]["integral"]["position_beyond_limit_deg"] = 452.5
    lines = cs.table({"runs": runs}).splitlines()
    assert "| joint stop | nominal | integral | diverged | diverged | > 90 | 371 |" in lines
    assert "| joint stop | nominal | freeze | 449 | 8729.50 | 0.001 | 371 |" in lines
