"""Fixtures of the design stage's tests: the UR5's loop with the paper's gains, and the rule's proposal for it."""

import pytest

from mpci_codegen import design as G
from mpci_codegen.config import default_config


@pytest.fixture(scope="module")
def paper():
    """The UR5's loop with the paper's gains (mpci_codegen/configs/ur5.toml)."""
    return G.LoopGains.from_config(default_config())


@pytest.fixture(scope="module")
def proposal():
    """The rule for the UR5 setting: as fast as the paper's gains, alpha in [0.5, 1.5], margin 2."""
    cfg = default_config()
    ts = G.settling_time(G.LoopGains.from_config(cfg))
    return G.propose(G.GainSpec.for_config(cfg, settling_time=ts))
