"""The JSON files the project writes (``results/*.json``, ``verify --results``): one format.

Indented by 2 with sorted keys and a final newline, so that a re-run's diff shows what changed
and nothing else.
"""

from __future__ import annotations

import json
from pathlib import Path

from .errors import CodegenError

__all__ = ["write_json"]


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
