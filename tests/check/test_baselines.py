"""The laws users would pick instead: computed-torque PD and PID and joint impedance, as registry laws.

Emitted and verified like the others (the committed UR5 folders emit them: ``generated/``); their
gains are MPC-I's own loop polynomial, and joint impedance's are ``[baselines]``'s.
"""

import numpy as np
import pytest
from helpers import over_tolerance

from mpci_codegen.check.reference import Reference
from mpci_codegen.check.verify import compare
from mpci_codegen.control.baselines import impedance_gains
from mpci_codegen.control.joint import joint_gains
from mpci_codegen.errors import ConfigError
from mpci_codegen.runtime.stateful import StatefulController

BASELINES = ["ct_pd", "ct_pid", "joint_impedance"]


def test_the_computed_torque_gains_are_mpci_loop_polynomial(ur5, cfg):
    ref, gains = Reference(ur5, cfg), joint_gains(cfg)
    s0, s1, kappa = ref.loop_polynomial
    assert s0 == pytest.approx(gains.sigma0, rel=1e-12) and s1 == pytest.approx(gains.sigma1, rel=1e-12)
    assert kappa == pytest.approx(gains.kappa, rel=1e-12)


@pytest.mark.parametrize("precision", ["double", pytest.param("float", marks=pytest.mark.slow)])
def test_the_committed_c_is_the_reference(precision, request, ref):
    library = request.getfixturevalue("lib" if precision == "double" else "lib_f32")  # built only when asked
    worst = compare(library, ref, BASELINES, samples=100)
    assert not over_tolerance(worst, precision), worst


def test_ct_pd_is_computed_torque_on_the_quintic(lib, ref):
    """At the desired state the law is the inverse dynamics of the desired acceleration, and nothing else."""
    q, dq, ddq = np.array([0.2, -1.2, 1.5, -0.5, 1.2, 0.3]), np.full(6, 0.1), np.linspace(-1, 1, 6)
    np.testing.assert_allclose(lib.ct_pd(q, dq, q, dq, ddq), ref.rnea(q, dq, ddq), rtol=0, atol=1e-9)
    np.testing.assert_allclose(lib.joint_impedance(q, dq, q, dq), ref.rnea(q, dq, np.zeros(6)), rtol=0, atol=1e-9)


def test_ct_pid_keeps_its_integral_in_the_struct_and_freezes_it_when_saturated(lib):
    ctrl = StatefulController(lib, "ct_pid")
    q = np.array([0.2, -1.2, 1.5, -0.5, 1.2, 0.3])
    ctrl.step(q, np.zeros(6), q + 0.01, np.zeros(6), np.zeros(6))
    assert np.allclose(ctrl.c.field("z"), 0.01 * 0.025)
    before = ctrl.c.field("z")
    ctrl.step(q, np.zeros(6), q + 50.0, np.zeros(6), np.zeros(6))  # an error that saturates every joint
    assert ctrl.saturated and np.array_equal(ctrl.c.field("z")[ctrl.saturated], before[ctrl.saturated])


def test_impedance_gains_default_to_mpc_bandwidth_on_the_mass_diagonal(ur5, cfg):
    k, d = impedance_gains(ur5, cfg, joint_gains(cfg))
    ref = Reference(ur5, cfg)
    np.testing.assert_allclose(k, ref.impedance_gains[0], rtol=1e-12)
    np.testing.assert_allclose(d, ref.impedance_gains[1], rtol=1e-12)
    given = cfg.replace(baselines={"stiffness": [600.0] * 6, "damping": [50.0] * 6})
    assert impedance_gains(ur5, given, joint_gains(given))[0].tolist() == [600.0] * 6
    with pytest.raises(ConfigError, match=r"baselines.stiffness: has 7 values, needs 6"):
        impedance_gains(ur5, cfg.replace(baselines={"stiffness": [1.0] * 7}), joint_gains(cfg))
    with pytest.raises(ConfigError, match=r"baselines.damping: value 2 is -1.0: must be a number >= 0"):
        cfg.replace(baselines={"damping": [1.0, -1.0]})
