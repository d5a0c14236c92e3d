"""The table of every arm (experiments/arms.py): its configurations, the gains it picks, one arm end to end."""

import pytest
from mpci_codegen.experiments import arms

from mpci_codegen.model.robot import load_robot


def test_every_arm_gets_the_laws_that_apply():
    assert "task_ik" in arms.arm_config("ur3").output.laws
    for name in ("panda", "gen3", "so101"):
        cfg = arms.arm_config(name)
        assert "task_ik" not in cfg.output.laws and "task_nik" in cfg.output.laws and "joint_mpci_qp" in cfg.output.laws


def test_the_mismatch_makes_the_model_lighter_than_the_plant():
    lo, hi = arms.alpha_range(load_robot("ur3"))
    assert 0.1 < lo < 0.9 and hi == 1.0  # links x1.1 and a payload: every joint is heavier than modelled


@pytest.mark.slow  # over a second: the full suite runs it, the one-minute loop does not
def test_the_rule_reaches_a_settling_time_for_a_light_arm():
    robot = load_robot("ur3")
    chosen = arms.rule_gains(arms.arm_config("ur3"), robot)
    assert chosen["settling_time"] in arms.SETTLING_TIMES
    assert len(chosen["weights"]["gamma_theta"]) == 5 and chosen["alpha"][0] < 1.0


@pytest.mark.slow
def test_the_ur5_row(tmp_path):
    row = arms.run_arm("ur5", tmp_path, samples=20, log=lambda message: None)
    assert row["verify"]["passed"] and row["gains"] == "paper"
    mismatch = row["joint"]["mismatch"]
    assert mismatch["MPC-I"] < arms.TARGET_MPCI_DEG and mismatch["MPC"] / mismatch["MPC-I"] >= arms.TARGET_RATIO
    assert row["line"]["nominal"]["final_mm"] < 0.1


def test_an_arm_of_periods_runs_at_its_own_period_and_the_table_says_so():
    assert arms.arm_config("z1").controller.dt == arms.PERIODS["z1"] != arms.DEFAULT_DT
    assert arms.arm_config("ur10").controller.dt == arms.DEFAULT_DT
    row = {"n": 6, "source": "urdf", "locked": [], "gains": "rule", "dt": 0.01, "verify": {"passed": True}}
    row["rule"] = {"settling_time": 0.1, "alpha": [0.6, 1.0]}
    row["joint"] = {p: {"MPC": 0.05, "MPC-I": 0.0004} for p in ("nominal", "mismatch")}
    text = arms.table({"arms": {"z1": row, "ur10": {**row, "dt": arms.DEFAULT_DT}}})
    rows = {line.split(" | ")[0][2:]: line for line in text.splitlines()}
    z1, ur10 = rows["z1"], rows["ur10"]
    assert "Δt 10 ms" in z1 and "Δt" not in ur10 and z1.endswith("| 125 | yes |")
