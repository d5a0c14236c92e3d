"""The design stage, after control and before emit: choosing MPC-I's gains offline.

:mod:`.loop` is one joint's sampled MPC-I loop under a mass error factor α (its matrices,
poles and stable α range), built from the gains of :mod:`mpci_codegen.control.mpc`;
:mod:`.response` its response (settling, overshoot, removal of a disturbance, bandwidth)
and the whole analysis; :mod:`.rule` the rule that proposes weights of the paper's shapes
(docs/gains.md). Nothing here is part of an emitted law. Its errors, :class:`GainsError`
and :class:`InfeasibleGainsError`, are in :mod:`mpci_codegen.errors`.
"""

from .loop import (
    LoopGains,
    Response,
    closed_loop_matrix,
    disturbance_vector,
    eigenvalues,
    loop_gains,
    reference_matrix,
    simulate,
    spectral_radii,
    spectral_radius,
    stable_alpha_range,
)
from .response import (
    SETTLING_BAND,
    Analysis,
    analyse,
    bandwidth,
    disturbance_recovery_time,
    overshoot,
    settling_time,
    steady_state_error,
    time_constant,
)
from .rule import BETA_MAX, THETA_SCALE, GainSpec, Proposal, propose, shaped_weights

__all__ = [
    "LoopGains",
    "loop_gains",
    "closed_loop_matrix",
    "reference_matrix",
    "disturbance_vector",
    "eigenvalues",
    "spectral_radius",
    "spectral_radii",
    "Response",
    "simulate",
    "stable_alpha_range",
    "SETTLING_BAND",
    "settling_time",
    "overshoot",
    "steady_state_error",
    "disturbance_recovery_time",
    "bandwidth",
    "time_constant",
    "Analysis",
    "analyse",
    "GainSpec",
    "Proposal",
    "propose",
    "shaped_weights",
    "THETA_SCALE",
    "BETA_MAX",
]
