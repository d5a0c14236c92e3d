"""No stale C: a generated folder carries its configuration's digest, and nothing runs another's.

``simulate`` generates a configuration's C where it is missing and never reuses, nor overwrites,
a folder of another configuration (it uses ``<cfg.name>-<digest>`` beside it); verify and the
task line, which take the folder that is there, refuse a stale one with the message asserted here.
"""

import json
import re
import shutil

import pytest
from helpers import GENERATED
from mpci_codegen.sim.simulate import main as simulate_main
from mpci_codegen.sim.simulate import simulate
from mpci_codegen.sim.task_line import main as line_main

from mpci_codegen.check.verify import verify_folder
from mpci_codegen.config import default_config, load_config
from mpci_codegen.digest import GENERATOR, config_digest
from mpci_codegen.errors import StaleGeneratedError
from mpci_codegen.runtime.metadata import check_fresh, config_changes, folder_digest, folder_for, load_metadata

REMEDY = "('mpci-codegen codegen --config FILE --out {out}'), or give the configuration it was generated from"


def _stale(folder, cause) -> str:
    """The exact message of a stale folder (anchored, escaped for ``pytest.raises(match=...)``)."""
    text = f"{folder} was generated {cause}: generate it again from this configuration " + REMEDY.format(
        out=folder.parent
    )
    return "^" + re.escape(text) + "$"


def _toml(path, k_i: float):
    """A UR5 configuration of the joint laws alone, ``k_i`` on every step; the folder is ``ur5`` as the default's."""
    path.write_text(
        f'[robot]\nname = "ur5"\nframe = "tool0"\n\n[controller]\nk_i = {[k_i] * 5}\n\n'
        '[output]\nlaws = ["joint_mpc", "joint_mpci"]\n',
        encoding="utf-8",
    )
    return path


def test_the_digest_is_of_the_configuration_and_the_generator():
    cfg = default_config()
    digest = config_digest(cfg.to_dict())
    assert re.fullmatch(r"[0-9a-f]{64}", digest) and digest == config_digest(default_config().to_dict())
    other = cfg.replace(controller={"k_i": [0.03] * 5})
    assert config_digest(other.to_dict()) != digest
    assert config_digest(cfg.to_dict(), "mpci-codegen 99.0") != digest
    # the committed folder holds the default configuration (digested from its config if it has no config_digest)
    assert folder_digest(load_metadata(GENERATED / "ur5")) == digest
    assert config_changes(load_metadata(GENERATED / "ur5")["config"], other.to_dict()) == ["controller.k_i"]


def test_verify_refuses_a_folder_of_another_configuration():
    folder = GENERATED / "ur5"
    cfg = default_config().replace(controller={"k_i": [0.03] * 5}, task={"damping": 1e-3})
    cause = "from another configuration (controller.k_i, task.damping differ)"
    with pytest.raises(StaleGeneratedError, match=_stale(folder, cause)) as info:
        verify_folder(cfg, GENERATED, samples=1)
    assert info.value.changes == ["controller.k_i", "task.damping"] and info.value.folder == folder
    assert check_fresh(folder, default_config())["config"] == default_config().to_dict()


def test_another_generator_is_stale_too(tmp_path):
    folder = tmp_path / "ur5"
    folder.mkdir()
    meta = load_metadata(GENERATED / "ur5")
    meta.pop("config_digest", None)
    meta["generator"] = "mpci-codegen 0.0.1"
    (folder / "mpci_ur5.json").write_text(json.dumps(meta), encoding="utf-8")
    cause = f"by another generator (mpci-codegen 0.0.1; this is {GENERATOR})"
    with pytest.raises(StaleGeneratedError, match=_stale(folder, cause)):
        check_fresh(folder, default_config())


def test_the_task_line_refuses_a_folder_of_another_configuration(tmp_path, capsys):
    config = _toml(tmp_path / "slow_ki.toml", 0.0)
    with pytest.raises(SystemExit) as exit_:
        line_main(["--config", str(config), "--generated", str(GENERATED / "ur5")])
    assert exit_.value.code == 2
    cause = "from another configuration (controller.k_i, output.laws differ)"
    assert re.search(_stale(GENERATED / "ur5", cause)[1:], capsys.readouterr().err.strip())


def test_a_folder_of_another_configuration_is_passed_over(tmp_path):
    shutil.copytree(GENERATED / "ur5", tmp_path / "ur5")
    cfg = load_config(_toml(tmp_path / "mine.toml", 0.03))
    folder, fresh, why = folder_for(tmp_path, cfg)
    assert folder == tmp_path / f"ur5-{config_digest(cfg.to_dict())[:8]}" and not fresh
    assert why == f"{tmp_path / 'ur5'} was generated from another configuration (controller.k_i, output.laws differ)"
    assert folder_for(tmp_path, default_config()) == (tmp_path / "ur5", True, "")
    assert folder_for(tmp_path / "empty", cfg) == (tmp_path / "empty" / "ur5", False, "")


@pytest.mark.slow
def test_an_edited_configuration_runs_its_own_c_beside_the_other(tmp_path, capsys):
    gen, out = tmp_path / "gen", tmp_path / "out"
    config = _toml(tmp_path / "arm.toml", 0.003)

    def run():
        argv = ["--config", str(config), "--duration", "0.5", "--generated", str(gen), "--out", str(out)]
        assert simulate_main(argv) == 0
        return capsys.readouterr().err

    assert f"generating the C of ur5 into {gen / 'ur5'}" in run()
    first = (gen / "ur5" / "mpci_ur5.json").read_bytes()
    assert "generating" not in run()  # the same configuration: its folder reused
    _toml(config, 0.03)  # the user edits the file: k_i ten times larger
    edited = load_config(config)
    side = gen / f"ur5-{config_digest(edited.to_dict())[:8]}"
    assert (
        f"{gen / 'ur5'} was generated from another configuration (controller.k_i differs): "
        f"generating the C of ur5 into {side}"
    ) in run()
    assert (gen / "ur5" / "mpci_ur5.json").read_bytes() == first  # the other configuration's C untouched
    assert load_metadata(side)["config_digest"] == config_digest(edited.to_dict())
    assert json.loads(first)["config_digest"] == config_digest(load_config(_toml(tmp_path / "a.toml", 0.003)).to_dict())
    old = json.loads((out / "simulate_ur5_joint_nominal.json").read_text())
    new = json.loads((out / f"simulate_{side.name}_joint_nominal.json").read_text())
    assert old["config"] == "ur5" and new["config"] == side.name
    assert new["laws"]["MPC-I"]["final_error_deg"] != old["laws"]["MPC-I"]["final_error_deg"]
    assert new["laws"]["MPC"]["final_error_deg"] == old["laws"]["MPC"]["final_error_deg"]  # k_i is MPC-I's alone
    assert f"using this configuration's C in {side}" in run()  # the edited file again: no generation


@pytest.mark.slow
def test_two_configurations_of_one_robot_side_by_side(tmp_path):
    cfgs = [load_config(_toml(tmp_path / f"{name}.toml", k_i)) for name, k_i in (("a", 0.003), ("b", 0.03))]
    results = [simulate(cfg, generated=tmp_path, out=tmp_path / "out", duration=0.5) for cfg in cfgs]
    folders = [tmp_path / "ur5", tmp_path / f"ur5-{config_digest(cfgs[1].to_dict())[:8]}"]
    for cfg, folder, result in zip(cfgs, folders, results, strict=True):
        assert check_fresh(folder, cfg)["config_digest"] == config_digest(cfg.to_dict())
        assert result.files[0] == tmp_path / "out" / f"simulate_{folder.name}_joint_nominal.json"
    again = simulate(cfgs[0], generated=tmp_path, out=None, duration=0.5)  # a's folder is still a's
    a, b = (r.metrics["MPC-I"]["final_error_deg"] for r in results)
    assert a != b and again.metrics["MPC-I"]["final_error_deg"] == a


def test_a_robot_file_edited_in_place_makes_its_folder_stale(tmp_path):
    from mpci_codegen.model_files import file_sha256, robots_dir

    urdf = tmp_path / "ur5.urdf"
    shutil.copy(robots_dir() / "ur_description/urdf/ur5_robot.urdf", urdf)
    config = tmp_path / "arm.toml"
    config.write_text('[robot]\nurdf = "ur5.urdf"\nframe = "tool0"\n', encoding="utf-8")
    cfg = load_config(config)
    folder = tmp_path / "gen" / "ur5"
    folder.mkdir(parents=True)
    meta = load_metadata(GENERATED / "ur5")  # as the emit stage writes it for this configuration
    meta.update(config=cfg.to_dict(), config_digest=config_digest(cfg.to_dict()))
    meta["robot"]["source"] = f"ur5.urdf (sha256 {file_sha256(urdf)})"
    (folder / "mpci_ur5.json").write_text(json.dumps(meta), encoding="utf-8")
    assert check_fresh(folder, cfg) == meta
    urdf.write_text(urdf.read_text(encoding="utf-8").replace('effort="150.0"', 'effort="140.0"', 1), encoding="utf-8")
    cause = "from another configuration (robot.urdf (the file's contents) differs)"
    with pytest.raises(StaleGeneratedError, match=_stale(folder, cause)):
        check_fresh(folder, load_config(config))
