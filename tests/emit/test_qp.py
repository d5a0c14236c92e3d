"""The constrained laws' C (templates/qp_plan.c.in) against the NumPy + DAQP reference of the plan."""

from functools import partial

import numpy as np
import pytest

from mpci_codegen.check.plan_reference import ConstrainedReference
from mpci_codegen.errors import InputError
from mpci_codegen.laws import RULE_STATE, ident_size, plan_rows
from mpci_codegen.limit_kinds import COLUMNS as LIMIT_COLUMNS
from mpci_codegen.runtime.constrained import ConstrainedController, ConstrainedLaw
from mpci_codegen.status import CODES

#: The integral rule's state of a first step (the UR5's 6 joints): the stateless law is then MPC-I's integral.
FIRST_STEP = np.zeros((6, len(RULE_STATE)))

N, P, M = 6, 5, 5
#: No warm start for the solver (its n(2p + m) + 4n rows): the stateless law's first step.
COLD = np.zeros(plan_rows(N, P, M))
#: The identification's first step: no estimate.
NEW = np.zeros(ident_size(N))


@pytest.fixture(scope="module")
def cref(ref):
    return ConstrainedReference(ref)


@pytest.fixture(scope="module")
def law(lib):
    return ConstrainedLaw(lib, "joint_mpci_qp")


def _case(rng, kind):
    q = rng.uniform(-1.5, 1.5, N)
    dq = rng.uniform(-0.5, 0.5, N) * (0.2 if kind != "infeasible" else 2.0)
    preview = q[:, None] + rng.uniform(-0.15, 0.15, (N, P))
    z = rng.uniform(-0.01, 0.01, N)
    qd_now = q + rng.uniform(-0.01, 0.01, N)
    lim = np.full((N, len(LIMIT_COLUMNS)), np.inf)
    lim[:, 0] = -np.inf
    if kind in ("position", "all"):
        lim[:, 0], lim[:, 1] = q - 0.05, q + 0.02
    if kind in ("velocity", "all", "infeasible"):
        lim[:, 2] = 0.6 if kind != "infeasible" else 0.3
    if kind in ("acceleration", "all", "infeasible"):
        lim[:, 3] = 3.0 if kind != "infeasible" else 2.0
    if kind in ("torque", "all"):
        lim[:, 4] = [40.0, 40.0, 20.0, 5.0, 5.0, 5.0]
    return q, dq, qd_now, preview, z, lim


def _z_plus(ref, q, qd_now, z):
    return z + (qd_now - q) * ref.cfg.controller.dt


@pytest.mark.parametrize("kind", ["none", "position", "velocity", "acceleration", "torque", "all"])
def test_the_plan_equals_the_reference_on_random_feasible_instances(ref, cref, law, kind):
    rng = np.random.default_rng(11)
    worst, violation, active, solved = 0.0, 0.0, 0, 0
    for _ in range(40):
        q, dq, qd_now, preview, z, lim = _case(rng, kind)
        zp = _z_plus(ref, q, qd_now, z)
        want = cref.plan(q, dq, preview, zp, lim)
        if want.relaxed:  # some "all" cases are infeasible: checked below
            continue
        got = law(q, dq, qd_now, preview, z, FIRST_STEP, NEW, COLD, lim)
        solved += 1
        worst = max(worst, np.abs(got.w_plan - want.W).max() / (1.0 + np.abs(want.W).max()))
        qp = cref.problem(q, dq, preview, zp, lim)
        cx = qp.C @ got.w_plan.ravel()
        if cx.size:
            scale = 1.0 + np.abs(cx)
            violation = max(violation, float(np.max(np.maximum(qp.lower - cx, cx - qp.upper) / scale)))
        active += got.iterations > 0
        assert not got.status & CODES["WARN_RELAXED"]
        np.testing.assert_allclose(got.z_next, zp, rtol=0, atol=1e-15)
    assert solved >= 30
    assert worst <= 1e-9  # measured 1e-14 relative
    assert violation <= 1e-9
    assert (active > 0) == (kind != "none")


def test_with_no_limit_the_law_is_joint_mpci(ref, cref, law):
    rng = np.random.default_rng(3)
    for _ in range(20):
        q, dq, qd_now, preview, z, lim = _case(rng, "none")
        got = law(q, dq, qd_now, preview, z, FIRST_STEP, NEW, COLD, lim)
        tau, z_next = ref.joint_mpci(q, dq, qd_now, preview, z)
        assert got.iterations == 0 and got.status == 0
        np.testing.assert_allclose(got.tau, tau, rtol=0, atol=1e-12 * (1 + np.abs(tau).max()))
        np.testing.assert_allclose(got.z_next, z_next, rtol=0, atol=1e-12)
        want = cref.plan(q, dq, preview, _z_plus(ref, q, qd_now, z), lim).W  # joint_mpc's plan
        np.testing.assert_allclose(got.w_plan, want, rtol=0, atol=1e-12 * (1 + np.abs(want).max()))


def test_infeasible_limits_are_relaxed_as_the_reference_and_the_torque_holds(ref, cref, law):
    rng = np.random.default_rng(12)
    seen = 0
    for _ in range(30):
        q, dq, qd_now, preview, z, lim = _case(rng, "infeasible")
        lim[:, 4] = [60.0, 60.0, 30.0, 8.0, 8.0, 8.0]
        want = cref.plan(q, dq, preview, _z_plus(ref, q, qd_now, z), lim)
        got = law(q, dq, qd_now, preview, z, FIRST_STEP, NEW, COLD, lim)
        assert bool(got.status & CODES["WARN_RELAXED"]) == want.relaxed
        assert np.all(np.abs(got.tau) <= lim[:, 4])
        if want.relaxed:
            seen += 1
            np.testing.assert_allclose(got.w_plan, want.W, rtol=0, atol=1e-7 * (1 + np.abs(want.W).max()))
    assert seen >= 10


def test_the_torque_rows_hold_when_they_bind(ref, cref, law):
    rng = np.random.default_rng(14)
    bound = 0
    for _ in range(40):
        q, dq, qd_now, preview, z, lim = _case(rng, "torque")
        got = law(q, dq, qd_now, preview, z, FIRST_STEP, NEW, COLD, lim)
        zp = _z_plus(ref, q, qd_now, z)
        mass, bias = cref.torque_rows(q, dq, preview, zp)
        tau_lin = mass @ (got.w_plan[:, 0] + cref.kappa * zp) + bias
        assert np.all(np.abs(tau_lin) <= lim[:, 4] * (1 + 1e-9))
        assert np.all(np.abs(got.tau) <= lim[:, 4])
        bound += bool(np.any(np.isclose(np.abs(tau_lin), lim[:, 4], rtol=1e-9)))
    assert bound >= 10


@pytest.mark.parametrize(
    "change, message",
    [
        (lambda lim: lim.__setitem__((0, 0), 1.0) or lim.__setitem__((0, 1), 0.5), "q_min"),
        (lambda lim: lim.__setitem__((2, 2), -1.0), "v_max of joint 3"),
        (lambda lim: lim.__setitem__((1, 3), np.nan), "NaN"),
        (lambda lim: lim.__setitem__((4, 4), 0.0), "tau_max of joint 5"),
    ],
)
def test_bad_limits_are_refused_in_python_and_in_c(law, change, message):
    q, dq, qd_now, preview, z, lim = _case(np.random.default_rng(1), "all")
    change(lim)
    with pytest.raises(InputError, match=message):
        law(q, dq, qd_now, preview, z, FIRST_STEP, NEW, COLD, lim)
    status, out = law.call_raw(q, dq, qd_now, preview, z, FIRST_STEP, NEW, COLD, np.asfortranarray(lim))
    assert status == CODES["ERR_BAD_LIMIT"] and np.all(out["tau"] == 0)


def test_a_nan_state_is_an_error_and_the_torque_zero(law):
    q, dq, qd_now, preview, z, lim = _case(np.random.default_rng(2), "all")
    q[3] = np.nan
    status, out = law.call_raw(q, dq, qd_now, preview, z, FIRST_STEP, NEW, COLD, lim)
    assert status == CODES["ERR_NONFINITE_INPUT"] and np.all(out["tau"] == 0)


def test_a_joint_past_its_limit_is_warned_of_once_by_the_constrained_controller(lib, ur5):
    """The stateful constrained step warns as a joint leaves [q_min, q_max], not at every step."""
    import warnings

    from mpci_codegen.errors import JointLimitWarning

    ctrl = ConstrainedController(lib, "joint_mpci_qp")
    q = np.zeros(6)
    q[1] = ur5.upper[1] + 0.05  # past the URDF limit, which is the law's q_max
    inside = np.zeros(6)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        for q_now in (q, q, q, inside, q):
            ctrl.step(q_now, np.zeros(6), q_now, np.tile(q_now[:, None], (1, 5)))
    limits = [w for w in caught if issubclass(w.category, JointLimitWarning)]
    assert len(limits) == 2 and all(w.filename == __file__ for w in limits)
    assert str(limits[0].message).startswith("joint(s) 2 outside [q_min, q_max]: the plan starts there (q = [")
    ctrl.reset()
    with pytest.warns(JointLimitWarning):
        ctrl.step(q, np.zeros(6), q, np.tile(q[:, None], (1, 5)))


def test_set_limits_refuses_bad_limits_and_keeps_the_old_ones(lib):
    ctrl = ConstrainedController(lib, "joint_mpci_qp")
    before = ctrl.limits.as_array()
    bad = before.copy()
    bad[1, 0] = np.inf
    with pytest.raises(InputError, match="q_min of joint 2 is inf: use -inf for no limit"):
        ctrl.set_limits(bad)
    import ctypes

    arr = np.asfortranarray(bad)
    fn = lib._lib.mpci_ur5_joint_mpci_qp_set_limits
    status = fn(ctypes.byref(ctrl.struct), arr.ctypes.data_as(ctypes.POINTER(ctypes.c_double)))
    assert status == CODES["ERR_BAD_LIMIT"]
    np.testing.assert_array_equal(ctrl.limits.as_array(), before)  # the configuration's, from the URDF and [limits]
    np.testing.assert_array_equal(before, ctrl.default_limits.as_array())


@pytest.mark.parametrize("name", ["joint_mpci_qp", "task_nik_qp"])
def test_verify_draws_stay_below_the_iteration_bound(ref, lib, name):
    """The random states of verify, each kind of limit and all together: no plan reaches the bound."""
    from mpci_codegen.check import verify as V
    from mpci_codegen.check.limit_draws import draw_limits
    from mpci_codegen.check.plan_reference import ConstrainedReference
    from mpci_codegen.config import DEFAULT_MAX_ITER as MAX_ITER

    c_law, rng = ConstrainedLaw(lib, name), np.random.default_rng(0)
    cref = ConstrainedReference(ref)
    most = 0
    for kind in V.DRAWS:
        for _ in range(60):
            pool, args = V.constrained_sample(name, ref, rng, kind)
            got = c_law(*args, draw_limits(kind, ref, pool, rng, partial(getattr(cref, name), *args)))
            assert not got.status & CODES["WARN_ITER_LIMIT"]
            most = max(most, got.iterations)
    assert 0 < most < MAX_ITER


@pytest.mark.slow  # builds a library of its own
@pytest.mark.parametrize("kind", ["all feasible", "all feasible from past"])
def test_a_coupled_plan_with_many_active_rows_is_the_optimum_on_an_ill_conditioned_hessian(tmp_path, cache, kind):
    """The UR10 with the gains rule's stiff gains (the Hessian's smallest eigenvalue 1e-4), every kind
    of limit active and feasible: the C's plan is the reference's within 1e-9 rad/s².

    Without the fresh solve on the final active rows (``qp_refresh``), the coupled plans of two of
    these draws were 1.8e-5 and 1.6e-4 rad/s² away, while the reference matched an exact
    (40-digit) solve of the same active rows to 5e-13.
    """
    from mpci_codegen.experiments import arms

    from mpci_codegen.check import verify as V
    from mpci_codegen.check.limit_draws import draw_limits
    from mpci_codegen.check.reference import Reference
    from mpci_codegen.emit.generate import emit
    from mpci_codegen.model.robot import robot_for
    from tests.conftest import _library

    base = arms.arm_config("ur10")
    robot = robot_for(base)
    cfg = base.replace(output={"laws": ("joint_mpci_qp",)}, controller=arms.rule_gains(base, robot)["weights"])
    emit(cfg, tmp_path)
    c_law = ConstrainedLaw(_library(tmp_path / cfg.name, cache), "joint_mpci_qp")
    ref = Reference(robot, cfg)
    cref = ConstrainedReference(ref)
    rng = np.random.default_rng(0)
    worst, coupled = 0.0, 0
    for _ in range(200):
        pool, args = V.constrained_sample("joint_mpci_qp", ref, rng, kind)
        lim = draw_limits(kind, ref, pool, rng, partial(cref.joint_mpci_qp, *args))
        *_, W, plan = cref.joint_mpci_qp(*args, lim)
        got = c_law(*args, lim)
        coupled += bool(plan.active & {"torque", "torque_rate"})  # the coupled torque rows, at either bound
        worst = max(worst, float(np.abs(got.w_plan - W).max()))
    assert coupled > 100 and worst <= 1e-9
