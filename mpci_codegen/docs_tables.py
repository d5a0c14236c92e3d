"""The tables of README.md and docs/, rendered from what they report: never typed by hand.

A rendered table sits in its Markdown file between two markers::

    <!-- table: bench.laws -->

    | law | CasADi ops | ... |

    <!-- end table -->

:data:`TABLES` lists every one: the file, the marker, the render function and the JSON it
renders. Tables of measured figures are rendered from ``results/*.json`` by a function of
the script that measured them (:mod:`mpci_codegen.check.bench`, :mod:`mpci_codegen.experiments.paper`,
:mod:`mpci_codegen.experiments.soak`, …), the same function that script's own report in ``results/*.md`` is made of
(:data:`REPORTS`), so the reports and the docs cannot disagree. Tables of facts of the code
(the status codes, the laws' arguments and bounds, the shipped configuration file) are
rendered from the code itself.

``python -m mpci_codegen.docs_tables`` (``make docs``) rewrites every table and report
in place from the committed JSON; ``--check`` only lists what differs (exit status 1).
``tests/test_docs.py`` fails when a committed table differs from its rendering.

This module sits at the top of the pipeline, beside the command line, because it imports the
renderers of every stage; it runs nothing but the renderers: no simulation, no compiler.
"""

from __future__ import annotations

import argparse
import json
import re
import sys
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Callable

from mpci_codegen import limit_kinds, status
from mpci_codegen.check import bench, cycles, firmware, verify, worst_case
from mpci_codegen.config import DEFAULT_CONFIG
from mpci_codegen.laws import LAWS

from .experiments import (
    arms,
    constrained_bench,
    constrained_runs,
    damping_study,
    delay_study,
    force_study,
    friction_study,
    identification_study,
    integral_study,
    paper,
    period_study,
    real_loop,
    recipe,
    soak,
)

__all__ = ["Table", "Report", "TABLES", "REPORTS", "render", "blocks", "stale", "update", "main"]

_BLOCK = re.compile(r"<!-- table: (?P<name>[\w.-]+) -->\n(?P<body>.*?)<!-- end table -->", re.S)


@dataclass(frozen=True)
class Table:
    """One rendered table: ``render(data)`` between the markers ``name`` of ``doc``.

    Attributes:
        doc: the Markdown file, relative to the repository root.
        name: the marker's name (``<!-- table: NAME -->``).
        render: takes the loaded JSON (``{}`` for a table of the code) and returns Markdown.
        source: the JSON file it renders (or a tuple of them, rendered from the list of documents),
            relative to the root; ``None`` for the code's own facts.
    """

    doc: str
    name: str
    render: Callable[[dict], str]
    source: str | tuple[str, ...] | None


@dataclass(frozen=True)
class Report:
    """A whole ``results/*.md`` written by a measuring script, rendered again from its JSON."""

    path: str
    render: Callable[[dict], str]
    source: str


def _unit(unit: str) -> str:
    return unit.replace("*", "·").replace("^2", "²")


def _arg(a) -> str:
    dims = "×".join(d for d in (a.rows, a.cols) if d != "1") or "1"
    unit = ("poses" if a.cols.endswith("p") else "pose") + " (m)" if a.pose else _unit(a.unit)
    return f"`{a.name}[{dims}]`" + (f" {unit}" if unit != "1" else "")


def laws_table(_: dict | None = None) -> str:
    """The raw C functions of the law registry: arguments in order, with shapes and units."""
    lines = ["| function | computes | inputs | outputs |", "|---|---|---|---|"]
    for name, law in LAWS.items():
        ins = ", ".join(_arg(a) for a in law.inputs)
        outs = ", ".join(_arg(a) for a in law.outputs)
        lines.append(f"| `<prefix>_{name}` | {law.meaning} | {ins} | {outs} |")
    return "\n".join(lines) + "\n"


def _bound(a, build: int) -> str:
    """An output's verify bound in a build (0 double, 1 float): its ``tol``, or ``≤ at_most`` for a count."""
    if a.path:
        return "— (the solver's path: the two APIs' equality)"
    return f"≤ `{a.at_most}`" if a.tol is None else f"{a.tol[build]:g}"


def bounds_table(_: dict | None = None) -> str:
    """The largest accepted |C − reference| per output, double and float builds (the registry's ``tol``).

    A count the reference does not share (the solver's iterations) is bounded by its ``at_most``
    instead; the solver's warm start, a path and not a result, by none.
    """
    lines = ["| law | output | unit | bound, double | bound, float |", "|---|---|---|---:|---:|"]
    for name, law in LAWS.items():
        for a in law.outputs:
            unit = _unit(a.unit) + (", relative to max(1, max \\|reference\\|)" if a.relative else "")
            lines.append(f"| `{name}` | `{a.name}` | {unit} | {_bound(a, 0)} | {_bound(a, 1)} |")
    return "\n".join(lines) + "\n"


def shipped_config(_: dict | None = None) -> str:
    """The default configuration file as shipped (``mpci_codegen/configs/ur5.toml``), as a TOML block."""
    text = (resources.files("mpci_codegen.configs") / DEFAULT_CONFIG).read_text(encoding="utf-8")
    return "```toml\n" + text.rstrip("\n") + "\n```\n"


_ROLE = re.compile(r":\w+:`~?([\w.]+)`")


def _markdown(text: str) -> str:
    """A docstring's reStructuredText as Markdown: ````x```` → `` `x` ``, ``:role:`~a.b.c``` → `` `c` ``."""
    text = _ROLE.sub(lambda m: f"`{m[1].rsplit('.', 1)[-1] if m[0].count('~') else m[1]}`", text)
    return text.replace("``", "`").replace("|", "\\|")


def _attributes(cls) -> dict[str, str]:
    """``{"name, other": text}`` of a section's docstring's ``Attributes:`` entries, as Markdown."""
    import inspect

    lines = inspect.getdoc(cls).split("Attributes:\n", 1)[1].splitlines()
    entries: dict[str, str] = {}
    for line in lines:
        head = re.match(r"^    ([\w, ]+): (.*)$", line)
        if head:
            key, entries[head[1]] = head[1], head[2]
        elif line.startswith("        ") and entries:
            entries[key] += " " + line.strip()
        elif line.strip() or entries:
            break
    return {names: _markdown(text) for names, text in entries.items()}


def _toml(value) -> str:
    """A key's default as written in TOML: ``"urdf"``, ``true``, ``[0.5, 0.4]``; ``—`` for unset (``None``)."""
    if value is None:
        return "—"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return f'"{value}"'
    if isinstance(value, (tuple, list)):
        return "[" + ", ".join(_toml(v) for v in value) + "]"
    return f"{value:g}" if isinstance(value, float) else str(value)


def config_keys_table(_: dict | None = None) -> str:
    """Every key of every table of the configuration file: its default and its meaning, from the sections.

    The keys and defaults are the fields of :data:`mpci_codegen.config.SECTIONS`' dataclasses, the
    meanings their docstrings' ``Attributes:`` entries; a key without an entry is an error.
    """
    from dataclasses import MISSING, fields

    from mpci_codegen.config import SECTIONS
    from mpci_codegen.model.robot import ROBOTS

    extra = {"robot.name": f" Known robots: {', '.join(f'`{r}`' for r in sorted(ROBOTS))}."}
    lines = ["| key | default | meaning |", "|---|---|---|"]
    for table, cls in SECTIONS.items():
        defaults = {f.name: f.default if f.default_factory is MISSING else f.default_factory() for f in fields(cls)}
        documented = _attributes(cls)
        names = [n for entry in documented for n in entry.split(", ")]
        if sorted(names) != sorted(defaults):
            raise ValueError(f"{cls.__name__}'s docstring documents {names}, its fields are {list(defaults)}")
        for entry, text in documented.items():
            keys = entry.split(", ")
            values = sorted({_toml(defaults[k]) for k in keys})
            default = ", ".join(f"`{v}`" if v != "—" else v for v in values)
            key = ", ".join(f"`{table}.{k}`" for k in keys)
            lines.append(f"| {key} | {default} | {text}{extra.get(f'{table}.{keys[0]}', '')} |")
    return "\n".join(lines) + "\n"


def _status(_: dict | None = None) -> str:
    """:func:`mpci_codegen.status.markdown_table` (it takes no JSON)."""
    return status.markdown_table()


def _limit_kinds(_: dict | None = None) -> str:
    """:func:`mpci_codegen.limit_kinds.markdown_table` (it takes no JSON)."""
    return limit_kinds.markdown_table()


_METRICS = "results/metrics.json"
_BENCH = "results/bench.json"
_SOAK = "results/soak.json"
_FIRMWARE = "results/firmware.json"
_CONSTRAINED = "results/constrained_study.json"
_VERIFY = ("results/verify_ur5.json", "results/verify_ur5_f32.json")

#: Every rendered table of README.md and docs/**/*.md (the design records of docs/design/ included).
TABLES: tuple[Table, ...] = (
    Table("README.md", "experiments.j_final", paper.j_final_table, _METRICS),
    Table("docs/results.md", "experiments.j_final", paper.j_final_table, _METRICS),
    Table("docs/results.md", "experiments.j_max", paper.j_max_error_line, _METRICS),
    Table("docs/results.md", "experiments.f", paper.f_table, _METRICS),
    Table("docs/results.md", "experiments.conversion_time", paper.conversion_time_table, _METRICS),
    Table("docs/results.md", "experiments.agreement", paper.agreement_line, _METRICS),
    Table("docs/results.md", "experiments.windup", paper.windup_table, _METRICS),
    Table("docs/results.md", "soak.line", soak.soak_line, _SOAK),
    Table("docs/results.md", "soak.table", soak.soak_table, _SOAK),
    Table("docs/results.md", "laws.bounds", bounds_table, None),
    Table("docs/performance.md", "bench.machine", bench.machine_markdown, _BENCH),
    Table("docs/performance.md", "bench.laws", bench.laws_table, _BENCH),
    Table("docs/performance.md", "bench.conversion", bench.conversion_table, _BENCH),
    Table("docs/performance.md", "bench.scaling", bench.scaling_table, _BENCH),
    Table("docs/results.md", "verify", verify.markdown, _VERIFY),
    Table("docs/firmware.md", "firmware.sizes", firmware.markdown, _FIRMWARE),
    Table("docs/firmware.md", "cycles.instructions", cycles.markdown, "results/cycles.json"),
    Table("docs/firmware.md", "cycles.worst_case", worst_case.markdown, "results/worst_case.json"),
    Table("docs/design/integral-under-limits.md", "constrained.designs", integral_study.table, _CONSTRAINED),
    Table("docs/design/integral-under-limits.md", "constrained.beta", integral_study.beta_table, _CONSTRAINED),
    Table("docs/config.md", "config.ur5", shipped_config, None),
    Table("docs/config.md", "config.keys", config_keys_table, None),
    Table("docs/c-api.md", "laws.functions", laws_table, None),
    Table("docs/c-api.md", "status.codes", _status, None),
    Table("docs/constrained.md", "constrained.limit_kinds", _limit_kinds, None),
    Table(
        "docs/constrained.md",
        "constrained.experiments",
        constrained_runs.table,
        "results/constrained_experiments.json",
    ),
    Table(
        "docs/constrained.md",
        "constrained.acceptance",
        constrained_runs.acceptance_table,
        "results/constrained_experiments.json",
    ),
    Table("docs/performance.md", "constrained.bench", constrained_bench.table, "results/constrained_bench.json"),
    Table("docs/arms.md", "arms.table", arms.table, "results/arms.json"),
    Table("docs/arms.md", "arms.lines", arms.line_table, "results/arms.json"),
    Table("docs/arms.md", "arms.recipe", recipe.table, "results/recipe.json"),
    Table("docs/design/integral-under-damping.md", "damping.issue", damping_study.table, "results/damping_study.json"),
    Table(
        "docs/design/integral-under-damping.md", "damping.grid", damping_study.grid_table, "results/damping_study.json"
    ),
    Table(
        "docs/design/integral-under-damping.md",
        "identification.grid",
        identification_study.grid_table,
        "results/identification_study.json",
    ),
    Table(
        "docs/design/integral-under-damping.md",
        "identification.failures",
        identification_study.failures_table,
        "results/identification_study.json",
    ),
    Table("docs/arms.md", "arms.recipe_notes", recipe.notes_list, "results/recipe.json"),
    Table(
        "docs/design/arms-friction-and-period.md", "friction.study", friction_study.table, "results/friction_study.json"
    ),
    Table(
        "docs/design/arms-friction-and-period.md", "friction.period", period_study.table, "results/period_study.json"
    ),
    Table("docs/design/delay.md", "delay.study", delay_study.table, "results/delay_study.json"),
    Table("docs/design/force.md", "force.designs", force_study.table, "results/force_study.json"),
    Table("docs/design/force.md", "force.ratios", force_study.ratio_table, "results/force_study.json"),
    Table("docs/design/force.md", "force.tuning", force_study.tuning_table, "results/force_study.json"),
    Table("docs/real-loop.md", "real_loop.joint", real_loop.table, "results/real_loop.json"),
    Table("docs/real-loop.md", "real_loop.fast", real_loop.fast_table, "results/real_loop.json"),
    Table("docs/real-loop.md", "real_loop.targets", real_loop.targets_table, "results/real_loop.json"),
    Table(
        "README.md",
        "constrained.summary",
        constrained_runs.summary_table,
        "results/constrained_experiments.json",
    ),
)

#: The reports the measuring scripts write, from the same render functions.
REPORTS: tuple[Report, ...] = (
    Report("results/bench.md", bench.markdown, _BENCH),
    Report("results/summary.md", paper.summary_markdown, _METRICS),
    Report("results/soak.md", soak.summary_markdown, _SOAK),
    Report("results/firmware.md", firmware.markdown, _FIRMWARE),
)


def _load(root: Path, source: str | tuple[str, ...] | None, cache: dict):
    """The JSON of ``source``: ``{}`` for none, a list of documents for a tuple of files."""
    if source is None:
        return {}
    if isinstance(source, tuple):
        return [_load(root, one, cache) for one in source]
    if source not in cache:
        cache[source] = json.loads((root / source).read_text(encoding="utf-8"))
    return cache[source]


def render(table: Table, root: Path, cache: dict | None = None) -> str:
    """The text between ``table``'s markers (``root``: the repository root): its rendering, set off by blank lines."""
    text = table.render(_load(root, table.source, {} if cache is None else cache))
    return "\n" + text.rstrip("\n") + "\n\n"


def blocks(text: str) -> dict[str, str]:
    """``{marker name: text between the markers}`` of a Markdown text."""
    out: dict[str, str] = {}
    for m in _BLOCK.finditer(text):
        if m["name"] in out:
            raise ValueError(f"marker {m['name']!r} appears twice")
        out[m["name"]] = m["body"]
    return out


def _docs(root: Path) -> dict[str, str]:
    """Every Markdown file that may hold tables: README.md and docs/**/*.md, by relative path."""
    paths = [root / "README.md", *sorted((root / "docs").rglob("*.md"))]
    return {p.relative_to(root).as_posix(): p.read_text(encoding="utf-8") for p in paths if p.exists()}


def _rendered(root: Path) -> tuple[dict[str, str], dict[str, str], list[str]]:
    """``(docs as they are, docs as rendered, problems)``; reports are compared separately."""
    cache: dict = {}
    current = _docs(root)
    new = dict(current)
    problems = []
    registered: dict[str, set[str]] = {}
    for t in TABLES:
        registered.setdefault(t.doc, set()).add(t.name)
        if t.doc not in new:
            problems.append(f"{t.doc}: missing (table {t.name})")
            continue
        found = blocks(new[t.doc])
        if t.name not in found:
            problems.append(f"{t.doc}: no markers for table {t.name}")
            continue
        body = render(t, root, cache)
        new[t.doc] = new[t.doc].replace(
            f"<!-- table: {t.name} -->\n{found[t.name]}<!-- end table -->",
            f"<!-- table: {t.name} -->\n{body}<!-- end table -->",
        )
    for doc, text in current.items():
        for name in set(blocks(text)) - registered.get(doc, set()):
            problems.append(f"{doc}: table {name} is not registered in mpci_codegen.docs_tables.TABLES")
    return current, new, problems


def stale(root: Path) -> list[str]:
    """What differs from its rendering: tables and reports by name, and marker problems."""
    current, new, problems = _rendered(root)
    for doc in current:
        if current[doc] != new[doc]:
            old_blocks, new_blocks = blocks(current[doc]), blocks(new[doc])
            problems += [
                f"{doc}: table {n} differs from its rendering" for n in new_blocks if old_blocks[n] != new_blocks[n]
            ]
    cache: dict = {}
    for r in REPORTS:
        if (root / r.path).read_text(encoding="utf-8") != r.render(_load(root, r.source, cache)):
            problems.append(f"{r.path} differs from its JSON")
    return problems


def update(root: Path) -> list[str]:
    """Rewrite every table and report that differs from its rendering; returns the files written."""
    current, new, problems = _rendered(root)
    if problems:
        raise ValueError("; ".join(problems))
    written = []
    for doc in current:
        if current[doc] != new[doc]:
            (root / doc).write_text(new[doc], encoding="utf-8")
            written.append(doc)
    cache: dict = {}
    for r in REPORTS:
        text = r.render(_load(root, r.source, cache))
        if (root / r.path).read_text(encoding="utf-8") != text:
            (root / r.path).write_text(text, encoding="utf-8")
            written.append(r.path)
    return written


def main(argv: list[str] | None = None) -> int:
    """``python -m mpci_codegen.docs_tables [--check] [--root DIR]``."""
    parser = argparse.ArgumentParser(prog="python -m mpci_codegen.docs_tables", description=__doc__.splitlines()[0])
    parser.add_argument("--root", default=".", help="repository root (default: the current folder)")
    parser.add_argument("--check", action="store_true", help="only list what differs; exit 1 if anything does")
    args = parser.parse_args(argv)
    root = Path(args.root)
    if args.check:
        problems = stale(root)
        for line in problems:
            print(line)
        return 1 if problems else 0
    written = update(root)
    print("rewrote " + ", ".join(written) if written else "every table and report is up to date")
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
