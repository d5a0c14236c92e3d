"""MPC-I_NIK (Algorithm 2): generated C against the reference, conversion accuracy, singularities."""

import warnings

import numpy as np
import pytest
from helpers import over_tolerance

from mpci_codegen.check.reference import Reference
from mpci_codegen.check.verify import compare
from mpci_codegen.config import default_config
from mpci_codegen.emit.generate import emit
from mpci_codegen.model.robot import robot_for
from mpci_codegen.runtime.controllers import TaskNIK
from mpci_codegen.runtime.library import GeneratedLibrary


def path_preview(ref, q, step, p):
    """T_d(k+1)…T_d(k+p) = fk(q + i·step): reachable poses on a smooth joint path."""
    return np.hstack([ref.fk(q + (i + 1) * step) for i in range(p)])


def test_c_matches_reference(lib, ref):
    """200 random inputs on smooth reachable paths (verify's sampler), every output within the registry's tolerance."""
    assert over_tolerance(compare(lib, ref, ["task_nik"], samples=200, seed=2024)) == {}


def test_chain_starts_at_measured_pose_and_uses_qd_prev_for_the_integral(lib, ref):
    q = np.array([0.3, -1.2, 1.4, -0.4, 1.2, 0.2])
    z = np.zeros(6)
    qd_prev = q + 1e-3
    errors = []
    for h in (1e-3, 5e-4):
        T_preview = path_preview(ref, q, np.full(6, h), 5)
        tau, z_next, qd_next = lib.task_nik(q, q * 0, T_preview, qd_prev, z)
        assert np.allclose(z_next, (qd_prev - q) * 0.025, atol=1e-16)  # θd(k) = last step's θd(k+1)
        errors.append(np.abs(qd_next - (q + h)).max())  # θd(k+1) vs the joint vector that made T_d(k+1)
    # (69) is a first-order step from the measured pose: its error is second order in the step.
    assert errors[0] <= 1e-5 and 3.0 <= errors[0] / errors[1] <= 5.0


def _conversion_error(ref, theta, T):
    """Rotation [rad] and translation [m] norms of S(T) − S(fk(θ)), S = log(T) as in (79)-(80)."""
    import pinocchio as pin

    a, b = pin.log6(pin.SE3(T)), pin.log6(pin.SE3(ref.fk(theta)))
    return np.linalg.norm(a.angular - b.angular), np.linalg.norm(a.linear - b.linear)


def test_one_step_conversion_error_far_below_papers(ref):
    """θd(k+1) of (69) from a pose on the path: its forward kinematics against T_d(k+1).

    Poses around Scenario F's start (joints within N(0, 0.2 rad) of it), with F's fastest
    step: 0.07 m/s and 0.06 rad/s for one period of 25 ms (1.75 mm, 1.5 mrad). The paper
    reports the conversion error within 1e-5 (rotation) and 3e-5 (translation); ours is
    below that as plain norms, so as squared norms like its E_a, E_p of (79)-(80) it is
    within 1e-10 and 9e-10, four to five orders of magnitude below.
    """
    import pinocchio as pin

    rng = np.random.default_rng(9)
    worst = np.zeros(2)
    q_f = np.array([-0.044, -1.324, 1.563, -0.157, 1.528, -0.033])
    for _ in range(100):
        q = q_f + rng.normal(scale=0.2, size=6)
        w, v = rng.normal(size=3), rng.normal(size=3)
        twist = pin.Motion(v / np.linalg.norm(v) * 1.75e-3, w / np.linalg.norm(w) * 1.5e-3)
        T1 = (pin.SE3(ref.fk(q)) * pin.exp6(twist)).homogeneous
        T_preview = np.hstack([T1] * ref.p)
        theta1 = ref.nik_preview(q, T_preview)[:, 0]
        worst = np.maximum(worst, _conversion_error(ref, theta1, T1))
    assert worst[0] <= 1e-5  # [rad]; measured 8.2e-6 (the first-order step's own error)
    assert worst[1] <= 3e-5  # [m]; measured 9.2e-6


def test_wrist_singularity_gives_finite_bounded_steps(lib, ref):
    """θ5 = 0 aligns the axes of joints 4 and 6: J_b loses rank; DLS keeps ‖Δθ‖ ≤ ‖V_b‖/(2λ)."""
    lam = default_config().damping
    for theta5 in (0.0, 1e-9, 1e-6):
        q = np.array([0.1, -1.3, 1.5, -0.3, theta5, 0.2])
        assert np.linalg.svd(ref.body_jacobian(q), compute_uv=False)[-1] < 1e-5
        rng = np.random.default_rng(1)
        for _ in range(20):
            T_preview = path_preview(ref, q, rng.normal(scale=1e-3, size=6), 5)
            tau, z_next, qd_next = lib.task_nik(q, np.zeros(6), T_preview, q, np.zeros(6))
            assert np.all(np.isfinite(tau)) and np.all(np.isfinite(qd_next))
            import pinocchio as pin

            twist = pin.log6(pin.SE3(ref.fk(q)).inverse() * pin.SE3(T_preview[:, :4]))
            assert np.linalg.norm(qd_next - q) <= np.linalg.norm(twist.vector) / (2 * lam) * (1 + 1e-9)


#: Joint paths through the UR5's singularities: the wrist (θ5 = 0: the axes of joints 4 and
#: 6 align) and the shoulder (the wrist point on the plane of joint 1's axis and joint 2's
#: direction; θ2 found by minimising σ_min of J_b to 3e-16).
SINGULAR_PATHS = {
    "wrist": (np.array([0.1, -1.3, 1.5, -0.3, 0.2, 0.2]), np.array([0.1, -1.3, 1.5, -0.3, -0.2, 0.2])),
    "shoulder": (
        np.array([0.0, -0.38284817860869363 - 0.1, 2.897246558310587, -np.pi / 2, np.pi / 2, 0.0]),
        np.array([0.0, -0.38284817860869363 + 0.1, 2.897246558310587, -np.pi / 2, np.pi / 2, 0.0]),
    ),
}


@pytest.mark.parametrize("kind", sorted(SINGULAR_PATHS))
def test_nik_along_a_path_through_a_singularity(lib, ref, kind):
    """The generated task_nik tracks poses fk(q(s)) across the singularity (θ(k+1) = qd_next(k)).

    Every step is finite, within the damped least-squares bound ‖Δθ‖ ≤ ‖V_b‖/(2λ), and equal
    to the NumPy reference's step (Pinocchio's Jacobian and log, NumPy's solve) within 1e-9
    rad; the path really reaches σ_min(J_b) < 1e-3, and the chain is back on the path after it.
    """
    import pinocchio as pin

    lam = default_config().damping
    start, end = SINGULAR_PATHS[kind]
    steps, p = 400, ref.p
    path = [start + (end - start) * s for s in np.linspace(0.0, 1.0, steps + p + 1)]
    poses = [ref.fk(x) for x in path]
    q, smallest, worst = start.copy(), np.inf, 0.0
    for k in range(steps):
        T_preview = np.hstack(poses[k + 1 : k + 1 + p])
        tau, z_next, qd_next = lib.task_nik(q, np.zeros(6), T_preview, q, np.zeros(6))
        assert np.all(np.isfinite(tau)) and np.all(np.isfinite(z_next)) and np.all(np.isfinite(qd_next))
        twist = pin.log6(pin.SE3(ref.fk(q)).inverse() * pin.SE3(poses[k + 1])).vector
        worst = max(worst, np.linalg.norm(qd_next - q) * 2 * lam / np.linalg.norm(twist))
        smallest = min(smallest, np.linalg.svd(ref.body_jacobian(q), compute_uv=False)[-1])
        assert np.abs(qd_next - ref.nik_preview(q, T_preview)[:, 0]).max() <= 1e-9
        q = qd_next
    assert worst <= 1.0 + 1e-9
    assert smallest < 1e-3
    off = pin.log6(pin.SE3(ref.fk(q)).inverse() * pin.SE3(poses[steps])).vector
    assert np.linalg.norm(off) < 1e-6


@pytest.mark.parametrize("kind", sorted(SINGULAR_PATHS))
def test_steps_at_the_singular_pose_are_bounded_for_any_request(lib, ref, kind):
    """At the exact singular pose, random small twists (also along the lost direction): ‖Δθ‖ ≤ ‖V_b‖/(2λ)."""
    import pinocchio as pin

    lam = default_config().damping
    start, end = SINGULAR_PATHS[kind]
    q = (start + end) / 2
    assert np.linalg.svd(ref.body_jacobian(q), compute_uv=False)[-1] < 1e-9
    rng = np.random.default_rng(9)
    T = pin.SE3(ref.fk(q))
    for _ in range(50):
        poses = [T]
        for _ in range(ref.p):
            poses.append(poses[-1] * pin.exp6(rng.normal(scale=1e-3, size=6)))
        T_preview = np.hstack([x.homogeneous for x in poses[1:]])
        tau, _, qd_next = lib.task_nik(q, np.zeros(6), T_preview, q, np.zeros(6))
        assert np.all(np.isfinite(tau)) and np.all(np.isfinite(qd_next))
        twist = pin.log6(T.inverse() * poses[1]).vector
        assert np.linalg.norm(qd_next - q) <= np.linalg.norm(twist) / (2 * lam) * (1 + 1e-9)
        assert np.abs(qd_next - ref.nik_preview(q, T_preview)[:, 0]).max() <= 1e-9


def test_controller_keeps_qd_prev_and_z(lib, ref):
    rng = np.random.default_rng(4)
    ctrl_c, ctrl_r = TaskNIK(lib), TaskNIK(ref)
    q0 = np.array([0.0, -1.2, 1.5, -0.3, 1.57, 0.0])
    step = np.full(6, 2e-4)
    for k in range(20):
        q = q0 + k * step + rng.normal(scale=1e-5, size=6)
        T_preview = path_preview(ref, q0 + k * step, step, 5)
        a, b = ctrl_c.step(q, np.zeros(6), T_preview), ctrl_r.step(q, np.zeros(6), T_preview)
        assert np.abs(a - b).max() <= 1e-8
    assert np.abs(ctrl_c.qd_prev - ctrl_r.qd_prev).max() <= 1e-10
    assert np.abs(ctrl_c.z - ctrl_r.z).max() <= 1e-12 and np.abs(ctrl_c.z).max() > 0
    ctrl_c.reset()
    assert ctrl_c.qd_prev is None and not ctrl_c.z.any()


@pytest.mark.slow
@pytest.mark.parametrize("robot", ["panda", "mixed"])
def test_other_joint_counts(robot, tmp_path, monkeypatch):
    """n = 7 uses Jᵀ(JJᵀ + λ²I)⁻¹, n = 4 (a URDF arm) the equal (JᵀJ + λ²I)⁻¹Jᵀ."""  # n = 6: the latter
    monkeypatch.setenv("MPCI_CACHE_DIR", str(tmp_path / "cache"))
    laws = ["fk", "task_nik"]
    if robot == "panda":
        cfg = default_config().replace(robot="panda", frame=None, prefix="", laws=laws)
    else:
        from helpers import MIXED_ARM

        (tmp_path / "mixed.urdf").write_text(MIXED_ARM)
        cfg = default_config().replace(robot=None, urdf=str(tmp_path / "mixed.urdf"), frame="tip", prefix="", laws=laws)
    res = emit(cfg, tmp_path)
    lib, ref = GeneratedLibrary(res.folder), Reference(robot_for(cfg), cfg)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert over_tolerance(compare(lib, ref, laws, samples=30, seed=0)) == {}
