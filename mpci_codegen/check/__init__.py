"""The checks of the pipeline: an independent NumPy reference and what is measured against it.

:mod:`.reference` implements every law again with Pinocchio's numerics and NumPy (its own
prediction matrices, built by stepping the prediction); :mod:`.verify` compares a
generated library with it on random inputs; :mod:`.bench` measures the cost of each law;
:mod:`.firmware` builds the example for Cortex-M and runs it under QEMU.
"""
