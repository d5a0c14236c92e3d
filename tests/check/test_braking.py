"""The braking rows in the C (``[limits] braking``): they bind where the horizon cannot see the stop, as the reference's do.

At ``v_max`` 2° short of a reference that has stopped, braking at ``a_max`` takes 3.9°: the
plan of a build with the rows brakes fully now, the default build's later. Both against the
NumPy reference, and the active rows where ``docs/c-api.md`` numbers them.
"""

import numpy as np
import pytest

from mpci_codegen.check.plan_reference import ConstrainedReference
from mpci_codegen.check.reference import Reference
from mpci_codegen.laws import RULE_STATE
from mpci_codegen.runtime.constrained import ConstrainedLaw

START = np.array([0.3, -1.8, 1.9, -1.2, -1.4, 0.5])  # rad
V_MAX, A_MAX = 0.9, 6.0  # rad/s, rad/s²


def _step(lib, cref):
    law = ConstrainedLaw(lib, "joint_mpci_qp")
    n, p, m = 6, law.p, law.m
    lim = law.default_limits.as_array().copy()
    lim[:, 2], lim[:, 3] = V_MAX, A_MAX
    dq = np.zeros(n)
    dq[2] = V_MAX
    preview = np.repeat(START[:, None], p, axis=1)
    preview[2] += np.radians(2.0)  # the reference has stopped 2° ahead of joint 2
    z, rule = np.zeros(n), np.zeros((n, len(RULE_STATE)))
    ident, warm = np.zeros(law.entry.arg("ident").shape(n, p, m)[0]), np.zeros(law.entry.arg("warm").shape(n, p, m)[0])
    got = law(START, dq, START, preview, z, rule, ident, warm, lim)
    want = cref.joint_mpci_qp(START, dq, START, preview, z, rule, ident, warm, lim)
    return got, want, (p, m)


@pytest.mark.slow  # over a second: the full suite runs it, the one-minute loop does not
def test_the_c_brakes_where_its_braking_rows_bind(lib_identify, identify_cfg, ur5):
    got, want, (p, m) = _step(lib_identify, ConstrainedReference(Reference(ur5, identify_cfg)))
    assert got.w_plan[2, 0] == pytest.approx(-A_MAX, abs=1e-9)  # full braking now
    np.testing.assert_allclose(got.w_plan, want[4], atol=1e-9)
    np.testing.assert_allclose(got.tau, want[0], atol=1e-9)
    rows = 3 * p + 2 * m  # joint j's rows at j (3p + 2m) + i; its braking rows at 2p + 2m .. 3p + 2m - 1
    braking = got.warm_next[2 * rows + 2 * p + 2 * m : 3 * rows]
    assert np.any(braking > 0)  # a braking row of joint 2 is active, at its upper bound
    assert not np.any(got.warm_next[: 2 * rows]) and not np.any(got.warm_next[3 * rows : 6 * rows])


def test_the_default_build_has_no_braking_rows(lib, cfg, ur5):
    assert cfg.limits.braking is False
    got, want, (p, m) = _step(lib, ConstrainedReference(Reference(ur5, cfg)))
    assert got.w_plan[2, 0] > -A_MAX + 0.1  # it brakes later
    np.testing.assert_allclose(got.w_plan, want[4], atol=1e-9)
    rows = 3 * p + 2 * m
    assert not np.any(got.warm_next[[j * rows + 2 * p + 2 * m + i for j in range(6) for i in range(p)]])
