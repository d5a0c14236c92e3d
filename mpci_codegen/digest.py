"""The digest of a configuration: which configuration, under which generator, a generated folder holds.

:func:`config_digest` is the SHA-256 of the canonical JSON (sorted keys, no spaces) of
``{"config": cfg.to_dict(), "generator": "mpci-codegen <version>"}``: the same configuration
under a newer generator has another digest. The emit stage writes it into the folder's JSON
(``config_digest``); the runtime compares it with a configuration's
(:func:`mpci_codegen.runtime.metadata.check_fresh`). Core: it needs the standard library alone.
"""

from __future__ import annotations

import hashlib
import json

from . import __version__

__all__ = ["GENERATOR", "config_digest"]

#: The generator's name and version, as the generated JSON's ``generator`` records it.
GENERATOR = f"mpci-codegen {__version__}"


def config_digest(cfg_dict: dict, generator: str = GENERATOR) -> str:
    """SHA-256 (64 hex digits) of ``cfg_dict`` (``cfg.to_dict()``, or a JSON's ``config``) and ``generator``."""
    text = json.dumps(
        {"config": cfg_dict, "generator": generator}, sort_keys=True, separators=(",", ":"), ensure_ascii=False
    )
    return hashlib.sha256(text.encode("utf-8")).hexdigest()
