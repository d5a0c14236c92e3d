"""The generic stateful controller drives every stateful law of the registry like its own class."""

import numpy as np
import pytest

from mpci_codegen.check.verify import sample
from mpci_codegen.laws import LAWS, stateful_laws
from mpci_codegen.runtime.stateful import _CLASSES, StatefulController

# the CasADi laws' stateful API (the constrained laws': tests/emit/test_qp.py, tests/sim/test_constrained_c.py)
STATEFUL_LAWS = [law for law in stateful_laws() if LAWS[law].kind == "casadi" and law in _CLASSES]  # with a class


@pytest.mark.parametrize("law", STATEFUL_LAWS)
def test_generic_controller_equals_the_law_class(lib, ref, law):
    rng = np.random.default_rng(7)
    generic, own = StatefulController(lib, law), _CLASSES[law](lib)
    names = [a.name for a in LAWS[law].user_inputs]
    for _ in range(5):
        args = dict(zip(LAWS[law].names_in, sample(law, ref, rng), strict=True))
        inputs = [args[name] for name in names]
        a, b = generic.step(*inputs), own.step(*inputs)
        assert np.array_equal(a, b) and generic.saturated == own.saturated
    for carry in LAWS[law].carries:
        assert np.array_equal(generic.c.field(carry.name), own.c.field(carry.name))
