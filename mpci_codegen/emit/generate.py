"""The emit stage of the pipeline (:mod:`mpci_codegen.emit`): write a generated folder.

Code generation is four separate steps: validate (the configuration is a validated
:class:`~mpci_codegen.config.ControllerConfig`) → build the CasADi functions
(:mod:`mpci_codegen.control.functions`) → generate C with CasADi and render the templates
of ``templates/`` from one explicit list (:data:`FILE_TEMPLATES`) → write
``<out>/<robot>/``: ``<prefix>.{c,h,json}``, the stateful API ``<prefix>_ctrl.{c,h}``, the
example program, its Makefile and the firmware start-up.

The output is deterministic: the same configuration and tool versions give the same
bytes (no dates, no machine paths).
"""

from __future__ import annotations

import json
import os
import tempfile
from dataclasses import dataclass
from pathlib import Path

import casadi as ca

from .. import __version__
from ..config import ControllerConfig
from ..control.functions import build_functions, n_operations
from ..control.joint import joint_gains
from ..errors import CodegenError
from ..laws import LAWS, law_at
from ..limits import Safety, plan_limits, safety_for
from ..model.robot import RobotModel, robot_for
from ..status import c_defines, c_doc
from . import qp, stateful, trig
from .c_text import render, silence_unused, to_single_precision
from .example import example_inputs, example_main
from .header import public_header
from .metadata import constrained_signature, metadata, signature

__all__ = ["EmitResult", "emit", "FILE_TEMPLATES", "FIRMWARE"]

#: Documentation templates prepended to CasADi's output: (template, suffix of <prefix>.<suffix>).
#: The header's paragraph on ``[output] gravity = "excluded"`` (none where gravity is included).
_GRAVITY_NOTE = (
    " * Torque convention: gravity excluded ([output] gravity). Every law's tau (and every stateful\n"
    " * step's) is a command the robot adds its own gravity compensation to: the torque the motors\n"
    " * must produce less {prefix}_gravity(q, dq) = g(q) and the joints' friction. The torque limits\n"
    " * bound the torque the motors produce, tau + {prefix}_gravity(q, dq).\n"
)
_DELAY_NOTE = (
    " * Delay compensated ([controller] delay = {delay}): the torque computed from the state measured\n"
    " * at step k acts from step k+{delay}. The laws that take w_flight (the accelerations commanded at\n"
    " * the last {delay} steps, oldest first; the stateful steps keep it) run on the state they predict\n"
    " * for then, and their desired inputs (qd_now, qd_preview, T_now, T_preview) are those of k+{delay}.\n"
)
DOC_TEMPLATES = (("header_doc.h.in", ".h"), ("source_doc.c.in", ".c"))
#: The stateful API, the example program and the firmware support: (template, output path).
FILE_TEMPLATES = (
    ("ctrl.h.in", "{prefix}_ctrl.h"),
    ("ctrl.c.in", "{prefix}_ctrl.c"),
    ("example_main.c.in", "example_main.c"),
    ("Makefile.in", "Makefile"),
    ("firmware/startup.c.in", "firmware/startup.c"),
    ("firmware/mps2.ld.in", "firmware/mps2.ld"),
)
#: Firmware targets by precision: CPU, FPU, QEMU machine.
FIRMWARE = {"double": ("cortex-m7", "fpv5-d16", "mps2-an500"), "float": ("cortex-m4", "fpv4-sp-d16", "mps2-an386")}


@dataclass(frozen=True)
class EmitResult:
    """Paths written by :func:`emit` and the metadata they carry."""

    folder: Path
    source: Path
    header: Path
    metadata_file: Path
    metadata: dict


def _write(path: Path, data: str) -> None:
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(data, encoding="utf-8", newline="\n")
    os.replace(tmp, path)


def _fmt_list(xs) -> str:
    return "[" + ", ".join(repr(float(x)) for x in xs) + "]"


def _casadi_c(cfg: ControllerConfig, functions: dict[str, ca.Function]) -> tuple[str, str]:
    """CasADi's ``.c`` and ``.h`` text for the functions."""
    base = cfg.output.prefix
    with tempfile.TemporaryDirectory() as tmp:
        try:
            gen = ca.CodeGenerator(f"{base}.c", {"with_header": True, "casadi_real": cfg.output.precision, "indent": 2})
            for f in functions.values():
                gen.add(f)
            gen.generate(tmp + os.sep)
        except RuntimeError as exc:  # pragma: no cover - CasADi internal failure
            raise CodegenError(f"CasADi code generation failed: {exc}") from exc
        return Path(tmp, f"{base}.c").read_text(encoding="utf-8"), Path(tmp, f"{base}.h").read_text(encoding="utf-8")


def _prepare(folder: Path) -> None:
    try:
        folder.mkdir(parents=True, exist_ok=True)
        probe = folder / ".write-test"
        probe.write_bytes(b"")
        probe.unlink()
    except OSError as exc:
        raise CodegenError(f"cannot write to the output folder {folder}: {exc.strerror}") from exc


def emit(cfg: ControllerConfig, out_root: str | os.PathLike) -> EmitResult:
    """Generate ``<out_root>/<robot>/`` for a configuration.

    Raises:
        CodegenError: the output folder cannot be written, or CasADi fails.
        RobotModelError: the configured robot cannot be loaded.

    """
    robot = robot_for(cfg)
    folder = Path(out_root) / cfg.name
    _prepare(folder)  # before the CasADi work: an output that cannot be written is refused at once
    functions = build_functions(robot, cfg)
    base = cfg.output.prefix
    c_text, h_text = _casadi_c(cfg, functions)

    gains = joint_gains(cfg)
    delay = cfg.controller.delay
    signatures = {law: signature(law, f, h_text, n_operations(f), delay) for law, f in functions.items()}
    fields = {
        "prefix": base,
        "robot": robot.name,
        "version": __version__,
        "n": robot.n,
        "joints": ", ".join(robot.joint_names),
        "frame": robot.frame,
        "dt": repr(cfg.controller.dt),
        "p": cfg.controller.p,
        "m": cfg.controller.m,
        "half_step": "yes" if cfg.controller.half_step else "no",
        "damping": repr(cfg.task.damping),
        "gamma_theta": _fmt_list(cfg.controller.gamma_theta),
        "gamma_w": _fmt_list(cfg.controller.gamma_w),
        "k_i": _fmt_list(cfg.controller.k_i),
        "k_row": "[" + ", ".join(f"{x:.17g}" for x in gains.k) + "]",
        "PREFIX": base.upper(),
        "gravity_note": (_GRAVITY_NOTE.format(prefix=base) if cfg.output.gravity == "excluded" else "")
        + (_DELAY_NOTE.format(delay=delay) if delay else ""),
        "math_note": (
            "Literals and math calls are in float (1.0e-01f, sinf), so that nothing computes in double"
            if cfg.output.precision == "float"
            else "sin and cos are mpci_sin and mpci_cos, defined below: one shared reduction, the same\n"
            " * bits on every target"
        ),
    }
    rendered = {suffix: render(name, **fields) for name, suffix in DOC_TEMPLATES}
    operations = {law: sig["operations"] for law, sig in signatures.items()}
    header = public_header(rendered[".h"], h_text, base, robot.n, cfg.controller.p, operations, cfg.controller.delay)
    source = rendered[".c"] + silence_unused(c_text)
    forms = {f"{base}_{law}": form for law, form in trig.forms().items()}
    source = to_single_precision(source) if cfg.output.precision == "float" else trig.use_own_trig(source, forms)
    files = {f"{base}.c": source, f"{base}.h": header}
    laws = stateful.stateful_laws(cfg.output.laws, cfg.controller.delay)
    # the limits of the stateful API, if there is one
    safety = safety_for(cfg, robot) if laws or cfg.constrained_laws else None
    work = {name: (sig["sz_iw"], sig["sz_w"]) for name, sig in signatures.items()}
    files.update(_stateful_files(robot, cfg, laws, safety, fields, work))
    limits = plan_limits(cfg, robot).as_array() if cfg.constrained_laws else None  # the C's n x 7 array
    if cfg.constrained_laws:
        files.update(qp.qp_files(cfg, robot.n, limits, fields, safety.pose_tolerance))

    signatures.update({law: constrained_signature(law, cfg, robot.n) for law in cfg.constrained_laws})
    every_stateful = laws + [law_at(law, cfg.controller.delay) for law in cfg.constrained_laws if LAWS[law].stateful]
    meta = metadata(cfg, robot, gains, safety, signatures, every_stateful, files)
    if cfg.constrained_laws:
        meta["constrained"] = qp.qp_metadata(cfg, robot.n, limits)
    paths = (folder / f"{base}.c", folder / f"{base}.h", folder / f"{base}.json")
    try:
        for name, text in files.items():
            (folder / name).parent.mkdir(parents=True, exist_ok=True)
            _write(folder / name, text)
        _write(paths[2], json.dumps(meta, indent=2, sort_keys=True, ensure_ascii=False) + "\n")
    except OSError as exc:
        raise CodegenError(f"cannot write the generated files in {folder}: {exc.strerror}") from exc
    return EmitResult(folder, paths[0], paths[1], paths[2], meta)


def _stateful_files(
    robot: RobotModel, cfg: ControllerConfig, laws: list, safety: Safety | None, fields: dict, work: dict
) -> dict:
    """The stateful API (``laws``, with ``safety``'s limits), example program, Makefile and start-up, rendered."""
    n = robot.n
    if laws and n > 32:
        raise CodegenError(f"robot {robot.name!r} has {n} joints: the stateful API's joint bit masks hold 32")
    inputs = example_inputs(robot, cfg.controller.dt, cfg.controller.p)
    data, body = example_main(laws, cfg.output.prefix, inputs, cfg.output.precision, cfg.constrained_laws)
    cpu, fpu, machine = FIRMWARE[cfg.output.precision]
    helpers = ""
    if laws:
        helpers = render(
            "ctrl_helpers.c.in",
            prefix=cfg.output.prefix,
            arrays=render("array_helpers.c.in", prefix=cfg.output.prefix),
            n=f"{cfg.output.prefix.upper()}_N",
            constants=stateful.constants(cfg.output.prefix, safety, cfg.output.precision),
            rigid=stateful.rigid_check(laws, cfg.output.prefix, safety, cfg.output.precision),
            **stateful.robot_torque_values(cfg.output.prefix, cfg.output.gravity == "excluded"),
        )
    values = dict(
        fields,
        helpers=helpers,
        real=cfg.output.precision,
        guard=f"{cfg.output.prefix.upper()}_CTRL_H",
        declarations=stateful.declarations(laws, cfg.output.prefix, n, work),
        implementations=stateful.implementations(laws, cfg.output.prefix, cfg.output.gravity == "excluded"),
        status_defines=c_defines(),
        status_doc=c_doc(),
        pose_tol=f"{safety.pose_tolerance:g}" if safety else "-",
        tau_limit_doc=_tau_limit_doc(cfg, safety),
        body=body,
        cpu=cpu,
        fpu=fpu,
        machine=machine,
        float_flags="-Wdouble-promotion -Wfloat-conversion " if cfg.output.precision == "float" else "",
        float_flags_host=" -Wdouble-promotion -Wfloat-conversion" if cfg.output.precision == "float" else "",
        qp_src=f"{cfg.output.prefix}_qp.c" if cfg.constrained_laws else "",
        qp_include=f'#include "{cfg.output.prefix}_qp.h"\n' if cfg.constrained_laws else "",
        qp_helpers=render("example_qp_helpers.c.in") if cfg.constrained_laws else "",
    )
    out = {target.format(prefix=cfg.output.prefix): render(name, **values) for name, target in FILE_TEMPLATES}
    inputs_h = f"/* The recorded input sequence of example_main.c (mpci-codegen {__version__}). */\n" + data
    out["example_inputs.h"] = to_single_precision(inputs_h) if cfg.output.precision == "float" else inputs_h
    return out


def _tau_limit_doc(cfg: ControllerConfig, safety) -> str:
    if safety is None:
        return "-"
    source = {"urdf": "the URDF effort limits", "none": "INFINITY (no limit)"}.get(
        cfg.safety.torque_limit, "the configured values"
    )
    return source + " (" + ", ".join(f"{x:g}" for x in safety.tau_max) + ")"
