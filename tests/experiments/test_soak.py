"""A short soak in the test suite (80 s: four passes of the F on the noisy mismatch plant); ``make soak`` runs 30 min."""

import numpy as np
import pytest
from mpci_codegen.experiments.paper import Setup
from mpci_codegen.experiments.soak import rerun_digest, soak

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def runs():
    return soak(Setup(), 80.0), rerun_digest(80.0)


def test_soak_stays_finite_and_does_not_drift(runs):
    result, _ = runs
    assert result.passes == 4 and result.finite
    early = max(result.position_max[:2].max(), 1e-4)  # the first forward and backward passes
    assert np.all(result.position_max[2:] <= 1.1 * early)
    assert np.all(result.rotation_max[2:] <= 1.1 * result.rotation_max[:2].max())
    assert np.all(result.z_max[2:] <= 1.1 * result.z_max[:2].max())  # the integral does not wind up


def test_soak_rerun_is_bitwise_identical(runs):
    """The same 80 s in a new Python process (the C library loaded anew, MuJoCo and the noise reseeded)."""
    first, digest = runs
    assert len(digest) == 64 and first.digest == digest
