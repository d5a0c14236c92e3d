"""The MuJoCo plant, the scenarios and the closed loop (short runs with asserted bounds)."""

import json

import mujoco
import numpy as np
import pinocchio as pin
import pytest
from mpci_codegen.experiments.paper import PLANTS, Setup, run_f, run_j
from mpci_codegen.sim.closed_loop import run
from mpci_codegen.sim.metrics import conversion_errors, joint_metrics, task_errors
from mpci_codegen.sim.plant import MISMATCH, Mismatch, Plant
from mpci_codegen.sim.scenarios import T_END, T_INIT, quintic, scenario_j

from mpci_codegen.check.reference import Reference
from mpci_codegen.runtime.controllers import JointMPCI


@pytest.fixture(scope="module")
def setup():
    return Setup()


def test_plant_dynamics_equal_pinocchio(setup):
    plant = Plant(setup.robot)
    rng = np.random.default_rng(0)
    model, data = setup.robot.model, setup.robot.model.createData()
    for _ in range(20):
        q, v = rng.uniform(-3, 3, 6), rng.uniform(-2, 2, 6)
        plant.reset(q, v)
        M = np.zeros((6, 6))
        mujoco.mj_fullM(plant.model, plant.data, M)
        crba = pin.crba(model, data, q)
        assert np.abs(M - (np.triu(crba) + np.triu(crba, 1).T)).max() <= 1e-12
        assert np.abs(plant.data.qfrc_bias - pin.rnea(model, data, q, v, np.zeros(6))).max() <= 1e-12
        pin.framesForwardKinematics(model, data, q)
        assert np.abs(plant.pose() - data.oMf[setup.robot.frame_id].homogeneous).max() <= 1e-12


def test_mismatch_is_in_the_plant(setup):
    nominal, heavy = Plant(setup.robot), Plant(setup.robot, MISMATCH)
    assert heavy.model.body_mass.sum() == pytest.approx(nominal.model.body_mass.sum() * 1.1 + 0.5)
    assert np.allclose(heavy.model.dof_damping, 0.5)
    q = np.array([0.3, -1.2, 1.4, -0.4, 1.2, 0.2])
    heavy.reset(q)
    # Pinocchio with the same mismatch: links ×1.1 and a 0.5 kg point 5 cm along tool0's z.
    model = setup.robot.model.copy()
    for i in range(1, model.njoints):
        inertia = model.inertias[i]
        model.inertias[i] = pin.Inertia(inertia.mass * 1.1, inertia.lever, inertia.inertia * 1.1)
    frame = model.frames[setup.robot.frame_id]
    point = frame.placement.act(np.array([0.0, 0.0, 0.05]))
    model.inertias[frame.parentJoint] += pin.Inertia(0.5, point, np.zeros((3, 3)))
    want = pin.computeGeneralizedGravity(model, model.createData(), q)
    assert np.abs(heavy.data.qfrc_bias - want).max() <= 1e-9


def test_saturation_is_counted_and_delay_holds_one_period(setup):
    plant = Plant(setup.robot)
    plant.reset(np.zeros(6))
    applied = plant.apply(np.array([200.0, 0, 0, 0, 0, -30.0]), 0.025)
    assert plant.saturated == 1 and applied[0] == 150.0 and applied[5] == -28.0
    late = Plant(setup.robot, Mismatch(delay=True))
    late.reset(np.zeros(6))
    assert np.array_equal(late.apply(np.ones(6), 0.025), np.ones(6))
    assert np.array_equal(late.apply(2 * np.ones(6), 0.025), np.ones(6))
    assert np.array_equal(late.apply(3 * np.ones(6), 0.025), 2 * np.ones(6))
    with pytest.raises(ValueError, match="not a multiple of the physics step"):
        plant.apply(np.zeros(6), 0.0255)


def test_noise_is_seeded(setup):
    a, b = Plant(setup.robot, Mismatch(noise_q=1e-3, seed=4)), Plant(setup.robot, Mismatch(noise_q=1e-3, seed=4))
    a.reset(np.zeros(6)), b.reset(np.zeros(6))
    qa, qb = a.measure()[0], b.measure()[0]
    assert np.array_equal(qa, qb) and 0 < np.abs(qa).max() < 5e-3


def test_scenarios():
    j = scenario_j()
    assert (
        np.allclose(j.at(0), j.theta_init) and np.allclose(j.at(8), j.theta_end) and np.allclose(j.at(12), j.theta_end)
    )
    assert quintic(0.5) == 0.5
    assert np.allclose(np.linalg.det(T_INIT[:3, :3]), 1) and np.allclose(T_END[:3, :3] @ T_END[:3, :3].T, np.eye(3))


def test_scenario_f(setup):
    f = setup.scenario_f
    assert np.abs(setup.ref.fk(f.start) - T_INIT).max() <= 1e-12
    assert np.abs(f.start - [-0.044, -1.324, 1.563, -0.157, 1.528, -0.033]).max() < 1e-3
    assert np.abs(f.at(20.0) - T_END).max() <= 1e-12
    corners = [f.position(t) - T_INIT[:3, 3] for t in f._times]
    assert np.allclose(corners, [(0, 0, 0), (0.2, 0, 0), (0.2, 0.15, 0), (0.2, 0, 0), (0.1, 0, 0), (0.1, 0.1, 0)])


#: Largest |q_C − q_reference| over a closed-loop run [rad]: the C and the reference compute the
#: same law with different arithmetic (CasADi's expression against Pinocchio and NumPy), so only
#: rounding separates them; measured 4e-16 to 9e-16 on the runs below.
AGREEMENT = 1e-14


def test_j_nominal_c_equals_reference_and_tracks(setup):
    c, r = run_j(setup, "nominal", duration=4.0), run_j(setup, "nominal", backend="reference", duration=4.0)
    for name in ("MPC", "MPC-I"):
        assert np.abs(c[name].q - r[name].q).max() <= AGREEMENT  # measured 6.7e-16, 4.4e-16
        assert max(joint_metrics(c[name], setup.scenario_j)["max_error_deg"]) <= 0.05  # measured 0.029, 0.017


def test_j_closed_loop_fails_without_the_half_step(setup):
    """A C that skipped the half-step (63)-(64) would fail the closed-loop agreement.

    The C closed loop equals the reference's with the configured half-step within
    :data:`AGREEMENT` (measured 4.4e-16 rad over 2 s, MPC-I); the reference without the
    half-step is 1.6e-4 rad from it (measured), ten orders of magnitude beyond the bound: the
    agreement sees M and h evaluated at (θ, θ̇) instead of the half-step state.
    """
    cfg = setup.cfg
    assert cfg.controller.half_step  # the configuration under test evaluates at the half-step state
    skipped = Reference(setup.robot, cfg.replace(controller={"half_step": False}))
    traces = {
        name: run(
            JointMPCI(laws), setup.plant("nominal"), setup.scenario_j, cfg.controller.dt, cfg.controller.p, duration=2.0
        )
        for name, laws in (("c", setup.lib), ("reference", setup.ref), ("skipped", skipped))
    }
    assert np.abs(traces["c"].q - traces["reference"].q).max() <= AGREEMENT
    assert np.abs(traces["skipped"].q - traces["reference"].q).max() >= 1e6 * AGREEMENT


def test_j_mismatch_integral_removes_the_steady_error(setup):
    """The whole scenario J (12 s): MPC-I's final error ≤ 0.02° and ≥ 20× below MPC's."""
    runs = run_j(setup, "mismatch")
    mpc = np.abs(joint_metrics(runs["MPC"], setup.scenario_j)["final_error_deg"])
    mpci = np.abs(joint_metrics(runs["MPC-I"], setup.scenario_j)["final_error_deg"])
    assert mpci.max() <= 0.02  # measured 0.012
    assert mpci.max() * 20 <= mpc.max()  # measured 206×


#: Largest conversion error of each task law over the 3 s below, squared as (79)-(80) [rad², m²]:
#: NIK's first-order step (69) measured 1.8e-13 and 1.9e-11 (the whole F: 1.4e-10 and 2.8e-11);
#: the closed-form IK is exact to rounding, measured 1.3e-30 and 3.6e-31. The paper: 1e-5, 3e-5.
CONVERSION = {"MPC-I_NIK": (2e-12, 2e-10), "MPC-I_IK": (2e-29, 4e-30)}


def test_f_nominal_short(setup):
    c, r = run_f(setup, "nominal", duration=3.0), run_f(setup, "nominal", backend="reference", duration=3.0)
    for name in ("MPC-I_NIK", "MPC-I_IK"):
        assert np.abs(c[name].q - r[name].q).max() <= AGREEMENT  # measured 8.9e-16, 6.7e-16
        e_a, e_p = task_errors(c[name])
        assert e_a.max() <= 2e-8 and e_p.max() <= 2e-7  # [rad², m²]; measured 2.1e-9, 2.2e-8 (both laws)
        c_a, c_p = conversion_errors(c[name], setup.ref.fk)
        assert c_a.max() <= CONVERSION[name][0] and c_p.max() <= CONVERSION[name][1]
        assert c[name].unreachable == 0 and c[name].saturated == 0


def test_closed_loop_records_everything(setup):
    ctrl = JointMPCI(setup.lib)
    tr = run(ctrl, Plant(setup.robot, PLANTS["nominal"]), setup.scenario_j, 0.025, 5, duration=0.5)
    assert tr.law == "joint_mpci" and len(tr.t) == 21 and tr.q.shape == (21, 6) and tr.tau.shape == (20, 6)
    assert tr.compute.shape == (20,) and np.all(tr.compute > 0)
    assert np.array_equal(ctrl.z, tr.z[-1]) and np.allclose(tr.qd[3], setup.scenario_j.at(0.075), atol=1e-15)


@pytest.mark.slow
def test_experiments_write_metrics_figures_and_summary(tmp_path):
    from mpci_codegen.experiments.paper import run_experiments, summary_markdown

    metrics = run_experiments(tmp_path, duration_j=0.5, duration_f=0.5, animation=False, log=lambda *_: None)
    names = sorted(p.name for p in tmp_path.iterdir())
    for fig in (
        "fig2_joint_angles",
        "fig3_torques",
        "fig4_joint_errors",
        "fig5_objective",
        "fig7_exp_coords",
        "fig8_task_errors",
        "fig9_conversion_error",
        "fig10_conversion_time",
    ):
        assert f"{fig}_nominal.png" in names and f"{fig}_mismatch.png" in names
    assert "metrics.json" in names and "summary.md" in names
    assert set(metrics["agreement_rad"]) == {"J/MPC", "J/MPC-I", "F/MPC-I_NIK", "F/MPC-I_IK"}
    assert max(metrics["agreement_rad"].values()) <= AGREEMENT  # measured 4.4e-16 to 8.9e-16
    # the report is the one its JSON renders: the numbers of this run, not a stale file
    written = json.loads((tmp_path / "metrics.json").read_text())
    assert (tmp_path / "summary.md").read_text() == summary_markdown(written)


@pytest.mark.slow
def test_animation_renders_offscreen(setup, tmp_path):
    from mpci_codegen.sim.animation import animate_f
    from PIL import Image

    trace = run_f(setup, "nominal", duration=0.2)["MPC-I_NIK"]
    path = animate_f(setup, trace, tmp_path / "f.gif", width=64, height=48, frames=3)
    with Image.open(path) as im:
        assert im.size == (64, 48) and im.n_frames == 3
        im.seek(1)
        assert len(np.unique(np.asarray(im.convert("RGB")).reshape(-1, 3), axis=0)) > 4  # a picture, not blank
