"""The gains rule of mpci_codegen.design.rule and the gains command.

The rule is checked against its own specification (independently, through the configuration
and joint_gains), bad input against the project's error with a message, and the command's
output and refusals.
"""

import numpy as np
import pytest

from mpci_codegen import design as G
from mpci_codegen.cli import main
from mpci_codegen.config import default_config
from mpci_codegen.control.joint import joint_gains
from mpci_codegen.design.rule import _Rule
from mpci_codegen.errors import GainsError, InfeasibleGainsError, MpciError

DT = 0.025


# -- the rule -------------------------------------------------------------------------------


def _meets(prop, spec):
    """Check a proposal against its spec independently: the weights through the config and joint_gains."""
    cfg = prop.config(default_config().replace(controller={"dt": spec.dt, "p": spec.p, "m": spec.m, **_shapes(spec)}))
    law = joint_gains(cfg)
    g = G.LoopGains(cfg.controller.dt, law.k, law.sigma0, law.sigma1, law.kappa)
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
        pytest.param(  # over a second each: the full suite runs them, the one-minute loop does not
            G.GainSpec(dt=0.01, p=10, m=10, settling_time=1.0, alpha_min=0.8, alpha_max=1.25, margin=1.5),
            marks=pytest.mark.slow,
        ),
        pytest.param(G.GainSpec(dt=0.025, p=8, m=3, settling_time=2.0), marks=pytest.mark.slow),
        G.GainSpec(dt=0.025, p=5, m=5, bandwidth=2.0),
        pytest.param(
            G.GainSpec(dt=0.025, p=5, m=5, settling_time=1.6, delay=1, compensated=False), marks=pytest.mark.slow
        ),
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
    rule = _Rule(spec)
    assert rule.candidate(1.1 * proposal.w_scale / G.THETA_SCALE) is None


def test_toml_lines_load(proposal):
    import tomllib

    table = tomllib.loads("\n".join(proposal.toml_lines()))
    assert tuple(table["gamma_w"]) == proposal.gamma_w and tuple(table["k_i"]) == proposal.k_i
    cfg = default_config().replace(controller=table)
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
    with pytest.raises(GainsError) as err:
        G.GainSpec(dt=DT, p=5, m=5, **kwargs)
    assert isinstance(err.value, MpciError) and isinstance(err.value, ValueError)
    assert err.value.field == field
    assert str(err.value).startswith(f"{field}: ") and words in str(err.value)


def test_bad_horizons():
    with pytest.raises(GainsError, match="p=3 must be >= the control horizon m=4"):
        G.GainSpec(dt=DT, p=3, m=4, settling_time=1.0)
    with pytest.raises(GainsError, match="integer >= 1"):
        G.GainSpec(dt=DT, p=0, m=0, settling_time=1.0)


@pytest.mark.slow  # over a second: the full suite runs it, the one-minute loop does not
def test_infeasible_settling_says_what_is_reachable():
    spec = G.GainSpec(dt=DT, p=5, m=5, settling_time=0.3)
    with pytest.raises(InfeasibleGainsError) as err:
        G.propose(spec)
    msg = str(err.value)
    assert err.value.field == "settling_time" and "0.3 s is out of reach" in msg
    reachable = float(msg.split("the fastest gains of this rule settle in ")[1].split(" s")[0])
    assert reachable > 0.3
    prop = G.propose(G.GainSpec(dt=DT, p=5, m=5, settling_time=reachable * 1.05))  # what it says is reachable is
    assert prop.analysis.settling_time <= reachable * 1.05


def test_infeasible_range_and_bandwidth():
    with pytest.raises(InfeasibleGainsError, match="out of reach") as err:
        G.propose(G.GainSpec(dt=DT, p=5, m=5, bandwidth=15.0))
    assert err.value.field == "bandwidth" and "the widest-band gains of this rule reach" in str(err.value)
    with pytest.raises(InfeasibleGainsError) as err:
        G.propose(G.GainSpec(dt=DT, p=5, m=5, settling_time=1.0, alpha_min=0.01, alpha_max=100.0, margin=3))
    assert err.value.field in ("settling_time", "alpha_max")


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
    assert main(["gains", "--settling-time", "0.3", "--alpha-min", "0.5", "--alpha-max", "1.5"]) == 2
    assert "the fastest gains of this rule settle in" in capsys.readouterr().err


@pytest.mark.slow  # over a second: the full suite runs it, the one-minute loop does not
def test_command_with_unstable_gains_asks_for_a_spec(tmp_path, capsys):
    """The paper's weights at a 2 ms period are unstable: the command says so and proposes when asked."""
    path = tmp_path / "fast.toml"
    path.write_text('[robot]\nname = "ur5"\n\n[controller]\ndt = 0.002\n')
    assert G.spectral_radius(G.LoopGains.from_config(default_config().replace(controller={"dt": 0.002}))) > 1
    assert main(["gains", "--config", str(path)]) == 2
    assert "unstable at alpha = 1, so there is no settling time to keep" in capsys.readouterr().err
    assert main(["gains", "--config", str(path), "--settling-time", "0.5"]) == 0
    out = capsys.readouterr().out
    assert (
        "UNSTABLE at alpha = 1" in out
        and "gain margin x" in out
        and out.rstrip().splitlines()[-1].startswith("k_i = [")
    )


@pytest.mark.slow  # over a second: the full suite runs it, the one-minute loop does not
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
