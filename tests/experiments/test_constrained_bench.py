"""The constrained benchmark's harness (check/qp_bench.py, templates/bench/bench_qp.c.in) on steps recorded by experiments/constrained_bench.py.

The harness must replay what the Python binding ran: the stateful step gives the recorded torques
and states, the stateless law the binding's outputs for the same inputs. Times are only checked
to be positive: no wall-clock bound is asserted.
"""

import numpy as np
import pytest
from mpci_codegen.experiments import constrained_bench as cb
from mpci_codegen.experiments import constrained_runs as ce

from mpci_codegen.check import qp_bench as qb
from mpci_codegen.laws import RULE_STATE, plan_rows
from mpci_codegen.runtime.constrained import ConstrainedLaw


@pytest.fixture(scope="module")
def ctx(lib):
    return ce.Context.build(lib=lib)


@pytest.fixture(scope="module")
def recorded(ctx):
    """0.75 s of the step (its preview reaches the jump at 0.375 s) and 0.75 s of fast F (limited from 0.525 s)."""
    return {
        "joint_mpci_qp": [cb.record(ctx, "joint_mpci_qp", "step", "nominal", duration=0.75)],
        "task_nik_qp": [cb.record(ctx, "task_nik_qp", "fast F", "nominal", duration=0.75)],
    }


@pytest.fixture(scope="module")
def harness(ctx, tmp_path_factory):
    build = tmp_path_factory.mktemp("bench_qp")
    return build, qb.build_harness(ctx.lib.folder, build, "-O2"), qb.build_harness(ctx.lib.folder, build, "-O2", True)


def _stateless_inputs(seq, k):
    """Step k's inputs of the stateless law at a first step of its rule (zeros), cold, as the harness calls it.

    Its identification is the stateful struct's before the step.
    """
    n = len(seq.q[k])
    z, first, cold, new = (
        seq.z_in()[k],
        np.zeros((n, len(RULE_STATE))),
        np.zeros(plan_rows(n, 5, 5)),
        seq.ident_before[k],
    )
    if seq.task:
        return seq.q[k], seq.dq[k], seq.T_preview[k], seq.qd_prev[k], z, first, new, cold, seq.limits
    return seq.q[k], seq.dq[k], seq.qd_now[k], seq.preview[k], z, first, new, cold, seq.limits


@pytest.mark.slow
@pytest.mark.parametrize("law", ["joint_mpci_qp", "task_nik_qp"])
def test_the_harness_times_the_recorded_steps_and_returns_what_the_binding_returns(ctx, recorded, harness, law):
    build, exe, counting = harness
    (seq,) = recorded[law]
    out = qb.replay(exe, [seq], passes=2, build=build)
    assert out["ns"].shape == (2, seq.steps, len(qb.FUNCTIONS))
    used = [qb.FUNCTIONS.index(f) for f in ("stateful", "stateless", "unconstrained", "dynamics", "rnea")]
    if seq.task:
        used += [qb.FUNCTIONS.index("nik_preview"), qb.FUNCTIONS.index("task_plan")]
    assert np.all(out["ns"][:, :, used] > 0)
    if seq.task:  # the task law's plan timed alone is the computation the task step makes after its preview
        assert np.array_equal(out["task_plan"]["tau"], seq.tau)
    # the stateful step from _init and _set_limits replays the closed loop the binding ran
    assert np.array_equal(out["stateful"]["tau"], seq.tau)
    assert np.array_equal(out["stateful"]["z"], seq.z_after)
    assert np.array_equal(out["stateful"]["iterations"], seq.iterations)
    assert np.array_equal(out["stateful"]["active"], seq.active)
    assert (seq.active != 0).any() and (seq.active == 0).any()  # some steps limited, some not
    # the stateless law equals the binding's for the same inputs
    law_fn = ConstrainedLaw(ctx.lib, law)
    for k in range(seq.steps):
        want = law_fn(*_stateless_inputs(seq, k))
        got = out["stateless"]
        assert np.array_equal(got["tau"][k], want.tau), k
        assert np.array_equal(got["z_next"][k], want.z_next), k
        assert np.array_equal(got["w_plan"][k], want.w_plan), k
        assert got["iterations"][k] == want.iterations and got["status"][k] == want.status, k
        if seq.task:
            assert np.array_equal(got["qd_next"][k], want.qd_next), k
    # z_in makes the stateless law's z+ the stateful step's: the same QP, so the same torque
    np.testing.assert_allclose(out["stateless"]["tau"], seq.tau, rtol=0, atol=1e-9)
    # the counting build: one rnea call for an unconstrained plan (its check is the torque), two for
    # a plan that solved a joint (up to four: a limit's onset plans twice), no coupled phase here
    counted = qb.replay(counting, [seq], passes=1, build=build)
    assert np.array_equal(counted["stateful"]["tau"], seq.tau)
    calls = counted["rnea_calls"]
    assert np.all((calls >= 1) & (calls <= 4))
    assert np.all(calls[seq.active != 0] >= 2) and np.all(seq.active[calls == 1] == 0)
    assert np.all(counted["dynamics_calls"] == 0)  # measured: the torque limits never bind here
    phase, alone = qb.phases_of(qb.qps_of(ctx.lib, ctx.cref, seq), counted["dynamics_calls"])
    assert set(phase.tolist()) == {0, 1} and np.array_equal(alone > 0, seq.active != 0)  # the C's own report
    assert np.all(out["dynamics_calls"] == -1)  # the timed build does not count


def _figures(median, active, largest, plan_largest, daqp_largest, ratio_all, ratio_active):
    stat = {"all": {"median_ns": median, "max_ns": largest}, "active": {"median_ns": active, "max_ns": largest}}
    return {
        "timing": {"-O3": {"stateful": stat, "plan": {"all": {"median_ns": median, "max_ns": plan_largest}}}},
        "anchors": {"daqp_warm": {"all": {"max_ns": daqp_largest}}},
        "ratios": {
            "daqp_warm_over_plan_O3": {"all": {"of_medians": ratio_all}, "active": {"of_medians": ratio_active}}
        },
    }


def test_the_targets_hold_the_largest_step_and_the_torque_bound_runs_to_their_bounds():
    """0.4 × 25.3 µs on the largest step, and DAQP's largest over the plan's ≥ 5; the torque-bound runs only those."""
    data = {
        "laws": {"joint_mpci_qp": _figures(600.0, 2000.0, 10_000.0, 9_000.0, 46_000.0, 5.3, 7.0)},
        "torque_bound": _figures(600.0, 7000.0, 34_000.0, 33_000.0, 60_000.0, 5.2, 2.2),
    }
    checks = {(c["law"], c["check"]): c["ok"] for c in qb.acceptance(data)}
    closed = {k[1]: ok for k, ok in checks.items() if k[0] == "joint_mpci_qp"}
    bound = {k[1]: ok for k, ok in checks.items() if k[0] == "joint_mpci_qp, torque-bound"}
    assert len(closed) == 7 and all(closed.values())  # 10.0 µs ≤ 10.12; 46 / 9 = 5.1
    assert len(bound) == 4 and not any(k.startswith("median, ") or k.startswith("maximum") for k in bound)
    assert [bound[k] for k in sorted(bound)] == [False, True, False, False]  # active 2.2, all 5.2, largest 1.8; 34 µs
