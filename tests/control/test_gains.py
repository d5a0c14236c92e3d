"""The one-joint analysis of MPC-I and the gain rule of mpci_codegen.control.gains.

The loop's matrix is checked against the law's own difference equations (simulate), the
figures against hand-derived cases (p = m = 1, where Jury's test gives the α range in
closed form; time scaling), the rule against its own specification, and bad input against
the project's error with a message.
"""

import math

import numpy as np
import pytest

from mpci_codegen.cli import main
from mpci_codegen.config import default_config
from mpci_codegen.control import gains as G
from mpci_codegen.control.joint import joint_gains
from mpci_codegen.errors import MpciError

DT = 0.025


@pytest.fixture(scope="module")
def paper():
    """The UR5's loop with the paper's gains (mpci_codegen/configs/ur5.toml)."""
    return G.LoopGains.from_config(default_config())


@pytest.fixture(scope="module")
def proposal():
    """The rule for the UR5 setting: as fast as the paper's gains, alpha in [0.5, 1.5], margin 2."""
    cfg = default_config()
    ts = G.settling_time(G.LoopGains.from_config(cfg))
    return G.propose(G.GainSpec.for_config(cfg, settling_time=ts))


def _one_step(gamma_w):
    """p = m = 1, gamma_theta = 1: ``k = A/(A² + γw²)`` with ``A = Δt²/2``; ``K = kΔt²``."""
    return G.loop_gains(DT, 1, 1, [1.0], [gamma_w], [0.0])


# -- the loop -------------------------------------------------------------------------------


def test_loop_gains_are_the_laws(paper):
    cfg = default_config()
    law = joint_gains(cfg)
    assert paper.k == law.k
    assert (paper.sigma0, paper.sigma1, paper.kappa) == (law.sigma0, law.sigma1, law.kappa)
    fast = G.loop_gains(cfg.dt, cfg.p, cfg.m, cfg.gamma_theta, cfg.gamma_w, cfg.k_i, exact=False)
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
    scaled = G.loop_gains(cfg.dt * s, cfg.p, cfg.m, cfg.gamma_theta, [w * s * s for w in cfg.gamma_w], cfg.k_i)
    np.testing.assert_allclose(scaled.k, np.array(base.k) / s**2, rtol=1e-12)
    assert scaled.beta == pytest.approx(base.beta, rel=1e-12)
    np.testing.assert_allclose(G.stable_alpha_range(scaled), G.stable_alpha_range(base), rtol=1e-8)
    assert G.settling_time(scaled) == pytest.approx(G.settling_time(base) * s, rel=1e-9)
    assert G.bandwidth(scaled) == pytest.approx(G.bandwidth(base) / s, rel=1e-6)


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
    mag = np.abs(G._set_point_response(paper, 1.0, 2 * np.pi * np.array([0.0, f * 0.999, f * 1.001])))
    assert mag[0] == pytest.approx(1.0)
    assert mag[1] > 1 / math.sqrt(2) > mag[2]


# -- the rule -------------------------------------------------------------------------------


def _meets(prop, spec):
    """Check a proposal against its spec independently: the weights through the config and joint_gains."""
    cfg = prop.config(default_config().replace(dt=spec.dt, p=spec.p, m=spec.m, **_shapes(spec)))
    law = joint_gains(cfg)
    g = G.LoopGains(cfg.dt, law.k, law.sigma0, law.sigma1, law.kappa)
    lo, hi = spec.robust_range
    radii = [G.spectral_radius(g, a) for a in np.geomspace(lo, hi, 300)]
    assert max(radii) < 1
    if spec.settling_time is not None:
        resp = G.simulate(g, 8000, 1.0, reference=1.0)
        outside = np.nonzero(np.abs(resp.theta - 1.0) > 0.02)[0]
        assert resp.t[outside[-1] + 1] <= spec.settling_time + 1e-12
    else:
        assert G.bandwidth(g) >= spec.bandwidth
    # the paper's shapes: linear, decreasing to 1/p (1/m) of the first; K_I,i constant
    gt, gw = np.array(prop.gamma_theta), np.array(prop.gamma_w)
    np.testing.assert_allclose(gt / gt[0], np.arange(spec.p, 0, -1) / spec.p, rtol=1e-3)
    np.testing.assert_allclose(gw / gw[0], np.arange(spec.m, 0, -1) / spec.m, rtol=1e-2)
    assert len(set(prop.k_i)) == 1 and prop.k_i[0] > 0
    return g


def _shapes(spec):
    """Placeholder weights of the right lengths, so that replace() validates (overwritten by config())."""
    return {"gamma_theta": (1.0,) * spec.p, "gamma_w": (1.0,) * spec.m, "k_i": (0.0,) * spec.p}


def test_rule_meets_its_spec_for_the_ur5(proposal):
    g = _meets(proposal, proposal.spec)
    assert g.kappa > 0


@pytest.mark.parametrize(
    "spec",
    [
        G.GainSpec(dt=0.01, p=10, m=10, settling_time=1.0, alpha_min=0.8, alpha_max=1.25, margin=1.5),
        G.GainSpec(dt=0.025, p=8, m=3, settling_time=2.0),
        G.GainSpec(dt=0.025, p=5, m=5, bandwidth=2.0),
        G.GainSpec(dt=0.025, p=5, m=5, settling_time=1.6, delay=True),
    ],
    ids=["dt0.01-p10", "p8-m3", "bandwidth", "delay"],
)
def test_rule_meets_its_spec(spec):
    prop = G.propose(spec)
    _meets(prop, spec)
    if spec.delay:
        for a in np.geomspace(spec.alpha_min, spec.alpha_max, 50):
            assert G.spectral_radius(prop.gains, a, delay=True) < 1


def test_rule_is_sensible_for_the_ur5(proposal, paper):
    """Asked for the paper's own speed, the rule lands near the paper's Γw and makes the integral faster."""
    assert 0.5 <= proposal.w_scale / 0.5 <= 2.0  # the paper's Γw,1 = 0.5 with Γθ,1 = 150
    assert proposal.analysis.alpha_range[0] <= 0.25 and proposal.analysis.alpha_range[1] >= 3.0
    assert proposal.analysis.recovery_time < G.disturbance_recovery_time(paper)  # β up to α_min / margin
    assert proposal.beta <= G.BETA_MAX


def test_rule_gives_the_softest_gains(proposal):
    """10 % softer Γw (the same rule for β) misses the settling time or the range."""
    spec = proposal.spec
    rule = G._Rule(spec)
    assert rule.candidate(1.1 * proposal.w_scale / G.THETA_SCALE) is None


def test_only_the_ratio_of_the_weights_matters():
    a = G.loop_gains(DT, 5, 5, [150, 120, 90, 60, 30], [0.5, 0.4, 0.3, 0.2, 0.1], [0.003] * 5)
    b = G.loop_gains(DT, 5, 5, [300, 240, 180, 120, 60], [1.0, 0.8, 0.6, 0.4, 0.2], [0.003] * 5)
    np.testing.assert_allclose(a.k, b.k, rtol=1e-12)


def test_toml_lines_load(proposal):
    import tomllib

    table = tomllib.loads("\n".join(proposal.toml_lines()))
    assert tuple(table["gamma_w"]) == proposal.gamma_w and tuple(table["k_i"]) == proposal.k_i
    cfg = default_config().replace(**table)
    assert G.LoopGains.from_config(cfg) == proposal.gains


# -- bad input ------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "kwargs, field, words",
    [
        (dict(settling_time=-1.0), "settling_time", "finite number > 0"),
        (dict(settling_time=0.05), "settling_time", "ask for at least 0.075 s"),
        (dict(settling_time=1.0, alpha_min=1.2, alpha_max=1.5), "alpha_min", "must contain 1"),
        (dict(settling_time=1.0, alpha_min=0.5, alpha_max=0.9), "alpha_max", "must contain 1"),
        (dict(settling_time=1.0, alpha_min=0.0), "alpha_min", "finite number > 0"),
        (dict(settling_time=1.0, margin=0.5), "margin", "must be >= 1"),
        (dict(bandwidth=25.0), "bandwidth", "Nyquist frequency 1/(2 dt) = 20 Hz"),
        (dict(), "settling_time", "exactly one of"),
        (dict(settling_time=1.0, bandwidth=2.0), "settling_time", "exactly one of"),
    ],
)
def test_bad_spec_names_the_field(kwargs, field, words):
    with pytest.raises(G.GainsError) as err:
        G.GainSpec(dt=DT, p=5, m=5, **kwargs)
    assert isinstance(err.value, MpciError) and isinstance(err.value, ValueError)
    assert err.value.field == field
    assert str(err.value).startswith(f"{field}: ") and words in str(err.value)


def test_bad_horizons():
    with pytest.raises(G.GainsError, match="p=3 must be >= the control horizon m=4"):
        G.GainSpec(dt=DT, p=3, m=4, settling_time=1.0)
    with pytest.raises(G.GainsError, match="integer >= 1"):
        G.GainSpec(dt=DT, p=0, m=0, settling_time=1.0)


@pytest.mark.slow  # over a second: the full suite runs it, the one-minute loop does not
def test_infeasible_settling_says_what_is_reachable():
    spec = G.GainSpec(dt=DT, p=5, m=5, settling_time=0.3)
    with pytest.raises(G.InfeasibleGainsError) as err:
        G.propose(spec)
    msg = str(err.value)
    assert err.value.field == "settling_time" and "0.3 s is out of reach" in msg
    reachable = float(msg.split("the fastest gains of this rule settle in ")[1].split(" s")[0])
    assert reachable > 0.3
    prop = G.propose(G.GainSpec(dt=DT, p=5, m=5, settling_time=reachable * 1.05))  # what it says is reachable is
    assert prop.analysis.settling_time <= reachable * 1.05


def test_infeasible_range_and_bandwidth():
    with pytest.raises(G.InfeasibleGainsError, match="out of reach") as err:
        G.propose(G.GainSpec(dt=DT, p=5, m=5, bandwidth=15.0))
    assert err.value.field == "bandwidth" and "the widest-band gains of this rule reach" in str(err.value)
    with pytest.raises(G.InfeasibleGainsError) as err:
        G.propose(G.GainSpec(dt=DT, p=5, m=5, settling_time=1.0, alpha_min=0.01, alpha_max=100.0, margin=3))
    assert err.value.field in ("settling_time", "alpha_max")


def test_unstable_loop_has_no_steady_state():
    with pytest.raises(G.GainsError, match="unstable at alpha = 20"):
        G.steady_state_error(G.LoopGains.from_config(default_config()), 20.0)


# -- the command ----------------------------------------------------------------------------


def test_command_prints_both_analyses_and_the_toml(capsys, proposal):
    assert main(["gains", "--alpha-min", "0.5", "--alpha-max", "1.5"]) == 0
    out = capsys.readouterr().out
    assert out.count("gain margin x") == 2  # the current gains and the proposed ones
    assert "current gains: gamma_theta [150.0, 120.0, 90.0, 60.0, 30.0]" in out
    for line in proposal.toml_lines():  # the default settling time is today's: the same proposal
        assert line in out.splitlines()
    assert len(out.splitlines()) <= 24  # one screen


def test_command_bad_input_is_a_message(capsys):
    assert main(["gains", "--settling-time", "-2"]) == 2
    err = capsys.readouterr().err
    assert err == "mpci-codegen: error: settling_time: must be a finite number > 0 [s], got -2.0\n"
    assert main(["gains", "--settling-time", "0.3"]) == 2
    assert "the fastest gains of this rule settle in" in capsys.readouterr().err


def test_command_with_unstable_gains_asks_for_a_spec(tmp_path, capsys):
    """The paper's weights at a 2 ms period are unstable: the command says so and proposes when asked."""
    path = tmp_path / "fast.toml"
    path.write_text('[robot]\nname = "ur5"\n\n[controller]\ndt = 0.002\n')
    assert G.spectral_radius(G.LoopGains.from_config(default_config().replace(dt=0.002))) > 1
    assert main(["gains", "--config", str(path)]) == 2
    assert "unstable at alpha = 1, so there is no settling time to keep" in capsys.readouterr().err
    assert main(["gains", "--config", str(path), "--settling-time", "0.5"]) == 0
    out = capsys.readouterr().out
    assert (
        "UNSTABLE at alpha = 1" in out
        and "gain margin x" in out
        and out.rstrip().splitlines()[-1].startswith("k_i = [")
    )


def test_command_notes_a_friction_the_analysis_leaves_out(tmp_path, capsys):
    """The z1's URDF friction is in the plant only: the command says what that does; the UR5 has none."""
    path = tmp_path / "z1.toml"
    path.write_text('[robot]\nname = "z1"\n')
    assert (
        main(["gains", "--config", str(path), "--settling-time", "0.5", "--alpha-min", "0.6", "--alpha-max", "1"]) == 0
    )
    assert "note: the joints' Coulomb friction (1–2 N·m) is in the plant, not in the laws" in capsys.readouterr().out
    assert main(["gains"]) == 0
    assert "Coulomb friction" not in capsys.readouterr().out
