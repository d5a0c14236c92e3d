"""The constrained laws' worst step (mpci_codegen.check.worst_case): the search and its count on the target."""

import numpy as np
import pytest
from helpers import GENERATED

from mpci_codegen.check import cycles, firmware, worst_case
from mpci_codegen.check.limit_draws import DRAWS
from mpci_codegen.limits import check_limits
from mpci_codegen.runtime.constrained import ConstrainedLaw


@pytest.fixture(scope="module")
def found(lib, ref):
    return worst_case.search(lib, ref, "joint_mpci_qp", draws=2 * len(DRAWS), seed=3)


def test_the_adversarial_limits_are_limits_the_laws_take_and_the_state_is_past_them(ref):
    rng = np.random.default_rng(0)
    pool = {"q": rng.uniform(-np.pi, np.pi, ref.n)}
    lim = worst_case.adversarial_limits(ref, pool, rng)
    check_limits(lim, ref.n)  # raises on a limit the C would refuse
    assert np.all(np.isfinite(lim)) and np.any(pool["q"] < lim[:, 0])
    assert np.all(lim[:, 4] < ref.robot.effort_limit)


def test_the_search_counts_every_draw_and_keeps_the_worst(found, lib):
    assert found["draws"] == sum(k["draws"] for k in found["kinds"].values()) == 2 * len(DRAWS)
    assert set(found["kinds"]) == {*DRAWS, worst_case.ADVERSARIAL}
    worst = found["worst"]
    assert len(worst) == worst_case.KEPT and worst[0]["iterations"] == found["all"]["largest"]
    assert [w["iterations"] for w in worst] == sorted((w["iterations"] for w in worst), reverse=True)
    assert found["all"]["largest"] <= found["budget"]
    again = ConstrainedLaw(lib, "joint_mpci_qp")(*(np.asarray(a) for a in _shaped(lib, worst[0]["inputs"])))
    assert again.iterations == worst[0]["iterations"]  # the kept inputs are the draw


def _shaped(lib, inputs):
    sig = lib.metadata["laws"]["joint_mpci_qp"]["inputs"]
    return [np.reshape(v, a["shape"], order="F").squeeze(axis=1) if a["shape"][1] == 1 else
            np.reshape(v, a["shape"], order="F") for a, v in zip(sig, inputs, strict=True)]  # fmt: skip


@pytest.mark.qemu
@pytest.mark.slow
def test_the_target_counts_the_worst_draw_and_iterates_as_the_host(found, tmp_path):
    missing = firmware.tools_missing()
    if missing:
        pytest.skip(f"firmware tools missing: {', '.join(missing)} (.ci/run installs them)")
    worst = found["worst"][0]
    [(instructions, iterations)] = cycles.count_calls(GENERATED / "ur5", "joint_mpci_qp", [worst["inputs"]], tmp_path)
    assert iterations == worst["iterations"]
    assert 1000 * iterations < instructions < 100_000 * max(iterations, 1)  # thousands per iteration, as the fit
