"""The ``<prefix>.json`` of a generated folder: what the runtime and the checks read.

It holds the configuration, the robot data, the gains, the limits, every law's signature
(``laws``: its kind, symbol, inputs and outputs with shapes and units, from the registry; for a
CasADi law its operation count and work sizes), every stateful controller's struct layout
(``stateful``, the constrained laws' too), the constrained plan's constants (``constrained``),
SHA-256 digests of the generated files, and the configuration's digest (``config_digest``,
:func:`mpci_codegen.digest.config_digest`: the configuration and the generator's version), by
which the commands that load a folder for a configuration tell a stale one. The runtime
(:mod:`mpci_codegen.runtime`) needs nothing else: it loads a folder with NumPy and a C compiler alone.
"""

from __future__ import annotations

import hashlib
import re
from dataclasses import asdict
from pathlib import Path

import casadi as ca
import pinocchio as pin

from ..config import ControllerConfig
from ..digest import GENERATOR, config_digest
from ..errors import CodegenError
from ..laws import law_at
from ..limits import Safety, safety_metadata
from ..model.robot import ROBOTS, RobotModel
from ..model_files import file_sha256
from . import qp
from .stateful import struct_fields

__all__ = ["signature", "constrained_signature", "metadata"]


def _macro(header: str, name: str) -> int:
    """The value of ``#define name N`` in CasADi's header (the C work sizes)."""
    match = re.search(rf"^#define {name} (\d+)$", header, re.M)
    if match is None:  # pragma: no cover - CasADi always writes them
        raise CodegenError(f"CasADi's header has no {name}")
    return int(match.group(1))


def signature(law: str, f: ca.Function, header: str, operations: int, delay: int = 0) -> dict:
    """A CasADi law's entry: kind, symbol, inputs and outputs (name, shape, unit), operations, work sizes."""
    entry = law_at(law, delay)

    def side(args, sparsity):
        return [
            {"name": a.name, "shape": [sparsity(i).size1(), sparsity(i).size2()], "unit": a.unit}
            for i, a in enumerate(args)
        ]

    return {
        "kind": entry.kind,
        "symbol": f.name(),
        "meaning": entry.meaning,
        "inputs": side(entry.inputs, f.sparsity_in),
        "outputs": side(entry.outputs, f.sparsity_out),
        "operations": operations,
        "sz_w": _macro(header, f"{f.name()}_SZ_W"),
        "sz_iw": _macro(header, f"{f.name()}_SZ_IW"),
    }


def constrained_signature(law: str, cfg: ControllerConfig, n: int) -> dict:
    """A constrained law's entry: kind, symbol, inputs and outputs (name, shape, unit), the functions it calls."""
    entry = law_at(law, cfg.controller.delay)

    def side(args):
        return [
            {"name": a.name, "shape": list(a.shape(n, cfg.controller.p, cfg.controller.m)), "unit": a.unit}
            for a in args
        ]

    return {
        "kind": entry.kind,
        "symbol": f"{cfg.output.prefix}_{law}",
        "meaning": entry.meaning,
        "inputs": side(entry.inputs),
        "outputs": side(entry.outputs),
        "needs": list(entry.needs),
    }


def _fields(law, cfg: ControllerConfig, n: int, signatures: dict) -> list:
    if law.kind == "constrained":
        return qp.struct_fields(law, cfg.output.prefix, n, cfg.controller.p, cfg.controller.m, cfg.output.precision)
    return struct_fields(law, cfg.output.prefix, n, signatures[law.name]["sz_iw"], signatures[law.name]["sz_w"])


def _robot_source(robot: RobotModel, cfg: ControllerConfig) -> str:
    if cfg.robot.name is not None:
        spec = ROBOTS[cfg.robot.name]
        return f"mpci_codegen/configs/models/{spec.source}" if spec.mjcf else f"example-robot-data:{spec.source}"
    digest = file_sha256(robot.source)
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
    """The JSON document of a generated folder (``files``: name → text, digested).

    ``signatures``: every emitted law's entry (:func:`signature`, :func:`constrained_signature`);
    ``stateful``: the registry entries of the stateful laws among them.
    """
    return {
        "generator": GENERATOR,
        "casadi": ca.__version__,
        "pinocchio": pin.__version__,
        "config": cfg.to_dict(),
        "config_digest": config_digest(cfg.to_dict()),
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
        "laws": signatures,
        "stateful": {
            law.name: {
                "user_inputs": [a.name for a in law.user_inputs],
                "init_args": [c.init for c in law.carries if c.init],
                "fields": [fld.as_json() for fld in _fields(law, cfg, robot.n, signatures)],
            }
            for law in stateful
        },
        "files": {name: hashlib.sha256(text.encode()).hexdigest() for name, text in sorted(files.items())},
    }
