"""The normal axis of a contact (mpci_codegen.design.force) and its study (experiments/force_study.py)."""

import numpy as np
import pytest
from mpci_codegen.experiments.force_study import F_STEP, T_STEP, step_metrics

from mpci_codegen.design.force import DESIGNS, Axis, Design, StiffnessEstimate, _force, simulate
from mpci_codegen.design.loop import loop_gains


@pytest.fixture(scope="module")
def gains():
    """A 1 kHz MPC-I of the shape the shipped FR3 configuration has (p = 20, m = 1)."""
    p = 20
    return loop_gains(0.001, p, 1, [150.0 - 7.5 * i for i in range(p)], [0.00873], [0.00143] * p)


def test_the_contact_pushes_and_never_pulls():
    axis = Axis(k=1e4, c=100.0, x_s=0.01)
    assert _force(axis, 0.0, 1.0) == 0.0  # above the surface
    assert _force(axis, 0.011, 0.0) == pytest.approx(10.0)
    assert _force(axis, 0.011, -1.0) == 0.0  # leaving faster than the spring pushes: no pull


@pytest.mark.parametrize("k", [1e4, 1e5])
@pytest.mark.parametrize(("alpha", "d"), [(1.0, 0.0), (0.7, 1.6), (1.4, -1.6)])
def test_the_kept_design_settles_on_the_force_wherever_the_surface_is(gains, k, alpha, d):
    """The stiffness in the prediction with F_d forward: 10 N without offset, the surface 5 mm off zero."""
    axis = Axis(k=k, alpha=alpha, d=d, x_s=0.005, sigma_f=0.0)
    res = simulate(gains, Design("stiffness, F_d forward", k_hat=k), axis, lambda t: 10.0, 1.5, x0=0.005 + 2.0 / k)
    assert abs(np.mean(res["f"][-200:]) - 10.0) < 1e-3
    assert np.all(res["x"] > 0.004)  # it stayed on the surface


def test_an_admittance_and_a_pi_reach_the_force_too(gains):
    axis = Axis(k=1e4, sigma_f=0.0)
    for design in (Design("admittance", d_a=600.0), Design("force PI", k_p=0.2, k_i=20.0)):
        res = simulate(gains, design, axis, lambda t: 10.0, 2.0, x0=2e-4)
        assert abs(np.mean(res["f"][-200:]) - 10.0) < 1e-2, design.name


def test_an_unknown_design_is_refused(gains):
    with pytest.raises(ValueError, match="one of " + ", ".join(DESIGNS)):
        simulate(gains, Design("impedance"), Axis(), lambda t: 1.0, 0.01)


def test_the_steps_figures_on_a_known_response():
    t = np.arange(0.0, 2.5, 0.001)
    f = np.where(t < T_STEP, 2.0, F_STEP)
    f[(t >= T_STEP) & (t < T_STEP + 0.1)] = F_STEP + 0.8  # 10 % over for 0.1 s, then on the setpoint
    m = step_metrics(t, f)
    assert m["overshoot_pct"] == pytest.approx(10.0) and m["settling_s"] == pytest.approx(0.099, abs=1e-9)
    assert m["static_error_n"] == 0.0 and not m["diverged"]
    assert step_metrics(t, np.full_like(t, np.nan))["diverged"]


def test_the_stiffness_estimate_moves_only_where_the_force_does():
    est = StiffnessEstimate(3e3, 3e5, margin=1.5)
    rng = np.random.default_rng(0)
    for _ in range(2000):  # a hold: the force within a few hundredths of a newton
        est.update(1e-3, 10.0 + rng.normal(scale=0.05))
    assert est.k == 3e5 and est.predicted == 3e5  # no sample: the top of the range
    # a ramp on 1e4 N/m, 40 N over 4 mm: a sample every 2 N, each halving the gap to the true stiffness
    for x in np.linspace(1e-3, 5e-3, 800):
        est.update(x, 10.0 + 1e4 * (x - 1e-3))
    assert est.k == pytest.approx(1e4, rel=0.01) and est.predicted == pytest.approx(1.5e4, rel=0.01)
    est.update(5e-3, 0.0)  # contact lost: no secant across it
    est.update(6e-3, 30.0)
    est.update(6.1e-3, 33.0)
    assert est.k == pytest.approx((1e4 + 3e4) / 2, rel=0.01)  # one sample of 3e4 at weight 0.5
