"""``[controller] delay = d`` in the constrained law ``joint_mpci_qp``: its plan for the state when the torque acts.

The stateless law takes ``w_flight`` (before ``limits``) and returns ``w_flight_next`` (last);
the struct keeps them. Checked here: the C against the reference (double), the stateful step
against the stateless law carried by hand, the prediction against the unconstrained laws', the
refusals of what does not compensate a delay yet, and the FR3's fast move in the loops that
broke the law before (``docs/design/integral-under-limits.md``).
"""

import numpy as np
import pytest
from helpers import over_tolerance

from mpci_codegen.check.plan_reference import ConstrainedReference
from mpci_codegen.check.reference import Reference
from mpci_codegen.check.verify import compare_constrained
from mpci_codegen.errors import ConfigError
from mpci_codegen.laws import ident_size, law_at, plan_rows
from mpci_codegen.runtime.constrained import ConstrainedController, ConstrainedLaw

LAWS = ["rnea", "dynamics", "ident_terms", "joint_mpci_qp"]


def _delayed(cfg, delay):
    return cfg.replace(controller={"delay": delay}, output={"laws": LAWS})


@pytest.fixture(scope="module", params=[1, 2])
def delayed(request, cfg, tmp_path_factory, cache):
    from mpci_codegen.emit.generate import emit
    from mpci_codegen.runtime.library import GeneratedLibrary

    dcfg = _delayed(cfg, request.param)
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("MPCI_CACHE_DIR", str(cache))
        return dcfg, GeneratedLibrary(emit(dcfg, tmp_path_factory.mktemp(f"qp_delay{request.param}")).folder)


def test_the_constrained_law_takes_the_commands_in_flight_before_its_limits():
    entry = law_at("joint_mpci_qp", 2)
    assert entry.names_in[-2:] == ("w_flight", "limits") and entry.names_out[-1] == "w_flight_next"
    assert entry.carries[-1].name == "w_flight" and "at step k+2" in entry.arg("qd_now").doc
    assert [a.name for a in entry.user_inputs] == ["q", "dq", "qd_now", "qd_preview"]  # the step's signature


def test_what_does_not_compensate_a_delay_is_refused(cfg):
    _delayed(cfg, 1)  # joint_mpci_qp does
    with pytest.raises(ConfigError, match="controller.delay: task_nik_qp does not compensate a delay yet"):
        cfg.replace(controller={"delay": 1})  # the default laws list task_nik_qp
    with pytest.raises(ConfigError, match="limits.identify: the identification regresses"):
        _delayed(cfg, 1).replace(limits={"identify": True})


def test_the_prediction_is_the_unconstrained_laws(cfg, ur5):
    """The plan's state when the torque acts: the double integrator of each command less κz, as MPC-I's."""
    dcfg = _delayed(cfg, 2)
    ref = Reference(ur5, dcfg)
    cref = ConstrainedReference(ref)
    rng = np.random.default_rng(7)
    q, dq, z, w = rng.uniform(-1, 1, 6), rng.uniform(-1, 1, 6), rng.uniform(-0.01, 0.01, 6), rng.uniform(-3, 3, (6, 2))
    for got, want in zip(cref.acting(q, dq, w, z), ref.predicted(q, dq, w, z), strict=True):
        np.testing.assert_allclose(got, want, rtol=0, atol=1e-12)
    assert all(np.array_equal(a, b) for a, b in zip(cref.acting(q, dq, None, z), (q, dq), strict=True))


@pytest.mark.slow  # a build and 1,800 draws: the full suite runs it, the one-minute loop does not
def test_the_c_is_the_reference(delayed, ur5):
    dcfg, lib = delayed
    worst, relaxed = compare_constrained(lib, Reference(ur5, dcfg), ["joint_mpci_qp"], samples=40)
    assert not over_tolerance(worst), worst
    assert worst["joint_mpci_qp"]["w_flight_next"] < 1e-9 and relaxed["joint_mpci_qp"] > 0


@pytest.mark.slow
def test_the_stateful_step_is_the_stateless_law_carried(delayed):
    """The struct keeps w_flight as a caller of the stateless law would: the same torques to the bit."""
    dcfg, lib = delayed
    d, n = dcfg.controller.delay, 6
    ctrl, law = ConstrainedController(lib, "joint_mpci_qp"), ConstrainedLaw(lib, "joint_mpci_qp")
    lim = ctrl.limits.as_array()
    lim[:, 3] = 2.0  # a_max: the plan is limited within the run
    ctrl.set_limits(lim)
    z, rule = np.zeros(n), np.zeros((n, 7))
    ident, warm, flight = np.zeros(ident_size(n)), np.zeros(plan_rows(n, law.p, law.m)), np.zeros((n, d))
    rng = np.random.default_rng(5)
    q0 = np.array([0.3, -1.8, 1.9, -1.2, -1.4, 0.5])
    limited = 0
    for k in range(40):
        q, dq = q0 + 0.01 * k + rng.normal(scale=1e-3, size=n), rng.uniform(-0.3, 0.3, n)
        args = (q, dq, q0 + 0.02 * (k + 1), q0[:, None] + 0.02 * np.arange(k + 2, k + 7))
        tau = ctrl.step(*args)
        out = law(*args, z, rule, ident, warm, flight.squeeze(), lim)
        np.testing.assert_array_equal(tau, out.tau)
        np.testing.assert_array_equal(ctrl.report.plan_acceleration, out.w_plan[:, 0])  # the motion it commands
        z, rule, ident, warm = out.z_next, out.rule_next, out.ident_next, out.warm_next
        flight = np.reshape(out.w_flight_next, (n, d), order="F")
        limited += bool(ctrl.limited)
    assert limited and np.any(flight != 0)


@pytest.mark.slow  # a 7-joint build and four 2.5 s runs at 1 kHz
@pytest.mark.parametrize("loop", ["delay 2", "preset"])
def test_the_fr3_fast_move_holds_in_the_robots_loop(loop):
    """The FR3's fast move on the mismatch plant with its documented limits: diverged before, now settled.

    ``delay 2``: the plan compensates two periods; ``preset``: FCI-like (one period, 20-bit
    encoders, a velocity differentiated and filtered at 100 Hz, torque noise, drops), which the
    rule's former position error took for a disturbance.
    """
    import tempfile
    from pathlib import Path

    from mpci_codegen.experiments import real_loop as rl

    from mpci_codegen.emit.generate import emit

    d = rl.loop_for("fci", loop, True).delay
    with tempfile.TemporaryDirectory() as tmp:
        folder = str(emit(rl._config("fr3", d, True), Path(tmp)).folder)
        r = rl.run_case(("fr3", "mismatch", "fast", loop, "MPC-I QP", (("qp", d), folder)))
    assert r["abort"] is None and r["diverged"] is None, r
    assert r["final_deg"] < 0.001 and r["rms_deg"] < 0.01, r
    assert r["max_torque_rate"] <= 1000.0 * (1 + 1e-9) and r["violations"]["torque"] == 0, r
    assert not any(r["commanded"].values()), r  # the plan's motion within every documented limit
