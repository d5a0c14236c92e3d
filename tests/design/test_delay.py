"""The one-joint loop with d periods of input delay (mpci_codegen.design.delay) and the rule's --delay."""

import numpy as np
import pytest

from mpci_codegen.design import GainSpec, propose
from mpci_codegen.design import delay as D
from mpci_codegen.design.loop import loop_gains
from mpci_codegen.design.loop import spectral_radius as radius_no_delay


@pytest.fixture(scope="module")
def fast():
    """The rule's 1 kHz FR3 loop for a 0.3 s settling time at p = 5 (the delay study's fr3_p5): stiff, short."""
    return loop_gains(
        0.001, 5, 5, (150.0, 120.0, 90.0, 60.0, 30.0), (0.002, 0.0016, 0.0012, 0.0008, 0.0004), (0.00172,) * 5
    )


def test_no_delay_is_the_loop_of_the_paper(fast):
    for kind in D.COMPENSATIONS:
        assert D.spectral_radius(fast, D.Compensation(0, kind)) == pytest.approx(radius_no_delay(fast), rel=1e-12)


@pytest.mark.parametrize("d", [1, 2, 3])
def test_the_matrix_is_the_difference_equations(fast, d):
    c = D.Compensation(d)
    phi = D.closed_loop_matrix(fast, c, 1.3)
    x = np.random.default_rng(d).normal(size=3 + d)
    stepped = D._step(fast, c, x, lambda _i: 0.0, 1.3, 0.0)
    np.testing.assert_allclose(phi @ x, stepped, rtol=1e-12, atol=1e-12)


def test_compensation_is_what_keeps_a_delayed_loop_stable(fast):
    """Uncompensated, two periods diverge; predicted by the model and the integral, every delay up to 3 is stable."""
    assert D.spectral_radius(fast, D.Compensation(2, "none")) > 1.0
    for d in (1, 2, 3):
        for alpha in (0.5, 1.0, 2.0):
            assert D.spectral_radius(fast, D.Compensation(d), alpha) < 1.0


@pytest.mark.parametrize("d", [1, 2, 3])
def test_a_constant_disturbance_leaves_no_offset(fast, d):
    """The integral's estimate makes the prediction exact at rest, so the integral removes the whole error."""
    theta = D.simulate(fast, D.Compensation(d), 6000, 1.0, reference=0.0, d=5.0)
    assert abs(theta[-1]) < 1e-9
    # without the estimate and with the predicted error, the prediction is biased at rest: an offset
    biased = D.simulate(fast, D.Compensation(d, "model", predicted_error=True), 6000, 1.0, reference=0.0, d=5.0)
    assert abs(biased[-1]) > 1e-7


@pytest.mark.slow  # over a second: the full suite runs it, the one-minute loop does not
def test_the_rule_takes_a_compensated_delay():
    spec = GainSpec(dt=0.002, p=20, m=5, settling_time=0.2, alpha_min=0.5, alpha_max=1.5, margin=1.25, delay=2)
    prop = propose(spec)
    for alpha in np.geomspace(0.5, 1.5, 25):
        assert D.spectral_radius(prop.gains, D.Compensation(2), alpha) < 1.0
    assert "2 periods of delay, compensated" in spec.describe()


def test_bad_delays_are_refused():
    from mpci_codegen.errors import GainsError

    with pytest.raises(GainsError, match="delay"):
        GainSpec(dt=0.001, p=5, m=5, settling_time=0.1, delay=4)
    with pytest.raises(ValueError, match="compensation"):
        D.Compensation(1, "smith")
