"""The recipe of docs/new-arm.md on arms nobody tuned (experiments/recipe.py): the shipped files are its output."""

import pytest
from mpci_codegen.experiments.recipe import RECIPE_ARMS, config_path, recipe_gains, run_arm, within_target

from mpci_codegen.config import load_config


@pytest.mark.slow
@pytest.mark.parametrize("name", RECIPE_ARMS)
def test_the_shipped_gains_are_the_rules_fastest_proposal_as_pasted(name):
    # over a second: the full suite runs it, the one-minute loop does not
    cfg = load_config(config_path(name))
    gains = recipe_gains(cfg)
    assert {k: list(getattr(cfg.controller, k)) for k in gains["pasted"]} == gains["pasted"]
    assert gains["alpha"][1] == 1.0 and 0.1 < gains["alpha"][0] < 1.0  # heavier than the model: alpha <= 1


@pytest.mark.slow
def test_tiagos_arm_from_the_recipe_meets_the_target(tmp_path):
    # over a second: the full suite runs it, the one-minute loop does not (about 20 s)
    arm = run_arm("tiago_arm", tmp_path, samples=50, log=lambda line: None)
    assert arm["verify"]["passed"] and arm["gains"]["file_is_the_proposal"]
    assert within_target(arm)  # MPC-I <= 0.05 deg on both plants, >= 10x below MPC on the mismatch plant
    for plant in ("nominal", "mismatch"):
        for law in arm["joint"][plant]["laws"].values():
            assert law["clamped"] == law["limit_warnings"] == law["plant_clipped"] == 0
    # the paper's UR5 gains, the recipe's starting point, leave the mismatch plant degrees off
    assert arm["paper_gains"]["laws"]["MPC-I"]["final_deg"] > 1.0
