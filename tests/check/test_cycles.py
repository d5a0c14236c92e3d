"""Instructions per step under QEMU -icount (mpci_codegen.check.cycles): the calibration and the counts are sound."""

import pytest
from helpers import GENERATED

from mpci_codegen.check import cycles, firmware

pytestmark = [pytest.mark.qemu, pytest.mark.slow]


@pytest.fixture(scope="module")
def counted(tmp_path_factory):
    missing = firmware.tools_missing()
    if missing:
        pytest.skip(f"firmware tools missing: {', '.join(missing)} (.ci/run installs them)")
    return cycles.measure(GENERATED / "ur5", tmp_path_factory.mktemp("cycles"))


def test_the_timer_counts_instructions_in_packets_of_forty(counted):
    """The board's 25 MHz SysTick under one instruction per virtual nanosecond: 40 per tick, calibrated, not assumed."""
    assert counted["instructions_per_tick"] == pytest.approx(40.0, rel=2e-3)


def test_every_stateful_law_is_counted_and_the_constrained_grow_with_their_iterations(counted):
    laws = counted["laws"]
    assert set(laws) >= {"joint_mpc", "joint_mpci", "task_nik", "task_ik", "ct_pd", "joint_mpci_qp", "task_nik_qp"}
    assert 500 < laws["joint_mpc"]["median"] < laws["task_nik"]["median"] < laws["task_ik"]["median"]
    for name in ("joint_mpci_qp", "task_nik_qp"):
        e = laws[name]
        assert e["per_iteration"] > 1000 and e["at_budget"] > e["largest"]
        assert e["at_budget"] == pytest.approx(
            e["largest"] + e["per_iteration"] * (500 - max(e["iterations"])), rel=0.5
        )
