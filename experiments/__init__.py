"""The project's experiments and studies, on the simulation library (:mod:`mpci_codegen.sim`).

The paper's Section IV (:mod:`.paper`), anti-windup (:mod:`.windup`), the integral under
limits (:mod:`.integral_study`), the constrained laws' closed loops (:mod:`.constrained_runs`)
and their recordings for the bench (:mod:`.constrained_bench`), the soak (:mod:`.soak`), every
arm's table (:mod:`.arms`), the joint terms' and the period studies, and the gains' check.
Each is a ``python -m mpci_codegen.experiments.<name>`` command writing ``results/``; this
stage comes after the simulation and before the command line.
"""
