"""The closed-loop experiments of constrained MPC-I (experiments/constrained_runs.py), on a short window."""

import numpy as np
import pytest
from mpci_codegen.experiments import constrained_runs as ce
from mpci_codegen.sim.scenarios import scenario_j

from mpci_codegen.check.plan_reference import ConstrainedMPCI
from mpci_codegen.limit_kinds import COLUMNS as LIMIT_COLUMNS
from mpci_codegen.runtime.controllers import TaskNIK


@pytest.fixture(scope="module")
def ctx(lib):
    return ce.Context.build(lib=lib)


@pytest.fixture(scope="module")
def step_runs(ctx):
    """2 s of the step scenario (the jump at 0.5 s) on the nominal plant, both controllers."""
    data, traces = ce.experiments(ctx, duration=2.0, names=("step",), plants=("nominal",), log=lambda _: None)
    return data, traces


def test_the_step_gives_every_metric_for_both_controllers(step_runs):
    data, _ = step_runs
    runs = data["runs"]["step"]["nominal"]
    assert set(runs) == set(ce.CONTROLLERS)
    for f in runs.values():
        assert set(f["overshoot_pct"]) == {
            "velocity",
            "acceleration_measured",
            "acceleration_plan",
            "torque",
            "position_of_range",
        }
        assert set(f["steps_over_1pct"]) == set(ce.KINDS)
        assert f["steps"] == 80 and len(f["final_error_deg"]) == 6
    constrained = runs["constrained"]
    assert sum(constrained["iterations_histogram"].values()) == 80
    assert constrained["active_steps_by_kind"]["velocity"] > 0  # measured 12 of 80
    assert constrained["relaxed_steps"] == 0
    assert "active_steps" not in runs["clamp"]  # the clamp reports no active set
    table = ce.table(data)
    assert table.count("\n| step | nominal |") == 2


def test_the_constrained_law_keeps_the_speed_limit_where_the_clamp_does_not(step_runs):
    data, _ = step_runs
    runs = data["runs"]["step"]["nominal"]
    assert runs["constrained"]["overshoot_pct"]["velocity"] <= 1.0  # measured 0.28 %
    assert runs["constrained"]["overshoot_pct"]["acceleration_measured"] <= 1.0  # measured 0.88 %
    assert runs["constrained"]["steps_over_1pct"]["velocity"] == 0
    assert runs["clamp"]["overshoot_pct"]["velocity"] >= 50.0  # measured 132 %
    assert runs["clamp"]["steps_over_1pct"]["velocity"] > 0  # measured 9


def test_the_figures_are_written(step_runs, tmp_path):
    _, traces = step_runs
    (path,) = ce.figures(traces, tmp_path)
    assert path.name == "constrained_step.png" and path.stat().st_size > 10_000


def test_the_task_law_with_no_limit_is_mpci_nik(ctx):
    """The NumPy task controller: the NIK preview, then the plan; with no limit and no identification it is MPC-I_NIK."""
    n, p = ctx.ref.n, ctx.ref.p
    limits = np.column_stack([np.full(n, -np.inf), *(np.full(n, np.inf) for _ in range(len(LIMIT_COLUMNS) - 1))])
    ctrl = ConstrainedMPCI(ctx.cref, limits, law="task_nik_qp", identify=False)  # the estimate's torque aside
    nik = TaskNIK(ctx.ref)
    ctrl.reset()
    nik.reset()
    rng = np.random.default_rng(5)
    q = scenario_j().theta_init + rng.uniform(-0.2, 0.2, n)
    for _ in range(5):
        dq = rng.uniform(-0.3, 0.3, n)
        T = ctx.ref.fk(q + rng.uniform(-0.05, 0.05, n))
        preview = np.hstack([T] * p)
        assert np.abs(ctrl.step(q, dq, preview) - nik.step(q, dq, preview)).max() <= 1e-10
        assert np.abs(ctrl.z - nik.z).max() <= 1e-15
        assert ctrl.report.active == frozenset() and not ctrl.report.relaxed
        q = q + 0.025 * dq


def test_the_joint_stop_limits_wrist_1_only(ctx):
    lim, base = ce.limits_for(ctx, "joint stop"), ce.limits_for(ctx, "fast J")
    assert lim.v_max.tolist() == [1.0] * 6 and lim.a_max.tolist() == [8.0] * 6
    assert lim.q_max[3] == pytest.approx(scenario_j().theta_init[3] + 0.3)
    assert np.array_equal(np.delete(lim.as_array(), 3, axis=0), np.delete(base.as_array(), 3, axis=0))
    assert ce.limits_for(ctx, "fast F").v_max.tolist() == [0.8] * 6
