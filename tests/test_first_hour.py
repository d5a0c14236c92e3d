"""What a new user meets in the first hour: defaults that fit any arm, and messages that say what to do."""

from dataclasses import fields
from pathlib import Path

import pytest

from mpci_codegen.cli import main
from mpci_codegen.config import SECTIONS, ControllerConfig, default_config, load_config
from mpci_codegen.errors import ConfigError, FrameNotFoundError
from mpci_codegen.laws import law_names

SHIPPED = tuple(sorted(p.stem for p in (Path(__file__).parent.parent / "mpci_codegen" / "configs").glob("*.toml")))


def test_the_default_laws_leave_out_the_ur_familys_ik(tmp_path):
    left_out = ("task_ik", "gravity", "ct_pd", "ct_pid", "joint_impedance")  # and the baselines, listed to compare
    assert ControllerConfig().output.laws == tuple(law for law in law_names() if law not in left_out)
    path = tmp_path / "panda.toml"
    path.write_text('[robot]\nname = "panda"\n')
    assert "task_ik" not in load_config(path).output.laws and "task_nik_qp" in load_config(path).output.laws
    assert "task_ik" in default_config().output.laws  # the shipped UR files list it


@pytest.mark.parametrize("name", SHIPPED)
def test_the_shipped_files_list_their_laws(name):
    from importlib import resources

    text = (resources.files("mpci_codegen.configs") / f"{name}.toml").read_text(encoding="utf-8")
    assert "\nlaws = [" in text  # so the default of output.laws does not change what they emit


def test_a_bad_law_is_named_with_a_close_match():
    with pytest.raises(ConfigError) as exc:
        default_config().replace(output={"laws": ["rnea", "joint_mpi"]})
    assert str(exc.value) == (
        "output.laws: 'joint_mpi' is not a law (did you mean 'joint_mpci'?): the laws are rnea, fk, dynamics, "
        "gravity, nik_preview, joint_mpc, joint_mpci, task_nik, task_ik, ident_terms, ct_pd, ct_pid, "
        "joint_impedance, "
        "joint_mpci_qp, task_nik_qp"
    )


def test_a_missing_frame_names_the_nearest():
    from mpci_codegen.model.robot import load_robot

    with pytest.raises(FrameNotFoundError) as exc:
        load_robot("ur5", frame="wrist3_link")
    assert str(exc.value) == (
        "robot 'ur5' has no frame 'wrist3_link'; the nearest of its 22 frames: 'wrist_3_link', 'wrist_2_link', "
        "'wrist_1_link', 'wrist_3_joint', 'wrist_2_joint'"
    )


def test_codegen_says_which_joints_it_locked(tmp_path, capsys):
    path = tmp_path / "z1.toml"
    path.write_text('[robot]\nname = "z1"\n[output]\nlaws = ["rnea"]\n')
    assert main(["codegen", "--config", str(path), "--out", str(tmp_path)]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[1:] == [
        "operations (CasADi laws): rnea 726",
        "locked jointGripper: does not move the end-effector frame 'gripperStator'",
    ]


def test_simulate_takes_the_shipped_ur5_without_config(tmp_path, capsys):
    assert main(["simulate", "--scenario", "K", "--generated", str(tmp_path)]) == 2  # no --config needed
    assert capsys.readouterr().err == "mpci-codegen: error: scenario: must be one of joint, J, F; got 'K'\n"


def test_the_keys_table_has_every_key():
    from mpci_codegen.docs_tables import config_keys_table

    table = config_keys_table()
    for name, cls in SECTIONS.items():
        for f in fields(cls):
            assert f"`{name}.{f.name}`" in table
    assert "| `limits.max_iter` | — | the solver's iterations per step" in table
