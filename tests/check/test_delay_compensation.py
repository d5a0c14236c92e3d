"""``[controller] delay = d``: the predicting laws run on the state predicted for when their torque acts.

They take the accelerations in flight (``w_flight``, ``n × d``) and return them shifted
(``w_flight_next``); the stateful steps keep them in the struct. Checked here: the C against the
reference (double and float), the stateful step against the stateless law carried by hand, the
prediction itself, and the configuration's refusals.
"""

import numpy as np
import pytest
from helpers import over_tolerance

from mpci_codegen.check.reference import Reference
from mpci_codegen.check.verify import compare
from mpci_codegen.errors import ConfigError
from mpci_codegen.laws import law, law_at
from mpci_codegen.runtime.controllers import JointMPCI, TaskNIK
from mpci_codegen.runtime.stateful import StatefulJointMPCI, StatefulTaskNIK

LAWS = ["joint_mpc", "joint_mpci", "task_nik", "task_ik"]
EMITTED = ["fk", *LAWS]


def _delayed(cfg, delay, precision="double"):
    return cfg.replace(controller={"delay": delay}, output={"laws": EMITTED, "precision": precision})


@pytest.fixture(scope="module")
def monkeypatch_module():
    with pytest.MonkeyPatch.context() as mp:
        yield mp


@pytest.fixture(scope="module", params=[1, 2])
def delayed(request, cfg, tmp_path_factory, cache, monkeypatch_module):
    from mpci_codegen.emit.generate import emit
    from mpci_codegen.runtime.library import GeneratedLibrary

    monkeypatch_module.setenv("MPCI_CACHE_DIR", str(cache))
    dcfg = _delayed(cfg, request.param)
    return dcfg, GeneratedLibrary(emit(dcfg, tmp_path_factory.mktemp(f"delay{request.param}")).folder)


def test_a_law_that_predicts_gains_the_commands_in_flight():
    entry = law_at("joint_mpci", 2)
    assert entry.names_in[-1] == "w_flight" and entry.names_out[-1] == "w_flight_next"
    assert entry.arg("w_flight").shape(6, 5) == (6, 2) and entry.carries[-1].name == "w_flight"
    assert "at step k+2" in entry.arg("qd_now").doc
    assert law_at("joint_mpci", 0) is law("joint_mpci") and law_at("rnea", 2) is law("rnea")
    assert [a.name for a in entry.user_inputs] == [a.name for a in law("joint_mpci").user_inputs]  # signature unchanged


@pytest.mark.slow  # over a second: the full suite runs it, the one-minute loop does not
def test_the_c_is_the_reference(delayed, ur5):
    dcfg, lib = delayed
    worst = compare(lib, Reference(ur5, dcfg), LAWS, samples=60)
    assert not over_tolerance(worst), worst
    assert all("w_flight_next" in worst[name] for name in LAWS)


@pytest.mark.slow  # over a second: the full suite runs it, the one-minute loop does not
def test_the_float_c_is_the_double_reference(cfg, ur5, tmp_path, cache, monkeypatch):
    from mpci_codegen.emit.generate import emit
    from mpci_codegen.runtime.library import GeneratedLibrary

    monkeypatch.setenv("MPCI_CACHE_DIR", str(cache))
    fcfg = _delayed(cfg, 2, "float")
    lib = GeneratedLibrary(emit(fcfg, tmp_path).folder)
    worst = compare(lib, Reference(ur5, _delayed(cfg, 2)), LAWS, samples=60)
    assert not over_tolerance(worst, "float"), worst


def test_the_prediction_is_the_double_integrator_plus_the_integral_estimate(cfg, ur5):
    dcfg = _delayed(cfg, 2)
    ref = Reference(ur5, dcfg)
    rng = np.random.default_rng(4)
    q, dq, z, w = rng.uniform(-1, 1, 6), rng.uniform(-1, 1, 6), rng.uniform(-0.01, 0.01, 6), rng.uniform(-3, 3, (6, 2))
    dt = dcfg.controller.dt
    kappa = float(ref.K[0] @ ref.K_I @ ref.C @ np.eye(6)[0])  # the integral's gain on z, the same on each joint
    a0, a1 = w[:, 0] - kappa * z, w[:, 1] - kappa * z
    q1, dq1 = q + dt * dq + dt**2 / 2 * a0, dq + dt * a0
    want = (q1 + dt * dq1 + dt**2 / 2 * a1, dq1 + dt * a1)
    got = ref.predicted(q, dq, w, z)
    np.testing.assert_allclose(got[0], want[0], rtol=0, atol=1e-14)
    np.testing.assert_allclose(got[1], want[1], rtol=0, atol=1e-14)


@pytest.mark.slow  # over a second: the full suite runs it, the one-minute loop does not
def test_the_stateful_step_is_the_stateless_law_carried(delayed):
    """The C struct keeps w_flight exactly as a caller of the stateless law would: the same torques to the bit."""
    _, lib = delayed
    rng = np.random.default_rng(5)
    q0 = np.array([0.3, -1.8, 1.9, -1.2, -1.4, 0.5])
    pairs = [(StatefulJointMPCI(lib), JointMPCI(lib)), (StatefulTaskNIK(lib), TaskNIK(lib))]
    for c_ctrl, py_ctrl in pairs:
        for k in range(40):
            q = q0 + 0.01 * k + rng.normal(scale=1e-3, size=6)
            dq = rng.uniform(-0.3, 0.3, 6)
            if c_ctrl.law == "joint_mpci":
                args = (q, dq, q0 + 0.01 * (k + 1), q0[:, None] + 0.01 * np.arange(k + 2, k + 7))
            else:
                args = (q, dq, np.hstack([lib.fk(q0 + 0.01 * (k + i)) for i in range(2, 7)]))
            np.testing.assert_array_equal(c_ctrl.step(*args), py_ctrl.step(*args))
        assert np.any(py_ctrl.flight != 0)


def test_a_delay_is_whole_periods_up_to_three(cfg):
    for bad in (-1, 4, 1.5, True, "1"):
        with pytest.raises(ConfigError, match="controller.delay"):
            cfg.replace(controller={"delay": bad}, output={"laws": LAWS})


def test_the_constrained_laws_refuse_a_configuration_without_an_integral(cfg, tmp_path):
    from mpci_codegen.emit.generate import emit

    with pytest.raises(ConfigError, match=r"controller.k_i: the constrained laws .* need MPC-I's integral"):
        emit(cfg.replace(controller={"k_i": (0.0,) * 5}, output={"laws": ["joint_mpci_qp"]}), tmp_path)
