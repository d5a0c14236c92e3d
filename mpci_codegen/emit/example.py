"""The example program of a generated folder: ``example_main.c`` and ``example_inputs.h``.

``example_main.c`` runs each stateful controller over a short recorded input sequence and
prints its torques, so that runs on different targets (the host, QEMU's Cortex-M boards)
can be compared line by line. The sequence is a smooth joint path, its desired poses from
the robot model's forward kinematics (Pinocchio): no reference implementation is needed.
"""

from __future__ import annotations

import numpy as np

from ..laws import Law
from ..model.robot import RobotModel
from .c_text import literal

__all__ = ["STEPS", "example_inputs", "example_main"]

STEPS = 8  # steps of the recorded sequence per law
_RECORDED = ("q", "dq", "qd_now", "qd_preview", "T_now", "T_preview")


def example_inputs(robot: RobotModel, dt: float, p: int) -> dict[str, list[np.ndarray]]:
    """A short input sequence per law along a smooth joint path (deterministic).

    ``q(t) = q0 + 0.2 sin(0.8 t + φ)`` rad around a generic pose; the desired values are
    the path itself one period ahead (joint previews, and poses by forward kinematics); the
    measured state lags by a small, fixed error. The joint-space inputs are what a
    tracking run would feed the controller.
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
    return out


def _c_array(name: str, seq: list[np.ndarray], real: str) -> str:
    flat = [x.reshape(-1, order="F") for x in seq]
    rows = ",\n".join("  {" + ", ".join(literal(v, real) for v in row) + "}" for row in flat)
    return f"static const casadi_real {name}[{len(flat)}][{len(flat[0])}] = {{\n{rows}\n}};\n"


def example_main(laws: list[Law], prefix: str, inputs: dict, real: str) -> tuple[str, str]:
    """``example_inputs.h`` (the recorded sequence) and the body of ``example_main.c``."""
    data = [f"#define EXAMPLE_STEPS {STEPS}\n"]
    for name in _RECORDED:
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
    return "".join(data), "\n".join(body)
