"""MPC-I_IK (eq (65)): generated C against the reference, unreachable poses, singularities."""

import numpy as np
import pytest
from helpers import over_tolerance

from mpci_codegen.check.verify import compare, sample
from mpci_codegen.errors import UnreachablePoseError, UnreachablePoseWarning
from mpci_codegen.runtime.controllers import TaskIK


def test_c_matches_reference(lib, ref):
    """200 random reachable inputs (verify's sampler), every output within the registry's tolerance."""
    assert over_tolerance(compare(lib, ref, ["task_ik"], samples=200, seed=77)) == {}


def test_sampled_poses_are_reachable(ref):
    """The comparison above exercises the IK: the sampler's poses all have a solution."""
    rng = np.random.default_rng(77)
    for _ in range(50):
        args = sample("task_ik", ref, rng)
        assert ref.ik_preview(*args[2:5])[2] == 0.0


def test_chain_follows_the_generating_branch(lib, ref):
    """θd(k) = ik(T_now) nearest qd_prev, and fk(θd(k)) = T_now."""
    q = np.array([0.4, -1.1, 1.3, -0.5, 1.1, -0.3])
    step = np.full(6, 1e-3)
    T_preview = np.hstack([ref.fk(q + (i + 1) * step) for i in range(5)])
    tau, z_next, qd_next, unreachable = lib.task_ik(q, np.zeros(6), ref.fk(q), T_preview, q + 0.01, np.zeros(6))
    assert np.abs(qd_next - q).max() <= 1e-12 and unreachable[0] == 0
    _, preview, _ = ref.ik_preview(ref.fk(q), T_preview, q)
    assert np.abs(preview - (q[:, None] + step[:, None] * np.arange(1, 6))).max() <= 1e-12
    assert np.allclose(z_next, 0.0)  # θd(k) = q: no error to integrate


def test_angles_unwrapped_to_the_previous(lib, ref):
    """A θd near +π stays near +π when the previous θd is +π − ε, not −π + ε."""
    q = np.array([3.1, -1.1, 1.3, -0.5, 1.1, 3.13])
    T = ref.fk(q)
    _, _, qd, _ = lib.task_ik(q, np.zeros(6), T, np.hstack([ref.fk(q + 0.02 * k) for k in range(1, 6)]), q, np.zeros(6))
    assert np.abs(qd - q).max() <= 1e-12
    _, preview, _ = ref.ik_preview(T, np.hstack([ref.fk(q + 0.02 * k) for k in range(1, 6)]), q)
    assert preview[0, -1] > np.pi  # unwrapped past +π instead of jumping to −π


def test_unreachable_pose_keeps_previous_and_is_counted(lib, ref):
    q = np.array([0.4, -1.1, 1.3, -0.5, 1.1, -0.3])
    far = ref.fk(q)
    far[:3, 3] += [3.0, 0.0, 0.0]  # 3 m away: out of reach
    poses = [ref.fk(q), far, ref.fk(q + 1e-3), far, far]
    T_preview = np.hstack(poses)
    tau, z_next, qd_next, unreachable = lib.task_ik(q, np.zeros(6), far, T_preview, q, np.zeros(6))
    assert unreachable[0] == 4.0 and np.all(np.isfinite(tau))
    assert np.array_equal(qd_next, q)  # T_now out of reach: θd(k) = qd_prev
    _, preview, missed = ref.ik_preview(far, T_preview, q)
    assert missed == 4.0
    assert np.abs(preview[:, 1] - preview[:, 0]).max() == 0.0  # unreachable T_d(k+2) kept θd(k+1)
    assert np.abs(preview[:, 2] - (q + 1e-3)).max() <= 1e-12


def test_controller_warns_or_raises(lib, ref):
    q = np.array([0.4, -1.1, 1.3, -0.5, 1.1, -0.3])
    far = ref.fk(q)
    far[2, 3] += 5.0
    T_preview = np.hstack([ref.fk(q)] * 4 + [far])
    with pytest.warns(UnreachablePoseWarning, match=r"^1 of the 6 desired poses are out of reach"):
        TaskIK(lib).step(q, np.zeros(6), ref.fk(q), T_preview)
    with pytest.raises(UnreachablePoseError, match="1 of the 6 desired poses are out of reach"):
        TaskIK(ref, on_unreachable="raise").step(q, np.zeros(6), ref.fk(q), T_preview)
    quiet = TaskIK(lib, on_unreachable="ignore")
    quiet.step(q, np.zeros(6), ref.fk(q), T_preview)
    assert quiet.unreachable == 1
    with pytest.raises(ValueError, match="on_unreachable must be 'warn', 'raise' or 'ignore', got 'loud'"):
        TaskIK(lib, on_unreachable="loud")


def test_wrist_singularity_gives_finite_torques(lib, ref):
    for theta5 in (0.0, 1e-9, -1e-7):
        q = np.array([0.1, -1.3, 1.5, -0.3, theta5, 0.2])
        rng = np.random.default_rng(3)
        for _ in range(10):
            step = rng.normal(scale=1e-3, size=6)
            T_preview = np.hstack([ref.fk(q + (i + 1) * step) for i in range(5)])
            tau, z_next, qd_next, unreachable = lib.task_ik(q, np.zeros(6), ref.fk(q), T_preview, q, np.zeros(6))
            assert np.all(np.isfinite(tau)) and np.all(np.isfinite(qd_next)) and np.all(np.isfinite(z_next))
            assert np.abs(ref.fk(qd_next) - ref.fk(q)).max() <= 1e-9


def test_controllers_agree_over_steps(lib, ref):
    c, r = TaskIK(lib), TaskIK(ref)
    q0 = np.array([-0.044, -1.324, 1.563, -0.157, 1.528, -0.033])
    step = np.full(6, 3e-4)
    for k in range(20):
        q = q0 + k * step
        T_now = ref.fk(q0 + k * step)
        T_preview = np.hstack([ref.fk(q0 + (k + i + 1) * step) for i in range(5)])
        assert np.abs(c.step(q, np.zeros(6), T_now, T_preview) - r.step(q, np.zeros(6), T_now, T_preview)).max() <= 1e-8
    assert np.abs(c.qd_prev - (q0 + 19 * step)).max() <= 1e-12
