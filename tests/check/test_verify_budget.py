"""The solver's iteration budget ([limits] max_iter): in the C, in the folder's metadata, in verify's bound and message."""

import json

import pytest

from mpci_codegen.check.verify import Draw, budgets_of, tolerances
from mpci_codegen.cli import main
from mpci_codegen.config import DEFAULT_MAX_ITER, default_config
from mpci_codegen.errors import ConfigError


def test_max_iter_is_validated_and_unset_by_default():
    cfg = default_config()
    assert cfg.limits.max_iter is None and cfg.limits.budget == DEFAULT_MAX_ITER == 500
    assert "max_iter" not in cfg.to_dict()["limits"]  # the generated JSON's config section is unchanged
    assert cfg.replace(limits={"max_iter": 3}).limits.budget == 3
    for bad in (0, 2.5, True, "500"):
        with pytest.raises(ConfigError) as exc:
            cfg.replace(limits={"max_iter": bad})
        assert str(exc.value) == f"limits.max_iter: must be an integer >= 1 [iterations], got {bad!r}"


def test_the_iterations_bound_is_the_folders_budget():
    assert budgets_of({"constrained": {"max_iter": 3}}) == {"max_iter": 3}
    assert budgets_of({"constrained": None}) == {}
    assert tolerances("double", {"max_iter": 3})["joint_mpci_qp"]["iterations"] == 3.0
    assert tolerances("double")["task_nik_qp"]["iterations"] == 500.0


def test_a_draw_names_its_limits_status_and_budget():
    assert Draw("all", 17, 26, 500, 500).describe() == (
        "draw 17 of the 'all' limits, status 26 (MPCI_WARN_SATURATED + MPCI_WARN_RELAXED + MPCI_WARN_ITER_LIMIT: "
        "some |tau_j| exceeded tau_max[j] (constrained laws: or left the torque rate's band) and was clamped to it "
        "(bits of c->saturated); with c->anti_windup, z_j "
        "kept its value where its increment pushed tau_j further into the limit (conditional integration); "
        "constrained laws only: the position, velocity and acceleration limits of some joints (bits of c->relaxed) "
        "could not all hold and were relaxed by the exact penalty; the torque limits held; constrained laws only: "
        "the QP solver reached its iteration limit; the last iterate was used and the torque clamped to tau_max and "
        "the torque rate's band), "
        "500 iterations; the solver stopped at its budget of 500 iterations: raise [limits] max_iter"
    )
    assert Draw("torque", 0, 0, 12, 500).describe() == "draw 0 of the 'torque' limits, status 0 (MPCI_OK: " + (
        "tau written, state advanced), 12 iterations"
    )


@pytest.mark.slow  # emits and compiles the UR5's constrained laws
def test_verify_fails_at_a_tiny_budget_and_says_so(tmp_path, capsys, monkeypatch):
    monkeypatch.setenv("MPCI_CACHE_DIR", str(tmp_path / "cache"))
    config = tmp_path / "ur5_3.toml"
    config.write_text(
        '[robot]\nname = "ur5"\nframe = "tool0"\n[limits]\nmax_iter = 3\n'
        '[output]\nprefix = "mpci_ur5"\nlaws = ["joint_mpci_qp"]\n'
    )
    assert main(["codegen", "--config", str(config), "--out", str(tmp_path)]) == 0
    assert "#define MPCI_UR5_QP_MAX_ITER 3 " in (tmp_path / "ur5" / "mpci_ur5_qp.h").read_text()
    capsys.readouterr()
    results = tmp_path / "results"
    assert (
        main(["verify", "--config", str(config), "--out", str(tmp_path), "--samples", "5", "--results", str(results)])
        == 1
    )
    out, err = capsys.readouterr()
    record = json.loads((results / "verify_ur5.json").read_text())  # a failed run is recorded too
    assert record["laws"]["joint_mpci_qp"]["iterations"]["bound"] == 3
    assert "iterations 3 (<= 3)" in out  # the bound is the folder's budget, not the default's 500
    lines = err.splitlines()
    assert lines[0].startswith("FAILED: joint_mpci_qp.tau, ") and lines[0].endswith(" beyond tolerance")
    assert lines[1].startswith("  joint_mpci_qp.tau ") and " at draw " in lines[1]
    assert "MPCI_WARN_ITER_LIMIT" in lines[1]
    assert lines[1].endswith(
        ", 3 iterations; the solver stopped at its budget of 3 iterations: raise [limits] max_iter"
    )
    assert lines[-1].startswith("  joint_mpci_qp: ")
    assert lines[-1].endswith(
        " of 45 draws stopped at the solver's budget of 3 iterations (MPCI_WARN_ITER_LIMIT): raise [limits] max_iter"
    )
    _at_the_budget_the_command_holds_the_torque_limit(tmp_path / "ur5")


def _at_the_budget_the_command_holds_the_torque_limit(folder):
    """Forced to its budget, the stateful step warns of it and its torque still honours every joint's limit."""
    import numpy as np

    from mpci_codegen.emit.example import example_inputs
    from mpci_codegen.limits import PlanLimits
    from mpci_codegen.model.robot import robot_for
    from mpci_codegen.runtime.constrained import ConstrainedController
    from mpci_codegen.runtime.library import GeneratedLibrary
    from mpci_codegen.status import CODES

    lib = GeneratedLibrary(folder)
    cfg = default_config()
    x = example_inputs(robot_for(cfg), cfg.controller.dt, cfg.controller.p)
    lim = PlanLimits.of(x["limits"][0]).replace(tau_rate_max=400.0)  # 10 N·m per 25 ms step
    ctrl = ConstrainedController(lib, "joint_mpci_qp", lim)
    capped, last = 0, ref_gravity(cfg, x["q"][0])  # the first step ramps from g(q) (gravity included)
    for k in range(len(x["q"])):
        tau = ctrl.step(x["q"][k], x["dq"][k], x["qd_now"][k], x["qd_preview"][k])
        assert np.all(np.isfinite(tau)) and np.all(np.abs(tau) <= lim.tau_max * (1 + 1e-12))
        assert np.all(np.abs(tau - last) <= lim.tau_rate_max * cfg.controller.dt * (1 + 1e-12) + 1e-12)
        capped += bool(ctrl.report.status & CODES["WARN_ITER_LIMIT"])
        last = tau
    assert capped >= 1  # the budget of 3 is reached on the example's binding limits


def ref_gravity(cfg, q):
    """``g(q)``: the Pinocchio reference's RNEA at rest."""
    import numpy as np

    from mpci_codegen.check.reference import Reference
    from mpci_codegen.model.robot import robot_for

    return Reference(robot_for(cfg), cfg).rnea(q, np.zeros(len(q)), np.zeros(len(q)))
