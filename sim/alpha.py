"""The mass error factors of a plant: how much lighter the controller's model is than the arm it drives.

The gains rule (:mod:`mpci_codegen.design`) designs one joint's loop for a range of mass error
factors ``α = M_jj(model) / M_jj(plant)``; :func:`alpha_range` measures that range on a MuJoCo
plant (:mod:`.plant`) along the ``joint`` scenario. ``mpci-codegen gains`` measures it on the
standard mismatch plant (:data:`~.plant.MISMATCH`) when no range is given (``docs/gains.md``),
and ``make arms`` picks every arm's gains from it (:mod:`mpci_codegen.experiments.arms`).
"""

from __future__ import annotations

import numpy as np

from .plant import MISMATCH, Mismatch, Plant

__all__ = ["alpha_range", "describe", "measured"]


def alpha_range(robot, mismatch=MISMATCH) -> tuple[float, float]:
    """The mass error factors ``α = M_jj(model) / M_jj(plant)`` of ``mismatch`` along the joint move.

    Taken at the start, the middle and the end of the ``joint`` scenario; the range is widened
    to contain 1 (the rule's requirement).
    """
    import mujoco
    import pinocchio as pin

    from .simulate import joint_move

    scenario, plant, data = joint_move(robot), Plant(robot, mismatch), robot.model.createData()
    ratios = []
    for t in (0.0, scenario.duration / 2, scenario.duration):
        q = scenario.at(t)
        plant.reset(q)
        true = np.zeros((robot.n, robot.n))
        mujoco.mj_fullM(plant.model, plant.data, true)
        ratios.append(np.diag(pin.crba(robot.model, data, q)) / np.diag(true))
    ratios = np.concatenate(ratios)
    return float(min(ratios.min(), 1.0)), float(max(ratios.max(), 1.0))


def describe(mismatch: Mismatch) -> str:
    """What ``mismatch`` changes in the plant, in words, from its fields (``"the model itself"`` if nothing).

    Measurement noise and the delay, which leave the mass error factors as they are, are not named.
    """
    m = mismatch
    parts = []
    if m.payload_mass:
        parts.append(f"a {m.payload_mass:g} kg payload at {list(m.payload_offset)} m in the flange frame")
    if m.mass_scale != 1.0:
        parts.append(f"link masses and inertias x{m.mass_scale:g}")
    if m.damping:
        parts.append(f"viscous damping {m.damping:g} N·m·s/rad")
    if m.friction:
        parts.append(f"Coulomb friction {m.friction:g} N·m")
    if m.armature:
        parts.append(f"armature {m.armature:g} kg·m²")
    return ", ".join(parts) or "the model itself"


def measured(robot, plant: str | None = None) -> tuple[tuple[float, float], str]:
    """``((α_min, α_max), the plant in words)`` of ``robot`` on ``plant``.

    ``plant`` is what ``mpci-codegen simulate --plant`` takes (``nominal``, ``mismatch`` or a
    TOML file with a ``[mismatch]`` table, :func:`~.plant.mismatch_from`); ``None`` is the
    standard mismatch plant, :data:`~.plant.MISMATCH`.
    """
    from .plant import mismatch_from

    name, mismatch = ("the standard mismatch plant", MISMATCH) if plant is None else mismatch_from(plant)
    if plant is not None:
        name = f"the plant {name}"
    return alpha_range(robot, mismatch), f"{name} ({describe(mismatch)})"
