"""The design stage, after control and before emit: choosing MPC-I's gains offline.

:mod:`.loop` is one joint's sampled MPC-I loop under a mass error factor α (its matrices,
poles and stable α range), built from the gains of :mod:`mpci_codegen.control.mpc`;
:mod:`.response` its response (settling, overshoot, removal of a disturbance, bandwidth)
and the whole analysis; :mod:`.rule` the rule that proposes weights of the paper's shapes
(docs/gains.md). Nothing here is part of an emitted law. Its errors, :class:`GainsError`
and :class:`InfeasibleGainsError`, are in :mod:`mpci_codegen.errors`.
"""

from . import loop, response, rule
from .loop import *  # noqa: F403 - the stage's public names are its modules'
from .response import *  # noqa: F403
from .rule import *  # noqa: F403

__all__ = [*loop.__all__, *response.__all__, *rule.__all__]
