"""Run-time safety: saturation and anti-windup, joint limits, rigid poses, limit setters, [safety] config."""

import dataclasses
import warnings

import numpy as np
import pytest
from mpci_codegen.experiments.windup import hold_and_release

from mpci_codegen.check.verify import sample
from mpci_codegen.config import ControllerConfig, default_config
from mpci_codegen.emit.generate import emit
from mpci_codegen.errors import ConfigError, InputError, JointLimitWarning
from mpci_codegen.runtime.controllers import JointMPCI, TaskNIK
from mpci_codegen.runtime.stateful import STATUS, StatefulJointMPCI, StatefulTaskIK, StatefulTaskNIK

# ----------------------------------------------------------------------------- configuration


@pytest.mark.parametrize(
    ("table", "message"),
    [
        ({"torque_limit": "max"}, r'^safety\.torque_limit: must be "urdf", "none" or a list of limits \[N·m\], got'),
        ({"torque_limit": [10.0, -1.0]}, r"^safety\.torque_limit: value 2 is -1\.0: limits must be finite numbers > 0"),
        ({"torque_limit": []}, r'^safety\.torque_limit: must be "urdf", "none" or a list'),
        ({"anti_windup": "yes"}, r"^safety\.anti_windup: must be true or false, got 'yes'$"),
        ({"joint_limits": "soft"}, r'^safety\.joint_limits: must be "urdf" or "none", got \'soft\'$'),
        ({"pose_tolerance": 0.5}, r"^safety\.pose_tolerance: must be a number in \(0, 0\.1\), got 0\.5$"),
        ({"pose_tolerance": 0}, r"^safety\.pose_tolerance: must be a number in \(0, 0\.1\), got 0$"),
        ({"torque_lmit": "urdf"}, r"^safety\.torque_lmit: unknown key: valid keys of \[safety\] are torque_limit,"),
    ],
)
def test_bad_safety_table(table, message):
    data = default_config().to_dict()
    data["safety"] = table
    with pytest.raises(ConfigError, match=message):
        ControllerConfig.from_dict(data)


@pytest.mark.slow  # over a second: the full suite runs it, the one-minute loop does not
def test_torque_limit_of_the_wrong_length_is_refused_at_emission(tmp_path):
    cfg = default_config().replace(safety={"torque_limit": (10.0, 10.0)})
    with pytest.raises(
        ConfigError, match=r"^safety\.torque_limit: has 2 values, the robot has 6 joints \(shoulder_pan"
    ):
        emit(cfg, tmp_path)


# ----------------------------------------------------------------------------- poses


def _nik_inputs(ref, seed=0):
    q, dq, T_preview, _, _ = sample("task_nik", ref, np.random.default_rng(seed))
    return q, dq, np.array(T_preview, dtype=float)


def _bent(T_preview, pose, how, amount=1e-3):
    T = T_preview.copy()
    block = T[:, 4 * pose : 4 * pose + 4]
    if how == "scaled":
        block[:3, :3] *= 1.0 + amount
    elif how == "sheared":
        block[0, 1] += amount
    elif how == "reflected":
        block[:3, 0] *= -1.0
    elif how == "bottom":
        block[3, 0] = amount
    return T


@pytest.mark.parametrize("how", ["scaled", "sheared", "reflected", "bottom"])
def test_stateful_step_refuses_a_pose_that_is_not_rigid(lib, ref, how):
    q, dq, T_preview = _nik_inputs(ref)
    ctrl = StatefulTaskNIK(lib)
    ctrl.step(q, dq, T_preview)
    z, qd_prev = ctrl.z, ctrl.qd_prev
    status, tau = ctrl.c.step_raw(q, dq, _bent(T_preview, 2, how))
    assert status == STATUS["ERR_BAD_POSE"] and np.all(tau == 0.0)
    assert np.array_equal(ctrl.z, z) and np.array_equal(ctrl.qd_prev, qd_prev)  # state unchanged
    expected = r"has det R = -1: a reflection" if how == "reflected" else r"is not a rigid transform: max \|RᵀR − I\|"
    with pytest.raises(InputError, match=rf"^T_preview pose 3 {expected}"):
        ctrl.step(q, dq, _bent(T_preview, 2, how))


@pytest.mark.parametrize(("factor", "accepted"), [(0.5, True), (0.9, True), (1.1, False), (2.0, False)])
def test_pose_tolerance_boundary(lib, ref, factor, accepted):
    """R scaled by (1 + ε) has |RᵀR − I| = 2ε + ε²: set to a factor of the library's tolerance."""
    q, dq, T_preview = _nik_inputs(ref, 1)
    tol = lib.safety.pose_tolerance
    eps = np.sqrt(1.0 + factor * tol) - 1.0  # (1 + ε)² − 1 = factor · tol
    status = StatefulTaskNIK(lib).c.step_raw(q, dq, _bent(T_preview, 0, "scaled", eps))[0]
    assert (status >= 0) if accepted else (status == STATUS["ERR_BAD_POSE"])


def test_task_ik_checks_t_now_too(lib, ref):
    q, dq, T_now, T_preview, _, _ = sample("task_ik", ref, np.random.default_rng(2))
    ctrl = StatefulTaskIK(lib)
    bad = np.array(T_now, dtype=float)
    bad[:3, :3] *= 1.01
    assert ctrl.c.step_raw(q, dq, bad, T_preview)[0] == STATUS["ERR_BAD_POSE"]
    with pytest.raises(InputError, match=r"^T_now is not a rigid transform"):
        ctrl.step(q, dq, bad, T_preview)


@pytest.mark.parametrize("backend", ["lib", "ref"])
def test_raw_functions_and_reference_refuse_non_rigid_poses(backend, lib, ref):
    q, dq, T_preview, qd_prev, z = sample("task_nik", ref, np.random.default_rng(3))
    fn = (lib if backend == "lib" else ref).task_nik
    with pytest.raises(InputError, match=r"^T_preview pose 1 is not a rigid transform"):
        fn(q, dq, _bent(np.array(T_preview), 0, "scaled"), qd_prev, z)


# ----------------------------------------------------------------------------- joint limits


def test_joint_outside_urdf_limits_is_flagged_and_still_controlled(lib, ref, ur5):
    rng = np.random.default_rng(4)
    q, dq, qd_now, qd_preview, _ = sample("joint_mpci", ref, rng)
    q = np.array(q)
    q[2] = ur5.upper[2] + 0.1  # the elbow beyond its +π limit
    qd_now, qd_preview = q + 0.01, np.tile(q[:, None] + 0.01, (1, 5))
    ctrl = StatefulJointMPCI(lib)
    status, tau = ctrl.c.step_raw(q, dq, qd_now, qd_preview)
    assert status & STATUS["WARN_JOINT_LIMIT"] and ctrl.c.bits("outside") == [2]
    expected, _ = lib.joint_mpci(q, dq, qd_now, qd_preview, np.zeros(6))
    assert np.allclose(tau, np.clip(expected, -lib.safety.tau_max, lib.safety.tau_max), rtol=0, atol=1e-12)
    for controller in (StatefulJointMPCI(lib), JointMPCI(ref)):
        with pytest.warns(JointLimitWarning, match=r"^joint\(s\) 3 outside the URDF limits"):
            controller.step(q, dq, qd_now, qd_preview)
        assert controller.outside == [2]


def test_a_joint_outside_its_limits_is_warned_of_once_until_it_comes_back(lib, ref, ur5):
    """Steps outside give one warning, pointing at the caller; back inside and out again, another."""
    rng = np.random.default_rng(4)
    q, dq, qd_now, qd_preview, _ = sample("joint_mpci", ref, rng)
    inside = np.array(q)
    outside = inside.copy()
    outside[2] = ur5.upper[2] + 0.1
    for controller in (StatefulJointMPCI(lib), JointMPCI(ref)):
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            for q_now in (outside, outside, outside, inside, outside, outside):
                controller.step(q_now, dq, q_now + 0.01, np.tile(q_now[:, None] + 0.01, (1, 5)))
        limits = [w for w in caught if issubclass(w.category, JointLimitWarning)]
        assert len(limits) == 2 and all(w.filename == __file__ for w in limits)
        assert "not repeated while the same joints stay outside" in str(limits[0].message)
        controller.reset()
        with pytest.warns(JointLimitWarning):  # a new run warns again
            controller.step(outside, dq, outside + 0.01, np.tile(outside[:, None] + 0.01, (1, 5)))


def test_joint_limit_check_can_be_turned_off(tmp_path, cache, monkeypatch):
    from mpci_codegen.runtime.library import GeneratedLibrary

    monkeypatch.setenv("MPCI_CACHE_DIR", str(cache))
    cfg = default_config().replace(
        safety={"joint_limits": "none"}, output={"laws": ("joint_mpci",), "prefix": "mpci_nolim"}
    )
    lib = GeneratedLibrary(emit(cfg, tmp_path).folder)
    q = np.full(6, 7.0)  # beyond every ±2π limit
    ctrl = StatefulJointMPCI(lib)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        ctrl.step(q, np.zeros(6), q, np.tile(q[:, None], (1, 5)))
    assert ctrl.outside == []


# ----------------------------------------------------------------------------- saturation


def test_saturation_and_conditional_integration_match_the_numpy_rules(lib):
    """The C step's clamp and freeze equal the Python controller's over the same raw C law, bit for bit."""
    rng = np.random.default_rng(5)
    tau_max = np.array([40.0, 60.0, 30.0, 5.0, 5.0, 2.0])
    safety = dataclasses.replace(lib.safety, tau_max=tau_max)
    c_ctrl, py_ctrl = StatefulJointMPCI(lib, safety=safety), JointMPCI(lib, safety=safety)
    frozen = clamped = 0
    for _ in range(300):
        q = rng.uniform(-2, 2, 6)
        dq = rng.uniform(-1, 1, 6)
        qd_now = q + rng.uniform(-0.3, 0.3, 6)
        preview = qd_now[:, None] + rng.uniform(-0.3, 0.3, (6, 5))
        z_before = c_ctrl.z
        tau_c = c_ctrl.step(q, dq, qd_now, preview)
        tau_py = py_ctrl.step(q, dq, qd_now, preview)
        assert np.array_equal(tau_c, tau_py) and np.array_equal(c_ctrl.z, py_ctrl.z)
        assert c_ctrl.saturated == py_ctrl.saturated
        assert np.all(np.abs(tau_c) <= tau_max)
        clamped += len(c_ctrl.saturated)
        frozen += sum(c_ctrl.z[j] == z_before[j] and qd_now[j] != q[j] for j in c_ctrl.saturated)
    assert clamped > 100 and frozen > 20  # both rules were exercised


def test_saturated_status_bit(lib, ref):
    q, dq, qd_now, qd_preview, _ = sample("joint_mpci", ref, np.random.default_rng(6))
    ctrl = StatefulJointMPCI(lib)
    ctrl.c.set_torque_limit(np.full(6, 1e-3))
    status, tau = ctrl.c.step_raw(q, dq, qd_now, qd_preview)
    assert status & STATUS["WARN_SATURATED"] and np.all(np.abs(tau) <= 1e-3) and ctrl.c.bits("saturated")


@pytest.mark.parametrize("bad", [0.0, -1.0, np.nan])
def test_bad_torque_limits_are_refused(lib, ref, bad):
    ctrl = StatefulTaskNIK(lib)
    limits = np.full(6, 10.0)
    limits[4] = bad
    with pytest.raises(InputError, match=r"^every torque limit must be a number > 0 \[N·m\] \(inf for none\)"):
        ctrl.c.set_torque_limit(limits)
    assert np.array_equal(ctrl.c.field("tau_max"), lib.safety.tau_max)  # unchanged
    ctrl.c.struct.tau_max[4] = bad  # written around the setter: the step refuses it
    q, dq, T_preview = _nik_inputs(ref)
    status, tau = ctrl.c.step_raw(q, dq, T_preview)
    assert status == STATUS["ERR_BAD_LIMIT"] and np.all(tau == 0.0)


def test_infinite_limit_means_no_clamp(lib, ref):
    q, dq, T_preview = _nik_inputs(ref, 7)
    ctrl = StatefulTaskNIK(lib)
    ctrl.c.set_torque_limit(np.full(6, np.inf))
    tau = ctrl.step(q, dq, T_preview)
    raw = lib.task_nik(q, dq, T_preview, q, np.zeros(6))[0]
    assert np.array_equal(tau, raw) and ctrl.saturated == []


def test_python_controllers_refuse_a_non_finite_law_output(lib, ref):
    """As the C step's MPCI_ERR_NONFINITE_OUTPUT: a finite but huge dq overflows the law."""
    q, _, qd_now, qd_preview, _ = sample("joint_mpci", ref, np.random.default_rng(10))
    huge = np.full(6, 1e200)
    with pytest.raises(InputError, match=r"^mpci_ur5_joint_mpci produced NaN or Inf in tau from finite inputs"):
        lib.joint_mpci(q, huge, qd_now, qd_preview, np.zeros(6))  # the raw runtime function
    for backend in (lib, ref):
        ctrl = JointMPCI(backend)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)  # NumPy's overflow, in the reference
            with pytest.raises(InputError, match=r"produced NaN or Inf in tau"):
                ctrl.step(q, huge, qd_now, qd_preview)
        assert np.array_equal(ctrl.z, np.zeros(6))  # nothing was changed
    status, tau = StatefulJointMPCI(lib).c.step_raw(q, np.full(6, 1e200), qd_now, qd_preview)
    assert status == STATUS["ERR_NONFINITE_OUTPUT"] and np.all(tau == 0.0)


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"tau_max": np.full(6, -5.0)}, r"^Safety\.tau_max: every torque limit must be a number > 0"),
        ({"tau_max": np.array([1, 1, 1, 1, 1, np.nan])}, r"^Safety\.tau_max: every torque limit must be a number > 0"),
        ({"q_min": np.full(6, 1.0), "q_max": np.zeros(6)}, r"^Safety: joint limits need q_min <= q_max"),
        ({"tau_max": np.ones(5)}, r"^Safety: tau_max, q_min and q_max need one value per joint, got 5, 6, 6$"),
        ({"pose_tolerance": 0.0}, r"^Safety\.pose_tolerance must be a number in \(0, 0\.1\), got 0\.0$"),
    ],
)
def test_bad_safety_values_are_refused(lib, change, message):
    with pytest.raises(InputError, match=message):
        dataclasses.replace(lib.safety, **change)


def test_stateful_controller_refuses_limits_compiled_into_its_c(lib):
    wider = dataclasses.replace(lib.safety, q_min=np.full(6, -np.inf), q_max=np.full(6, np.inf))
    with pytest.raises(InputError, match=r"^the stateful C controller has its joint limits compiled in"):
        StatefulJointMPCI(lib, safety=wider)
    looser = dataclasses.replace(lib.safety, pose_tolerance=1e-3)
    with pytest.raises(InputError, match=r"^the stateful C controller has its pose tolerance compiled in \(1e-06\)"):
        StatefulTaskNIK(lib, safety=looser)


def test_flags_describe_the_last_call(lib, ref):
    q, dq, qd_now, qd_preview, _ = sample("joint_mpci", ref, np.random.default_rng(11))
    ctrl = StatefulJointMPCI(lib)
    ctrl.c.set_torque_limit(np.full(6, 1e-3))
    assert ctrl.c.step_raw(q, dq, qd_now, qd_preview)[0] & STATUS["WARN_SATURATED"]
    assert ctrl.c.step_raw(np.full(6, np.nan), dq, qd_now, qd_preview)[0] == STATUS["ERR_NONFINITE_INPUT"]
    assert ctrl.c.bits("saturated") == [] and ctrl.c.bits("outside") == []


def test_python_controller_over_the_reference_saturates_like_c(lib, ref):
    q, dq, T_preview = _nik_inputs(ref, 8)
    safety = dataclasses.replace(lib.safety, tau_max=np.full(6, 2.0))
    tau_c = StatefulTaskNIK(lib, safety=safety).step(q, dq, T_preview)
    tau_ref = TaskNIK(ref, safety=safety).step(q, dq, T_preview)
    assert np.abs(tau_c - tau_ref).max() <= 1e-8


# ----------------------------------------------------------------------------- hold and release


@pytest.fixture(scope="module")
def holds(lib, ur5, cfg):
    return {
        (hold, aw): hold_and_release(
            lib, ur5, cfg.controller.dt, cfg.controller.p, hold, aw, controller_class=StatefulJointMPCI
        )
        for hold in (1.0, 3.0)
        for aw in (True, False)
    }


@pytest.mark.slow
def test_anti_windup_bounds_the_overshoot_after_a_hold(holds):
    """Held 1 s or 3 s against a 5 N·m limit: with anti-windup the same small overshoot; without, it grows."""
    with_1, with_3 = holds[1.0, True], holds[3.0, True]
    without_1, without_3 = holds[1.0, False], holds[3.0, False]
    assert with_3.saturated_steps > 100  # held against the limit: measured 125 (the hold is 120 steps)
    assert with_3.overshoot < 0.25  # [rad]; measured 0.181
    assert abs(with_3.overshoot - with_1.overshoot) < 1e-3  # [rad]; measured 8.0e-5
    assert with_3.z_max < 0.05  # [rad·s]; measured 0.0217
    assert without_3.overshoot > 2.0 * without_1.overshoot > 4.0 * with_3.overshoot  # measured 2.02, 0.79, 0.181
    assert without_3.z_max > 20 * with_3.z_max  # measured 1.56 against 0.0217


@pytest.mark.slow
def test_anti_windup_run_settles(holds):
    final = holds[3.0, True].trace
    assert np.isfinite(final.q).all() and abs(final.q[-1, 3] - final.qd[-1, 3]) < 1e-3  # [rad]; measured 1.1e-4


# ----------------------------------------------------------------------------- float build


@pytest.mark.slow
def test_float_build_applies_the_same_rules(lib, lib_f32, ref):
    """The float stateful step: its looser pose tolerance, clamping, and the float limits in Python."""
    q, dq, T_preview = _nik_inputs(ref, 12)
    ctrl = StatefulTaskNIK(lib_f32)
    slightly = _bent(T_preview, 1, "scaled", 2e-6)  # |RᵀR − I| = 4e-6: float rounding, not a bad pose
    assert ctrl.c.step_raw(q, dq, slightly)[0] >= 0
    assert StatefulTaskNIK(lib).c.step_raw(q, dq, slightly)[0] == STATUS["ERR_BAD_POSE"]  # the double build refuses
    assert ctrl.c.step_raw(q, dq, _bent(T_preview, 1, "scaled", 1e-4))[0] == STATUS["ERR_BAD_POSE"]
    ctrl.c.set_torque_limit(np.full(6, 0.1))  # not a float: the C and Python limits are float(0.1)
    status, tau = ctrl.c.step_raw(q, dq, T_preview)
    hit = ctrl.c.bits("saturated")
    assert status & STATUS["WARN_SATURATED"] and len(hit) >= 3
    assert np.all(np.abs(tau[hit]) == np.float32(0.1)) and np.all(np.abs(tau) <= np.float32(0.1))
    with pytest.raises(InputError, match=r"^torque limits above 3\.4e\+38 do not fit the C's float"):
        ctrl.c.set_torque_limit(np.full(6, 1e39))
