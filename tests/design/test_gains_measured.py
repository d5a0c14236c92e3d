"""``mpci-codegen gains`` measures the arm's mass error factor range on a plant when none is given (docs/gains.md)."""

import pytest
from mpci_codegen.experiments.arms import MARGIN
from mpci_codegen.sim.alpha import alpha_range, describe
from mpci_codegen.sim.plant import MISMATCH, NOMINAL

from mpci_codegen.cli import main
from mpci_codegen.model.robot import load_robot

#: ``mpci-codegen gains --alpha-min 0.5 --alpha-max 1.5`` on the UR5 before the range was measured.
EXPLICIT_UR5 = [
    "asked: settling (2 %) <= 1.525 s at alpha = 1; alpha in [0.5, 1.5] with margin 2: stable for alpha in [0.25, 3]",
    "paste into [controller]:",
    "gamma_theta = [150.0, 120.0, 90.0, 60.0, 30.0]",
    "gamma_w = [0.511, 0.408, 0.306, 0.204, 0.102]",
    "k_i = [0.00673, 0.00673, 0.00673, 0.00673, 0.00673]",
]


def _gains(capsys, tmp_path, robot: str, *extra: str) -> list[str]:
    path = tmp_path / f"{robot}.toml"
    path.write_text(f'[robot]\nname = "{robot}"\n')
    assert main(["gains", "--config", str(path), *extra]) == 0
    return capsys.readouterr().out.splitlines()


def _measured(lines: list[str]) -> str:
    found = [line for line in lines if line.startswith("alpha measured on ")]
    assert len(found) == 1, lines
    return found[0]


def _proposal(lines: list[str]) -> list[str]:
    """The lines from ``asked:`` on: the specification, the proposed gains' analysis and their TOML."""
    return lines[next(i for i, line in enumerate(lines) if line.startswith("asked: ")) :]


def test_the_plant_is_described_from_its_fields():
    text = describe(MISMATCH)
    assert text == (
        "a 0.5 kg payload at [0.0, 0.0, 0.05] m in the flange frame, link masses and inertias x1.1, "
        "viscous damping 0.5 N·m·s/rad"
    )
    assert describe(NOMINAL) == "the model itself"


@pytest.mark.slow  # three arms through MuJoCo and the rule, about 6 s
def test_each_arm_gets_its_own_measured_range_and_proposal(capsys, tmp_path):
    ur5, panda, ur3 = (_gains(capsys, tmp_path, name) for name in ("ur5", "panda", "ur3"))
    for name, lines in (("ur5", ur5), ("panda", panda), ("ur3", ur3)):
        lo, hi = alpha_range(load_robot(name))
        assert _measured(lines) == (
            f"alpha measured on the standard mismatch plant ({describe(MISMATCH)}) along the joint move: "
            f"[{lo:.3g}, {hi:.3g}], margin {MARGIN:g} (--alpha-min A --alpha-max B to give your own)"
        )
        assert f"alpha in [{lo:g}, {hi:g}] with margin {MARGIN:g}" in _proposal(lines)[0]
    assert len({_measured(lines) for lines in (ur5, panda, ur3)}) == 3
    assert _proposal(ur5) != _proposal(panda)  # asked for another range, analysed at its own alpha_min
    # The pasted weights: the UR5's and the Panda's ranges ([0.831, 1], [0.552, 1]) are both within
    # what the rule's largest integral allows, so they coincide; the UR3's (0.264) bounds the integral.
    assert ur5[-3:] == panda[-3:] and ur3[-1] != ur5[-1]


@pytest.mark.slow  # the rule twice and MuJoCo once, about 3 s
def test_a_given_range_is_not_measured_and_a_plant_file_is(capsys, tmp_path):
    lines = _gains(capsys, tmp_path, "ur5", "--alpha-min", "0.5", "--alpha-max", "1.5")
    assert not any(line.startswith("alpha measured") for line in lines)
    assert lines[-4:] == EXPLICIT_UR5[1:] and EXPLICIT_UR5[0] in lines
    plant = tmp_path / "heavy.toml"
    plant.write_text("[mismatch]\npayload_mass = 2.0\nmass_scale = 1.2\n")
    lines = _gains(capsys, tmp_path, "ur5", "--plant", str(plant), "--margin", "1.5")
    assert _measured(lines).startswith(
        "alpha measured on the plant heavy (a 2 kg payload at [0.0, 0.0, 0.0] m in the flange frame, "
        "link masses and inertias x1.2) along the joint move: ["
    )
    assert ", margin" not in _measured(lines)  # the margin given, not MARGIN
    assert "with margin 1.5:" in _proposal(lines)[0]


def test_a_plant_with_a_given_range_is_refused(capsys):
    assert main(["gains", "--plant", "mismatch", "--alpha-min", "0.5"]) == 2
    assert capsys.readouterr().err == (
        "mpci-codegen: error: plant: --plant measures the mass error factor range, --alpha-min/--alpha-max "
        "give it: give one or the other\n"
    )
