"""The emit stage of the pipeline (:mod:`mpci_codegen.emit`): the trigonometry of the emitted double-precision C.

CasADi prints ``sin(a)`` and ``cos(a)``, which become calls into libm. In the laws, sine
and cosine come in pairs of one angle (a joint angle, or a step of the NIK chain), and
libm's ``sincos`` costs a call, a save and restore of the floating-point control word,
and every live register spilled around it. :func:`use_own_trig` replaces them with the
functions of ``templates/sincos.c.in``: one inline reduction by π/2 and two short
minimax polynomials shared by both, at most 1.2e-16 from glibc's values
(``tests/test_trig.py``), the same bits on every IEEE-754 target. Likewise ``atan2``
becomes ``mpci_atan2`` (``templates/atan2.c.in``): the angles of (68)'s logarithm, between
consecutive desired poses, are small, and there a division and fdlibm's polynomial
replace libm's call.

Each law has a form (``Law.sincos`` in :mod:`mpci_codegen.laws`, here :func:`forms`), chosen by
measurement (``make bench``):

* ``inline`` (the joint-space laws, ``rnea``, ``fk``): every site inline;
* ``compact`` (``task_nik``, 62 sites): the angles that are inputs (the measured ``q``)
  inline, the computed ones (the chain's steps) by the polynomials alone inline for
  ``|x| ≤ π/4``, which small steps take, and one out-of-line call for larger angles.
  Inlining every site grew the function from 48 KB to 62 KB, past the instruction
  cache, for no gain in time;
* ``libm`` (``task_ik``, 330 sites): libm's calls, unchanged. Its inverse kinematics
  takes the sine or the cosine alone of many different angles, where libm computes one
  function and ours both (8,000 more instructions per call in the compact form).

A law in the ``libm`` form keeps libm's ``atan2`` too; single-precision builds keep libm's
``sinf``, ``cosf`` and ``atan2f``.
"""

from __future__ import annotations

import re

from ..errors import CodegenError
from ..laws import LAWS
from .c_text import template

__all__ = ["forms", "use_own_trig", "helpers"]

#: The form of each law's sine and cosine (the registry's ``Law.sincos``); its atan2 is
#: ours unless the form is ``libm``.


def forms() -> dict[str, str]:
    """Each registered law's form of sine and cosine (``Law.sincos``), by name."""
    return {name: law.sincos for name, law in LAWS.items()}


_FORMS = ("inline", "compact", "libm")

_SITE = re.compile(r"(?<![\w.])(sin|cos)\(")
_ATAN2 = re.compile(r"(?<![\w.])atan2\(")
_ARG_SITE = re.compile(r"(?<![\w.])(sin|cos)\((a\d+)\)")
_ASSIGN = re.compile(r"^\s*(a\d+)=(.*)$")
_FUNCTION = re.compile(r"(?m)^(?=static int casadi_f\d+\()")
_KERNEL = re.compile(r"^static int (casadi_f\d+)\(")
_WRAPPER = re.compile(r"(?m)^CASADI_SYMBOL_EXPORT int (\w+)\(const casadi_real\*\* arg.*\n  return (casadi_f\d+)\(")
_INCLUDE = "#include <math.h>\n"


def helpers(sincos: bool = True, compact: bool = True, atan2: bool = True) -> str:
    """The C text of the helpers asked for (the compact form needs ``sincos``)."""
    names = ["trig_prelude"] + ["sincos"] * sincos + ["sincos_compact"] * (sincos and compact) + ["atan2"] * atan2
    return "".join(template(f"{name}.c.in") for name in names)


def _compact(body: str) -> str:
    """The compact form: sites whose angle is an input inline, the others compact.

    CasADi's kernels are straight-line assignments ``aN=...;``: the angle ``aN`` of a site
    is an input if its last assignment above the site reads ``arg[``.
    """
    is_input: dict[str, bool] = {}
    lines = body.split("\n")
    for k, line in enumerate(lines):
        if _SITE.search(line):
            line = _ARG_SITE.sub(lambda m: f"mpci_{m[1]}{'' if is_input.get(m[2]) else '_compact'}({m[2]})", line)
            lines[k] = _SITE.sub(r"mpci_\1_compact(", line)  # an argument that is an expression
        assign = _ASSIGN.match(line)
        if assign:
            is_input[assign[1]] = assign[2].startswith("arg[")
    return "\n".join(lines)


def use_own_trig(source: str, forms: dict[str, str]) -> str:
    """Replace libm's ``sin``, ``cos`` and ``atan2`` in CasADi's double-precision C with the helpers.

    ``forms`` maps an exported function's name (``mpci_ur5_task_nik``) to ``inline``,
    ``compact`` or ``libm``; a function not named gets ``inline``. The helpers that are
    used are inserted after ``#include <math.h>``; a source without sites to replace is
    returned unchanged.
    """
    unknown = sorted({f for f in forms.values() if f not in _FORMS})
    if unknown:
        raise CodegenError(f"unknown sine and cosine form(s) {unknown}: expected 'inline', 'compact' or 'libm'")
    kernel_form = {kernel: forms.get(name, "inline") for name, kernel in _WRAPPER.findall(source)}
    parts = _FUNCTION.split(source)
    used = set()
    for i, part in enumerate(parts):
        head = _KERNEL.match(part)
        form = kernel_form.get(head.group(1), "inline") if head else "libm"
        body, sep, rest = part.partition("\n}\n")
        if form == "libm":
            continue
        if _SITE.search(body):
            used.add(form)
            body = _compact(body) if form == "compact" else _SITE.sub(r"mpci_\1(", body)
        if _ATAN2.search(body):
            used.add("atan2")
            body = _ATAN2.sub("mpci_atan2(", body)
        parts[i] = body + sep + rest
    if not used:
        return source
    if _INCLUDE not in source:
        raise CodegenError("CasADi's C has no '#include <math.h>' to put the trigonometric helpers after")
    text = helpers(bool(used & {"inline", "compact"}), "compact" in used, "atan2" in used)
    include = _INCLUDE + "#include <stdint.h>\n#include <string.h>\n" + text
    return "".join(parts).replace(_INCLUDE, include, 1)
