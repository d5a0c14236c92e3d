"""The stateful C API over the raw CasADi functions: ``<prefix>_ctrl.h`` and ``<prefix>_ctrl.c``.

For each stateful law of the registry (:data:`mpci_codegen.laws.LAWS`) a struct keeps what
lives between steps (the law's carried state, its safety flags, CasADi's work arrays sized
by its ``*_SZ_*`` macros), with ``<prefix>_<law>_init``, ``_set_torque_limit``, ``_step``
and ``_ctrl_size``. Everything here is derived from the law's entry: the struct's fields
(:func:`struct_fields`, also written into the JSON metadata, from which the runtime builds
its ctypes mirror), the step's arguments, its checks and its state updates: the values of
``templates/ctrl_law.c.in``, rendered once per law into ``ctrl.c.in`` (the structs and
prototypes into ``ctrl.h.in``) by :mod:`mpci_codegen.emit.generate`.

The checks every controller's step makes are one set of fragments, for these laws and the
constrained ones (``qp_joint.c.in``, ``qp_task.c.in`` through :func:`qp_checks`):
``check_null.c.in`` (NULL pointers), ``check_refuse.c.in`` (non-finite inputs, invalid limits,
non-rigid poses, non-finite outputs: ``tau`` zeroed and the status returned) and
``ctrl_set.c.in`` (the limit setter and ``_ctrl_size``). The saturation, anti-windup and
joint-limit bits are each kind's own: ``ctrl_helpers.c.in``'s ``_saturate`` and ``_outside``
against the configuration's limits here, the plan's ``_qp_law`` and integral rule against the
``limits`` argument there.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

from ..laws import LAWS, Law, law_at
from ..status import CODES
from .c_text import literal, render

__all__ = [
    "Field",
    "carry_fields",
    "struct_fields",
    "struct_body",
    "constants",
    "rigid_check",
    "declarations",
    "input_checks",
    "setter",
    "qp_checks",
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


def stateful_laws(laws, delay: int = 0) -> list[Law]:
    """The stateful CasADi laws among ``laws`` (names), in registry order, as emitted with ``delay`` (:func:`law_at`).

    The constrained ones: :mod:`.qp`.
    """
    return [
        law_at(name, delay) for name in LAWS if name in laws and LAWS[name].stateful and LAWS[name].kind == "casadi"
    ]


def carry_fields(law: Law, prefix: str, n: int, p: int = 1, m: int | None = None) -> list[Field]:
    """The struct fields of a law's carried state, each with its ``has_`` flag where ``_init`` may leave it unset.

    The first fields of every controller struct, of either kind of law (``p``, ``m``: the
    horizons, for a carry sized by them: the constrained plan's warm start).
    """
    fields = []
    for carry in law.carries:
        arg = law.arg(carry.name)
        rows, cols = arg.shape(n, p, m)
        count, size = rows * cols, arg.c_size(prefix)
        doc = f"{carry.doc} [{arg.unit}]"
        if carry.init:
            fields.append(Field(carry.name, "real", count, size, f"{doc} (valid when has_{carry.name})"))
            fields.append(Field(f"has_{carry.name}", "int", 0, "", "0 until the first step: then theta_d starts at q"))
        else:
            fields.append(Field(carry.name, "real", count, size, doc))
    return fields


def struct_fields(law: Law, prefix: str, n: int, sz_iw: int, sz_w: int) -> list[Field]:
    """The fields of ``<prefix>_<law>_ctrl``, in order."""
    s = f"{prefix}_{law.name}"
    N = f"{prefix.upper()}_N"  # noqa: N806 - the C macro
    fields = carry_fields(law, prefix, n)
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


def _condition(items: list[str], one_per_line: bool) -> str:
    """``items`` joined by ``||`` in an ``if``: one per line, or as many as fit in 120 columns."""
    lines: list[list[str]] = [[]]
    for k, item in enumerate(items):
        trial = " || ".join([*lines[-1], item]) + (") {" if k == len(items) - 1 else " ||")
        if lines[-1] and (one_per_line or len("  if (") + len(trial) > 120):
            lines.append([])
        lines[-1].append(item)
    return " ||\n      ".join(" || ".join(line) for line in lines)


def input_checks(
    prefix: str, pointers: list[str], checked, limit: str, sizes: str, n: str, one_per_line: bool
) -> dict[str, str]:
    """The input checks every step shares, of either kind of law (``templates/check_*.c.in``).

    ``pointers``: the arguments that must not be NULL; ``checked``: the :class:`~mpci_codegen.laws.Arg`
    inputs that must be finite (and rigid, for poses), their sizes in the macros of ``sizes``
    (``prefix`` for ``<prefix>_ctrl.c``, ``"Q"`` for the constrained file's); ``limit``: the
    condition of invalid limits; ``n``: the joint count's macro (``tau`` is zeroed on refusal).
    Returns the ``null``, ``finite``, ``limit`` and ``pose`` checks, each a C block.
    """
    null = " || ".join(f"!{p}" for p in pointers)
    wrap = " " if len(f"  if ({null}) return MPCI_ERR_NULL;") <= 120 else "\n    "
    finite = [f"!{prefix}_all_finite({a.name}, {a.c_size(sizes)})" for a in checked]
    rigid = [f"!{prefix}_rigid({a.name}, {a.c_poses(sizes)})" for a in checked if a.pose]

    def refuse(condition: str, status: str) -> str:
        return render("check_refuse.c.in", prefix=prefix, n=n, condition=condition, status=f"MPCI_{status}")

    return {
        "null": render("check_null.c.in", pointers=null, wrap=wrap),
        "finite": refuse(_condition(finite, one_per_line), "ERR_NONFINITE_INPUT"),
        "limit": refuse(limit, "ERR_BAD_LIMIT"),
        "pose": refuse(" || ".join(rigid), "ERR_BAD_POSE") if rigid else "",
    }


def setter(prefix: str, law: Law, setter_name: str, arg: str, size: str, valid: str) -> str:
    """A controller's limit setter and ``_ctrl_size`` (``templates/ctrl_set.c.in``), of either kind of law."""
    s = f"{prefix}_{law.name}"
    return render("ctrl_set.c.in", prefix=prefix, s=s, setter=setter_name, arg=arg, size=size, valid=valid)


def qp_checks(law: Law, prefix: str) -> dict[str, str]:
    """The checks of a constrained law's function (``raw_*``) and step (``step_*``) and its setter.

    The values of ``templates/qp_joint.c.in`` and ``qp_task.c.in``: the function takes every
    input and output and its ``limits``, the step the caller's inputs and the struct's limits.
    """
    raw = [a for a in law.inputs if a.name != "limits"]
    every = [a.name for a in law.inputs + law.outputs]
    values = {}
    for kind, pointers, checked, limits in (
        ("raw", every, raw, "limits"),
        ("step", ["c", "tau", *(a.name for a in law.user_inputs)], law.user_inputs, "c->limits"),
    ):
        checks = input_checks(prefix, pointers, checked, f"!{prefix}_qp_limits_ok({limits})", "Q", "Q_N", False)
        values.update({f"{kind}_{key}": text for key, text in checks.items()})
    values["set_limits"] = setter(prefix, law, "set_limits", "limits", "Q_N * Q_LIM_COLS", f"{prefix}_qp_limits_ok")
    return dict(values, prefix=prefix)


def _init_body(law: Law, pf: str, n: str) -> str:
    """The resets of ``_init`` before the limits: the carried state and the warnings' last values."""
    lines = [
        f"  if ({c.init} && !{pf}_all_finite({c.init}, {n})) return MPCI_ERR_NONFINITE_INPUT;"
        for c in law.carries  # a non-finite initial value is refused before anything changes
        if c.init
    ]
    for c in law.carries:
        if c.init:
            lines.append(f"  if ({c.init}) {{ {pf}_copy(c->{c.name}, {c.init}, {n}); c->has_{c.name} = 1; }}")
            lines.append(f"  else {{ {pf}_zero(c->{c.name}, {n}); c->has_{c.name} = 0; }}")
        else:
            a = law.arg(c.name)
            lines.append(f"  {pf}_zero(c->{c.name}, {n if (a.rows, a.cols) == ('n', '1') else a.c_size(pf)});")
    lines += [f"  c->{out} = 0;" for out, _ in law.warns]
    return "".join(line + "\n" for line in lines)


def robot_torque_values(prefix: str, excluded: bool) -> dict[str, str]:
    """The values of ``templates/ctrl_helpers.c.in`` for the torque convention (``[output] gravity``).

    Excluded: the clamp bounds the torque the motors produce, the command plus what the robot
    adds itself (``templates/ctrl_robot_torque.c.in``); included: the command alone.
    """
    if not excluded:
        return dict(robot_torque="", clamped="tau", robot_param="", robot_add="", robot_sub="")
    return dict(
        robot_torque=render("ctrl_robot_torque.c.in", prefix=prefix),
        clamped="tau + robot (the torque the motors produce; tau is the command)",
        robot_param=", const casadi_real* robot",
        robot_add=" + robot[j]",
        robot_sub=" - robot[j]",
    )


def _law_values(law: Law, prefix: str, excluded: bool = False) -> dict[str, str]:
    """The values of ``templates/ctrl_law.c.in`` for one law, derived from its registry entry."""
    n = f"{prefix.upper()}_N"
    size = _sizes(law, prefix)
    carried = {c.name: c for c in law.carries}
    updates = {c.update: c.name for c in law.carries}
    outs = [(a.name, size[a.name], "tau" if a.name == "tau" else f"out_{a.name}") for a in law.outputs]
    args = [
        a.name
        if a.name not in carried
        else (f"c->has_{a.name} ? c->{a.name} : q" if carried[a.name].init else f"c->{a.name}")
        for a in law.inputs
    ]
    flags = ["(c->saturated ? MPCI_WARN_SATURATED : 0)", "(outside ? MPCI_WARN_JOINT_LIMIT : 0)"]
    for out, status in law.warns:
        assert status in CODES, status
        flags.insert(0, f"(c->{out} > 0 ? MPCI_{status} : 0)")
    pointers = ["c", "tau", *(a.name for a in law.user_inputs)]
    checks = input_checks(prefix, pointers, law.user_inputs, f"!{prefix}_limits_ok(c->tau_max)", prefix, n, True)
    output = [f"!{prefix}_all_finite({var}, {sz})" for _, sz, var in outs]
    return dict(
        checks,
        prefix=prefix,
        s=f"{prefix}_{law.name}",
        n=n,
        init_params=_init_params(law, n),
        init_body=_init_body(law, prefix, n),
        set_limit=setter(prefix, law, "set_torque_limit", "tau_max", n, f"{prefix}_limits_ok"),
        params="".join(f", const casadi_real {a.name}[{size[a.name]}]" for a in law.user_inputs),
        locals="".join(f"  casadi_real out_{nm}[{sz}];\n" for nm, sz, _ in outs if nm != "tau"),
        arguments="".join(f"  arg[{i}] = {a};\n" for i, a in enumerate(args))
        + "".join(f"  res[{i}] = {var};\n" for i, (_, _, var) in enumerate(outs)),
        output=render(
            "check_refuse.c.in",
            prefix=prefix,
            n=n,
            condition=_condition(output, True),
            status="MPCI_ERR_NONFINITE_OUTPUT",
        ),
        integral="c->z, out_z_next" if "z" in carried else "NULL, NULL",
        commits="".join(f"  {prefix}_copy(c->{updates[nm]}, {var}, {sz});\n" for nm, sz, var in outs if nm in updates)
        + "".join(f"  c->has_{c.name} = 1;\n" for c in law.carries if c.init),
        warnings="".join(f"  c->{out} = (int)out_{out}[0];\n" for out, _ in law.warns),
        status=" | ".join(flags),
        robot_local=f"  casadi_real robot[{n}];\n" if excluded else "",
        robot_call=f"  {prefix}_robot_torque(q, dq, robot);\n" if excluded else "",
        robot_arg=", robot" if excluded else "",
    )


def implementations(laws: list[Law], prefix: str, excluded: bool = False) -> str:
    """The function bodies of ``<prefix>_ctrl.c``: ``templates/ctrl_law.c.in`` for each law.

    ``excluded``: ``[output] gravity = "excluded"``, the clamp on the torque the motors produce.
    """
    return "".join(render("ctrl_law.c.in", **_law_values(law, prefix, excluded)) for law in laws)
