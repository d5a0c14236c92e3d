"""The integral's rules on damped plants (experiments/damping_study.py): the family and the targets."""

import numpy as np
import pytest
from mpci_codegen.experiments.damping_study import ISSUE_PLANTS, RULES, criteria, plants


def test_the_family_spans_damping_payload_side_and_mass_scale():
    family = plants()
    assert len(family) == 34 and set(ISSUE_PLANTS) <= set(family)
    assert {p.damping for p in family.values()} >= {0.0, 1.0, 2.0}
    assert {p.payload_mass for p in family.values()} >= {0.0, 0.75, 1.5}
    assert {tuple(p.payload_offset) for p in family.values() if p.payload_mass} >= {(0, 0, 0.1), (0.1, 0, 0)}
    assert "past" in RULES  # the generated C's rule is among those compared


def test_the_criteria_compare_with_unconstrained_mpci_on_the_same_plant():
    base = {"settled": 6.0, "max_after": 4.0, "overshoot": 1.0, "speed_pct": 70.0, "tau_ratio": 0.3}
    good = {"settled": 6.4, "max_after": 4.3, "overshoot": 1.1, "speed_pct": 2.9, "tau_ratio": 0.9}
    assert all(criteria(base, good, nominal=False).values())
    assert not criteria(base, good, nominal=True)["speed"]  # 1 % on the nominal plant
    late = dict(good, settled=6.6, overshoot=1.2, tau_ratio=1.01)
    c = criteria(base, late, nominal=False)
    assert not (c["settle"] or c["overshoot"] or c["torque"])
    assert criteria(base, dict(good, settled=np.inf), nominal=False)["settle"] is False


@pytest.mark.slow
def test_past_oscillates_on_the_damped_plant_and_the_scheduled_rate_settles():
    # over a second: the full suite runs it, the one-minute loop does not
    from mpci_codegen.experiments.damping_study import _context, run_one

    ctx = _context()
    damped = plants()["d2 m0 - s1"]
    past, scheduled = (run_one(ctx, rule, damped) for rule in ("past", "β scheduled, k = 1"))
    # deg at 4 s and 10 s: measured 32.6 and 10 (past), 3.29 and 0.2 (scheduled; 1.49 at 4 s with the rule's
    # former position error); past never settles within the run, the scheduled rate by 12.7 s
    assert past["e4"] > 10.0 and past["e10"] > 5.0 and not np.isfinite(past["settled"])
    assert scheduled["e4"] < past["e4"] / 5 and scheduled["e10"] < 0.5 and np.isfinite(scheduled["settled"])
    assert past["speed_pct"] < 3.0 and past["tau_ratio"] <= 1.0


def test_the_overshoot_is_the_excursion_beyond_the_target_not_the_lag_before_it():
    from types import SimpleNamespace

    from mpci_codegen.experiments.damping_study import DURATION, MOVE, START, _metrics

    t = np.arange(0.0, 12.0, 0.025)
    target = START + MOVE
    q = np.tile(target, (len(t), 1))
    q[t < DURATION] = START  # behind the target while the reference moves: a lag, not an overshoot
    beyond = (t > 2.0) & (t < 3.0)
    q[beyond, 1] += np.sign(MOVE[1]) * np.radians(1.0)  # joint 2 one degree past its target
    q[(t > 4.0) & (t < 5.0), 2] -= np.sign(MOVE[2]) * np.radians(3.0)  # joint 3 three degrees short
    trace = SimpleNamespace(t=t, q=q, dq=np.zeros_like(q), tau=np.zeros_like(q), dt=0.025)
    m = _metrics(trace, SimpleNamespace(tau_max=np.ones(6)))
    assert m["overshoot"] == pytest.approx(1.0) and m["max_after"] == pytest.approx(3.0)
    assert m["settled"] == pytest.approx(5.0)
