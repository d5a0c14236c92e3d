"""The first trial of the kept force design in three dimensions (experiments/contact_trial.py)."""

import pytest
from mpci_codegen.experiments.contact_trial import F_HOLD, run_trial


@pytest.mark.slow  # a build and 1.5 s at 1 kHz in the contact scene
def test_the_fr3_holds_the_force_on_the_soft_table_in_the_fci_loop():
    r = run_trial(1e4, "fci", "mismatch", seconds=1.5)
    assert r["contact_s"] == pytest.approx(0.25, abs=0.01)  # 5 mm at 2 cm/s
    assert abs(r["mean_n"] - F_HOLD) < 0.05 and r["std_n"] < 0.05
    assert r["overshoot_pct"] < 20.0 and r["drift_mm"] < 1.0
