"""``[output] gravity = "excluded"``: every law's command plus what the robot adds is the included law's torque.

The robot adds ``gravity`` (``g(θ)`` and the joints' friction) itself; the torque limits bound
the torque the motors produce, so the clamp and the integral's freeze are the included law's.
"""

import dataclasses

import numpy as np
import pytest
from helpers import random_inputs

from mpci_codegen.check.reference import Reference
from mpci_codegen.limits import plan_limits
from mpci_codegen.runtime.constrained import ConstrainedController
from mpci_codegen.runtime.controllers import JointMPCI
from mpci_codegen.runtime.stateful import StatefulJointMPCI

# each test builds or uses a second generated folder (about 10 s): the full suite runs them, the one-minute loop not
pytestmark = pytest.mark.slow

#: Within a few roundings of torques of up to 150 N·m.
TOL = 1e-12


@pytest.fixture(scope="module")
def excluded_cfg(cfg):
    return cfg.replace(output={"gravity": "excluded"})


@pytest.fixture(scope="module")
def lib_excluded(excluded_cfg, tmp_path_factory, cache, monkeypatch_module):
    from mpci_codegen.emit.generate import emit
    from mpci_codegen.runtime.library import GeneratedLibrary

    monkeypatch_module.setenv("MPCI_CACHE_DIR", str(cache))
    return GeneratedLibrary(emit(excluded_cfg, tmp_path_factory.mktemp("excluded")).folder)


@pytest.fixture(scope="module")
def monkeypatch_module():
    with pytest.MonkeyPatch.context() as mp:
        yield mp


def _tau(out) -> np.ndarray:
    """The torque of a law's outputs (the first, or the only one)."""
    return np.ravel(out[0] if isinstance(out, tuple) else out)


def _joint_args(x, law):
    return {
        "joint_mpc": (x["q"], x["dq"], x["qd_preview"]),
        "joint_mpci": (x["q"], x["dq"], x["qd_now"], x["qd_preview"], x["z"]),
    }[law]


@pytest.mark.parametrize("law", ["joint_mpc", "joint_mpci"])
def test_the_excluded_command_plus_gravity_is_the_included_torque(law, lib, lib_excluded, ur5, cfg, excluded_cfg):
    ref, ref_ex = Reference(ur5, cfg), Reference(ur5, excluded_cfg)
    rng = np.random.default_rng(3)
    for _ in range(50):
        x = random_inputs(rng, 6, 5)
        args = _joint_args(x, law)
        g_c, g_ref = lib_excluded.gravity(x["q"], x["dq"]), ref_ex.gravity(x["q"], x["dq"])
        tau_c, tau_c_ex = _tau(lib.functions[law](*args)), _tau(lib_excluded.functions[law](*args))
        tau_r, tau_r_ex = _tau(getattr(ref, law)(*args)), _tau(getattr(ref_ex, law)(*args))
        np.testing.assert_allclose(tau_c_ex + g_c, tau_c, rtol=0, atol=TOL)
        np.testing.assert_allclose(tau_r_ex + g_ref, tau_r, rtol=0, atol=TOL)
        assert np.abs(g_c).max() > 1.0  # gravity is there to leave out


def test_gravity_is_rnea_at_rest_and_the_friction_the_model_has(lib_excluded, ur5):
    rng = np.random.default_rng(5)
    x = random_inputs(rng, 6, 5)
    np.testing.assert_allclose(
        lib_excluded.gravity(x["q"], x["dq"]), lib_excluded.rnea(x["q"], np.zeros(6), np.zeros(6)), atol=1e-13
    )


def test_the_stateful_clamp_bounds_the_torque_the_motors_produce(lib, lib_excluded):
    """A torque limit that binds: the excluded step's command plus gravity is the included step's clamped torque."""
    tight = dataclasses.replace(lib.safety, tau_max=np.array([40.0, 40.0, 20.0, 5.0, 5.0, 5.0]))
    for make in (StatefulJointMPCI, JointMPCI):  # the C struct's step, and the Python controller over the C law
        inc, exc = make(lib, safety=tight), make(lib_excluded, safety=tight)
        rng = np.random.default_rng(8)
        clamped = 0
        for _ in range(60):
            x = random_inputs(rng, 6, 5)
            a = inc.step(x["q"], x["dq"], x["qd_now"], x["qd_preview"])
            b = exc.step(x["q"], x["dq"], x["qd_now"], x["qd_preview"])
            np.testing.assert_allclose(b + lib_excluded.gravity(x["q"], x["dq"]), a, rtol=0, atol=TOL)
            assert inc.saturated == exc.saturated
            np.testing.assert_allclose(exc.z, inc.z, rtol=0, atol=1e-15)
            clamped += bool(inc.saturated)
        assert clamped > 20, make  # the limit binds on most steps: the clamp is what is compared


@pytest.mark.parametrize("law", ["joint_mpci_qp", "task_nik_qp"])
def test_the_constrained_command_plus_gravity_is_the_included_torque(law, lib, lib_excluded, ur5, cfg):
    limits = plan_limits(cfg, ur5)
    limits = dataclasses.replace(limits, tau_max=np.minimum(limits.tau_max, [20.0, 2.0, 12.0, 2.0, 2.0, 2.0]))
    inc, exc = ConstrainedController(lib, law, limits), ConstrainedController(lib_excluded, law, limits)
    rng = np.random.default_rng(13)
    q = np.array([0.3, -1.8, 1.9, -1.2, -1.4, 0.5])
    dq = np.zeros(6)
    bound = 0
    for k in range(40):
        if law == "joint_mpci_qp":
            target = q + 0.02 * np.sin(0.1 * k)
            args = (q, dq, target, target[:, None] + np.zeros((6, 5)))
        else:
            args = (q, dq, np.tile(lib.fk(q + 0.01), 5))
        a, b = inc.step(*args), exc.step(*args)
        np.testing.assert_allclose(b + lib_excluded.gravity(q, dq), a, rtol=0, atol=TOL)
        assert inc.saturated == exc.saturated and inc.status == exc.status and inc.active == exc.active
        bound += "torque" in inc.active
        q, dq = q + 0.002 * rng.standard_normal(6), 0.05 * rng.standard_normal(6)
    assert bound > 10  # the torque rows, on the torque the motors produce, bind
