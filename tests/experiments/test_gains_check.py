"""The gain rule's result in MuJoCo: the UR5 on the mismatch plant (experiments/gains_check.py)."""

import numpy as np
import pytest
from mpci_codegen.experiments.gains_check import check_gains

from mpci_codegen.design import GainSpec, LoopGains, propose, settling_time


@pytest.mark.slow
def test_proposed_gains_on_the_mismatch_plant(cfg, ur5):
    spec = GainSpec.for_config(cfg, settling_time=settling_time(LoopGains.from_config(cfg)))
    proposed = check_gains(propose(spec).config(cfg), robot=ur5)
    paper = check_gains(cfg, robot=ur5)

    # the plant's inertia is heavier than the model's: alpha below 1, inside the tolerated range
    assert np.all((proposed.alpha > spec.alpha_min) & (proposed.alpha < 1.0))
    assert proposed.saturated == (0, 0)
    # the move's final error: the integral has removed the model error (measured: 1.5e-5 rad at most)
    assert np.abs(proposed.move_final).max() < 1e-4
    # ... better than the paper's gains, whose integral is slower (measured: 4.8e-4 rad)
    assert np.abs(proposed.move_final).max() < np.abs(paper.move_final).max()
    # the arm's step settles within a factor 2 of the one-joint analysis at each joint's alpha
    # (measured ratios 0.73 to 1.34; gravity and damping act as the disturbance d)
    ratio = proposed.step_settling / proposed.predicted
    assert np.all((ratio > 0.5) & (ratio < 2.0)), ratio
    assert np.all(np.abs(proposed.step_final) < 1e-4)
    text = "\n".join(proposed.lines())
    assert "ur5 on the mismatch plant" in text and "final error" in text
