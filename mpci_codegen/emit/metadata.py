"""The ``<prefix>.json`` of a generated folder: what the runtime and the checks read.

It holds the configuration, the robot data, the gains, the limits, each function's
signature (inputs and outputs with shapes and units, from the registry; operation count;
CasADi's work sizes), each stateful controller's struct layout, and SHA-256 digests of the
generated files. The runtime (:mod:`mpci_codegen.runtime`) needs nothing else: it loads a
folder with NumPy and a C compiler alone.
"""

from __future__ import annotations

import hashlib
import re
from dataclasses import asdict
from pathlib import Path

import casadi as ca
import pinocchio as pin

from .. import __version__
from ..config import ControllerConfig
from ..errors import CodegenError
from ..laws import LAWS
from ..limits import Safety, safety_metadata
from ..model.robot import ROBOTS, RobotModel
from .stateful import struct_fields

__all__ = ["signature", "metadata"]


def _macro(header: str, name: str) -> int:
    """The value of ``#define name N`` in CasADi's header (the C work sizes)."""
    match = re.search(rf"^#define {name} (\d+)$", header, re.M)
    if match is None:  # pragma: no cover - CasADi always writes them
        raise CodegenError(f"CasADi's header has no {name}")
    return int(match.group(1))


def signature(law: str, f: ca.Function, header: str, operations: int) -> dict:
    """One function's entry: symbol, inputs and outputs (name, shape, unit), operations, work sizes."""
    entry = LAWS[law]

    def side(args, sparsity):
        return [
            {"name": a.name, "shape": [sparsity(i).size1(), sparsity(i).size2()], "unit": a.unit}
            for i, a in enumerate(args)
        ]

    return {
        "symbol": f.name(),
        "meaning": entry.meaning,
        "inputs": side(entry.inputs, f.sparsity_in),
        "outputs": side(entry.outputs, f.sparsity_out),
        "operations": operations,
        "sz_w": _macro(header, f"{f.name()}_SZ_W"),
        "sz_iw": _macro(header, f"{f.name()}_SZ_IW"),
    }


def _robot_source(robot: RobotModel, cfg: ControllerConfig) -> str:
    if cfg.robot is not None:
        spec = ROBOTS[cfg.robot]
        return f"mpci_codegen/configs/models/{spec.urdf}" if spec.mjcf else f"example-robot-data:{spec.urdf}"
    digest = hashlib.sha256(Path(robot.source).read_bytes()).hexdigest()
    return f"{Path(robot.source).name} (sha256 {digest})"


def metadata(
    cfg: ControllerConfig,
    robot: RobotModel,
    gains,
    safety: Safety | None,
    signatures: dict[str, dict],
    stateful: list,
    files: dict[str, str],
) -> dict:
    """The JSON document of a generated folder (``files``: name → text, digested)."""
    return {
        "generator": f"mpci-codegen {__version__}",
        "casadi": ca.__version__,
        "pinocchio": pin.__version__,
        "config": cfg.to_dict(),
        "robot": {
            "name": robot.name,
            "source": _robot_source(robot, cfg),
            "n": robot.n,
            "joints": list(robot.joint_names),
            "frame": robot.frame,
            "effort_limit": robot.effort_limit.tolist(),
            "lower": robot.lower.tolist(),
            "upper": robot.upper.tolist(),
        },
        "gains": asdict(gains),
        "safety": safety_metadata(safety) if safety else None,
        "functions": signatures,
        "stateful": {
            law.name: {
                "user_inputs": [a.name for a in law.user_inputs],
                "init_args": [c.init for c in law.carries if c.init],
                "fields": [
                    fld.as_json()
                    for fld in struct_fields(
                        law, cfg.prefix, robot.n, signatures[law.name]["sz_iw"], signatures[law.name]["sz_w"]
                    )
                ],
            }
            for law in stateful
        },
        "files": {name: hashlib.sha256(text.encode()).hexdigest() for name, text in sorted(files.items())},
    }
