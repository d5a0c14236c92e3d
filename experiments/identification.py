"""The study's controllers: the rule alone, with the braking rows, the identification, both.

The identification fed forward (:class:`~mpci_codegen.check.identification.Identification`,
``[limits] identify``) and the braking rows (:func:`~mpci_codegen.check.braking.braking_rows`,
``[limits] braking``) are the constrained laws' own, in the generated C; :func:`controller` builds
the NumPy reference of each combination the study (``identification_study.py``) compares.
"""

from __future__ import annotations

from mpci_codegen.check.plan_reference import ConstrainedMPCI, ConstrainedReference

__all__ = ["controller"]


def controller(ref, limits, identify: bool, braking: bool) -> ConstrainedMPCI:
    """Constrained MPC-I under ``limits``: ``past`` on the identification (``identify``), braking rows (``braking``)."""
    return ConstrainedMPCI(ConstrainedReference(ref, braking=braking), limits, identify=identify)
