"""The JSON files the project writes (``results/*.json``, ``verify --results``): one format.

Indented by 2 with sorted keys and a final newline, so that a re-run's diff shows what changed
and nothing else.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path
from typing import Callable, Iterable, Sequence

from .errors import CodegenError

__all__ = ["write_json", "study_main", "markdown_table"]


def write_json(path: str | Path, data) -> Path:
    """Write ``data`` to ``path`` (its folder made if missing); returns the path.

    Raises:
        CodegenError: the file cannot be written (the path and the system's reason).
    """
    path = Path(path)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(data, indent=2, sort_keys=True) + "\n", encoding="utf-8")
    except OSError as exc:
        raise CodegenError(f"cannot write {path}: {exc.strerror}") from exc
    return path


def study_main(argv: list[str] | None, module: str, study: Callable[[], dict], render: Callable[[dict], str]) -> int:
    """``python -m <module> [--out results]``: run ``study``, time it (``wall_s`` [s]), write and print it.

    Writes ``<out>/<module's last name>.json`` (:func:`write_json`) and prints ``render`` of it.
    """
    parser = argparse.ArgumentParser(prog=f"python -m {module}")
    parser.add_argument("--out", default="results")
    args = parser.parse_args(argv)
    t0 = time.perf_counter()
    data = study()
    data["wall_s"] = time.perf_counter() - t0
    write_json(Path(args.out) / f"{module.rsplit('.', 1)[-1]}.json", data)
    print(render(data))
    return 0


def markdown_table(columns: Sequence[str], rows: Iterable[Sequence], align: str = "") -> str:
    """A Markdown table of ``columns`` (the header's cells) and ``rows`` (their cells, as text), with a final newline.

    ``align``: one letter per column, ``l`` (left) or ``r`` (right); empty: every column left.
    """
    sep = ["---:" if a == "r" else "---" for a in (align or "l" * len(columns))]
    lines = ["| " + " | ".join(columns) + " |", "|" + "|".join(sep) + "|"]
    lines += ["| " + " | ".join(str(c) for c in row) + " |" for row in rows]
    return "\n".join(lines) + "\n"
