"""Read the ``<prefix>.json`` of a generated folder (no CasADi, no Pinocchio), and tell whether it is stale.

A folder is *fresh* for a configuration when its ``config_digest`` (written by the emit stage,
:func:`mpci_codegen.digest.config_digest`: the configuration's tables and the generator's
version) is the configuration's. A folder written before the digest was recorded is digested
from its stored ``config`` and ``generator``, which give the same digest.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

from ..digest import GENERATOR, config_digest, digest_form
from ..errors import CodegenError, StaleGeneratedError, regenerate_advice

__all__ = ["load_metadata", "config_digest", "config_changes", "folder_digest", "check_fresh", "folder_for"]


def load_metadata(folder: str | os.PathLike) -> dict:
    """Read the ``<prefix>.json`` of a generated folder.

    Raises:
        CodegenError: the folder holds no single ``.json``, or it is not what this version writes.

    """
    folder = Path(folder)
    files = sorted(folder.glob("*.json"))
    if len(files) != 1:
        raise CodegenError(
            f"{folder} should hold exactly one generated <prefix>.json, found {len(files)}: {regenerate_advice(folder)}"
        )
    try:
        return json.loads(files[0].read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        raise CodegenError(f"cannot read {files[0]}: {exc}; {regenerate_advice(folder)}") from exc


def config_changes(stored: dict, given: dict) -> list[str]:
    """The keys (``table.key``, sorted) whose values differ between two ``cfg.to_dict()`` forms.

    A key missing from one side differs; a table that is not a table on either side is named alone.
    """
    given = json.loads(json.dumps(given))  # tuples as lists, as in a stored JSON
    missing = object()
    out = []
    for table in sorted(set(stored) | set(given)):
        a, b = stored.get(table, missing), given.get(table, missing)
        if not isinstance(a, dict) or not isinstance(b, dict):
            out += [table] if a != b else []
            continue
        out += [f"{table}.{key}" for key in sorted(set(a) | set(b)) if a.get(key, missing) != b.get(key, missing)]
    return out


def folder_digest(meta: dict) -> str:
    """A folder's configuration digest: its ``config_digest``, or one computed from its ``config`` and ``generator``.

    Raises:
        CodegenError: the JSON has neither (written by a much older mpci-codegen).

    """
    if "config_digest" in meta:
        return meta["config_digest"]
    if "config" not in meta or "generator" not in meta:
        raise CodegenError("a generated JSON without its config or generator: generate the folder again")
    return config_digest(meta["config"], meta["generator"])


def check_fresh(folder: str | os.PathLike, cfg) -> dict:
    """The folder's metadata if it was generated from ``cfg`` (a ``ControllerConfig``) by this generator.

    Raises:
        CodegenError: the folder holds no generated JSON (it is missing: generate it).
        StaleGeneratedError: it holds another configuration's C, or another generator's; the message
            names the keys that differ (``controller.k_i``) and what to do.

    """
    folder = Path(folder)
    meta = load_metadata(folder)
    given = cfg.to_dict()
    if folder_digest(meta) == config_digest(given):
        return meta
    generator = meta.get("generator", "")
    changes = config_changes(meta.get("config", {}), given) or _file_changes(meta, given)
    raise StaleGeneratedError(folder, folder.parent, changes, generator if generator != GENERATOR else "", GENERATOR)


def _file_changes(meta: dict, given: dict) -> list[str]:
    """``["robot.urdf (the file's contents)"]`` if the robot's file is not the one the folder was generated from."""
    source = str(meta.get("robot", {}).get("source", ""))
    robot = digest_form(given).get("robot", {})
    return [
        f"robot.{key} (the file's contents)"
        for key, value in robot.items()
        if isinstance(value, dict) and "sha256" in value and f"(sha256 {value['sha256']})" not in source
    ]


def folder_for(root: str | os.PathLike, cfg) -> tuple[Path, bool, str]:
    """Where ``cfg``'s generated C belongs under ``root``, never in another configuration's folder.

    ``root/<cfg.name>`` if it is missing or holds ``cfg``; if it holds another configuration (or
    another generator's C), ``root/<cfg.name>-<the first 8 hex digits of cfg's digest>``. Returns
    ``(folder, fresh, why)``: ``fresh`` if the folder holds ``cfg``'s C (else it is to be
    generated), ``why`` says why ``root/<cfg.name>`` was passed over (``""`` if it was not).
    """
    folder, why = Path(root) / cfg.name, ""
    if not any(folder.glob("*.json")):
        return folder, False, why
    try:
        check_fresh(folder, cfg)
        return folder, True, why
    except StaleGeneratedError as exc:
        why = f"{folder} was generated {exc.cause}"
    folder = Path(root) / f"{cfg.name}-{config_digest(cfg.to_dict())[:8]}"
    if not any(folder.glob("*.json")):
        return folder, False, why
    try:
        check_fresh(folder, cfg)
        return folder, True, why
    except StaleGeneratedError:  # a digest's folder holding another: only if 8 hex digits collide
        return folder, False, why
