"""Configurations other than the committed one: emitted, compiled, and verified against the reference.

Each is emitted into ``tmp_path``, compiled, and compared with :func:`mpci_codegen.check.verify.compare`
on the verify sampler's inputs; every output must be within its registry tolerance (``Arg.tol``).
"""

import numpy as np
import pytest
from helpers import over_tolerance

from mpci_codegen.check.reference import Reference
from mpci_codegen.check.verify import compare
from mpci_codegen.config import default_config
from mpci_codegen.emit.generate import emit
from mpci_codegen.model.robot import robot_for
from mpci_codegen.runtime.library import GeneratedLibrary

pytestmark = pytest.mark.slow


def _emitted(cfg, tmp_path, monkeypatch):
    monkeypatch.setenv("MPCI_CACHE_DIR", str(tmp_path / "cache"))
    return GeneratedLibrary(emit(cfg, tmp_path / "out").folder), Reference(robot_for(cfg), cfg)


@pytest.mark.parametrize("half_step", [True, False], ids=["half_step", "no_half_step"])
def test_control_horizon_shorter_than_prediction(tmp_path, monkeypatch, half_step):
    """p = 8 > m = 3: the last control step's acceleration is held for steps 3…8 (assumption 3).

    Only here does the prediction matrix differ from the Toeplitz pattern eq (15) prints, so
    only a p > m build can tell the held acceleration from the printed column.
    """
    cfg = default_config().replace(
        controller={
            "p": 8,
            "m": 3,
            "gamma_theta": [150, 120, 90, 60, 30, 20, 10, 5],
            "gamma_w": [0.5, 0.4, 0.3],
            "k_i": [0.003] * 8,
            "half_step": half_step,
        },
        output={"laws": ["joint_mpc", "joint_mpci", "task_nik"], "prefix": "mpci_ur5_p8m3"},
    )
    lib, ref = _emitted(cfg, tmp_path, monkeypatch)
    # the reference's stepped prediction: the held column (i − 2)²/2 Δt², not (15)'s (2(i − 3) + 1)/2 Δt²
    last = ref.A[:: ref.n, 2 * ref.n] / cfg.controller.dt**2  # joint 1 of each step against joint 1 of w_3
    assert np.allclose(last, [0, 0, 0.5, 2.0, 4.5, 8.0, 12.5, 18.0], rtol=0, atol=1e-12)
    assert over_tolerance(compare(lib, ref, cfg.output.laws, samples=100, seed=8)) == {}


@pytest.mark.parametrize("robot", ["ur3", "ur10"])
def test_task_ik_for_other_ur_arms(tmp_path, monkeypatch, robot):
    """The closed-form IK law of the other UR arms (their own link lengths and offsets), and the
    joint laws beside it, against the reference."""
    cfg = default_config().replace(
        robot={"name": robot},
        output={"prefix": f"mpci_{robot}_ik", "laws": ["rnea", "fk", "joint_mpc", "joint_mpci", "task_ik"]},
    )
    lib, ref = _emitted(cfg, tmp_path, monkeypatch)
    assert lib.prefix == f"mpci_{robot}_ik" and lib.metadata["robot"]["n"] == 6
    assert over_tolerance(compare(lib, ref, cfg.output.laws, samples=100, seed=3)) == {}


@pytest.mark.slow
def test_the_identifying_build_agrees_with_its_reference(lib_identify, identify_cfg, ur5):
    """``[limits] identify = true``: the C's identification, its torque and its state, against the NumPy reference."""
    # over a second: the full suite runs it, the one-minute loop does not
    from mpci_codegen.check.verify import compare_constrained, tolerances

    assert lib_identify.metadata["config"]["limits"]["identify"] is True
    worst, _ = compare_constrained(lib_identify, Reference(ur5, identify_cfg), ["joint_mpci_qp", "task_nik_qp"], 20)
    bounds = tolerances("double", {"max_iter": identify_cfg.limits.budget})
    for law, measures in worst.items():
        assert measures["ident_next"] > 0  # the estimate moved: the identification ran
        for name, value in measures.items():
            assert value <= bounds[law].get(name, np.inf), (law, name, value)
