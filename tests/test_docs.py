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

#: Every Markdown page of the repository that a reader follows links in.
DOCS = [
    ROOT / "README.md",
    *sorted((ROOT / "docs").rglob("*.md")),
    ROOT / "sim" / "README.md",
    ROOT / "experiments" / "README.md",
]
#: The design records: what was tried and why the code is built as it is.
DESIGN = sorted((ROOT / "docs" / "design").glob("*.md"))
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


def slug(heading: str) -> str:
    """GitHub's anchor of a heading: lowercase, spaces to '-', punctuation but '-' and '_' dropped."""
    return re.sub(r"[^\w\- ]", "", heading.strip().lower()).replace(" ", "-")


def _slugs(path: Path) -> set[str]:
    """GitHub's anchors of a Markdown file's headings (a repeated heading gets ``-1``, ``-2``, …)."""
    seen: dict[str, int] = {}
    out = set()
    for line in re.sub(r"^```.*?^```", "", path.read_text(encoding="utf-8"), flags=re.S | re.M).splitlines():
        m = re.match(r"#{1,6} (.+)", line)
        if not m:
            continue
        anchor = slug(m[1])
        n = seen.get(anchor, 0)
        seen[anchor] = n + 1
        out.add(anchor if n == 0 else f"{anchor}-{n}")
    return out


def _links(text: str) -> list[str]:
    prose = _prose(text)
    return re.findall(r"\]\(([^)\s]+)\)", prose) + re.findall(r"""(?:src|href)="([^"]+)\"""", prose)


def broken_links(path: Path, root: Path = ROOT) -> list[str]:
    """The relative links of a Markdown file whose file does not exist or whose ``#anchor`` is no heading of it."""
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
        elif root not in dest.parents and dest != root:
            bad.append(f"{link}: outside the repository")
    return bad


@pytest.mark.parametrize("path", DOCS, ids=lambda p: p.relative_to(ROOT).as_posix())
def test_relative_links_and_anchors_resolve(path):
    assert path.is_file(), f"{path.relative_to(ROOT)} is missing"
    assert broken_links(path) == [], f"{path.relative_to(ROOT)}: {broken_links(path)}"


def test_the_link_check_finds_a_missing_file_and_a_missing_anchor(tmp_path):
    (tmp_path / "other.md").write_text("# Other page\n\n## The z1's dry friction (10 ms)\n", encoding="utf-8")
    page = tmp_path / "page.md"
    page.write_text(
        "# Page\n\n## Hold and release\n\n"
        "[ok](other.md#the-z1s-dry-friction-10-ms) [ok](#hold-and-release) [web](https://example.org/x#y)\n"
        "[gone](missing.md) [no anchor](other.md#the-z1-s-dry-friction) [here](#nowhere)\n"
        "`[in code](missing_too.md)`\n",
        encoding="utf-8",
    )
    assert broken_links(page, root=tmp_path) == [
        "missing.md: no such file",
        "other.md#the-z1-s-dry-friction: no heading with that anchor",
        "#nowhere: no heading with that anchor",
    ]


def test_slug_follows_githubs_rule():
    assert slug("Hold and release (anti-windup)") == "hold-and-release-anti-windup"
    assert slug("`joint_mpci_qp`: the solver in C") == "joint_mpci_qp-the-solver-in-c"
    assert slug("Conversion time per step") == "conversion-time-per-step"


@pytest.mark.parametrize("path", DESIGN, ids=lambda p: p.name)
def test_design_record_says_what_it_records_and_is_linked_from_a_users_page(path):
    lines = path.read_text(encoding="utf-8").splitlines()
    assert lines[0].startswith("# "), f"{path.name}: starts with its title"
    assert lines[1] == "" and lines[2] and lines[3] == "", (
        f"{path.name}: the title is followed by a one-line statement of what the record holds"
    )
    users = [p for p in DOCS if p.parent != path.parent]
    linking = [p for p in users if f"design/{path.name}" in p.read_text(encoding="utf-8")]
    assert linking, f"docs/design/{path.name} is linked from no user page"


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
