"""The docs do not drift: rendered tables, reports, links, named tests and the README's size.

No simulation and no compiler: the tables are rendered from the committed ``results/*.json``
(and from the code, for the status codes, the laws and the shipped configuration).
"""

import re
from pathlib import Path

import pytest
from helpers import ROOT
from mpci_codegen import docs_tables
from mpci_codegen.docs_tables import REPORTS, TABLES, blocks, render

DOCS = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md")), ROOT / "sim" / "README.md"]
README_LIMIT = 12 * 1024  # bytes


def _id(x):
    return f"{x.doc}:{x.name}" if hasattr(x, "name") else x.path


@pytest.mark.parametrize("table", TABLES, ids=_id)
def test_committed_table_equals_its_rendering(table):
    found = blocks((ROOT / table.doc).read_text(encoding="utf-8"))
    assert table.name in found, f"{table.doc} has no <!-- table: {table.name} --> markers"
    assert found[table.name] == render(table, ROOT), (
        f"{table.doc}: table {table.name} differs from its rendering; run make docs"
    )


@pytest.mark.parametrize("report", REPORTS, ids=_id)
def test_committed_report_equals_its_rendering(report):
    import json

    data = json.loads((ROOT / report.source).read_text(encoding="utf-8"))
    assert (ROOT / report.path).read_text(encoding="utf-8") == report.render(data), (
        f"{report.path} differs from {report.source}; run make docs"
    )


def test_every_marker_is_registered():
    registered = {(t.doc, t.name) for t in TABLES}
    for path in DOCS:
        doc = path.relative_to(ROOT).as_posix()
        text = path.read_text(encoding="utf-8")
        assert text.count("<!-- table: ") == text.count("<!-- end table -->") == len(blocks(text)), doc
        for name in blocks(text):
            assert (doc, name) in registered, f"{doc}: table {name} is not in docs_tables.TABLES"


def test_check_finds_nothing_stale():
    assert docs_tables.stale(ROOT) == []


def test_readme_is_short():
    size = len((ROOT / "README.md").read_bytes())
    assert size <= README_LIMIT, f"README.md is {size} bytes, the limit is {README_LIMIT}"


def _prose(text: str) -> str:
    """The text without fenced code blocks and inline code (links there are not links)."""
    text = re.sub(r"^```.*?^```", "", text, flags=re.S | re.M)
    return re.sub(r"`[^`\n]*`", "", text)


def _slugs(path: Path) -> set[str]:
    """GitHub's anchors of a Markdown file's headings."""
    seen: dict[str, int] = {}
    out = set()
    for line in re.sub(r"^```.*?^```", "", path.read_text(encoding="utf-8"), flags=re.S | re.M).splitlines():
        m = re.match(r"#{1,6} (.+)", line)
        if not m:
            continue
        slug = re.sub(r"[^\w\- ]", "", m[1].strip().lower()).replace(" ", "-")
        n = seen.get(slug, 0)
        seen[slug] = n + 1
        out.add(slug if n == 0 else f"{slug}-{n}")
    return out


def _links(text: str) -> list[str]:
    prose = _prose(text)
    return re.findall(r"\]\(([^)\s]+)\)", prose) + re.findall(r"""(?:src|href)="([^"]+)\"""", prose)


@pytest.mark.parametrize("path", DOCS, ids=lambda p: p.relative_to(ROOT).as_posix())
def test_relative_links_and_anchors_resolve(path):
    bad = []
    for link in _links(path.read_text(encoding="utf-8")):
        if re.match(r"[a-z]+:", link):  # http:, https:, mailto:
            continue
        target, _, anchor = link.partition("#")
        dest = (path.parent / target).resolve() if target else path
        if not dest.exists():
            bad.append(f"{link}: no such file")
        elif anchor and dest.suffix == ".md" and anchor not in _slugs(dest):
            bad.append(f"{link}: no heading with that anchor")
        elif ROOT not in dest.parents and dest != ROOT:
            bad.append(f"{link}: outside the repository")
    assert bad == [], f"{path.relative_to(ROOT)}: {bad}"


@pytest.mark.parametrize("path", DOCS, ids=lambda p: p.relative_to(ROOT).as_posix())
def test_named_tests_and_files_exist(path):
    text = path.read_text(encoding="utf-8")
    bad = []
    for file, name in re.findall(r"(tests/[\w/]+\.py)(?:::(\w+))?", text):
        source = ROOT / file
        if not source.is_file():
            bad.append(f"{file}: no such file")
        elif name and not re.search(rf"^def {name}\(", source.read_text(encoding="utf-8"), re.M):
            bad.append(f"{file}::{name}: no such test")
    assert bad == [], f"{path.relative_to(ROOT)}: {bad}"


def test_no_absolute_paths_of_a_machine():
    for path in DOCS:
        text = path.read_text(encoding="utf-8")
        assert not re.search(r"(?<![\w.])/(home|work|root|tmp|Users)/", text), path
