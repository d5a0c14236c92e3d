"""The generated constrained laws in closed loop: the same motion as their NumPy reference."""

import warnings
from dataclasses import replace

import numpy as np
import pytest
from mpci_codegen.experiments import integral_study as cs
from mpci_codegen.sim.plant import Plant

from mpci_codegen.check.plan_reference import ConstrainedMPCI, ConstrainedReference
from mpci_codegen.errors import JointLimitWarning
from mpci_codegen.laws import RULE_STATE
from mpci_codegen.limit_kinds import COLUMNS as LIMIT_COLUMNS
from mpci_codegen.runtime.constrained import ConstrainedController, ConstrainedLaw
from mpci_codegen.runtime.stateful import StatefulJointMPCI


@pytest.fixture(scope="module")
def cref(ref):
    return ConstrainedReference(ref)


def _loop(ctrl, plant, scenario, dt, p, steps, limits_at=None):
    plant.reset(scenario.start)
    ctrl.reset()
    qs, dqs = [], []
    for k in range(steps):
        if limits_at is not None and k in limits_at:
            ctrl.set_limits(limits_at[k])
        q, dq = plant.measure()
        t = k * dt
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", JointLimitWarning)
            tau = ctrl.step(q, dq, scenario.at(t), scenario.preview(t, dt, p))
        plant.apply(tau, dt)
        qs.append(plant.state()[0])
        dqs.append(plant.state()[1])
    return np.array(qs), np.array(dqs)


@pytest.mark.parametrize("scenario", ["fast J", "step", "joint stop", "torque"])
def test_the_c_moves_the_arm_as_its_reference(ref, cref, lib, ur5, scenario):
    """2 s on the 1 kg mismatch plant; "torque": fast J with every torque limit at 40 % of the URDF's."""
    sc = cs.scenarios()["fast J" if scenario == "torque" else scenario]
    limits = cs._limits(ref, "fast J" if scenario == "torque" else scenario)
    if scenario == "torque":
        limits = limits.replace(tau_max=0.4 * limits.tau_max)
    dt, p = ref.cfg.controller.dt, ref.p
    c = ConstrainedController(lib, "joint_mpci_qp", limits)
    got, _ = _loop(c, Plant(ur5, cs.HEAVY), sc, dt, p, 80)
    want, _ = _loop(ConstrainedMPCI(cref, limits), Plant(ur5, cs.HEAVY), sc, dt, p, 80)
    assert np.abs(got - want).max() <= 1e-9  # measured 1e-15 to 4e-15 rad


class _NoEstimate:
    """The stateless C law, its state carried but the identification's held at its start (no estimate)."""

    def __init__(self, lib, limits):
        self.fn, self.limits = ConstrainedLaw(lib, "joint_mpci_qp"), limits

    def reset(self):
        n, e = self.limits.shape[0], self.fn.entry
        self.z, self.rule = np.zeros(n), np.zeros((n, len(RULE_STATE)))
        self.ident, self.warm = (np.zeros(e.arg(a).shape(n, self.fn.p, self.fn.m)[0]) for a in ("ident", "warm"))

    def step(self, q, dq, qd_now, qd_preview):
        out = self.fn(q, dq, qd_now, qd_preview, self.z, self.rule, self.ident, self.warm, self.limits)
        self.z, self.rule, self.warm = out.z_next, out.rule_next, out.warm_next
        return out.tau


def test_with_no_limit_and_no_estimate_the_law_is_joint_mpci(ref, lib, ur5):
    """No limit at all (torque neither), the identification at its start: the closed loop of joint_mpci.

    With its estimate the law is joint_mpci plus the estimate's torque: the same at the first step.
    """
    sc = cs.scenarios()["fast J"]
    none = np.tile([-np.inf] + [np.inf] * (len(LIMIT_COLUMNS) - 1), (ref.n, 1))
    got, _ = _loop(_NoEstimate(lib, none), Plant(ur5, cs.MISMATCH), sc, ref.cfg.controller.dt, ref.p, 80)
    mpci = StatefulJointMPCI(lib, replace(lib.safety, tau_max=np.full(ref.n, np.inf)))
    want, _ = _loop(mpci, Plant(ur5, cs.MISMATCH), sc, ref.cfg.controller.dt, ref.p, 80)
    assert np.abs(got - want).max() <= 1e-12
    first, _ = _loop(ConstrainedController(lib, "joint_mpci_qp", none), Plant(ur5, cs.MISMATCH), sc, 0.025, ref.p, 1)
    assert np.abs(first - want[:1]).max() <= 1e-12


def test_a_speed_slider_is_honoured_at_once(ref, lib, ur5):
    """Halving v_max at 0.5 s of the fast J: from the next steps on the speed stays below the new limit."""
    sc = cs.scenarios()["fast J"]
    limits = cs._limits(ref, "fast J")
    slow = limits.replace(v_max=0.5 * limits.v_max)
    ctrl = ConstrainedController(lib, "joint_mpci_qp", limits)
    _, dqs = _loop(ctrl, Plant(ur5, cs.NOMINAL), sc, ref.cfg.controller.dt, ref.p, 80, {20: slow})
    assert np.abs(dqs[:20]).max() > 0.6  # measured: the arm was faster than the new limit
    # a_max = 8 rad/s² takes the speed from 1.0 down to 0.5 rad/s in 0.0625 s: 3 periods
    assert np.abs(dqs[24:]).max() <= 0.5 * 1.01
    np.testing.assert_array_equal(ctrl.limits.as_array(), slow.as_array())


@pytest.mark.slow  # over a second: the full suite runs it, the one-minute loop does not
def test_the_float_build_moves_the_arm_as_the_double(ref, lib, lib_f32, ur5):
    """2 s of fast J on the mismatch plant: float against double C (measured 1.7e-6 rad over 10 s)."""
    sc, limits = cs.scenarios()["fast J"], cs._limits(ref, "fast J")
    runs = [
        _loop(
            ConstrainedController(b, "joint_mpci_qp", limits),
            Plant(ur5, cs.MISMATCH),
            sc,
            ref.cfg.controller.dt,
            ref.p,
            80,
        )[0]
        for b in (lib, lib_f32)
    ]
    assert np.abs(runs[0] - runs[1]).max() <= 1e-5


def test_task_nik_qp_moves_the_arm_as_its_reference(lib):
    """2 s of the fast F (v_max 0.8 rad/s) on the mismatch plant: the C against the NumPy chain and plan."""
    from mpci_codegen.experiments import constrained_runs as ce

    ctx = ce.Context.build(lib=lib)
    kind, scenario = ce.scenarios(ctx)["fast F"]
    limits = ce.limits_for(ctx, "fast F")
    runs = {
        backend: ce.run(
            ce.constrained_controller(kind, limits, ctx, backend),
            Plant(ctx.robot, ce.PLANTS["mismatch"]),
            kind,
            scenario,
            ctx.cfg.controller.dt,
            ctx.cfg.controller.p,
            duration=2.0,
        )
        for backend in ("c", "reference")
    }
    assert runs["c"]["active"].any()  # the speed limit shapes the motion
    assert np.abs(runs["c"]["q"] - runs["reference"]["q"]).max() <= 1e-9
