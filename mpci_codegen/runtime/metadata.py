"""Read the ``<prefix>.json`` of a generated folder (no CasADi, no Pinocchio)."""

from __future__ import annotations

import json
import os
from pathlib import Path

from ..errors import CodegenError

__all__ = ["load_metadata"]


def load_metadata(folder: str | os.PathLike) -> dict:
    """Read the ``<prefix>.json`` of a generated folder.

    Raises:
        CodegenError: the folder holds no single ``.json``, or it is not what this version writes.

    """
    folder = Path(folder)
    files = sorted(folder.glob("*.json"))
    if len(files) != 1:
        raise CodegenError(
            f"{folder} should hold exactly one generated <prefix>.json, found {len(files)}: run 'make codegen'"
        )
    try:
        return json.loads(files[0].read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        raise CodegenError(f"cannot read {files[0]}: {exc}; run 'make codegen'") from exc
