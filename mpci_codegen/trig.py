"""Stage 4 of the pipeline, continued: the sine and cosine of the emitted double-precision C.

CasADi prints ``sin(a)`` and ``cos(a)``, which become calls into libm. In the laws, sine
and cosine come in pairs of one angle (a joint angle, or a step of the NIK chain), and
libm's ``sincos`` costs a call, a save and restore of the floating-point control word,
and every live register spilled around it. :func:`use_own_trig` replaces them with the
functions of ``templates/sincos.c.in``: one inline reduction by π/2 and two short
minimax polynomials shared by both, at most 1.2e-16 from the correctly rounded value
(``tests/test_trig.py``), the same bits on every IEEE-754 target.

A function with many sites (the task-space laws) gets the compact form
(``templates/sincos_compact.c.in``) instead: the polynomials alone inline for ``|x| ≤
π/4``, which the chain's small steps take, and one out-of-line call for larger angles.
Inlining every site there would grow the function past the instruction cache; the
benchmark (``make bench``) measured it slower.

Single-precision builds keep libm's ``sinf`` and ``cosf``.
"""

from __future__ import annotations

import re

from .errors import CodegenError

__all__ = ["INLINE_SITES", "use_own_trig", "helpers"]

#: A CasADi function with at most this many ``sin``/``cos`` sites gets them all inline.
INLINE_SITES = 24

_SITE = re.compile(r"(?<![\w.])(sin|cos)\(")
_FUNCTION = re.compile(r"(?m)^(?=static int casadi_f\d+\()")
_INCLUDE = "#include <math.h>\n"


def helpers(compact: bool) -> str:
    """The C text of the helpers (the compact form's too, if ``compact``)."""
    from .emit import templates_dir

    text = (templates_dir() / "sincos.c.in").read_text(encoding="utf-8")
    if compact:
        text += (templates_dir() / "sincos_compact.c.in").read_text(encoding="utf-8")
    return text


def use_own_trig(source: str) -> str:
    """Replace libm's ``sin``/``cos`` in CasADi's double-precision C with the helpers.

    Each ``static int casadi_fN`` body gets ``mpci_sin``/``mpci_cos`` if it has at most
    :data:`INLINE_SITES` sites, else ``mpci_sin_compact``/``mpci_cos_compact``. The
    helpers are inserted after ``#include <math.h>``; a source without sites is returned
    unchanged.
    """
    if not _SITE.search(source):
        return source
    if _INCLUDE not in source:
        raise CodegenError("CasADi's C has no '#include <math.h>' to put the sine and cosine after")
    parts = _FUNCTION.split(source)
    compact = False
    for i, part in enumerate(parts):
        body, sep, rest = part.partition("\n}\n")
        sites = len(_SITE.findall(body))
        if sites == 0:
            continue
        suffix = "" if sites <= INLINE_SITES else "_compact"
        compact = compact or bool(suffix)
        parts[i] = _SITE.sub(rf"mpci_\1{suffix}(", body) + sep + rest
    include = _INCLUDE + "#include <stdint.h>\n#include <string.h>\n\n" + helpers(compact)
    return "".join(parts).replace(_INCLUDE, include, 1)
