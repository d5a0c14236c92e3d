"""The constrained plan's reference (NumPy + DAQP) keeps the contract of the constrained laws.

With no limit active it is ``joint_mpc``'s acceleration and, with MPC-I's compensation, the
``joint_mpci`` law; with limits it satisfies the KKT conditions of the hard problem; the
penalised problem is solved only when the hard one is infeasible, and keeps the torque rows.
"""

from functools import partial

import numpy as np
import pytest

from mpci_codegen.check.plan_reference import ConstrainedReference, check_limits
from mpci_codegen.config import default_config
from mpci_codegen.errors import InputError
from mpci_codegen.limit_kinds import COLUMNS as LIMIT_COLUMNS
from mpci_codegen.limit_kinds import LIMIT_KINDS

N, P = 6, 5


@pytest.fixture(scope="module")
def cref(ref):
    return ConstrainedReference(ref)


def _state(rng):
    q = rng.uniform(-1.5, 1.5, N)
    dq = rng.uniform(-0.5, 0.5, N)
    preview = q[:, None] + rng.uniform(-0.15, 0.15, (N, P))
    qd_now = q + rng.uniform(-0.02, 0.02, N)
    z = rng.uniform(-0.01, 0.01, N)
    return q, dq, qd_now, preview, z


def _none():
    lim = np.full((N, len(LIMIT_COLUMNS)), np.inf)
    lim[:, 0] = -np.inf
    return lim


def test_with_no_limit_the_plan_is_joint_mpc_and_the_law_joint_mpci(ref, cref):
    rng = np.random.default_rng(0)
    for _ in range(20):
        q, dq, qd_now, preview, z = _state(rng)
        z_next = z + (qd_now - q) * ref.cfg.controller.dt
        plan = cref.plan(q, dq, preview, z_next, _none())
        assert not plan.relaxed and plan.active == frozenset()
        assert np.abs(ref.torque(q, dq, plan.W[:, 0]) - ref.joint_mpc(q, dq, preview)).max() <= 1e-12
        tau, want_z = ref.joint_mpci(q, dq, qd_now, preview, z)
        assert np.abs(ref.torque(q, dq, plan.w) - tau).max() <= 1e-12 and np.array_equal(z_next, want_z)


@pytest.mark.parametrize(("p", "m"), [(5, 5), (10, 3), (7, 1), (3, 3)])
def test_the_stepped_velocity_rows_are_the_generators(p, m):
    """The reference steps the prediction; the generator's ``V`` (control/plan.py) is its own: they agree."""
    from mpci_codegen.check.reference import stepped_velocity
    from mpci_codegen.control.plan import plan_matrices

    cfg = default_config().replace(
        controller={"p": p, "m": m, "gamma_theta": (1.0,) * p, "gamma_w": (0.01,) * m, "k_i": (1.0,) * p}
    )
    np.testing.assert_array_equal(stepped_velocity(p, m, cfg.controller.dt), plan_matrices(cfg).V)


def _limits(kind, q):
    lim = _none()
    if kind in ("position", "all"):
        lim[:, 0], lim[:, 1] = q - 0.05, q + 0.02
    if kind in ("velocity", "all"):
        lim[:, 2] = 0.6
    if kind in ("acceleration", "all"):
        lim[:, 3] = 3.0
    if kind in ("torque", "all"):
        lim[:, 4] = [40.0, 40.0, 20.0, 5.0, 5.0, 5.0]
    return lim


@pytest.mark.parametrize("kind", ["position", "velocity", "acceleration", "torque", "all"])
def test_limited_plans_satisfy_the_kkt_conditions(ref, cref, kind):
    rng = np.random.default_rng(1)
    hits = 0
    for _ in range(20):
        q, dq, qd_now, preview, z = _state(rng)
        dq *= 0.2  # a state the limits can hold
        z_next = z + (qd_now - q) * ref.cfg.controller.dt
        lim = _limits(kind, q)
        plan = cref.plan(q, dq, preview, z_next, lim)
        qp = cref.problem(q, dq, preview, z_next, lim)
        H, f, C, lo, hi = qp.H, qp.f, qp.C, qp.lower, qp.upper
        x, lam = plan.W.reshape(-1), plan.dual
        assert not plan.relaxed
        scale = 1.0 + np.abs(lo[np.isfinite(lo)]).max(initial=0) + np.abs(hi[np.isfinite(hi)]).max(initial=0)
        cx = C @ x
        assert np.all(cx >= lo - 1e-9 * scale) and np.all(cx <= hi + 1e-9 * scale)  # primal
        grad = H @ x + f + C.T @ lam
        assert np.abs(grad).max() <= 1e-9 * (1.0 + np.abs(f).max())  # stationarity
        at_lo, at_hi = np.isclose(cx, lo, atol=1e-9 * scale), np.isclose(cx, hi, atol=1e-9 * scale)
        assert np.all((lam <= 1e-9) | at_hi) and np.all((lam >= -1e-9) | at_lo)  # complementarity, signs
        hits += bool(plan.active)
    assert hits >= 5, f"limits of kind {kind} were active in only {hits} of 20 plans"


def test_penalised_only_when_the_hard_problem_is_infeasible(ref, cref):
    rng = np.random.default_rng(2)
    q, dq, qd_now, preview, z = _state(rng)
    dq[:] = 1.0  # 1 rad/s, and at most 0.05 rad/s less after one step of 2 rad/s²
    lim = _none()
    lim[:, 2], lim[:, 3], lim[:, 4] = 0.3, 2.0, 100.0
    plan = cref.plan(q, dq, preview, z, lim)
    assert plan.relaxed and {"velocity", "acceleration"} <= plan.active
    qp = cref.problem(q, dq, preview, z, lim)
    lo, hi, torque = qp.lower, qp.upper, qp.kinds == "torque"
    cx = qp.C @ plan.W.reshape(-1)
    assert np.all(cx[torque] >= lo[torque] - 1e-9 * 100) and np.all(cx[torque] <= hi[torque] + 1e-9 * 100)
    assert np.abs(plan.W).max() <= 2.0 + 1e-6  # the penalty keeps the relaxed rows as close as it can
    lim[:, 2] = 1.2
    assert not cref.plan(q, dq, preview, z, lim).relaxed


def _speeding(cref):
    """Every joint at 1 rad/s against v_max = 0.3 with a_max = 2 and τ_max = 100: ``(plan, QP)``, relaxed."""
    q, dq, qd_now, preview, z = _state(np.random.default_rng(2))
    dq[:] = 1.0
    lim = _none()
    lim[:, 2], lim[:, 3], lim[:, 4] = 0.3, 2.0, 100.0
    return cref.plan(q, dq, preview, z, lim), cref.problem(q, dq, preview, z, lim)


def test_a_relaxed_plans_violation_is_the_least_its_limits_allow(ref, cref):
    """1 rad/s against v_max = 0.3 with a_max = 2: one step can slow a joint by 0.05 rad/s only.

    The least violation is the first prediction's speed, 1 − 0.05 − 0.3 = 0.65 rad/s, with the
    acceleration limits kept (a unit of speed at the first step costs 1/Δt = 40 units of
    acceleration); no position limit, and the torque rows hold.
    """
    plan, qp = _speeding(cref)
    position, velocity, acceleration, jerk, torque = qp.violation(plan.W.reshape(-1), N).T
    np.testing.assert_allclose(velocity, 1.0 - ref.cfg.controller.dt * 2.0 - 0.3, rtol=0, atol=1e-5)
    assert acceleration.max() <= 1e-5 and torque.max() == 0.0 and position.max() == 0.0 and jerk.max() == 0.0
    assert qp.cost(plan.W.reshape(-1)) == pytest.approx(
        0.5 * plan.W.reshape(-1) @ qp.H @ plan.W.reshape(-1) + qp.f @ plan.W.reshape(-1)
    )


#: A generated folder's stand-in for verify where the reference plays the C: no metadata (the default budget).
_NO_FOLDER = type("Folder", (), {"metadata": {}})()


def test_verify_tells_a_wrong_relaxed_plan(ref, monkeypatch):
    """A relaxed plan 1e-3 rad/s² off in its first step fails verify's relaxed measures; the right one passes."""
    import mpci_codegen.runtime.constrained as runtime
    from mpci_codegen.check.verify import RELAXED_TOLERANCE, compare_constrained, tolerances

    class Stand:  # the reference in the place of the C, its relaxed plans moved by `offset`
        offset = 0.0

        def __init__(self, lib, law):
            self.cref = ConstrainedReference(ref)

        def __call__(self, *args):
            tau, z_next, rule_next, ident_next, W, plan = self.cref.joint_mpci_qp(*args)
            W = W.copy()
            if plan.relaxed:
                W[:, 0] += self.offset
            out = {"tau": tau, "z_next": z_next, "rule_next": rule_next, "ident_next": ident_next}
            out.update(w_plan=W, qd_next=None)
            return type("R", (), {**out, "iterations": 0, "status": 0})()

    monkeypatch.setattr(runtime, "ConstrainedLaw", Stand)
    bounds = tolerances("double")["joint_mpci_qp"]
    worst, relaxed = compare_constrained(_NO_FOLDER, ref, ["joint_mpci_qp"], samples=4)
    assert relaxed["joint_mpci_qp"] > 0
    assert worst["joint_mpci_qp"]["relaxed objective"] == 0.0 and worst["joint_mpci_qp"]["relaxed violation"] == 0.0
    assert worst["joint_mpci_qp"]["relaxed torque"] <= bounds["relaxed torque"]
    Stand.offset = 1e-3
    worst, _ = compare_constrained(_NO_FOLDER, ref, ["joint_mpci_qp"], samples=4)
    assert max(worst["joint_mpci_qp"][m] / bounds[m] for m in RELAXED_TOLERANCE) > 1000
    assert worst["joint_mpci_qp"]["relaxed plan"] == pytest.approx(1e-3)


def test_penalised_is_the_objective_of_the_relaxed_problem(cref):
    """``QP.penalised`` is what the relaxed plan minimises: every plan nearby scores higher.

    The relaxed instance of the test above (1 rad/s against v_max = 0.3); the nearby plans keep
    its torque rows (no torque limit binds), so only the objective tells them apart.
    """
    plan, qp = _speeding(cref)
    assert plan.relaxed
    x = plan.W.reshape(-1)
    best, rng = qp.penalised(x, N), np.random.default_rng(2)
    assert best > qp.cost(x)  # the violation is paid for
    for _ in range(20):
        assert qp.penalised(x + 1e-4 * rng.standard_normal(x.size), N) > best


@pytest.mark.parametrize(
    ("change", "message"),
    [
        (lambda a: a.__setitem__((2, 0), 1.0), "limits: joint 3 has q_min 1 > q_max 0.5 [rad]"),
        (lambda a: a.__setitem__((0, 2), -1.0), "limits: v_max of joint 1 is -1: it must be > 0 (inf for none)"),
        (lambda a: a.__setitem__((4, 4), 0.0), "limits: tau_max of joint 5 is 0: it must be > 0 (inf for none)"),
        (
            lambda a: a.__setitem__((1, 3), np.nan),
            "limits: a_max of joint 2 is NaN: give a number, or inf for no limit",
        ),
    ],
)
def test_bad_limits_are_refused_with_the_projects_message(change, message):
    lim = np.tile([-1.0, 0.5, 1.0, 5.0, 10.0, np.inf, np.inf], (N, 1))
    change(lim)
    with pytest.raises(InputError) as err:
        check_limits(lim, N)
    assert str(err.value) == message


def test_limits_of_the_wrong_shape():
    with pytest.raises(
        InputError,
        match=r"limits must have shape \(6, 7\) \(columns q_min, q_max, v_max, a_max, tau_max, j_max, tau_rate_max\)",
    ):
        check_limits(np.zeros((5, 6)), N)


@pytest.mark.parametrize("law", ["joint_mpci_qp", "task_nik_qp"])
def test_verifys_feasible_draws_hold_every_kind_of_limit_at_once(ref, cref, law):
    """``all feasible``: the state within the limits, never relaxed, always limited, each kind active in some draw."""
    from mpci_codegen.check import verify as V
    from mpci_codegen.check.limit_draws import draw_limits

    rng = np.random.default_rng(0)
    seen = set()
    for _ in range(30):
        pool, args = V.constrained_sample(law, ref, rng, V.FEASIBLE)
        lim = draw_limits(V.FEASIBLE, ref, pool, rng, partial(getattr(cref, law), *args))
        assert np.all(np.isfinite(lim))
        q, dq = pool["q"], pool["dq"]
        assert np.all((lim[:, 0] < q) & (q < lim[:, 1]) & (np.abs(dq) < lim[:, 2]))  # the state within them
        plan = getattr(cref, law)(*args, lim)[-1]
        assert not plan.relaxed and plan.active
        seen |= set(plan.active)
    assert seen == {k.name for k in LIMIT_KINDS}
