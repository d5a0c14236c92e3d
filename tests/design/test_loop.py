"""One joint's loop of mpci_codegen.design.loop: its matrices, poles and stable alpha range.

The loop's matrix is checked against the law's own difference equations (simulate), the
alpha range against hand-derived cases (p = m = 1, where Jury's test gives it in closed
form) and where the spectral radius crosses 1, and the scaling of time with the period.
"""

import math

import numpy as np
import pytest

from mpci_codegen import design as G
from mpci_codegen.config import default_config
from mpci_codegen.control.joint import joint_gains

DT = 0.025


def _one_step(gamma_w):
    """p = m = 1, gamma_theta = 1: ``k = A/(A² + γw²)`` with ``A = Δt²/2``; ``K = kΔt²``."""
    return G.loop_gains(DT, 1, 1, [1.0], [gamma_w], [0.0])


# -- the loop -------------------------------------------------------------------------------


def test_loop_gains_are_the_laws(paper):
    cfg = default_config()
    law = joint_gains(cfg)
    assert paper.k == law.k
    assert (paper.sigma0, paper.sigma1, paper.kappa) == (law.sigma0, law.sigma1, law.kappa)
    fast = G.loop_gains(
        cfg.controller.dt,
        cfg.controller.p,
        cfg.controller.m,
        cfg.controller.gamma_theta,
        cfg.controller.gamma_w,
        cfg.controller.k_i,
        exact=False,
    )
    np.testing.assert_allclose(fast.k, law.k, rtol=1e-10)


@pytest.mark.parametrize("integral", [True, False])
@pytest.mark.parametrize("delay", [False, True])
@pytest.mark.parametrize("alpha", [0.4, 1.0, 1.7])
def test_matrix_powers_equal_the_difference_equations(paper, integral, delay, alpha):
    g = paper if integral else paper.without_integral()
    phi = G.closed_loop_matrix(g, alpha, delay)
    x0 = np.array([0.3, -1.2, 0.05][: 3 if integral else 2])
    resp = G.simulate(g, 60, alpha, reference=0.0, x0=[*x0, 0.0][:3], delay=delay)
    x = np.concatenate([x0, [0.0]]) if delay else x0  # the delayed command starts at 0
    for k in range(61):
        assert resp.theta[k] == pytest.approx(x[0], abs=1e-12)
        assert resp.dtheta[k] == pytest.approx(x[1], abs=1e-12)
        if integral:
            assert resp.z[k] == pytest.approx(x[2], abs=1e-12)
        x = phi @ x


def test_reference_and_disturbance_terms_equal_the_difference_equations(paper):
    """x(k+1) = Φx + G (θd(k) … θd(k+p)) + Γd on a ramp with a disturbance."""
    alpha, d = 0.8, 0.4

    def ramp(k):
        return 0.1 + 0.02 * k + 0.001 * k * k

    resp = G.simulate(paper, 80, alpha, reference=ramp, d=d)
    phi, gr, gd = G.closed_loop_matrix(paper, alpha), G.reference_matrix(paper, alpha), G.disturbance_vector(paper)
    x = np.zeros(3)
    for k in range(80):
        r = np.array([ramp(k + i) for i in range(paper.p + 1)])
        x = phi @ x + gr @ r + gd * d
        np.testing.assert_allclose([resp.theta[k + 1], resp.dtheta[k + 1], resp.z[k + 1]], x, atol=1e-12)


def test_eigenvalues_are_the_simulated_modes(paper):
    """From an eigenvector (its real part for a complex pole) the simulation decays as λ^k."""
    phi = G.closed_loop_matrix(paper, 1.0)
    lam, vec = np.linalg.eig(phi)
    assert sorted(np.abs(lam)) == pytest.approx(sorted(np.abs(G.eigenvalues(paper))))
    assert G.spectral_radius(paper) == pytest.approx(np.abs(lam).max())
    for i in range(3):
        v = vec[:, i] / np.abs(vec[:, i]).max()
        resp = G.simulate(paper, 40, 1.0, reference=0.0, x0=v.real)
        expect = np.array([(lam[i] ** k * v).real for k in range(41)])
        np.testing.assert_allclose(resp.theta, expect[:, 0], atol=1e-12)
        np.testing.assert_allclose(resp.z, expect[:, 2], atol=1e-12)


# -- hand-derived cases ---------------------------------------------------------------------


def test_one_step_horizon_has_jurys_alpha_range():
    """p = m = 1, MPC: tr Φ = 2 − 3αK/2, det Φ = 1 − αK/2; Jury: stable iff 0 < αK < 2."""
    a = DT**2 / 2
    for gamma_w, K in ((a, 1.0), (2 * a, 0.4), (0.5 * a, 1.6)):
        g = _one_step(gamma_w)
        assert g.k[0] * DT**2 == pytest.approx(K)
        for alpha in (0.3, 1.0, 1.2):
            phi = G.closed_loop_matrix(g, alpha)
            assert np.trace(phi) == pytest.approx(2 - 1.5 * alpha * K)
            assert np.linalg.det(phi) == pytest.approx(1 - alpha * K / 2)
        lo, hi = G.stable_alpha_range(g)
        assert lo == 0.0  # stable down to the end of the search
        assert hi == pytest.approx(2 / K, rel=1e-8)


def test_deadbeat_one_step_horizon_is_marginal():
    """gamma_w = 0, p = m = 1: K = 2, poles {0, −1} at α = 1: no stable range around 1."""
    g = _one_step(0.0)
    assert sorted(G.eigenvalues(g).real) == pytest.approx([-1.0, 0.0], abs=1e-9)
    assert G.stable_alpha_range(g) is None
    assert G.settling_time(g) == math.inf


def test_time_scaling():
    """dt × s and gamma_w × s²: the same loop in periods; times × s, the α range unchanged."""
    cfg = default_config()
    base = G.LoopGains.from_config(cfg)
    s = 0.2
    scaled = G.loop_gains(
        cfg.controller.dt * s,
        cfg.controller.p,
        cfg.controller.m,
        cfg.controller.gamma_theta,
        [w * s * s for w in cfg.controller.gamma_w],
        cfg.controller.k_i,
    )
    np.testing.assert_allclose(scaled.k, np.array(base.k) / s**2, rtol=1e-12)
    assert scaled.beta == pytest.approx(base.beta, rel=1e-12)
    np.testing.assert_allclose(G.stable_alpha_range(scaled), G.stable_alpha_range(base), rtol=1e-8)
    assert G.settling_time(scaled) == pytest.approx(G.settling_time(base) * s, rel=1e-9)
    assert G.bandwidth(scaled) == pytest.approx(G.bandwidth(base) / s, rel=1e-6)


# -- the α range ----------------------------------------------------------------------------


@pytest.mark.parametrize("delay", [False, True])
def test_alpha_range_is_where_the_spectral_radius_crosses_one(paper, delay):
    lo, hi = G.stable_alpha_range(paper, delay=delay)
    assert 0 < lo < 1 < hi < math.inf
    for edge in (lo, hi):
        inside = edge * (1 + 1e-6) if edge == lo else edge * (1 - 1e-6)
        outside = edge * (1 - 1e-6) if edge == lo else edge * (1 + 1e-6)
        assert G.spectral_radius(paper, inside, delay) < 1 < G.spectral_radius(paper, outside, delay)
        assert np.abs(G.eigenvalues(paper, edge, delay)).max() == pytest.approx(1.0, abs=1e-6)
    radii = [G.spectral_radius(paper, a, delay) for a in np.geomspace(lo * 1.001, hi * 0.999, 200)]
    assert max(radii) < 1


def test_delay_narrows_the_range(paper):
    lo, hi = G.stable_alpha_range(paper)
    dlo, dhi = G.stable_alpha_range(paper, delay=True)
    assert lo < dlo and dhi < hi


def test_only_the_ratio_of_the_weights_matters():
    a = G.loop_gains(DT, 5, 5, [150, 120, 90, 60, 30], [0.5, 0.4, 0.3, 0.2, 0.1], [0.003] * 5)
    b = G.loop_gains(DT, 5, 5, [300, 240, 180, 120, 60], [1.0, 0.8, 0.6, 0.4, 0.2], [0.003] * 5)
    np.testing.assert_allclose(a.k, b.k, rtol=1e-12)
