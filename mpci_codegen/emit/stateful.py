"""The stateful C API over the raw CasADi functions: ``<prefix>_ctrl.h`` and ``<prefix>_ctrl.c``.

For each stateful law of the registry (:data:`mpci_codegen.laws.LAWS`) a struct keeps what
lives between steps (the law's carried state, its safety flags, CasADi's work arrays sized
by its ``*_SZ_*`` macros), with ``<prefix>_<law>_init``, ``_set_torque_limit``, ``_step``
and ``_ctrl_size``. Everything here is derived from the law's entry: the struct's fields
(:func:`struct_fields`, also written into the JSON metadata, from which the runtime builds
its ctypes mirror), the step's arguments, its checks and its state updates. Rendered by
:mod:`mpci_codegen.emit.generate` into ``templates/ctrl.h.in`` and ``ctrl.c.in``.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

from ..laws import LAWS, Law
from ..status import CODES
from .c_text import literal, render

__all__ = [
    "Field",
    "struct_fields",
    "struct_body",
    "constants",
    "rigid_check",
    "declarations",
    "implementations",
    "stateful_laws",
]


@dataclass(frozen=True)
class Field:
    """One field of a controller struct.

    Attributes:
        name: the field's name.
        ctype: ``"real"`` (``casadi_real``), ``"int"``, ``"ulong"`` (``unsigned long``) or
            ``"uchar"`` (``unsigned char``) or ``"casadi_int"``.
        count: elements (0 for a scalar).
        size: the element count as C text (a macro expression), ``""`` for a scalar.
        doc: the field's comment.

    """

    name: str
    ctype: str
    count: int
    size: str
    doc: str

    def as_json(self) -> dict:
        """The field as JSON values (the runtime's ctypes mirror reads them)."""
        return asdict(self)


_C_TYPE = {
    "real": "casadi_real",
    "int": "int",
    "ulong": "unsigned long",
    "uchar": "unsigned char",
    "casadi_int": "casadi_int",
}


def stateful_laws(laws) -> list[Law]:
    """The stateful CasADi laws among ``laws`` (names), in registry order (the constrained ones: :mod:`.qp`)."""
    return [LAWS[name] for name in LAWS if name in laws and LAWS[name].stateful and LAWS[name].kind == "casadi"]


def struct_fields(law: Law, prefix: str, n: int, sz_iw: int, sz_w: int) -> list[Field]:
    """The fields of ``<prefix>_<law>_ctrl``, in order."""
    s = f"{prefix}_{law.name}"
    N = f"{prefix.upper()}_N"  # noqa: N806 - the C macro
    fields = []
    for carry in law.carries:
        arg = law.arg(carry.name)
        if carry.init:
            doc = f"{carry.doc} [{arg.unit}] (valid when has_{carry.name})"
            fields.append(Field(carry.name, "real", n, N, doc))
            fields.append(Field(f"has_{carry.name}", "int", 0, "", "0 until the first step: then theta_d starts at q"))
        else:
            fields.append(Field(carry.name, "real", n, N, f"{carry.doc} [{arg.unit}]"))
    for output, _status in law.warns:
        fields.append(Field(output, "int", 0, "", f"{law.arg(output).doc} at the last step"))
    fields += [
        Field("tau_max", "real", n, N, "torque limits [N*m], > 0, INFINITY: none; see _set_torque_limit"),
        Field("anti_windup", "int", 0, "", "1: conditional integration of z while saturated (MPC-I laws)"),
        Field("saturated", "ulong", 0, "", "bit j: tau_j was clamped by the last step (0 after an error)"),
        Field("outside", "ulong", 0, "", "bit j: q_j outside the URDF limits at the last step (0 after an error)"),
        Field("iw", "casadi_int", max(1, sz_iw), f"{s}_SZ_IW > 0 ? {s}_SZ_IW : 1", ""),
        Field("w", "real", max(1, sz_w), f"{s}_SZ_W > 0 ? {s}_SZ_W : 1", ""),
    ]
    return fields


def struct_body(fields: list[Field]) -> str:
    """The struct's field lines, comments aligned in one column."""
    decls = [f"{_C_TYPE[f.ctype]} {f.name}" + (f"[{f.size}]" if f.size else "") + ";" for f in fields]
    pairs = list(zip(decls, fields, strict=True))
    width = max(len(d) for d, f in pairs if f.doc) + 1
    return "\n".join(f"  {d:<{width}}/* {f.doc} */" if f.doc else f"  {d}" for d, f in pairs)


def constants(prefix: str, safety, real: str) -> str:
    """The limits of ``<prefix>_ctrl.c``: default torque limits, URDF joint limits, pose tolerance."""

    def arr(name, values):
        return (
            f"static const casadi_real {prefix}_{name}[{prefix.upper()}_N] = {{"
            + ", ".join(literal(v, real) for v in values)
            + "};\n"
        )

    return (
        arr("tau_max_default", safety.tau_max)
        + arr("q_min", safety.q_min)
        + arr("q_max", safety.q_max)
        + f"static const int {prefix}_anti_windup_default = {int(safety.anti_windup)};\n"
    )


def rigid_check(laws: list[Law], prefix: str, safety, real: str) -> str:
    """The pose check of ``<prefix>_ctrl.c`` (``templates/ctrl_rigid.c.in``), if a law takes poses."""
    if not any(a.pose for law in laws for a in law.user_inputs):
        return ""
    return render("ctrl_rigid.c.in", prefix=prefix, pose_tol_literal=literal(safety.pose_tolerance, real))


def _sizes(law: Law, prefix: str) -> dict[str, str]:
    """Each argument's element count as a C expression of the header's macros."""
    return {a.name: a.c_size(prefix) for a in law.inputs + law.outputs}


def _init_params(law: Law, n: str) -> str:
    return "".join(f", const casadi_real {c.init}[{n}]" for c in law.carries if c.init)


def _init_doc(law: Law) -> str:
    if any(c.init for c in law.carries):
        return (
            "/* Reset: z = 0; qd0 = the initial theta_d [rad], or NULL to start at the first measured q\n"
            "   (MPCI_ERR_NONFINITE_INPUT and nothing changed if it holds NaN or Inf);\n"
            "   the limits and anti-windup of the configuration. */"
        )
    if law.carries:
        return "/* Reset: z = 0; the limits and anti-windup of the configuration. */"
    return "/* Reset: the torque limits of the configuration. */"


def declarations(laws: list[Law], prefix: str, n: int, work: dict[str, tuple[int, int]]) -> str:
    """The structs and prototypes of ``<prefix>_ctrl.h`` (``work``: CasADi's ``(sz_iw, sz_w)`` per law)."""
    blocks = []
    N = f"{prefix.upper()}_N"  # noqa: N806 - the C macro
    for law in laws:
        s = f"{prefix}_{law.name}"
        size = _sizes(law, prefix)
        fields = struct_body(struct_fields(law, prefix, n, *work[law.name]))
        params = "".join(f", const casadi_real {a.name}[{size[a.name]}]" for a in law.user_inputs)
        names = ", ".join(a.name for a in law.user_inputs)
        blocks.append(
            f"/* {law.name}: see {prefix}.h for the law. */\n"
            f"typedef struct {{\n{fields}\n}} {s}_ctrl;\n\n"
            f"{_init_doc(law)}\n"
            f"int {s}_init({s}_ctrl* c{_init_params(law, N)});\n"
            f"/* Torque limits [N*m], each > 0 (INFINITY: none): MPCI_OK, or MPCI_ERR_BAD_LIMIT and no change. */\n"
            f"int {s}_set_torque_limit({s}_ctrl* c, const casadi_real tau_max[{N}]);\n"
            f"/* One control step: inputs {names}; output tau[{N}] [N*m]. */\n"
            f"int {s}_step({s}_ctrl* c{params}, casadi_real tau[{N}]);\n"
            f"/* sizeof({s}_ctrl), for bindings that allocate it. */\n"
            f"size_t {s}_ctrl_size(void);\n"
        )
    return "\n".join(blocks)


def implementations(laws: list[Law], prefix: str) -> str:
    """The function bodies of ``<prefix>_ctrl.c``."""
    pf = prefix
    n = f"{prefix.upper()}_N"  # the C macro of the joint count
    blocks = []
    for law in laws:
        s = f"{prefix}_{law.name}"
        size = _sizes(law, prefix)
        carried = {c.name: c for c in law.carries}
        updates = {c.update: c.name for c in law.carries}
        init_body = []
        for c in law.carries:  # a non-finite initial value is refused before anything changes
            if c.init:
                init_body.append(f"  if ({c.init} && !{pf}_all_finite({c.init}, {n})) return MPCI_ERR_NONFINITE_INPUT;")
        for c in law.carries:
            if c.init:
                init = c.init
                init_body.append(f"  if ({init}) {{ {pf}_copy(c->{c.name}, {init}, {n}); c->has_{c.name} = 1; }}")
                init_body.append(f"  else {{ {pf}_zero(c->{c.name}, {n}); c->has_{c.name} = 0; }}")
            else:
                init_body.append(f"  {pf}_zero(c->{c.name}, {n});")
        init_body += [f"  c->{out} = 0;" for out, _ in law.warns]
        init_body.append(f"  {pf}_copy(c->tau_max, {pf}_tau_max_default, {n});")
        init_body.append(f"  c->anti_windup = {pf}_anti_windup_default;")
        init_body.append("  c->saturated = 0;")
        init_body.append("  c->outside = 0;")
        user = law.user_inputs
        params = "".join(f", const casadi_real {a.name}[{size[a.name]}]" for a in user)
        null_checks = " || ".join(["!c", "!tau"] + [f"!{a.name}" for a in user])
        finite = " ||\n      ".join(f"!{pf}_all_finite({a.name}, {size[a.name]})" for a in user)
        rigid = [f"!{pf}_rigid({a.name}, {a.c_poses(prefix)})" for a in user if a.pose]
        pose_check = (
            f"""  if ({" || ".join(rigid)}) {{
    {pf}_zero(tau, {n});
    return MPCI_ERR_BAD_POSE;
  }}
"""
            if rigid
            else ""
        )
        outs = [(a.name, size[a.name], "tau" if a.name == "tau" else f"out_{a.name}") for a in law.outputs]
        locals_ = "".join(f"  casadi_real out_{nm}[{sz}];\n" for nm, sz, _ in outs if nm != "tau")
        args = []
        for a in law.inputs:
            c = carried.get(a.name)
            if c is None:
                args.append(a.name)
            elif c.init:
                args.append(f"c->has_{c.name} ? c->{c.name} : q")
            else:
                args.append(f"c->{c.name}")
        out_checks = " ||\n      ".join(f"!{pf}_all_finite({var}, {sz})" for nm, sz, var in outs)
        z_args = "c->z, out_z_next" if "z" in carried else "NULL, NULL"
        commits = [f"  c->saturated = {pf}_saturate(tau, c->tau_max, {z_args}, c->anti_windup);"]
        for nm, sz, var in outs:
            if nm in updates:
                commits.append(f"  {pf}_copy(c->{updates[nm]}, {var}, {sz});")
        commits += [f"  c->has_{c.name} = 1;" for c in law.carries if c.init]
        commits.append("  c->outside = outside;")  # set only on success, like the state
        flags = ["(c->saturated ? MPCI_WARN_SATURATED : 0)", "(outside ? MPCI_WARN_JOINT_LIMIT : 0)"]
        for out, status in law.warns:
            assert status in CODES, status
            commits.append(f"  c->{out} = (int)out_{out}[0];")
            flags.insert(0, f"(c->{out} > 0 ? MPCI_{status} : 0)")
        ret = " | ".join(flags)
        arg_lines = "".join(f"  arg[{i}] = {a};\n" for i, a in enumerate(args))
        res_lines = "".join(f"  res[{i}] = {var};\n" for i, (_, _, var) in enumerate(outs))
        init_params = _init_params(law, n)
        blocks.append(f"""
int {s}_init({s}_ctrl* c{init_params}) {{
  if (!c) return MPCI_ERR_NULL;
{chr(10).join(init_body)}
  return MPCI_OK;
}}

int {s}_set_torque_limit({s}_ctrl* c, const casadi_real tau_max[{n}]) {{
  if (!c || !tau_max) return MPCI_ERR_NULL;
  if (!{pf}_limits_ok(tau_max)) return MPCI_ERR_BAD_LIMIT;
  {pf}_copy(c->tau_max, tau_max, {n});
  return MPCI_OK;
}}

size_t {s}_ctrl_size(void) {{ return sizeof({s}_ctrl); }}

int {s}_step({s}_ctrl* c{params}, casadi_real tau[{n}]) {{
{locals_}  const casadi_real* arg[{s}_SZ_ARG];
  casadi_real* res[{s}_SZ_RES];
  unsigned long outside;
  if ({null_checks}) return MPCI_ERR_NULL;
  c->saturated = 0; /* the flags describe this call, also when it fails */
  c->outside = 0;
  if ({finite}) {{
    {pf}_zero(tau, {n});
    return MPCI_ERR_NONFINITE_INPUT;
  }}
  if (!{pf}_limits_ok(c->tau_max)) {{
    {pf}_zero(tau, {n});
    return MPCI_ERR_BAD_LIMIT;
  }}
{pose_check}  outside = {pf}_outside(q);
{arg_lines}{res_lines}  {s}(arg, res, c->iw, c->w, 0);
  if ({out_checks}) {{
    {pf}_zero(tau, {n});
    return MPCI_ERR_NONFINITE_OUTPUT;
  }}
{chr(10).join(commits)}
  return {ret};
}}
""")
    return "".join(blocks)
