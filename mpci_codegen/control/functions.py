"""The control stage of the pipeline (:mod:`mpci_codegen.control`): each law of the registry as a CasADi function.

The registry (:data:`mpci_codegen.laws.LAWS`) gives every law's arguments, shapes and
names; this module gives the math of the built-in CasADi laws (``build_<law>``, one builder per
law, named by each entry's ``Law.math``) and makes the ``casadi.Function`` named
``<prefix>_<law>`` with exactly the registry's inputs and outputs.

Inputs and outputs are dense (``qd_preview`` is ``n × p``, column ``i`` is ``θd(k+i)``;
``T_preview`` is ``4 × 4p``, the poses ``T_d(k+1) … T_d(k+p)`` side by side; ``T`` and
``T_now`` are 4×4), so the C layout is column-major.
"""

from __future__ import annotations

import casadi as ca

from ..config import ControllerConfig
from ..errors import CodegenError
from ..laws import law_at, resolve
from ..model.dynamics import compensation, forward_kinematics, joint_trig, payload_regressor, rnea
from ..model.robot import RobotModel
from .joint import acceleration, joint_gains, mpci, predict, torque
from .posture import nullspace_for
from .task import ik_chain, nik_chain

__all__ = [
    "build_functions",
    "n_operations",
    "build_rnea",
    "build_fk",
    "build_dynamics",
    "build_gravity",
    "build_nik_preview",
    "build_joint_mpc",
    "build_joint_mpci",
    "build_task_nik",
    "build_task_ik",
]


def build_rnea(robot, cfg, gains, x):
    """RNEA ``τ = M(q)q̈ + h(q, q̇)`` [N·m]."""
    return [rnea(robot, x["q"], x["dq"], x["ddq"])]


def build_ident_terms(robot, cfg, gains, x):
    """The identification's terms: ``Y`` of the last body's inertial parameters (``Δτ = Y π``), RNEA, ``M(q)``."""
    tau = rnea(robot, x["q"], x["dq"], x["ddq"])
    mass = ca.densify(ca.jacobian(tau, x["ddq"]))  # RNEA is linear in q̈: M is its Jacobian
    return [payload_regressor(robot, x["q"], x["dq"], x["ddq"]), tau, mass]


def build_fk(robot, cfg, gains, x):
    """The end-effector pose ``T(q)``."""
    return [forward_kinematics(robot, x["q"])]


def build_dynamics(robot, cfg, gains, x):
    """``M(q)`` (RNEA's Jacobian in q̈) and ``h(q, q̇) = RNEA(q, q̇, 0)``."""
    n = robot.n
    ddq = ca.SX.sym("ddq", n)
    tau = rnea(robot, x["q"], x["dq"], ddq)  # linear in ddq: M is its Jacobian, h its value at 0
    mass = ca.densify(ca.jacobian(tau, ddq))  # dense: the C writes every entry, column-major
    bias = ca.substitute(tau, ddq, ca.SX.zeros(n))
    return [mass, bias]


def build_gravity(robot, cfg, gains, x):
    """``g(q)`` and the joints' friction at ``dq``: what a robot that compensates gravity adds itself [N·m]."""
    return [compensation(robot, x["q"], x["dq"])]


def build_nik_preview(robot, cfg, gains, x):
    """Algorithm 2's joint preview from the measured pose (68)-(69) [rad]."""
    q = x["q"]
    posture = nullspace_for(cfg, robot)
    return [
        ca.horzcat(
            *nik_chain(robot, q, x["T_preview"], cfg.controller.p, cfg.task.damping, joint_trig(robot, q), posture)
        )
    ]


def build_joint_mpc(robot, cfg, gains, x):
    """Joint-space MPC's torque (29), (33), (36) [N·m], then its acceleration ``w*``."""
    w = acceleration(gains, x["q"], x["dq"], x["qd_preview"])
    return [torque(robot, cfg, x["q"], x["dq"], w), w]


def build_joint_mpci(robot, cfg, gains, x):
    """Joint-space MPC-I, Algorithm 1: ``(τ, z_next)``, then ``w_I*``."""
    return list(mpci(robot, cfg, gains, x["q"], x["dq"], x["qd_now"], x["qd_preview"], x["z"]))


def build_task_nik(robot, cfg, gains, x):
    """MPC-I_NIK, Algorithm 2: ``(τ, z_next, θd(k+1))``, then ``w_I*``."""
    q = x["q"]
    trig = joint_trig(robot, q)  # shared by fk(q), J(q) and, shifted, the chain and the half step
    preview = ca.horzcat(
        *nik_chain(robot, q, x["T_preview"], cfg.controller.p, cfg.task.damping, trig, nullspace_for(cfg, robot))
    )
    tau, z_next, w = mpci(robot, cfg, gains, q, x["dq"], x["qd_prev"], preview, x["z"], trig)  # θd(k): last θd(k+1)
    return [tau, z_next, preview[:, 0], w]


def build_task_ik(robot, cfg, gains, x):
    """MPC-I_IK, eq (65): ``(τ, z_next, θd(k), unreachable)``, then ``w_I*``."""
    from .ur_ik import NotURFamilyError, ur_geometry

    try:
        geometry = ur_geometry(robot)
    except NotURFamilyError as exc:
        raise CodegenError(f'{exc}; remove "task_ik" from output.laws to emit the other functions') from exc
    theta_now, columns, unreachable = ik_chain(geometry, x["T_now"], x["T_preview"], x["qd_prev"], cfg.controller.p)
    tau, z_next, w = mpci(robot, cfg, gains, x["q"], x["dq"], theta_now, ca.horzcat(*columns), x["z"])
    return [tau, z_next, theta_now, unreachable, w]


def build_functions(robot: RobotModel, cfg: ControllerConfig) -> dict[str, ca.Function]:
    """The CasADi functions ``cfg.casadi_laws`` of the registry, named ``<prefix>_<law>``.

    Raises:
        CodegenError: ``task_ik`` for a robot that is not of the UR family.

    """
    n, p = robot.n, cfg.controller.p
    gains = joint_gains(cfg)
    out = {}
    for name in cfg.casadi_laws:
        law = law_at(name, cfg.controller.delay)
        inputs = {a.name: ca.SX.sym(a.name, *a.shape(n, p)) for a in law.inputs}
        x = dict(inputs)
        if "w_flight" in inputs:  # run on the state predicted for when the torque acts
            estimate = -gains.kappa * inputs["z"] if "z" in inputs else 0
            x["q"], x["dq"] = predict(cfg.controller.dt, x["q"], x["dq"], inputs["w_flight"], estimate)
        outputs = list(resolve(law.math)(robot, cfg, gains, x))
        if law.predicts:  # its builder returns its acceleration after its outputs
            w = outputs.pop()
            if "w_flight" in inputs:
                outputs.append(ca.horzcat(inputs["w_flight"][:, 1:], w))
        if law.stateful and cfg.output.gravity == "excluded":  # a command: the robot adds g(q) and the friction
            k = law.names_out.index("tau")
            outputs[k] = outputs[k] - compensation(robot, x["q"], x["dq"])
        out[name] = ca.Function(
            f"{cfg.output.prefix}_{name}",
            list(inputs.values()),
            outputs,
            list(law.names_in),
            list(law.names_out),
            {"cse": True},
        )
    return out


def n_operations(f: ca.Function) -> int:
    """Arithmetic operations of an SX function (instructions less inputs, outputs, constants)."""
    ops = 0
    for k in range(f.n_instructions()):
        op = f.instruction_id(k)
        if op not in (ca.OP_INPUT, ca.OP_OUTPUT, ca.OP_CONST, ca.OP_PARAMETER):
            ops += 1
    return ops
