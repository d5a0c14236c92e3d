"""The response of one joint's loop (mpci_codegen.design.response): settling, steady state, bandwidth.

The figures are checked against the simulated law (settling, overshoot, removal of d), the
steady error against MPC-I's zero and MPC's -d/(alpha sigma0), the bandwidth at its -3 dB point.
"""

import math

import numpy as np
import pytest

from mpci_codegen import design as G
from mpci_codegen.config import default_config
from mpci_codegen.design.response import _set_point_response
from mpci_codegen.errors import GainsError

DT = 0.025


def test_settling_and_overshoot_match_the_simulated_step(paper):
    for alpha in (0.5, 1.0, 2.0):
        resp = G.simulate(paper, 4000, alpha, reference=1.0)
        outside = np.nonzero(np.abs(resp.theta - 1.0) > 0.02)[0]
        assert G.settling_time(paper, alpha) == pytest.approx(resp.t[outside[-1] + 1])
        assert G.overshoot(paper, alpha) == pytest.approx(resp.theta.max() - 1.0)


# -- steady state ---------------------------------------------------------------------------


@pytest.mark.parametrize("alpha", [0.5, 1.0, 1.5])
def test_mpci_has_no_steady_error_to_a_constant_disturbance(paper, alpha):
    d = 2.5  # rad/s²
    assert abs(G.steady_state_error(paper, alpha, d)) < 1e-12
    resp = G.simulate(paper, 3000, alpha, reference=0.3, d=d)
    assert abs(resp.theta[-1] - 0.3) < 1e-9
    assert resp.z[-1] * paper.kappa * alpha == pytest.approx(-d, rel=1e-6)  # the integral holds -d/α
    ramp = G.simulate(paper, 3000, alpha, reference=lambda k: 0.01 * k, d=d)
    assert abs(ramp.theta[-1] - 0.01 * 3000) < 1e-8


@pytest.mark.parametrize("alpha", [0.5, 1.0, 1.5])
def test_mpc_keeps_the_error_d_over_alpha_sigma0(paper, alpha):
    mpc, d = paper.without_integral(), 2.5
    expect = -d / (alpha * mpc.sigma0)
    assert G.steady_state_error(mpc, alpha, d) == pytest.approx(expect, rel=1e-9)
    resp = G.simulate(mpc, 3000, alpha, reference=0.0, d=d)
    assert -resp.theta[-1] == pytest.approx(expect, rel=1e-6)


def test_recovery_time_is_the_integral_removing_d(paper):
    t = G.disturbance_recovery_time(paper)
    resp = G.simulate(paper, int(3 * t / DT), 1.0, reference=0.0, d=1.0)
    peak = np.abs(resp.theta).max()
    k = int(round(t / DT))
    assert np.all(np.abs(resp.theta[k:]) <= 0.02 * peak)
    assert abs(resp.theta[k - 1]) > 0.02 * peak


def test_paper_gains_analysis(paper):
    """The figures docs/gains.md quotes, recomputed (not typed): consistent with one another."""
    a = G.analyse(paper)
    lo, hi = a.alpha_range
    assert a.gain_margin == (hi, 1 / lo)
    assert a.rho == pytest.approx(np.abs(a.poles).max())
    assert a.time_constant == pytest.approx(-DT / math.log(a.rho))
    assert a.settling_at == (G.settling_time(paper, 0.5), G.settling_time(paper, 1.5))
    assert a.delay_stable == (a.delay_alpha_range is not None)
    assert paper.beta == pytest.approx(paper.kappa / (paper.sigma0 * paper.sigma1))
    assert lo > paper.beta  # the sampled loop needs more than Routh's continuous-time bound
    text = "\n".join(a.lines())
    assert f"[{lo:.3g}, {hi:.3g}]" in text and f"{a.settling_time:.3g} s" in text
    wide = "\n".join(G.analyse(paper, (0.01, 100.0)).lines())
    assert "unstable at 0.01, unstable at 100" in wide  # outside [α_lo, α_hi]


def test_bandwidth_is_the_minus_3_db_point(paper):
    f = G.bandwidth(paper)
    mag = np.abs(_set_point_response(paper, 1.0, 2 * np.pi * np.array([0.0, f * 0.999, f * 1.001])))
    assert mag[0] == pytest.approx(1.0)
    assert mag[1] > 1 / math.sqrt(2) > mag[2]


def test_unstable_loop_has_no_steady_state():
    with pytest.raises(GainsError, match="unstable at alpha = 20"):
        G.steady_state_error(G.LoopGains.from_config(default_config()), 20.0)
