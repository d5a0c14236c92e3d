"""C text: the templates (package data), literals, and the rewrites of CasADi's output.

Templates live in the package ``mpci_codegen.templates`` (the repository's ``templates/``
folder) and are read with :mod:`importlib.resources`, so an installed wheel renders them
as a source checkout does. They use :class:`string.Template` placeholders (``${prefix}``).
"""

from __future__ import annotations

import re
from importlib import resources
from string import Template

import numpy as np

from ..errors import CodegenError

__all__ = ["template", "render", "literal", "to_single_precision", "silence_unused"]

_PACKAGE = "mpci_codegen.templates"


def template(name: str) -> str:
    """The text of ``templates/<name>`` (``"ctrl.c.in"``, ``"firmware/startup.c.in"``)."""
    try:
        node = resources.files(_PACKAGE).joinpath(*name.split("/"))
        return node.read_text(encoding="utf-8")
    except (ModuleNotFoundError, FileNotFoundError, NotADirectoryError) as exc:
        raise CodegenError(
            f"the template {name} is missing from the installed package {_PACKAGE}: reinstall mpci-codegen"
        ) from exc


def render(name: str, **values) -> str:
    """``templates/<name>`` with its ``${...}`` placeholders filled from ``values``."""
    return Template(template(name)).substitute(values)


def literal(x: float, real: str) -> str:
    """``x`` as a C literal: the shortest decimal that reads back as the same double (``f`` for float)."""
    if np.isinf(x):
        return "INFINITY" if x > 0 else "-INFINITY"
    text = repr(float(x))
    return text + ("f" if real == "float" else "")


_MATH = "sin|cos|tan|asin|acos|atan|atan2|sinh|cosh|tanh|exp|log|sqrt|pow|fabs|floor|ceil|fmod|fmin|fmax|erf"
_MATH_CALL = re.compile(rf"(?<![\w.])({_MATH})\(")
_LITERAL = re.compile(r"(?<![\w.])(\d+\.\d+e[+-]\d+)(?![\w.])")
_BARE = re.compile(r"(?<=[(=*+\-/, ])(\d+\.)(?=[*+\-/); ])")  # CasADi's ``2.*a1``
_TEST = re.compile(r"\((a\d+)\?")
_NOT = re.compile(r"\(!(a\d+)\)")


def to_single_precision(source: str) -> str:
    """Make CasADi's ``casadi_real = float`` output compute in float only.

    CasADi still prints double literals and calls double math (``1.0e-01``, ``2.*a1``,
    ``sin(``): they become ``1.0e-01f``, ``2.f*a1`` and ``sinf(``. Its tests of a real as a truth value
    (``(a1?a2:0)``, ``(!a1)``) become explicit comparisons with 0 (the same for every
    value, NaN included), which clang's ``-Wfloat-conversion`` asks for. Checked by
    compiling with ``-Wdouble-promotion -Wfloat-conversion -Werror`` (gcc and clang).
    """
    source = _MATH_CALL.sub(r"\1f(", _BARE.sub(r"\1f", _LITERAL.sub(r"\1f", source)))
    return _NOT.sub(r"(\1==0)", _TEST.sub(r"(\1!=0?", source))


_STATIC_FN = re.compile(
    r"^(static int casadi_f\d+\(const casadi_real\*\* arg, casadi_real\*\* res, "
    r"casadi_int\* iw, casadi_real\* w, int mem\) \{\n)",
    re.M,
)
_RELEASE_FN = re.compile(r"^(CASADI_SYMBOL_EXPORT void \w+_release\(int mem\) \{\n)", re.M)


def silence_unused(source: str) -> str:
    """Mark CasADi's unused parameters as used, for -Wextra -Werror."""
    source = _STATIC_FN.sub(r"\1  (void)iw; (void)w; (void)mem;\n", source)
    return _RELEASE_FN.sub(r"\1  (void)mem;\n", source)
