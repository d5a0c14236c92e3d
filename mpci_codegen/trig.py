"""Stage 4 of the pipeline, continued: the sine and cosine of the emitted double-precision C.

CasADi prints ``sin(a)`` and ``cos(a)``, which become calls into libm. In the laws, sine
and cosine come in pairs of one angle (a joint angle, or a step of the NIK chain), and
libm's ``sincos`` costs a call, a save and restore of the floating-point control word,
and every live register spilled around it. :func:`use_own_trig` replaces them with the
functions of ``templates/sincos.c.in``: one inline reduction by π/2 and two short
minimax polynomials shared by both, at most 1.2e-16 from the correctly rounded value
(``tests/test_trig.py``), the same bits on every IEEE-754 target.

Each law has a form (:data:`FORMS`), chosen by measurement (``make bench``):

* ``inline`` (the joint-space laws, ``rnea``, ``fk``): every site inline;
* ``compact`` (``task_nik``, 62 sites): the polynomials alone inline for ``|x| ≤ π/4``,
  which the chain's small steps take, and one out-of-line call for the larger angles.
  Inlining every site grew the function from 48 KB to 62 KB, past the instruction
  cache, for no gain in time;
* ``libm`` (``task_ik``, 330 sites): libm's calls, unchanged. Its inverse kinematics
  takes the sine or the cosine alone of many different angles, where libm computes one
  function and ours both (8,000 more instructions per call in the compact form).

Single-precision builds keep libm's ``sinf`` and ``cosf``.
"""

from __future__ import annotations

import re

from .errors import CodegenError

__all__ = ["FORMS", "use_own_trig", "helpers"]

#: The form of each law's sine and cosine; a law not listed gets ``inline``.
FORMS = {"task_nik": "compact", "task_ik": "libm"}
_SUFFIX = {"inline": "", "compact": "_compact"}

_SITE = re.compile(r"(?<![\w.])(sin|cos)\(")
_FUNCTION = re.compile(r"(?m)^(?=static int casadi_f\d+\()")
_KERNEL = re.compile(r"^static int (casadi_f\d+)\(")
_WRAPPER = re.compile(r"(?m)^CASADI_SYMBOL_EXPORT int (\w+)\(const casadi_real\*\* arg.*\n  return (casadi_f\d+)\(")
_INCLUDE = "#include <math.h>\n"


def helpers(compact: bool) -> str:
    """The C text of the helpers (the compact form's too, if ``compact``)."""
    from .emit import templates_dir

    text = (templates_dir() / "sincos.c.in").read_text(encoding="utf-8")
    if compact:
        text += (templates_dir() / "sincos_compact.c.in").read_text(encoding="utf-8")
    return text


def use_own_trig(source: str, forms: dict[str, str]) -> str:
    """Replace libm's ``sin``/``cos`` in CasADi's double-precision C with the helpers.

    ``forms`` maps an exported function's name (``mpci_ur5_task_nik``) to ``inline``,
    ``compact`` or ``libm``; a function not named gets ``inline``. The helpers that are
    used are inserted after ``#include <math.h>``; a source without sites to replace is
    returned unchanged.
    """
    unknown = sorted({f for f in forms.values() if f not in (*_SUFFIX, "libm")})
    if unknown:
        raise CodegenError(f"unknown sine and cosine form(s) {unknown}: expected 'inline', 'compact' or 'libm'")
    kernel_form = {kernel: forms.get(name, "inline") for name, kernel in _WRAPPER.findall(source)}
    parts = _FUNCTION.split(source)
    used = set()
    for i, part in enumerate(parts):
        head = _KERNEL.match(part)
        form = kernel_form.get(head.group(1), "inline") if head else "libm"
        body, sep, rest = part.partition("\n}\n")
        if form == "libm" or not _SITE.search(body):
            continue
        used.add(form)
        parts[i] = _SITE.sub(rf"mpci_\1{_SUFFIX[form]}(", body) + sep + rest
    if not used:
        return source
    if _INCLUDE not in source:
        raise CodegenError("CasADi's C has no '#include <math.h>' to put the sine and cosine after")
    include = _INCLUDE + "#include <stdint.h>\n#include <string.h>\n\n" + helpers("compact" in used)
    return "".join(parts).replace(_INCLUDE, include, 1)
