"""``mpci-codegen simulate``: a configuration's generated laws on a named scenario and plant."""

import json

import numpy as np
import pytest
from helpers import ROOT, copy_generated
from mpci_codegen.sim.plant import MISMATCH
from mpci_codegen.sim.simulate import joint_errors, joint_move, joint_start, laws_for, mismatch_from, simulate

from mpci_codegen.cli import main as cli_main
from mpci_codegen.config import load_config
from mpci_codegen.control.posture import range_middle, rest_posture
from mpci_codegen.errors import ConfigError, JointLimitWarning
from mpci_codegen.model.robot import load_robot, robot_for

GEN3 = ROOT / "mpci_codegen" / "configs" / "gen3.toml"


def test_plants_by_name_or_from_a_toml_table(tmp_path):
    assert mismatch_from("mismatch") == ("mismatch", MISMATCH)
    table = tmp_path / "heavy.toml"
    table.write_text("[mismatch]\npayload_mass = 1.0\npayload_offset = [0.0, 0.0, 0.05]\ndamping = 0.2\n")
    name, m = mismatch_from(table)
    assert name == "heavy" and m.payload_mass == 1.0 and m.payload_offset == (0.0, 0.0, 0.05) and m.damping == 0.2
    bad = tmp_path / "bad.toml"
    bad.write_text("[mismatch]\nweight = 3\n")
    with pytest.raises(ConfigError, match=r"needs a \[mismatch\] table with keys among payload_mass"):
        mismatch_from(bad)
    with pytest.raises(ConfigError, match=r'^plant: must be "nominal", "mismatch" or a TOML file'):
        mismatch_from("heavy")


def test_the_joint_move_starts_in_the_middle_of_the_ranges():
    robot = load_robot(mjcf=ROOT / "mpci_codegen/configs/models/kinova_gen3/gen3.xml", frame="pinch_site")
    start = range_middle(robot)
    assert start[0] == 0.0 and start[1] == 0.0  # no limit; a symmetric range
    scen = joint_move(robot)
    np.testing.assert_allclose(scen.at(4.0) - scen.at(0.0), 0.3)


def test_the_paper_scenarios_need_a_ur_arm(tmp_path):
    with pytest.raises(ConfigError, match="scenario J is the paper's UR5 motion: it needs a UR arm, not 7 joints"):
        simulate(load_config(GEN3), "J", generated=tmp_path, out=None)
    with pytest.raises(ConfigError, match="must be one of joint, J, F"):
        simulate(load_config(GEN3), "K", generated=tmp_path, out=None)


@pytest.mark.slow
def test_the_command_on_an_mjcf_arm(tmp_path, capsys):
    out = tmp_path / "out"
    status = cli_main(
        ["simulate", "--config", str(GEN3), "--plant", "mismatch", "--duration", "1.0",
         "--generated", str(tmp_path / "gen"), "--out", str(out)]
    )  # fmt: skip
    assert status == 0
    printed = capsys.readouterr()
    assert "generating the C of gen3" in printed.err and "MPC-I: 0.5 s of 1.0 s" in printed.err
    assert printed.out.startswith("gen3, scenario joint, plant mismatch")
    data = json.loads((out / "simulate_gen3_joint_mismatch.json").read_text())
    assert set(data["laws"]) == {"MPC", "MPC-I"} and len(data["laws"]["MPC-I"]["final_error_deg"]) == 7
    assert (out / "simulate_gen3_joint_mismatch.png").stat().st_size > 0


UR5 = ROOT / "mpci_codegen" / "configs" / "ur5.toml"


@pytest.fixture
def ur5_folder(tmp_path, cache, monkeypatch):
    """A copy of the committed UR5 folder (``generated`` root), built into the session's private cache."""
    monkeypatch.setenv("MPCI_CACHE_DIR", str(cache))
    copy_generated(tmp_path / "gen")
    return tmp_path / "gen"


def test_the_laws_by_name_and_what_each_scenario_runs():
    cfg = load_config(UR5)
    assert laws_for(cfg, "joint") == ("joint_mpc", "joint_mpci")
    assert laws_for(cfg, "F") == ("task_nik",)
    assert laws_for(cfg, "J", ["joint_mpci_qp", "joint_mpc", "joint_mpci_qp"]) == ("joint_mpci_qp", "joint_mpc")
    joint = "give one of joint_mpc, joint_mpci, ct_pd, ct_pid, joint_impedance, joint_mpci_qp"
    with pytest.raises(
        ConfigError, match=rf"^law: 'task_nik_qp' is a task law, and scenario joint runs joint laws: {joint}$"
    ):
        laws_for(cfg, "joint", ["task_nik_qp"])
    with pytest.raises(ConfigError, match=rf"^law: 'rnea' is not a controller law: {joint}$"):
        laws_for(cfg, "joint", ["rnea"])
    with pytest.raises(ConfigError, match=r"^law: 'pid' is not a law: give one of task_nik, task_ik, task_nik_qp$"):
        laws_for(cfg, "F", ["pid"])
    gen3 = load_config(GEN3)
    with pytest.raises(
        ConfigError, match=r"^law: 'task_ik' is not in gen3's output.laws: give one of task_nik, task_nik_qp$"
    ):
        laws_for(gen3, "F", ["task_ik"])


def test_the_start_by_name_or_values():
    cfg = load_config(UR5)
    robot = robot_for(cfg)
    np.testing.assert_array_equal(joint_start(cfg, robot, "middle"), range_middle(robot))
    np.testing.assert_array_equal(joint_start(cfg, robot, "rest"), rest_posture(cfg, robot))
    np.testing.assert_array_equal(
        joint_start(cfg, robot, ["0", "-1.5", "1.5", "0", "0", "0.25"]), [0, -1.5, 1.5, 0, 0, 0.25]
    )
    names = "shoulder_pan_joint, shoulder_lift_joint, elbow_joint, wrist_1_joint, wrist_2_joint, wrist_3_joint"
    with pytest.raises(
        ConfigError, match=rf'^start: must be "rest", "middle" or 6 joint values \[rad\] \({names}\); got 2 values$'
    ):
        joint_start(cfg, robot, [0.1, 0.2])
    with pytest.raises(ConfigError, match=r"; got 'up'$"):
        joint_start(cfg, robot, "up")
    with pytest.raises(
        ConfigError, match=r"^scenario: --start and --amplitude move the joint scenario; scenario J is fixed$"
    ):
        simulate(cfg, "J", out=None, amplitude=0.1)


def test_the_start_and_amplitude_move_the_scenario_and_a_reference_out_of_range_is_noted(ur5_folder, capsys):
    start = [0.0, -1.5, 1.5, 0.0, 0.0, 6.2]  # wrist 3's range is ±2π: the move leaves it
    with pytest.warns(JointLimitWarning):
        status = cli_main(
            ["simulate", "--config", str(UR5), "--law", "joint_mpci", "--start", *map(str, start), "--amplitude", "0.2",
             "--duration", "3", "--generated", str(ur5_folder), "--out", str(ur5_folder / "out")]
        )  # fmt: skip
    assert status == 0
    printed = capsys.readouterr()
    note = (
        "note: the reference of joint 6 (wrist_3_joint) spans [6.2, 6.379] rad, outside its range [-6.283, 6.283] rad: "
        "expect joint-limit warnings"
    )
    assert note in printed.err.splitlines()[0] and note in printed.out  # said before running, and in the summary
    data = json.loads((ur5_folder / "out" / "simulate_ur5_joint_nominal.json").read_text())
    assert data["start"] == start and set(data["laws"]) == {"MPC-I"}
    m = data["laws"]["MPC-I"]
    assert m["joint_limit_periods"] > 0 and m["outside_joints"] == [6] and m["periods"] == 120
    assert f"joint-limit warnings {m['joint_limit_periods']} (joint 6)" in printed.out


def test_the_static_torque_is_checked_on_the_plant_that_runs_too():
    from mpci_codegen.sim.plant import MISMATCH, Plant
    from mpci_codegen.sim.simulate import _scenario, demands

    from mpci_codegen.model.robot import robot_for

    # the model holds the pose within 62 N·m; the mismatch plant's payload and heavier links do not
    cfg = load_config(UR5).replace(safety={"torque_limit": (150.0, 62.0, 150.0, 28.0, 28.0, 28.0)})
    robot = robot_for(cfg)
    scenario = _scenario(cfg, robot, "joint", None, None)
    assert demands(cfg, robot, scenario, 8.0) == demands(cfg, robot, scenario, 8.0, Plant(robot)) == []
    assert demands(cfg, robot, scenario, 8.0, Plant(robot, MISMATCH)) == [
        "the static torque of joint 2 (shoulder_lift_joint) is 59.17 N·m at the start (69.1 N·m on this plant) "
        "and 54.35 N·m at the end (63.12 N·m on this plant), above its torque limit 62 N·m: the controller will "
        "clamp it and the arm cannot hold the pose"
    ]


def test_a_torque_limit_below_the_static_torque_is_noted_and_its_clamps_counted(tmp_path, cache, monkeypatch):
    monkeypatch.setenv("MPCI_CACHE_DIR", str(cache))
    cfg = load_config(UR5).replace(
        safety={"torque_limit": (150.0, 20.0, 150.0, 28.0, 28.0, 28.0)},
        output={"laws": ("rnea", "joint_mpc", "joint_mpci"), "prefix": "mpci_weak"},
    )
    result = simulate(cfg, generated=tmp_path, out=None, duration=1.0, laws=["joint_mpci"])
    assert result.notes[0] == (
        "the static torque of joint 2 (shoulder_lift_joint) is 59.17 N·m at the start and 54.35 N·m at the end, "
        "above its torque limit 20 N·m: the controller will clamp it and the arm cannot hold the pose"
    )
    m = result.metrics["MPC-I"]
    assert m["clamped_periods"] == result.traces["MPC-I"].clamped > 30 and m["clamped_joints"] == [2]
    assert m["plant_clipped_periods"] == 0  # the plant's own limit is the URDF's 150 N·m
    summary = result.summary()
    assert "note: the static torque of joint 2" in summary
    assert f"controller clamped {m['clamped_periods']} of 40 periods (joint 2)" in summary
    # the largest error during the run, not only the final, with where and when
    err = np.abs(joint_errors(result.traces["MPC-I"], joint_move(robot_for(cfg))))
    k, j = np.unravel_index(err.argmax(), err.shape)
    assert m["max_error_deg"] == err.max() > np.abs(m["final_error_deg"]).max()
    assert (m["max_error_joint"], m["max_error_t_s"]) == (j + 1, result.traces["MPC-I"].t[k])
    assert f"largest during the run {err.max():.4g} deg (joint {j + 1}, " in summary


def test_the_constrained_law_keeps_the_speed_limit_the_unconstrained_exceeds(ur5_folder, capsys):
    status = cli_main(
        ["simulate", "--config", str(UR5), "--law", "joint_mpci", "--law", "joint_mpci_qp", "--v-max", "0.5",
         "--amplitude", "1.5", "--duration", "2.5", "--generated", str(ur5_folder), "--out", str(ur5_folder / "out")]
    )  # fmt: skip
    assert status == 0
    data = json.loads((ur5_folder / "out" / "simulate_ur5_joint_nominal.json").read_text())
    assert max(data["laws"]["MPC-I QP"]["max_speed_rad_s"]) <= 0.5 * 1.01
    assert max(data["laws"]["MPC-I"]["max_speed_rad_s"]) > 0.6  # the move asks 0.70 rad/s at 2 s
    assert data["plan_limits"]["v_max"] == [0.5] * 6 and data["plan_limits"]["a_max"] == [None] * 6
    assert "MPC-I QP     final error" in capsys.readouterr().out


def test_the_speed_limit_must_be_positive(ur5_folder, capsys):
    argv = ["simulate", "--config", str(UR5), "--law", "joint_mpci_qp", "--v-max", "0", "--generated", str(ur5_folder)]
    assert cli_main(argv) == 2
    assert (
        capsys.readouterr().err == "mpci-codegen: error: limits: v_max of joint 1 is 0: it must be > 0 (inf for none)\n"
    )
