"""``mpci-codegen simulate``: a configuration's generated laws on a named scenario and plant."""

import json

import numpy as np
import pytest
from helpers import ROOT
from mpci_codegen.sim.plant import MISMATCH
from mpci_codegen.sim.simulate import joint_move, mismatch_from, simulate

from mpci_codegen.cli import main as cli_main
from mpci_codegen.config import load_config
from mpci_codegen.control.posture import range_middle
from mpci_codegen.errors import ConfigError
from mpci_codegen.model.robot import load_robot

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
