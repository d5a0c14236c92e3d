"""Stage 4 of the pipeline: emit the control laws as one C file and one header.

Code generation follows four separate steps: validate (the configuration is a
validated :class:`~mpci_codegen.config.ControllerConfig`) → build the CasADi functions
(:mod:`mpci_codegen.laws`) → generate C with CasADi and render the documentation
templates of ``templates/`` → write ``<out>/<robot>/<prefix>.{c,h,json}``.

The output is deterministic: the same configuration and tool versions give the same
bytes (no dates, no machine paths). The JSON holds the configuration, the robot data,
the gains, each function's signature and operation count, and SHA-256 digests.
"""

from __future__ import annotations

import hashlib
import json
import os
import re
import tempfile
from dataclasses import asdict, dataclass
from pathlib import Path
from string import Template

import casadi as ca
import pinocchio as pin

from . import __version__, stateful, trig
from .config import ControllerConfig
from .errors import CodegenError
from .inputs import UNITS
from .laws import build_functions, joint_gains, n_operations
from .robot import ROBOTS, RobotModel, load_robot
from .safety import Safety, safety_for, safety_metadata

__all__ = ["EmitResult", "emit", "templates_dir", "load_metadata", "robot_for"]

#: Documentation templates prepended to CasADi's output: (template, suffix of <prefix>.<suffix>).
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

_MATH = "sin|cos|tan|asin|acos|atan|atan2|sinh|cosh|tanh|exp|log|sqrt|pow|fabs|floor|ceil|fmod|fmin|fmax|erf"
_MATH_CALL = re.compile(rf"(?<![\w.])({_MATH})\(")
_LITERAL = re.compile(r"(?<![\w.])(\d+\.\d+e[+-]\d+)(?![\w.])")
_BARE = re.compile(r"(?<=[(=*+\-/, ])(\d+\.)(?=[*+\-/); ])")  # CasADi's ``2.*a1``
_TEST = re.compile(r"\((a\d+)\?")
_NOT = re.compile(r"\(!(a\d+)\)")


def to_single_precision(source: str) -> str:
    """Make CasADi's ``casadi_real = float`` output compute in float only.

    CasADi still prints double literals and calls double math (``1.0e-01``, ``2.*a1``,
    ``sin(``): they become ``1.0e-01f``, ``2.f*a1`` and ``sinf(``. Its tests of a real as a truth value
    (``(a1?a2:0)``, ``(!a1)``) become explicit comparisons with 0 (the same for every
    value, NaN included), which clang's ``-Wfloat-conversion`` asks for. Checked by
    compiling with ``-Wdouble-promotion -Wfloat-conversion -Werror`` (gcc and clang).
    """
    source = _MATH_CALL.sub(r"\1f(", _BARE.sub(r"\1f", _LITERAL.sub(r"\1f", source)))
    return _NOT.sub(r"(\1==0)", _TEST.sub(r"(\1!=0?", source))


_MEANING = {
    "rnea": "inverse dynamics tau = M(q) ddq + h(q, dq) (recursive Newton-Euler)",
    "fk": "homogeneous pose T of the end-effector frame in the base frame",
    "joint_mpc": "joint-space MPC, eqs (29), (33), (36)",
    "joint_mpci": "joint-space MPC-I, Algorithm 1: z_next = z + (qd_now - q) dt, then (53), (62), (61)",
    "task_nik": "task-space MPC-I_NIK, Algorithm 2: joint preview by (68)-(69) from the measured pose, then MPC-I",
    "task_ik": "task-space MPC-I_IK, eq (65): joint preview by closed-form UR inverse kinematics, then MPC-I",
}


@dataclass(frozen=True)
class EmitResult:
    """Paths written by :func:`emit` and the metadata they carry."""

    folder: Path
    source: Path
    header: Path
    metadata_file: Path
    metadata: dict


def templates_dir() -> Path:
    """The project's ``templates/`` folder (beside the package, in an editable install)."""
    path = Path(__file__).resolve().parent.parent / "templates"
    if not path.is_dir():
        raise CodegenError(
            f"the templates folder is missing (looked in {path}): install mpci-codegen from its "
            "source tree with 'pip install -e .'"
        )
    return path


def robot_for(cfg: ControllerConfig) -> RobotModel:
    """Load the robot a configuration names."""
    if cfg.robot is not None:
        return load_robot(cfg.robot, frame=cfg.frame, locked_joints=cfg.locked_joints)
    return load_robot(urdf=cfg.urdf, frame=cfg.frame, locked_joints=cfg.locked_joints)


def _shape(sp: ca.Sparsity) -> list[int]:
    return [sp.size1(), sp.size2()]


def _signature(f: ca.Function, header: str) -> dict:
    def side(names, sparsity):
        return [{"name": nm, "shape": _shape(sparsity(i)), "unit": UNITS.get(nm, "")} for i, nm in enumerate(names)]

    return {
        "symbol": f.name(),
        "inputs": side(f.name_in(), f.sparsity_in),
        "outputs": side(f.name_out(), f.sparsity_out),
        "operations": n_operations(f),
        "sz_w": _macro(header, f"{f.name()}_SZ_W"),
        "sz_iw": _macro(header, f"{f.name()}_SZ_IW"),
    }


def _macro(header: str, name: str) -> int:
    """The value of ``#define name N`` in CasADi's header (the C work sizes)."""
    match = re.search(rf"^#define {name} (\d+)$", header, re.M)
    if match is None:  # pragma: no cover - CasADi always writes them
        raise CodegenError(f"CasADi's header has no {name}")
    return int(match.group(1))


def _api_doc(signatures: dict[str, dict]) -> str:
    lines = []
    for law, sig in signatures.items():

        def fmt(items):
            return ", ".join(f"{x['name']}[{x['shape'][0]}x{x['shape'][1]}]" for x in items)

        lines.append(f" * {sig['symbol']}({fmt(sig['inputs'])}) -> ({fmt(sig['outputs'])})")
        lines.append(f" *     {_MEANING[law]}; {sig['operations']} operations.")
    return "\n".join(lines)


_STATIC_FN = re.compile(
    r"^(static int casadi_f\d+\(const casadi_real\*\* arg, casadi_real\*\* res, "
    r"casadi_int\* iw, casadi_real\* w, int mem\) \{\n)",
    re.M,
)
_RELEASE_FN = re.compile(r"^(CASADI_SYMBOL_EXPORT void \w+_release\(int mem\) \{\n)", re.M)


def _silence_unused(source: str) -> str:
    """Mark CasADi's unused parameters as used, for -Wextra -Werror."""
    source = _STATIC_FN.sub(r"\1  (void)iw; (void)w; (void)mem;\n", source)
    return _RELEASE_FN.sub(r"\1  (void)mem;\n", source)


def _robot_source(robot: RobotModel, cfg: ControllerConfig) -> str:
    if cfg.robot is not None:
        return f"example-robot-data:{ROBOTS[cfg.robot].urdf}"
    digest = hashlib.sha256(Path(robot.urdf).read_bytes()).hexdigest()
    return f"{Path(robot.urdf).name} (sha256 {digest})"


def _write(path: Path, data: str) -> None:
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(data, encoding="utf-8", newline="\n")
    os.replace(tmp, path)


def _fmt_list(xs) -> str:
    return "[" + ", ".join(repr(float(x)) for x in xs) + "]"


def emit(cfg: ControllerConfig, out_root: str | os.PathLike) -> EmitResult:
    """Generate ``<out_root>/<robot>/<prefix>.c``, ``.h`` and ``.json`` for a configuration.

    Raises:
        CodegenError: the output folder cannot be written, or CasADi fails.
        RobotModelError: the configured robot cannot be loaded.

    """
    robot = robot_for(cfg)
    functions = build_functions(robot, cfg)
    folder = Path(out_root) / cfg.name
    try:
        folder.mkdir(parents=True, exist_ok=True)
        probe = folder / ".write-test"
        probe.write_bytes(b"")
        probe.unlink()
    except OSError as exc:
        raise CodegenError(f"cannot write to the output folder {folder}: {exc.strerror}") from exc

    base = cfg.prefix
    with tempfile.TemporaryDirectory() as tmp:
        try:
            gen = ca.CodeGenerator(f"{base}.c", {"with_header": True, "casadi_real": cfg.precision, "indent": 2})
            for f in functions.values():
                gen.add(f)
            gen.generate(tmp + os.sep)
        except RuntimeError as exc:  # pragma: no cover - CasADi internal failure
            raise CodegenError(f"CasADi code generation failed: {exc}") from exc
        c_text = Path(tmp, f"{base}.c").read_text(encoding="utf-8")
        h_text = Path(tmp, f"{base}.h").read_text(encoding="utf-8")

    gains = joint_gains(cfg)
    signatures = {law: _signature(f, h_text) for law, f in functions.items()}
    fields = {
        "prefix": base,
        "robot": robot.name,
        "version": __version__,
        "n": robot.n,
        "joints": ", ".join(robot.joint_names),
        "frame": robot.frame,
        "dt": repr(cfg.dt),
        "p": cfg.p,
        "m": cfg.m,
        "half_step": "yes" if cfg.half_step else "no",
        "damping": repr(cfg.damping),
        "gamma_theta": _fmt_list(cfg.gamma_theta),
        "gamma_w": _fmt_list(cfg.gamma_w),
        "k_i": _fmt_list(cfg.k_i),
        "k_row": "[" + ", ".join(f"{x:.17g}" for x in gains.k) + "]",
        "api": _api_doc(signatures),
        "math_note": (
            "Literals and math calls are in float (1.0e-01f, sinf), so that nothing computes in double"
            if cfg.precision == "float"
            else "sin and cos are mpci_sin and mpci_cos, defined below: one shared reduction, the same\n"
            " * bits on every target"
        ),
    }
    tdir = templates_dir()
    rendered = {
        suffix: Template((tdir / name).read_text(encoding="utf-8")).substitute(fields) for name, suffix in DOC_TEMPLATES
    }
    guard = f"{base.upper()}_H"
    header = rendered[".h"] + f"#ifndef {guard}\n#define {guard}\n\n" + h_text + f"\n#endif /* {guard} */\n"
    source = rendered[".c"] + _silence_unused(c_text)
    forms = {f"{base}_{law}": form for law, form in trig.FORMS.items()}
    source = to_single_precision(source) if cfg.precision == "float" else trig.use_own_trig(source, forms)
    files = {f"{base}.c": source, f"{base}.h": header}
    laws = stateful.laws_from(signatures, cfg.prefix)
    safety = safety_for(cfg, robot) if laws else None  # the limits of the stateful API, if there is one
    files.update(_stateful_files(robot, cfg, laws, safety, fields, tdir))

    metadata = {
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
        "files": {name: hashlib.sha256(text.encode()).hexdigest() for name, text in sorted(files.items())},
    }
    paths = (folder / f"{base}.c", folder / f"{base}.h", folder / f"{base}.json")
    try:
        for name, text in files.items():
            (folder / name).parent.mkdir(parents=True, exist_ok=True)
            _write(folder / name, text)
        _write(paths[2], json.dumps(metadata, indent=2, sort_keys=True, ensure_ascii=False) + "\n")
    except OSError as exc:
        raise CodegenError(f"cannot write the generated files in {folder}: {exc.strerror}") from exc
    return EmitResult(folder, paths[0], paths[1], paths[2], metadata)


def _stateful_files(
    robot: RobotModel, cfg: ControllerConfig, laws: list, safety: Safety | None, fields: dict, tdir: Path
) -> dict:
    """The stateful API (``laws``, with ``safety``'s limits), example program, Makefile and start-up, rendered."""
    from .reference import Reference

    n = robot.n
    if laws and n > 32:
        raise CodegenError(f"robot {robot.name!r} has {n} joints: the stateful API's joint bit masks hold 32")
    inputs = stateful.example_inputs(Reference(robot, cfg), cfg.dt, cfg.p)
    data, body = stateful.example_main(laws, inputs, n, cfg.precision)
    cpu, fpu, machine = FIRMWARE[cfg.precision]
    helpers = ""
    if laws:
        helper_values = dict(
            prefix=cfg.prefix,
            n=n,
            constants=stateful.constants(cfg.prefix, safety, cfg.precision),
            rigid=stateful.rigid_check(
                (tdir / "ctrl_rigid.c.in").read_text(encoding="utf-8"), laws, cfg.prefix, safety, cfg.precision
            ),
        )
        helpers = Template((tdir / "ctrl_helpers.c.in").read_text(encoding="utf-8")).substitute(helper_values)
    values = dict(
        fields,
        helpers=helpers,
        real=cfg.precision,
        guard=f"{cfg.prefix.upper()}_CTRL_H",
        PREFIX=cfg.prefix.upper(),
        declarations=stateful.declarations(laws, n),
        implementations=stateful.implementations(laws, n),
        pose_tol=f"{safety.pose_tolerance:g}" if safety else "-",
        tau_limit_doc=_tau_limit_doc(cfg, safety),
        body=body,
        cpu=cpu,
        fpu=fpu,
        machine=machine,
        float_flags="-Wdouble-promotion -Wfloat-conversion " if cfg.precision == "float" else "",
        float_flags_host=" -Wdouble-promotion -Wfloat-conversion" if cfg.precision == "float" else "",
    )
    out = {}
    for name, target in FILE_TEMPLATES:
        out[target.format(prefix=cfg.prefix)] = Template((tdir / name).read_text(encoding="utf-8")).substitute(values)
    inputs_h = f"/* The recorded input sequence of example_main.c (mpci-codegen {__version__}). */\n" + data
    out["example_inputs.h"] = to_single_precision(inputs_h) if cfg.precision == "float" else inputs_h
    return out


def _tau_limit_doc(cfg: ControllerConfig, safety) -> str:
    if safety is None:
        return "-"
    source = {"urdf": "the URDF effort limits", "none": "INFINITY (no limit)"}.get(
        cfg.torque_limit, "the configured values"
    )
    return source + " (" + ", ".join(f"{x:g}" for x in safety.tau_max) + ")"


def load_metadata(folder: str | os.PathLike) -> dict:
    """Read the ``<prefix>.json`` of a generated folder."""
    folder = Path(folder)
    files = sorted(folder.glob("*.json"))
    if len(files) != 1:
        raise CodegenError(
            f"{folder} should hold exactly one generated <prefix>.json, found {len(files)}: run 'make codegen'"
        )
    return json.loads(files[0].read_text(encoding="utf-8"))
