"""The example program of a generated folder: ``example_main.c`` and ``example_inputs.h``.

``example_main.c`` runs each stateful controller over a short recorded input sequence and
prints its torques, so that runs on different targets (the host, QEMU's Cortex-M boards)
can be compared line by line. The sequence is a smooth joint path, its desired poses from
the robot model's forward kinematics (Pinocchio): no reference implementation is needed.

The constrained laws of the configuration (``<prefix>_qp.h``) run too, through their stateful
API and their stateless function, under limits chosen to bind on the sequence
(:func:`example_limits`).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from ..laws import LAWS, Law
from ..limits import PlanLimits
from ..model.robot import RobotModel
from .c_text import literal

__all__ = ["STEPS", "example_inputs", "example_limits", "example_main"]

STEPS = 8  # steps of the recorded sequence per law
_RECORDED = ("q", "dq", "qd_now", "qd_preview", "T_now", "T_preview", "dqd_now", "ddqd_now")


def example_inputs(robot: RobotModel, dt: float, p: int) -> dict[str, list[np.ndarray]]:
    """A short input sequence per law along a smooth joint path (deterministic).

    ``q(t) = q0 + 0.2 sin(0.8 t + φ)`` rad around a generic pose; the desired values are
    the path itself one period ahead (joint previews, and poses by forward kinematics); the
    measured state lags by a small, fixed error. The joint-space inputs are what a
    tracking run would feed the controller. ``"limits"``: :func:`example_limits` for it.
    """
    n = robot.n
    q0 = np.array([0.2, -1.2, 1.5, -0.5, 1.2, 0.3])[:n] if n == 6 else np.zeros(n) + 0.3
    phase = np.linspace(0.0, 1.0, n)

    def path(t):
        return q0 + 0.2 * np.sin(0.8 * t + phase)

    out: dict[str, list[np.ndarray]] = {name: [] for name in _RECORDED}
    for k in range(STEPS):
        t = k * dt
        lag = 1e-3 * np.cos(3.0 * t + phase)
        out["q"].append(path(t) - lag)
        out["dq"].append(0.16 * np.cos(0.8 * t + phase))
        out["qd_now"].append(path(t))
        out["qd_preview"].append(np.column_stack([path(t + (i + 1) * dt) for i in range(p)]))
        out["T_now"].append(robot.pose(path(t)))
        out["T_preview"].append(np.hstack([robot.pose(path(t + (i + 1) * dt)) for i in range(p)]))
        out["dqd_now"].append(0.16 * np.cos(0.8 * t + phase))  # the path's derivatives
        out["ddqd_now"].append(-0.128 * np.sin(0.8 * t + phase))
    out["limits"] = [example_limits(robot, dt, p, out["q"], out["dq"])]
    return out


def example_limits(robot: RobotModel, dt: float, p: int, q: list, dq: list) -> np.ndarray:
    """``n × 7`` limits (columns :data:`~mpci_codegen.limit_kinds.COLUMNS`) that bind on the recorded sequence.

    None (``inf``) but the URDF effort limits, except one kind per joint, by ``j mod 6``: a
    speed limit 0.5 % above the joint's largest speed; a torque limit at 97 % of the median of its
    gravity torque (the coupled problem of every joint, with the identification's estimate too);
    0.05 rad/s²; a speed limit 8 % below the largest speed with 0.1 rad/s² (infeasible on the
    first steps: relaxed); a speed limit 5 % below; a position limit at the median of where the
    free motion reaches in ``p`` steps.
    """
    n = robot.n
    q, dq = np.array(q), np.array(dq)
    inf = np.full(n, np.inf)
    lim = {"q_min": -inf, "q_max": inf.copy(), "v_max": inf.copy(), "a_max": inf.copy()}
    lim["tau_max"] = np.where(robot.effort_limit > 0, robot.effort_limit, np.inf)
    data = robot.model.createData()
    gravity = np.abs([pin.computeGeneralizedGravity(robot.model, data, qk) for qk in q])
    speed = np.abs(dq).max(axis=0)
    reach = q + p * dt * dq
    for j in range(n):
        kind = j % 6
        if kind == 0:
            lim["v_max"][j] = 1.005 * speed[j]
        elif kind == 1:
            lim["tau_max"][j] = max(0.97 * float(np.median(gravity[:, j])), 1e-3)
        elif kind == 2:
            lim["a_max"][j] = 0.05
        elif kind == 3:
            lim["v_max"][j], lim["a_max"][j] = 0.92 * speed[j], 0.1
        elif kind == 4:
            lim["v_max"][j] = 0.95 * speed[j]
        elif dq[:, j].mean() >= 0:
            lim["q_max"][j] = max(float(np.median(reach[:, j])), q[:, j].max())
        else:
            lim["q_min"][j] = min(float(np.median(reach[:, j])), q[:, j].min())
    return PlanLimits(**lim).as_array()  # the example's C array


def _c_array(name: str, seq: list[np.ndarray], real: str) -> str:
    flat = [x.reshape(-1, order="F") for x in seq]
    rows = ",\n".join("  {" + ", ".join(literal(v, real) for v in row) + "}" for row in flat)
    return f"static const casadi_real {name}[{len(flat)}][{len(flat[0])}] = {{\n{rows}\n}};\n"


def _qp_block(law: Law, prefix: str) -> str:
    """The example of one constrained law: its stateful API, then its stateless function.

    Printed per step: the torques (``<law>``) and the controller's report after the step
    (``<law>_info``: active kinds, iterations, limited, relaxed and saturated joints); then the
    stateless function's torques (``<law>_raw``), its other real outputs (``<law>_raw_<output>``)
    and its iterations (``<law>_raw_info``), carrying its state (``z``, ``qd_prev``) itself.
    """
    s = f"{prefix}_{law.name}"
    init_args = "".join(", NULL" for c in law.carries if c.init)
    step_args = ", ".join(f"example_{a.name}[k]" for a in law.user_inputs)
    carried = {c.name: c for c in law.carries}
    locals_, start, raw_args, carry_back, prints = [], [], [], [], []
    for a in law.inputs:
        if a.name in carried:
            locals_.append(f"casadi_real {a.name}[{a.c_size(prefix)}];")
            start.append(
                f"for (j = 0; j < {a.c_size(prefix)}; ++j) {a.name}[j] = "
                + ("example_q[0][j];" if carried[a.name].init else "0;")
            )
            raw_args.append(a.name)
        elif a.name == "limits":
            raw_args.append("example_limits[0]")
        else:
            raw_args.append(f"example_{a.name}[k]")
    for a in law.outputs:
        if a.name == "tau":
            raw_args.append("tau")
        elif a.name == "iterations":
            raw_args.append("&iterations")
        else:
            locals_.append(f"casadi_real {a.name}[{a.c_size(prefix)}];")
            raw_args.append(a.name)
            prints.append(f'print_values("{law.name}_raw_{a.name}", k, status, {a.c_size(prefix)}, {a.name});')
    for c in law.carries:
        carry_back.append(f"for (j = 0; j < {law.arg(c.name).c_size(prefix)}; ++j) {c.name}[j] = {c.update}[j];")
    nl, nl2 = "\n      ", "\n    "
    return f"""  {{
    static {s}_ctrl c; /* holds the solver's work space: static, as a firmware places it */
    {nl2.join(locals_)}
    int j, iterations = 0;
    {s}_init(&c{init_args});
    status = {s}_set_limits(&c, example_limits[0]);
    if (status != MPCI_OK) printf("{law.name}_set_limits %d\\n", status);
    for (k = 0; k < EXAMPLE_STEPS; ++k) {{
      status = {s}_step(&c, {step_args}, tau);
      print_row("{law.name}", k, status, tau);
      print_info("{law.name}_info", k, status, c.active, c.iterations, c.limited, c.relaxed, c.saturated);
    }}
    {nl2.join(start)}
    for (k = 0; k < EXAMPLE_STEPS; ++k) {{
      status = {s}({", ".join(raw_args)});
      print_row("{law.name}_raw", k, status, tau);
      {nl.join(prints)}
      print_info("{law.name}_raw_info", k, status, 0, iterations, 0, 0, 0);
      if (status >= 0) {{
        {(nl + "  ").join(carry_back)}
      }}
    }}
  }}"""


def example_main(laws: list[Law], prefix: str, inputs: dict, real: str, constrained=()) -> tuple[str, str]:
    """``example_inputs.h`` (the recorded sequence and limits) and the body of ``example_main.c``.

    ``laws``: the stateful laws; ``constrained``: the constrained laws (names), which follow them.
    """
    data = [f"#define EXAMPLE_STEPS {STEPS}\n"]
    for name in (*_RECORDED, "limits"):
        data.append(_c_array(f"example_{name}", inputs[name], real))
    body = []
    for law in laws:
        s = f"{prefix}_{law.name}"
        init_args = "".join(", NULL" for c in law.carries if c.init)
        call = ", ".join(f"example_{a.name}[k]" for a in law.user_inputs)
        body.append(f"""  {{
    {s}_ctrl c;
    {s}_init(&c{init_args});
    for (k = 0; k < EXAMPLE_STEPS; ++k) {{
      status = {s}_step(&c, {call}, tau);
      print_row("{law.name}", k, status, tau);
    }}
  }}""")
    body.extend(_qp_block(LAWS[name], prefix) for name in constrained)  # the step's inputs: the same at any delay
    return "".join(data), "\n".join(body)
