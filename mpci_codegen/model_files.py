"""Where a robot's model file is: a path, or a ROS ``package://`` address; and what it holds (its SHA-256).

``[robot] urdf = "package://baxter_description/urdf/baxter.urdf"`` names a file inside a ROS
package, as URDFs and launch files do. The package is looked up, in order:

1. in each folder of the ``ROS_PACKAGE_PATH`` environment variable (``:``-separated): the folder
   itself if it is the package (its name), else its child of that name;
2. in ``example-robot-data``'s ``robots/`` folder, which holds ``baxter_description``,
   ``talos_data``, ``tiago_description``, ``ur_description`` and the others.

A configuration that names its file so is the same on every machine. The digest of a
configuration (:mod:`mpci_codegen.digest`) holds the file's name and SHA-256, not its path:
a URDF edited in place makes the generated C stale, and a URDF moved does not. Core: the
standard library alone.
"""

from __future__ import annotations

import hashlib
import os
from importlib import metadata
from pathlib import Path

from .errors import RobotModelError

__all__ = ["PACKAGE_SCHEME", "robots_dir", "resolve_model_file", "file_sha256"]

#: The prefix of a ROS package address.
PACKAGE_SCHEME = "package://"


def robots_dir() -> Path:
    """The ``robots/`` folder of the installed ``example-robot-data`` package."""
    try:
        dist = metadata.distribution("example-robot-data")
    except metadata.PackageNotFoundError as exc:  # pragma: no cover - install problem
        raise RobotModelError(
            "the package example-robot-data is not installed: pip install example-robot-data"
        ) from exc
    path = Path(str(dist.locate_file("cmeel.prefix/share/example-robot-data/robots")))
    if not path.is_dir():  # pragma: no cover - install problem
        raise RobotModelError(f"example-robot-data is installed but has no robots folder at {path}")
    return path


def _package_roots() -> list[Path]:
    """The folders a package is looked for in: ``ROS_PACKAGE_PATH``'s, then example-robot-data's robots."""
    roots = [Path(p) for p in os.environ.get("ROS_PACKAGE_PATH", "").split(os.pathsep) if p]
    try:
        roots.append(robots_dir())
    except RobotModelError:  # pragma: no cover - install problem: ROS_PACKAGE_PATH alone
        pass
    return roots


def resolve_model_file(where: str) -> Path:
    """The file ``where`` names: a ``package://PACKAGE/PATH`` address, or a path as it is.

    Raises:
        RobotModelError: a ``package://`` address without a path, or whose package is in none of
            the folders searched (the message lists them).

    """
    if not where.startswith(PACKAGE_SCHEME):
        return Path(where)
    package, _, rest = where[len(PACKAGE_SCHEME) :].partition("/")
    if not package or not rest:
        raise RobotModelError(
            f"{where!r} is not a package address: write package://PACKAGE/PATH/TO/FILE "
            "(package://baxter_description/urdf/baxter.urdf)"
        )
    roots = _package_roots()
    for root in roots:
        folder = root if root.name == package else root / package
        if folder.is_dir():
            return folder / rest
    searched = ", ".join(str(r) for r in roots) or "none"
    raise RobotModelError(
        f"the package {package!r} of {where!r} is in none of the folders searched ({searched}): "
        "add the folder that holds it to ROS_PACKAGE_PATH, or give the file's path"
    )


def file_sha256(path: str | os.PathLike) -> str | None:
    """SHA-256 (hex) of a file's bytes, or ``None`` if it cannot be read."""
    try:
        return hashlib.sha256(Path(path).read_bytes()).hexdigest()
    except OSError:
        return None
