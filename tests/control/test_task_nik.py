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
    lam = default_config().task.damping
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

    lam = default_config().task.damping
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

    lam = default_config().task.damping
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
        cfg = default_config().replace(robot={"name": "panda", "frame": None}, output={"prefix": "", "laws": laws})
    else:
        from helpers import MIXED_ARM

        (tmp_path / "mixed.urdf").write_text(MIXED_ARM)
        cfg = default_config().replace(
            robot={"name": None, "urdf": str(tmp_path / "mixed.urdf"), "frame": "tip"},
            output={"prefix": "", "laws": laws},
        )
    res = emit(cfg, tmp_path)
    lib, ref = GeneratedLibrary(res.folder), Reference(robot_for(cfg), cfg)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert over_tolerance(compare(lib, ref, laws, samples=30, seed=0)) == {}


# -- redundant (n > 6) and short (n < 6) arms: docs/arms.md ------------------------------------------

ARMS = {
    "xarm7": dict(urdf="xarm_description/urdf/xarm7.urdf", frame="link_eef", locked_joints=()),
    "so101": dict(urdf="so_arm_description/urdf/so101.urdf", frame="gripper_frame_link", locked_joints=("gripper",)),
}


def _arm(name, **changes):
    from mpci_codegen.model.robot import robots_dir

    spec = ARMS[name]
    cfg = default_config().replace(
        robot={
            "name": None,
            "urdf": str(robots_dir() / spec["urdf"]),
            "frame": spec["frame"],
            "locked_joints": spec["locked_joints"],
        },
        output={"prefix": f"mpci_{name}", "laws": ["fk", "nik_preview", "task_nik"]},
        **changes,
    )
    return cfg, robot_for(cfg)


@pytest.fixture(scope="module", params=sorted(ARMS))
def arm(request):
    """``(name, cfg, robot, reference, CasADi functions)`` of xarm7 (n = 7) and so101 (n = 5)."""
    from mpci_codegen.control.functions import build_functions

    cfg, robot = _arm(request.param)
    return request.param, cfg, robot, Reference(robot, cfg), build_functions(robot, cfg)


def _task_inputs(ref, seed, count):
    from mpci_codegen.check.verify import sample

    rng = np.random.default_rng(seed)
    return [sample("task_nik", ref, rng) for _ in range(count)]


def test_symbolic_chain_matches_the_reference_on_redundant_and_short_arms(arm):
    """The SX chain (what the C is generated from) against the NumPy reference, verify's task inputs."""
    name, cfg, robot, ref, fns = arm
    assert robot.n == {"xarm7": 7, "so101": 5}[name]
    assert ref.task_rows == (6 if name == "xarm7" else 3) and ref.posture is not None
    worst = np.zeros(3)
    for q, dq, T_preview, qd_prev, z in _task_inputs(ref, 7, 60):
        got = np.array(fns["nik_preview"](q, T_preview))
        want = ref.nik_preview(q, T_preview)
        worst[0] = max(worst[0], np.abs(got - want).max())
        tau, z_next, qd_next = (np.array(x).ravel() for x in fns["task_nik"](q, dq, T_preview, qd_prev, z))
        tau_r, z_r, qd_r = ref.task_nik(q, dq, T_preview, qd_prev, z)
        worst[1] = max(worst[1], np.abs(tau - tau_r).max())
        worst[2] = max(worst[2], np.abs(qd_next - qd_r).max())
    assert worst[0] <= 1e-10 and worst[2] <= 1e-10  # [rad]; measured below 2e-13
    assert worst[1] <= 1e-8  # [N·m]


def test_null_space_step_leaves_the_task_step(arm):
    """``s0 + J†(V − J s0)`` differs from ``J†V`` only in the task's null space, and not at all for s0 = 0.

    At ``θ = q_rest`` the posture's ``s0`` is 0: the first step is the task step bit for bit (C and
    reference). Away from it, the two first steps differ (by ~k_ns Δt |q_rest − θ|) while the task
    Jacobian maps their difference to ~0 (the damping's λ²/σ² residue).
    """
    name, cfg, robot, ref, fns = arm
    from mpci_codegen.control.functions import build_functions
    from mpci_codegen.control.posture import rest_posture

    off = build_functions(robot, cfg.replace(task={"nullspace_gain": 0.0}))
    ref_off = Reference(robot, cfg.replace(task={"nullspace_gain": 0.0}))
    assert ref_off.posture is None
    rest = rest_posture(cfg, robot)
    rng = np.random.default_rng(3)
    step = rng.normal(scale=2e-3, size=robot.n)
    T_preview = path_preview(ref, rest, step, cfg.controller.p)
    with_s0 = np.array(fns["nik_preview"](rest, T_preview))[:, 0]
    without = np.array(off["nik_preview"](rest, T_preview))[:, 0]
    assert np.array_equal(with_s0, without)
    assert np.array_equal(ref.nik_preview(rest, T_preview)[:, 0], ref_off.nik_preview(rest, T_preview)[:, 0])
    jac = ref.body_jacobian if ref.task_rows == 6 else ref.position_jacobian
    for q, _, T_preview, _, _ in _task_inputs(ref, 11, 20):
        a = ref.nik_preview(q, T_preview)[:, 0] - q
        b = ref_off.nik_preview(q, T_preview)[:, 0] - q
        s0 = ref.posture[0] * (ref.posture[1] - q)
        assert np.linalg.norm(a - b) >= 1e-3 * np.linalg.norm(s0)  # the posture moves the step
        assert np.linalg.norm(jac(q) @ (a - b)) <= 1e-6 * np.linalg.norm(s0)  # … in the null space only
        c = np.array(fns["nik_preview"](q, T_preview))[:, 0] - q
        assert np.abs(c - a).max() <= 1e-12


def test_position_only_chain_ignores_the_rotation_and_follows_the_position():
    """so101 (5 joints): the desired rotations do not enter the chain; fk(θd(k+1)) is at p_d(k+1)."""
    import pinocchio as pin

    from mpci_codegen.control.functions import build_functions

    cfg, robot = _arm("so101")
    ref, fns = Reference(robot, cfg), build_functions(robot, cfg)
    plain = Reference(robot, cfg.replace(task={"nullspace_gain": 0.0}))  # the task step alone, for its order
    rng = np.random.default_rng(5)
    worst = 0.0
    for q, _, T_preview, _, _ in _task_inputs(ref, 5, 20):
        spun = T_preview.copy()
        for i in range(cfg.controller.p):
            R = pin.exp3(rng.normal(size=3))
            spun[:3, 4 * i : 4 * i + 3] = R @ spun[:3, 4 * i : 4 * i + 3]
        for f in (lambda q, T: np.array(fns["nik_preview"](q, T)), ref.nik_preview):
            assert np.abs(f(q, spun) - f(q, T_preview)).max() <= 1e-13
        theta1 = plain.nik_preview(q, T_preview)[:, 0]
        first = np.linalg.norm(T_preview[:3, 3] - ref.fk(q)[:3, 3])
        worst = max(worst, np.linalg.norm(ref.fk(theta1)[:3, 3] - T_preview[:3, 3]) / first**2)
    assert worst <= 20.0  # [1/m]: a first-order step, its error second order in the step; measured 7.0


def test_ur5_law_ignores_the_null_space_keys(cfg, ur5, ref):
    """n = 6 has no null space: [task] nullspace_gain and rest_posture leave the UR5's chain as it is."""
    from mpci_codegen.control.functions import build_functions, n_operations
    from mpci_codegen.control.posture import nullspace_for

    assert nullspace_for(cfg, ur5) is None and ref.task_rows == 6
    changed = cfg.replace(
        task={"nullspace_gain": 5.0, "rest_posture": (0.1,) * 6}, output={"laws": ["nik_preview", "task_nik"]}
    )
    assert nullspace_for(changed, ur5) is None
    a, b = (
        build_functions(ur5, cfg.replace(output={"laws": ["nik_preview", "task_nik"]})),
        build_functions(ur5, changed),
    )
    for law in ("nik_preview", "task_nik"):
        assert n_operations(a[law]) == n_operations(b[law])
        assert a[law].serialize() == b[law].serialize()
    q = np.array([0.3, -1.2, 1.4, -0.4, 1.2, 0.2])
    T_preview = path_preview(ref, q, np.full(6, 1e-3), 5)
    assert np.array_equal(Reference(ur5, changed).nik_preview(q, T_preview), ref.nik_preview(q, T_preview))


def test_null_space_keys_are_checked(tmp_path):
    from mpci_codegen.config import ControllerConfig
    from mpci_codegen.control.posture import nullspace_for
    from mpci_codegen.errors import ConfigError

    for table, msg in (
        ({"nullspace_gain": -1}, "task.nullspace_gain: must be a finite number >= 0 [1/s] (0: off), got -1"),
        ({"nullspace_gain": "fast"}, "task.nullspace_gain: must be a finite number >= 0 [1/s] (0: off), got 'fast'"),
        (
            {"rest_posture": "zero"},
            'task.rest_posture: must be "middle" or a list of one position per joint [rad], got',
        ),
        ({"rest_posture": [0.0, float("nan")]}, "task.rest_posture: value 2 is nan: positions must be finite numbers"),
    ):
        with pytest.raises(ConfigError) as err:
            ControllerConfig.from_dict({"task": table})
        assert str(err.value).startswith(msg)
    cfg, robot = _arm("xarm7", task={"rest_posture": (0.0,) * 6})
    with pytest.raises(ConfigError, match=r"task.rest_posture: has 6 values, the robot has 7 joints \(joint1, "):
        nullspace_for(cfg, robot)
    cfg = ControllerConfig.from_dict({"task": {"nullspace_gain": 2, "rest_posture": "middle"}})
    assert cfg.task.nullspace_gain == 2.0 and ControllerConfig.from_dict(cfg.to_dict()) == cfg
    assert "nullspace_gain" not in default_config().to_dict()["task"]  # unset: the UR5's metadata is as before


TWO_LINK = """<?xml version="1.0"?>
<robot name="two">
  <link name="base"/>
  <link name="l1"><inertial><mass value="1"/><inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="l2"><inertial><mass value="1"/><inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="tip"/>
  <joint name="j1" type="revolute"><parent link="base"/><child link="l1"/><axis xyz="0 0 1"/>
    <limit lower="-3" upper="3" effort="10" velocity="2"/></joint>
  <joint name="j2" type="revolute"><parent link="l1"/><child link="l2"/><origin xyz="0.3 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-3" upper="3" effort="10" velocity="2"/></joint>
  <joint name="jt" type="fixed"><parent link="l2"/><child link="tip"/><origin xyz="0.3 0 0"/></joint>
</robot>
"""


def test_fewer_than_three_joints_get_no_task_law(tmp_path):
    """A 2-joint arm: the task laws are refused at generation (the project's ConfigError), the joint laws are not."""
    from mpci_codegen.errors import ConfigError

    (tmp_path / "two.urdf").write_text(TWO_LINK)
    base = default_config().replace(
        robot={"name": None, "urdf": str(tmp_path / "two.urdf"), "frame": "tip"}, output={"prefix": ""}
    )
    with pytest.raises(ConfigError) as err:
        emit(base.replace(output={"laws": ["fk", "task_nik"]}), tmp_path / "out")
    assert str(err.value) == (
        "output.laws: the robot has 2 joints: a task-space law needs 6 joints (the pose) or 3 to 5 (the position "
        'only), and none is built for fewer; remove "nik_preview", "task_nik" and "task_nik_qp"'
    )
    with pytest.raises(ConfigError):
        Reference(robot_for(base), base).nik_preview(np.zeros(2), np.hstack([np.eye(4)] * 5))
    assert emit(base.replace(output={"laws": ["fk", "joint_mpci"]}), tmp_path / "out").folder.is_dir()
