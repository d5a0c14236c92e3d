"""The law registry and the status codes are the one description everything else follows."""

import json
import re

import numpy as np
import pytest
from helpers import GENERATED

from mpci_codegen import status
from mpci_codegen.config import default_config
from mpci_codegen.control.functions import build_functions
from mpci_codegen.errors import RegistryError
from mpci_codegen.laws import KINDS, LAWS, Arg, Law, law, law_names, registered, stateful_laws

META = json.loads((GENERATED / "ur5" / "mpci_ur5.json").read_text())


def test_one_name_has_one_unit_and_shape_in_every_law():
    seen = {}
    for entry in LAWS.values():
        for a in entry.inputs + entry.outputs:
            assert seen.setdefault(a.name, (a.unit, a.rows, a.cols)) == (a.unit, a.rows, a.cols), a.name


def test_one_table_holds_every_law_of_every_kind():
    assert {entry.kind for entry in LAWS.values()} == set(KINDS)
    assert law_names() == tuple(LAWS)
    assert set(law_names("constrained")) == {"joint_mpci_qp", "task_nik_qp"}
    assert {"joint_mpci_qp", "task_nik_qp", "joint_mpci"} <= set(stateful_laws())
    for entry in LAWS.values():
        assert set(entry.needs) <= set(law_names("casadi")), entry.name
        assert (entry.math is not None) == (entry.kind == "casadi"), entry.name


def test_every_output_has_its_verify_bounds_and_every_carry_its_update():
    for entry in LAWS.values():
        for a in entry.outputs:  # a difference bound, a count bounded by a value of the folder, or the solver's path
            assert (a.tol is not None and 0 <= a.tol[0] <= a.tol[1]) or a.at_most or a.path, (entry.name, a.name)
            if a.path:  # no reference shares it: what it does is the two APIs' equality (test_stateless_rule)
                assert a.tol is None and any(c.update == a.name for c in entry.carries), (entry.name, a.name)
        for carry in entry.carries:
            assert entry.arg(carry.name) in entry.inputs and entry.arg(carry.update) in entry.outputs
            assert entry.arg(carry.name).shape(6, 5, 5) == entry.arg(carry.update).shape(6, 5, 5)


def test_casadi_functions_have_the_registry_signature(ur5):
    cfg = default_config()
    for name, f in build_functions(ur5, cfg).items():
        entry = LAWS[name]
        assert f.name() == f"{cfg.output.prefix}_{name}"
        assert tuple(f.name_in()) == entry.names_in and tuple(f.name_out()) == entry.names_out
        for i, a in enumerate(entry.inputs):
            assert (f.sparsity_in(i).size1(), f.sparsity_in(i).size2()) == a.shape(ur5.n, cfg.controller.p), a.name
        for i, a in enumerate(entry.outputs):
            assert (f.sparsity_out(i).size1(), f.sparsity_out(i).size2()) == a.shape(ur5.n, cfg.controller.p), a.name


def test_metadata_follows_the_registry():
    assert set(META["laws"]) == set(LAWS) - {"gravity"}  # the default configuration emits every law but gravity
    for name, sig in META["laws"].items():
        entry = LAWS[name]
        assert [(x["name"], x["unit"]) for x in sig["inputs"]] == [(a.name, a.unit) for a in entry.inputs]
        assert [(x["name"], x["unit"]) for x in sig["outputs"]] == [(a.name, a.unit) for a in entry.outputs]
        assert sig["meaning"] == entry.meaning and sig["kind"] == entry.kind
    assert sorted(META["stateful"]) == sorted(stateful_laws())
    for name, layout in META["stateful"].items():
        assert layout["user_inputs"] == [a.name for a in LAWS[name].user_inputs]


@pytest.mark.parametrize(
    ("arg", "size"),
    [
        (law("joint_mpc").arg("qd_preview"), "MPCI_UR5_N * MPCI_UR5_P"),
        (law("task_ik").arg("T_now"), "16"),
        (law("task_nik").arg("T_preview"), "16 * MPCI_UR5_P"),
        (law("task_ik").arg("unreachable"), "1"),
    ],
)
def test_sizes_as_macro_expressions(arg, size):
    assert arg.c_size("mpci_ur5") == size
    n, p = 6, 5
    assert eval(size.replace("MPCI_UR5_N", str(n)).replace("MPCI_UR5_P", str(p))) == np.prod(arg.shape(n, p))


def test_unknown_law_names_the_known_ones():
    with pytest.raises(KeyError, match="unknown law 'mpc_x': the laws are rnea, fk, dynamics"):
        law("mpc_x")


def test_the_registry_refuses_an_entry_it_cannot_derive_from():
    tau = law("rnea").arg("tau")
    with pytest.raises(RegistryError, match="output 'tau2' needs a verify bound"):
        Law("x", "x", (), (Arg("tau2", "n", "1", "N*m", "torques"),), math="m:f")
    with pytest.raises(RegistryError, match="a CasADi law needs its math"):
        Law("x", "x", (), (tau,))
    with pytest.raises(RegistryError, match="kind must be one of casadi, constrained"):
        Law("x", "x", (), (tau,), kind="qp")
    with pytest.raises(RegistryError, match="a law named 'rnea' is already registered"), registered(LAWS["rnea"]):
        pass
    odd = Law("x", "x", (Arg("q", "n", "1", "deg", "positions"),), (tau,), math="m:f")
    with pytest.raises(RegistryError, match="argument 'q' is deg"), registered(odd):
        pass
    assert "x" not in LAWS


def test_the_generated_header_defines_the_status_codes_of_the_table():
    header = (GENERATED / "ur5" / "mpci_ur5_ctrl.h").read_text()
    defined = dict(re.findall(r"^#define MPCI_(\w+) \(?(-?\d+)\)?$", header, re.M))
    assert {k: int(v) for k, v in defined.items()} == status.CODES
    for s in status.STATUS:  # and documents each, with its meaning's first words
        assert f"{s.macro} ({s.code})" in header and s.meaning[:30] in header.replace("\n *   ", " ")


def test_status_meanings():
    assert status.meaning(-4).startswith("a desired pose is not a rigid transform")
    both = status.meaning(status.CODES["WARN_SATURATED"] | status.CODES["WARN_JOINT_LIMIT"])
    assert both.startswith("some |tau_j| exceeded") and "; some measured q_j outside" in both
    assert status.meaning(32) == "an unknown status 32" and status.meaning(-9) == "an unknown status -9"
    warnings = [s.code for s in status.STATUS if s.code > 0]
    assert all(c & (c - 1) == 0 for c in warnings) and len(set(warnings)) == len(warnings)  # distinct bits
