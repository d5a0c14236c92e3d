"""The digest of a configuration: which configuration, under which generator, a generated folder holds.

:func:`config_digest` is the SHA-256 of the canonical JSON (sorted keys, no spaces) of
``{"config": digest_form(cfg.to_dict()), "generator": "mpci-codegen <version>"}``: the same
configuration under a newer generator has another digest. :func:`digest_form` puts, in place of
a robot file's path (``robot.urdf``, ``robot.mjcf``), the file's name and the SHA-256 of its
bytes: a file edited in place gives another digest, the same file elsewhere the same one. (A
named robot's file is example-robot-data's, pinned by the package's version; an MJCF's included
files are not digested.) The emit stage writes it into the folder's JSON
(``config_digest``); the runtime compares it with a configuration's
(:func:`mpci_codegen.runtime.metadata.check_fresh`). Core: it needs the standard library alone.
"""

from __future__ import annotations

import hashlib
import json

from . import __version__
from .errors import RobotModelError
from .model_files import file_sha256, resolve_model_file

__all__ = ["GENERATOR", "config_digest", "digest_form", "ROBOT_FILES"]

#: The ``[robot]`` keys that hold a model file's path or ``package://`` address.
ROBOT_FILES = ("urdf", "mjcf")

#: The generator's name and version, as the generated JSON's ``generator`` records it.
GENERATOR = f"mpci-codegen {__version__}"


def digest_form(cfg_dict: dict) -> dict:
    """``cfg_dict`` with each robot file's path replaced by ``{"file": name, "sha256": hex or None}``."""
    robot = cfg_dict.get("robot")
    if not isinstance(robot, dict) or not any(isinstance(robot.get(k), str) for k in ROBOT_FILES):
        return cfg_dict
    robot = dict(robot)
    for key in ROBOT_FILES:
        if isinstance(robot.get(key), str):
            try:
                path = resolve_model_file(robot[key])
            except RobotModelError:  # a package nowhere to be found: digested by its address alone
                robot[key] = {"file": robot[key], "sha256": None}
                continue
            robot[key] = {"file": path.name, "sha256": file_sha256(path)}
    return {**cfg_dict, "robot": robot}


def config_digest(cfg_dict: dict, generator: str = GENERATOR) -> str:
    """SHA-256 (64 hex digits) of ``cfg_dict`` (``cfg.to_dict()``, or a JSON's ``config``) and ``generator``.

    The robot's file counts by its name and contents (:func:`digest_form`), not by its path.
    """
    form = digest_form(cfg_dict)
    text = json.dumps(
        {"config": form, "generator": generator}, sort_keys=True, separators=(",", ":"), ensure_ascii=False
    )
    return hashlib.sha256(text.encode("utf-8")).hexdigest()
