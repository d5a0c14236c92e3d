"""The public header ``<prefix>.h``: the laws first, CasADi's helpers fenced after them.

CasADi's header lists, per function, the law's prototype among a dozen helpers (reference
counting, memory, introspection) and its work-size macros. A firmware engineer needs the
prototypes, what each argument is and how large: here each law gets a block documenting its
arguments from the registry (name, size as a macro expression of ``<PREFIX>_N`` and
``<PREFIX>_P``, unit, meaning), then its prototype and ``*_SZ_*`` macros; every other
CasADi declaration follows, fenced as not needed to call the laws.
"""

from __future__ import annotations

import re

from ..errors import CodegenError
from ..laws import law_at

__all__ = ["public_header", "doc_block"]

_LAW = re.compile(
    r"^int (\w+)\(const casadi_real\*\* arg, casadi_real\*\* res, casadi_int\* iw, casadi_real\* w, int mem\);$"
)
_SIZE = re.compile(r"^#define (\w+)_SZ_(ARG|RES|IW|W) \d+$")
_OPEN = '#ifdef __cplusplus\nextern "C" {\n#endif\n'
_CLOSE = '#ifdef __cplusplus\n} /* extern "C" */\n#endif\n'


def doc_block(title: str, cells: list[tuple[str, ...]], tail: tuple[str, ...] = ()) -> str:
    """A C comment: ``title``, then one line per cell row, every column but the last aligned."""
    widths = [max(len(c[k]) for c in cells) for k in range(len(cells[0]) - 1)]
    lines = [f"/* {title}"]
    lines += [" *   " + "  ".join(c[k].ljust(w) for k, w in enumerate(widths)) + "  " + c[-1] for c in cells]
    lines += [f" * {t}" for t in tail]
    return "\n".join(lines) + "\n */\n"


def _law_doc(prefix: str, law: str, operations: int, delay: int = 0) -> str:
    entry = law_at(law, delay)
    rows = [(f"arg[{i}]", a) for i, a in enumerate(entry.inputs)]
    rows += [(f"res[{i}]", a) for i, a in enumerate(entry.outputs)]
    cells = [(slot, a.name, f"[{a.c_size(prefix)}]", a.unit, a.doc) for slot, a in rows]
    return doc_block(f"{prefix}_{law}: {entry.meaning}; {operations} operations.", cells)


def public_header(
    doc: str, casadi_header: str, prefix: str, n: int, p: int, operations: dict[str, int], delay: int = 0
) -> str:
    """``<prefix>.h`` from the documentation comment and CasADi's header text (``delay``: ``[controller] delay``).

    Raises:
        CodegenError: CasADi's header is not laid out as this version of CasADi writes it.

    """
    if casadi_header.count(_OPEN) != 1 or casadi_header.count(_CLOSE) != 1:
        raise CodegenError('CasADi\'s header has an unexpected layout (extern "C" block): update emit/header.py')
    head, body = casadi_header.split(_OPEN)
    body, tail = body.split(_CLOSE)
    ints = re.search(r"#ifndef casadi_int\n.*?\n#endif\n", body, re.S)
    if ints is None:
        raise CodegenError("CasADi's header has no casadi_int definition: update emit/header.py")
    types, decls = body[: ints.end()], body[ints.end() :]
    symbols = {f"{prefix}_{law}": law for law in operations}
    laws: dict[str, list[str]] = {}
    helpers = []
    for line in decls.strip("\n").split("\n"):
        m, s = _LAW.match(line), _SIZE.match(line)
        if m and m.group(1) in symbols:
            laws.setdefault(m.group(1), []).insert(0, line)
        elif s and s.group(1) in symbols:
            laws.setdefault(s.group(1), []).append(line)
        elif line:
            helpers.append(line)
    if set(laws) != set(symbols):
        raise CodegenError(f"CasADi's header lacks the prototypes of {sorted(set(symbols) - set(laws))}")
    up = prefix.upper()
    guard = f"{up}_H"
    parts = [
        doc,
        f"#ifndef {guard}\n#define {guard}\n\n",
        head,
        _OPEN,
        types,
        f"\n/* Sizes: {up}_N joints, {up}_P preview steps. */\n#define {up}_N {n}\n#define {up}_P {p}\n",
        "\n/* ---- The laws. Matrices are column-major; sizes are element counts. ---- */\n",
    ]
    for sym, law in symbols.items():
        parts.append("\n" + _law_doc(prefix, law, operations[law], delay) + "\n".join(laws[sym]) + "\n")
    parts.append(
        "\n/* ---- CasADi's helper functions (reference counting, memory, introspection) and build\n"
        " * checks. Not needed to call the laws above. ---- */\n"
    )
    parts.append("\n".join(helpers) + "\n")
    parts.append(_CLOSE + tail.rstrip("\n") + f"\n\n#endif /* {guard} */\n")
    return "".join(parts)
