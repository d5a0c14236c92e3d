"""A new law is one registry entry: a computed-torque PD added here, in this file alone.

It is registered for the test (:func:`mpci_codegen.laws.registered`) with its math (CasADi SX)
and its NumPy reference, and then goes through every stage untouched: the configuration takes
its name, codegen emits its function and its stateful API, the header documents both, the JSON
describes its struct, the runtime calls it raw and through the generic stateful controller, and
verify compares it with its reference.
"""

import numpy as np
import pytest

from mpci_codegen.check.reference import Reference
from mpci_codegen.check.verify import compare, tolerances
from mpci_codegen.config import default_config
from mpci_codegen.emit.generate import emit
from mpci_codegen.laws import Arg, Law, law, registered
from mpci_codegen.model.dynamics import rnea
from mpci_codegen.runtime.library import GeneratedLibrary
from mpci_codegen.runtime.stateful import StatefulController

KP, KD = 400.0, 40.0  # [1/s²], [1/s]: a critically damped 20 rad/s joint loop


def pd_math(robot, cfg, gains, x):
    """τ = M(q) (K_p (θd − θ) − K_d θ̇) + h(q, θ̇), by one RNEA pass."""
    return [rnea(robot, x["q"], x["dq"], KP * (x["qd_now"] - x["q"]) - KD * x["dq"])]


def pd_reference(ref, q, dq, qd_now):
    """The same law with Pinocchio's numeric RNEA."""
    return ref.rnea(q, dq, KP * (np.asarray(qd_now) - q) - KD * np.asarray(dq))


JOINT_PD = Law(
    "joint_pd",
    "computed-torque PD: tau = M(q) (Kp (qd_now - q) - Kd dq) + h(q, dq)",
    (law("joint_mpci").arg("q"), law("joint_mpci").arg("dq"), law("joint_mpci").arg("qd_now")),
    (Arg("tau", "n", "1", "N*m", "joint torques", (1e-9, 1e-3)),),
    stateful=True,
    math=pd_math,
    reference=pd_reference,
)


@pytest.fixture(scope="module")
def pd_folder(tmp_path_factory):
    with registered(JOINT_PD):
        cfg = default_config().replace(output={"laws": ("joint_pd",)})
        res = emit(cfg, tmp_path_factory.mktemp("pd"))
    return cfg, res


def test_codegen_emits_the_new_law_and_documents_it(pd_folder):
    cfg, res = pd_folder
    header = res.header.read_text()
    ctrl_h = (res.folder / f"{cfg.output.prefix}_ctrl.h").read_text()
    assert f"int {cfg.output.prefix}_joint_pd(" in header and "computed-torque PD" in header
    assert f"{cfg.output.prefix}_joint_pd_ctrl;" in ctrl_h and f"int {cfg.output.prefix}_joint_pd_step(" in ctrl_h
    meta = res.metadata
    assert list(meta["laws"]) == ["joint_pd"] and meta["laws"]["joint_pd"]["kind"] == "casadi"
    assert meta["stateful"]["joint_pd"]["user_inputs"] == ["q", "dq", "qd_now"]
    assert {f["name"] for f in meta["stateful"]["joint_pd"]["fields"]} >= {"tau_max", "saturated", "w"}


def test_runtime_and_verify_take_the_new_law(pd_folder, ur5):
    cfg, res = pd_folder
    with registered(JOINT_PD):
        lib = GeneratedLibrary(res.folder)
        ref = Reference(ur5, cfg)
        q = np.array([0.2, -1.2, 1.5, -0.5, 1.2, 0.3])
        dq, qd = np.full(6, 0.1), q + 0.01
        np.testing.assert_allclose(lib.joint_pd(q, dq, qd), pd_reference(ref, q, dq, qd), atol=1e-9)
        ctrl = StatefulController(lib, "joint_pd")
        tau = ctrl.step(q, dq, qd)  # within the UR5's torque limits: the raw law's torque
        np.testing.assert_allclose(tau, lib.joint_pd(q, dq, qd), rtol=0, atol=0)
        worst = compare(lib, ref, ["joint_pd"], samples=50)
        assert worst["joint_pd"]["tau"] <= tolerances("double")["joint_pd"]["tau"]


def test_a_wrong_reference_fails_verify(pd_folder, ur5):
    cfg, res = pd_folder
    wrong = Law(**{**JOINT_PD.__dict__, "reference": lambda ref, q, dq, qd: pd_reference(ref, q, dq, qd) * 1.001})
    with registered(wrong):
        worst = compare(GeneratedLibrary(res.folder), Reference(ur5, cfg), ["joint_pd"], samples=5)
    assert worst["joint_pd"]["tau"] > 1e-3


def test_the_law_is_gone_after_its_block():
    with pytest.raises(KeyError, match="unknown law 'joint_pd'"):
        law("joint_pd")
