"""Generated C through the ctypes runtime against the NumPy reference, and the runtime's errors."""

import numpy as np
import pytest
from helpers import copy_generated, over_tolerance, random_inputs

from mpci_codegen.check.reference import Reference
from mpci_codegen.check.verify import compare
from mpci_codegen.config import default_config
from mpci_codegen.emit.generate import emit
from mpci_codegen.errors import CompileError, InputError
from mpci_codegen.model.robot import robot_for
from mpci_codegen.runtime.controllers import JointMPC, JointMPCI
from mpci_codegen.runtime.library import GeneratedLibrary, compile_shared

SAMPLES = 200
TOL = 1e-9  # N·m, the registry's tolerance of the joint laws' tau


@pytest.mark.parametrize("law", ["rnea", "fk", "joint_mpc", "joint_mpci"])
def test_c_matches_reference(lib, ref, law):
    """200 random inputs (verify's sampler), every output within the registry's tolerance."""
    assert over_tolerance(compare(lib, ref, [law], samples=SAMPLES, seed=42)) == {}


def test_half_step_changes_the_torque(lib, ref):
    """The flag is not dead: at speed, τ at the half-step state differs from τ at (θ, θ̇)."""
    cfg = default_config().replace(controller={"half_step": False})
    plain = Reference(ref.robot, cfg)
    x = random_inputs(np.random.default_rng(3), 6, 5)
    args = (x["q"], x["dq"], x["qd_preview"])
    assert np.abs(ref.joint_mpc(*args) - plain.joint_mpc(*args)).max() > 1e-3


def test_stateful_controllers_agree(lib, ref):
    rng = np.random.default_rng(11)
    c_ctrl, r_ctrl = JointMPCI(lib), JointMPCI(ref)
    c_ctrl.reset(), r_ctrl.reset()
    for _ in range(50):
        x = random_inputs(rng, 6, 5)
        a = c_ctrl.step(x["q"], x["dq"], x["qd_now"], x["qd_preview"])
        b = r_ctrl.step(x["q"], x["dq"], x["qd_now"], x["qd_preview"])
        assert np.abs(a - b).max() <= TOL
    assert np.abs(c_ctrl.z - r_ctrl.z).max() <= 1e-15 and np.abs(c_ctrl.z).max() > 0
    c_ctrl.reset()
    assert not c_ctrl.z.any()
    x = random_inputs(rng, 6, 5)
    assert np.array_equal(
        JointMPC(lib).step(x["q"], x["dq"], x["qd_preview"]), lib.joint_mpc(x["q"], x["dq"], x["qd_preview"])
    )


def test_mpci_integrates_before_use(lib):
    """Algorithm 1 line 7 precedes line 8: z_next = z + (θd(k) − θ)Δt, and τ depends on z_next."""
    q, dq, z = np.zeros(6), np.zeros(6), np.zeros(6)
    preview = np.zeros((6, 5))
    qd_now = np.full(6, 0.01)
    tau, z_next = lib.joint_mpci(q, dq, qd_now, preview, z)
    assert np.allclose(z_next, 0.01 * 0.025)
    assert np.abs(tau - lib.joint_mpc(q, dq, preview)).max() > 1e-4


@pytest.mark.parametrize(
    "bad, message",
    [
        (np.zeros(5), "q must have shape (6,), got (5,)"),
        (np.zeros((6, 1)), "q must have shape (6,), got (6, 1)"),
        ([0, 0, np.nan, 0, 0, 0], "q [rad] contains nan at index 2: every entry must be finite"),
        ("abc", "q must be an array of numbers of shape (6,), got str"),
    ],
)
def test_bad_q_is_refused_before_c(lib, ref, bad, message):
    for backend in (lib, ref):
        with pytest.raises(InputError) as exc:
            backend.joint_mpc(bad, np.zeros(6), np.zeros((6, 5)))
        assert str(exc.value) == message


def test_bad_preview_and_z(lib):
    with pytest.raises(InputError, match=r"^qd_preview must have shape \(6, 5\), got \(5, 6\)$"):
        lib.joint_mpc(np.zeros(6), np.zeros(6), np.zeros((5, 6)))
    prev = np.zeros((6, 5))
    prev[1, 3] = np.inf
    with pytest.raises(
        InputError, match=r"^qd_preview \[rad\] contains inf at index \(1, 3\): every entry must be finite$"
    ):
        lib.joint_mpc(np.zeros(6), np.zeros(6), prev)
    with pytest.raises(InputError, match=r"^z \[rad\*s\] contains nan at index 0"):
        lib.joint_mpci(np.zeros(6), np.zeros(6), np.zeros(6), np.zeros((6, 5)), [np.nan] + [0] * 5)
    with pytest.raises(InputError, match=r"^z must have shape \(6,\), got \(3,\)$"):
        JointMPCI(lib).reset(np.zeros(3))


def test_preview_layout_is_column_major(lib):
    """Column i of qd_preview is θd(k+i): moving only θd(k+1) of joint 1 moves the torque as K_mpc says."""
    q, dq = np.zeros(6), np.zeros(6)
    base = lib.joint_mpc(q, dq, np.zeros((6, 5)))
    prev = np.zeros((6, 5))
    prev[0, 0] = 1e-6
    k1 = lib.metadata["gains"]["k"][0]
    ref_tau = Reference(robot_for(default_config()), default_config())
    want = ref_tau.rnea(
        q + 0.5 * k1 * 1e-6 * 0.0125**2 * np.eye(6)[0], k1 * 1e-6 * 0.0125 * np.eye(6)[0], k1 * 1e-6 * np.eye(6)[0]
    )
    got = lib.joint_mpc(q, dq, prev)
    assert np.abs(got - want).max() <= 1e-9 and np.abs(got - base).max() > 1e-7


@pytest.mark.slow
def test_cache_rebuilds_when_c_changes(tmp_path):
    folder = copy_generated(tmp_path)
    cache = tmp_path / "cache"
    first = compile_shared(folder / "mpci_ur5.c", cache=cache)
    assert compile_shared(folder / "mpci_ur5.c", cache=cache) == first
    src = folder / "mpci_ur5.c"
    src.write_text(src.read_text() + "\n/* changed */\n")
    second = compile_shared(src, cache=cache)
    assert second != first and second.is_file()


def test_missing_compiler(tmp_path):
    folder = copy_generated(tmp_path)
    with pytest.raises(CompileError) as exc:
        compile_shared(folder / "mpci_ur5.c", cc="no-such-cc", cache=tmp_path / "c")
    assert str(exc.value) == "C compiler 'no-such-cc' not found: install one (gcc or clang) or set CC to its name"


def test_failing_compiler_shows_stderr(tmp_path):
    folder = copy_generated(tmp_path)
    src = folder / "mpci_ur5.c"
    src.write_text(src.read_text() + "\nint broken(void) { return undeclared_thing; }\n")
    with pytest.raises(CompileError) as exc:
        compile_shared(src, cache=tmp_path / "c")
    assert "failed (exit 1)" in str(exc.value) and "undeclared_thing" in exc.value.stderr
    assert "compiler output:" in str(exc.value)


def test_missing_generated_folder(tmp_path):
    from mpci_codegen.errors import CodegenError

    with pytest.raises(
        CodegenError,
        match=r"should hold exactly one generated <prefix>\.json, found 0: run 'mpci-codegen codegen --config FILE --out ",
    ):
        GeneratedLibrary(tmp_path)


@pytest.mark.slow
def test_urdf_arm_end_to_end(tmp_path, monkeypatch):
    """Any serial arm from a URDF: emit, compile, and agree with the reference (unaligned and prismatic joints)."""
    from helpers import MIXED_ARM

    monkeypatch.setenv("MPCI_CACHE_DIR", str(tmp_path / "cache"))
    (tmp_path / "mixed.urdf").write_text(MIXED_ARM)
    toml = tmp_path / "mixed.toml"
    toml.write_text(
        '[robot]\nurdf = "mixed.urdf"\nframe = "tip"\n[controller]\np = 3\nm = 2\n'
        "gamma_theta = [10, 5, 1]\ngamma_w = [0.1, 0.1]\nk_i = [0.003, 0.003, 0.003]\n"
        '[output]\nlaws = ["rnea", "fk", "joint_mpc", "joint_mpci"]\n'
    )
    from mpci_codegen.config import load_config

    cfg = load_config(toml)
    res = emit(cfg, tmp_path / "out")
    assert res.metadata["robot"]["source"].startswith("mixed.urdf (sha256 ")
    lib, ref = GeneratedLibrary(res.folder), Reference(robot_for(cfg), cfg)
    assert over_tolerance(compare(lib, ref, cfg.output.laws, samples=50, seed=5)) == {}
