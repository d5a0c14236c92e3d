"""The constrained laws' C: ``<prefix>_qp.h`` and ``<prefix>_qp.c`` (``docs/constrained.md``).

Rendered from ``templates/qp_plan.{h,c}.in`` (the sizes and constants) around the solver
(``qp_solver.c.in``), the plan's construction (``qp_plan_build.c.in``) and the integral's rule
(``qp_integral.c.in``), shared, and one fragment per law (``qp_joint.c.in``, ``qp_task.c.in``).
Each law's ``_step`` checks its inputs, sets ``qd_now`` and ``qd_preview`` (the task law from its NIK
preview), and then runs
``qp_step.c.in``, the same for every law: the integral's rule, the plan (solved again where a
limit engages), the state. The solver's budget is ``[limits] max_iter``
(:attr:`~mpci_codegen.config.LimitsSection.budget`). The constants are those of
:mod:`mpci_codegen.control.plan` written as literals. The laws call the CasADi
functions of ``<prefix>.c`` they need (``Law.needs`` in :mod:`mpci_codegen.laws`). Each law's
stateful struct is described by :func:`struct_fields`, which also goes into the JSON, from
which the runtime builds its ctypes mirror.
"""

from __future__ import annotations

import numpy as np

from .. import limit_kinds
from ..config import ControllerConfig
from ..control.joint import joint_gains
from ..control.plan import (
    BETA,
    BRAKE_MARGIN,
    GAMMA,
    IDENT_D_MAX,
    IDENT_LAMBDA,
    IDENT_MASS,
    IDENT_SCALE,
    IDENT_V_ON,
    PENALTY,
    SLACK_WEIGHT,
    ident_p0,
    plan_matrices,
)
from ..errors import ConfigError
from ..laws import CONSTRAINED_STATE, IDENT_STATE, LIMIT_COLUMNS, RULE_STATE, Law, ident_size, law_at, plan_rows
from ..status import c_defines, c_doc
from .c_text import literal, render, to_single_precision
from .header import doc_block
from .stateful import Field, carry_fields, qp_checks, struct_body

__all__ = ["plan_sizes", "struct_fields", "qp_files", "qp_metadata"]

_FRAGMENTS = {"joint_mpci_qp": "qp_joint.c.in", "task_nik_qp": "qp_task.c.in"}


def plan_sizes(n: int, p: int, m: int) -> tuple[int, int]:
    """``(variables, two-sided rows)`` of the largest problem: the relaxed plan of every joint."""
    return n * m + len(limit_kinds.RELAXABLE) * n, plan_rows(n, p, m)


def struct_fields(law: Law, prefix: str, n: int, p: int, m: int, real: str = "double") -> list[Field]:
    """The fields of ``<prefix>_<law>_ctrl``, in order; the last, ``work``, is a ``<prefix>_qp_work``.

    Derived from the registry: the law's carries (each with its ``has_`` flag where ``_init``
    may leave it unset), then :data:`~mpci_codegen.laws.CONSTRAINED_STATE`. The work space's
    layout is internal (``"opaque"``): the ctypes mirror sizes it from ``_ctrl_size()``.
    """
    up = prefix.upper()
    sizes = {"n": (n, f"{up}_N"), "1": (0, ""), "nx": (plan_sizes(n, p, m)[0], f"{up}_QP_NX")}
    sizes["limits"] = (len(LIMIT_COLUMNS) * n, f"{up}_N * {len(LIMIT_COLUMNS)}")
    fields = carry_fields(law, prefix, n, p, m)
    for st in CONSTRAINED_STATE:
        count, size = sizes[st.size]
        fields.append(Field(st.name, st.ctype, count, size, st.doc.replace("{PREFIX}", up)))
    return fields + [Field("work", "opaque", 0, "", f"the solver's work space ({prefix}_qp_work), to the struct's end")]


def _rule_defines() -> str:
    """``#define Q_RULE_<NAME> <column>`` of each column of the rule's state, and ``Q_RULE_COLS``."""
    lines = [
        f"#define Q_RULE_{name.upper()} {i} /* {what} [{unit}] */" for i, (name, unit, what) in enumerate(RULE_STATE)
    ]
    return "\n".join([*lines, f"#define Q_RULE_COLS {len(RULE_STATE)}"])


def _ident_values(n: int, real: str) -> dict[str, str]:
    """The identification's values of the templates: its state's size and parts, its design constants."""
    return dict(
        ni=str(ident_size(n)),
        ident_doc="\n".join(f" *   {name} ({size}) [{unit}]: {what}" for name, size, unit, what in IDENT_STATE),
        id_lambda=literal(IDENT_LAMBDA, real),
        id_v_on=literal(IDENT_V_ON, real),
        id_d_max=literal(IDENT_D_MAX, real),
        id_scale=literal(IDENT_SCALE, real),
        id_m_lo=literal(IDENT_MASS[0], real),
        id_m_hi=literal(IDENT_MASS[1], real),
        id_p0=_arr(ident_p0(n), real),
    )


def _arr(values, real: str) -> str:
    return ", ".join(literal(float(v), real) for v in np.asarray(values, float).ravel())


def _law_doc(prefix: str, law: Law) -> str:
    cells = [
        (a.name, f"[{a.c_size(prefix)}]", a.unit, a.doc + (f" ({a.ctype})" if a.ctype != "real" else ""))
        for a in law.inputs + law.outputs
    ]
    tail = ("Returns MPCI_OK, warning bits, or a negative error (tau zeroed, nothing else written).",)
    return doc_block(f"{prefix}_{law.name}: {law.meaning}.", cells, tail)


def _struct(law: Law, prefix: str, n: int, p: int, m: int) -> str:
    fields = struct_fields(law, prefix, n, p, m)
    body = struct_body(fields[:-1])
    return body + f"\n  {prefix}_qp_work work; /* {fields[-1].doc.split(' (')[0]}: no stack for the solver */"


def _declarations(laws: list[Law], prefix: str, n: int, p: int, m: int) -> str:
    up = prefix.upper()
    N = f"{up}_N"  # noqa: N806 - the C macro
    blocks = []
    for law in laws:
        s = f"{prefix}_{law.name}"
        ins = ", ".join(f"const casadi_real {a.name}[{a.c_size(prefix)}]" for a in law.inputs)
        outs = ", ".join(
            f"int* {a.name}" if a.ctype == "int" else f"casadi_real {a.name}[{a.c_size(prefix)}]" for a in law.outputs
        )
        user = "".join(f",\n    const casadi_real {a.name}[{a.c_size(prefix)}]" for a in law.user_inputs)
        init = ", const casadi_real qd0[" + N + "]" if any(c.init for c in law.carries) else ""
        init_doc = (
            "z = 0; qd0 = the initial theta_d [rad], or NULL to start at the first measured q\n"
            "   (MPCI_ERR_NONFINITE_INPUT and nothing changed if it holds NaN or Inf); "
            if init
            else "z = 0; "
        )
        blocks.append(
            _law_doc(prefix, law)
            + f"int {s}("
            + ",\n    ".join(ins.split(", ") + outs.split(", "))
            + ");\n\n"
            + f"/* {law.name}'s controller: the integral does not wind up while limits hold the arm back. */\n"
            + f"typedef struct {{\n{_struct(law, prefix, n, p, m)}\n}} {s}_ctrl;\n\n"
            + f"/* Reset: {init_doc}the configuration's limits; no warm start. */\n"
            + f"int {s}_init({s}_ctrl* c{init});\n"
            + "/* Limits (n x 7, column-major, as the argument limits above): MPCI_OK, or\n"
            + "   MPCI_ERR_BAD_LIMIT and no change. Scaling the v_max column is a speed slider. */\n"
            + f"int {s}_set_limits({s}_ctrl* c, const casadi_real limits[{N} * {len(LIMIT_COLUMNS)}]);\n"
            + "/* One control step: the plan, the integral's rule under limits, the state on success. */\n"
            + f"int {s}_step({s}_ctrl* c{user}, casadi_real tau[{N}]);\n"
            + f"/* sizeof({s}_ctrl), for bindings that allocate it. */\n"
            + f"size_t {s}_ctrl_size(void);\n"
        )
    return "\n".join(blocks)


def _check_integral(cfg: ControllerConfig) -> None:
    """Refuse constrained laws without MPC-I's integral: the integral's rule divides by ``κ``."""
    if not any(cfg.controller.k_i):
        raise ConfigError(
            "controller.k_i",
            f"the constrained laws ({', '.join(cfg.constrained_laws)}) need MPC-I's integral, and every k_i is 0: "
            "give some k_i > 0, or remove them from output.laws",
        )


def qp_files(cfg: ControllerConfig, n: int, limits: np.ndarray, fields: dict, pose_tolerance: float) -> dict[str, str]:
    """``{name: text}`` of ``<prefix>_qp.h`` and ``<prefix>_qp.c`` for ``cfg.constrained_laws`` (empty if none).

    ``limits``: the default ``n × 7`` limits (:func:`~mpci_codegen.limits.plan_limits`);
    ``fields``: the values of the generator's templates (prefix, version, ...). The source is
    ``qp_plan.c.in`` (sizes and constants) around the solver (``qp_solver.c.in``), the plan
    (``qp_plan_build.c.in``), the integral's rule (``qp_integral.c.in``) and the laws' fragments.
    """
    laws = [law_at(name, cfg.controller.delay) for name in cfg.constrained_laws]
    if not laws:
        return {}
    _check_integral(cfg)
    real, prefix = cfg.output.precision, cfg.output.prefix
    mats = plan_matrices(cfg)
    kappa = joint_gains(cfg).kappa
    nx, nc = plan_sizes(n, cfg.controller.p, cfg.controller.m)
    single = real == "float"
    flight = _flight_values(cfg.controller.delay)
    step = render("qp_step.c.in", prefix=prefix, **flight)  # every law's stateful step after its inputs are checked
    values = dict(
        fields,
        real=real,
        m=cfg.controller.m,
        nx=nx,
        nc=nc,
        nnz=max(cfg.controller.m, n, 1),
        max_iter=cfg.limits.budget,  # [limits] max_iter
        rho=f"{PENALTY:g}",
        guard=f"{prefix.upper()}_QP_H",
        status_defines=c_defines(),
        active_defines=limit_kinds.c_defines(prefix),
        status_doc=c_doc(),
        declarations=_declarations(laws, prefix, n, cfg.controller.p, cfg.controller.m),
        coef=_arr(mats.rows, real),
        c0=", ".join(str(int(np.flatnonzero(r)[0])) for r in mats.all_rows),
        c1=", ".join(str(int(np.flatnonzero(r)[-1]) + 1) for r in mats.all_rows),
        ib=_arr(mats.ib, real),
        kw=_arr(mats.KW, real),
        l1t=_arr(mats.L1T, real),
        limits=_arr(np.asarray(limits, float).T, real),  # column-major n × 7
        kappa=literal(kappa, real),
        dt=literal(cfg.controller.dt, real),
        half=literal(cfg.controller.dt / 2 if cfg.controller.half_step else 0.0, real),
        gain=literal(BETA / (kappa * cfg.controller.dt), real),
        gain_past=literal(1.0 / (kappa * cfg.controller.dt), real),
        reach=literal(float(np.abs(mats.A).sum(axis=1).max()), real),
        gamma=literal(GAMMA, real),
        inv_dt=literal(1.0 / cfg.controller.dt, real),
        inv_kappa=literal(1.0 / kappa, real),
        rho_literal=literal(PENALTY, real),
        slack_j=literal(1.0 / np.sqrt(SLACK_WEIGHT), real),
        slack_weight=f"{SLACK_WEIGHT:g}",
        # a row holds within eps (1 + |bound|): for float five roundings; at 1e-5 float plans sat
        # 1e-5 rad beyond a position limit, 2.8e-2 N·m from the double torque (docs/constrained.md)
        eps=literal(3e-7 if single else 1e-12, real),
        tiny=literal(1e-8 if single else 1e-14, real),
        rigid=""
        if "task_nik_qp" not in cfg.constrained_laws
        else render("ctrl_rigid.c.in", prefix=prefix, pose_tol_literal=literal(pose_tolerance, real)),
        laws="".join(render(_FRAGMENTS[law.name], step=step, **flight, **qp_checks(law, prefix)) for law in laws),
        delay=str(cfg.controller.delay),
        arrays=render("array_helpers.c.in", prefix=prefix),
        rule_cols=len(RULE_STATE),
        **_limit_values(prefix),
        rule_defines=_rule_defines(),
        rule_doc="\n".join(f" *   {i} {name} [{unit}]: {what}" for i, (name, unit, what) in enumerate(RULE_STATE)),
        **_ident_values(n, real),
        **_option_values(cfg, prefix, real),
    )
    source = render(
        "qp_plan.c.in",
        **values,
        solver=render("qp_solver.c.in", prefix=prefix),
        plan=render("qp_plan_build.c.in", **values, ident=render("qp_ident.c.in", **values)),
        integral=render("qp_integral.c.in", prefix=prefix, command=values["command"]),
    )
    if single:
        source = to_single_precision(source)
    return {f"{prefix}_qp.h": render("qp_plan.h.in", **values), f"{prefix}_qp.c": source}


def _flight_values(delay: int) -> dict[str, str]:
    """The templates' values of ``[controller] delay``: ``joint_mpci_qp``'s ``w_flight`` and ``w_flight_next``.

    Without a delay the law has neither and passes none (``0``) to ``qp_mpci``.
    """
    if not delay:
        return dict(flight_in="", flight_out="", flight_args="0, 0", flight_init="", step_flight="0, 0")
    return dict(
        flight_in="const casadi_real w_flight[Q_N * Q_D], ",
        flight_out=", casadi_real w_flight_next[Q_N * Q_D]",
        flight_args="w_flight, w_flight_next",
        flight_init="  for (i = 0; i < Q_N * Q_D; ++i) c->w_flight[i] = 0;\n",
        step_flight="c->w_flight, c->w_flight",
    )


def _limit_values(prefix: str) -> dict[str, str]:
    """The templates' values of the kinds of limit (:mod:`mpci_codegen.limit_kinds`): columns, slacks, bits."""
    up = prefix.upper()
    return dict(
        nk=str(len(limit_kinds.RELAXABLE)),
        kind_names=", ".join(limit_kinds.RELAXABLE),
        kind_bits=", ".join(f"{up}_{limit_kinds.kind(k).macro_suffix}" for k in limit_kinds.RELAXABLE),
        lim_defines=limit_kinds.c_columns(),
        lim_cols=str(len(LIMIT_COLUMNS)),
        lim_doc="\n".join(
            f" *   {i} {c} [{limit_kinds.unit_of(c)}]: {k.bounds}"
            for i, (c, k) in enumerate((c, k) for k in limit_kinds.LIMIT_KINDS for c in k.columns)
        ),
    )


def _option_values(cfg: ControllerConfig, prefix: str, real: str) -> dict[str, str]:
    """The templates' values of ``[limits] identify`` and ``braking`` and ``[output] gravity``."""
    excluded = cfg.output.gravity == "excluded"  # the command less what the robot adds (qp_command.c.in)
    return dict(
        identify="1" if cfg.limits.identify else "0",
        braking="1" if cfg.limits.braking else "0",
        braking_doc=_BRAKING_DOC[cfg.limits.braking],
        brake_margin=literal(BRAKE_MARGIN, real),
        robot_torque=render("ctrl_robot_torque.c.in", prefix=prefix) if excluded else "",
        command=render("qp_command.c.in", prefix=prefix) if excluded else "",
        start_excluded="1" if excluded else "0",  # the torque rate's start: the robot's own torque
        start_own=f"  {prefix}_robot_torque(q, dq, own);\n" if excluded else "  (void)dq;\n",
    )


_BRAKING_DOC = {
    True: (
        " * The braking rows ([limits] braking, on in this build): at each i, with s = sign(theta_d(k+p) -\n"
        " * theta), s v_m (theta_hat_dot(k+i) - vd_i) <= 2 a_max (s (theta_d(k+i) - theta_hat(k+i)) + margin),\n"
        " * vd_i the preview's backward difference, v_m = v_max (a_max p dt where it is infinite): braking at\n"
        " * a_max from there does not pass the preview. Each bound is at least the row's value at the plan\n"
        " * that slows the joint to rest at a_max; none where\n"
        " * a_max is infinite. They count as velocity rows (active bit, slack, the rule's limited joints)."
    ),
    False: " * The braking rows ([limits] braking) are off in this build: unbounded, never active.",
}


def qp_metadata(cfg: ControllerConfig, n: int, limits: np.ndarray) -> dict:
    """The JSON's ``constrained`` section: the plan's sizes, budget, design constants and default limits.

    The constrained laws' signatures are in the ``laws`` section and their structs in
    ``stateful``, with the other laws' (:mod:`mpci_codegen.emit.metadata`).
    """
    nx, nc = plan_sizes(n, cfg.controller.p, cfg.controller.m)
    return {
        "m": cfg.controller.m,
        "nx": nx,
        "nc": nc,
        "max_iter": cfg.limits.budget,
        "beta": BETA,
        "gamma": GAMMA,
        "penalty": PENALTY,
        "slack_weight": SLACK_WEIGHT,
        "limit_columns": list(LIMIT_COLUMNS),
        "limits": np.asarray(limits, float).tolist(),
    }
