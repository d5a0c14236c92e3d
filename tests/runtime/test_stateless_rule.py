"""One constrained law behind both APIs: the stateless function carries the integral rule's state explicitly.

The stateful ``_step`` is the stateless ``<prefix>_joint_mpci_qp`` with ``z``, ``rule`` and the
solver's warm start ``warm`` kept in the struct: carried by the caller instead, over a closed loop,
the stateless law gives the same torques and state to the bit. The stateless function driven
alone, its state carried by the caller as ``docs/c-api.md`` shows, keeps the limits on the heavy
plant where the rule matters.
"""

import warnings

import numpy as np
import pytest
from mpci_codegen.sim.closed_loop import run
from mpci_codegen.sim.plant import Mismatch, Plant
from mpci_codegen.sim.scenarios import JointScenario

from mpci_codegen.errors import JointLimitWarning
from mpci_codegen.laws import RULE_STATE
from mpci_codegen.runtime.constrained import ConstrainedController, ConstrainedLaw
from mpci_codegen.runtime.protocol import StepReport, user_inputs

START = np.array([0.3, -1.8, 1.9, -1.2, -1.4, 0.5])  # rad: the constrained experiments' move
MOVE = np.array([-0.8, 0.6, -0.9, 0.7, -0.6, -0.8])
V_MAX, A_MAX = 0.9, 6.0  # rad/s, rad/s²
#: A plant a user meets: 1.5 kg 10 cm along the flange, links x0.9, 1 N·m·s/rad of damping per joint.
HEAVY = Mismatch(payload_mass=1.5, payload_offset=(0, 0, 0.1), mass_scale=0.9, damping=1.0)


class Stateless:
    """The stateless C law in the closed loop, its ``z`` and ``rule`` carried here (a Controller)."""

    law = "joint_mpci_qp"
    inputs = user_inputs("joint_mpci_qp")

    def __init__(self, lib, limits, twin=None):
        self.fn, self.limits, self.twin = ConstrainedLaw(lib, self.law), limits, twin
        self.reset()

    def reset(self):
        n = self.limits.shape[0]
        self.z, self.rule = np.zeros(n), np.zeros((n, len(RULE_STATE)))  # zeros: the first step
        self.warm = np.zeros(self.fn.entry.arg("warm").shape(n, self.fn.p, self.fn.m)[0])  # zeros: cold
        self.ident = np.zeros(self.fn.entry.arg("ident").shape(n, self.fn.p, self.fn.m)[0])  # zeros: no estimate
        self.report, self.steps, self.warm_steps = StepReport(np.zeros(n)), 0, 0

    def step(self, q, dq, qd_now, qd_preview):
        out = self.fn(q, dq, qd_now, qd_preview, self.z, self.rule, self.ident, self.warm, self.limits)
        if self.twin is not None:  # the stateful law, its state in its struct, alongside
            tau = self.twin.step(q, dq, qd_now, qd_preview)
            self.compare(tau, out)
        self.warm_steps += bool(np.any(self.warm))
        self.z, self.rule, self.warm, self.steps = out.z_next, out.rule_next, out.warm_next, self.steps + 1
        self.ident = out.ident_next
        self.report = StepReport(out.tau.copy(), out.status, iterations=out.iterations, z=out.z_next.copy())
        return out.tau

    def compare(self, tau, out):
        """The stateful step against the stateless law, each carrying its own state: equal to the bit."""
        twin, at = self.twin, f"step {self.steps}"
        assert np.array_equal(tau, out.tau), at
        assert np.array_equal(twin.z, out.z_next), at
        assert np.array_equal(twin.rule, out.rule_next), at
        assert np.array_equal(twin.warm, out.warm_next), at
        assert np.array_equal(twin.ident, out.ident_next), at
        assert twin.iterations == out.iterations, at


def _limits(lib):
    lim = ConstrainedLaw(lib, "joint_mpci_qp").default_limits.as_array().copy()
    lim[:, 2], lim[:, 3] = V_MAX, A_MAX
    return lim


def _run(controller, robot, horizon):
    scenario = JointScenario("limited move", START, START + MOVE, duration=1.2, horizon=horizon)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", JointLimitWarning)
        return run(controller, Plant(robot, HEAVY), scenario, 0.025, 5, horizon)


@pytest.mark.slow
def test_the_stateful_step_is_the_stateless_law_plus_its_struct(lib_identify, ur5):
    # over a second: the full suite runs it, the one-minute loop does not
    lib = lib_identify  # [limits] identify = true: its state too is carried
    limits = _limits(lib)
    twin = ConstrainedController(lib, "joint_mpci_qp", limits)
    ctrl = Stateless(lib, limits, twin)
    trace = _run(ctrl, ur5, 4.0)
    assert ctrl.steps == len(trace.t) - 1 == 160  # every period of 4 s compared
    assert any(r.iterations for r in trace.reports)  # the limits shaped the plans: the rule was exercised
    assert ctrl.warm_steps > 20  # and the warm start carried active rows over
    assert ctrl.ident[0] > 1.0  # and the identification found most of the 1.5 kg payload (its estimate's first part)


@pytest.mark.slow
def test_the_stateless_law_in_a_closed_loop_keeps_its_limits_on_the_heavy_plant(lib, ur5):
    # over a second: the full suite runs it, the one-minute loop does not
    limits = _limits(lib)
    ctrl = Stateless(lib, limits)
    trace = _run(ctrl, ur5, 10.0)
    speed = np.abs(trace.dq[1:]).max()
    assert speed <= 1.03 * V_MAX  # sampled at the control rate; MPC-I's plain integral reached 58x v_max
    assert np.all(np.abs(trace.tau) <= limits[:, 4])
    final = np.degrees(np.abs(trace.q[-1] - (START + MOVE))).max()
    assert final < 0.5  # deg at 10 s; the stateful law's 0.10 (docs/design/integral-under-damping.md)
