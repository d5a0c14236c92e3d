"""The stateful C API over the raw CasADi functions, and the example program.

Rendered by :mod:`mpci_codegen.emit` from ``templates/ctrl.h.in``, ``ctrl.c.in``,
``Makefile.in``, ``example_main.c.in`` and ``firmware/``: for each control law a struct
that keeps the state between steps (``z``, ``qd_prev``, CasADi's work arrays, sized by
its ``*_SZ_*`` macros) with ``<prefix>_<law>_init`` and ``<prefix>_<law>_step``.

Per law, the arguments of the raw function are either the caller's inputs or state
kept in the struct; this table says which (:data:`STATE`).
"""

from __future__ import annotations

from dataclasses import dataclass
from string import Template

import numpy as np

__all__ = [
    "STATEFUL_LAWS",
    "StatefulLaw",
    "constants",
    "rigid_check",
    "declarations",
    "implementations",
    "example_inputs",
    "example_main",
]

#: Laws that get a stateful controller, with the raw inputs kept in the struct.
STATE = {
    "joint_mpc": {},
    "joint_mpci": {"z": "z"},
    "task_nik": {"qd_prev": "qd_prev", "z": "z"},
    "task_ik": {"qd_prev": "qd_prev", "z": "z"},
}
#: Raw outputs that update the state: output -> struct field.
UPDATES = {"z_next": "z", "qd_next": "qd_prev"}
STATEFUL_LAWS = tuple(STATE)


@dataclass(frozen=True)
class StatefulLaw:
    """One law's stateful controller: names and argument lists."""

    prefix: str
    law: str
    inputs: tuple[tuple[str, int], ...]  # raw inputs (name, size) in order
    outputs: tuple[tuple[str, int], ...]

    @property
    def user_inputs(self):
        """The raw inputs the caller passes (the rest is state in the struct)."""
        return [(nm, sz) for nm, sz in self.inputs if nm not in STATE[self.law]]

    @property
    def symbol(self):
        """The raw function's C name."""
        return f"{self.prefix}_{self.law}"


def laws_from(signatures: dict, prefix: str) -> list[StatefulLaw]:
    """The stateful laws among the emitted functions, from their signatures."""
    out = []
    for law in STATEFUL_LAWS:
        if law not in signatures:
            continue
        sig = signatures[law]
        size = lambda x: x["shape"][0] * x["shape"][1]  # noqa: E731
        out.append(
            StatefulLaw(
                prefix,
                law,
                tuple((x["name"], size(x)) for x in sig["inputs"]),
                tuple((x["name"], size(x)) for x in sig["outputs"]),
            )
        )
    return out


def _literal(x: float, real: str) -> str:
    """``x`` as a C literal: the shortest decimal that reads back as the same double (``f`` for float)."""
    if np.isinf(x):
        return "INFINITY" if x > 0 else "-INFINITY"
    text = repr(float(x))
    return text + ("f" if real == "float" else "")


def constants(prefix: str, safety, real: str) -> str:
    """The limits of ``<prefix>_ctrl.c``: default torque limits, URDF joint limits, pose tolerance."""

    def arr(name, values):
        return (
            f"static const casadi_real {prefix}_{name}[{len(values)}] = {{"
            + ", ".join(_literal(v, real) for v in values)
            + "};\n"
        )

    return (
        arr("tau_max_default", safety.tau_max)
        + arr("q_min", safety.q_min)
        + arr("q_max", safety.q_max)
        + f"static const int {prefix}_anti_windup_default = {int(safety.anti_windup)};\n"
    )


def rigid_check(template: str, laws: list[StatefulLaw], prefix: str, safety, real: str) -> str:
    """The pose check of ``<prefix>_ctrl.c`` (``templates/ctrl_rigid.c.in``), if a law takes poses."""
    if not any(nm.startswith("T_") for sl in laws for nm, _ in sl.user_inputs):
        return ""
    return Template(template).substitute(prefix=prefix, pose_tol_literal=_literal(safety.pose_tolerance, real))


def declarations(laws: list[StatefulLaw], n: int) -> str:
    """The structs and prototypes of ``<prefix>_ctrl.h``."""
    blocks = []
    for sl in laws:
        s = sl.symbol
        fields = []
        if "z" in STATE[sl.law]:
            fields.append(f"  casadi_real z[{n}];        /* integral state z = sum(theta_d - theta) dt [rad*s] */")
        if "qd_prev" in STATE[sl.law]:
            fields.append(f"  casadi_real qd_prev[{n}];  /* previous theta_d [rad] (valid when has_qd_prev) */")
            fields.append("  int has_qd_prev;           /* 0 until the first step: then theta_d starts at q */")
        if sl.law == "task_ik":
            fields.append("  int unreachable;           /* desired poses without IK solution at the last step */")
        fields.append(
            f"  casadi_real tau_max[{n}];  /* torque limits [N*m], > 0, INFINITY: none; see _set_torque_limit */"
        )
        fields.append("  int anti_windup;           /* 1: conditional integration of z while saturated (MPC-I laws) */")
        fields.append("  unsigned long saturated;   /* bit j: tau_j was clamped by the last step (0 after an error) */")
        fields.append(
            "  unsigned long outside;     /* bit j: q_j outside the URDF limits at the last step (0 after an error) */"
        )
        fields.append(f"  casadi_int iw[{s}_SZ_IW > 0 ? {s}_SZ_IW : 1];")
        fields.append(f"  casadi_real w[{s}_SZ_W > 0 ? {s}_SZ_W : 1];")
        params = "".join(f", const casadi_real {nm}[{sz}]" for nm, sz in sl.user_inputs)
        init_doc = (
            "/* Reset: z = 0; qd0 = the initial theta_d [rad], or NULL to start at the first measured q;\n"
            "   the limits and anti-windup of the configuration. */"
            if "qd_prev" in STATE[sl.law]
            else "/* Reset: z = 0; the limits and anti-windup of the configuration. */"
            if "z" in STATE[sl.law]
            else "/* Reset: the torque limits of the configuration. */"
        )
        init_params = f", const casadi_real qd0[{n}]" if "qd_prev" in STATE[sl.law] else ""
        blocks.append(
            f"/* {sl.law}: see {sl.prefix}.h for the law. */\n"
            f"typedef struct {{\n" + "\n".join(fields) + f"\n}} {s}_ctrl;\n\n"
            f"{init_doc}\n"
            f"int {s}_init({s}_ctrl* c{init_params});\n"
            f"/* Torque limits [N*m], each > 0 (INFINITY: none): MPCI_OK, or MPCI_ERR_BAD_LIMIT and no change. */\n"
            f"int {s}_set_torque_limit({s}_ctrl* c, const casadi_real tau_max[{n}]);\n"
            f"/* One control step: inputs {', '.join(nm for nm, _ in sl.user_inputs)}; output tau[{n}] [N*m]. */\n"
            f"int {s}_step({s}_ctrl* c{params}, casadi_real tau[{n}]);\n"
            f"/* sizeof({s}_ctrl), for bindings that allocate it. */\n"
            f"size_t {s}_ctrl_size(void);\n"
        )
    return "\n".join(blocks)


def implementations(laws: list[StatefulLaw], n: int) -> str:
    """The function bodies of ``<prefix>_ctrl.c``."""
    p = laws[0].prefix if laws else ""
    blocks = []
    for sl in laws:
        s = sl.symbol
        state = STATE[sl.law]
        init_params = f", const casadi_real qd0[{n}]" if "qd_prev" in state else ""
        init_body = []
        if "z" in state:
            init_body.append(f"  {p}_zero(c->z, {n});")
        if "qd_prev" in state:
            init_body.append(f"  if (qd0) {{ {p}_copy(c->qd_prev, qd0, {n}); c->has_qd_prev = 1; }}")
            init_body.append(f"  else {{ {p}_zero(c->qd_prev, {n}); c->has_qd_prev = 0; }}")
        if sl.law == "task_ik":
            init_body.append("  c->unreachable = 0;")
        init_body.append(f"  {p}_copy(c->tau_max, {p}_tau_max_default, {n});")
        init_body.append(f"  c->anti_windup = {p}_anti_windup_default;")
        init_body.append("  c->saturated = 0;")
        init_body.append("  c->outside = 0;")
        params = "".join(f", const casadi_real {nm}[{sz}]" for nm, sz in sl.user_inputs)
        null_checks = " || ".join(["!c", "!tau"] + [f"!{nm}" for nm, _ in sl.user_inputs])
        finite = " ||\n      ".join(f"!{p}_all_finite({nm}, {sz})" for nm, sz in sl.user_inputs)
        rigid = []
        for nm, sz in sl.user_inputs:
            if nm.startswith("T_"):
                rigid.append(f"!{p}_rigid({nm}, {sz // 16})")
        pose_check = (
            f"""  if ({" || ".join(rigid)}) {{
    {p}_zero(tau, {n});
    return MPCI_ERR_BAD_POSE;
  }}
"""
            if rigid
            else ""
        )
        outs = []
        for nm, sz in sl.outputs:
            outs.append((nm, sz, "tau" if nm == "tau" else f"out_{nm}"))
        locals_ = "".join(f"  casadi_real out_{nm}[{sz}];\n" for nm, sz, _ in outs if nm != "tau")
        args = []
        for nm, _ in sl.inputs:
            if nm == "qd_prev":
                args.append("c->has_qd_prev ? c->qd_prev : q")
            elif nm in state:
                args.append(f"c->{state[nm]}")
            else:
                args.append(nm)
        out_checks = " ||\n      ".join(f"!{p}_all_finite({var}, {sz})" for nm, sz, var in outs)
        z_args = "c->z, out_z_next" if "z" in state else "NULL, NULL"
        commits = [f"  c->saturated = {p}_saturate(tau, c->tau_max, {z_args}, c->anti_windup);"]
        for nm, sz, var in outs:
            if nm in UPDATES:
                commits.append(f"  {p}_copy(c->{UPDATES[nm]}, {var}, {sz});")
        if "qd_prev" in state:
            commits.append("  c->has_qd_prev = 1;")
        commits.append("  c->outside = outside;")  # set only on success, like the state
        flags = ["(c->saturated ? MPCI_WARN_SATURATED : 0)", "(outside ? MPCI_WARN_JOINT_LIMIT : 0)"]
        if sl.law == "task_ik":
            commits.append("  c->unreachable = (int)out_unreachable[0];")
            flags.insert(0, "(c->unreachable > 0 ? MPCI_WARN_UNREACHABLE : 0)")
        ret = " | ".join(flags)
        arg_lines = "".join(f"  arg[{i}] = {a};\n" for i, a in enumerate(args))
        res_lines = "".join(f"  res[{i}] = {var};\n" for i, (_, _, var) in enumerate(outs))
        blocks.append(f"""
int {s}_init({s}_ctrl* c{init_params}) {{
  if (!c) return MPCI_ERR_NULL;
{chr(10).join(init_body)}
  return MPCI_OK;
}}

int {s}_set_torque_limit({s}_ctrl* c, const casadi_real tau_max[{n}]) {{
  if (!c || !tau_max) return MPCI_ERR_NULL;
  if (!{p}_limits_ok(tau_max)) return MPCI_ERR_BAD_LIMIT;
  {p}_copy(c->tau_max, tau_max, {n});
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
    {p}_zero(tau, {n});
    return MPCI_ERR_NONFINITE_INPUT;
  }}
  if (!{p}_limits_ok(c->tau_max)) {{
    {p}_zero(tau, {n});
    return MPCI_ERR_BAD_LIMIT;
  }}
{pose_check}  outside = {p}_outside(q);
{arg_lines}{res_lines}  {s}(arg, res, c->iw, c->w, 0);
  if ({out_checks}) {{
    {p}_zero(tau, {n});
    return MPCI_ERR_NONFINITE_OUTPUT;
  }}
{chr(10).join(commits)}
  return {ret};
}}
""")
    return "".join(blocks)


# ----------------------------------------------------------------------------- example program

STEPS = 8  # steps of the recorded sequence per law


def example_inputs(reference, dt: float, p: int) -> dict[str, list[np.ndarray]]:
    """A short input sequence per law along a smooth joint path (deterministic).

    ``q(t) = q0 + 0.2 sin(0.8 t + φ)`` rad around a generic pose; the desired values are
    the path itself one period ahead (joint previews, and poses by Pinocchio's FK); the
    measured state lags by a small, fixed error. The joint-space inputs are what a
    tracking run would feed the controller.
    """
    n = reference.n
    q0 = np.array([0.2, -1.2, 1.5, -0.5, 1.2, 0.3])[:n] if n == 6 else np.zeros(n) + 0.3
    phase = np.linspace(0.0, 1.0, n)

    def path(t):
        return q0 + 0.2 * np.sin(0.8 * t + phase)

    out: dict[str, list[np.ndarray]] = {"q": [], "dq": [], "qd_now": [], "qd_preview": [], "T_now": [], "T_preview": []}
    for k in range(STEPS):
        t = k * dt
        lag = 1e-3 * np.cos(3.0 * t + phase)
        q = path(t) - lag
        dq = 0.16 * np.cos(0.8 * t + phase)
        out["q"].append(q)
        out["dq"].append(dq)
        out["qd_now"].append(path(t))
        out["qd_preview"].append(np.column_stack([path(t + (i + 1) * dt) for i in range(p)]))
        out["T_now"].append(reference.fk(path(t)))
        out["T_preview"].append(np.hstack([reference.fk(path(t + (i + 1) * dt)) for i in range(p)]))
    return out


def _c_array(name: str, seq: list[np.ndarray], real: str) -> str:
    flat = [x.reshape(-1, order="F") for x in seq]
    rows = ",\n".join("  {" + ", ".join(_literal(v, real) for v in row) + "}" for row in flat)
    return f"static const casadi_real {name}[{len(flat)}][{len(flat[0])}] = {{\n{rows}\n}};\n"


def example_main(laws: list[StatefulLaw], inputs: dict, n: int, real: str) -> tuple[str, str]:
    """``example_inputs.h`` (the recorded sequence) and the body of ``example_main.c``."""
    data = [f"#define EXAMPLE_STEPS {STEPS}\n"]
    for name in ("q", "dq", "qd_now", "qd_preview", "T_now", "T_preview"):
        data.append(_c_array(f"example_{name}", inputs[name], real))
    body = []
    for sl in laws:
        s = sl.symbol
        init_args = ", NULL" if "qd_prev" in STATE[sl.law] else ""
        call = ", ".join(f"example_{nm}[k]" for nm, _ in sl.user_inputs)
        body.append(f"""  {{
    {s}_ctrl c;
    {s}_init(&c{init_args});
    for (k = 0; k < EXAMPLE_STEPS; ++k) {{
      status = {s}_step(&c, {call}, tau);
      print_row("{sl.law}", k, status, tau);
    }}
  }}""")
    return "".join(data), "\n".join(body)
